//! Every class of bad input in a scenario file is an error naming the file, the dotted field
//! and the reason.

use saddle_lab::scenario::{self, ErrorKind};

/// `schema_version = 1` plus `body`.
fn doc(body: &str) -> String {
    format!("schema_version = 1\n{body}\n")
}

#[track_caller]
/// Parses `body` as `saddle run` and `saddle sweep` read a file: the scenario, then its
/// `[sweep]` table.
fn check(body: &str, field: &str, kind: ErrorKind, reason_has: &str) {
    let e = scenario::parse(&doc(body), "bad.toml")
        .and_then(|s| saddle_lab::sweep::SweepSpec::of(&s).map(|_| s))
        .unwrap_err();
    assert_eq!(e.field, field, "{body}\n=> {e}");
    assert_eq!(e.kind, kind, "{body}\n=> {e}");
    assert!(
        e.reason.contains(reason_has),
        "{body}\n=> `{e}` lacks `{reason_has}`"
    );
    let msg = e.to_string();
    assert!(msg.starts_with("bad.toml: field `"), "{msg}");
    assert!(msg.contains(field), "{msg}");
}

#[test]
fn unknown_keys_suggest_the_nearest_name() {
    use ErrorKind::UnknownKey as U;
    check(
        "[controler]\ngamma = 4.0",
        "controler",
        U,
        "did you mean `controller`?",
    );
    check(
        "[controller]\ngama = 4.0",
        "controller.gama",
        U,
        "did you mean `gamma`?",
    );
    check(
        "[sim]\ndurration = 4.0",
        "sim.durration",
        U,
        "did you mean `duration`?",
    );
    check(
        "[sim.divergence]\ntilt_deg = 4.0",
        "sim.divergence.tilt_deg",
        U,
        "did you mean `tilt`?",
    );
    check("[sim]\nseed = 3", "sim.seed", U, "top-level `seed`");
    check("[sim]\nperturb = {}", "sim.perturb", U, "[adversary]");
    check(
        "[reference]\nradus = 4.0",
        "reference.radus",
        U,
        "did you mean `radius`?",
    );
    check(
        "[reference]\nkind = \"hover\"\nradius = 4.0",
        "reference.radius",
        U,
        "unknown field",
    );
    check(
        "[vehicle]\npreset = \"bebop2\"\nmas = 1.0",
        "vehicle.mas",
        U,
        "did you mean `mass`?",
    );
    check(
        "[plant]\nmotorlag = true",
        "plant.motorlag",
        U,
        "did you mean `motor_lag`?",
    );
    check(
        "[perturbations.measurement.noise]\npositon = 0.1",
        "perturbations.measurement.noise.positon",
        U,
        "did you mean `position`?",
    );
    check(
        "[sweep]\nseed = 3",
        "sweep.seed",
        U,
        "did you mean `seeds`?",
    );
    check(
        "[sweep.grid]\n\"controler.gamma\" = [1.0]",
        "sweep.grid.\"controler.gamma\"",
        U,
        "did you mean `controller`?",
    );
    check(
        "[output]\nrate_h = 10.0",
        "output.rate_h",
        U,
        "did you mean `rate_hz`?",
    );
    check(
        "[[perturbations.faults]]\nkind = \"rotor_loss\"\nrotr = 1\nfraction = 0.5\ntime = 1.0",
        "perturbations.faults[0].rotr",
        U,
        "did you mean `rotor`?",
    );
}

#[test]
fn unknown_kinds_and_wrong_types_name_the_field() {
    use ErrorKind::Type as T;
    check(
        "[reference]\nkind = \"cirle\"",
        "reference.kind",
        T,
        "did you mean `circle`?",
    );
    check(
        "[controller]\nkind = \"lqrr\"",
        "controller.kind",
        T,
        "did you mean `lqr`?",
    );
    check(
        "[controller]\ngamma = \"four\"",
        "controller.gamma",
        T,
        "invalid type",
    );
    check(
        "[vehicle]\npreset = \"bebop\"",
        "vehicle.preset",
        T,
        "did you mean `bebop2`?",
    );
    check(
        "[sim.initial]\nposition = [0.0, 0.0]",
        "sim.initial.position",
        T,
        "",
    );
    check("seed = -1", "seed", T, "");
    check("controller = 3", "controller", T, "expected a table");
    check(
        "[adversary]\nmap = \"forces\"",
        "adversary.map",
        T,
        "unknown variant",
    );
    check(
        "[adversary]\nkind = \"gare\"",
        "adversary.kind",
        T,
        "unknown variant",
    );
}

