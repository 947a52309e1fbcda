//! The learned controller flies every shipped vehicle on the paper's mission (Section VI:
//! the 5 m circle at 24 m, γ = 4, Q = I, R = I, the learned adversary acting throughout)
//! with motor lag on, because the game's inputs are measured against each vehicle's own
//! wrench limits (`saddle_quad::input_scale`).
//!
//! The requirement checked is the one the vehicle support promises: the run completes, the
//! critic learns (not held or rejected for most of the flight), the tilt stays within the
//! 40° limit, and the RMS position error over the last 30 s is at most 5 cm. The plant and
//! the controller's model agree exactly apart from the motor lag, so the RMS error measures
//! the loop's tracking and not model mismatch.

use saddle_lab::scenario::{self, fly};
use saddle_quad::controllers::learned::Learning;

fn mission(vehicle: &str, units: &str) -> scenario::Scenario {
    let text = format!(
        "schema_version = 1\nseed = 2026\n[vehicle]\npreset = \"{vehicle}\"\n[plant]\n\
         motor_lag = true\n[controller]\nkind = \"learned\"\ngamma = 4.0\ntilt_limit_deg = 40.0\n\
         input_scale = {units}\n[sim]\nduration = 60.0\nmetrics_window = 30.0\n"
    );
    scenario::parse(&text, &format!("{vehicle}.toml")).unwrap()
}

#[test]
fn the_learned_controller_flies_every_vehicle_with_motor_lag() {
    for vehicle in saddle_quad::vehicle::Vehicle::PRESETS {
        let s = mission(vehicle, "\"vehicle\"");
        let f = fly::fly(&s, None).unwrap();
        let m = &f.metrics;
        assert!(!m.diverged, "{vehicle}: {:?}", f.result.status);
        let learning = f.stack.map(|d| d.learning());
        assert_eq!(learning, Some(Learning::Learned), "{vehicle}");
        assert!(m.max_tilt_deg <= 40.0, "{vehicle}: tilt {}", m.max_tilt_deg);
        assert!(
            m.rms_position_error_m <= 0.05,
            "{vehicle}: RMS {} m",
            m.rms_position_error_m
        );
    }
}

#[test]
fn in_si_units_the_crazyflie_does_not_fly() {
    // The same mission with the game in N and N m: R = I asks a 30 g vehicle for newtons of
    // thrust (its weight is 0.29 N), the rotors saturate, and the learner's targets are
    // rejected. This is what the vehicle scaling fixes.
    let s = mission("crazyflie", "\"si\"");
    let f = fly::fly(&s, None).unwrap();
    let learned = f.stack.map(|d| d.learning()) == Some(Learning::Learned);
    assert!(
        f.metrics.diverged || !learned || f.metrics.rms_position_error_m > 0.05,
        "SI units flew the Crazyflie: {:?}, RMS {}",
        f.result.status,
        f.metrics.rms_position_error_m
    );
}

/// Without `controller.input_bound` the operator's bound is the vehicle's authority about
/// hover (`Vehicle::hover_authority`, ū_T = m ḡ = 4.905 N on the Bebop 2): the thrust
/// deviation of the climb from the origin stays within it plus the exploration signal's
/// 0.02 N (first 10 s). `input_bound = [inf, inf, inf, inf]` is the unbounded operator of
/// the classical game, which asks for more (measured 4.891 N against 15.81 N).
#[test]
fn the_default_input_bound_is_the_vehicles_authority_and_inf_is_unbounded() {
    let short = |s: scenario::Scenario| s.with_duration(3.0).unwrap();
    let default = short(mission("bebop2", "\"vehicle\""));
    assert_eq!(default.controller.input_bound, None);
    let authority = default.vehicle.hover_authority();
    let unbounded = default
        .with_overrides(&[(
            "controller.input_bound",
            toml::Value::Array(vec![toml::Value::Float(f64::INFINITY); 4]),
        )])
        .unwrap();
    let largest_thrust_deviation = |s: &scenario::Scenario| {
        let f = fly::fly(s, None).unwrap();
        assert!(!f.metrics.diverged, "{:?}", f.result.status);
        f.result
            .log
            .rows
            .iter()
            .map(|r| r.u_o[0].abs())
            .fold(0.0_f64, f64::max)
    };
    let d = largest_thrust_deviation(&default);
    let u = largest_thrust_deviation(&unbounded);
    assert!(d <= authority[0] + 0.02, "default {d}");
    assert!(u > authority[0] + 0.02, "unbounded {u}");
}
