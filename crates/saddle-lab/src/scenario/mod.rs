//! Scenario files: one TOML file fixes every setting of one experiment.
//!
//! ```toml
//! schema_version = 1          # required; this reader understands 1
//! name = "paper-main"         # default: the file's stem
//! seed = 0                    # default 0: every random stream of the run derives from it
//!
//! [vehicle]                   # saddle_lab::vehicle_file; default preset = "bebop2"
//! [plant]                     # saddle_quad::dynamics::PlantConfig
//! [reference]                 # kind = circle | hover | figure8 | helix | waypoints
//! [controller]                # kind = learned | lqr | hinf | se3 | pid; gamma, q, r, ...
//!                             # (se3: attitude_priority = true | false)
//! [adversary]                 # kind = learned | worst_case_gare | none; map, signals, max_norm
//! [perturbations]             # measurement (noise, bias, ramps, dropouts), gust, faults, disturbance
//! [sim]                       # duration, control_period, plant_step, initial, divergence,
//!                             # ground (altitude m | "none"), touchdown_speed
//! [output]                    # log, rate_hz, measured
//! [sweep]                     # seeds, grid, list (only for `saddle sweep`)
//! ```
//!
//! Every key and its default is in `scenarios/defaults.toml` at the repository root (also
//! printed by `saddle scenarios --defaults`); a test checks that file parses to exactly the
//! defaults, so the documentation cannot drift from the code.
//!
//! Reading is strict: an unknown key is an error with a "did you mean" (edit distance), and
//! every error ([`ScenarioError`]) names the file, the dotted path of the field and the
//! reason. Values are validated once, here: γ ≤ 0, a bound ≤ 0, a negative mass, Q, R or the
//! inertia not positive definite, a step ≤ 0, NaN or infinity are all rejected before a run
//! starts.

pub mod de;
pub mod error;
pub mod fly;
pub mod learner;
pub mod schema;

use std::path::{Path, PathBuf};

use saddle_quad::dynamics::PlantConfig;

use saddle_core::check::FieldError;

use crate::perturb::{AdversaryKind, PerturbConfig};
use crate::sim::{CostConfig, LogConfig, SimConfig, SimError};
use saddle_quad::vehicle::Vehicle;

use crate::critic_file::{CriticFile, PositionCostRecord};

pub use error::{ErrorKind, ScenarioError};
pub use schema::*;

use error::join;

/// The schema version this reader understands.
pub const SCHEMA_VERSION: i64 = 1;

/// The keys a scenario file may hold at its top level.
pub const TOP_LEVEL_KEYS: [&str; 14] = [
    "schema_version",
    "name",
    "description",
    "seed",
    "vehicle",
    "plant",
    "truth",
    "reference",
    "controller",
    "adversary",
    "perturbations",
    "sim",
    "output",
    "sweep",
];

/// The documented defaults file (`scenarios/defaults.toml`): every key with its default.
pub const DEFAULTS_TOML: &str = include_str!("../../../../scenarios/defaults.toml");

/// One experiment, read and validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The file it was read from, or `<string>`.
    pub origin: String,
    /// Run name (logs are `logs/<name>.csv`). Default: the file's stem.
    pub name: String,
    /// Free text. Default empty.
    pub description: String,
    /// Seed of every random stream of the run. Default 0.
    pub seed: u64,
    /// The vehicle. Default the Bebop 2 preset.
    pub vehicle: Vehicle,
    /// Which plant terms are on. Default [`PlantConfig::default`].
    pub plant: PlantConfig,
    /// The plant the simulation flies, when it differs from the model `vehicle` and `plant`
    /// that every controller and the feed-forward are designed on ([`Truth`]). Default none:
    /// the model is exact.
    pub truth: Option<Truth>,
    /// The trajectory to track. Default the paper's circle.
    pub reference: ReferenceSpec,
    /// The controller. Default the learned one at γ = 4, Q = I₁₂, R = I₄, 40° tilt.
    pub controller: ControllerSpec,
    /// The adversary. Default the learned worst case, actuator-matched, throughout.
    pub adversary: AdversarySpec,
    /// Measurement attacks, gusts and faults. Default none.
    pub perturbations: PerturbationSpec,
    /// The simulation settings, assembled from `[sim]` (time, steps, start state, divergence
    /// bounds), the top-level `seed`, the controller's cost (γ, Q, R, ū), `[output]` and the
    /// adversary and perturbations, and validated by [`SimConfig::validate`]. A
    /// `worst_case_gare` adversary is `None` here until the run computes its `P`.
    pub sim: SimConfig,
    /// What the run writes.
    pub output: OutputSpec,
    /// The document as read (the source of sweep overrides; its `[sweep]` table is read by
    /// the sweep module, one layer up).
    pub document: toml::Table,
    /// The critic file `controller.critic_file` names, read with the scenario and checked
    /// against its game.
    pub critic: Option<CriticFile>,
}

