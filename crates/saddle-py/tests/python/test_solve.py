"""saddle.solve: problem files and dicts, the fields of `saddle solve --json`, and the errors."""

import json
import subprocess

import numpy as np
import pytest

import saddle
from conftest import PROBLEMS

ZERO_SUM = PROBLEMS / "vl2012_zero_sum.toml"


def zero_sum_dict():
    a = [[-1.01887, 0.90506, -0.00215], [0.82225, -1.07741, -0.17555], [0.0, 0.0, -1.0]]
    return {
        "problem": {
            "kind": "linear",
            "name": "vl2012-zero-sum",
            "A": np.array(a),
            "B": [[0.0], [0.0], [1.0]],
            "D": [[1.0], [0.0], [0.0]],
            "Q": np.eye(3),
            "R": [[1.0]],
            "gamma": 5.0,
            "x0": [1.0, -1.0, 1.0],
        }
    }


def test_riccati_reproduces_the_files_answer():
    s = saddle.solve(ZERO_SUM, method="riccati")
    assert s.status == "converged" and s.converged
    # The file's answer has 6 digits: relative error at the 1e-6 level.
    assert s.rel_error < 2e-6
    assert isinstance(s.P, np.ndarray) and s.P.shape == (3, 3)
    assert np.allclose(s.P, s.P.T, rtol=0, atol=1e-15)
    # gamma* of the file, 3.464686 (7 digits).
    assert abs(s.gamma_star - 3.464686) < 1e-6


def test_a_dict_is_the_file():
    a = saddle.solve(ZERO_SUM, method="riccati").to_dict()
    b = saddle.solve(zero_sum_dict(), method="riccati").to_dict()
    for d in (a, b):
        d.pop("wall_time_s")
    # The dict has no [answer]: the answer-relative fields are None there.
    assert b["rel_error"] is None and a["rel_error"] is not None
    for key in ("rel_error", "initial_rel_error"):
        a.pop(key), b.pop(key)
    assert a == b


def test_fields_are_those_of_the_command_line(cli):
    out = subprocess.run(
        [str(cli), "solve", str(ZERO_SUM), "--method", "online", "--seed", "3", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    theirs = json.loads(out.stdout)
    ours = saddle.solve(ZERO_SUM, method="online", seed=3).to_dict()
    assert set(ours) == set(theirs)
    theirs.pop("wall_time_s"), ours.pop("wall_time_s")
    # The same seeded run: every number bit for bit (JSON keeps shortest round-trip digits).
    assert ours == theirs


def test_online_is_seeded():
    a = saddle.solve(ZERO_SUM, method="online", seed=1)
    b = saddle.solve(ZERO_SUM, method="online", seed=1)
    c = saddle.solve(ZERO_SUM, method="online", seed=2)
    assert np.array_equal(a.weights, b.weights)
    assert not np.array_equal(a.initial_weights, c.initial_weights)


def test_bad_field_is_named():
    d = zero_sum_dict()
    d["problem"]["R"] = [[-1.0]]
    with pytest.raises(ValueError, match=r"<dict>: .*problem\.R"):
        saddle.solve(d)


def test_missing_field_is_named():
    with pytest.raises(ValueError, match=r"field `problem\.B`"):
        saddle.solve({"problem": {"kind": "linear", "A": [[1.0]]}})


def test_value_without_toml_form_is_named():
    d = zero_sum_dict()
    d["problem"]["Q"] = [[1.0, 0.0, 0.0], [0.0, None, 0.0], [0.0, 0.0, 1.0]]
    with pytest.raises(ValueError, match=r"field `problem\.Q\[1\]\[1\]`"):
        saddle.solve(d)


def test_unknown_key_is_named():
    d = zero_sum_dict()
    d["online"] = {"duration": 3.0}
    with pytest.raises(ValueError, match="duration"):
        saddle.solve(d, method="online")


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown method `newton`"):
        saddle.solve(ZERO_SUM, method="newton")


def test_method_that_does_not_apply():
    with pytest.raises(ValueError, match="does not apply"):
        saddle.solve(PROBLEMS / "vl2010_nonlinear.toml", method="riccati")


def test_missing_file():
    with pytest.raises(ValueError, match="no_such.toml"):
        saddle.solve("no_such.toml")


def test_gamma_below_gamma_star_is_no_solution():
    d = zero_sum_dict()
    d["problem"]["gamma"] = 3.0
    with pytest.raises(saddle.NoSolution, match="<dict>: method `riccati` failed"):
        saddle.solve(d, method="riccati")


def test_numpy_scalars_and_tuples_are_toml_values():
    d = zero_sum_dict()
    d["problem"]["gamma"] = np.float64(5.0)
    d["problem"]["x0"] = (np.int64(1), -1.0, np.float32(1.0))
    d["online"] = {"stack": {"capacity": np.int64(40)}}
    s = saddle.solve(d, method="online")
    assert s.status == "converged"


def test_a_key_that_is_not_a_string_is_named():
    d = zero_sum_dict()
    d["problem"][3] = 1.0
    with pytest.raises(ValueError, match=r"field `problem`: key 3 is not a string"):
        saddle.solve(d)


def test_not_a_problem():
    with pytest.raises(TypeError, match="problem"):
        saddle.solve(42)
