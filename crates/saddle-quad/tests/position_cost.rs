//! The saturating position cost (`saddle_quad::controllers::position_cost`) and the game
//! state costs built on it: its value against the definition, its derivative against finite
//! differences, its Taylor terms at 0 and its slope far out, and the learned controller's
//! `Q(e)` with it.

use proptest::prelude::*;
use saddle_core::learner::StateCost;
use saddle_quad::controllers::learned::{LearnedGame, LearnedSettings, TiltBarrier};
use saddle_quad::controllers::position_cost::{
    pseudo_huber, pseudo_huber_derivative, PositionCost,
};
use saddle_quad::controllers::tilt_barrier::TiltBarrierCost;
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::DEFAULT_MAX_TILT;

/// `2c²(√(1 + (x/c)²) − 1)`, the textbook form, against the cancellation-free one the code
/// evaluates. Where `|x/c| >= 0.1` the textbook form loses at most `1/(x/c)² ≈ 100` ulps to
/// the subtraction, so 1e-13 relative bounds both roundings.
#[test]
fn value_matches_the_textbook_form() {
    for c in [0.3, 1.0, 5.0] {
        for x in [-40.0, -3.0, -0.5, 0.1 * c, 0.7, 2.0, 25.0] {
            let s: f64 = x / c;
            let want = 2.0 * c * c * ((1.0 + s * s).sqrt() - 1.0);
            let got = pseudo_huber(x, c);
            assert!(
                ((got - want) / want).abs() < 1e-13,
                "h_{c}({x}) = {got} vs {want}"
            );
        }
    }
}

/// `c = ∞` is the paper's quadratic cost bit for bit, and the quadratic state cost built
/// from it has the bits of `q Σ e_i² + B(e)`: a file or scenario without a position cost
/// flies and trains exactly as before.
#[test]
fn infinite_width_is_the_quadratic_bit_for_bit() {
    for x in [0.0, 1e-300, -3.7, 0.1, 25.0, 1e150] {
        assert_eq!(pseudo_huber(x, f64::INFINITY).to_bits(), (x * x).to_bits());
        assert_eq!(
            pseudo_huber_derivative(x, f64::INFINITY).to_bits(),
            (2.0 * x).to_bits()
        );
    }
    let cost = TiltBarrierCost::new(1.7, 10.0, DEFAULT_MAX_TILT).unwrap();
    let e = [
        0.3, -2.0, 11.0, 0.4, 0.2, -0.3, 0.5, 0.1, -0.2, 0.3, 0.2, -0.1,
    ];
    let sum: f64 = e.iter().map(|v| v * v).sum();
    assert_eq!(
        cost.q(&e).to_bits(),
        (1.7 * sum + cost.barrier_of(&e)).to_bits()
    );
}

/// Near 0, `h_c(x) = x² − x⁴/(4c²) + O(x⁶)` (so `h''(0) = 2`, the hover GARE is unchanged);
/// far out, `h_c(x) = 2c|x| − 2c² + c³/|x| + O(|x|⁻³)`. At `x = 1e-3 c` the first neglected
/// term is `x⁶/(8c⁴) ≈ 1.25e-13 x²`, at `x = 1e3 c` the next is `c⁵/(4|x|³) ≈ 2.5e-10 c²`;
/// the tolerances are those plus rounding.
#[test]
fn taylor_terms_at_zero_and_slope_far_out() {
    for c in [0.5f64, 1.0, 5.0] {
        let x = 1e-3 * c;
        let near = x * x - x.powi(4) / (4.0 * c * c);
        assert!((pseudo_huber(x, c) - near).abs() <= 1e-12 * x * x);
        let big = 1e3 * c;
        let far = 2.0 * c * big - 2.0 * c * c + c.powi(3) / big;
        assert!((pseudo_huber(big, c) - far).abs() <= 1e-9 * c * c);
        // The slope is bounded by 2c and tends to it.
        assert!(pseudo_huber_derivative(big, c) < 2.0 * c);
        assert!(pseudo_huber_derivative(big, c) > 2.0 * c * (1.0 - 1e-6));
    }
}