/// Reads and validates the scenario file at `path`.
pub fn load(path: impl AsRef<Path>) -> Result<Scenario, ScenarioError> {
    let path = path.as_ref();
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| ScenarioError::new(ErrorKind::Io, &origin, "", format!("cannot read: {e}")))?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".into());
    parse_named(&text, &origin, &stem)
}

/// Parses and validates a scenario document, naming `origin` in errors (the name defaults to
/// `scenario`).
pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
    parse_named(text, origin, "scenario")
}

/// Parses and validates a scenario document, naming `origin` in errors; the name defaults to
/// `default_name` (a file's stem, for text embedded in the binary).
pub fn parse_as(text: &str, origin: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    parse_named(text, origin, default_name)
}

impl Scenario {
    /// This scenario with values set at dotted paths of its document (as a sweep's
    /// overrides: `sim.duration`, `seed`), read and validated again.
    pub fn with_overrides(
        &self,
        values: &[(&str, toml::Value)],
    ) -> Result<Scenario, ScenarioError> {
        let mut doc = self.document.clone();
        for (path, value) in values {
            set_path(&mut doc, path, value.clone())
                .map_err(|e| ScenarioError::invalid(&self.origin, *path, e.to_string()))?;
        }
        from_table(doc, &self.origin, &self.name)
    }

    /// This scenario with its duration set to `d` and its metrics window to
    /// `min(window, d / 2)`, read and validated again (the rule of `saddle paper --duration`
    /// and `saddle run --duration`).
    pub fn with_duration(&self, d: f64) -> Result<Scenario, ScenarioError> {
        let window = self.sim.metrics_window.min(d / 2.0);
        self.with_overrides(&[
            ("sim.duration", toml::Value::Float(d)),
            ("sim.metrics_window", toml::Value::Float(window)),
        ])
    }
}

fn parse_named(text: &str, origin: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        ScenarioError::new(
            ErrorKind::Syntax,
            origin,
            "",
            e.to_string().trim_end().to_string(),
        )
    })?;
    from_table(doc, origin, default_name)
}

/// Longest scenario `name` (a file name with a run index and an extension must fit in 255
/// bytes).
pub const MAX_NAME_LEN: usize = 100;

/// Reads and validates a parsed document (used by sweeps after applying overrides).
pub fn from_table(
    doc: toml::Table,
    origin: &str,
    default_name: &str,
) -> Result<Scenario, ScenarioError> {
    for key in doc.keys() {
        if !TOP_LEVEL_KEYS.contains(&key.as_str()) {
            let mut reason = "unknown key".to_string();
            if let Some(s) = error::did_you_mean(key, TOP_LEVEL_KEYS) {
                reason = format!("{reason}; did you mean `{s}`?");
            }
            return Err(ScenarioError::new(
                ErrorKind::UnknownKey,
                origin,
                join("", key),
                reason,
            ));
        }
    }
    let version = match doc.get("schema_version") {
        None => {
            return Err(ScenarioError::new(
                ErrorKind::Missing,
                origin,
                "schema_version",
                format!("missing (this reader understands {SCHEMA_VERSION})"),
            ))
        }
        Some(v) => de::read::<i64>(v, "schema_version", origin)?,
    };
    if version != SCHEMA_VERSION {
        return Err(ScenarioError::invalid(
            origin,
            "schema_version",
            format!("unsupported version {version} (this reader understands {SCHEMA_VERSION})"),
        ));
    }
    let string = |key: &str, default: &str| -> Result<String, ScenarioError> {
        doc.get(key)
            .map(|v| de::read::<String>(v, key, origin))
            .unwrap_or_else(|| Ok(default.to_string()))
    };
    let name = string("name", default_name)?;
    // It names the default output folder and the log files, which must stay inside the
    // output folder: no separators, no leading dot (`.`, `..`, hidden files).
    if name.is_empty()
        || name.starts_with('.')
        || name.len() > MAX_NAME_LEN
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
    {
        let shown: String = name.chars().take(40).collect();
        let more = if name.chars().count() > 40 { "…" } else { "" };
        return Err(ScenarioError::invalid(
            origin,
            "name",
            format!(
                "`{shown}{more}` must be 1 to {MAX_NAME_LEN} ASCII letters, digits, `-`, `_` or `.`, \
                 not starting with `.` (it names files inside the output folder)"
            ),
        ));
    }
    let description = string("description", "")?;
    let seed = doc
        .get("seed")
        .map(|v| de::read::<u64>(v, "seed", origin))
        .unwrap_or(Ok(0))?;

    let vehicle = read_vehicle(&vehicle_table(&doc, origin)?, origin, "vehicle")?;
    let plant = read_plant(&de::section(&doc, "plant", origin)?, origin, "plant")?;
    let truth = read_truth(&doc, origin)?;
    let reference = read_reference(&de::section(&doc, "reference", origin)?, origin)?;
    reference.validate(origin)?;
    // Build once so construction-only checks (polynomial fits) surface as input errors.
    let built = reference.build(origin)?;
    let section = |key: &str| -> Result<toml::Value, ScenarioError> {
        Ok(toml::Value::Table(de::section(&doc, key, origin)?))
    };
    let mut controller: ControllerSpec = de::read(&section("controller")?, "controller", origin)?;
    controller.validate(origin)?;
    if let Some(ol) = controller.open_loop.as_mut() {
        if let Some(file) = &ol.file {
            let path = Path::new(origin)
                .parent()
                .unwrap_or(Path::new(""))
                .join(file);
            let bad =
                |why: String| ScenarioError::invalid(origin, "controller.open_loop.file", why);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| bad(format!("cannot read `{}`: {e}", path.display())))?;
            ol.table = parse_open_loop_csv(&text)
                .map_err(|why| bad(format!("`{}`: {why}", path.display())))?;
        }
        // The rows against this vehicle's rotor limit, now rather than when the run starts.
        ol.build(&vehicle, origin)?;
    }
    if let Some(t) = &controller.learner {
        // Checked at parse time over the preset's configuration; the builder lays them over
        // the same base (with the run's warm-start weights).
        let base = learner::preset_settings(controller.preset, None).learner;
        learner::learner_config(&base, t, origin)?;
    }
    let adversary: AdversarySpec = de::read(&section("adversary")?, "adversary", origin)?;
    let perturbations: PerturbationSpec =
        de::read(&section("perturbations")?, "perturbations", origin)?;
    let output: OutputSpec = de::read(&section("output")?, "output", origin)?;
    let sim = sim_config(
        &doc,
        origin,
        seed,
        &controller,
        &adversary,
        &perturbations,
        &output,
    )?;
    check_ground(&reference, &built, &sim, origin)?;
    let mut scenario = Scenario {
        origin: origin.to_string(),
        name,
        description,
        seed,
        vehicle,
        plant,
        truth,
        reference,
        controller,
        adversary,
        perturbations,
        sim,
        output,
        document: doc,
        critic: None,
    };
    scenario.critic = read_critic(&scenario)?;
    Ok(scenario)
}

