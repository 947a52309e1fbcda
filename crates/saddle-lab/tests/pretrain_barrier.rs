//! The tilt barrier in the game's state cost (`saddle_quad::controllers::tilt_barrier`).

use saddle_core::learner::StateCost;
use saddle_quad::controllers::tilt_barrier::TiltBarrierCost;
use saddle_quad::flatness::DEFAULT_MAX_TILT;

fn cost() -> TiltBarrierCost {
    TiltBarrierCost::paper()
}

/// The value at a pitch error `a` is `q a² + ρ(-ln(1 - a²/k²) - a²/k²)`, written here from
/// the definition with `ln` (the code uses `log1p`); 1e-12 relative allows the two roundings.
#[test]
fn value_matches_the_definition() {
    let c = cost();
    let k = DEFAULT_MAX_TILT;
    for a in [0.05, 0.2, 0.5, 0.65] {
        let mut e = [0.0; 12];
        e[4] = a;
        e[0] = 2.0;
        let s = a * a / (k * k);
        let want = 4.0 + a * a + c.rho * (-(1.0 - s).ln() - s);
        assert!(((c.q(&e) - want) / want).abs() < 1e-12, "a = {a}");
    }
}

/// Flat to fourth order: `b(a) = ρ s²/2 + O(s³)` with `s = a²/k²`. At `a = 1e-3` the
/// barrier is `ρ a²/(2k⁴) ≈ 2e-5` of the quadratic cost `a²` (asserted below 1e-4), and the
/// second difference at `h = 1e-5` is `ρ h²/k⁴ ≈ 4e-9` (asserted below 1e-8), where the
/// un-flattened Tee-Ge-Tay barrier would give `2ρ/k² ≈ 41`: the Hessian of `Q` at 0 is
/// `2q I` and the hover GARE is unchanged.
#[test]
fn barrier_is_flat_to_fourth_order_at_zero() {
    let c = cost();
    let a = 1e-3;
    let b = c.barrier(a);
    assert!(b > 0.0 && b < 1e-4 * a * a, "b(1e-3) = {b:e}");
    let h = 1e-5;
    let second = (c.barrier(h) - 2.0 * c.barrier(0.0) + c.barrier(-h)) / (h * h);
    assert!(second.abs() < 1e-8, "second difference {second:e}");
    let k = DEFAULT_MAX_TILT;
    let s = a * a / (k * k);
    // Leading term ρ s²/2, next order relative 2s/3 (plus rounding).
    assert!((b / (c.rho * s * s / 2.0) - 1.0).abs() < s);
}

/// Even, non-decreasing in |a| on a fine grid, finite inside and infinite at the limit.
#[test]
fn barrier_is_monotone_finite_inside_and_infinite_at_the_limit() {
    let c = cost();
    let k = c.limit;
    let mut prev = 0.0;
    for i in 0..=999 {
        let a = k * i as f64 / 1000.0;
        let b = c.barrier(a);
        assert!(b.is_finite(), "finite at {a}");
        assert_eq!(b, c.barrier(-a), "even at {a}");
        assert!(b >= prev, "monotone at {a}");
        prev = b;
    }
    assert!(c.barrier(k * (1.0 - 1e-9)) > 100.0);
    assert_eq!(c.barrier(k), f64::INFINITY);
    assert_eq!(c.barrier(-1.1 * k), f64::INFINITY);
    let mut e = [0.0; 12];
    e[5] = k;
    assert_eq!(c.q(&e), f64::INFINITY);
}

/// The analytic gradient against central differences at 1e-6: truncation `h² b'''/6` and
/// rounding `ε b / h` are both below 1e-6 relative where `b` is moderate (up to 0.95 k).
#[test]
fn gradient_matches_finite_differences() {
    let c = cost();
    let h = 1e-6;
    let mut e = [
        0.3, -2.0, 1.0, 0.4, 0.0, 0.0, 0.5, 0.1, -0.2, 0.3, 0.2, -0.1,
    ];
    for (th, ph) in [(0.1, -0.2), (0.5, 0.3), (-0.6, 0.66)] {
        e[4] = th;
        e[5] = ph;
        let mut g = [0.0; 12];
        c.gradient(&e, &mut g);
        for i in 0..12 {
            let (mut ep, mut em) = (e, e);
            ep[i] += h;
            em[i] -= h;
            let fd = (c.q(&ep) - c.q(&em)) / (2.0 * h);
            assert!(
                (g[i] - fd).abs() <= 1e-6 * fd.abs().max(1.0),
                "component {i} at ({th}, {ph}): {} vs {fd}",
                g[i]
            );
        }
    }
}

/// Bad parameters are rejected and named.
#[test]
fn bad_parameters_are_named() {
    for (q, rho, limit, field) in [
        (0.0, 1.0, 0.5, "q"),
        (1.0, -1.0, 0.5, "rho"),
        (1.0, 1.0, 2.0, "limit"),
        (1.0, f64::NAN, 0.5, "rho"),
    ] {
        let err = TiltBarrierCost::new(q, rho, limit).unwrap_err().to_string();
        assert!(err.contains(&format!("`{field}`")), "{err}");
    }
    // Through the pre-training configuration the error names the configuration's key.
    let mut game =
        saddle_lab::pretrain::PretrainGame::paper(&saddle_quad::dynamics::Plant::bebop2());
    game.barrier_rho = -1.0;
    assert_eq!(game.state_cost().unwrap_err().field, "game.barrier_rho");
    game.barrier_rho = 1.0;
    game.tilt_limit = 2.0;
    assert_eq!(game.state_cost().unwrap_err().field, "game.tilt_limit");
}
