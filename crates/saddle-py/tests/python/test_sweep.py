"""saddle.sweep and saddle.paper: the folders the commands write."""

import json
import subprocess
from pathlib import Path

import pytest

import saddle


def small_sweep():
    # Four 1-s runs of the hover H-infinity baseline: two controllers, two seeds.
    return {
        "schema_version": 1,
        "reference": {"kind": "hover", "position": [0.0, 0.0, -1.0]},
        "controller": {"kind": "hinf"},
        "sim": {"duration": 1.0, "metrics_window": 0.5},
        "output": {"log": False},
        "sweep": {"seeds": 2, "grid": {"controller.kind": ["lqr", "hinf"]}},
    }


def test_sweep_writes_the_folder(tmp_path):
    out = tmp_path / "sweep"
    r = saddle.sweep(small_sweep(), out=out, threads=1)
    assert r["out"] == str(out)
    assert (r["total"], r["planned"], r["flown"], r["from_journal"]) == (4, 4, 4, 0)
    assert r["manifest"]["status_counts"] == {"completed": 4}
    assert r["summary"].startswith("scenario: 4 of 4 runs")
    for name in ("results.csv", "timings.csv", "sweep.json"):
        assert (out / name).is_file(), name
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 5


def test_results_table_equals_the_command_lines(cli, tmp_path):
    # The same file through both: byte-identical results tables (wall times are in
    # timings.csv, not there), whatever the threads.
    path = tmp_path / "small.toml"
    path.write_text(
        'schema_version = 1\n'
        '[reference]\nkind = "hover"\nposition = [0.0, 0.0, -1.0]\n'
        '[controller]\nkind = "hinf"\n'
        '[sim]\nduration = 1.0\nmetrics_window = 0.5\n'
        '[output]\nlog = false\n'
        '[sweep]\nseeds = 2\ngrid = { "controller.kind" = ["lqr", "hinf"] }\n'
    )
    subprocess.run(
        [str(cli), "sweep", str(path), "--out", str(tmp_path / "cli"), "--threads", "2"],
        capture_output=True,
        check=True,
    )
    saddle.sweep(path, out=tmp_path / "py", threads=1)
    a = (tmp_path / "cli" / "results.csv").read_bytes()
    b = (tmp_path / "py" / "results.csv").read_bytes()
    assert a == b


def test_a_finished_sweep_is_written_again(tmp_path):
    out = tmp_path / "sweep"
    saddle.sweep(small_sweep(), out=out, threads=1)
    r = saddle.sweep(small_sweep(), out=out, threads=1)
    assert (r["flown"], r["from_journal"]) == (0, 4)


def test_a_foreign_folder_is_refused(tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="holds no sweep"):
        saddle.sweep(small_sweep(), out=out)


def test_a_shard(tmp_path):
    r = saddle.sweep(small_sweep(), out=tmp_path / "s", threads=1, shard="1/2")
    assert (r["total"], r["planned"]) == (4, 2)


def test_bad_shard_and_format(tmp_path):
    with pytest.raises(ValueError, match="--shard"):
        saddle.sweep(small_sweep(), out=tmp_path / "a", shard="3/2")
    with pytest.raises(ValueError, match="format"):
        saddle.sweep(small_sweep(), out=tmp_path / "b", format="xlsx")


def test_a_scenario_without_a_sweep_table_is_one_run(tmp_path):
    doc = small_sweep()
    del doc["sweep"]
    r = saddle.sweep(doc, out=tmp_path / "one", threads=1)
    assert r["total"] == 1


def test_paper_writes_its_outputs(tmp_path):
    out = tmp_path / "paper"
    s = saddle.paper(out=out, duration=2.0, attenuation_duration=1.0, attack_budget=0)
    assert (out / "summary.json").is_file() and (out / "report.md").is_file()
    written = json.loads((out / "summary.json").read_text())
    assert [r["name"] for r in s["runs"]] == [r["name"] for r in written["runs"]]
    assert s["figures"] and all(Path(f).is_file() for f in s["figures"])


def test_paper_bad_duration(tmp_path):
    with pytest.raises(ValueError, match="duration"):
        saddle.paper(out=tmp_path / "p", duration=0.0)


def test_ctrl_c_stops_between_runs_and_resume_finishes(tmp_path):
    import signal
    import sys
    import time

    out = tmp_path / "seeds"
    # 64 learned runs of 3 s on one thread: seconds of work, stopped after the first run.
    code = (
        "import saddle, sys\n"
        "saddle.sweep('sweep-seeds', out=sys.argv[1], threads=1)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(out)], stderr=subprocess.PIPE)
    journal = out / "runs.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") >= 1:
            break
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0 and b"KeyboardInterrupt" in err
    held = journal.read_text().count("\n")
    assert 1 <= held < 64
    assert (out / "results.csv").read_text().count("\n") == held + 1
    r = saddle.sweep("sweep-seeds", out=out, threads=2, resume=True)
    assert (r["from_journal"], r["flown"]) == (held, 64 - held)


def test_ctrl_c_stops_the_paper_between_runs(tmp_path):
    import signal
    import sys
    import time

    out = tmp_path / "paper"
    code = (
        "import saddle, sys\n"
        "saddle.paper(out=sys.argv[1], duration=2.0, attenuation_duration=1.0, threads=1, "
        "attack_budget=0)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code, str(out)], stderr=subprocess.PIPE)
    logs = out / "logs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if logs.is_dir() and any(logs.iterdir()):
            break
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0 and b"KeyboardInterrupt" in err
    # Stopped between runs: some logs, not all of them, and no summary or report.
    flown = len(list(logs.iterdir()))
    assert 1 <= flown < 100
    assert not (out / "summary.json").exists() and not (out / "report.md").exists()