/// The critic file of `controller.critic_file`, read and checked against the scenario's
/// game: a critic is the value of one game, and flown in another it is neither that game's
/// value nor a stabilizing warm start. Every mismatch is an error naming the key and both
/// values.
fn read_critic(s: &Scenario) -> Result<Option<CriticFile>, ScenarioError> {
    let c = &s.controller;
    let Some(name) = &c.critic_file else {
        for (key, set) in [
            (
                "controller.critic_kinematic_value",
                c.critic_kinematic_value,
            ),
            (
                "controller.critic_unactuated_value",
                c.critic_unactuated_value,
            ),
        ] {
            if set {
                return Err(ScenarioError::invalid(
                    s.origin.as_str(),
                    key,
                    "the term is a critic file's; controller.critic_file is not set",
                ));
            }
        }
        return Ok(None);
    };
    let o = s.origin.as_str();
    let bad = |why: String| {
        ScenarioError::invalid(o, "controller.critic_file", format!("`{name}`: {why}"))
    };
    if c.preset != LearnedPreset::PolicyIteration {
        return Err(bad("the file's weights warm-start the policy_iteration preset; controller.preset is not it".into()));
    }
    if c.integral.is_some() {
        return Err(bad(
            "the file's critic is defined on the 12-state game; controller.integral adds states"
                .into(),
        ));
    }
    let file = CriticFile::shipped_named(name)
        .unwrap_or_else(|| {
            let path = Path::new(o).parent().unwrap_or(Path::new("")).join(name);
            CriticFile::load(&path)
        })
        .map_err(|e| bad(e.to_string()))?;
    // A value term holds only in the saturated coordinates it was fitted in.
    let fitted_coordinates = |key: &str, k: &crate::critic_file::KinematicValueRecord| {
        if c.critic_saturation == Some(k.widths()) {
            return Ok(());
        }
        Err(ScenarioError::invalid(
            o,
            key,
            format!(
                "the term was fitted with the critic in saturated coordinates {:?}; \
                 controller.critic_saturation must be those",
                k.widths()
            ),
        ))
    };
    if c.critic_unactuated_value {
        let key = "controller.critic_unactuated_value";
        if c.critic_kinematic_value {
            return Err(ScenarioError::invalid(
                o,
                key,
                "the term is fitted in place of the kinematic one, to the same returns; \
                 set controller.critic_kinematic_value = false",
            ));
        }
        let Some(k) = file
            .kinematic_value
            .as_ref()
            .filter(|k| k.unactuated.is_some())
        else {
            return Err(ScenarioError::invalid(
                o,
                key,
                format!("the critic file `{name}` has no unactuated value term"),
            ));
        };
        fitted_coordinates(key, k)?;
    }
    if c.critic_kinematic_value {
        let kv = "controller.critic_kinematic_value";
        let Some(k) = &file.kinematic_value else {
            return Err(ScenarioError::invalid(
                o,
                kv,
                format!("the critic file `{name}` has no kinematic value term"),
            ));
        };
        fitted_coordinates(kv, k)?;
    }
    let g = &file.game;
    if file.saturation.is_some() {
        return Err(bad("it has saturation-scale features, which the learned controller's critic does not take (pre-train without --saturation-features)".into()));
    }
    if g.vehicle != "bebop2" || s.vehicle != Vehicle::bebop2() {
        return Err(bad(format!(
            "it is a value of the {} game; this scenario's vehicle is not the bebop2 preset",
            g.vehicle
        )));
    }
    if g.adversary != "matched" || s.adversary.map != crate::perturb::AdversaryMap::Matched {
        return Err(bad("it is a value of the game with the matched (actuator) adversary; adversary.map differs".into()));
    }
    if c.input_scale.scale(&s.vehicle) != saddle_quad::input_scale::InputScale::SI {
        return Err(bad(
            "its game is stated in SI inputs (N, N m); controller.input_scale gives other units"
                .into(),
        ));
    }
    // The file's numbers went through JSON (one ulp, the critic file's module docs).
    let same = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    let q = c.q.matrix(12, o, "controller.q")?;
    let r = c.r.matrix(4, o, "controller.r")?;
    let scalar = |m: &nalgebra::DMatrix<f64>, v: f64| {
        (0..m.nrows())
            .all(|i| (0..m.ncols()).all(|j| same(m[(i, j)], if i == j { v } else { 0.0 })))
    };
    for (key, ok, file_value) in [
        (
            "controller.gamma",
            same(c.gamma, g.gamma),
            format!("γ = {}", g.gamma),
        ),
        ("controller.q", scalar(&q, g.q), format!("Q = {} I", g.q)),
        ("controller.r", scalar(&r, g.r), format!("R = {} I", g.r)),
    ] {
        if !ok {
            return Err(bad(format!(
                "it is a value of the game with {file_value}; {key} differs"
            )));
        }
    }
    let file_position = g.position_cost.as_ref().map(PositionCostRecord::widths);
    // Every width infinite is the quadratic cost, as the file records it (absent).
    let own_position = c.position_cost.filter(|w| w.iter().any(|x| x.is_finite()));
    let position_agrees = match (own_position, file_position) {
        (None, None) => true,
        (Some(a), Some(b)) => a.iter().zip(&b).all(|(x, y)| same(*x, *y)),
        _ => false,
    };
    if !position_agrees {
        return Err(bad(match file_position {
            Some(w) => format!("it is a value of the game with the position cost of widths {w:?} m; controller.position_cost must be those"),
            None => "it is a value of the game with the quadratic position cost; controller.position_cost must be absent".into(),
        }));
    }
    let (input_bound, adversary_bound) = fly::resolved_bounds(s);
    if !input_bound
        .iter()
        .zip(&g.input_bound)
        .all(|(a, b)| same(*a, *b))
    {
        return Err(bad(format!(
            "its operator bounds are {:?}; this scenario's controller.input_bound (or the vehicle's authority) is {input_bound:?}",
            g.input_bound
        )));
    }
    let file_box = g.adversary_bound.unwrap_or([f64::INFINITY; 4]);
    if !adversary_bound
        .iter()
        .zip(&file_box)
        .all(|(a, b)| same(*a, *b))
    {
        return Err(bad(format!(
            "its adversary's box is {file_box:?}; this scenario's controller.adversary_bound (or half of ū) is {adversary_bound:?}"
        )));
    }
    Ok(Some(file))
}

