//! The learned controller's critic basis (`LearnedSettings::critic`,
//! `LearnedSettings::critic_saturation`): the game's basis is the one the settings name, it
//! forwards the value-sign guard's form, and bad settings are named.

use saddle_core::basis::{
    Basis, NetworkDims, QuadraticBasis, QuadraticNetworkBasis, SaturatedCoordinates,
    QUADROTOR_INPUT_SCALES,
};
use saddle_quad::controllers::learned::{
    CriticBasis, IntegralAction, LearnedError, LearnedGame, LearnedSettings, NetworkCritic,
    ERROR_CLIP,
};
use saddle_quad::dynamics::Plant;

const DIMS: NetworkDims = NetworkDims {
    n: 12,
    h1: 8,
    h2: 6,
};

fn network() -> QuadraticNetworkBasis {
    QuadraticNetworkBasis::random(DIMS, &QUADROTOR_INPUT_SCALES, 7).unwrap()
}

fn settings(critic: CriticBasis, saturation: Option<[f64; 12]>) -> LearnedSettings {
    let len = match &critic {
        CriticBasis::Quadratic => 78,
        CriticBasis::Network(_) => 78 + DIMS.h2,
    };
    let mut s = LearnedSettings::policy_iteration(vec![0.0; len], 0.0);
    s.critic = critic;
    s.critic_saturation = saturation;
    s
}

fn network_critic() -> CriticBasis {
    let net = network();
    CriticBasis::Network(NetworkCritic {
        dims: DIMS,
        input_scales: QUADROTOR_INPUT_SCALES.to_vec(),
        theta: net.params().to_vec(),
    })
}

fn features(b: &dyn Basis, x: &[f64]) -> Vec<f64> {
    let mut phi = vec![0.0; b.len()];
    b.eval(x, &mut phi);
    phi
}

/// A point well outside the clip's box in position and velocity, tilted 20°.
const FAR: [f64; 12] = [
    12.0, -7.0, 9.0, 0.4, 0.35, -0.2, 4.0, -3.0, 2.5, 1.0, -0.5, 0.3,
];

/// With saturated coordinates the game's critic is `SaturatedCoordinates` of the named basis
/// with the settings' widths, bit for bit, and it is not the plain basis far out.
#[test]
fn the_game_critic_is_the_saturated_basis_of_the_settings() {
    let quad = LearnedGame::new(
        Plant::bebop2(),
        &settings(CriticBasis::Quadratic, Some(ERROR_CLIP)),
    )
    .unwrap();
    let expected = SaturatedCoordinates::new(QuadraticBasis::new(12), &ERROR_CLIP).unwrap();
    assert_eq!(features(quad.basis(), &FAR), features(&expected, &FAR));
    assert_ne!(
        features(quad.basis(), &FAR),
        features(&QuadraticBasis::new(12), &FAR)
    );

    let net = LearnedGame::new(
        Plant::bebop2(),
        &settings(network_critic(), Some(ERROR_CLIP)),
    )
    .unwrap();
    let expected = SaturatedCoordinates::new(network(), &ERROR_CLIP).unwrap();
    assert_eq!(features(net.basis(), &FAR), features(&expected, &FAR));
}

/// The value-sign guard reads `leading_quadratic_form` through the game's basis: for the
/// network critic it is the network basis's quadratic part, for the saturated quadratic the
/// `P` of its weights, and a plain quadratic critic has an exact form instead.
#[test]
fn the_game_basis_forwards_the_guard_form() {
    let w: Vec<f64> = (0..78 + DIMS.h2).map(|i| 0.1 + 0.01 * i as f64).collect();
    let net_game = LearnedGame::new(Plant::bebop2(), &settings(network_critic(), None)).unwrap();
    let (mut p, mut q) = (vec![0.0; 144], vec![0.0; 144]);
    assert!(net_game.basis().leading_quadratic_form(&w, &mut p));
    assert!(network().leading_quadratic_form(&w, &mut q));
    assert_eq!(p, q);
    assert!(!net_game.basis().quadratic_form(&w, &mut p));

    let sat = LearnedGame::new(
        Plant::bebop2(),
        &settings(CriticBasis::Quadratic, Some(ERROR_CLIP)),
    )
    .unwrap();
    assert!(!sat.basis().quadratic_form(&w[..78], &mut p));
    assert!(sat.basis().leading_quadratic_form(&w[..78], &mut p));
    assert!(QuadraticBasis::new(12).quadratic_form(&w[..78], &mut q));
    assert_eq!(p, q);
}

#[test]
fn bad_saturation_settings_are_named() {
    let named = |s: LearnedSettings, key: &str| {
        let err = LearnedGame::new(Plant::bebop2(), &s).unwrap_err();
        assert!(matches!(err, LearnedError::Setting(_)), "{err}");
        assert!(err.to_string().contains(key), "{key}: {err}");
    };
    let mut bad = ERROR_CLIP;
    bad[3] = 0.0;
    named(
        settings(CriticBasis::Quadratic, Some(bad)),
        "critic_saturation[3]",
    );
    bad[3] = f64::NAN;
    named(
        settings(CriticBasis::Quadratic, Some(bad)),
        "critic_saturation[3]",
    );
    let mut s = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0)
        .with_integral(IntegralAction::default());
    s.critic_saturation = Some(ERROR_CLIP);
    named(s, "critic_saturation");
}
