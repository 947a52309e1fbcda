"""saddle.fly against `saddle run`: the same metrics to the last bit, the same log."""

import csv
import json
import math
import subprocess

import numpy as np
import pytest

import saddle
from conftest import SCENARIOS

# Machine-dependent: how long the flight took, and the real-time factor derived from it.
TIMING = {"wall_time_s", "real_time_factor"}


def run_cli(cli, tmp_path, name, *args):
    out = tmp_path / "out"
    subprocess.run(
        [str(cli), "run", name, "--out", str(out), *args],
        capture_output=True,
        check=True,
    )
    return out, json.loads((out / "result.json").read_text())


def test_paper_main_metrics_equal_the_command_lines_to_the_bit(cli, tmp_path):
    # The full mission (60 s simulated, about a second in a dev build).
    out, theirs = run_cli(cli, tmp_path, "paper/main")
    f = saddle.fly("paper/main", log="numpy")
    mine = {k: v for k, v in f.metrics.items() if k not in TIMING}
    cli_metrics = {k: v for k, v in theirs["metrics"].items() if k not in TIMING}
    # JSON floats are shortest round-trip digits, so == is bitwise equality.
    assert mine == cli_metrics
    assert f.status == theirs["status"] == "completed"
    for key in ("name", "seed", "controller", "diagnostic", "learner"):
        assert f.result[key] == theirs[key], key
    assert f.result["log"] is None


def test_log_equals_the_command_lines_csv(cli, tmp_path):
    out, theirs = run_cli(cli, tmp_path, "hover-hinf", "--duration", "1.5")
    f = saddle.fly("hover-hinf", duration=1.5, log="numpy")
    with open(theirs["log"], newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert f.columns == header
    for j, name in enumerate(header):
        # The CSV holds shortest round-trip digits, an empty `value` where there is none.
        col = np.array([float(r[j]) if r[j] else math.nan for r in body])
        assert np.array_equal(f.log[name], col, equal_nan=True), name
    assert {k: v for k, v in f.metrics.items() if k not in TIMING} == {
        k: v for k, v in theirs["metrics"].items() if k not in TIMING
    }


def test_a_dict_flies_as_its_file():
    tomllib = pytest.importorskip("tomllib")
    path = SCENARIOS / "hover-hinf.toml"
    doc = tomllib.loads(path.read_text())
    a = saddle.fly(path, duration=1.0, log="numpy")
    b = saddle.fly(doc, duration=1.0, log="numpy")
    for name in a.columns:
        assert np.array_equal(a.log[name], b.log[name], equal_nan=True)
    assert b.result["scenario"] == "<dict>"


def test_pandas_log():
    pandas = pytest.importorskip("pandas")
    f = saddle.fly("hover-hinf", duration=0.5)
    assert isinstance(f.log, pandas.DataFrame)
    assert list(f.log.columns) == f.columns
    # 100 Hz log: samples at 0, 0.01, ..., 0.5.
    assert len(f.log) == 51 and f.log["t"].iloc[-1] == pytest.approx(0.5, abs=1e-12)


def test_diverged_is_a_status():
    doc = {
        "schema_version": 1,
        "reference": {"kind": "hover", "position": [0.0, 0.0, -1.0]},
        "controller": {"kind": "lqr"},
        "sim": {"duration": 2.0, "metrics_window": 1.0, "divergence": {"position_error": 0.5}},
    }
    f = saddle.fly(doc, log="numpy")
    # The start is 1 m from the reference: past the 0.5 m bound at once.
    assert f.status == "diverged"
    assert f.metrics["diverged"] is True
    assert "PositionError" in f.diagnostic


def test_bad_field_is_named():
    with pytest.raises(ValueError, match=r"<dict>: field `controller\.gamma`"):
        saddle.fly({"schema_version": 1, "controller": {"kind": "hinf", "gamma": -1.0}})


def test_unknown_key_is_named():
    with pytest.raises(ValueError, match=r"field `sim\.duraton`.*did you mean"):
        saddle.fly({"schema_version": 1, "sim": {"duraton": 1.0}})


def test_schema_version_is_required():
    with pytest.raises(ValueError, match=r"<dict>: field `schema_version`: missing"):
        saddle.fly({"sim": {"duration": 1.0}})


def test_bad_duration():
    with pytest.raises(ValueError, match="duration"):
        saddle.fly("hover-hinf", duration=-1.0)


def test_unknown_shipped_name():
    with pytest.raises(ValueError, match="no-such-scenario"):
        saddle.fly("no-such-scenario")


def test_bad_log_keyword():
    with pytest.raises(ValueError, match="log"):
        saddle.fly("hover-hinf", duration=0.1, log="arrow")


def test_requests_above_the_limits_are_refused_naming_the_key():
    # A 5 x 10^4 s flight logs 5 x 10^6 rows, gigabytes: above a 1 GiB limit, refused
    # before anything is allocated.
    with pytest.raises(ValueError, match=r"sim.duration.*max_memory="):
        saddle.fly("hover-hinf", duration=5.0e4, max_memory="1GiB")
    with pytest.raises(ValueError, match=r"max_time="):
        saddle.fly("hover-hinf", max_time=1e-6)
    with pytest.raises(ValueError, match="max_memory"):
        saddle.fly("hover-hinf", max_memory="lots")
    with pytest.raises(ValueError, match="max_time"):
        saddle.fly("hover-hinf", max_time=-1.0)
    # The command line's defaults let the shipped hover fly; "inf" switches the time off.
    assert saddle.fly("hover-hinf", duration=0.1, max_time="inf").status == "completed"


def test_a_learner_too_large_is_refused():
    n = 200
    a = -np.eye(n)
    b = np.eye(n)[:, :1]
    with pytest.raises(ValueError, match=r"max_memory="):
        saddle.learn(A=a, B=b, Q=np.eye(n), R=np.eye(1))
