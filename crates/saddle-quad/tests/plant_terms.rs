//! Each switchable term of eqs (6)-(7) against an analytic solution or a conservation law:
//! drag decays, gyroscopic torque (energy and angular momentum conserved), disturbances and
//! their bound, and the control-affine view.

use proptest::prelude::*;
use saddle_core::integrate::Rk4;
use saddle_core::math::{SVector, Vector3, Vector4};
use saddle_core::system::ControlAffine;
use saddle_quad::dynamics::state::{self, RigidState};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::kinematics::rotation;
use saddle_quad::vehicle::{Drag, Vehicle};

fn drag_vehicle(drag: Drag) -> Vehicle {
    Vehicle {
        drag,
        ..Vehicle::bebop2()
    }
}

fn run(
    plant: &Plant,
    s: &mut saddle_quad::dynamics::PlantState,
    u: &Vector4<f64>,
    h: f64,
    n: usize,
) {
    let mut rk4 = Rk4::new(s);
    for k in 0..n {
        plant
            .step_rk4(&mut rk4, k as f64 * h, s, u, &Disturbance::none(), h)
            .unwrap();
    }
}

/// Level flight at hover thrust with linear drag only: `v_x = v0 e^{-λt}`, `λ = D1x/m`, and
/// `x = v0 (1 - e^{-λt})/λ`. RK4's global error for this linear ODE is about
/// `t λ (hλ)^4 / 120 ≈ 2e-15` of `v0` (h = 1 ms, λ = 0.4 /s, t = 2 s): the tolerance 1e-12 is
/// rounding-dominated.
#[test]
fn linear_drag_decays_exponentially() {
    let veh = drag_vehicle(Drag {
        linear: [0.2, 0.0, 0.0],
        ..Drag::ZERO
    });
    let cfg = PlantConfig {
        quadratic_drag: false,
        gyroscopic: false,
        ..PlantConfig::default()
    };
    let plant = Plant::new(veh, cfg).unwrap();
    let mut s = plant.hover_state(&Vector3::zeros(), 0.0);
    let v0 = 2.0;
    s[state::VEL] = v0;
    run(&plant, &mut s, &plant.hover_input(), 1e-3, 2000);
    let lam = 0.2 / veh.mass;
    let t = 2.0;
    assert!((s[state::VEL] - v0 * (-lam * t).exp()).abs() < 1e-12);
    assert!((s[0] - v0 * (1.0 - (-lam * t).exp()) / lam).abs() < 1e-12);
    assert_eq!(
        (s[1], s[2], s[state::VEL + 1], s[state::VEL + 2]),
        (0.0, 0.0, 0.0, 0.0)
    );
}

/// Quadratic drag only: `v = v0 / (1 + c v0 t / m)`, `x = (m/c) ln(1 + c v0 t / m)`; the
/// solution is smooth with rate `c v0/m = 0.2 /s`, so RK4 at h = 1 ms is exact to rounding;
/// tolerance 1e-12. Also along -y to pin that the drag opposes the motion (|v| v).
#[test]
fn quadratic_drag_matches_the_analytic_solution() {
    let c = 0.05;
    let veh = drag_vehicle(Drag {
        quadratic: [0.0, c, 0.0],
        ..Drag::ZERO
    });
    let cfg = PlantConfig {
        linear_drag: false,
        gyroscopic: false,
        ..PlantConfig::default()
    };
    let plant = Plant::new(veh, cfg).unwrap();
    let mut s = plant.hover_state(&Vector3::zeros(), 0.0);
    let v0 = -2.0;
    s[state::VEL + 1] = v0;
    run(&plant, &mut s, &plant.hover_input(), 1e-3, 2000);
    let (m, t) = (veh.mass, 2.0);
    let a = c * v0.abs() / m;
    assert!((s[state::VEL + 1] - v0 / (1.0 + a * t)).abs() < 1e-12);
    assert!((s[1] - v0.signum() * (m / c) * (1.0 + a * t).ln()).abs() < 1e-12);
}