/// Keys of `SimConfig` that a scenario sets elsewhere, and where.
const SIM_KEYS_ELSEWHERE: [(&str, &str); 4] = [
    ("seed", "the top-level `seed`"),
    ("cost", "`[controller]` (gamma, q, r, input_bound)"),
    ("perturb", "`[adversary]` and `[perturbations]`"),
    ("log", "`[output]`"),
];

/// `sim.initial.spread = "envelope"`: the pre-training's mission envelope
/// ([`crate::pretrain::Envelope::mission`]), so random starts cover the states the deep
/// critic was trained on; any other word is an error naming the key.
fn envelope_spread(sim: &mut toml::Table, origin: &str) -> Result<(), ScenarioError> {
    let Some(toml::Value::Table(initial)) = sim.get_mut("initial") else {
        return Ok(());
    };
    let Some(toml::Value::String(word)) = initial.get("spread") else {
        return Ok(());
    };
    if word != "envelope" {
        return Err(ScenarioError::invalid(
            origin,
            "sim.initial.spread",
            format!("`{word}` is not a spread: 12 half-widths or \"envelope\""),
        ));
    }
    let hw = crate::pretrain::Envelope::mission().half_widths();
    initial.insert(
        "spread".into(),
        toml::Value::Array(hw.iter().map(|&w| toml::Value::Float(w)).collect()),
    );
    Ok(())
}

