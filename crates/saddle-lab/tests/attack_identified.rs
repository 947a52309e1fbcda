//! The identified hover bound (`attack::identified`): against the analytic bound of the same
//! loops (LQR, H∞), and on the loops with no linear model here (SE(3), PID) against a small
//! sinusoid flown at the identified peak through the nonlinear loop.

use saddle_lab::attack::{
    attacked_scenario, evaluate, hover_bound, identified_bound, linear_bound, AttackConfig,
    BoundSource, IdentifyConfig,
};
use saddle_lab::scenario::{self, fly::Prepared};
use std::path::Path;

fn shipped(name: &str) -> scenario::Scenario {
    scenario::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/paper/{name}.toml")),
    )
    .unwrap()
}

/// The analytic bound idealises the control as continuous; the identified one is the
/// sampled-data loop's (2 ms zero-order hold). At the 0.82 rad/s peak the hold's phase lag is
/// ωT/2 ≈ 8e-4 rad, and the two measured 1.7e-4 apart: 1e-3 relative in the gain and 1 % in
/// the peak frequency (the grid's golden section on a flat peak) accept that and reject any
/// real error (a wrong channel scale or output weight is a factor, not a permille).
#[test]
fn identified_matches_the_analytic_bound_of_the_lqr_and_hinf_loops() {
    for name in ["cmp_lqr", "cmp_hinf"] {
        // The analytic bound is the rigid model's: the plant without the motor lag.
        let s = shipped(name)
            .with_overrides(&[("plant.motor_lag", toml::Value::Boolean(false))])
            .unwrap();
        let prepared = Prepared::new(&s).unwrap();
        let analytic = linear_bound(&s, &prepared).unwrap().unwrap();
        let id = identified_bound(&s, prepared.yaw(), &s.origin, &IdentifyConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let rel = (id.gain - analytic.gain).abs() / analytic.gain;
        assert!(
            rel < 1e-3,
            "{name}: identified {} vs analytic {}",
            id.gain,
            analytic.gain
        );
        assert!(
            (id.frequency - analytic.frequency).abs() < 0.01 * analytic.frequency,
            "{name}: {} vs {} rad/s",
            id.frequency,
            analytic.frequency
        );
        // The same worst direction: the thrust channel.
        for (a, b) in id.direction.iter().zip(&analytic.direction) {
            assert!(
                (a - b).abs() < 1e-2,
                "{name}: {:?} vs {:?}",
                id.direction,
                analytic.direction
            );
        }
    }
}

/// With the motor lag on (the default plant, 12.5 ms on the Bebop 2) the rigid model's bound
/// is not the loop's: no analytic bound is offered and the hover bound is identified. The
/// lag raises the LQR loop's gain from 1.50 to 3.87 (measured); a factor 1.5 separates the
/// two with room on both sides, so a bound that ignored the lag fails.
#[test]
fn with_the_motor_lag_the_hover_bound_is_identified() {
    let s = shipped("cmp_lqr");
    assert!(s.plant.motor_lag);
    let prepared = Prepared::new(&s).unwrap();
    assert!(linear_bound(&s, &prepared).is_none());
    let (lagged, source) = hover_bound(&s, &s, &prepared, &s.origin).unwrap();
    assert_eq!(source, BoundSource::Identified);
    let free = s
        .with_overrides(&[("plant.motor_lag", toml::Value::Boolean(false))])
        .unwrap();
    let rigid = linear_bound(&free, &Prepared::new(&free).unwrap())
        .unwrap()
        .unwrap();
    assert!(
        lagged.gain > 1.5 * rigid.gain,
        "lagged {} vs rigid {}",
        lagged.gain,
        rigid.gain
    );
}

/// A sinusoid of tiny energy at the identified peak frequency and direction, flown through
/// the full nonlinear loop from the mission's start on the reference, has an empirical gain
/// just below the identified norm: with the default motor lag, measured 8.4525 against 8.4528
/// (SE(3), 25.63 rad/s) and 8.0140 against 8.0143 (PID, 22.31 rad/s). Not above it by more than 1e-3 (the norm bounds
/// every input in the linear regime; the margin is the amplitude's O(a²) and the sum's
/// truncation), and not 1 % below (the identified peak is real; the taper and the start-up
/// transient of a 20 s window cost 1e-4 here).
#[test]
fn se3_and_pid_small_sinusoids_reach_their_identified_bound() {
    for name in ["cmp_se3", "cmp_pid"] {
        let s = shipped(name);
        let prepared = Prepared::new(&s).unwrap();
        let id = identified_bound(&s, prepared.yaw(), &s.origin, &IdentifyConfig::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(id.gain.is_finite() && id.gain > 0.0, "{name}");
        let cfg = AttackConfig {
            window: 20.0,
            tail: 5.0,
            energy: 1e-6,
            ..AttackConfig::default()
        };
        let a = attacked_scenario(&s, &cfg, &s.origin).unwrap();
        let hover =
            saddle_lab::attack::identified::hover_scenario(&a, prepared.yaw(), 25.0, &s.origin)
                .unwrap();
        let flown = Prepared::new(&hover).unwrap();
        let period = flown.sim().config().control_period;
        let n = (cfg.window / period).round() as usize;
        let taper = |t: f64| {
            let edge = 2.0;
            let x = (t.min(cfg.window - t) / edge).clamp(0.0, 1.0);
            0.5 - 0.5 * (std::f64::consts::PI * x).cos()
        };
        let mut rows: Vec<Vec<f64>> = (0..n)
            .map(|k| {
                let t = k as f64 * period;
                (0..4)
                    .map(|j| taper(t) * id.direction[j] * (id.frequency * t + id.phase[j]).sin())
                    .collect()
            })
            .collect();
        let e: f64 = rows.iter().flatten().map(|v| v * v).sum::<f64>() * period;
        let scale = (cfg.energy / e).sqrt();
        rows.iter_mut().flatten().for_each(|v| *v *= scale);
        let ev = evaluate(&flown, rows).unwrap();
        assert!(ev.diverged_at_s.is_none(), "{name}");
        assert!(
            ev.gain <= 1.001 * id.gain && ev.gain >= 0.99 * id.gain,
            "{name}: sinusoid gain {} vs identified {} at {} rad/s",
            ev.gain,
            id.gain,
            id.frequency
        );
    }
}
