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
    # python-control's own route (scipy): with slycot installed its default is SLICOT's
    # sb02md, whose eigenvalues python-control returns in single precision.
    xc, lc, gc = control.care(a, b, q, r, method="scipy")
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


@pytest.mark.parametrize("seed", range(8))
def test_lqr_matches_python_control(seed):
    # The same CARE as care() in python-control's lqr order; 1e-9 as for care.
    rng = np.random.default_rng(100 + seed)
    a, b, q, r = random_system(rng, 2 + seed % 5, 1 + seed % 3)
    k, s, e = saddle.lqr(a, b, q, r)
    kc, sc, ec = control.lqr(a, b, q, r, method="scipy")
    assert rel(k, kc) < 1e-9
    assert rel(s, sc) < 1e-9
    # The eigenvalues come from nalgebra's real Schur form, python-control's from LAPACK's:
    # on seed 3's closed loop (|A - BK| ~ 1e3, eigenvalue condition numbers ~3e3) they
    # differ by 2.1e-9 relative, within eps * |A - BK| * cond * n^2 (1.7e-8).
    assert rel(np.sort_complex(e), np.sort_complex(ec)) < 1e-8


def random_game(rng, n, m, p):
    a, b, q, r = random_system(rng, n, m)
    d = 0.3 * rng.standard_normal((n, p))
    return a, b, d, q, r


def scipy_gare(a, b, d, q, r, gamma):
    # The GARE as scipy's CARE with the stacked input [B D] and the indefinite weight
    # diag(R, -gamma^2 I): an independent solver (scipy's ordered-Schur route).
    import scipy.linalg

    p = d.shape[1]
    bb = np.hstack([b, d])
    rr = scipy.linalg.block_diag(r, -(gamma**2) * np.eye(p))
    return scipy.linalg.solve_continuous_are(a, bb, q, rr)


@pytest.mark.parametrize("seed", range(6))
def test_gare_matches_scipy_with_an_indefinite_weight(seed):
    rng = np.random.default_rng(200 + seed)
    n, m, p = 2 + seed % 4, 1 + seed % 2, 1 + seed % 2
    a, b, d, q, r = random_game(rng, n, m, p)
    gs, _, _ = saddle.gamma_star(a, b, d, q, r)
    # Well above gamma* the GARE is as well conditioned as the CARE: the same 1e-9.
    gamma = 3.0 * max(gs, 0.1)
    x, l, g, f = saddle.gare(a, b, d, q, r, gamma)
    xs = scipy_gare(a, b, d, q, r, gamma)
    assert rel(x, xs) < 1e-9
    assert rel(g, np.linalg.solve(r, b.T @ xs)) < 1e-9
    assert rel(f, d.T @ xs / gamma**2) < 1e-9
    closed = np.linalg.eigvals(a - b @ g + d @ f)
    assert rel(np.sort_complex(l), np.sort_complex(closed)) < 1e-9