#[test]
fn out_of_range_values_name_the_field() {
    use ErrorKind::Invalid as I;
    check(
        "[controller]\ngamma = 0.0",
        "controller.gamma",
        I,
        "positive",
    );
    check(
        "[controller]\ngamma = -4.0",
        "controller.gamma",
        I,
        "positive",
    );
    check("[controller]\ngamma = nan", "controller.gamma", I, "finite");
    check("[controller]\ngamma = inf", "controller.gamma", I, "finite");
    check(
        "[adversary]\nmax_norm = 0.0",
        "adversary.max_norm",
        I,
        "> 0",
    );
    check(
        "[adversary]\nmax_norm = -1.0",
        "adversary.max_norm",
        I,
        "> 0",
    );
    check(
        "[vehicle]\npreset = \"bebop2\"\nmass = -0.5",
        "vehicle.mass",
        I,
        "positive",
    );
    check(
        "[vehicle]\npreset = \"bebop2\"\ninertia = [0.01, -0.01, 0.02]",
        "vehicle.inertia[1]",
        I,
        "positive",
    );
    check("[sim]\nplant_step = 0.0", "sim.plant_step", I, "> 0");
    check("[sim]\nplant_step = -0.001", "sim.plant_step", I, "> 0");
    check("[sim]\nplant_step = 0.0015", "sim.plant_step", I, "divide");
    check(
        "[sim]\ncontrol_period = nan",
        "sim.control_period",
        I,
        "finite",
    );
    check("[sim]\nduration = inf", "sim.duration", I, "finite");
    check(
        "[sim.divergence]\nposition_error = 0.0",
        "sim.divergence.position_error",
        I,
        "> 0",
    );
    check("[output]\nrate_hz = 0.0", "output.rate_hz", I, ">= 100");
    check("[plant]\npitch_limit = 2.0", "plant.pitch_limit", I, "pi/2");
    check(
        "[plant]\ndisturbance_bound = -1.0",
        "plant.disturbance_bound",
        I,
        "must be finite and non-negative (>= 0), got -1",
    );
    check(
        "[plant]\nspin_up_torque = true\nmotor_lag = false",
        "plant.spin_up_torque",
        I,
        "needs motor_lag = true",
    );
    check(
        "[reference]\nradius = 0.0",
        "reference.radius",
        I,
        "positive",
    );
    check(
        "[reference]\ncenter = [0.0, nan, 0.0]",
        "reference.center[1]",
        I,
        "finite",
    );
    check(
        "[reference]\nkind = \"waypoints\"\npoints = [{ time = 0.0, position = [0.0, 0.0, 0.0] }]",
        "reference.points",
        I,
        "at least 2",
    );
    check(
        "[reference]\nkind = \"waypoints\"\npoints = [{ time = 1.0, position = [0.0, 0.0, 0.0] }, { time = 1.0, position = [1.0, 0.0, 0.0] }]",
        "reference.points[1].time",
        I,
        "after",
    );
    check(
        "[perturbations.measurement.noise]\nbody_rates = -0.1",
        "perturbations.measurement.noise.body_rates",
        I,
        "",
    );
    check(
        "[[perturbations.faults]]\nkind = \"rotor_loss\"\nrotor = 5\nfraction = 0.5\ntime = 1.0",
        "perturbations.faults[0].rotor",
        I,
        "",
    );
    check(
        "[[perturbations.faults]]\nkind = \"rotor_loss\"\nrotor = 1\nfraction = 1.5\ntime = 1.0",
        "perturbations.faults[0].fraction",
        I,
        "",
    );
}

