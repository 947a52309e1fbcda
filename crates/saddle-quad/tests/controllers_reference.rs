//! Properties of the baseline controllers that hold without a closed loop:
//! - on the reference (measured state = desired state) each returns exactly the feed-forward
//!   `u_d` of eq. (11): the feedback terms vanish and the model terms (gravity, drag, `Ω × 𝕀Ω`)
//!   reproduce the flatness map's inverse dynamics;
//! - the linear law's deviation `u_o` stays inside its per-channel bounds for any state;
//! - the commanded attitude's body z axis is along the thrust vector it came from.

use nalgebra::{SMatrix, Vector3};
use proptest::prelude::*;
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::linear::{LinearConfig, LinearFeedback, Saturation};
use saddle_quad::controllers::pid::{PidController, PidGains};
use saddle_quad::controllers::se3::{attitude_from_thrust_direction, Se3Controller, Se3Gains};
use saddle_quad::dynamics::state::{self, RigidState};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{Circle, FigureEight};
use saddle_quad::vehicle::Vehicle;

fn gain() -> SMatrix<f64, 4, 12> {
    // A dense arbitrary gain with an invertible torque-by-angle block (diagonally dominant).
    SMatrix::<f64, 4, 12>::from_fn(|i, j| {
        let base = ((i * 12 + j) as f64 * 0.37).sin();
        if i > 0 && j == 2 + i {
            base + 5.0
        } else {
            base
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Linear: exact (`-K·0 = 0`, `tanh 0 = 0`); SE(3) and PID: the same sums in a different
    /// order, so rounding of the torques (~1e-2 N m terms): 1e-12 absolute is ~1e4 ulps of
    /// margin, while any missing model term (drag ~4e-4 N m at 0.1 rad/s) is far above it.
    #[test]
    fn on_the_reference_every_controller_returns_the_feed_forward(
        t in 0.0..100.0f64,
        // The figure eight (4 m x 2 m at 0.5 rad/s) needs at most ~2.2 m/s² (tilt below 13°),
        // inside every cap.
        eight in any::<bool>(),
    ) {
        let v = Vehicle::bebop2();
        let params = FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
            .unwrap()
            .with_drag(&v.drag)
            .unwrap();
        let desired = if eight {
            FeedForward::new(
                FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.5, 0.2).unwrap(),
                params,
            )
            .desired(t)
            .unwrap()
        } else {
            FeedForward::new(Circle::paper(), params).desired(t).unwrap()
        };
        let mut lin = LinearFeedback::new("lin", gain(), &LinearConfig::for_vehicle(&v)).unwrap();
        let mut se3 = Se3Controller::new(&v, Se3Gains::for_vehicle(&v)).unwrap();
        let mut pid = PidController::new(&v, PidGains::for_vehicle(&v)).unwrap();
        let input = ControlInput { t, dt: 2e-3, measured: &desired.x, desired: &desired };
        let out = lin.control(&input);
        prop_assert_eq!(out.u, desired.u);
        prop_assert!(out.u_o.iter().all(|x| *x == 0.0));
        for c in [&mut se3 as &mut dyn Controller, &mut pid] {
            let out = c.control(&input);
            prop_assert!((out.u - desired.u).amax() < 1e-12, "{}: {} vs {}", c.name(), out.u, desired.u);
        }
    }

    /// `|u_o,i| <= ū_i` for any state (tanh: strictly inside; clamp: on or inside).
    #[test]
    fn linear_deviation_respects_the_bounds(
        x in prop::array::uniform12(-50.0..50.0f64),
        clamp in any::<bool>(),
    ) {
        let v = Vehicle::bebop2();
        let mut cfg = LinearConfig::for_vehicle(&v);
        cfg.saturation = if clamp { Saturation::Clamp } else { Saturation::Tanh };
        let mut lin = LinearFeedback::new("lin", gain() * 100.0, &cfg).unwrap();
        let desired = FeedForward::new(
            Circle::paper(),
            FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT).unwrap(),
        )
        .desired(1.0)
        .unwrap();
        let mut measured = RigidState::from_column_slice(&x);
        measured[state::THETA] = measured[state::THETA].clamp(-1.4, 1.4);
        let out = lin.control(&ControlInput { t: 1.0, dt: 2e-3, measured: &measured, desired: &desired });
        for i in 0..4 {
            prop_assert!(out.u_o[i].abs() <= cfg.bounds[i], "{}", out.u_o);
            prop_assert_eq!(out.u[i], desired.u[i] + out.u_o[i]);
        }
    }

    /// `R(ψ, θ, φ) e3 = t / |t|` for the attitude built from a thrust vector, and the ZYX yaw of
    /// that attitude is `ψ` (rounding: 1e-12 on unit vectors and angles).
    #[test]
    fn commanded_attitude_points_along_the_thrust(
        tx in -8.0..8.0f64, ty in -8.0..8.0f64, tz in 0.5..20.0f64, psi in -3.1..3.1f64,
    ) {
        let t = Vector3::new(tx, ty, tz);
        let r = attitude_from_thrust_direction(&t, psi);
        prop_assert!((r.column(2) - t.normalize()).amax() < 1e-12);
        prop_assert!((r.transpose() * r - nalgebra::Matrix3::identity()).amax() < 1e-12);
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        prop_assert!((yaw - psi).abs() < 1e-12, "{yaw} vs {psi}");
    }
}
