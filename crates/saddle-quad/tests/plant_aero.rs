//! The RotorPy-form aerodynamic terms and the spin-up torque against known answers: hub
//! geometry against the mixer of eq. (8), closed forms of the rotor drag, lift and parasitic
//! drag loads, the presets' `D1` as the rotor drag's hover Jacobian, and the angular momentum of
//! body plus rotors.

use proptest::prelude::*;
use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::dynamics::aero::{body_loads, hub_positions, AeroTerms};
use saddle_quad::dynamics::state::{self, PlantState};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig, PlantError};
use saddle_quad::kinematics::EulerTrig;
use saddle_quad::mixer::Mixer;
use saddle_quad::vehicle::{Aero, Vehicle};

const ALL: AeroTerms = AeroTerms {
    rotor_drag: true,
    translational_lift: true,
    body_drag: true,
};

proptest! {
    /// Thrusts `T_i` along `-e3` at the hubs give the roll and pitch torques of the mixer
    /// (eq. 8): the hub positions are the mixer's geometry. Tolerance: a few ulps of `l T`.
    #[test]
    fn hub_positions_reproduce_the_mixer(t in prop::array::uniform4(0.0f64..5.0)) {
        let veh = Vehicle::hummingbird();
        let mixer = Mixer::new(&veh);
        let hubs = hub_positions(veh.moment_arm());
        let tau: Vector3<f64> = (0..4).map(|i| hubs[i].cross(&Vector3::new(0.0, 0.0, -t[i]))).sum();
        let w = mixer.wrench(&Vector4::from(t));
        prop_assert!((tau[0] - w[1]).abs() < 1e-14 && (tau[1] - w[2]).abs() < 1e-14);
        prop_assert_eq!(tau[2], 0.0);
    }

    /// Parasitic drag with an isotropic `C_D = c` is `-c ‖v‖ v` in any frame, so the plant's
    /// inertial acceleration from it is `-c ‖v‖ v / m` at every attitude.
    #[test]
    fn isotropic_body_drag_is_frame_free(
        e in prop::array::uniform3(-1.2f64..1.2),
        v in prop::array::uniform3(-8.0f64..8.0),
    ) {
        let c = 0.02;
        let veh = Vehicle { aero: Aero { body_drag: [c; 3], ..Aero::ZERO }, ..Vehicle::bebop2() };
        let cfg = PlantConfig { body_drag: true, ..PlantConfig::ideal() };
        let plant = Plant::new(veh, cfg).unwrap();
        let v = Vector3::from(v);
        let r = state::rigid_state(&Vector3::zeros(), &Vector3::from(e), &v, &Vector3::zeros());
        let s = state::plant_state(&r, &Vector4::zeros());
        let u = Vector4::zeros();
        let base = Plant::new(veh, PlantConfig::ideal()).unwrap();
        let dv = state::velocity(&plant.derivative(&s, &u, &Disturbance::none()))
            - state::velocity(&base.derivative(&s, &u, &Disturbance::none()));
        let want = v * (-c * v.norm() / veh.mass);
        prop_assert!((dv - want).amax() < 1e-13 * (1.0 + want.amax()), "{dv} vs {want}");
    }
}