#[test]
fn weights_must_be_symmetric_positive_definite_and_sized() {
    use ErrorKind::Invalid as I;
    // A subnormal weight is positive definite to Cholesky, and the H-infinity baseline's SVD
    // of it never returned; it is refused at its entry.
    check(
        "[controller]\nkind = \"hinf\"\nq = 1e-320",
        "controller.q",
        I,
        "normal number",
    );
    check(
        "[controller]\nr = [1.0, 1e-310, 1.0, 1.0]",
        "controller.r[1]",
        I,
        "normal number",
    );
    check(
        "[controller]\nq = 0.0",
        "controller.q",
        I,
        "positive definite",
    );
    check(
        "[controller]\nq = -1.0",
        "controller.q",
        I,
        "positive definite",
    );
    check(
        "[controller]\nr = [1.0, 1.0, -1.0, 1.0]",
        "controller.r",
        I,
        "positive definite",
    );
    check(
        "[controller]\nr = [1.0, 1.0, 1.0]",
        "controller.r",
        I,
        "4 entries",
    );
    check(
        "[controller]\nr = [[1.0, 2.0, 0.0, 0.0], [2.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]",
        "controller.r",
        I,
        "positive definite",
    );
    check(
        "[controller]\nr = [[1.0, 0.5, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]",
        "controller.r",
        I,
        "symmetric",
    );
    // A positive definite full matrix passes the matrix check but the simulation's cost
    // integral takes diagonal weights, which the error says.
    check(
        "[controller]\nr = [[2.0, 0.5, 0.0, 0.0], [0.5, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]",
        "controller.r",
        I,
        "diagonal",
    );
    let ok = scenario::parse(
        &doc("[controller]\nr = [[2.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]\nq = [1,1,1,1,1,1,2,2,2,2,2,2]"),
        "ok.toml",
    )
    .unwrap();
    assert_eq!(ok.sim.cost.r, [2.0, 1.0, 1.0, 1.0]);
    assert_eq!(ok.sim.cost.q[6], 2.0);
}

#[test]
fn missing_and_version_errors() {
    let e = scenario::parse("name = \"x\"\n", "f.toml").unwrap_err();
    assert_eq!(
        (e.field.as_str(), e.kind),
        ("schema_version", ErrorKind::Missing)
    );
    let e = scenario::parse("schema_version = 2\n", "f.toml").unwrap_err();
    assert_eq!(e.field, "schema_version");
    assert!(e.reason.contains("unsupported version 2"), "{e}");
    let e = scenario::parse(&doc("[reference]\nkind = \"waypoints\""), "f.toml").unwrap_err();
    assert_eq!(
        (e.field.as_str(), e.kind),
        ("reference.points", ErrorKind::Missing),
        "{e}"
    );
    let e = scenario::parse(&doc("name = \"a b\""), "f.toml").unwrap_err();
    assert_eq!(e.field, "name");
}

#[test]
fn syntax_and_io_errors_name_the_file_and_line() {
    let e = scenario::parse("schema_version = = 1\n", "s.toml").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert!(e.to_string().starts_with("s.toml: "), "{e}");
    assert!(e.reason.contains("line 1"), "{e}");
    let e = scenario::load("/nonexistent/x.toml").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Io);
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.toml: cannot read"),
        "{e}"
    );
}

