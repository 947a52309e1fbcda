//! The pieces a resumable sweep stands on: the fingerprint tells sweeps apart (and not
//! layouts of one file), a cancelled runner starts no run, and tables written from the
//! journal equal tables written from the runs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use saddle_lab::scenario;
use saddle_lab::sweep::{
    self, folder, Cancel, JournalWriter, PlannedRun, RunContext, RunOne, RunOutcome, RunStatus,
    SweepInfo, TableFormat,
};

const SWEEP: &str = r#"
schema_version = 1
name = "fp"
[controller]
kind = "lqr"
[sweep]
seeds = 3
grid = { "controller.gamma" = [2.0, 4.0] }
"#;

/// A runner that flies nothing: metrics from the run's index, a NaN with odd bits.
struct Toy;

impl RunOne for Toy {
    fn metric_names(&self) -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    fn run(&self, run: &PlannedRun, _ctx: &RunContext) -> RunOutcome {
        RunOutcome {
            status: RunStatus::Completed,
            diagnostic: String::new(),
            metrics: vec![
                run.index as f64 / 3.0,
                f64::from_bits(0xfff8_0000_0000_0042),
            ],
        }
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn fp(text: &str) -> String {
    let s = scenario::parse(text, "fp.toml").unwrap();
    sweep::fingerprint(&s, &sweep::expand(&s).unwrap())
}

#[test]
fn the_fingerprint_changes_with_the_runs_not_with_the_layout() {
    let base = fp(SWEEP);
    assert_eq!(base.len(), 16);
    assert_eq!(base, fp(SWEEP), "stable");
    let commented = SWEEP.replace("[controller]", "# a comment\n[controller]  ");
    assert_eq!(base, fp(&commented));
    assert_ne!(base, fp(&SWEEP.replace("seeds = 3", "seeds = 4")));
    assert_ne!(base, fp(&SWEEP.replace("4.0]", "4.5]")));
    assert_ne!(base, fp(&SWEEP.replace("\"fp\"", "\"fq\"")));
    // A value every run inherits.
    assert_ne!(
        base,
        fp(&SWEEP.replace("kind = \"lqr\"", "kind = \"lqr\"\ngamma = 3.0"))
    );
}

#[test]
fn a_cancelled_runner_starts_no_run_and_the_journal_gives_the_same_tables() {
    let s = scenario::parse(SWEEP, "fp.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let info = SweepInfo::new(&s, &runs, None);
    let ctx = RunContext { log_dir: None };
    let spec = saddle_lab::sweep::SweepSpec::of(&s).unwrap().unwrap();
    let names = Toy.metric_names();
    // Parquet stores the NaN's bits: the journal must keep them.
    let format = if sweep::PARQUET_SUPPORTED {
        TableFormat::Both
    } else {
        TableFormat::Csv
    };
    let whole = tmp("whole");
    let all = sweep::run_all(&runs, &Toy, &ctx, 2, &|_| {}).unwrap();
    sweep::write_sweep_outputs(&whole, &info, &spec, &names, &all, format).unwrap();

    // Cancelled before the start: nothing flies.
    let cancel = Cancel::new();
    cancel.cancel();
    let none = sweep::run_until(&runs, &Toy, &ctx, 2, &cancel, &|_| {}).unwrap();
    assert!(none.is_empty());

    // Cancelled after the second run: the journal holds what flew, in whatever order.
    let part = tmp("part");
    sweep::write_manifest(&part, &info, &spec, &names, format).unwrap();
    let (journal, held) = JournalWriter::open(&part).unwrap();
    assert!(held.entries.is_empty());
    let cancel = Cancel::new();
    let done = AtomicUsize::new(0);
    let flown = sweep::run_until(&runs, &Toy, &ctx, 1, &cancel, &|r| {
        journal.append(r).unwrap();
        if done.fetch_add(1, Ordering::SeqCst) == 1 {
            cancel.cancel();
        }
    })
    .unwrap();
    assert_eq!(flown.len(), 2);
    drop(journal);
    match folder::inspect(&part).unwrap() {
        sweep::FolderState::Sweep { manifest, journal } => {
            assert!(manifest.indices.is_empty(), "no table yet");
            assert_eq!(manifest.fingerprint, info.fingerprint);
            assert_eq!(journal.entries.len(), 2);
        }
        other => panic!("{other:?}"),
    }

    // Resumed: the journal's runs and the rest give the uninterrupted tables.
    let (journal, held) = JournalWriter::open(&part).unwrap();
    let mut records: Vec<_> = held
        .entries
        .iter()
        .map(|e| e.to_record(runs[e.index].params.clone()))
        .collect();
    let rest: Vec<PlannedRun> = runs
        .iter()
        .filter(|r| !held.entries.iter().any(|e| e.index == r.index))
        .cloned()
        .collect();
    let more = sweep::run_all(&rest, &Toy, &ctx, 2, &|r| journal.append(r).unwrap()).unwrap();
    records.extend(more);
    records.sort_by_key(|r| r.index);
    sweep::write_sweep_outputs(&part, &info, &spec, &names, &records, format).unwrap();
    let tables: &[&str] = if sweep::PARQUET_SUPPORTED {
        &["results.csv", "results.parquet", "sweep.json"]
    } else {
        &["results.csv", "sweep.json"]
    };
    for f in tables {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(part.join(f)).unwrap(),
            "{f}"
        );
    }
    // The odd NaN survived the journal with its bits.
    let c = sweep::journal::read(&part).unwrap().unwrap();
    assert!(c
        .entries
        .iter()
        .all(|e| e.outcome.metrics[1].to_bits() == 0xfff8_0000_0000_0042));
    // --force's clearing leaves an empty folder.
    let removed = folder::clear(&part, Some(&info_manifest(&part))).unwrap();
    assert_eq!(removed.len(), tables.len() + 2);
    assert!(matches!(
        folder::inspect(&part).unwrap(),
        sweep::FolderState::Empty
    ));
    for d in [whole, part] {
        let _ = std::fs::remove_dir_all(d);
    }
}

fn info_manifest(dir: &std::path::Path) -> sweep::Manifest {
    sweep::read_manifest(dir).unwrap()
}
