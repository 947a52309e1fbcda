//! The documented defaults file is the code's defaults, and every shipped scenario parses.

use saddle_lab::scenario;

#[test]
fn defaults_file_spells_out_exactly_the_built_in_defaults() {
    let full = scenario::parse(scenario::DEFAULTS_TOML, "defaults.toml").unwrap();
    let minimal = scenario::parse("schema_version = 1\nname = \"defaults\"\ndescription = \"The paper's main mission (Section VI) with every default spelled out.\"\n", "min.toml").unwrap();
    // Everything but the document text and the origin must agree.
    assert_eq!(full.vehicle, minimal.vehicle);
    assert_eq!(full.plant, minimal.plant);
    assert_eq!(full.reference, minimal.reference);
    assert_eq!(full.controller, minimal.controller);
    assert_eq!(full.adversary, minimal.adversary);
    assert_eq!(full.perturbations, minimal.perturbations);
    assert_eq!(full.sim, minimal.sim);
    assert_eq!(full.output, minimal.output);
    assert_eq!(full.seed, minimal.seed);
    assert!(!full.document.contains_key("sweep"));
    // And they are the paper's mission (Section VI): the circle, gamma = 4, 40 degrees, Bebop 2.
    assert_eq!(
        full.reference.build("d").unwrap(),
        saddle_quad::reference::Circle::paper().into()
    );
    assert_eq!(full.controller.gamma, 4.0);
    assert_eq!(full.controller.tilt_limit_deg, 40.0);
    assert_eq!(full.vehicle, saddle_quad::vehicle::Vehicle::bebop2());
    assert_eq!(full.plant, saddle_quad::dynamics::PlantConfig::default());
}

#[test]
fn every_shipped_scenario_parses_and_expands() {
    let files = scenario::shipped().unwrap();
    assert!(!files.is_empty());
    for f in files {
        let s = scenario::load(&f).unwrap_or_else(|e| panic!("{e}"));
        let runs = saddle_lab::sweep::expand(&s).unwrap_or_else(|e| panic!("{e}"));
        assert!(!runs.is_empty(), "{}", f.display());
    }
}

/// Every key the code has a default for is spelled out in `scenarios/defaults.toml` (a new
/// field in the simulation's or the plant's settings fails this until it is documented).
#[test]
fn defaults_file_names_every_key() {
    let s = scenario::parse(scenario::DEFAULTS_TOML, "defaults.toml").unwrap();
    let doc = &s.document;
    fn missing(
        prefix: &str,
        code: &toml::Value,
        file: Option<&toml::Value>,
        out: &mut Vec<String>,
    ) {
        match (code, file) {
            (toml::Value::Table(c), Some(toml::Value::Table(f))) => {
                for (k, v) in c {
                    missing(&format!("{prefix}.{k}"), v, f.get(k), out);
                }
            }
            (_, Some(_)) => {}
            (_, None) => out.push(prefix.to_string()),
        }
    }
    let mut out = Vec::new();
    let mut sim = toml::Value::try_from(&s.sim).unwrap();
    let t = sim.as_table_mut().unwrap();
    for k in ["seed", "cost", "log", "perturb"] {
        t.remove(k);
    }
    missing("sim", &sim, doc.get("sim"), &mut out);
    missing(
        "plant",
        &toml::Value::try_from(s.plant).unwrap(),
        doc.get("plant"),
        &mut out,
    );
    missing(
        "controller",
        &toml::Value::try_from(&s.controller).unwrap(),
        doc.get("controller"),
        &mut out,
    );
    missing(
        "adversary",
        &toml::Value::try_from(&s.adversary).unwrap(),
        doc.get("adversary"),
        &mut out,
    );
    missing(
        "perturbations",
        &toml::Value::try_from(&s.perturbations).unwrap(),
        doc.get("perturbations"),
        &mut out,
    );
    missing(
        "output",
        &toml::Value::try_from(&s.output).unwrap(),
        doc.get("output"),
        &mut out,
    );
    assert!(
        out.is_empty(),
        "undocumented in scenarios/defaults.toml: {out:?}"
    );
}
