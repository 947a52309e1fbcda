//! The unactuated value term (`saddle_quad::unactuated_value`): its gradient against central
//! differences, its gradient orthogonal to every input column of the hover game (so the
//! greedy pair cannot move), flat to third order at the reference, and its features the
//! linear regressors of its value.

use nalgebra::{Matrix3, SVector};
use proptest::prelude::*;
use saddle_core::basis::Basis;
use saddle_core::system::DynSystem;
use saddle_quad::dynamics::Plant;
use saddle_quad::error_system::{AdversaryMap, TrackingGame};
use saddle_quad::flatness::Desired;
use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

const YAW: f64 = core::f64::consts::FRAC_PI_8;
/// The mission envelope's half-widths of the position and attitude errors (m, rad).
const SCALES: [f64; 6] = [25.0, 25.0, 25.0, core::f64::consts::PI, 0.6283, 0.6283];

/// A term with every coefficient non-zero and of both signs.
fn term() -> UnactuatedValue {
    let c: Vec<f64> = (0..UNACTUATED_FEATURES)
        .map(|k| 0.5 + 0.1 * k as f64 * if k % 3 == 0 { -1.0 } else { 1.0 })
        .collect();
    UnactuatedValue::new(YAW, &SCALES, 0.04, 25.0, &c).unwrap()
}

fn value(t: &UnactuatedValue, e: &[f64; 12]) -> f64 {
    let mut p = [0.0];
    t.eval(e, &mut p);
    p[0]
}

/// Envelope-sized errors from 12 numbers in [-1, 1].
fn scaled(z: [f64; 12]) -> [f64; 12] {
    let hw = [
        25.0, 25.0, 25.0, 3.1, 0.62, 0.62, 5.0, 5.0, 5.0, 3.0, 3.0, 3.0,
    ];
    core::array::from_fn(|i| z[i] * hw[i])
}

fn unit() -> impl Strategy<Value = [f64; 12]> {
    proptest::array::uniform12(-1.0..1.0f64)
}

proptest! {
    /// Central differences at `h = 1e-6 max(1, |e_i|)` against the analytic gradient: the
    /// term's third derivatives are bounded by about its value over the squared scales
    /// (1 m, 0.6 rad), so truncation is `~1e-12 |ψ|` and rounding `ε |ψ| / h ~ 1e-10 |ψ|`;
    /// 1e-6 of `max(|ψ|, 1)` bounds both with room.
    #[test]
    fn gradient_matches_finite_differences(z in unit()) {
        let t = term();
        let e = scaled(z);
        let (v, grad) = t.value_and_gradient(&e);
        prop_assert!((v - value(&t, &e)).abs() <= 1e-12 * v.abs().max(1.0));
        for i in 0..12 {
            let h = 1e-6 * e[i].abs().max(1.0);
            let (mut ep, mut em) = (e, e);
            ep[i] += h;
            em[i] -= h;
            let fd = (value(&t, &ep) - value(&t, &em)) / (2.0 * h);
            prop_assert!(
                (grad[i] - fd).abs() <= 1e-6 * v.abs().max(1.0),
                "component {}: {} vs {}", i, grad[i], fd
            );
        }
    }

    /// At every state of the hover game (reference yaw π/8, level, at rest), `gᵀ∇ψ = 0`
    /// and `kᵀ∇ψ = 0` to rounding (1e-12 of `|∇ψ| / m`): the greedy operator and adversary
    /// (eqs 24-25) of `V̂ + ψ` are `V̂`'s.
    #[test]
    fn the_gradient_is_orthogonal_to_every_input_column(z in unit()) {
        let plant = Plant::bebop2();
        let game = TrackingGame::new(plant, AdversaryMap::Matched);
        let mut x = SVector::<f64, 12>::zeros();
        x[3] = YAW;
        let (s, c) = YAW.sin_cos();
        game.tracking_error().set_desired(&Desired {
            x,
            xdot: SVector::zeros(),
            u: plant.hover_input(),
            rotation: Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
        });
        let e = scaled(z);
        let (_, grad) = term().value_and_gradient(&e);
        let (mut f, mut g, mut k) = (vec![0.0; 12], vec![0.0; 48], vec![0.0; 48]);
        game.eval(&e, &mut f, &mut g, &mut k);
        let norm = grad.iter().map(|v| v * v).sum::<f64>().sqrt();
        for col in 0..4 {
            let gv: f64 = (0..12).map(|i| g[col * 12 + i] * grad[i]).sum();
            let kv: f64 = (0..12).map(|i| k[col * 12 + i] * grad[i]).sum();
            prop_assert!(gv.abs() <= 1e-12 * norm, "g column {}: {}", col, gv);
            prop_assert!(kv.abs() <= 1e-12 * norm, "k column {}: {}", col, kv);
        }
    }

    /// The features are the regressors of the value: `ψ = γ Σ c_k f_k`.
    #[test]
    fn the_value_is_linear_in_the_features(z in unit()) {
        let t = term();
        let e = scaled(z);
        let mut f = [0.0; UNACTUATED_FEATURES];
        let gate = t.regressors(&e, &mut f);
        let lin: f64 = t.coefficients().iter().zip(&f).map(|(c, v)| c * v).sum();
        let v = value(&t, &e);
        prop_assert!((gate * lin - v).abs() <= 1e-13 * v.abs().max(1.0));
    }
}

