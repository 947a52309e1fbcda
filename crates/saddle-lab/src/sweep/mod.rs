//! Sweeps: many runs of one scenario over a grid or list of parameters and seeds.
//!
//! A scenario file with a `[sweep]` table describes the runs:
//!
//! ```toml
//! [sweep]
//! seeds = 4                               # seeds 0..4; or a list: seeds = [1, 7, 42]
//! grid = { "controller.gamma" = [2.0, 4.0, 8.0], "plant.motor_lag" = [false, true] }
//! list = [                                # optional: explicit combinations
//!   { "controller.kind" = "learned" },
//!   { "controller.kind" = "hinf" },
//! ]
//! ```
//!
//! The runs are the product list × grid × seeds, in that nesting (seeds fastest, grid keys in
//! sorted order, the last key fastest), numbered from 0; the numbering depends only on the
//! file, so a shard (`--shard I/N`: the runs with `index % N == I`) is a deterministic part
//! and `saddle merge` can join the parts into exactly the table of the unsharded sweep.
//! Each parameter is a dotted path into the scenario (`perturbations.faults[0].time` indexes
//! arrays); every run's document is validated before any run starts, so a typo in a sweep is
//! an input error naming the path, not a failure hours in.
//!
//! A sweep survives interruption: its manifest is written before the first run, each run is
//! appended to a journal as it finishes ([`journal`]), and the ordered tables are written
//! from the journal at the end, so a sweep stopped at any point resumes with the runs that
//! are missing and ends with the tables an uninterrupted sweep writes ([`folder`] tells what
//! an output folder holds). One process at a time writes into a folder ([`lock`]).

pub mod columns;
pub mod command;
pub mod folder;
pub mod journal;
pub mod lock;
#[cfg(feature = "parquet")]
pub mod parquet_table;
pub mod runner;
pub mod shard;
pub mod table;

pub use folder::{FolderState, OUTPUT_FILES};
pub use journal::{Entry, JournalWriter, JOURNAL_FILE};
pub use lock::{FolderLock, LockError, LOCK_FILE};
pub use runner::{
    run_all, run_until, Cancel, FlightRunner, RunContext, RunOne, RunOutcome, RunRecord, RunStatus,
};
pub use shard::{SchedulerError, Shard, ShardError, ShardRequest, ShardRequestError};
pub use table::{
    merge, param_kinds, read_manifest, write_manifest, write_outputs, write_sweep_outputs,
    Manifest, MergeReport, ParamKind, PartReport, SweepError, SweepInfo, TableFormat,
    PARQUET_BUILD_HINT, PARQUET_SUPPORTED,
};

use crate::scenario::{self, de, error::join, ErrorKind, Scenario, ScenarioError};

/// Most runs one sweep may expand to: each run's validated document is kept in memory
/// before any flies, so a count like `9223372036854775807` must be refused, not allocated.
pub const MAX_RUNS: usize = 1_000_000;

/// The `[sweep]` table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepSpec {
    /// Seeds to run each combination with; `None`: the scenario's own `seed`.
    pub seeds: Option<Vec<u64>>,
    /// Parameter path → values; the runs take every combination.
    pub grid: Vec<(String, Vec<toml::Value>)>,
    /// Explicit combinations (path → value), each crossed with the grid.
    pub list: Vec<Vec<(String, toml::Value)>>,
}

/// One run of a sweep, ready to fly.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// Position in the full (unsharded) sweep, from 0.
    pub index: usize,
    /// Run identifier `<name>-<index>` (zero-padded), also its log's file stem.
    pub id: String,
    /// Its seed.
    pub seed: u64,
    /// The parameters it sets (path, value), in column order.
    pub params: Vec<(String, toml::Value)>,
    /// The scenario with the parameters and seed applied, validated.
    pub scenario: Scenario,
}

impl SweepSpec {
    /// The `[sweep]` table of `s`'s document, read and checked; `None` without one.
    pub fn of(s: &Scenario) -> Result<Option<Self>, ScenarioError> {
        match s.document.get("sweep") {
            None => Ok(None),
            Some(_) => {
                let table = de::section(&s.document, "sweep", &s.origin)?;
                Self::from_table(&table, &s.origin).map(Some)
            }
        }
    }

