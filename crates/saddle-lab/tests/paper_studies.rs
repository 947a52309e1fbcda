//! A short version of every study (2 s of simulated time per run) end to end through the
//! library API with the real backend; every paper run is its shipped scenario file (the same
//! log bytes flown alone from disk); and the orchestration's handling of failed and diverged
//! runs and of an unwritable output directory.

use saddle_lab::paper::{
    run_paper, studies, Backend, Flown, PaperConfig, PaperError, RunSpec, ScenarioBackend, RUNS,
    SCENARIO_DIR,
};
use saddle_lab::report::{Settings, Trace};
use saddle_lab::scenario;
use saddle_lab::scenario::fly::FlyError;
use std::path::{Path, PathBuf};

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("saddle_paper_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn every_study_runs_end_to_end_short() {
    let cfg = PaperConfig::quick(2.0);
    let dir = out_dir("short");
    let outcome = run_paper(&cfg, &ScenarioBackend, &dir).expect("paper");
    let s = &outcome.summary;
    use saddle_lab::report::Study;
    for study in [
        Study::Main,
        Study::Attenuation,
        Study::Noise,
        Study::Buffer,
        Study::PaperLiteral,
        Study::Baselines,
        Study::Integral,
    ] {
        assert!(
            s.runs.iter().any(|r| r.study == study),
            "no run of study {study}"
        );
    }
    assert_eq!(
        s.runs
            .iter()
            .filter(|r| r.study == saddle_lab::report::Study::Noise)
            .count(),
        5
    );
    assert_eq!(
        s.runs
            .iter()
            .filter(|r| r.study == saddle_lab::report::Study::Buffer)
            .count(),
        4
    );
    assert_eq!(
        s.runs
            .iter()
            .filter(|r| r.study == saddle_lab::report::Study::Baselines)
            .count(),
        5
    );
    // The sweep studies: every vehicle with every controller, and every mismatch case with
    // and without the adversary for every controller.
    for (study, n) in [
        (saddle_lab::report::Study::Vehicles, 4 * 5),
        (saddle_lab::report::Study::Mismatch, 8 * 2 * 6),
        (saddle_lab::report::Study::Gamma, 5),
        (saddle_lab::report::Study::Global, 7 + 20 * 7 + 3),
    ] {
        assert_eq!(
            s.runs.iter().filter(|r| r.study == study).count(),
            n,
            "{study}"
        );
    }
    for r in &s.runs {
        assert!(r.error.is_none(), "{} not flown: {:?}", r.name, r.error);
        assert!(r.sim_time_s > 0.0, "{}", r.name);
        // The sweep studies' files say `output.log = false` (241 runs); the global study's
        // main mission keeps its seven logs.
        let sweep = matches!(
            r.study,
            saddle_lab::report::Study::Vehicles
                | saddle_lab::report::Study::Mismatch
                | saddle_lab::report::Study::Gamma
        ) || r.name.starts_with("global_starts");
        assert_eq!(
            dir.join("logs").join(format!("{}.csv", r.name)).is_file(),
            !sweep,
            "log of {}",
            r.name
        );
        if r.controller.starts_with("learned") {
            assert!(r.critic_rel_error_vs_gare_initial.is_some(), "{}", r.name);
        }
    }
    let main = s.runs.iter().find(|r| r.name == "main").unwrap();
    assert!(!main.diverged, "{:?}", main.divergence);
    assert!(main.l2_gain_slack.is_some());
    // The default learned controller starts from a warm start that is not the answer.
    assert!(main.critic_rel_error_vs_gare_initial.unwrap() > 0.05);
    let att = s
        .runs
        .iter()
        .find(|r| r.study == saddle_lab::report::Study::Attenuation)
        .unwrap();
    assert!(att.attenuation_ratio.is_some());
    for f in ["summary.json", "report.md"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), s.runs.len());
    for nn in 2..=14 {
        let prefix = format!("fig{nn:02}_");
        let found = std::fs::read_dir(dir.join("figures")).unwrap().any(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.starts_with(&prefix) && n.ends_with(".png")
        });
        assert!(found, "figure {prefix}");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("figures/fig02_trajectory_3d.png"));
    assert!(md.contains("## Baselines"));
    // The mismatch study's figures, drawn from its 96 runs and shown under its table.
    for stem in saddle_lab::report::figures::MISMATCH_FIGURES {
        assert!(
            dir.join("figures").join(format!("{stem}.png")).is_file(),
            "{stem}"
        );
        assert!(md.contains(&format!("figures/{stem}.png")), "{stem}");
    }

    // Every run that does not continue another, flown alone from its file on disk with the
    // same duration (what `saddle run scenarios/paper/X.toml --duration 2` does), writes the
    // paper's log byte for byte. The attenuation test continues the 60 s main mission:
    // `attenuation_file_flown_alone_equals_the_paper_log` covers it.
    let alone = dir.join("alone");
    let mut compared = 0;
    for run in &RUNS {
        let s = scenario::load(repo().join(SCENARIO_DIR).join(run.file))
            .unwrap()
            .with_duration(2.0)
            .unwrap();
        if s.controller.after.is_some() || s.document.contains_key("sweep") {
            continue;
        }
        let f = scenario::fly::fly(&s, Some(&alone)).unwrap_or_else(|e| panic!("{e}"));
        let name = format!("{}.csv", s.name);
        assert_eq!(
            std::fs::read(f.log_path.unwrap()).unwrap(),
            std::fs::read(dir.join("logs").join(&name)).unwrap(),
            "{name}: the shipped file flown alone differs from the paper's run"
        );
        compared += 1;
    }
    // Less the attenuation test and the six sweep files (`saddle sweep` flies those).
    assert_eq!(compared, RUNS.len() - 7);
    let _ = std::fs::remove_dir_all(&dir);
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped folder holds exactly the paper's runs, and the binary embeds them as they are
/// on disk.
#[test]
fn paper_files_are_exactly_the_paper_runs() {
    let dir = repo().join(SCENARIO_DIR);
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    on_disk.sort();
    let mut runs: Vec<String> = RUNS.iter().map(|r| r.file.to_string()).collect();
    runs.sort();
    assert_eq!(on_disk, runs, "scenarios/paper/ and paper::RUNS differ");
    for r in &RUNS {
        assert_eq!(
            std::fs::read_to_string(dir.join(r.file)).unwrap(),
            r.text,
            "{}",
            r.file
        );
        let s = scenario::parse_as(r.text, r.file, r.file.trim_end_matches(".toml")).unwrap();
        assert!(
            s.description.contains("Fig")
                || s.description.contains("study")
                || s.description.contains("configuration"),
            "{}: the description says which figure or study: {}",
            r.file,
            s.description
        );
    }
    // Every file is one leader, but the attenuation test (flown after the main run) and the
    // six sweep files, which are their points: 20 vehicle runs, 96 mismatch runs, 5 γ
    // levels, and the global study's 7 main missions, 140 random starts and 3 attenuation
    // tests.
    let specs = studies(&PaperConfig::default()).unwrap();
    assert_eq!(specs.len(), RUNS.len() - 7 + 20 + 96 + 5 + 7 + 140 + 3);
    let main = specs.iter().find(|r| r.name == "main").unwrap();
    assert_eq!(main.chain().len(), 2);
    assert_eq!(main.chain()[1].name, "attenuation");
    assert_eq!(
        main.chain()[1].study,
        saddle_lab::report::Study::Attenuation
    );
}