/// Pure translation at body airspeed `v_b`, all rotors at `ω`: every hub sees `v_b`, so
/// `F = -4 ω K v_b - 4 k_h (v_x² + v_y²) e3 - ‖v_b‖ C_D v_b` and the hub moments cancel
/// (`Σ r_i = 0`). Pure yaw rate `r`, no airspeed: hub `i` sees `r (-y_i, x_i, 0)`, the in-plane
/// drag gives the yaw moment `-4 ω k_d L² r` (`x_i² + y_i² = L²`) and the lift `k_h r² L²` per
/// rotor, no net roll or pitch moment.
#[test]
fn loads_match_their_closed_forms() {
    let veh = Vehicle::hummingbird();
    let a = veh.aero;
    let hubs = hub_positions(veh.moment_arm());
    let w = 500.0;
    let speeds = Vector4::repeat(w);
    let k = Vector3::from(a.rotor_drag);
    let cd = Vector3::from(a.body_drag);
    let vb = Vector3::new(3.0, -2.0, 1.5);
    let (f, tau) = body_loads(&a, ALL, &hubs, &vb, &Vector3::zeros(), &speeds);
    let lift = 4.0 * a.translational_lift * (vb[0] * vb[0] + vb[1] * vb[1]);
    let want =
        -k.component_mul(&vb) * (4.0 * w) - Vector3::z() * lift - cd.component_mul(&vb) * vb.norm();
    assert!((f - want).amax() < 1e-14, "{f} vs {want}");
    assert!(tau.amax() < 1e-15, "{tau}");

    let r = 2.0;
    let l2 = veh.arm * veh.arm;
    let (f, tau) = body_loads(
        &a,
        ALL,
        &hubs,
        &Vector3::zeros(),
        &Vector3::new(0.0, 0.0, r),
        &speeds,
    );
    let want_tau_z = -4.0 * w * k[0] * l2 * r;
    assert!((tau[2] - want_tau_z).abs() < 1e-15, "{tau}");
    assert!(tau[0].abs() < 1e-16 && tau[1].abs() < 1e-16, "{tau}");
    let want_fz = -4.0 * a.translational_lift * r * r * l2;
    assert!((f[2] - want_fz).abs() < 1e-16 && f[0].abs() < 1e-16 && f[1].abs() < 1e-16);
}

/// The presets' linear drag `D1` is the rotor drag's Jacobian at hover,
/// `∂F/∂v_b = -4 ω_h diag(k_d, k_d, k_z)`, which is why the linearization can omit the rotor
/// drag (DESIGN.md). Hover speed `sqrt(m g / (4 k_f))`; tolerance: rounding.
#[test]
fn preset_linear_drag_is_the_rotor_drag_hover_jacobian() {
    for v in [
        Vehicle::bebop2(),
        Vehicle::hummingbird(),
        Vehicle::crazyflie(),
    ] {
        let wh = (v.mass * v.gravity / (4.0 * v.thrust_coeff)).sqrt();
        for i in 0..3 {
            let want = 4.0 * wh * v.aero.rotor_drag[i];
            assert!(
                (v.drag.linear[i] - want).abs() <= 1e-15 * (1.0 + want),
                "{i}: {} vs {want}",
                v.drag.linear[i]
            );
        }
    }
}

/// The switches are off by default and the RotorPy-form terms then leave the derivative
/// bit-identical; with them on and no airspeed or rotor acceleration they add exactly nothing
/// at hover.
#[test]
fn terms_are_off_by_default_and_vanish_at_hover() {
    let d = PlantConfig::default();
    assert!(!(d.rotor_drag || d.translational_lift || d.body_drag || d.spin_up_torque));
    let on = PlantConfig {
        rotor_drag: true,
        translational_lift: true,
        body_drag: true,
        spin_up_torque: true,
        motor_lag: true,
        ..PlantConfig::default()
    };
    let plant = Plant::new(Vehicle::bebop2(), on).unwrap();
    let s = plant.hover_state(&Vector3::new(0.0, 0.0, -5.0), 0.4);
    let ds = plant.derivative(&s, &plant.hover_input(), &Disturbance::none());
    assert!(ds.amax() < 1e-15, "{ds}");
}

/// Without the motor lag the rotor speeds jump with the command, so the spin-up torque is
/// refused rather than silently zero.
#[test]
fn spin_up_torque_needs_the_motor_lag() {
    let cfg = PlantConfig {
        spin_up_torque: true,
        motor_lag: false,
        ..PlantConfig::default()
    };
    match Plant::new(Vehicle::bebop2(), cfg) {
        Err(PlantError::Config(e)) => assert_eq!(e.field, "spin_up_torque"),
        other => panic!("{other:?}"),
    }
    let lagged = PlantConfig {
        motor_lag: true,
        ..cfg
    };
    assert!(Plant::new(Vehicle::bebop2(), lagged).is_ok());
}

