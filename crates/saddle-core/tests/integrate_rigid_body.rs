//! Torque-free rigid body (Euler's equations) with Dopri5: conservation of kinetic energy and
//! angular-momentum magnitude while tumbling about the unstable intermediate axis.

use saddle_core::integrate::{Dopri5, Dopri5Settings};
use saddle_core::math::{Real, SVector};

/// Principal inertia of a quadrotor-like body, all distinct (kg m²); axis 2 is intermediate.
const J: [Real; 3] = [0.0082, 0.0095, 0.0149];

/// I Ω' = -Ω × IΩ, componentwise.
fn euler(_t: Real, w: &SVector<Real, 3>, dw: &mut SVector<Real, 3>) {
    dw[0] = (J[1] - J[2]) * w[1] * w[2] / J[0];
    dw[1] = (J[2] - J[0]) * w[2] * w[0] / J[1];
    dw[2] = (J[0] - J[1]) * w[0] * w[1] / J[2];
}

fn energy(w: &SVector<Real, 3>) -> Real {
    0.5 * (0..3).map(|i| J[i] * w[i] * w[i]).sum::<Real>()
}

fn momentum(w: &SVector<Real, 3>) -> Real {
    libm::sqrt((0..3).map(|i| (J[i] * w[i]).powi(2)).sum::<Real>())
}

#[test]
fn tumbling_body_conserves_energy_and_momentum() {
    // Spin at 10 rad/s about the intermediate axis with a small perturbation: the
    // Dzhanibekov flip, a hard test because the solution repeatedly leaves and re-approaches
    // the unstable equilibrium.
    let w0 = SVector::<Real, 3>::new(0.05, 10.0, 0.05);
    let (e0, l0) = (energy(&w0), momentum(&w0));
    let mut dp = Dopri5::new(&w0, Dopri5Settings::with_tolerances(1e-10, 1e-10)).unwrap();
    let mut w = w0;
    let mut flips = 0;
    let mut worst_e: Real = 0.0;
    let mut worst_l: Real = 0.0;
    // Check along the way, not only at the end (errors could cancel).
    for i in 0..200 {
        let sign = w[1].signum();
        let (a, b) = (i as Real * 0.1, (i + 1) as Real * 0.1);
        let rep = dp.integrate(euler, a, &mut w, b);
        assert!(rep.is_success(), "{rep:?}");
        if w[1].signum() != sign {
            flips += 1;
        }
        worst_e = worst_e.max((energy(&w) - e0).abs() / e0);
        worst_l = worst_l.max((momentum(&w) - l0).abs() / l0);
    }
    // It really tumbles (the intermediate-axis rate reverses several times in 20 s).
    assert!(flips >= 2, "flips {flips}");
    // Brief: 1e-8 relative over 20 s at tolerances 1e-10. DOPRI5 does not conserve these
    // invariants exactly; the drift is the accumulated local error, itself ~tol per step.
    assert!(worst_e <= 1e-8, "energy drift {worst_e}");
    assert!(worst_l <= 1e-8, "momentum drift {worst_l}");
}