    /// Reads a `[sweep]` table, naming `sweep.*` fields in errors.
    pub fn from_table(t: &toml::Table, origin: &str) -> Result<Self, ScenarioError> {
        let mut spec = SweepSpec::default();
        for key in t.keys() {
            if !["seeds", "grid", "list"].contains(&key.as_str()) {
                let mut reason = "unknown key".to_string();
                if let Some(s) = scenario::error::did_you_mean(key, ["seeds", "grid", "list"]) {
                    reason = format!("{reason}; did you mean `{s}`?");
                }
                return Err(ScenarioError::new(
                    ErrorKind::UnknownKey,
                    origin,
                    join("sweep", key),
                    reason,
                ));
            }
        }
        if let Some(v) = t.get("seeds") {
            spec.seeds = Some(match v {
                toml::Value::Integer(n) if *n as u64 > MAX_RUNS as u64 => {
                    return Err(ScenarioError::invalid(
                        origin,
                        "sweep.seeds",
                        format!("{n} seeds is above the limit of {MAX_RUNS} runs per sweep"),
                    ))
                }
                toml::Value::Integer(n) if *n > 0 => (0..*n as u64).collect(),
                toml::Value::Integer(n) => {
                    return Err(ScenarioError::invalid(
                        origin,
                        "sweep.seeds",
                        format!("a count must be positive, got {n}"),
                    ))
                }
                _ => {
                    let s: Vec<u64> = de::read(v, "sweep.seeds", origin)?;
                    if s.is_empty() {
                        return Err(ScenarioError::invalid(
                            origin,
                            "sweep.seeds",
                            "must not be empty",
                        ));
                    }
                    s
                }
            });
        }
        if let Some(v) = t.get("grid") {
            let g = v.as_table().ok_or_else(|| {
                ScenarioError::new(ErrorKind::Type, origin, "sweep.grid", "expected a table")
            })?;
            for (path, values) in g {
                let field = join("sweep.grid", path);
                let arr = values.as_array().ok_or_else(|| {
                    ScenarioError::new(
                        ErrorKind::Type,
                        origin,
                        &field,
                        format!("expected an array of values, found {}", values.type_str()),
                    )
                })?;
                if arr.is_empty() {
                    return Err(ScenarioError::invalid(origin, field, "must not be empty"));
                }
                check_path(path, origin, &field)?;
                spec.grid.push((path.clone(), arr.clone()));
            }
        }
        if let Some(v) = t.get("list") {
            let arr = v.as_array().ok_or_else(|| {
                ScenarioError::new(
                    ErrorKind::Type,
                    origin,
                    "sweep.list",
                    "expected an array of tables",
                )
            })?;
            for (i, e) in arr.iter().enumerate() {
                let field = format!("sweep.list[{i}]");
                let tab = e.as_table().ok_or_else(|| {
                    ScenarioError::new(ErrorKind::Type, origin, &field, "expected a table")
                })?;
                let mut entry = Vec::new();
                for (path, value) in tab {
                    check_path(path, origin, &join(&field, path))?;
                    entry.push((path.clone(), value.clone()));
                }
                spec.list.push(entry);
            }
        }
        match spec.checked_len() {
            Some(n) if n <= MAX_RUNS => Ok(spec),
            _ => Err(ScenarioError::invalid(
                origin,
                "sweep",
                format!(
                    "list x grid x seeds is more than the limit of {MAX_RUNS} runs per sweep \
                     (split it into several files or use fewer values)"
                ),
            )),
        }
    }

    /// The number of runs, `None` if it overflows.
    fn checked_len(&self) -> Option<usize> {
        let grid = self
            .grid
            .iter()
            .try_fold(1usize, |acc, (_, v)| acc.checked_mul(v.len()))?;
        self.list
            .len()
            .max(1)
            .checked_mul(grid)?
            .checked_mul(self.seeds.as_ref().map_or(1, Vec::len))
    }

    /// The parameter paths in column order: list paths by first appearance, then grid paths.
    pub fn columns(&self) -> Vec<String> {
        let mut cols: Vec<String> = Vec::new();
        let list_paths = self.list.iter().flatten().map(|(p, _)| p);
        for p in list_paths.chain(self.grid.iter().map(|(p, _)| p)) {
            if !cols.contains(p) {
                cols.push(p.clone());
            }
        }
        cols
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.list.len().max(1)
            * self.grid.iter().map(|(_, v)| v.len()).product::<usize>()
            * self.seeds.as_ref().map_or(1, Vec::len)
    }

