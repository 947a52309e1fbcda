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

/// RMS of the logged position error over the samples with `t >= from`, computed here from the
/// log itself.
fn rms_from(log: &saddle_lab::sim::Log, from: f64) -> f64 {
    let rows: Vec<_> = log.rows.iter().filter(|r| r.t >= from).collect();
    let sum: f64 = rows
        .iter()
        .map(|r| r.error[..3].iter().map(|e| e * e).sum::<f64>())
        .sum();
    (sum / rows.len() as f64).sqrt()
}

/// A fault run reports the position error from the fault onset on, whatever its final window:
/// with the shipped study's window widened to the whole 8 s run (the window that hid its faults
/// behind the take-off), `rms_after_fault_m` still shows each fault, and it is the RMS of the
/// logged errors from t = 4 s. A run without faults has none of these metrics (absent from
/// result.json, `NaN` in the table).
#[test]
fn fault_runs_report_the_error_after_the_fault() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/faults.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("metrics_window = 4.0", "metrics_window = 8.0");
    let s = scenario::parse(&text, "faults-whole.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let names = FlightRunner.metric_names();
    let col = names.iter().position(|c| c == "rms_after_fault_m").unwrap();
    let mut whole = Vec::new();
    let mut after = Vec::new();
    for run in &runs {
        let f = scenario::fly::fly(&run.scenario, None).unwrap();
        assert_eq!(f.metrics.fault_time_s, Some(4.0));
        let got = f.metrics.rms_after_fault_m.unwrap();
        let direct = rms_from(&f.result.log, 4.0);
        // The same sum in the same order: equal to round-off.
        assert!((got - direct).abs() <= 1e-12 * direct, "{got} vs {direct}");
        assert_eq!(f.metric_values()[col], got);
        whole.push(f.metrics.rms_position_error_m);
        after.push(got);
    }
    let clean_text = text.split("[[perturbations.faults]]").next().unwrap();
    let clean = scenario::parse(clean_text, "faults-clean.toml").unwrap();
    let f = scenario::fly::fly(&clean, None).unwrap();
    assert!(f.metrics.rms_after_fault_m.is_none() && f.metrics.fault_time_s.is_none());
    assert!(f.metric_values()[col].is_nan());
    let json = serde_json::to_value(&f.metrics).unwrap();
    assert!(json.get("rms_after_fault_m").is_none(), "{json}");
    // Over the whole run the take-off dominates: each fault is within 10 % of the clean hover.
    // After the fault the rotor faults are several times the clean error over the same 4 s,
    // and the dropout is above it.
    let whole_clean = f.metrics.rms_position_error_m;
    for w in &whole {
        assert!(
            (w / whole_clean - 1.0).abs() < 0.1,
            "{whole:?} vs {whole_clean}"
        );
    }
    let clean_after = rms_from(&f.result.log, 4.0);
    assert!(after[0] > 5.0 * clean_after, "{after:?} vs {clean_after}");
    assert!(after[1] > 5.0 * clean_after, "{after:?} vs {clean_after}");
    assert!(after[2] > clean_after, "{after:?} vs {clean_after}");
}
