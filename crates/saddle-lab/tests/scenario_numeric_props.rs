//! Every numeric key of the scenario schema, set to an extreme value, neither panics nor
//! hangs: the file is refused with an error naming a field, or its estimate
//! (`saddle_lab::resources::flight`) is above the limits and it is refused at load time, or it
//! flies to an end (completed, diverged, crashed, or a typed failure) within a time bound.
//!
//! The keys are every number and numeric array of `scenarios/defaults.toml` (the documented
//! schema), the vehicle file's fields and the learner's counts. Each case lays one or two
//! extreme values (zero, negative, subnormal, huge, non-finite, the largest integers) over a
//! short mission (0.4 s) and flies what loads, with each controller kind.
//!
//! The time bound: a flight the estimate puts under 1 s of release-build wall time gets 120 s
//! here. The test profile is slower than release (several times, not a hundred), so a case
//! that runs out the bound is a hang or an estimate wrong by two orders of magnitude, and
//! either is a failure.

use std::sync::mpsc;
use std::time::Duration;

use proptest::prelude::*;
use saddle_lab::resources::{self, Limits};
use saddle_lab::scenario;

/// Dotted paths of every numeric key of the defaults file, with whether each is an array.
fn numeric_keys() -> Vec<(String, bool)> {
    fn walk(t: &toml::Table, prefix: &str, out: &mut Vec<(String, bool)>) {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Integer(_) | toml::Value::Float(_) => out.push((path, false)),
                toml::Value::Array(a)
                    if !a.is_empty() && a.iter().all(|x| x.is_float() || x.is_integer()) =>
                {
                    out.push((path, true))
                }
                toml::Value::Table(t) => walk(t, &path, out),
                _ => {}
            }
        }
    }
    let doc: toml::Table = scenario::DEFAULTS_TOML.parse().expect("defaults parse");
    let mut keys = Vec::new();
    walk(&doc, "", &mut keys);
    keys.retain(|(k, _)| k != "schema_version");
    for (k, array) in [
        ("vehicle.mass", false),
        ("vehicle.inertia", true),
        ("vehicle.arm", false),
        ("vehicle.thrust_coeff", false),
        ("vehicle.moment_coeff", false),
        ("vehicle.motor_time_constant", false),
        ("vehicle.max_rotor_speed", false),
        ("vehicle.gravity", false),
        ("controller.learner.stack.capacity", false),
        ("controller.learner.stack.period", false),
        ("controller.learner.stack.off_trajectory.count", false),
        ("controller.learner.exploration.terms", false),
        ("controller.learner.exploration.amplitude", false),
        ("controller.learner.alpha", false),
    ] {
        keys.push((k.to_string(), array));
    }
    keys
}

/// Extreme values, as TOML literals.
const VALUES: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1e-320",
    "1e-300",
    "1e-9",
    "0.5",
    "3",
    "2.5",
    "30000",
    "1e6",
    "1e15",
    "1e308",
    "inf",
    "-inf",
    "nan",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967297",
];

/// The value at `path` of `doc` set to `value` (tables created on the way).
fn set(doc: &mut toml::Table, path: &str, value: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().expect("non-empty path");
    let mut t = doc;
    for p in parts {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !entry.is_table() {
            *entry = toml::Value::Table(toml::Table::new());
        }
        t = entry.as_table_mut().expect("a table");
    }
    t.insert(last.to_string(), value);
}

fn literal(v: &str) -> toml::Value {
    let doc: toml::Table = format!("v = {v}").parse().expect("a TOML literal");
    doc["v"].clone()
}

#[derive(Clone, Debug)]
struct Edit {
    key: usize,
    value: usize,
    /// For arrays: which element to set, or the whole array as `len` copies when `None`.
    element: Option<usize>,
    len: usize,
}

fn edit() -> impl Strategy<Value = Edit> {
    (
        any::<usize>(),
        0..VALUES.len(),
        prop::option::of(0usize..12),
        0usize..14,
    )
        .prop_map(|(key, value, element, len)| Edit {
            key,
            value,
            element,
            len,
        })
}

const KINDS: [&str; 5] = ["learned", "lqr", "hinf", "se3", "pid"];

fn scenario_text(kind: usize, edits: &[Edit], keys: &[(String, bool)]) -> String {
    let mut doc: toml::Table = scenario::DEFAULTS_TOML.parse().expect("defaults parse");
    set(&mut doc, "sim.duration", literal("0.4"));
    set(&mut doc, "sim.metrics_window", literal("0.2"));
    set(&mut doc, "output.log", literal("false"));
    set(
        &mut doc,
        "controller.kind",
        literal(&format!("\"{}\"", KINDS[kind])),
    );
    if KINDS[kind] != "learned" {
        // The learned adversary needs the learned controller.
        set(&mut doc, "adversary.kind", literal("\"none\""));
    }
    for e in edits {
        let (key, array) = &keys[e.key % keys.len()];
        let v = literal(VALUES[e.value]);
        let value = if *array {
            let mut a = match doc_get(&doc, key) {
                Some(toml::Value::Array(a)) => a,
                _ => vec![literal("1.0"); 3],
            };
            match e.element {
                Some(i) if !a.is_empty() => {
                    let n = a.len();
                    a[i % n] = v;
                }
                _ => a = vec![v; e.len],
            }
            toml::Value::Array(a)
        } else {
            v
        };
        set(&mut doc, key, value);
    }
    toml::to_string(&doc).expect("serialises")
}