/// A pure yaw spin at level attitude keeps `Ω × 𝕀Ω = 0` and `Ω × e3 = 0`, so with linear and
/// quadratic rotational drag `I_z r' = -(D r + Dq |r| r)`:
/// `r(t) = r0 a e^{-at} / (a + b r0 (1 - e^{-at}))` with `a = D/I_z`, `b = Dq/I_z`.
/// Rates 0.1 and 0.4 /s at h = 1 ms: rounding-dominated, tolerance 1e-12.
#[test]
fn rotational_drag_slows_a_yaw_spin() {
    let (dl, dq) = (0.00078, 0.00156);
    let veh = drag_vehicle(Drag {
        angular_linear: [0.0, 0.0, dl],
        angular_quadratic: [0.0, 0.0, dq],
        ..Drag::ZERO
    });
    let plant = Plant::new(veh, PlantConfig::default()).unwrap();
    let mut s = plant.hover_state(&Vector3::zeros(), 0.0);
    let r0 = 2.0;
    s[state::OMEGA + 2] = r0;
    run(&plant, &mut s, &plant.hover_input(), 1e-3, 2000);
    let iz = veh.inertia[2];
    let (a, b, t) = (dl / iz, dq / iz, 2.0);
    let e = (-a * t).exp();
    let r = r0 * a * e / (a + b * r0 * (1.0 - e));
    assert!(
        (s[state::OMEGA + 2] - r).abs() < 1e-12,
        "{} vs {r}",
        s[state::OMEGA + 2]
    );
    // ψ' = r at level attitude: ψ = ∫ r = (1/b) ln(1 + b r0 (1 - e^{-at}) / a).
    let psi = (1.0 + b * r0 * (1.0 - e) / a).ln() / b;
    assert!((s[state::PSI] - psi).abs() < 1e-12);
}

/// With spinning rotors (`σ = ω1 - ω2 + ω3 - ω4 ≠ 0`), no torque and no drag, the body plus
/// rotors conserve kinetic energy `½ Ωᵀ𝕀Ω` (G_a ⊥ Ω) and inertial angular momentum
/// `R (𝕀Ω + J_r σ e3)`. This pins the sign of `G_a` against the rotor angular momentum of
/// [`saddle_quad::mixer::SPIN`]. RK4 with h = 1 ms on motions of a few rad/s: relative error
/// about `t (hω)^4 ~ 1e-10`; tolerance 1e-8 (a wrong sign gives O(1) drift).
#[test]
fn gyroscopic_torque_conserves_energy_and_angular_momentum() {
    let veh = Vehicle::bebop2();
    let plant = Plant::new(veh, PlantConfig::ideal()).unwrap();
    let plant = Plant::new(
        veh,
        PlantConfig {
            gyroscopic: true,
            ..*plant.config()
        },
    )
    .unwrap();
    let sigma = 800.0; // rad/s: J_r σ = 8e-3, comparable to 𝕀Ω
    let inertia = Vector3::from(veh.inertia);
    let h_rotor = Vector3::new(0.0, 0.0, veh.rotor_inertia * sigma);
    let energy = |s: &RigidState| {
        let om = state::body_rates(s);
        0.5 * om.component_mul(&inertia).dot(&om)
    };
    let momentum = |s: &RigidState| {
        let om = state::body_rates(s);
        rotation(&state::euler(s)) * (om.component_mul(&inertia) + h_rotor)
    };
    let mut s = state::rigid_state(
        &Vector3::zeros(),
        &Vector3::new(0.2, 0.1, -0.1),
        &Vector3::zeros(),
        &Vector3::new(0.6, -0.4, 1.5),
    );
    let (e0, l0) = (energy(&s), momentum(&s));
    let mut rk4 = Rk4::new(&s);
    let wrench = Vector4::zeros();
    let none = Disturbance::none();
    let mut max_theta: f64 = 0.0;
    for k in 0..2000 {
        rk4.step(
            |_, y, dy| *dy = plant.rigid_body(y, &wrench, sigma, &none),
            k as f64 * 1e-3,
            &mut s,
            1e-3,
        );
        max_theta = max_theta.max(s[state::THETA].abs());
    }
    assert!(
        max_theta < 1.2,
        "the test must stay clear of the Euler singularity"
    );
    assert!((energy(&s) / e0 - 1.0).abs() < 1e-8);
    assert!((momentum(&s) - l0).norm() / l0.norm() < 1e-8);
    // The rotors really changed the motion (compare with σ = 0).
    let mut s2 = state::rigid_state(
        &Vector3::zeros(),
        &Vector3::new(0.2, 0.1, -0.1),
        &Vector3::zeros(),
        &Vector3::new(0.6, -0.4, 1.5),
    );
    for k in 0..2000 {
        rk4.step(
            |_, y, dy| *dy = plant.rigid_body(y, &wrench, 0.0, &none),
            k as f64 * 1e-3,
            &mut s2,
            1e-3,
        );
    }
    assert!((state::body_rates(&s) - state::body_rates(&s2)).norm() > 0.1);
}

