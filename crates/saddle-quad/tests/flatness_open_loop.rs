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

/// The ideal plant plus linear and quadratic drag (N1, N2 of eqs 6-7).
fn with_drag() -> PlantConfig {
    PlantConfig {
        linear_drag: true,
        quadratic_drag: true,
        ..PlantConfig::ideal()
    }
}

/// Flies `u_d(t)` open loop through the ideal plant of `vehicle` from the reference's own
/// initial state `[X_d(0); V_d(0)]` with RK4 at step `h` until `t_end`.
fn fly(reference: &impl FlatReference, vehicle: Vehicle, h: f64, t_end: f64) -> Deviation {
    fly_with(reference, vehicle, PlantConfig::ideal(), h, t_end)
}

/// As [`fly`], through a plant with `config`; the feed-forward compensates drag when the
/// plant has it.
fn fly_with(
    reference: &impl FlatReference,
    vehicle: Vehicle,
    config: PlantConfig,
    h: f64,
    t_end: f64,
) -> Deviation {
    let plant = Plant::new(vehicle, config).unwrap();
    let mut params = FlatnessParams::from_vehicle(&vehicle, DEFAULT_MAX_TILT).unwrap();
    if config.linear_drag || config.quadratic_drag {
        let mut drag = vehicle.drag;
        if !config.linear_drag {
            drag.linear = [0.0; 3];
            drag.angular_linear = [0.0; 3];
        }
        if !config.quadratic_drag {
            drag.quadratic = [0.0; 3];
            drag.angular_quadratic = [0.0; 3];
        }
        params = params.with_drag(&drag).unwrap();
    }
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

/// The final position error of a flight through `config` fed the drag-free u_d.
fn fly_uncompensated(
    reference: &impl FlatReference,
    vehicle: Vehicle,
    config: PlantConfig,
    h: f64,
    t_end: f64,
) -> f64 {
    let plant = Plant::new(vehicle, config).unwrap();
    let ff = FeedForward::new(
        reference,
        FlatnessParams::from_vehicle(&vehicle, DEFAULT_MAX_TILT).unwrap(),
    );
    let none = Disturbance::none();
    let mut y: RigidState = ff.desired(0.0).unwrap().x;
    let mut rk4 = Rk4::new(&y);
    let steps = (t_end / h).round() as usize;
    for k in 0..steps {
        rk4.step(
            |s, ys, dys| *dys = plant.rigid_model(ys, &ff.desired(s).unwrap().u, &none),
            k as f64 * h,
            &mut y,
            h,
        );
    }
    (y - ff.desired(t_end).unwrap().x).fixed_rows::<3>(0).norm()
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
fn paper_circle_with_linear_drag_is_flown_open_loop_when_compensated() {
    // The Bebop 2 with its linear drag on (N1 = -D1 v / m, N2 = -D2 Ω): the drag-compensated
    // u_d keeps it on the circle within 1e-6 m over 60 s at h = 1 ms (measured: ~1e-12 m),
    // for the same reasons as without drag (the drag is smooth in v). Without the
    // compensation the same flight drifts off by metres (measured: ~10 m): the compensation
    // is doing the work.
    let linear = PlantConfig {
        linear_drag: true,
        ..PlantConfig::ideal()
    };
    let dev = fly_with(&Circle::paper(), Vehicle::bebop2(), linear, 1e-3, 60.0);
    println!("paper circle, linear drag, compensated: {dev:?}");
    assert!(dev.position <= 1e-6, "{dev:?}");
    let off = fly_uncompensated(&Circle::paper(), Vehicle::bebop2(), linear, 1e-3, 60.0);
    println!("paper circle, linear drag, uncompensated: {off} m");
    assert!(off > 1.0, "{off}");
}

#[test]
fn quadratic_drag_costs_an_order_at_velocity_sign_changes() {
    // Quadratic drag q |v| v is only C^1 in v, so the compensated torque jumps where a
    // velocity component changes sign; a fixed-step RK4 step that straddles such an instant
    // makes an O(h) error there. On the paper's circle v_x = 0 at t = 0 (a step boundary,
    // where the map takes the forward one-sided value: exact) and v_y = 0 first at
    // t = 5π ≈ 15.7 s (inside a step). Hence: within 1e-6 m over the first 10 s (measured
    // ~1e-13 m), and over 60 s a first-order error (halving h roughly halves it: accept a
    // ratio in 1.5..3.5; an h⁴ error would give ~16) below 1e-4 m at h = 1 ms (measured
    // ~2e-5 m). That is the model's non-smoothness, not the map's: the exact identity
    // `desired_derivative_is_the_plants_right_hand_side` holds with quadratic drag on.
    let first = fly_with(&Circle::paper(), Vehicle::bebop2(), with_drag(), 1e-3, 10.0);
    assert!(first.position <= 1e-6, "{first:?}");
    let coarse = fly_with(&Circle::paper(), Vehicle::bebop2(), with_drag(), 2e-3, 60.0);
    let fine = fly_with(&Circle::paper(), Vehicle::bebop2(), with_drag(), 1e-3, 60.0);
    let ratio = coarse.position / fine.position;
    println!(
        "quadratic drag: 10 s {first:?}; 60 s coarse {coarse:?}, fine {fine:?}, ratio {ratio}"
    );
    assert!(ratio > 1.5 && ratio < 3.5, "ratio {ratio}");
    assert!(fine.position <= 1e-4, "{fine:?}");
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
