//! The tilt barrier in the learned controller's game (`LearnedSettings::tilt_barrier`): the
//! learner's state cost is `q eᵀe + B(e)` of `TiltBarrierCost`, and bad settings are named.

use saddle_core::learner::StateCost;
use saddle_quad::controllers::learned::{
    IntegralAction, LearnedError, LearnedGame, LearnedSettings, TiltBarrier,
};
use saddle_quad::controllers::tilt_barrier::TiltBarrierCost;
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::DEFAULT_MAX_TILT;

fn settings(barrier: Option<TiltBarrier>) -> LearnedSettings {
    let mut s = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0);
    s.q = 2.0;
    s.tilt_barrier = barrier;
    s
}

/// At a state tilted 30° in pitch and 10° in roll the game's `Q` is the barrier cost's,
/// exactly (the same arithmetic), and without the barrier it is `q eᵀe`.
#[test]
fn the_game_state_cost_is_the_barrier_cost() {
    let barrier = TiltBarrier {
        rho: 10.0,
        limit: DEFAULT_MAX_TILT,
    };
    let mut e = [0.1; 12];
    e[4] = 30f64.to_radians();
    e[5] = 10f64.to_radians();
    let with = LearnedGame::new(Plant::bebop2(), &settings(Some(barrier))).unwrap();
    let expected = TiltBarrierCost::new(2.0, 10.0, DEFAULT_MAX_TILT)
        .unwrap()
        .q(&e);
    assert_eq!(with.problem().state_cost.q(&e), expected);
    let without = LearnedGame::new(Plant::bebop2(), &settings(None)).unwrap();
    let quad: f64 = 2.0 * e.iter().map(|v| v * v).sum::<f64>();
    assert!((without.problem().state_cost.q(&e) - quad).abs() <= 1e-15 * quad);
    assert!(expected > quad);
}

#[test]
fn bad_barrier_settings_are_named() {
    let named = |s: LearnedSettings, key: &str| {
        let err = LearnedGame::new(Plant::bebop2(), &s).unwrap_err();
        assert!(matches!(err, LearnedError::Setting(_)), "{err}");
        assert!(err.to_string().contains(key), "{key}: {err}");
    };
    named(
        settings(Some(TiltBarrier {
            rho: -1.0,
            limit: DEFAULT_MAX_TILT,
        })),
        "tilt_barrier.rho",
    );
    named(
        settings(Some(TiltBarrier {
            rho: 10.0,
            limit: 2.0,
        })),
        "tilt_barrier.limit",
    );
    let mut s = settings(Some(TiltBarrier {
        rho: 10.0,
        limit: DEFAULT_MAX_TILT,
    }));
    s = s.with_integral(IntegralAction::default());
    s.learner.init = saddle_core::learner::InitialWeights::Uniform01;
    named(s, "tilt_barrier");
}