#[test]
fn learner_settings_are_read_strictly_over_the_defaults() {
    check(
        "[controller.learner]\nalpah = 1.0",
        "controller.learner.alpah",
        ErrorKind::UnknownKey,
        "did you mean `alpha`?",
    );
    check(
        "[controller.learner]\nalpha = -1.0",
        "controller.learner.alpha",
        ErrorKind::Invalid,
        "> 0",
    );
    // Keys the learned controller does not use, or that the finished configuration
    // ignores, are errors that say so.
    check(
        "[controller.learner.run]\nduration = 3.0",
        "controller.learner.run.duration",
        ErrorKind::Invalid,
        "not used by the learned controller",
    );
    check(
        "[controller.learner]\nalpha_uo = 3.0",
        "controller.learner.alpha_uo",
        ErrorKind::Invalid,
        "greedy",
    );
    check(
        "[controller.learner.exploration]\nuntill = 3.0",
        "controller.learner.exploration.untill",
        ErrorKind::UnknownKey,
        "did you mean `until`?",
    );
    let s = scenario::parse(
        &doc("[controller.learner]\nalpha = 5.0\n[controller.learner.exploration]\nuntil = 3.0"),
        "ok.toml",
    )
    .unwrap();
    let base = saddle_core::learner::LearnerConfig::paper();
    let t = s.controller.learner.as_ref().unwrap();
    let cfg = scenario::learner::learner_config(&base, t, "ok.toml").unwrap();
    assert_eq!(cfg.alpha, 5.0);
    assert_eq!(cfg.exploration.until, 3.0);
    // Everything not given is the base's, nested tables merged key by key.
    assert_eq!(cfg.exploration.amplitude, base.exploration.amplitude);
    assert_eq!(cfg.critic, base.critic);
    assert_eq!(cfg.stack, base.stack);
}

/// Laying nothing over a configuration gives it back exactly, for every configuration the
/// learned controller starts from (absent options and non-default enums included).
#[test]
fn empty_learner_overrides_round_trip() {
    use saddle_quad::controllers::learned::LearnedSettings;
    let empty = saddle_core::learner::LearnerOverrides::default();
    for base in [
        saddle_core::learner::LearnerConfig::default(),
        saddle_core::learner::LearnerConfig::paper(),
        LearnedSettings::policy_iteration(vec![0.5; 78], 0.1).learner,
        LearnedSettings::paper().learner,
    ] {
        let got = scenario::learner::learner_config(&base, &empty, "x").unwrap();
        assert_eq!(got, base);
    }
}

/// The keys the paper's files need (`controller.preset`, `controller.after`,
/// `controller.freeze`, `adversary.max_norm = "error_clip"`) are read strictly too.
#[test]
fn paper_keys_name_the_field() {
    check(
        "[controller]\npreset = \"paper_litteral\"",
        "controller.preset",
        ErrorKind::Type,
        "did you mean `paper_literal`?",
    );
    for (key, value) in [
        ("preset", "\"paper_literal\""),
        ("after", "\"main.toml\""),
        ("freeze", "true"),
    ] {
        check(
            &format!("[controller]\nkind = \"lqr\"\n{key} = {value}"),
            &format!("controller.{key}"),
            ErrorKind::Invalid,
            "only for kind = \"learned\"",
        );
    }
    for kind in ["learned", "lqr", "pid"] {
        check(
            &format!("[controller]\nkind = \"{kind}\"\nattitude_priority = false"),
            "controller.attitude_priority",
            ErrorKind::Invalid,
            "only for kind = \"se3\"",
        );
    }
    check(
        "[controller]\nkind = \"se3\"\nattitude_priority = 1",
        "controller.attitude_priority",
        ErrorKind::Type,
        "bool",
    );
    check(
        "[controller]\nafter = \" \"",
        "controller.after",
        ErrorKind::Invalid,
        "must name a scenario file",
    );
    check(
        "[controller]\nfreeze = \"yes\"",
        "controller.freeze",
        ErrorKind::Type,
        "bool",
    );
    check(
        "[adversary]\nmax_norm = \"error_clp\"",
        "adversary.max_norm",
        ErrorKind::Type,
        "did you mean `error_clip`?",
    );
    check(
        "[adversary]\nmax_norm = -1.0",
        "adversary.max_norm",
        ErrorKind::Invalid,
        "> 0",
    );
    check(
        "[controller]\ninput_scale = \"vehicel\"",
        "controller.input_scale",
        ErrorKind::Type,
        "did you mean `vehicle`?",
    );
    check(
        "[controller]\ninput_scale = [1.0, 1.0, 1.0]",
        "controller.input_scale",
        ErrorKind::Type,
        "four scales",
    );
    check(
        "[controller]\ninput_scale = [1.0, -2.0, 1.0, 1.0]",
        "controller.input_scale[1]",
        ErrorKind::Invalid,
        "> 0",
    );
    check(
        "[controller]\nadversary_bound = [1.0, -0.1, 1.0, 1.0]",
        "controller.adversary_bound[1]",
        ErrorKind::Invalid,
        "> 0",
    );
    check(
        "[controller]\ninput_bound = [1.0, 1.0, nan, 1.0]",
        "controller.input_bound[2]",
        ErrorKind::Invalid,
        "> 0",
    );
    check(
        "[controller]\nadversary_bound = [1.0, 1.0, 1.0, 1.0]\n[adversary]\nmap = \"force_torque\"",
        "controller.adversary_bound",
        ErrorKind::Invalid,
        "force_torque",
    );
    // `inf` leaves a channel unbounded (the classical game's).
    let open = scenario::parse(
        &doc("[controller]\ninput_bound = [inf, inf, inf, inf]\nadversary_bound = [inf, 1.0, inf, inf]"),
        "ok.toml",
    )
    .unwrap();
    assert_eq!(open.controller.input_bound, Some([f64::INFINITY; 4]));
    // The preset's learner is the base the file's learner keys are checked against: the
    // paper-literal preset has no off-trajectory sampler, so a count alone is incomplete.
    check(
        "[controller]\npreset = \"paper_literal\"\n[controller.learner.stack.off_trajectory]\ncount = 3",
        "controller.learner.stack.off_trajectory.half_width",
        ErrorKind::Invalid,
        "missing",
    );
    let s = scenario::parse(
        &doc("[adversary]\nkind = \"worst_case_gare\"\nmax_norm = \"error_clip\"\n[controller.learner.stack.off_trajectory]\ncount = 3"),
        "ok.toml",
    )
    .unwrap();
    assert_eq!(s.adversary.max_norm, Some(scenario::NormBound::ErrorClip));
    // Computed when the run is built: none in the loop's settings yet.
    assert_eq!(s.sim.perturb.max_norm, None);
}

