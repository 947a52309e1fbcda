//! A diverging run is a `diverged` row with its diagnostic, its partial log is kept, and the
//! sweep finishes the other runs; a panicking runner gives a `failed` row.

use saddle_lab::scenario;
use saddle_lab::sweep::{
    self, FlightRunner, PlannedRun, RunContext, RunOne, RunOutcome, RunStatus,
};

/// Three hover runs; the middle one is deliberately unstable: a 40 N step on the thrust
/// channel from 0.5 s (about 8 g on a 0.5 kg Bebop 2) drives the position error past the
/// 3 m divergence bound within a second, whatever the controller does with its 4 rotors.
/// The adversary box is opened (`adversary_bound = inf`): the default would clamp the step
/// to half the rotors' authority, which the controller rejects.
const SWEEP: &str = r#"
schema_version = 1
name = "div"
[reference]
kind = "hover"
position = [0.0, 0.0, -1.0]
[controller]
kind = "hinf"
adversary_bound = [inf, inf, inf, inf]
[adversary]
kind = "none"
[plant]
rotor_limits = false
[sim]
duration = 3.0
metrics_window = 1.5
[sim.divergence]
position_error = 3.0
[sweep]
list = [
  { "adversary.signals" = [] },
  { "adversary.signals" = [{ kind = "step", amplitude = [40.0, 0.0, 0.0, 0.0], time = 0.5 }] },
  { "adversary.signals" = [{ kind = "step", amplitude = [0.01, 0.0, 0.0, 0.0], time = 0.5 }] },
]
"#;

#[test]
fn a_diverging_run_keeps_its_partial_log_and_the_sweep_carries_on() {
    let s = scenario::parse(SWEEP, "div.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let dir = std::env::temp_dir().join(format!("saddle-div-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let ctx = RunContext {
        log_dir: Some(dir.join("logs")),
    };
    let records = sweep::run_all(&runs, &FlightRunner, &ctx, 2, &|_| {}).unwrap();
    let status: Vec<RunStatus> = records.iter().map(|r| r.outcome.status).collect();
    assert_eq!(
        status,
        [
            RunStatus::Completed,
            RunStatus::Diverged,
            RunStatus::Completed
        ],
        "{records:#?}"
    );
    let bad = &records[1].outcome;
    assert!(
        bad.diagnostic.contains("PositionError"),
        "{}",
        bad.diagnostic
    );
    let names = FlightRunner.metric_names();
    let t_div = bad.metrics[names.iter().position(|n| n == "diverged_at_s").unwrap()];
    assert!(t_div > 0.5 && t_div < 3.0, "diverged at {t_div}");
    // The partial log exists and ends near the divergence time (logged at 100 Hz).
    let log = std::fs::read_to_string(dir.join("logs/div-1.csv")).unwrap();
    let last_t: f64 = log
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        last_t <= t_div && last_t > t_div - 0.02,
        "log ends at {last_t}, diverged at {t_div}"
    );
    assert!(log.lines().count() > 50);
    // The full logs of the others.
    for i in [0, 2] {
        let l = std::fs::read_to_string(dir.join(format!("logs/div-{i}.csv"))).unwrap();
        assert_eq!(l.lines().count(), 1 + 301, "run {i}");
    }
    // The results table says so.
    let m = sweep::write_outputs(
        &dir,
        &sweep::SweepInfo::new(&s, &runs, None),
        &saddle_lab::sweep::SweepSpec::of(&s)
            .unwrap()
            .unwrap()
            .columns(),
        &names,
        &records,
    )
    .unwrap();
    assert_eq!(m.status_counts.get("diverged"), Some(&1));
    let table = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert!(
        table.lines().nth(2).unwrap().contains(",diverged,"),
        "{table}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

struct Panicky;

impl RunOne for Panicky {
    fn metric_names(&self) -> Vec<String> {
        vec!["x".into()]
    }
    fn run(&self, run: &PlannedRun, _: &RunContext) -> RunOutcome {
        if run.index == 1 {
            panic!("boom in run {}", run.index);
        }
        RunOutcome {
            status: RunStatus::Completed,
            diagnostic: String::new(),
            metrics: vec![run.index as f64],
        }
    }
}

#[test]
fn a_panicking_run_is_a_failed_row() {
    let s = scenario::parse("schema_version = 1\n[sweep]\nseeds = 3\n", "p.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let ctx = RunContext { log_dir: None };
    let records = sweep::run_all(&runs, &Panicky, &ctx, 2, &|_| {}).unwrap();
    assert_eq!(records[0].outcome.metrics, vec![0.0]);
    assert_eq!(records[1].outcome.status, RunStatus::Failed);
    assert!(records[1].outcome.diagnostic.contains("boom in run 1"));
    assert!(records[1].outcome.metrics[0].is_nan());
    assert_eq!(records[2].outcome.metrics, vec![2.0]);
}