/// Assembles and validates the simulation settings (see [`Scenario::sim`]).
fn sim_config(
    doc: &toml::Table,
    origin: &str,
    seed: u64,
    controller: &ControllerSpec,
    adversary: &AdversarySpec,
    perturbations: &PerturbationSpec,
    output: &OutputSpec,
) -> Result<SimConfig, ScenarioError> {
    let table = de::section(doc, "sim", origin)?;
    for (key, home) in SIM_KEYS_ELSEWHERE {
        if table.contains_key(key) {
            return Err(ScenarioError::new(
                ErrorKind::UnknownKey,
                origin,
                join("sim", key),
                format!("not a [sim] key: it is set by {home}"),
            ));
        }
    }
    let mut table = table;
    envelope_spread(&mut table, origin)?;
    let mut sim: SimConfig = de::read(&toml::Value::Table(table), "sim", origin)?;
    sim.seed = seed;
    sim.cost = CostConfig {
        q: diagonal::<12>(&controller.q, origin, "controller.q")?,
        r: diagonal::<4>(&controller.r, origin, "controller.r")?,
        ubar: controller.input_bound,
        gamma: controller.gamma,
        // The vehicle's input scales are set when the run is built (`fly::build`).
        input_scale: [1.0; 4],
        position_cost: controller.position_cost,
    };
    sim.log = LogConfig {
        rate_hz: output.rate_hz,
        measured: output.measured,
    };
    sim.perturb = PerturbConfig {
        map: adversary.map,
        adversary: match adversary.kind {
            AdversaryChoice::Learned => AdversaryKind::Learned,
            AdversaryChoice::None | AdversaryChoice::WorstCaseGare => AdversaryKind::None,
        },
        signals: adversary.signals.clone(),
        // `error_clip` is computed when the run is built (it needs the hover GARE).
        max_norm: match adversary.max_norm {
            Some(NormBound::Value(v)) => Some(v),
            Some(NormBound::ErrorClip) | None => None,
        },
        // The game's box needs the vehicle; it is set when the run is built (`fly::build`).
        channel_bound: None,
        gust: perturbations.gust.clone(),
        measurement: perturbations.measurement.clone(),
        faults: perturbations.faults.clone(),
        disturbance: perturbations.disturbance,
    };
    if adversary.map == crate::perturb::AdversaryMap::ForceTorque
        && controller
            .adversary_bound
            .is_some_and(|b| b.iter().any(|v| v.is_finite()))
    {
        return Err(ScenarioError::invalid(
            origin,
            "controller.adversary_bound",
            "bounds the actuator map's channels [T, τ]; adversary.map = \"force_torque\" acts beside the rotors",
        ));
    }
    sim.validate().map_err(|e| sim_error(e, origin))?;
    if controller.tilt_limit_deg.to_radians() >= sim.divergence.tilt {
        // The controller may then command a tilt at which the loop already declares the
        // vehicle lost: every aggressive manoeuvre would end as a divergence.
        return Err(ScenarioError::invalid(
            origin,
            "controller.tilt_limit_deg",
            format!(
                "{}° is not below the divergence bound sim.divergence.tilt = {:.1}°",
                controller.tilt_limit_deg,
                sim.divergence.tilt.to_degrees()
            ),
        ));
    }
    if sim.metrics_window > sim.duration * (1.0 + 1e-12) {
        // A window longer than the run averages over all of it, start-up included, and
        // hides what happened at its end (a fault's effect, a steady offset).
        return Err(ScenarioError::invalid(
            origin,
            "sim.metrics_window",
            format!(
                "{} s is longer than the run (sim.duration = {} s); set it to at most the duration",
                sim.metrics_window, sim.duration
            ),
        ));
    }
    Ok(sim)
}