/// Flat to third order at the reference. Along one position or attitude error `a` the gate
/// is `γ ≈ s² = (a/(ℓ δ))⁴`, so `ψ = O(a⁴)`: its second difference at `h` falls as `h²`
/// (the ratio between `h = 1e-5 ℓ` and `1e-4 ℓ` is 1/100, asserted within [0.008, 0.012];
/// a quadratic term would give 1), and at `h = 1e-6 ℓ` it is `2 F h²/(ℓ δ)⁴ ≲ 1e-6`
/// (asserted below 1e-5). So the Hessian of `V̂ + ψ` at 0 is `V̂`'s. With the position and
/// attitude errors zero the term and its gradient are zero, whatever the velocity and rates.
#[test]
fn flat_at_the_reference() {
    let t = term();
    let second = |i: usize, h: f64| {
        let (mut ep, mut em) = ([0.0; 12], [0.0; 12]);
        ep[i] = h;
        em[i] = -h;
        (value(&t, &ep) - 2.0 * value(&t, &[0.0; 12]) + value(&t, &em)) / (h * h)
    };
    for (i, l) in SCALES.iter().enumerate() {
        let tiny = second(i, 1e-6 * l);
        assert!(tiny.abs() < 1e-5, "state {i}: {tiny:e}");
        let ratio = second(i, 1e-5 * l) / second(i, 1e-4 * l);
        assert!((0.008..=0.012).contains(&ratio), "state {i}: ratio {ratio}");
    }
    for i in 6..12 {
        assert_eq!(second(i, 0.1), 0.0, "state {i}");
    }
    let mut moving = [0.0; 12];
    moving[6..].copy_from_slice(&[3.0, -1.0, 2.0, 1.0, 0.5, -2.0]);
    let (v, grad) = t.value_and_gradient(&moving);
    assert_eq!(v, 0.0);
    assert!(grad.iter().all(|g| *g == 0.0));
}

/// The velocity along the thrust axis is invisible to the term: at a tilted, yawed state
/// adding any multiple of the body `z` axis to the velocity error changes `ψ` by rounding
/// only (1e-12 relative), while a velocity across it changes it.
#[test]
fn the_velocity_along_the_thrust_is_not_read() {
    let t = term();
    let mut e = scaled([
        0.3, -0.5, 0.2, 0.4, 0.5, -0.3, 0.1, 0.2, -0.1, 0.0, 0.0, 0.0,
    ]);
    let eta = nalgebra::Vector3::new(YAW + e[3], e[4], e[5]);
    let b = saddle_quad::kinematics::EulerTrig::new(&eta).body_z();
    let v0 = value(&t, &e);
    for a in [-4.0, 0.5, 3.0] {
        let mut along = e;
        for i in 0..3 {
            along[6 + i] += a * b[i];
        }
        let v = value(&t, &along);
        assert!((v - v0).abs() <= 1e-12 * v0.abs(), "{v} vs {v0}");
    }
    e[6] += 2.0;
    assert!((value(&t, &e) - v0).abs() > 1e-3 * v0.abs());
}

/// Bad parameters are typed errors naming what is wrong.
#[test]
fn bad_parameters_are_rejected() {
    let c = vec![0.0; UNACTUATED_FEATURES];
    assert!(UnactuatedValue::new(YAW, &SCALES, 0.04, 25.0, &c[1..]).is_err());
    let mut s = SCALES;
    s[2] = 0.0;
    let err = UnactuatedValue::new(YAW, &s, 0.04, 25.0, &c).unwrap_err();
    assert!(err.to_string().contains("scale"), "{err}");
    assert!(UnactuatedValue::new(YAW, &SCALES, -1.0, 25.0, &c).is_err());
    assert!(UnactuatedValue::new(YAW, &SCALES, 0.04, f64::NAN, &c).is_err());
    assert!(UnactuatedValue::new(f64::INFINITY, &SCALES, 0.04, 25.0, &c).is_err());
    let mut bad = c.clone();
    bad[7] = f64::NAN;
    assert!(UnactuatedValue::new(YAW, &SCALES, 0.04, 25.0, &bad).is_err());
}

/// A stored point's marked scratch keeps `∇ψ` there: both products from it have the bits of
/// the products from an unmarked scratch, at the point it was filled at and, refilled, at
/// another one; an unmarked scratch of any length keeps nothing.
#[test]
fn a_kept_gradient_gives_the_same_bits() {
    let t = term();
    let a = scaled([
        0.3, -0.5, 0.2, 0.4, 0.5, -0.3, 0.1, 0.2, -0.1, 0.3, -0.2, 0.1,
    ]);
    let b = scaled([
        -0.7, 0.1, 0.6, -0.2, 0.1, 0.4, -0.5, 0.3, 0.2, 0.0, 0.1, -0.3,
    ]);
    let v: Vec<f64> = (0..12).map(|i| 0.1 * i as f64 - 0.5).collect();
    let mut kept = vec![0.0; t.kept_scratch_len()];
    t.mark_kept(&mut kept);
    for x in [&a, &a, &b, &b, &a] {
        let (mut g1, mut g2) = ([0.0; 12], [0.0; 12]);
        t.jacobian_tr_mul(x, &[1.7], &mut g1, &mut kept);
        t.jacobian_tr_mul(x, &[1.7], &mut g2, &mut [0.0; 3]);
        assert_eq!(g1.map(f64::to_bits), g2.map(f64::to_bits));
        let (mut r1, mut r2) = ([0.0], [0.0]);
        t.jacobian_mul(x, &v, &mut r1, &mut kept);
        t.jacobian_mul(x, &v, &mut r2, &mut []);
        assert_eq!(r1[0].to_bits(), r2[0].to_bits());
    }
}
