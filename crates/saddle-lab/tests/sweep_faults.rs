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