/// A mission into the ground, or a start below it, is refused when the file is read, naming
/// the key: with NED axes altitude `h` is `z = -h`, and `z = +24` for 24 m up is the likely
/// mistake. The reference is checked on the loop's control grid over the whole run.
fn check_ground(
    reference: &ReferenceSpec,
    built: &saddle_quad::reference::AnyReference,
    sim: &SimConfig,
    origin: &str,
) -> Result<(), ScenarioError> {
    use saddle_quad::reference::FlatReference;
    let Some(ground) = sim.ground.altitude() else {
        return Ok(());
    };
    let under = |z: f64| {
        format!(
            "z = {z} m is altitude {} m, below the ground at {ground} m (sim.ground; NED: z is \
             down, altitude h is z = -h)",
            -z
        )
    };
    if let Some((t, altitude, _)) =
        crate::sim::reference_below_ground(built, sim.ground, sim.duration, sim.control_period)
    {
        let z = -altitude;
        let (field, problem) = match reference {
            ReferenceSpec::Circle(c) => ("reference.center[2]".to_string(), under(c.center[2])),
            ReferenceSpec::Figure8(f) => ("reference.center[2]".to_string(), under(f.center[2])),
            ReferenceSpec::Hover(h) => ("reference.position[2]".to_string(), under(h.position[2])),
            ReferenceSpec::Helix(h) if sim.ground.below(h.center[2]) => {
                ("reference.center[2]".to_string(), under(h.center[2]))
            }
            ReferenceSpec::Helix(h) => (
                "reference.vertical_speed".to_string(),
                format!(
                    "{} m/s (NED: positive sinks) takes the helix below the ground at t = {t} s: {}",
                    h.vertical_speed,
                    under(z)
                ),
            ),
            ReferenceSpec::Waypoints(w) => match w
                .points
                .iter()
                .position(|p| sim.ground.below(p.position[2]))
            {
                Some(i) => (
                    format!("reference.points[{i}].position[2]"),
                    under(w.points[i].position[2]),
                ),
                None => (
                    "reference.points".to_string(),
                    format!(
                        "the polynomial between the waypoints dips below the ground at t = {t} s: {}",
                        under(z)
                    ),
                ),
            },
        };
        return Err(ScenarioError::invalid(origin, field, problem));
    }
    let start = if sim.initial.on_reference {
        built.flat(0.0).position.z + sim.initial.position[2]
    } else {
        sim.initial.position[2]
    };
    if sim.ground.below(start) {
        return Err(ScenarioError::invalid(
            origin,
            "sim.initial.position[2]",
            format!("the start is below the ground: {}", under(start)),
        ));
    }
    // Every draw of the spread must start above the ground, not only this seed's.
    if let Some(hw) = &sim.initial.spread {
        let lowest = start + hw[2];
        if sim.ground.below(lowest) {
            return Err(ScenarioError::invalid(
                origin,
                "sim.initial.spread[2]",
                format!(
                    "a start drawn {} m below the nominal one is below the ground: {}",
                    hw[2],
                    under(lowest)
                ),
            ));
        }
    }
    Ok(())
}

/// The diagonal of a weight the simulation's cost integral uses (it takes diagonal Q, R).
fn diagonal<const N: usize>(
    w: &WeightSpec,
    origin: &str,
    field: &str,
) -> Result<[f64; N], ScenarioError> {
    let m = w.matrix(N, origin, field)?;
    let mut d = [0.0; N];
    for i in 0..N {
        for j in 0..N {
            if i != j && m[(i, j)] != 0.0 {
                return Err(ScenarioError::invalid(
                    origin,
                    field,
                    "must be diagonal: the simulation's cost integral uses diagonal weights",
                ));
            }
        }
        d[i] = m[(i, i)];
    }
    Ok(d)
}

/// A simulation-settings error, its field renamed to where the scenario file sets it.
pub fn sim_error(e: SimError, origin: &str) -> ScenarioError {
    match e {
        SimError::Config(FieldError { field, problem }) => {
            let problem = problem.to_string();
            const HOMES: [(&str, &str); 14] = [
                ("perturb.adversary", "adversary"),
                ("perturb.map", "adversary.map"),
                ("perturb.signals", "adversary.signals"),
                ("perturb.max_norm", "adversary.max_norm"),
                ("perturb.channel_bound", "controller.adversary_bound"),
                ("perturb.measurement", "perturbations.measurement"),
                ("perturb.gust", "perturbations.gust"),
                ("perturb.faults", "perturbations.faults"),
                ("perturb.disturbance", "perturbations.disturbance"),
                ("cost.gamma", "controller.gamma"),
                ("cost.q", "controller.q"),
                ("cost.r", "controller.r"),
                ("cost.ubar", "controller.input_bound"),
                ("log", "output"),
            ];
            let renamed = HOMES
                .iter()
                .find_map(|(from, to)| field.strip_prefix(from).map(|rest| format!("{to}{rest}")));
            let field = renamed.unwrap_or_else(|| format!("sim.{field}"));
            ScenarioError::invalid(origin, field, problem)
        }
        other => ScenarioError::invalid(origin, "sim", other.to_string()),
    }
}

/// The simulated plant when it is not the model (`[truth]`): the model's `[vehicle]` and
/// `[plant]` tables with the keys of `[truth.vehicle]` and `[truth.plant]` laid over them
/// (nested tables such as `drag` merged key by key). Every controller, its game and the
/// feed-forward are built on the model; only the simulation flies the truth. A comparison
/// in which every controller knows the plant exactly ranks nothing (DESIGN.md §9).
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    /// The true vehicle.
    pub vehicle: Vehicle,
    /// The true plant terms.
    pub plant: PlantConfig,
}

/// The `[vehicle]` table, the Bebop 2 preset when it is empty.
fn vehicle_table(doc: &toml::Table, origin: &str) -> Result<toml::Table, ScenarioError> {
    let mut table = de::section(doc, "vehicle", origin)?;
    if table.is_empty() {
        table.insert("preset".into(), toml::Value::String("bebop2".into()));
    }
    Ok(table)
}

