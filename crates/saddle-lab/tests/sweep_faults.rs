//! Fault injection is a scenario option: each fault, set from a sweep's
//! list, reaches the simulation and changes the flight from its onset on. The vehicle flies
//! a figure eight from on the reference, so its rotors and measurements keep changing (at an
//! exact hover a rotor stuck at its hover thrust, or a held measurement, would change nothing).

use saddle_lab::scenario;
use saddle_lab::sweep::{self, FlightRunner, RunContext, RunOne, RunStatus};

const FAULTS: &str = r#"
schema_version = 1
name = "faults"
[reference]
kind = "figure8"
angular_rate = 0.5
[controller]
kind = "hinf"
[adversary]
kind = "none"
[sim]
duration = 4.0
metrics_window = 2.0
[sim.initial]
on_reference = true
[sweep]
list = [
  { "perturbations.faults" = [] },
  { "perturbations.faults" = [{ kind = "rotor_loss", rotor = 1, fraction = 0.3, time = 2.0 }] },
  { "perturbations.faults" = [{ kind = "stuck_rotor", rotor = 2, time = 2.0 }] },
  { "perturbations.faults" = [{ kind = "sensor_dropout", start = 2.0, end = 2.5 }] },
]
"#;

#[test]
fn each_fault_changes_the_flight_after_its_onset_only() {
    let s = scenario::parse(FAULTS, "faults.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let dir = std::env::temp_dir().join(format!("saddle-faults-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let ctx = RunContext {
        log_dir: Some(dir.join("logs")),
    };
    let records = sweep::run_all(&runs, &FlightRunner, &ctx, 2, &|_| {}).unwrap();
    let names = FlightRunner.metric_names();
    let cost = names.iter().position(|n| n == "cost_integral").unwrap();
    let log = |i: usize| std::fs::read_to_string(dir.join(format!("logs/faults-{i}.csv"))).unwrap();
    let clean = log(0);
    for (i, r) in records.iter().enumerate().skip(1) {
        assert_ne!(r.outcome.status, RunStatus::Failed, "{r:?}");
        // Same flight up to the onset at t = 2 s (log rows 0..=200 at 100 Hz, header first),
        // compared on the clean log's columns (an attacked run also logs what was measured)...
        let faulted = log(i);
        let cols = clean.lines().next().unwrap().split(',').count();
        let rows = |text: &str| -> Vec<Vec<String>> {
            text.lines()
                .map(|l| l.split(',').take(cols).map(str::to_string).collect())
                .collect()
        };
        let (a, b) = (rows(&clean), rows(&faulted));
        assert!(a[..=200] == b[..=200], "run {i} differs before the fault");
        // ... and a different one after it (a stuck rotor may end the run as diverged: the
        // last row both logs hold is compared).
        let k = a.len().min(b.len()) - 1;
        assert!(k > 201, "run {i} ended at row {k}");
        assert!(a[k] != b[k], "run {i}: fault had no effect by row {k}");
        assert_ne!(r.outcome.metrics[cost], records[0].outcome.metrics[cost]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped fault study measures after the faults strike (its window is the 4 s after
/// t = 4 s), so each fault shows against the same hover without one: measured 0.22 m
/// (rotor loss), 0.14 m (stuck rotor) and 0.019 m (dropout) against 0.018 m.
#[test]
fn shipped_fault_study_shows_each_fault() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/faults.toml");
    let s = scenario::load(&path).unwrap();
    let runs = sweep::expand(&s).unwrap();
    let ctx = RunContext { log_dir: None };
    let records = sweep::run_all(&runs, &FlightRunner, &ctx, 2, &|_| {}).unwrap();
    let names = FlightRunner.metric_names();
    let rms = names
        .iter()
        .position(|n| n == "rms_position_error_m")
        .unwrap();
    let clean_text = std::fs::read_to_string(&path)
        .unwrap()
        .split("[[perturbations.faults]]")
        .next()
        .unwrap()
        .to_string();
    let clean = scenario::parse(&clean_text, "faults-clean.toml").unwrap();
    let base = scenario::fly::fly(&clean, None)
        .unwrap()
        .metrics
        .rms_position_error_m;
    let faulted: Vec<f64> = records.iter().map(|r| r.outcome.metrics[rms]).collect();
    // Rotor loss and stuck rotor: several times the clean error; the 0.5 s dropout: above it.
    assert!(faulted[0] > 5.0 * base, "{faulted:?} vs {base}");
    assert!(faulted[1] > 5.0 * base, "{faulted:?} vs {base}");
    assert!(faulted[2] > base, "{faulted:?} vs {base}");
}
