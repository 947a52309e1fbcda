//! The mixer of eq. (8): geometry, exact inverse, limits and their report.

use proptest::prelude::*;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::mixer::{Mixer, SPIN};
use saddle_quad::vehicle::Vehicle;

fn bebop_mixer() -> Mixer {
    Mixer::new(&Vehicle::bebop2())
}

/// Relative round-trip tolerance: the inverse divides by `l` or `C_M` and sums four terms, the
/// mixer multiplies back; each entry carries a few roundings of the largest term, and the
/// largest term is at most `max(|u_j| / scale_j)`. 1e-13 is ~500 eps: generous, still
/// far below anything physical.
const ROUND_TRIP: f64 = 1e-13;

/// Rotor `i` at body position `(x_i, y_i, 0)` with thrust `-T_i e3` exerts `r_i × F_i`; the
/// mixer's roll and pitch rows must equal these torques for the rotor layout documented in
/// `mixer.rs` (1 rear-right, 2 rear-left, 3 front-left, 4 front-right), and the yaw row must be
/// the reaction `-s_i C_M T_i` of a rotor spinning with direction `s_i` about `+e3`.
#[test]
fn mixer_matches_rotor_geometry_and_spin_directions() {
    let m = bebop_mixer();
    let l = m.arm;
    let pos = [(-l, l), (-l, -l), (l, -l), (l, l)];
    for i in 0..4 {
        let mut t = Vector4::zeros();
        t[i] = 2.0;
        let w = m.wrench(&t);
        let r = Vector3::new(pos[i].0, pos[i].1, 0.0);
        let tau = r.cross(&Vector3::new(0.0, 0.0, -2.0));
        assert_eq!(w[0], 2.0);
        assert!((w[1] - tau[0]).abs() < 1e-15 && (w[2] - tau[1]).abs() < 1e-15);
        assert!((w[3] + SPIN[i] * m.moment_coeff * 2.0).abs() < 1e-15);
    }
    // The moment arm of the X frame is L/√2.
    assert!((l - 0.12905 / 2f64.sqrt()).abs() < 1e-15);
}

/// Sign pattern of eq. (8), entry by entry.
#[test]
fn mixer_has_the_papers_sign_matrix() {
    let m = bebop_mixer();
    let (l, c) = (m.arm, m.moment_coeff);
    let expected = [
        [1.0, 1.0, 1.0, 1.0],
        [-l, l, l, -l],
        [-l, -l, l, l],
        [-c, c, -c, c],
    ];
    for j in 0..4 {
        let mut e = Vector4::zeros();
        e[j] = 1.0;
        let col = m.wrench(&e);
        for i in 0..4 {
            assert_eq!(col[i], expected[i][j], "entry ({i}, {j})");
        }
    }
}

#[test]
fn hover_allocation_is_exact_and_unclamped() {
    let veh = Vehicle::bebop2();
    let m = Mixer::new(&veh);
    let u = Vector4::new(veh.hover_thrust(), 0.0, 0.0, 0.0);
    let (t, rep) = m.allocate(&u);
    assert!(!rep.any());
    assert_eq!(t, Vector4::repeat(veh.hover_thrust() / 4.0));
    assert_eq!(m.wrench(&t), u);
}

#[test]
fn clamping_is_reported_per_rotor_and_bound() {
    let veh = Vehicle::crazyflie();
    let m = Mixer::new(&veh);
    // A large positive roll torque at hover thrust: τ/(4l) ≈ 0.099 N exceeds the hover thrust
    // per rotor (0.074 N), so rotors 1 and 4 are asked for negative thrust, and rotors 2 and 3
    // for 0.172 N > T_max = 0.144 N (the Crazyflie's thrust-to-weight is only 1.95).
    let u = Vector4::new(veh.hover_thrust(), 0.012, 0.0, 0.0);
    let (t, rep) = m.allocate(&u);
    assert_eq!(rep.at_zero, [true, false, false, true]);
    assert_eq!(rep.at_max, [false, true, true, false]);
    assert_eq!(t, Vector4::new(0.0, m.max_thrust, m.max_thrust, 0.0));
    assert_eq!(rep.count(), 4);
    // A small one binds nothing.
    let (_, rep) = m.allocate(&Vector4::new(veh.hover_thrust(), 0.001, 0.0, 0.0));
    assert!(!rep.any() && rep.count() == 0);
    // Full thrust far beyond 4 T_max saturates every rotor at T_max.
    let (t, rep) = m.allocate(&Vector4::new(10.0, 0.0, 0.0, 0.0));
    assert_eq!(rep.at_max, [true; 4]);
    assert_eq!(t, Vector4::repeat(veh.max_rotor_thrust()));
    assert!(rep.merge(&Default::default()).any());
}

proptest! {
    /// thrusts -> wrench -> thrusts is the identity (no limits involved).
    #[test]
    fn mixer_then_inverse_is_identity(t in prop::array::uniform4(-5.0f64..5.0)) {
        let m = bebop_mixer();
        let t = Vector4::from(t);
        let back = m.thrusts(&m.wrench(&t));
        prop_assert!((back - t).amax() <= ROUND_TRIP * (1.0 + t.amax()));
    }

    /// wrench -> thrusts -> clamp -> wrench is the identity when no limit binds, and the report
    /// says whether one did.
    #[test]
    fn inverse_then_mixer_is_identity_when_limits_do_not_bind(
        thrust in 0.0f64..40.0,
        tau in prop::array::uniform3(-0.3f64..0.3),
    ) {
        let m = bebop_mixer();
        let u = Vector4::new(thrust, tau[0], tau[1], tau[2]);
        let raw = m.thrusts(&u);
        let (t, rep) = m.allocate(&u);
        let binds = raw.iter().any(|&x| x < 0.0 || x > m.max_thrust);
        prop_assert_eq!(rep.any(), binds);
        if !binds {
            let w = m.wrench(&t);
            let scale = Vector4::new(1.0, m.arm, m.arm, m.moment_coeff);
            for i in 0..4 {
                prop_assert!((w[i] - u[i]).abs() <= ROUND_TRIP * scale[i] * (1.0 + raw.amax()));
            }
        } else {
            prop_assert!(t.iter().all(|&x| (0.0..=m.max_thrust).contains(&x)));
        }
    }
}