fn read_plant(table: &toml::Table, origin: &str, at: &str) -> Result<PlantConfig, ScenarioError> {
    let plant: PlantConfig = de::read(&toml::Value::Table(table.clone()), at, origin)?;
    plant.validate().map_err(|e| match e {
        saddle_quad::dynamics::PlantError::Config(e) => {
            let field = join(at, &e.field);
            ScenarioError::field(origin, e.renamed(field))
        }
        other => ScenarioError::invalid(origin, at, other.to_string()),
    })?;
    Ok(plant)
}

/// Lays the keys of `over` on `base`, merging tables present in both.
fn overlay(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => overlay(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn read_truth(doc: &toml::Table, origin: &str) -> Result<Option<Truth>, ScenarioError> {
    if !doc.contains_key("truth") {
        return Ok(None);
    }
    let truth = de::section(doc, "truth", origin)?;
    const KEYS: [&str; 2] = ["vehicle", "plant"];
    if let Some(k) = truth.keys().find(|k| !KEYS.contains(&k.as_str())) {
        let hint = error::did_you_mean(k, KEYS)
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        return Err(ScenarioError::new(
            ErrorKind::UnknownKey,
            origin,
            join("truth", k),
            format!("unknown key (known: vehicle, plant){hint}"),
        ));
    }
    let part = |key: &str| match truth.get(key) {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t.clone()),
        Some(other) => Err(ScenarioError::new(
            ErrorKind::Type,
            origin,
            join("truth", key),
            format!("expected a table, found {}", other.type_str()),
        )),
    };
    let mut vehicle = vehicle_table(doc, origin)?;
    overlay(&mut vehicle, &part("vehicle")?);
    let mut plant = de::section(doc, "plant", origin)?;
    overlay(&mut plant, &part("plant")?);
    Ok(Some(Truth {
        vehicle: read_vehicle(&vehicle, origin, "truth.vehicle")?,
        plant: read_plant(&plant, origin, "truth.plant")?,
    }))
}

/// The vehicle of a `[vehicle]`-like table; errors name `at` (`vehicle`, `truth.vehicle`).
fn read_vehicle(table: &toml::Table, origin: &str, at: &str) -> Result<Vehicle, ScenarioError> {
    use crate::vehicle_file::VehicleFileError as E;
    crate::vehicle_file::vehicle_from_table(table, origin).map_err(|e| match e {
        E::Invalid { source, .. } => {
            use saddle_quad::vehicle::VehicleError;
            match source {
                VehicleError::Field(e) => {
                    let field = format!("{at}.{}", e.field);
                    ScenarioError::field(origin, e.renamed(field))
                }
                other @ VehicleError::CannotHover { .. } => {
                    ScenarioError::invalid(origin, at, other.to_string())
                }
            }
        }
        E::UnknownPreset { name, .. } => ScenarioError::new(
            ErrorKind::Type,
            origin,
            join(at, "preset"),
            format!(
                "unknown preset `{name}` (known: {}){}",
                Vehicle::PRESETS.join(", "),
                error::did_you_mean(&name, Vehicle::PRESETS)
                    .map(|s| format!("; did you mean `{s}`?"))
                    .unwrap_or_default()
            ),
        ),
        E::Toml { message, .. } => {
            // The vehicle reader's messages read "[vehicle]: unknown field `mas`, ..." or
            // "missing field `vehicle.inertia` (...)": recover the field for the path.
            let m = message.trim_start_matches("[vehicle]: ").to_string();
            let (kind, field) = if let Some((_, given, _)) = error::parse_unknown(&m) {
                (ErrorKind::UnknownKey, join(at, &given))
            } else if let Some(rest) = m.strip_prefix("missing field `") {
                let f = rest.split('`').next().unwrap_or("vehicle");
                let f = match f.strip_prefix("vehicle") {
                    Some(rest) => format!("{at}{rest}"),
                    None => f.to_string(),
                };
                (ErrorKind::Missing, f)
            } else {
                (ErrorKind::Type, at.to_string())
            };
            ScenarioError::new(kind, origin, field, error::with_suggestion(&m))
        }
        other => ScenarioError::invalid(origin, at, other.to_string()),
    })
}

fn read_reference(table: &toml::Table, origin: &str) -> Result<ReferenceSpec, ScenarioError> {
    let (kind, rest) = de::tagged(table, "reference", origin, &REFERENCE_KINDS, Some("circle"))?;
    let p = "reference";
    Ok(match kind {
        "circle" => ReferenceSpec::Circle(de::read(&rest, p, origin)?),
        "hover" => ReferenceSpec::Hover(de::read(&rest, p, origin)?),
        "figure8" => ReferenceSpec::Figure8(de::read(&rest, p, origin)?),
        "helix" => ReferenceSpec::Helix(de::read(&rest, p, origin)?),
        "waypoints" => ReferenceSpec::Waypoints(de::read(&rest, p, origin)?),
        other => {
            return Err(ScenarioError::invalid(
                origin,
                "reference.kind",
                format!(
                    "`{other}` has no reader (known: {})",
                    REFERENCE_KINDS.join(", ")
                ),
            ))
        }
    })
}

/// Why a value cannot be set at a dotted path of a document; each names the path (or the
/// part of it) that fails.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SetPathError {
    /// An empty segment (`a..b`, a leading or trailing dot, or an empty path).
    #[error("`{0}` is not a dotted path")]
    NotDotted(String),
    /// `key[i]` whose `i` is not an index.
    #[error("`{0}` has no valid index")]
    BadIndex(String),
    /// A segment followed by more of the path holds something other than a table.
    #[error("`{0}` is not a table")]
    NotATable(String),
    /// `key[i]` where `key` is not an array.
    #[error("`{0}` is not an array")]
    NotAnArray(String),
    /// `key[i]` past the array's end.
    #[error("`{path}`: index {index} out of range (length {len})")]
    IndexOutOfRange {
        /// The path up to and including `key[i]`.
        path: String,
        /// `i`.
        index: usize,
        /// The array's length.
        len: usize,
    },
}