proptest! {
    /// The derivative against central differences at `h = 1e-6 max(1, |x|)`: truncation
    /// `h² h'''/6` (`|h'''| <= 3/c`) and rounding `ε h_c(x)/h` stay below 1e-6 of
    /// `max(1, |h'|)` for widths from 0.2 m up.
    #[test]
    fn derivative_matches_finite_differences(x in -50.0..50.0f64, c in 0.2..20.0f64) {
        let h = 1e-6 * x.abs().max(1.0);
        let fd = (pseudo_huber(x + h, c) - pseudo_huber(x - h, c)) / (2.0 * h);
        let d = pseudo_huber_derivative(x, c);
        prop_assert!((d - fd).abs() <= 1e-6 * d.abs().max(1.0), "{d} vs {fd}");
    }

    /// Even, non-negative, increasing in `|x|`, below the quadratic and, past `c`, below its
    /// tangent line `2c|x|`.
    #[test]
    fn shape(x in 0.0..100.0f64, dx in 1e-6..10.0f64, c in 0.1..10.0f64) {
        let (a, b) = (pseudo_huber(x, c), pseudo_huber(x + dx, c));
        prop_assert_eq!(a, pseudo_huber(-x, c));
        prop_assert!(a >= 0.0 && b > a);
        prop_assert!(a <= x * x);
        prop_assert!(a <= 2.0 * c * x);
    }
}

/// The state cost's gradient with a saturating position cost and the barrier, against
/// central differences (as for the barrier alone: 1e-6 relative at `h = 1e-6`).
#[test]
fn state_cost_gradient_matches_finite_differences() {
    let position = PositionCost::new([1.0, 1.0, 5.0]).unwrap();
    let c = TiltBarrierCost::paper().with_position(position);
    let e = [
        3.0, -20.0, 1.0, 0.4, 0.3, -0.5, 0.5, 0.1, -0.2, 0.3, 0.2, -0.1,
    ];
    let mut g = [0.0; 12];
    c.gradient(&e, &mut g);
    let h = 1e-6;
    for i in 0..12 {
        let (mut ep, mut em) = (e, e);
        ep[i] += h;
        em[i] -= h;
        let fd = (c.q(&ep) - c.q(&em)) / (2.0 * h);
        assert!(
            (g[i] - fd).abs() <= 1e-6 * fd.abs().max(1.0),
            "component {i}: {} vs {fd}",
            g[i]
        );
    }
    // Far along x the position part's slope is bounded by 2qc = 2.
    assert!(g[0] < 2.0 && g[1] > -2.0);
}

/// The learned controller's `Q(e)` with `position_cost`: the barrier cost with that
/// position part (the same arithmetic, so the same bits), with or without the barrier
/// (`ρ = 0` when only the position cost is set).
#[test]
fn the_learned_game_uses_the_position_cost() {
    let widths = [1.0, 2.0, f64::INFINITY];
    let mut e = [0.1; 12];
    e[0] = 12.0;
    e[1] = -4.0;
    e[2] = 3.0;
    e[4] = 0.3;
    let mut s = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0);
    s.q = 2.0;
    s.position_cost = PositionCost { widths };
    let only = LearnedGame::new(Plant::bebop2(), &s).unwrap();
    let want = TiltBarrierCost::new(2.0, 0.0, DEFAULT_MAX_TILT)
        .unwrap()
        .with_position(PositionCost::new(widths).unwrap());
    assert_eq!(only.problem().state_cost.q(&e), want.q(&e));
    s.tilt_barrier = Some(TiltBarrier {
        rho: 10.0,
        limit: DEFAULT_MAX_TILT,
    });
    let both = LearnedGame::new(Plant::bebop2(), &s).unwrap();
    let want = TiltBarrierCost::new(2.0, 10.0, DEFAULT_MAX_TILT)
        .unwrap()
        .with_position(PositionCost::new(widths).unwrap());
    assert_eq!(both.problem().state_cost.q(&e), want.q(&e));
    // 12 m along x costs 2 (2·1²(√145 − 1)) ≈ 44 instead of 288.
    let quadratic = 2.0 * (e.iter().map(|v| v * v).sum::<f64>());
    assert!(both.problem().state_cost.q(&e) < quadratic - 200.0);
}

/// A width that is not a positive normal number (or `∞`) is named, through the learned
/// controller's settings as `position_cost.widths[i]`.
#[test]
fn bad_widths_are_named() {
    for (w, i) in [
        ([0.0, 1.0, 1.0], 0),
        ([1.0, -2.0, 1.0], 1),
        ([1.0, 1.0, f64::NAN], 2),
        ([1.0, 1e-310, 1.0], 1),
    ] {
        let err = PositionCost::new(w).unwrap_err();
        assert_eq!(err.field, format!("widths[{i}]"));
        let mut s = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0);
        s.position_cost = PositionCost { widths: w };
        let err = LearnedGame::new(Plant::bebop2(), &s)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("position_cost.widths[{i}]")), "{err}");
    }
}
