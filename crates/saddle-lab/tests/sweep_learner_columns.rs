//! A sweep's results table says how many least-squares updates the learned controller
//! skipped (`critic_held_updates`, `critic_rejected_targets`) and whether it learned
//! (`learned`: 0 when more than half were skipped), and `NaN` for a baseline.

use saddle_lab::scenario;
use saddle_lab::sweep::{self, FlightRunner, RunContext, RunOne, RunStatus};

/// One second at hover: the default learned controller (its 156 off-trajectory samples
/// identify the critic from the start), the same with a 10-slot stack (never full rank, so
/// every least-squares update is held: t = 0, 0.1, ..., 1.0 s), and the H∞ baseline.
const SWEEP: &str = r#"
schema_version = 1
name = "cols"
[reference]
kind = "hover"
position = [0.0, 0.0, -1.0]
[adversary]
kind = "none"
[sim]
duration = 1.0
metrics_window = 0.5
[sweep]
list = [
  { "controller.kind" = "learned" },
  { "controller.kind" = "learned", "controller.learner" = { stack = { capacity = 10 } } },
  { "controller.kind" = "hinf" },
]
"#;

#[test]
fn learner_columns_count_skipped_updates_and_are_nan_for_baselines() {
    let s = scenario::parse(SWEEP, "cols.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let records = sweep::run_all(
        &runs,
        &FlightRunner,
        &RunContext { log_dir: None },
        1,
        &|_| {},
    )
    .unwrap();
    let names = FlightRunner.metric_names();
    let col = |name: &str| names.iter().position(|n| n == name).unwrap();
    let (held, rejected) = (col("critic_held_updates"), col("critic_rejected_targets"));
    let learned = col("learned");
    let rows: Vec<(f64, f64, f64)> = records
        .iter()
        .map(|r| {
            assert_eq!(r.outcome.status, RunStatus::Completed, "{:?}", r.outcome);
            let m = &r.outcome.metrics;
            (m[held], m[rejected], m[learned])
        })
        .collect();
    println!("held / rejected / learned per run: {rows:?}");
    assert_eq!(rows[0], (0.0, 0.0, 1.0));
    // Every target held, and a run that completed all the same: not learned.
    assert_eq!(rows[1], (11.0, 0.0, 0.0));
    assert!(rows[2].0.is_nan() && rows[2].1.is_nan() && rows[2].2.is_nan());
}