/// Sets the value at a dotted `path` (`controller.gamma`, `perturbations.faults[0].time`) of
/// a document, creating missing tables on the way. Errors say why the path cannot be set.
pub fn set_path(doc: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), SetPathError> {
    let segments: Vec<&str> = path.split('.').collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err(SetPathError::NotDotted(path.into()));
    }
    let mut table = doc;
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        let (key, index) = match seg.find('[') {
            Some(b) if seg.ends_with(']') => {
                let idx: usize = seg[b + 1..seg.len() - 1]
                    .parse()
                    .map_err(|_| SetPathError::BadIndex((*seg).into()))?;
                (&seg[..b], Some(idx))
            }
            _ => (*seg, None),
        };
        let here = segments[..=i].join(".");
        match index {
            None if last => {
                table.insert(key.to_string(), value);
                return Ok(());
            }
            None => {
                let entry = table
                    .entry(key.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = entry
                    .as_table_mut()
                    .ok_or_else(|| SetPathError::NotATable(here.clone()))?;
            }
            Some(idx) => {
                let arr = table
                    .get_mut(key)
                    .and_then(toml::Value::as_array_mut)
                    .ok_or_else(|| {
                        let parent = segments[..i].join(".");
                        SetPathError::NotAnArray(join(&parent, key))
                    })?;
                let len = arr.len();
                let slot = arr
                    .get_mut(idx)
                    .ok_or_else(|| SetPathError::IndexOutOfRange {
                        path: here.clone(),
                        index: idx,
                        len,
                    })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                table = slot
                    .as_table_mut()
                    .ok_or_else(|| SetPathError::NotATable(here.clone()))?;
            }
        }
    }
    Ok(())
}

/// Where the shipped scenarios live: `$SADDLE_SCENARIOS`, else `./scenarios` if it exists,
/// else the repository's `scenarios/` folder this binary was built from.
pub fn shipped_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SADDLE_SCENARIOS") {
        return PathBuf::from(d);
    }
    let local = PathBuf::from("scenarios");
    if local.is_dir() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

/// A scenario argument as a file: `file` itself when it is a file or ends in `.toml`, else
/// the shipped scenario of that name when there is one (`hover-hinf` for
/// `scenarios/hover-hinf.toml`, `paper/main` for `scenarios/paper/main.toml`, under
/// [`shipped_dir`]), else `file` (whose loading then names it as missing).
pub fn resolve(file: &str) -> PathBuf {
    let p = PathBuf::from(file);
    if p.is_file() || file.ends_with(".toml") {
        return p;
    }
    let shipped = shipped_dir().join(format!("{file}.toml"));
    if shipped.is_file() {
        shipped
    } else {
        p
    }
}

/// The shipped scenario files (`*.toml` in [`shipped_dir`] and its subfolders, such as
/// `paper/`), sorted by path.
pub fn shipped() -> std::io::Result<Vec<PathBuf>> {
    fn walk(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for e in std::fs::read_dir(dir)? {
            let p = e?.path();
            if p.is_dir() && depth < 4 {
                walk(&p, depth + 1, out)?;
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    walk(&shipped_dir(), 0, &mut files)?;
    files.sort();
    Ok(files)
}

/// The name `saddle run` accepts for a shipped file: its path below [`shipped_dir`] without
/// `.toml`, with `/` separators (`hover-hinf`, `paper/main`).
pub fn shipped_name(path: &Path) -> String {
    let rel = path.strip_prefix(shipped_dir()).unwrap_or(path);
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if let Some(last) = parts.last_mut() {
        if let Some(stem) = last.strip_suffix(".toml") {
            *last = stem.to_string();
        }
    }
    parts.join("/")
}