    /// Whether the sweep has no runs (never, once read: every part is non-empty).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Paths that a sweep must not set: they describe the sweep itself or identify the run.
fn check_path(path: &str, origin: &str, field: &str) -> Result<(), ScenarioError> {
    let head = path.split(['.', '[']).next().unwrap_or("");
    if ["sweep", "schema_version", "name", "seed"].contains(&head) {
        return Err(ScenarioError::invalid(
            origin,
            field,
            format!("a sweep cannot set `{head}` (use `sweep.seeds` for seeds)"),
        ));
    }
    if !scenario::TOP_LEVEL_KEYS.contains(&head) {
        let mut reason = format!("`{path}` is not a scenario path");
        if let Some(s) = scenario::error::did_you_mean(head, scenario::TOP_LEVEL_KEYS) {
            reason = format!("{reason}; did you mean `{s}`?");
        }
        return Err(ScenarioError::new(
            ErrorKind::UnknownKey,
            origin,
            field,
            reason,
        ));
    }
    Ok(())
}

/// Every run of the sweep of `base` (a single run if it has no `[sweep]` table), each
/// validated. The first invalid run's error names the field and the run's parameters.
pub fn expand(base: &Scenario) -> Result<Vec<PlannedRun>, ScenarioError> {
    let spec = SweepSpec::of(base)?.unwrap_or_default();
    let mut doc = base.document.clone();
    doc.remove("sweep");
    let lists: Vec<Vec<(String, toml::Value)>> = if spec.list.is_empty() {
        vec![Vec::new()]
    } else {
        spec.list.clone()
    };
    let seeds = spec.seeds.clone().unwrap_or_else(|| vec![base.seed]);
    let total = spec.len();
    let mut runs = Vec::with_capacity(total);
    for list_entry in &lists {
        // Grid combinations in mixed radix, the last key fastest.
        let combos: usize = spec.grid.iter().map(|(_, v)| v.len()).product();
        for g in 0..combos {
            let mut params = list_entry.clone();
            let mut rest = g;
            let mut picks = vec![0usize; spec.grid.len()];
            for (k, (_, values)) in spec.grid.iter().enumerate().rev() {
                picks[k] = rest % values.len();
                rest /= values.len();
            }
            for (k, (path, values)) in spec.grid.iter().enumerate() {
                params.retain(|(p, _)| p != path);
                params.push((path.clone(), values[picks[k]].clone()));
            }
            for &seed in &seeds {
                let index = runs.len();
                let id = run_id(&base.name, index, total);
                let mut d = doc.clone();
                for (path, value) in &params {
                    scenario::set_path(&mut d, path, value.clone()).map_err(|e| {
                        let section = if spec.grid.iter().any(|(p, _)| p == path) {
                            "sweep.grid"
                        } else {
                            "sweep.list"
                        };
                        ScenarioError::invalid(&base.origin, join(section, path), e.to_string())
                    })?;
                }
                d.insert("seed".into(), toml::Value::Integer(seed as i64));
                d.insert("name".into(), toml::Value::String(id.clone()));
                let scenario = scenario::from_table(d, &base.origin, &id).map_err(|e| {
                    ScenarioError::new(
                        e.kind,
                        &e.origin,
                        e.field,
                        format!("{} (in sweep run {index}: {})", e.reason, describe(&params)),
                    )
                })?;
                let mut ordered = Vec::new();
                for c in spec.columns() {
                    if let Some((_, v)) = params.iter().find(|(p, _)| *p == c) {
                        ordered.push((c, v.clone()));
                    }
                }
                runs.push(PlannedRun {
                    index,
                    id,
                    seed,
                    params: ordered,
                    scenario,
                });
            }
        }
    }
    Ok(runs)
}

/// `a = 1, b = "x"` for messages.
pub fn describe(params: &[(String, toml::Value)]) -> String {
    if params.is_empty() {
        return "no parameters".into();
    }
    params
        .iter()
        .map(|(p, v)| format!("{p} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The identifier of run `index` of a sweep of `total` runs named `name`: `<name>-<index>`,
/// the index zero-padded to the width of the last one so that the logs sort in run order.
pub fn run_id(name: &str, index: usize, total: usize) -> String {
    let width = total.saturating_sub(1).to_string().len().max(1);
    format!("{name}-{index:0width$}")
}

/// The saddle version written into manifests and fingerprints: a build of another version
/// may fly the same file differently, so its folders are not resumed or merged with this
/// one's.
pub const SADDLE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// FNV-1a, 64 bits: a fixed, documented function of the bytes (the same on every platform and
/// release, unlike `std`'s hasher), used to tell sweeps apart, not for security.
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }

    fn feed(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// A field followed by a separator, so that moving bytes between fields changes the hash.
    fn field(&mut self, bytes: &[u8]) {
        self.feed(bytes);
        self.feed(&[0]);
    }
}

/// The fingerprint of a sweep: 16 hex digits of FNV-1a (64 bits) over the saddle version,
/// the scenario's canonical TOML text, and every run of the full (unsharded) sweep: its
/// index, identifier, seed and canonical validated document. Comments and layout of the file
/// do not change it; any value that changes a run does. Every shard of one sweep has the same
/// fingerprint; `saddle merge` and `saddle sweep --resume` refuse folders whose fingerprint
/// differs.
pub fn fingerprint(base: &Scenario, runs: &[PlannedRun]) -> String {
    let mut h = Fnv1a::new();
    h.field(b"saddle sweep fingerprint 1");
    h.field(SADDLE_VERSION.as_bytes());
    h.field(canonical(&base.document).as_bytes());
    h.field(runs.len().to_string().as_bytes());
    for r in runs {
        h.field(format!("{}\t{}\t{}", r.index, r.id, r.seed).as_bytes());
        h.field(canonical(&r.scenario.document).as_bytes());
    }
    format!("{:016x}", h.0)
}

/// A document's TOML text as the `toml` crate writes it (keys in a fixed order, no comments).
fn canonical(doc: &toml::Table) -> String {
    toml::to_string(doc).unwrap_or_default()
}
