//! The learner driver's schedule (Algorithm 2 lines 8-11): due times, the caller's gate,
//! catch-up when the caller's period is longer, restart, and the measured-state loop.

use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    CriticLaw, LearnerConfig, LearnerDriver, OnlineRun, Problem, QuadraticInput, QuadraticState,
    RunConfig,
};
use saddle_core::math::DMatrix;
use saddle_core::system::LinearSystem;

fn system() -> LinearSystem {
    LinearSystem {
        a: DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, 0.0, -2.0]),
        b: DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
        d: DMatrix::from_column_slice(2, 1, &[1.0, 0.0]),
    }
}

fn config() -> LearnerConfig {
    LearnerConfig {
        critic: CriticLaw::LeastSquares { period: 0.05 },
        run: RunConfig {
            step: 0.01,
            duration: 2.0,
        },
        ..LearnerConfig::default()
    }
}

#[test]
fn events_fall_on_their_periods_and_the_gate_skips_offers_only() {
    let sys = system();
    let basis = QuadraticBasis::new(2);
    let q = QuadraticState(DMatrix::identity(2, 2));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 5.0,
        adversary_bound: None,
    };
    let cfg = config();
    let period = cfg.stack.period;
    let mut d = LearnerDriver::new(pb, cfg.clone(), &[1.0, -1.0]).unwrap();
    let dt = 0.01;
    let mut offers = 0;
    for k in 0..100 {
        let t = k as f64 * dt;
        // Gate off during the first half second.
        let done = d.schedule(t, dt, t >= 0.5);
        offers += done.offered.is_some() as usize;
        d.step(t, dt);
    }
    // Stack periods over [0.5, 1): one offer per period; targets every 0.05 s over [0, 1).
    let due = (0.5 / period).round() as usize;
    assert_eq!(offers, due);
    assert_eq!(d.counts().offered, due);
    assert_eq!(d.counts().target_updates, 20);

    // A caller's period five times the target period: one update per call, not five.
    let mut slow = LearnerDriver::new(pb, cfg.clone(), &[1.0, -1.0]).unwrap();
    for k in 0..10 {
        slow.schedule(k as f64 * 0.25, 0.25, true);
    }
    assert_eq!(slow.counts().target_updates, 10);

    // Restart: the same initial weights and stack as a new driver, schedule from t = 0.
    let fresh = LearnerDriver::new(pb, cfg.clone(), &[1.0, -1.0]).unwrap();
    d.restart(&[1.0, -1.0]).unwrap();
    assert_eq!(d.state(), fresh.state());
    assert_eq!(d.counts(), Default::default());
    assert_eq!(d.learner().stack().len(), fresh.learner().stack().len());

    // `OnlineRun` is `advance` at the configured step: a hand loop gives the same bits.
    let report = OnlineRun::new(pb, cfg.clone(), &[1.0, -1.0]).unwrap().run();
    let mut hand = LearnerDriver::new(pb, cfg, &[1.0, -1.0]).unwrap();
    for k in 0..200 {
        hand.advance(k as f64 * 0.01, 0.01);
    }
    assert_eq!(report.critic, hand.critic());
}
