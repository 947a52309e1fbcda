//! The critic file: the shipped files load and validate, save round-trip bit-exactly, bad
//! files are errors naming the key, and each shipped file is what `saddle pretrain`
//! produces with its documented settings.

use saddle_core::basis::Basis;
use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::kinematic::fit_kinematic_value;
use saddle_lab::pretrain::measure::{
    held_out_points, linearised_pair, value_errors, GameCosts, RolloutSettings,
};
use saddle_lab::pretrain::{pretrain, PretrainConfig};
use saddle_quad::dynamics::Plant;

/// The shipped file parses, validates, and builds a basis of the declared length whose value
/// and gradient vanish at the reference (the centring holds for the stored θ).
#[test]
fn shipped_files_load_and_validate() {
    for (keyword, origin, _) in saddle_lab::critic_file::SHIPPED_FILES {
        let f = CriticFile::shipped_named(keyword)
            .unwrap()
            .unwrap_or_else(|e| panic!("{origin}: {e}"));
        let basis = f.basis().expect("basis builds");
        assert_eq!(basis.len(), f.weights().len());
        let mut phi = vec![1.0; basis.len()];
        basis.eval(&[0.0; 12], &mut phi);
        assert!(phi.iter().all(|v| *v == 0.0), "{origin}");
    }
    assert!(CriticFile::shipped_named("critic.json").is_none());
}