fn doc_get(doc: &toml::Table, path: &str) -> Option<toml::Value> {
    let mut parts = path.split('.').peekable();
    let mut t = doc;
    while let Some(p) = parts.next() {
        let v = t.get(p)?;
        if parts.peek().is_none() {
            return Some(v.clone());
        }
        t = v.as_table()?;
    }
    None
}

/// What became of one case.
enum Outcome {
    Refused,
    OverLimit,
    Flown,
}

fn case(text: String) -> Result<Outcome, String> {
    let parsed = std::panic::catch_unwind(|| scenario::parse(&text, "props.toml"))
        .map_err(|_| format!("parse panicked on:\n{text}"))?;
    let s = match parsed {
        Err(e) => {
            if e.field.is_empty() && e.kind != scenario::ErrorKind::Syntax {
                return Err(format!("error names no field: {e}\n{text}"));
            }
            return Ok(Outcome::Refused);
        }
        Ok(s) => s,
    };
    let limits = Limits {
        memory: 1 << 30,
        time: 1.0,
    };
    if resources::flight(&s).check(&limits).is_err() {
        return Ok(Outcome::OverLimit);
    }
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(|| scenario::fly::fly(&s, None).map(|_| ()));
        let _ = tx.send(r.is_ok());
    });
    match rx.recv_timeout(Duration::from_secs(120)) {
        Ok(true) => Ok(Outcome::Flown),
        Ok(false) => Err(format!("the flight panicked on:\n{text}")),
        Err(_) => Err(format!("the flight ran past 120 s on:\n{text}")),
    }
}

proptest! {
    // A fixed seed (the same cases on every run, as every random draw of the project; another
    // seed with SADDLE_PROPS_SEED=N explores further), and no
    // shrinking: a hang costs the whole time bound per attempt, and the case as generated,
    // printed whole, is what to fix.
    #![proptest_config(ProptestConfig {
        cases: 128,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("SADDLE_PROPS_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x5add1e),
        ),
        max_shrink_iters: 0,
        .. ProptestConfig::default()
    })]

    #[test]
    fn extreme_numbers_in_any_key_are_refused_or_fly_to_an_end(
        kind in 0usize..KINDS.len(),
        edits in prop::collection::vec(edit(), 1..3),
    ) {
        let keys = numeric_keys();
        let text = scenario_text(kind, &edits, &keys);
        if std::env::var_os("SADDLE_PROPS_DEBUG").is_some() {
            eprintln!("case: {} {:?}", KINDS[kind], edits
                .iter()
                .map(|e| (&keys[e.key % keys.len()].0, VALUES[e.value], e.element, e.len))
                .collect::<Vec<_>>());
        }
        // Any of the three outcomes passes; a panic, a hang or an error naming no field fails.
        let outcome = case(text).map_err(TestCaseError::fail)?;
        // SADDLE_PROPS_DEBUG=1 prints what each case set and what became of it (of 128 cases,
        // about a third fly and a few are over the limits).
        if std::env::var_os("SADDLE_PROPS_DEBUG").is_some() {
            let tag = match outcome {
                Outcome::Refused => "refused",
                Outcome::OverLimit => "over the limits",
                Outcome::Flown => "flown",
            };
            let set: Vec<_> = edits
                .iter()
                .map(|e| (&keys[e.key % keys.len()].0, VALUES[e.value]))
                .collect();
            eprintln!("{tag}: {set:?}");
        }
    }
}

#[test]
fn the_keys_cover_the_schema() {
    let keys = numeric_keys();
    let names: Vec<&str> = keys.iter().map(|(k, _)| k.as_str()).collect();
    for k in [
        "sim.duration",
        "sim.control_period",
        "sim.plant_step",
        "controller.gamma",
        "reference.radius",
        "perturbations.measurement.noise.position",
        "sim.divergence.tilt",
        "output.rate_hz",
        "vehicle.mass",
    ] {
        assert!(names.contains(&k), "{k} missing from {names:?}");
    }
    // Unmodified, the short mission flies with each controller.
    for (i, kind) in KINDS.iter().enumerate() {
        let text = scenario_text(i, &[], &keys);
        assert!(
            matches!(case(text), Ok(Outcome::Flown)),
            "{kind} does not fly"
        );
    }
}

/// Cases the search found, kept: each once hung the process.
#[test]
fn the_cases_that_hung_end() {
    let keys = numeric_keys();
    let at = |name: &str| keys.iter().position(|(k, _)| k == name).expect("a key");
    let value = |v: &str| VALUES.iter().position(|x| *x == v).expect("a value");
    let one = |key: &str, v: &str| Edit {
        key: at(key),
        value: value(v),
        element: None,
        len: 1,
    };
    // The learner's schedule added 1e-300 to 0.4 forever: it flies.
    let text = scenario_text(
        0,
        &[one("controller.learner.stack.period", "1e-300")],
        &keys,
    );
    assert!(matches!(case(text), Ok(Outcome::Flown)));
    // 2e297 plant steps per control period: over the time limit, refused before it flies.
    let text = scenario_text(1, &[one("sim.plant_step", "1e-300")], &keys);
    assert!(matches!(case(text), Ok(Outcome::OverLimit)));
    // A subnormal weight stalled the H-infinity gain's SVD: refused at its key.
    let text = scenario_text(2, &[one("controller.q", "1e-320")], &keys);
    assert!(matches!(case(text), Ok(Outcome::Refused)));
}