/// Total angular momentum `L = R (𝕀Ω + J_r σ e3)` of body plus rotors, tumbling, while the
/// rotor pairs (1, 3) and (2, 4) spin up and down against each other through the motor lag.
/// With the pairs at equal speeds the thrusts cancel in roll and pitch, and a moment constant
/// of 1e-15 m makes the aerodynamic yaw torque 1e-15 N m, so no external torque acts and `L`
/// is constant. Measured relative drift of `|L|` (4.9e-3 N m s) over 1 s: 2.9e-11 at RK4 step
/// h = 1 ms, 5.0e-12 at 0.1 ms, 9.0e-12 at 0.05 ms (`cargo test -p saddle-quad --test
/// plant_aero -- --nocapture`, h edited): no h⁴ trend, so rounding; tolerance 1e-10 relative.
/// Without the spin-up torque `L` drifts by about `J_r Δσ = 1e-5 · 600 = 6e-3` N m s (measured
/// 6.0e-3), which the test also asserts.
#[test]
fn body_and_rotor_angular_momentum_is_conserved() {
    let veh = Vehicle {
        moment_coeff: 1e-15,
        ..Vehicle::bebop2()
    };
    let on = PlantConfig {
        gyroscopic: true,
        spin_up_torque: true,
        motor_lag: true,
        ..PlantConfig::ideal()
    };
    let momentum = |s: &PlantState| {
        let inertia = Vector3::from(veh.inertia);
        let om = state::body_rates(s);
        let sigma = saddle_quad::dynamics::spin_sum(&state::rotor_speeds(s));
        let h_body = inertia.component_mul(&om) + Vector3::z() * (veh.rotor_inertia * sigma);
        EulerTrig::new(&state::euler(s)).rotation() * h_body
    };
    let fly = |cfg: PlantConfig| {
        let plant = Plant::new(veh, cfg).unwrap();
        let (a, b) = (300.0, 450.0);
        let r = state::rigid_state(
            &Vector3::zeros(),
            &Vector3::new(0.3, 0.2, -0.1),
            &Vector3::zeros(),
            &Vector3::new(0.6, -0.4, 0.9),
        );
        let mut s = state::plant_state(&r, &Vector4::new(a, b, a, b));
        let kf = veh.thrust_coeff;
        // Pairs swap speeds: σ goes from 2(a - b) to 2(b - a).
        let u = plant
            .mixer()
            .wrench(&Vector4::new(b, a, b, a).map(|w| kf * w * w));
        let l0 = momentum(&s);
        let mut rk4 = Rk4::new(&s);
        let h = 1e-4;
        for k in 0..10_000 {
            plant
                .step_rk4(&mut rk4, k as f64 * h, &mut s, &u, &Disturbance::none(), h)
                .unwrap();
        }
        (l0, momentum(&s), s)
    };
    let (l0, l1, s) = fly(on);
    let sigma = saddle_quad::dynamics::spin_sum(&state::rotor_speeds(&s));
    assert!(sigma > 290.0, "the rotors swapped: σ = {sigma}");
    let drift = (l1 - l0).norm() / l0.norm();
    println!("spin-up on: |L| = {}, relative drift {drift:e}", l0.norm());
    assert!(drift < 1e-10, "{l0} -> {l1}");

    let (l0, l1, _) = fly(PlantConfig {
        spin_up_torque: false,
        ..on
    });
    let drift = (l1 - l0).norm();
    println!("spin-up off: drift {drift:e} N m s");
    assert!(drift > 1e-3, "{l0} -> {l1}");
}
