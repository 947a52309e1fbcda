//! Analytic Jacobians of the rigid-body model against central finite differences.

use proptest::prelude::*;
use saddle_core::math::{SMatrix, Vector3, Vector4};
use saddle_quad::dynamics::state::{self, RigidState};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::mixer::Mixer;
use saddle_quad::vehicle::{Drag, Vehicle};

/// A Bebop with every drag coefficient non-zero (the preset has `D2q = 0`), so every term
/// of the Jacobian is exercised.
fn full_drag_bebop() -> Vehicle {
    Vehicle {
        drag: Drag {
            linear: [0.12, 0.1, 0.05],
            quadratic: [0.005, 0.006, 0.01],
            angular_linear: [4e-4, 3e-4, 8e-4],
            angular_quadratic: [1e-4, 2e-4, 3e-4],
        },
        ..Vehicle::bebop2()
    }
}

/// Central difference of `F` with step `h_j = 1e-5 scale_j` in each coordinate.
///
/// Error budget per entry: truncation `h²/6 |F'''|` plus rounding `eps |F| / h`. For the state,
/// `scale_j = 1 + |x_j|`; `|F| <= ~3e3` (Ω' = τ/𝕀 with 𝕀 ~ 4e-3 and rates up to 3 rad/s) and
/// the third derivatives are bounded by ~1e4 over |angles| < 60° (1/cos⁴θ <= 16 times rates
/// and accelerations), so truncation is <= 2e-7 and rounding <= 7e-8. For the wrench,
/// `scale_j` is the channel's hover-sized unit (`m g`, `l m g / 4`, `C_M m g / 4`), so a step
/// moves each rotor thrust by at most 1e-5 of its hover share and the `sqrt(T_i)` of the
/// gyroscopic term (T_i >= 0.2 of the share) is differenced with relative truncation ~1e-10;
/// rounding then stays below `eps |F| / h` only in rows whose analytic entry is large
/// (others do not depend on that channel and difference to exactly 0). The tolerance
/// `2e-6 (1 + |J_ij|)` leaves a margin of about 7 while a wrong term (an error of order
/// |J_ij| or of the entries it couples) is far above it.
fn fd_check<const C: usize>(
    analytic: &SMatrix<f64, 12, C>,
    x: &SMatrix<f64, C, 1>,
    scale: &SMatrix<f64, C, 1>,
    f: impl Fn(&SMatrix<f64, C, 1>) -> RigidState,
) -> Result<(), TestCaseError> {
    for j in 0..C {
        let h = 1e-5 * scale[j];
        let mut xp = *x;
        let mut xm = *x;
        xp[j] += h;
        xm[j] -= h;
        let col = (f(&xp) - f(&xm)) / (2.0 * h);
        for i in 0..12 {
            let tol = 2e-6 * (1.0 + analytic[(i, j)].abs());
            prop_assert!(
                (col[i] - analytic[(i, j)]).abs() <= tol,
                "entry ({}, {}): analytic {} vs fd {}",
                i,
                j,
                analytic[(i, j)],
                col[i]
            );
        }
    }
    Ok(())
}

fn configs() -> [PlantConfig; 4] {
    [
        PlantConfig::default(),
        PlantConfig::ideal(),
        PlantConfig {
            quadratic_drag: false,
            ..PlantConfig::default()
        },
        PlantConfig {
            gyroscopic: false,
            linear_drag: false,
            ..PlantConfig::default()
        },
    ]
}

fn angle() -> impl Strategy<Value = f64> {
    -60f64.to_radians()..60f64.to_radians()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// `∂F/∂s` and `∂F/∂u` for random states with |angles| < 60° and random wrenches whose rotor
    /// thrusts lie in [0.2, 2] of the hover share (so `sqrt(T_i)` of the gyroscopic term is
    /// smooth around them).
    #[test]
    fn jacobians_match_finite_differences(
        pos in prop::array::uniform3(-10.0f64..10.0),
        psi in -3.0f64..3.0,
        theta in angle(),
        phi in angle(),
        v in prop::array::uniform3(-5.0f64..5.0),
        om in prop::array::uniform3(-3.0f64..3.0),
        share in prop::array::uniform4(0.2f64..2.0),
        cfg_i in 0usize..4,
        veh_i in 0usize..3,
    ) {
        let veh = [full_drag_bebop(), Vehicle::hummingbird(), Vehicle::crazyflie()][veh_i];
        let plant = Plant::new(veh, configs()[cfg_i]).unwrap();
        let s = state::rigid_state(
            &Vector3::from(pos),
            &Vector3::new(psi, theta, phi),
            &Vector3::from(v),
            &Vector3::from(om),
        );
        let thrusts = Vector4::from(share) * (veh.hover_thrust() / 4.0);
        let u = Mixer::new(&veh).wrench(&thrusts);
        let d = Disturbance {
            accel: Vector3::new(0.3, -0.2, 0.1),
            torque: Vector3::new(1e-3, -2e-3, 5e-4),
        };
        let jac = plant.rigid_jacobians(&s, &u);
        fd_check(&jac.a, &s, &s.map(|x| 1.0 + x.abs()), |x| plant.rigid_model(x, &u, &d))?;
        let mg = veh.hover_thrust();
        let m = plant.mixer();
        let u_scale = Vector4::new(mg, m.arm * mg / 4.0, m.arm * mg / 4.0, m.moment_coeff * mg / 4.0);
        fd_check(&jac.b, &u, &u_scale, |w| plant.rigid_model(&s, w, &d))?;
        let dvec = SMatrix::<f64, 6, 1>::from_iterator(d.accel.iter().chain(d.torque.iter()).copied());
        fd_check(&jac.d, &dvec, &dvec.map(|x| 1.0 + x.abs()), |x| {
            let dd = Disturbance {
                accel: Vector3::new(x[0], x[1], x[2]),
                torque: Vector3::new(x[3], x[4], x[5]),
            };
            plant.rigid_model(&s, &u, &dd)
        })?;
    }
}

/// The hover linearization has the textbook structure: position integrates velocity, the
/// attitude integrates the body rates (yaw rate = r, etc.), tilting accelerates by ±g, thrust
/// and torques enter through 1/m and 1/𝕀, and without drag nothing else is non-zero.
#[test]
fn hover_linearization_has_the_textbook_structure() {
    let veh = Vehicle::bebop2();
    let plant = Plant::new(veh, PlantConfig::ideal()).unwrap();
    let lin = plant.hover_linearization(0.0);
    let (a, b) = (lin.a, lin.b);
    let g = veh.gravity;
    let mut a_exp = SMatrix::<f64, 12, 12>::zeros();
    for i in 0..3 {
        a_exp[(state::POS + i, state::VEL + i)] = 1.0;
    }
    a_exp[(state::PSI, state::OMEGA + 2)] = 1.0;
    a_exp[(state::THETA, state::OMEGA + 1)] = 1.0;
    a_exp[(state::PHI, state::OMEGA)] = 1.0;
    // v' = -g R e3 + g e3: ∂/∂θ gives -g along x, ∂/∂φ gives +g along y.
    a_exp[(state::VEL, state::THETA)] = -g;
    a_exp[(state::VEL + 1, state::PHI)] = g;
    assert!((a - a_exp).amax() < 1e-15, "{a}");
    let mut b_exp = SMatrix::<f64, 12, 4>::zeros();
    b_exp[(state::VEL + 2, 0)] = -1.0 / veh.mass;
    for i in 0..3 {
        b_exp[(state::OMEGA + i, 1 + i)] = 1.0 / veh.inertia[i];
    }
    assert!((b - b_exp).amax() < 1e-12, "{b}");
}
