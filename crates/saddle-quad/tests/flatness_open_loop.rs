//! Open-loop flight: the feed-forward `u_d` alone, fed to the plant's rigid-body model
//! (eqs 1, 3, 6, 7 in `saddle_quad::dynamics`, with drag, disturbances, gyroscopic torque,
//! motor lag and rotor limits off), keeps the vehicle on the reference. This is the
//! end-to-end check that the flatness map inverts the plant's dynamics.
//!
//! The feed-forward is evaluated at every RK4 stage time (not held over the step), so the
//! only departures from the reference are RK4's truncation and round-off.

use nalgebra::{Vector3, Vector4};
use saddle_core::integrate::Rk4;
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig, RigidState};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{
    Circle, FigureEight, FlatReference, PolynomialTrajectory, Smoothness, Waypoint, YawProfile,
};
use saddle_quad::vehicle::Vehicle;

/// Largest deviations from the reference seen during an open-loop flight.
#[derive(Debug, Default)]
struct Deviation {
    position: f64,
    attitude: f64,
    velocity: f64,
    body_rate: f64,
}

/// Flies `u_d(t)` open loop through the ideal plant of `vehicle` from the reference's own
/// initial state `[X_d(0); V_d(0)]` with RK4 at step `h` until `t_end`.
fn fly(reference: &impl FlatReference, vehicle: Vehicle, h: f64, t_end: f64) -> Deviation {
    let plant = Plant::new(vehicle, PlantConfig::ideal()).unwrap();
    let params = FlatnessParams::from_vehicle(&vehicle, DEFAULT_MAX_TILT).unwrap();
    let ff = FeedForward::new(reference, params);
    let none = Disturbance::none();
    let mut y: RigidState = ff.desired(0.0).unwrap().x;
    let mut rk4 = Rk4::new(&y);
    let steps = (t_end / h).round() as usize;
    let mut dev = Deviation::default();
    for k in 0..steps {
        let t = k as f64 * h;
        rk4.step(
            |s, ys, dys| {
                let u: Vector4<f64> = ff.desired(s).unwrap().u;
                *dys = plant.rigid_model(ys, &u, &none);
            },
            t,
            &mut y,
            h,
        );
        let e = y - ff.desired(t + h).unwrap().x;
        dev.position = dev.position.max(e.fixed_rows::<3>(0).norm());
        dev.attitude = dev.attitude.max(e.fixed_rows::<3>(3).amax());
        dev.velocity = dev.velocity.max(e.fixed_rows::<3>(6).norm());
        dev.body_rate = dev.body_rate.max(e.fixed_rows::<3>(9).amax());
    }
    dev
}

#[test]
fn desired_derivative_is_the_plants_right_hand_side() {
    // Eq. (11): V_d' = f(V_d) + g(V_d) u_d, with X_d' the kinematics: the plant's rigid model
    // evaluated at (x_d, u_d) reproduces xdot_d, with no integration involved. An algebraic
    // identity up to rounding: per block, 1e-13 of (1 + the block's magnitude) covers the
    // cancellation g - T/m in v' (terms ~10 m/s²) and the division by the inertia in Ω'.
    let mut f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap();
    f8.yaw.rate = -0.4;
    let w = [
        Waypoint::new(0.0, Vector3::new(0.0, 0.0, -2.0), 0.0),
        Waypoint::new(2.0, Vector3::new(3.0, 1.0, -3.5), 0.6),
        Waypoint::new(4.5, Vector3::new(4.0, 4.0, -3.0), 1.4),
    ];
    let snap = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    let refs: [&dyn FlatReference; 3] = [&Circle::paper(), &f8, &snap];
    for vehicle in [
        Vehicle::bebop2(),
        Vehicle::hummingbird(),
        Vehicle::crazyflie(),
    ] {
        let plant = Plant::new(vehicle, PlantConfig::ideal()).unwrap();
        let params = FlatnessParams::from_vehicle(&vehicle, DEFAULT_MAX_TILT).unwrap();
        for r in refs {
            let ff = FeedForward::new(r, params);
            for i in 0..40 {
                let t = 0.11 * i as f64;
                let d = ff.desired(t).unwrap();
                let rhs = plant.rigid_model(&d.x, &d.u, &Disturbance::none());
                for block in 0..4 {
                    let got = rhs.fixed_rows::<3>(3 * block);
                    let want = d.xdot.fixed_rows::<3>(3 * block);
                    let tol = 1e-13 * (1.0 + want.amax() + 9.81);
                    assert!(
                        (got - want).amax() <= tol,
                        "block {block} at t = {t}: plant {got} vs flatness {want}"
                    );
                }
            }
        }
    }
}

#[test]
fn paper_circle_is_flown_open_loop_within_a_micrometre() {
    // The acceptance figure: 1e-6 m over 60 s at h = 1 ms (measured: ~2e-12 m). Why it is
    // achievable: the exact solution of the plant driven by u_d is the reference itself, so
    // only RK4's truncation (~h⁵ times fifth derivatives of a motion at ω = 0.1 rad/s per
    // step: < 1e-15) and round-off (~1e-16 relative per step on O(10) states over 6e4
    // steps, integrated through the open-loop chain torque -> rate -> angle -> acceleration
    // -> position) separate them.
    let dev = fly(&Circle::paper(), Vehicle::bebop2(), 1e-3, 60.0);
    println!("paper circle, Bebop 2, 60 s, h = 1 ms: {dev:?}");
    assert!(dev.position <= 1e-6, "{dev:?}");
}

#[test]
fn aggressive_figure_eight_converges_at_fourth_order() {
    // On a motion with tilts near 18° and a turning heading (Hummingbird: unequal inertias,
    // so the gyroscopic coupling Ω x IΩ of eq. 7 matters), the open-loop deviation is RK4's
    // global error: O(h⁴), so halving h divides it by ~16. Accept 13..19, room for the
    // O(h⁵) remainder; a deviation that does not scale as h⁴ (a feed-forward bias, or an
    // input held over the step: O(h)) gives a ratio near 1 or 2.
    let mut f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap();
    f8.yaw = YawProfile {
        initial: 0.2,
        rate: 0.35,
    };
    let coarse = fly(&f8, Vehicle::hummingbird(), 8e-3, 10.0);
    let fine = fly(&f8, Vehicle::hummingbird(), 4e-3, 10.0);
    let ratio = coarse.position / fine.position;
    println!("figure eight: coarse {coarse:?}, fine {fine:?}, ratio {ratio}");
    assert!(ratio > 13.0 && ratio < 19.0, "ratio {ratio}");
    assert!(fine.position < 1e-4, "{fine:?}");
}

#[test]
fn min_snap_waypoints_are_flown_open_loop() {
    // A C^6 minimum-snap path with turning heading: the feed-forward needs snap and ψ'', and
    // both are continuous across knots, so RK4 keeps its order over the whole flight and a
    // 1 ms step keeps the vehicle within 1e-6 m over the 8 s (measured: ~3e-11 m).
    let w = [
        Waypoint::new(0.0, Vector3::new(0.0, 0.0, -2.0), 0.0),
        Waypoint::new(2.0, Vector3::new(3.0, 1.0, -3.5), 0.6),
        Waypoint::new(4.5, Vector3::new(4.0, 4.0, -3.0), 1.4),
        Waypoint::new(8.0, Vector3::new(0.0, 5.0, -2.0), 0.8),
    ];
    let p = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    let dev = fly(&p, Vehicle::bebop2(), 1e-3, 8.0);
    println!("min-snap, Bebop 2, 8 s, h = 1 ms: {dev:?}");
    assert!(dev.position <= 1e-6, "{dev:?}");
}
