"""The solvers against python-control, on random systems (seeded)."""

import numpy as np
import pytest

import control
import saddle


def random_system(rng, n, m):
    a = rng.standard_normal((n, n))
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((n, n))
    q = c @ c.T + 0.1 * np.eye(n)
    e = rng.standard_normal((m, m))
    r = e @ e.T + 0.5 * np.eye(m)
    return a, b, q, r


def rel(x, y):
    return np.linalg.norm(x - y) / np.linalg.norm(y)


@pytest.mark.parametrize("seed", range(8))
def test_care_matches_python_control(seed):
    # Both solve the same well-conditioned CARE to rounding; 1e-9 relative leaves room for
    # the conditioning of random 2-6 state systems.
    rng = np.random.default_rng(seed)
    a, b, q, r = random_system(rng, 2 + seed % 5, 1 + seed % 3)
    x, l, g = saddle.care(a, b, q, r)
    xc, lc, gc = control.care(a, b, q, r)
    assert rel(x, xc) < 1e-9
    assert rel(g, gc) < 1e-9
    assert rel(np.sort_complex(l), np.sort_complex(lc)) < 1e-9


def test_care_bad_shape_names_the_matrix():
    with pytest.raises(ValueError, match="matrix B"):
        saddle.care(np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1))


def test_care_unstabilizable_is_no_solution():
    # An unstable mode the input cannot reach.
    a = np.array([[1.0, 0.0], [0.0, -1.0]])
    b = np.array([[0.0], [1.0]])
    with pytest.raises(saddle.NoSolution):
        saddle.care(a, b, np.eye(2), np.eye(1))
