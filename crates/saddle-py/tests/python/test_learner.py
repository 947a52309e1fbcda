"""saddle.learn: the online learner on a user's game, its weights, diagnostics and trace."""

import numpy as np
import pytest
import scipy.linalg

import saddle
from conftest import PROBLEMS

A = np.array([[-1.01887, 0.90506, -0.00215], [0.82225, -1.07741, -0.17555], [0.0, 0.0, -1.0]])
B = np.array([[0.0], [0.0], [1.0]])
D = np.array([[1.0], [0.0], [0.0]])
Q, R, GAMMA = np.eye(3), np.eye(1), 5.0


def gare_weights():
    # The GARE by scipy's CARE with the stacked input [B D] and weight diag(R, -gamma^2):
    # an independent answer, written as the quadratic basis' weights P_ii, 2 P_ij.
    p = scipy.linalg.solve_continuous_are(
        A, np.hstack([B, D]), Q, scipy.linalg.block_diag(R, -(GAMMA**2) * np.eye(1))
    )
    n = len(p)
    return np.array([p[i, j] * (1 if i == j else 2) for i in range(n) for j in range(i, n)])


def test_learns_the_game_from_matrices():
    r = saddle.learn(A=A, B=B, D=D, Q=Q, R=R, gamma=GAMMA, x0=[1.0, -1.0, 1.0], seed=0)
    assert r.status == "converged"
    w = gare_weights()
    # The learner stops when its weights settle to 1e-5 relative (criteria.settle_tol)
    # with a stack HJI residual below 1e-6: the weights agree with the GARE to ~1e-5.
    assert np.linalg.norm(r.weights - w) / np.linalg.norm(w) < 1e-4
    assert r.basis == ["x1^2", "x1*x2", "x1*x3", "x2^2", "x2*x3", "x3^2"]


def test_trace_ends_at_the_weights():
    r = saddle.learn(PROBLEMS / "vl2012_zero_sum.toml", seed=4)
    t = r.trace
    T = len(t["t"])
    assert t["t"][0] == 0.0 and np.all(np.diff(t["t"]) > 0)
    assert t["state"].shape == (T, 3) and t["critic"].shape == (T, 6)
    assert t["t"][-1] == r.diagnostics["t_end"]
    assert np.array_equal(t["critic"][-1], r.weights)
    assert np.array_equal(t["critic"][0], r.initial_weights)
    # The start is the file's x0.
    assert np.array_equal(t["state"][0], [1.0, -1.0, 1.0])


def test_keywords_are_the_online_tables_keys():
    r = saddle.learn(
        PROBLEMS / "vl2012_zero_sum.toml",
        run={"duration": 3.0, "step": 0.01},
        stop="horizon",
    )
    # run.step given: fixed-step RK4, run to the 3 s horizon in 300 steps.
    assert r.integrator == "rk4" and r.stop == "horizon"
    assert len(r.trace["t"]) == 301
    assert r.trace["t"][-1] == pytest.approx(3.0, abs=1e-9)


def test_same_as_solve_online():
    # learn() is solve(method="online") with the trace: the same weights, bit for bit.
    a = saddle.learn(PROBLEMS / "vl2012_zero_sum.toml", seed=7)
    b = saddle.solve(PROBLEMS / "vl2012_zero_sum.toml", method="online", seed=7)
    assert np.array_equal(a.weights, b.weights)
    assert a.diagnostics == b.diagnostics


def test_seeded():
    a = saddle.learn(A=A, B=B, D=D, Q=Q, R=R, gamma=GAMMA, seed=3)
    b = saddle.learn(A=A, B=B, D=D, Q=Q, R=R, gamma=GAMMA, seed=3)
    assert np.array_equal(a.weights, b.weights)
    assert np.array_equal(a.trace["critic"], b.trace["critic"])


def test_a_nonlinear_problem():
    r = saddle.learn(PROBLEMS / "vl2010_nonlinear.toml", seed=0)
    assert r.P is None and len(r.weights) == 3


def test_bad_keyword_is_named():
    with pytest.raises(ValueError, match=r"online\.run\.duration"):
        saddle.learn(A=A, B=B, Q=Q, R=R, run={"duration": -1.0})
    with pytest.raises(ValueError, match="explore_time"):
        saddle.learn(A=A, B=B, Q=Q, R=R, explore_time=2.0)


def test_matrices_and_problem_together_are_refused():
    with pytest.raises(ValueError, match="not both"):
        saddle.learn(PROBLEMS / "vl2012_zero_sum.toml", A=A)


def test_other_methods_are_refused():
    with pytest.raises(ValueError, match="online"):
        saddle.learn(A=A, B=B, Q=Q, R=R, method="riccati")
