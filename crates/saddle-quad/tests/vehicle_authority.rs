//! `Vehicle::hover_authority`: the largest symmetric deviation per channel from the hover
//! wrench that the rotors can give, the operator bound a scenario may give the learned
//! controller (`controller.input_bound`; DESIGN.md §10 on why it is not the default).

use saddle_core::math::Vector4;
use saddle_quad::mixer::Mixer;
use saddle_quad::vehicle::Vehicle;

/// By hand from the published parameters. Bebop 2 (m = 0.5 kg, ḡ = 9.81, k_f = 8.54858e-6,
/// ω_max = 1475 rad/s, L = 0.12905 m, C_M = 0.016 m): T_h = 1.22625 N per rotor, T_max =
/// 18.599 N, so the hover share binds, a = 1.22625 N, and ū = [4.905, 4 (0.12905/√2) 1.22625,
/// (same), 4 (0.016) 1.22625] = [4.905, 0.447592, 0.447592, 0.07848]. Crazyflie (m = 0.03 kg,
/// k_f = 2.3e-8, ω_max = 2500 rad/s, L = 0.043 m, C_M = 7.8e-10 / 2.3e-8): T_h = 0.073575 N,
/// T_max = 0.14375 N, thrust-to-weight 1.95 < 2, so the headroom to T_max binds, a = 0.070175
/// N, and ū = [0.2807, 4 (0.043/√2) 0.070175, (same), 4 (0.033913) 0.070175] = [0.2807,
/// 0.00853485, 0.00853485, 0.00951939]. The hand values are rounded to 6 digits, so the
/// tolerance is 1e-5 relative.
#[test]
fn matches_a_hand_calculation_on_both_branches() {
    let cases = [
        (Vehicle::bebop2(), [4.905, 0.447592, 0.447592, 0.07848]),
        (
            Vehicle::crazyflie(),
            [0.2807, 0.00853485, 0.00853485, 0.00951939],
        ),
    ];
    for (v, want) in cases {
        let got = v.hover_authority();
        for j in 0..4 {
            assert!(
                (got[j] / want[j] - 1.0).abs() < 1e-5,
                "channel {j}: {} vs {}",
                got[j],
                want[j]
            );
        }
    }
}

/// The converse through the mixer: the hover wrench plus or minus `ū_j` on one channel asks
/// every rotor for a thrust in `[0, T_max]` (to rounding, 1e-12 N on thrusts of order 1 N and
/// 0.1 N), and 1 % more on the side of the smaller margin takes a rotor outside, so the bound
/// is the largest symmetric one. A torque moves two rotors up and two down by the same
/// amount, so both of its signs bind; the thrust binds on one side only (Crazyflie: up,
/// every other preset: down). Every preset.
#[test]
fn each_bound_is_the_largest_the_rotors_allow() {
    for name in Vehicle::PRESETS {
        let v = Vehicle::preset(name).unwrap();
        let mixer = Mixer::new(&v);
        let ub = v.hover_authority();
        let t_max = v.max_rotor_thrust();
        let tol = 1e-12;
        for j in 0..4 {
            let outside = |scale: f64, sign: f64| {
                let mut u = Vector4::new(v.hover_thrust(), 0.0, 0.0, 0.0);
                u[j] += sign * scale * ub[j];
                let t = mixer.thrusts(&u);
                assert!(t.iter().all(|x| x.is_finite()));
                t.iter().any(|&x| x < -tol || x > t_max + tol)
            };
            for sign in [1.0, -1.0] {
                assert!(!outside(1.0, sign), "{name} channel {j} sign {sign}");
            }
            let binding = [1.0, -1.0].map(|sign| outside(1.01, sign));
            if j == 0 {
                assert!(binding[0] != binding[1], "{name} thrust: {binding:?}");
            } else {
                assert_eq!(binding, [true, true], "{name} channel {j}");
            }
        }
    }
}