/// `controller.after` errors surface when the chain is read or flown, naming the field.
#[test]
fn continuation_errors_name_the_field() {
    let dir = std::env::temp_dir().join(format!("saddle_after_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, doc(body)).unwrap();
        p
    };
    let fly_err = |p: &std::path::Path| {
        let s = scenario::load(p).unwrap();
        match scenario::fly::fly(&s, None) {
            Err(scenario::fly::FlyError::Input(e)) => e,
            other => panic!("expected an input error, got {other:?}"),
        }
    };
    let e = fly_err(&write(
        "missing.toml",
        "[controller]\nafter = \"nowhere.toml\"",
    ));
    assert_eq!(e.field, "controller.after", "{e}");
    assert!(e.reason.contains("nowhere.toml"), "{e}");
    write("a.toml", "[controller]\nafter = \"b.toml\"");
    let e = fly_err(&write("b.toml", "[controller]\nafter = \"a.toml\""));
    assert_eq!(e.field, "controller.after", "{e}");
    assert!(e.reason.contains("cycle"), "{e}");
    write(
        "first.toml",
        "[controller]\ngamma = 5.0\n[sim]\nduration = 0.1\nmetrics_window = 0.1",
    );
    let e = fly_err(&write(
        "second.toml",
        "[controller]\nafter = \"first.toml\"\n[sim]\nduration = 0.1\nmetrics_window = 0.1",
    ));
    assert_eq!(e.field, "controller.after", "{e}");
    assert!(e.reason.contains("different controller"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A metrics window longer than the run is refused (it would average the start-up into
/// every metric); equal to the run is the whole run.
#[test]
fn metrics_window_longer_than_the_run_is_an_error() {
    check(
        "[sim]\nduration = 8.0",
        "sim.metrics_window",
        ErrorKind::Invalid,
        "longer than the run",
    );
    check(
        "[sim]\nduration = 8.0\nmetrics_window = 9.0",
        "sim.metrics_window",
        ErrorKind::Invalid,
        "sim.duration = 8 s",
    );
    assert!(scenario::parse(
        &doc("[sim]\nduration = 8.0\nmetrics_window = 8.0"),
        "ok.toml"
    )
    .is_ok());
}

/// A name that would leave the output folder, hide a file or overflow a file name is refused,
/// and the message does not echo a long name in full.
#[test]
fn names_stay_inside_the_output_folder() {
    for bad in ["..", ".", ".hidden", "a/b", "a\\\\b"] {
        check(
            &format!("name = \"{bad}\""),
            "name",
            ErrorKind::Invalid,
            "not starting with `.`",
        );
    }
    let long = "x".repeat(300);
    let e = scenario::parse(&doc(&format!("name = \"{long}\"")), "bad.toml").unwrap_err();
    assert_eq!(e.field, "name");
    assert!(e.to_string().len() < 300, "{e}");
    assert!(scenario::parse(&doc("name = \"run.v2-b_3\""), "ok.toml").is_ok());
}

#[test]
fn constant_disturbance_is_checked_where_the_file_sets_it() {
    check(
        "[perturbations]\ndisturbance = { accel = [0.1, nan, 0.0] }",
        "perturbations.disturbance.accel[1]",
        ErrorKind::Invalid,
        "finite",
    );
    check(
        "[perturbations]\ndisturbance = { force = [0.1, 0.0, 0.0] }",
        "perturbations.disturbance.force",
        ErrorKind::UnknownKey,
        "",
    );
    let s = scenario::parse(
        &doc("[perturbations]\ndisturbance = { torque = [0.0, 1e-3, 0.0] }"),
        "ok.toml",
    )
    .unwrap();
    let d = s.sim.perturb.disturbance.unwrap();
    assert_eq!((d.accel, d.torque), ([0.0; 3], [0.0, 1e-3, 0.0]));
}

#[test]
fn the_adversary_map_is_the_games_own_type() {
    // One enum for the game's k and the loop's channels: "actuator" and its alias "matched"
    // name the same map, and it is written back as "actuator".
    use saddle_quad::error_system::AdversaryMap;
    for name in ["actuator", "matched"] {
        let s =
            scenario::parse(&doc(&format!("[adversary]\nmap = \"{name}\"")), "ok.toml").unwrap();
        assert_eq!(s.adversary.map, AdversaryMap::Matched);
        assert_eq!(s.sim.perturb.map, AdversaryMap::Matched);
    }
    assert_eq!(
        toml::Value::try_from(AdversaryMap::Matched).unwrap(),
        toml::Value::String("actuator".into())
    );
    check(
        "[adversary]\nmap = \"wrench\"",
        "adversary.map",
        ErrorKind::Type,
        "expected one of `actuator`, `matched`, `force_torque`",
    );
}

#[test]
fn counts_and_durations_are_bounded_at_load_time() {
    // Each would abort (capacity overflow, out of memory) or run until killed; each is an
    // input error naming its key and the limit instead.
    check(
        "[sweep]\nseeds = 9223372036854775807",
        "sweep.seeds",
        ErrorKind::Invalid,
        "limit of 1000000 runs",
    );
    let grid: Vec<String> = (0..3000).map(|i| format!("{}.0", i + 1)).collect();
    check(
        &format!(
            "[sweep]\nseeds = 1000\ngrid = {{ \"controller.gamma\" = [{}] }}",
            grid.join(", ")
        ),
        "sweep",
        ErrorKind::Invalid,
        "limit of 1000000 runs",
    );
    check(
        "[sim]\nduration = 1e308",
        "sim.duration",
        ErrorKind::Invalid,
        "above the limit of 50000000",
    );
    let e = scenario::parse(
        &doc("[controller.learner.stack]\ncapacity = 1000000000000000"),
        "bad.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("stack.capacity"), "{e}");
    assert!(e.to_string().contains("above the limit 100000"), "{e}");
    let e = scenario::parse(
        &doc("[controller.learner.exploration]\nterms = 1000000000000"),
        "bad.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("exploration.terms"), "{e}");
}

#[test]
fn events_and_bands_the_run_cannot_have_are_errors() {
    use ErrorKind::Invalid as I;
    // A step or a decaying sinusoid starting after the end of the run, a dropout window
    // after it (rotor faults after the end were already errors), noise above the Nyquist
    // frequency of the 2 ms control period, a tilt bound above π, a 1e300 m/s gust.
    check(
        "[sim]\nduration = 5.0\nmetrics_window = 5.0\n[adversary]\nsignals = [{ kind = \"step\", amplitude = [0.1, 0.0, 0.0, 0.0], time = 6.0 }]",
        "adversary.signals[0].time",
        I,
        "not before the end of the run",
    );
    check(
        "[sim]\nduration = 5.0\nmetrics_window = 5.0\n[perturbations.measurement]\ndropouts = [{ start = 7.0, end = 8.0 }]",
        "perturbations.measurement.dropouts[0].start",
        I,
        "not before the end of the run",
    );
    check(
        "[adversary]\nsignals = [{ kind = \"band_limited_noise\", std = [0.1, 0.0, 0.0, 0.0], cutoff_hz = 300.0 }]",
        "adversary.signals[0].cutoff_hz",
        I,
        "Nyquist frequency 250 Hz",
    );
    check(
        "[controller]\ntilt_limit_deg = 89.9",
        "controller.tilt_limit_deg",
        I,
        "not below the divergence bound",
    );
    check(
        "[sim.divergence]\ntilt = 10.0",
        "sim.divergence.tilt",
        I,
        "more than π",
    );
    check(
        "[perturbations]\ngust = { intensity = \"light\", altitude = 24.0, airspeed = 1e300 }",
        "perturbations.gust.airspeed",
        I,
        "above 200 m/s",
    );
}

#[test]
fn references_and_starts_below_the_ground_name_their_key() {
    use ErrorKind::Invalid as I;
    // NED: altitude h is z = -h, so `z = +24` is 24 m underground (the likely sign mistake).
    check(
        "[reference]\ncenter = [0.0, 0.0, 24.0]",
        "reference.center[2]",
        I,
        "altitude -24 m, below the ground at 0 m",
    );
    check(
        "[reference]\nkind = \"figure8\"\ncenter = [0.0, 0.0, 1.0]",
        "reference.center[2]",
        I,
        "below the ground",
    );
    check(
        "[reference]\nkind = \"hover\"\nposition = [0.0, 0.0, 3.0]",
        "reference.position[2]",
        I,
        "below the ground",
    );
    // A helix from 2 m up sinking at 0.5 m/s meets the ground at 4 s, inside a 10 s run.
    check(
        "[reference]\nkind = \"helix\"\ncenter = [0.0, 0.0, -2.0]\nvertical_speed = 0.5\n\
         [sim]\nduration = 10.0\nmetrics_window = 5.0",
        "reference.vertical_speed",
        I,
        "below the ground at t = 4.002 s",
    );
    check(
        "[reference]\nkind = \"waypoints\"\npoints = [{ time = 0.0, position = [0.0, 0.0, -1.0] }, \
         { time = 5.0, position = [0.0, 0.0, 2.0] }]\n[sim]\nduration = 5.0\nmetrics_window = 5.0",
        "reference.points[1].position[2]",
        I,
        "below the ground",
    );
    // A raised ground: 24 m up is fine, 30 m is not.
    check(
        "[sim]\nground = 30.0",
        "reference.center[2]",
        I,
        "altitude 24 m, below the ground at 30 m",
    );
    check(
        "[sim.initial]\nposition = [0.0, 0.0, 0.5]",
        "sim.initial.position[2]",
        I,
        "the start is below the ground",
    );
    check(
        "[sim]\nground = \"nowhere\"",
        "sim.ground",
        ErrorKind::Type,
        "\"none\"",
    );
    check("[sim]\ntouchdown_speed = 0.0", "sim.touchdown_speed", I, "");
    check("[sim]\nground = nan", "sim.ground", I, "");
    // Free flight has no ground to be below.
    let free = doc(
        "[reference]\ncenter = [0.0, 0.0, 24.0]\n[sim]\nground = \"none\"\n\
                    [sim.initial]\nposition = [0.0, 0.0, 24.0]",
    );
    let s = scenario::parse(&free, "free.toml").unwrap();
    assert_eq!(s.sim.ground, saddle_lab::sim::Ground::None);
}