def test_gare_reproduces_the_vamvoudakis_lewis_answer():
    # problems/vl2012_zero_sum.toml: the published P to 6 digits.
    a = np.array([[-1.01887, 0.90506, -0.00215], [0.82225, -1.07741, -0.17555], [0, 0, -1.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    d = np.array([[1.0], [0.0], [0.0]])
    x, _, _, _ = saddle.gare(a, b, d, np.eye(3), np.eye(1), 5.0)
    p = np.array(
        [
            [1.657267, 1.395437, -0.166065],
            [1.395437, 1.657339, -0.180362],
            [-0.166065, -0.180362, 0.437060],
        ]
    )
    # Six published digits: half a unit of the sixth decimal.
    assert np.max(np.abs(x - p)) < 5e-7
    gs, lower, _ = saddle.gamma_star(a, b, d, np.eye(3), np.eye(1))
    assert abs(gs - 3.464686) < 5e-7 * 3.464686 + 3.464686e-7
    assert lower < gs


@pytest.mark.parametrize("seed", range(4))
def test_gamma_star_is_the_attenuation_of_its_closed_loop(seed):
    # Independent check by python-control's H-infinity norm: the state feedback of the GARE
    # at gamma > gamma* attenuates d -> z = [Q^1/2 x; R^1/2 u] below gamma, and no state
    # feedback does better than gamma*, so the norm lies in [gamma*, gamma].
    import scipy.linalg

    rng = np.random.default_rng(300 + seed)
    a, b, d, q, r = random_game(rng, 3, 1, 1)
    gs, lower, _ = saddle.gamma_star(a, b, d, q, r, rtol=1e-9)
    assert lower <= gs <= lower * (1 + 1e-9) + 1e-300
    gamma = gs * 1.01
    _, _, g, _ = saddle.gare(a, b, d, q, r, gamma)
    c = np.vstack([scipy.linalg.sqrtm(q).real, -scipy.linalg.sqrtm(r).real @ g])
    sys = control.ss(a - b @ g, d, c, np.zeros((c.shape[0], d.shape[1])))
    norm, _ = control.linfnorm(sys, tol=1e-10)
    assert gs * (1 - 1e-6) <= norm <= gamma
    with pytest.raises(saddle.NoSolution):
        saddle.gare(a, b, d, q, r, gs * (1 - 1e-4))


def stable_system(rng, n, m, p):
    a = rng.standard_normal((n, n))
    a -= (np.max(np.linalg.eigvals(a).real) + 0.2 + rng.random()) * np.eye(n)
    return a, rng.standard_normal((n, m)), rng.standard_normal((p, n))


@pytest.mark.parametrize("seed", range(10))
def test_hinf_norm_matches_python_control(seed):
    # python-control's linfnorm is SLICOT's ab13dd (slycot, pinned in
    # requirements-test.txt), asked for 1e-13; ours for 1e-12: 1e-9 relative covers both.
    rng = np.random.default_rng(400 + seed)
    a, b, c = stable_system(rng, 2 + seed % 6, 1 + seed % 3, 1 + seed % 2)
    gain, freq = saddle.hinf_norm(a, b, c)
    sys = control.ss(a, b, c, np.zeros((c.shape[0], b.shape[1])))
    gc, fc = control.linfnorm(sys, tol=1e-13)
    assert abs(gain - gc) < 1e-9 * gc
    # The peak's frequency is flat to second order: sigma there equals the norm to 1e-9.
    s = np.linalg.svd(c @ np.linalg.solve(1j * freq * np.eye(len(a)) - a, b), compute_uv=False)
    assert abs(s[0] - gc) < 1e-9 * gc


@pytest.mark.parametrize("wn,zeta", [(0.8, 0.1), (3.0, 0.3), (20.0, 0.02)])
def test_hinf_norm_of_a_resonance_is_the_closed_form(wn, zeta):
    # wn^2 / (s^2 + 2 zeta wn s + wn^2): peak 1/(2 zeta sqrt(1 - zeta^2)) at
    # wn sqrt(1 - 2 zeta^2) (zeta < 1/sqrt 2); 1e-10 relative is the rtol of 1e-12 with the
    # rounding of the closed form's evaluation.
    a = np.array([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]])
    b = np.array([[0.0], [wn**2]])
    c = np.array([[1.0, 0.0]])
    gain, freq = saddle.hinf_norm(a, b, c)
    peak = 1 / (2 * zeta * np.sqrt(1 - zeta**2))
    assert abs(gain - peak) < 1e-10 * peak
    # sigma is flat at the peak: the frequency to about the square root of 1e-12.
    assert abs(freq - wn * np.sqrt(1 - 2 * zeta**2)) < 1e-5 * wn


def test_hinf_norm_of_an_unstable_system_is_no_solution():
    with pytest.raises(saddle.NoSolution, match="not stable"):
        saddle.hinf_norm([[0.5]], [[1.0]], [[1.0]])


def test_hinf_norm_rejects_a_bad_tolerance():
    with pytest.raises(ValueError, match="rtol"):
        saddle.hinf_norm([[-1.0]], [[1.0]], [[1.0]], rtol=0.5)


def test_gare_below_gamma_star_is_no_solution():
    a = np.array([[-1.01887, 0.90506, -0.00215], [0.82225, -1.07741, -0.17555], [0, 0, -1.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    d = np.array([[1.0], [0.0], [0.0]])
    with pytest.raises(saddle.NoSolution):
        saddle.gare(a, b, d, np.eye(3), np.eye(1), 3.0)


def test_gare_bad_gamma_is_value_error():
    with pytest.raises(ValueError, match="gamma"):
        saddle.gare(np.eye(2) * -1, np.ones((2, 1)), np.ones((2, 1)), np.eye(2), np.eye(1), -1.0)


def test_stubs_cover_the_extension():
    # Every name the extension exports has a stub in _saddle.pyi.
    import ast
    from pathlib import Path

    tree = ast.parse((Path(saddle.__file__).parent / "_saddle.pyi").read_text())
    stubbed = {
        n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))
    } | {
        t.target.id
        for t in tree.body
        if isinstance(t, ast.AnnAssign) and isinstance(t.target, ast.Name)
    }
    exported = {n for n in dir(saddle._saddle) if not n.startswith("__")} | {"__version__"}
    assert exported <= stubbed | {"__version__"}, exported - stubbed
