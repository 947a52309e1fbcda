"""saddle.value_check against `saddle value-check --csv`: the same rollouts to the bit."""

import csv
import math
import subprocess

import numpy as np
import pytest

import saddle


def test_the_rollouts_equal_the_command_lines_to_the_bit(cli, tmp_path):
    out = tmp_path / "rollouts.csv"
    subprocess.run(
        [str(cli), "value-check", "shipped", "--points", "8", "--fraction", "0.1",
         "--critic", "plain", "--csv", str(out)],
        capture_output=True,
        check=True,
    )
    with out.open() as f:
        rows = list(csv.DictReader(f))
    got = saddle.value_check("shipped", points=8, fraction=0.1, critic=["plain", "plain"])
    assert list(got) == ["plain"]
    c = got["plain"]
    assert c["points"].shape == (8, 12)
    for prefix, value in (("", "file"), ("gare_", "gare")):
        mine = [r for r in rows if r["value"] == value]
        assert len(mine) == 8
        for i, r in enumerate(mine):
            assert [float(r[f"e{k}"]) for k in range(12)] == list(c["points"][i])
            assert float(r["predicted"]) == c[prefix + "predicted"][i]
            assert float(r["return"]) == c[prefix + "returned"][i]
        rel = np.abs(c[prefix + "predicted"] - c[prefix + "returned"]) / c[prefix + "returned"]
        assert c[prefix + "median"] == pytest.approx(float(np.median(rel)), rel=1e-12)
        assert c[prefix + "worst"] == pytest.approx(float(rel.max()), rel=1e-12)
        # Eight points at 95 %: the interval is the smallest and largest error.
        lo, hi = c[prefix + "interval"]
        assert (lo, hi) == (float(rel.min()), float(rel.max()))
        assert c[prefix + "diverged"] == 0


def test_every_critic_the_file_holds_and_bad_values():
    got = saddle.value_check("shipped-huber", points=1, fraction=0.01)
    assert list(got) == ["plain", "kinematic", "unactuated"]
    assert got["plain"]["interval"] is None  # one point: no 95 % interval
    assert math.isfinite(got["unactuated"]["predicted"][0])
    for kwargs, field in [
        (dict(points=0), "points"),
        (dict(fraction=0.0), "fraction"),
        (dict(level=1.0), "level"),
        (dict(tail_tolerance=0.0), "tail_tolerance"),
        (dict(critic="unactuated"), "critic"),
        (dict(critic="deep"), "critic"),
        (dict(critic_file="no-such-critic.json"), "no-such-critic.json"),
        (dict(points=10**9), "field `points`: needs an estimated memory"),
        (dict(points=100, max_time="1s"), "field `points`: needs an estimated wall time"),
    ]:
        kwargs.setdefault("critic_file", "shipped")
        with pytest.raises(ValueError, match=field):
            saddle.value_check(**kwargs)