/// `attenuation.toml` flown alone reads `main.toml` from disk (`controller.after`), flies it
/// without a log, and continues: the attenuation log equals the paper's, which flies the
/// embedded main run and then the attenuation test with the same controller.
#[test]
fn attenuation_file_flown_alone_equals_the_paper_log() {
    let cfg = PaperConfig {
        duration: Some(3.0),
        attenuation_duration: Some(2.0),
        ..PaperConfig::default()
    };
    let dir = out_dir("attenuation");
    let specs = studies(&cfg).unwrap();
    let main = specs.iter().find(|r| r.name == "main").unwrap();
    let flown = ScenarioBackend.fly(main, &dir.join("paper")).unwrap();
    assert_eq!(flown.len(), 2);
    // The disk chain with the same durations: main.toml is read by `chain_of`, so shorten it
    // through a copy of both files in a temporary folder.
    let copy = dir.join("files");
    std::fs::create_dir_all(&copy).unwrap();
    for (f, d) in [("main.toml", 3.0), ("attenuation.toml", 2.0)] {
        let s = scenario::load(repo().join(SCENARIO_DIR).join(f)).unwrap();
        let mut doc = s.with_duration(d).unwrap().document;
        doc.remove("name");
        std::fs::write(copy.join(f), toml::to_string(&doc).unwrap()).unwrap();
    }
    let att = scenario::load(copy.join("attenuation.toml")).unwrap();
    let f = scenario::fly::fly(&att, Some(&dir.join("alone"))).unwrap();
    assert!(
        !dir.join("alone/main.csv").exists(),
        "the earlier run flies without a log"
    );
    assert_eq!(
        std::fs::read(f.log_path.unwrap()).unwrap(),
        std::fs::read(dir.join("paper/attenuation.csv")).unwrap()
    );
    // Frozen: the critic the attenuation test ends with is the one the main run ended with.
    assert_eq!(
        flown[0].critic_rel_error.unwrap().1,
        flown[1].critic_rel_error.unwrap().1
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A backend that fails one run, diverges another and flies the rest as a synthetic hover.
struct Synthetic;

impl Backend for Synthetic {
    fn settings(&self, _runs: &[RunSpec]) -> Settings {
        Settings {
            vehicle: "synthetic".into(),
            tilt_limit_deg: 40.0,
            u_bar: None,
            adversary_bound: None,
            tilt_mechanism: "none".into(),
            gamma: 4.0,
            learning_rates: [10.0, 2.0, 2.0],
            exploration_s: 10.0,
            control_rate_hz: 500.0,
            plant_step_s: 1e-3,
            log_rate_hz: 100.0,
            duration_s: 1.0,
            window_s: 0.5,
            adversary: "none".into(),
            reference: "hover".into(),
        }
    }

    fn fly(&self, spec: &RunSpec, _log: &Path) -> Result<Vec<Flown>, FlyError> {
        if spec.name == "noise3" {
            return Err(FlyError::Failed {
                origin: "synthetic".into(),
                what: "set-up",
                source: "failure".into(),
            });
        }
        let mut tr = Trace::new(spec.name.clone(), spec.label.clone());
        for k in 0..=100 {
            let t = k as f64 * 0.01;
            tr.push(t, [0.1; 12], [0.0; 12], [0.0; 4], [0.1; 4], t, 0.04 * t);
        }
        let flown = Flown {
            trace: tr,
            divergence: (spec.name == "cmp_pid").then(|| "t = 1 s: synthetic".to_string()),
            crash: None,
            critic_rel_error: None,
            critic_updates_skipped: None,
            critic_learned: None,
            critic_hessian_rel_error: None,
            value_at_start: Some(0.0),
            gare_value_at_start: None,
            max_tilt_deg: None,
            policy_region: None,
        };
        Ok(spec
            .chain()
            .iter()
            .map(|run| {
                let mut f = flown.clone();
                f.trace.name = run.name.clone();
                f
            })
            .collect())
    }
}

#[test]
fn failed_and_diverged_runs_are_reported_not_fatal() {
    let cfg = PaperConfig::quick(1.0);
    let dir = out_dir("synthetic");
    let outcome = run_paper(&cfg, &Synthetic, &dir).expect("a failed run is not fatal");
    let runs = &outcome.summary.runs;
    assert_eq!(
        runs.len(),
        studies(&cfg).unwrap().len() + 1,
        "every spec plus the attenuation test"
    );
    let failed = runs.iter().find(|r| r.name == "noise3").unwrap();
    assert_eq!(failed.error.as_deref(), Some("synthetic: set-up: failure"));
    assert!(!failed.diverged);
    let pid = runs.iter().find(|r| r.name == "cmp_pid").unwrap();
    assert!(pid.diverged && pid.error.is_none());
    // ratio = t / (0.04 t) = 25 exactly (up to round-off).
    let main = runs.iter().find(|r| r.name == "main").unwrap();
    assert!((main.attenuation_ratio.unwrap() - 25.0).abs() < 1e-9);
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("**not flown** (synthetic: set-up: failure)"));
    assert!(md.contains("**diverged** (t = 1 s: synthetic)"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unwritable_output_is_a_typed_error() {
    let dir = out_dir("file");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("not_a_dir");
    std::fs::write(&file, b"x").unwrap();
    let err = run_paper(&PaperConfig::quick(1.0), &Synthetic, &file.join("out")).unwrap_err();
    assert!(matches!(err, PaperError::Output { .. }), "{err}");
    assert!(err.to_string().contains("not_a_dir"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// [`Synthetic`] that sets the cancellation flag from its fifth flight on, as Ctrl-C does.
struct CancelledMidway {
    cancel: saddle_lab::sweep::Cancel,
    flights: std::sync::atomic::AtomicUsize,
}

impl Backend for CancelledMidway {
    fn settings(&self, runs: &[RunSpec]) -> Settings {
        Synthetic.settings(runs)
    }

    fn fly(&self, spec: &RunSpec, log: &Path) -> Result<Vec<Flown>, FlyError> {
        if self
            .flights
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst)
            >= 4
        {
            self.cancel.cancel();
        }
        Synthetic.fly(spec, log)
    }
}

#[test]
fn a_cancellation_during_the_flights_writes_no_summary() {
    // With the attack study on: it shares the pool with the flights, and a cancellation
    // must stop the command the same way whichever of them is running.
    let cfg = PaperConfig {
        attack_budget: Some(6),
        threads: 2,
        ..PaperConfig::quick(1.0)
    };
    let dir = out_dir("cancelled");
    let backend = CancelledMidway {
        cancel: saddle_lab::sweep::Cancel::new(),
        flights: Default::default(),
    };
    let err = saddle_lab::paper::run_paper_with(&cfg, &backend, &dir, &backend.cancel)
        .expect_err("a cancelled run writes no outputs");
    let total = studies(&cfg).unwrap().len();
    match err {
        PaperError::Interrupted { flown, total: t } => {
            assert_eq!(t, total);
            // The flight that set the flag, and one the other thread began before it saw it.
            assert!((5..=6).contains(&flown), "{flown} of {total} flown");
        }
        e => panic!("not an interruption: {e}"),
    }
    assert!(!dir.join("summary.json").exists());
    assert!(!dir.join("report.md").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