/// Save then load gives an equal file (the same text parses to the same floats), through the atomic
/// temporary-and-rename path, leaving no temporary behind.
#[test]
fn save_load_round_trip_is_exact() {
    let f = CriticFile::shipped().unwrap();
    let dir = std::env::temp_dir().join(format!("saddle-critic-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("c.json");
    f.save(&path).unwrap();
    assert_eq!(CriticFile::load(&path).unwrap(), f);
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    // The shipped file records its training's interval rows and samples along the loop, and
    // a file trained without them (both keys absent) round-trips too.
    assert_eq!(
        f.training.bellman_interval,
        Some(saddle_lab::critic_file::IntervalRecord {
            horizon: 5.0,
            step: 0.004,
            weight: Some(100.0),
        })
    );
    assert_eq!(f.training.along_trajectories, Some(2.0));
    let mut g = f.clone();
    g.training.bellman_interval = None;
    g.training.along_trajectories = None;
    g.save(&path).unwrap();
    assert_eq!(CriticFile::load(&path).unwrap(), g);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A game with a saturating position cost is recorded as `game.position_cost` (`null` for a
/// quadratic axis) and read back as the same widths, into the same state cost; the
/// quadratic cost is no key at all, so the shipped file's text is the default run's.
#[test]
fn the_position_cost_round_trips() {
    let mut file = CriticFile::shipped().unwrap();
    assert!(file.game.position_cost.is_none());
    assert!(!file.to_json().contains("position_cost"));
    let widths = [1.0, 1.0, f64::INFINITY];
    file.game.position_cost = saddle_lab::critic_file::PositionCostRecord::of(widths);
    let text = file.to_json();
    assert!(text.contains("\"form\": \"pseudo_huber\"") && text.contains("null"));
    let back = CriticFile::from_json(&text, "<test>").unwrap();
    assert_eq!(back, file);
    let game = back.pretrain_game();
    assert_eq!(game.position_cost, Some(widths));
    let mut e = [0.0; 12];
    e[0] = 10.0;
    e[2] = 10.0;
    use saddle_core::learner::StateCost;
    let q = game.state_cost().unwrap().q(&e);
    // x saturates (2 (√101 − 1) = 18.1), z does not (100).
    assert!(
        (q - (2.0 * (101f64.sqrt() - 1.0) + 100.0)).abs() < 1e-12 * q,
        "{q}"
    );
    assert!(saddle_lab::critic_file::PositionCostRecord::of([f64::INFINITY; 3]).is_none());
}

fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(saddle_lab::critic_file::SHIPPED).unwrap();
    edit(&mut v);
    v.to_string()
}

/// Every class of bad file is an error whose message names the key.
#[test]
fn bad_files_name_the_key() {
    let cases: Vec<(String, &str)> = vec![
        (edited(|v| v["version"] = 2.into()), "`version`"),
        (edited(|v| v["format"] = "other".into()), "`format`"),
        (edited(|v| v["basis"] = "quadratic".into()), "`basis`"),
        (
            edited(|v| {
                v["weights"].as_array_mut().unwrap().pop();
            }),
            "`weights`",
        ),
        (
            edited(|v| {
                v["theta"].as_array_mut().unwrap().push(0.0.into());
            }),
            "`theta`",
        ),
        (edited(|v| v["dims"]["h2"] = 0.into()), "`dims.h2`"),
        (
            edited(|v| v["input_scales"][3] = (-1.0).into()),
            "`input_scales[3]`",
        ),
        (edited(|v| v["game"]["gamma"] = "four".into()), "game.gamma"),
        (
            edited(|v| v["kinematic_value"]["scales"][2] = 0.0.into()),
            "kinematic_value.scales[2]",
        ),
        (
            edited(|v| v["kinematic_value"]["gate"] = (-1.0).into()),
            "kinematic_value.gate",
        ),
        (
            edited(|v| {
                v["kinematic_value"]["coefficients"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "kinematic_value.coefficients",
        ),
        (
            edited(|v| v["kinematic_value"]["radial"] = 7.into()),
            "kinematic_value.radial",
        ),
        (
            edited(|v| v["kinematic_value"]["saturation_widths"][6] = (-1.0).into()),
            "kinematic_value.saturation_widths[6]",
        ),
        (
            edited(|v| v["game"]["adversary_bound"][1] = (-0.2).into()),
            "game.adversary_bound[1]",
        ),
        (
            edited(|v| v["game"]["barrier"]["form"] = "log".into()),
            "game.barrier.form",
        ),
        (
            edited(|v| v["game"]["adversary"] = "force_torque".into()),
            "game.adversary",
        ),
        (
            edited(|v| {
                v["game"]["position_cost"] =
                    serde_json::json!({"form": "huber", "widths": [1.0, 1.0, 5.0]})
            }),
            "game.position_cost.form",
        ),
        (
            edited(|v| {
                v["game"]["position_cost"] =
                    serde_json::json!({"form": "pseudo_huber", "widths": [1.0, 0.0, null]})
            }),
            "game.position_cost.widths[1]",
        ),
        (
            saddle_lab::critic_file::SHIPPED.replacen(
                "\"weights\": [\n    ",
                "\"weights\": [\n    1e999, ",
                1,
            ),
            "weights",
        ),
    ];
    for (text, key) in cases {
        let err = CriticFile::from_json(&text, "<test>")
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "expected {key} in: {err}");
    }
}

/// A fresh run of `cfg` (the stages, then the value terms' fits), whose file text must be
/// `shipped`; on a difference the fresh file is left in the temporary folder as `name`.
/// Compared as text: serde_json's default parser may round a written number to a
/// neighbouring float, so the file's text, not its parse, is what the run must reproduce.
fn assert_reproduces(cfg: &PretrainConfig, shipped: &str, name: &str) -> CriticFile {
    let plant = Plant::bebop2();
    let res = pretrain(&plant, cfg, &mut |_, _| {}).unwrap();
    let kinematic = fit_kinematic_value(&plant, cfg, &res, &|_| {}).unwrap();
    let fresh = CriticFile::from_pretrain(cfg, &res, kinematic.as_ref());
    if fresh.to_json() != shipped {
        let path = std::env::temp_dir().join(name);
        fresh.save(&path).unwrap();
        panic!(
            "the run differs from the shipped file; it is in {}",
            path.display()
        );
    }
    fresh
}

/// The shipped file equals a fresh run of the default configuration, the stages and then
/// the kinematic value fit (deterministic given the seed: every draw is seeded ChaCha8, and
/// the parallel interval rows and rollouts do not depend on the thread count), compared as
/// whole file texts, so θ, W, the stage records and the term must print identically. A
/// couple of minutes in the dev profile on 2 threads.
#[test]
fn shipped_file_is_the_default_run() {
    let cfg = PretrainConfig::default_for(&Plant::bebop2());
    let fresh = assert_reproduces(
        &cfg,
        saddle_lab::critic_file::SHIPPED,
        "saddle-critic-fresh.json",
    );
    assert!(fresh.kinematic_value.is_some());
}

/// The shipped file of the game with a saturating position cost equals a fresh run of its
/// recipe ([`PretrainConfig::huber_for`], the stages and then both value terms' fits),
/// compared as whole file texts as above. About two minutes in the dev profile on 2
/// threads, most of it the 2000 rollouts the terms are fitted to.
#[test]
fn shipped_huber_file_is_its_run() {
    let cfg = PretrainConfig::huber_for(&Plant::bebop2());
    let fresh = assert_reproduces(
        &cfg,
        saddle_lab::critic_file::SHIPPED_HUBER,
        "saddle-critic-huber-fresh.json",
    );
    assert!(fresh
        .kinematic_value
        .is_some_and(|k| k.unactuated.is_some()));
}

/// Inside the box the pre-training reached, the critic's value at 20 held-out points agrees
/// with the rollout return of its own greedy pair to the 10 % median the envelope target
/// asks; the GARE critic `eᵀPe`, the exact value of the linearized game, must agree to 1 %
/// there (the box is so small that the nonlinearity and the saturation are per-mille
/// effects), which checks the rollout itself.
#[test]
fn value_matches_rollouts_inside_the_reached_box() {
    let plant = Plant::bebop2();
    let cfg = PretrainConfig::default_for(&plant);
    let f = CriticFile::shipped().unwrap();
    let basis = f.basis().unwrap();
    let reached = f.training.reached_fraction;
    assert!(reached > 0.0, "no stage was accepted");
    let costs = GameCosts::new(&cfg.game, &plant).unwrap();
    let hover = &costs.hover;
    let sys = cfg.game.system(&plant);
    let game = costs.rollout_game(&sys);
    let points = held_out_points(&cfg.envelope, reached, 20, cfg.seed);
    let s = RolloutSettings::default();
    let deep = value_errors(&game, &basis, f.weights(), &points, &s, &mut |_| {});
    assert!(deep.median <= 0.10, "pre-trained median {}", deep.median);
    let quad = saddle_core::basis::QuadraticBasis::new(12);
    let gare = value_errors(
        &game,
        &quad,
        hover.critic.as_slice(),
        &points,
        &s,
        &mut |_| {},
    );
    assert!(
        gare.median <= 0.01 && gare.diverged == 0,
        "GARE median {}",
        gare.median
    );
    // `check_file` (the global study's and `saddle pretrain`'s check) states the game from
    // the file's record, the default configuration's up to the file's decimal rounding (its
    // adversary box is one ulp off the recomputed one), and rolls out in parallel: the same
    // points and the same rollouts as the sequential ones above, to 1e-9 relative.
    let c = saddle_lab::pretrain::measure::check_file(&f, reached, 20, &s).unwrap();
    assert_eq!(c.points, points);
    for (got, want) in [(&c.critic, &deep), (&c.gare, &gare)] {
        assert_eq!(got.diverged, want.diverged);
        for (a, b) in got.rollouts.iter().zip(&want.rollouts) {
            assert_eq!(a.predicted, b.predicted);
            assert!(
                (a.actual - b.actual).abs() <= 1e-9 * b.actual,
                "{a:?} vs {b:?}"
            );
        }
    }
}

/// The shipped file states the game the learned controller flies by default: the operator's
/// bounds are the Bebop 2's authority about hover and the adversary's box half of it, and a
/// bad bound in the configuration is refused, naming it.
#[test]
fn the_pretrained_game_is_the_flown_game() {
    let plant = Plant::bebop2();
    let f = CriticFile::shipped().unwrap();
    // serde_json's default parser may return a neighbouring float (the module docs).
    let ulp = |a: &[f64; 4], b: &[f64; 4]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 2.3e-16 * x.abs().max(y.abs()))
    };
    let authority = plant.vehicle().hover_authority();
    assert!(ulp(&f.game.input_bound, &authority), "{:?}", f.game);
    let half = authority.map(|b| saddle_quad::controllers::learned::ADVERSARY_SHARE * b);
    let box_ = f.game.adversary_bound.expect("the adversary is bounded");
    assert!(ulp(&box_, &half), "{:?}", f.game);

    let mut cfg = PretrainConfig::default_for(&plant);
    cfg.game.adversary_bound = Some([1.0, 1.0, 0.0, 1.0]);
    let err = pretrain(&plant, &cfg, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("game.adversary_bound[2]"), "{err}");
}

/// The linearisation of a critic's greedy pair: for the GARE critic `eᵀPe` itself (network
/// weights 0) it is the GARE pair, so the gain error is rounding (below 1e-12) and the two
/// abscissas agree to rounding; for the shipped critic the pair is locally stabilizing.
#[test]
fn the_linearised_greedy_pair_of_the_gare_critic_is_the_gare_pair() {
    let plant = Plant::bebop2();
    let cfg = PretrainConfig::default_for(&plant);
    let hover = cfg.game.hover_game(&plant).unwrap();
    let f = CriticFile::shipped().unwrap();
    let basis = f.basis().unwrap();
    let mut w = vec![0.0; basis.len()];
    w[..78].copy_from_slice(hover.critic.as_slice());
    let lin = linearised_pair(&basis, &w, &hover);
    assert!(lin.gain_error < 1e-12, "{lin:?}");
    assert!(
        (lin.pair_abscissa - lin.gare_abscissa).abs() < 1e-9 && lin.gare_abscissa < 0.0,
        "{lin:?}"
    );
    let shipped = linearised_pair(&basis, f.weights(), &hover);
    assert!(shipped.pair_abscissa < 0.0, "{shipped:?}");
}
