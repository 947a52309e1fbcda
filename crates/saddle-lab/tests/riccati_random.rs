//! Riccati solvers on seeded random stabilizable systems: residual at rounding level and a
//! Hurwitz closed loop, for CARE and GARE, n up to 8.

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use saddle_lab::riccati::{care, gamma_star, gare, is_hurwitz, RiccatiSolution};

fn random_matrix(rng: &mut ChaCha8Rng, r: usize, c: usize, scale: f64) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| scale * rng.random_range(-1.0..1.0))
}

/// `(A, B, D, Q, R)`.
type Game = (
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
);

/// A random game: A with entries in [-1.5, 1.5] (usually some unstable modes), B and D dense
/// (so (A, B) is controllable with probability one), Q = M'M + 0.1 I (positive definite, so
/// detectable), R = N'N + 0.5 I.
fn random_game(rng: &mut ChaCha8Rng) -> Game {
    let n = rng.random_range(1..=8usize);
    let m = rng.random_range(1..=n);
    let p = rng.random_range(1..=n);
    let a = random_matrix(rng, n, n, 1.5);
    let b = random_matrix(rng, n, m, 1.0);
    let d = random_matrix(rng, n, p, 1.0);
    let mq = random_matrix(rng, n, n, 1.0);
    let q = mq.transpose() * &mq + DMatrix::identity(n, n) * 0.1;
    let nr = random_matrix(rng, m, m, 1.0);
    let r = nr.transpose() * &nr + DMatrix::identity(m, m) * 0.5;
    (a, b, d, q, r)
}

/// 1e-9 is the brief's bound; Newton polishing typically reaches 1e-15 to 1e-13 here, the
/// margin covers the occasional badly conditioned draw.
fn check(sol: &RiccatiSolution, what: &str, seed: u64) {
    assert!(
        sol.relative_residual < 1e-9,
        "{what} seed {seed}: residual {}",
        sol.relative_residual
    );
    assert!(
        is_hurwitz(&sol.closed_loop),
        "{what} seed {seed}: not Hurwitz"
    );
    let lmin = sol.p.symmetric_eigenvalues().min();
    assert!(lmin > 0.0, "{what} seed {seed}: P not PD ({lmin})");
}

#[test]
fn care_random_systems() {
    let mut worst: f64 = 0.0;
    for seed in 0..50 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (a, b, _, q, r) = random_game(&mut rng);
        let sol = care(&a, &b, &q, &r).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        check(&sol, "CARE", seed);
        worst = worst.max(sol.relative_residual);
    }
    println!("CARE worst relative residual over 50 systems: {worst:e}");
}

/// GARE at γ = 1.2 γ* and 1.001 γ* (close to the boundary P grows and the Hamiltonian's
/// eigenvalues approach the imaginary axis: the hard case).
#[test]
fn gare_random_systems() {
    let mut worst: f64 = 0.0;
    for seed in 100..150 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (a, b, d, q, r) = random_game(&mut rng);
        let gs = gamma_star(&a, &b, &d, &q, &r).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert!(gs.gamma > 0.0);
        for factor in [1.2, 1.001] {
            let sol = gare(&a, &b, &d, &q, &r, factor * gs.gamma)
                .unwrap_or_else(|e| panic!("seed {seed} factor {factor}: {e}"));
            check(&sol, "GARE", seed);
            worst = worst.max(sol.relative_residual);
        }
        // Below γ* there is no stabilizing P >= 0 (1 % is far outside the 1e-7 bracket).
        assert!(
            gare(&a, &b, &d, &q, &r, 0.99 * gs.gamma).is_err(),
            "seed {seed}"
        );
    }
    println!("GARE worst relative residual over 50 systems x 2 gammas: {worst:e}");
}

/// Stabilizable but not controllable: an uncontrollable Hurwitz block hidden by a random
/// similarity T, `A = T [[A11, A12], [0, A22]] T⁻¹`, `B = T [B1; 0]`. The Hamiltonian then
/// has the uncontrollable eigenvalues ±λ(A22) too, and the solution must still be
/// stabilizing with rounding-level residual (same 1e-9 bound as above).
#[test]
fn care_and_gare_stabilizable_uncontrollable() {
    let mut worst: f64 = 0.0;
    for seed in 200..230 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n1 = rng.random_range(1..=4usize);
        let n2 = rng.random_range(1..=3usize);
        let n = n1 + n2;
        let m = rng.random_range(1..=n1);
        let mut a = random_matrix(&mut rng, n, n, 1.5);
        // Uncontrollable block: lower-left zero, A22 shifted to be Hurwitz.
        for i in n1..n {
            for j in 0..n1 {
                a[(i, j)] = 0.0;
            }
        }
        let a22 = a.view((n1, n1), (n2, n2)).into_owned();
        let shift = saddle_lab::riccati::spectral_abscissa(&a22).unwrap() + 0.3;
        for i in n1..n {
            a[(i, i)] -= shift;
        }
        let mut b = random_matrix(&mut rng, n, m, 1.0);
        for i in n1..n {
            for j in 0..m {
                b[(i, j)] = 0.0;
            }
        }
        let t = random_matrix(&mut rng, n, n, 0.3) + DMatrix::identity(n, n);
        let tinv = t.clone().try_inverse().unwrap();
        let a = &t * a * &tinv;
        let b = &t * b;
        let d = random_matrix(&mut rng, n, 1, 0.5);
        let q = DMatrix::identity(n, n);
        let r = DMatrix::identity(m, m);
        let sol = care(&a, &b, &q, &r).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        check(&sol, "CARE (uncontrollable)", seed);
        worst = worst.max(sol.relative_residual);
        let gs = gamma_star(&a, &b, &d, &q, &r).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let sol = gare(&a, &b, &d, &q, &r, 1.5 * gs.gamma.max(1e-3))
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        check(&sol, "GARE (uncontrollable)", seed);
        worst = worst.max(sol.relative_residual);
    }
    println!("stabilizable/uncontrollable worst relative residual over 30 x 2: {worst:e}");
}