/// Equal up to the one rounding of `τ · (1/I)` against `τ / I`.
fn close(a: f64, b: f64) {
    assert!((a - b).abs() <= 2.0 * f64::EPSILON * b.abs(), "{a} vs {b}");
}

/// `δ1` adds to `v'` and `δ2 / 𝕀` to `Ω'`; with a bound `δ_M` larger vectors are scaled down to
/// norm `δ_M` (direction kept) and the step reports it.
#[test]
fn disturbances_enter_additively_and_are_clipped() {
    let plant = Plant::bebop2();
    let s = plant.hover_state(&Vector3::zeros(), 0.0);
    let u = plant.hover_input();
    let d = Disturbance {
        accel: Vector3::new(3.0, 4.0, 0.0),
        torque: Vector3::new(0.0, 1e-3, 0.0),
    };
    let ds = plant.derivative(&s, &u, &d);
    assert_eq!(state::velocity(&ds), d.accel);
    close(ds[state::OMEGA + 1], 1e-3 / plant.vehicle().inertia[1]);

    let bounded = Plant::new(
        Vehicle::bebop2(),
        PlantConfig {
            disturbance_bound: Some(0.5),
            ..PlantConfig::default()
        },
    )
    .unwrap();
    let ds = bounded.derivative(&s, &u, &d);
    assert!((state::velocity(&ds) - Vector3::new(0.3, 0.4, 0.0)).amax() < 1e-15);
    close(ds[state::OMEGA + 1], 1e-3 / plant.vehicle().inertia[1]);
    let mut s1 = s;
    let mut rk4 = Rk4::new(&s1);
    let info = bounded
        .step_rk4(&mut rk4, 0.0, &mut s1, &u, &d, 1e-3)
        .unwrap();
    assert!(info.accel_disturbance_clipped && !info.torque_disturbance_clipped);
}

proptest! {
    /// The control-affine view `f + g u + k δ` equals the full rigid-body model when the
    /// gyroscopic term is off. Same arithmetic up to reassociation: tolerance 1e-12 relative.
    #[test]
    fn control_affine_view_matches_the_model(
        e in prop::array::uniform3(-1.0f64..1.0),
        v in prop::array::uniform3(-5.0f64..5.0),
        om in prop::array::uniform3(-3.0f64..3.0),
        u in prop::array::uniform4(-0.1f64..0.1),
        d in prop::array::uniform3(-1.0f64..1.0),
    ) {
        let plant = Plant::new(Vehicle::hummingbird(), PlantConfig {
            gyroscopic: false,
            ..PlantConfig::default()
        }).unwrap();
        let s = state::rigid_state(&Vector3::zeros(), &Vector3::from(e), &Vector3::from(v), &Vector3::from(om));
        let u = Vector4::new(5.0 + 10.0 * u[0], u[1], u[2], u[3]);
        let dist = Disturbance { accel: Vector3::from(d), torque: Vector3::from(d) * 1e-3 };
        let dvec = SVector::<f64, 6>::from_iterator(dist.accel.iter().chain(dist.torque.iter()).copied());
        let affine = plant.f(&s) + plant.g(&s) * u + plant.k(&s) * dvec;
        let full = plant.rigid_model(&s, &u, &dist);
        prop_assert!((affine - full).amax() <= 1e-12 * (1.0 + full.amax()));
        prop_assert_eq!(plant.disturbance_input(&s, &dist), plant.k(&s) * dvec);
    }
}
