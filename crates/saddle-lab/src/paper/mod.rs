//! `saddle paper`: the experiments of the paper's Section VI as a list of
//! runs, flown in parallel, written as logs, figures, `summary.json` and `report.md`.
//!
//! Every run is a shipped scenario file under `scenarios/paper/` ([`RUNS`], embedded with
//! `include_str!` so the binary works from any folder), or a point of a shipped sweep file
//! (the vehicles, model-mismatch and γ studies: `saddle sweep` flies the same file): the main mission (Figs 2-7), the
//! noise study (Figs 8-10: the main run and five measurement-noise levels, two low and three
//! high), the buffer study (Figs 11-13: no data, a small, the original and a large history
//! stack), the paper-literal configuration, the baselines on the same mission and adversary,
//! the integral-action study (a constant push, without and with `[controller.integral]`),
//! and the attenuation test (Fig. 14, eq. 62: after learning, weights frozen, start on the
//! reference, finite-energy exogenous adversary), which continues the main run
//! (`controller.after = "main.toml"`). The files are flown by [`crate::scenario::fly`], the
//! path `saddle run scenarios/paper/X.toml` takes, so the paper and the files cannot drift.
//! This module adds only the presentation: which study a file belongs to and its legend.
//!
//! Who flies a run is a [`Backend`]: the orchestration here knows nothing of the loop or the
//! controllers, so it is tested with synthetic backends; [`ScenarioBackend`] is the real one.

use crate::report::figures::{figure_stems, MismatchRun, Written};
use crate::report::summary::SUMMARY_SCHEMA_VERSION;
use crate::report::{
    write_paper_figures, write_report, PaperFigures, ReportError, RunFacts, RunSummary, Settings,
    Study, StudyInfo, Summary, Trace,
};
use crate::scenario::fly::FlyError;
use crate::scenario::{self, ControllerKind, LearnedPreset, Scenario, ScenarioError};
use crate::sweep::Cancel;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The folder of the paper's scenario files, relative to the repository root.
pub const SCENARIO_DIR: &str = "scenarios/paper";

/// A run's legend label.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Label {
    /// This text.
    Text(&'static str),
    /// `noise σ = <position noise> m`, read from the file.
    NoiseSigma,
    /// The file is a sweep (`[sweep]`): one run per point, each labelled with its
    /// parameters' values (`crazyflie · learned`).
    SweepValues,
    /// The file is a sweep whose points differ in the controller: each labelled with its
    /// controller's name ([`controller_name`]: `learned-deep-noclip`).
    SweepController,
}

/// One shipped file of the paper and how the report presents it.
#[derive(Clone, Copy, Debug)]
pub struct PaperRun {
    /// File name under [`SCENARIO_DIR`] (its stem is the run's name).
    pub file: &'static str,
    /// Study (a section of `report.md`, a group of figures).
    pub study: Study,
    /// Legend label.
    pub label: Label,
    /// The file's text, embedded at build time.
    pub text: &'static str,
}

macro_rules! paper_run {
    ($file:literal, $study:expr, $label:expr) => {
        PaperRun {
            file: $file,
            study: $study,
            label: $label,
            text: include_str!(concat!("../../../../scenarios/paper/", $file)),
        }
    };
}

/// Every run of `saddle paper`, in report order. A file whose `controller.after` names
/// another is flown right after it, with its controller (the attenuation test).
pub const RUNS: [PaperRun; 25] = [
    paper_run!("main.toml", Study::Main, Label::Text("main")),
    paper_run!(
        "attenuation.toml",
        Study::Attenuation,
        Label::Text("attenuation test")
    ),
    paper_run!("noise1.toml", Study::Noise, Label::NoiseSigma),
    paper_run!("noise2.toml", Study::Noise, Label::NoiseSigma),
    paper_run!("noise3.toml", Study::Noise, Label::NoiseSigma),
    paper_run!("noise4.toml", Study::Noise, Label::NoiseSigma),
    paper_run!("noise5.toml", Study::Noise, Label::NoiseSigma),
    paper_run!("buffer_none.toml", Study::Buffer, Label::Text("none")),
    paper_run!("buffer_small.toml", Study::Buffer, Label::Text("small")),
    paper_run!(
        "buffer_original.toml",
        Study::Buffer,
        Label::Text("original")
    ),
    paper_run!("buffer_large.toml", Study::Buffer, Label::Text("large")),
    paper_run!(
        "paper_literal.toml",
        Study::PaperLiteral,
        Label::Text("paper-literal")
    ),
    paper_run!("cmp_learned.toml", Study::Baselines, Label::Text("learned")),
    paper_run!("cmp_lqr.toml", Study::Baselines, Label::Text("lqr")),
    paper_run!("cmp_hinf.toml", Study::Baselines, Label::Text("hinf")),
    paper_run!("cmp_se3.toml", Study::Baselines, Label::Text("se3")),
    paper_run!("cmp_pid.toml", Study::Baselines, Label::Text("pid")),
    paper_run!(
        "push.toml",
        Study::Integral,
        Label::Text("no integral action")
    ),
    paper_run!(
        "push_integral.toml",
        Study::Integral,
        Label::Text("integral action")
    ),
    paper_run!("vehicles.toml", Study::Vehicles, Label::SweepValues),
    paper_run!("mismatch.toml", Study::Mismatch, Label::SweepValues),
    paper_run!("gamma.toml", Study::Gamma, Label::SweepValues),
    paper_run!("global_main.toml", Study::Global, Label::SweepController),
    paper_run!("global_starts.toml", Study::Global, Label::SweepController),
    paper_run!(
        "global_attenuation.toml",
        Study::Global,
        Label::SweepController
    ),
];

/// The controller's name in logs and tables: the kind, `learned-paper-literal` for the
/// paper-literal preset, `learned-integral` with integral action, then `-deep` for a
/// pre-trained critic file, `-huber` in the game with a saturating position cost, `-sat` for
/// a critic in saturated coordinates, `-kv` with the file's kinematic value term, `-ua` with
/// its unactuated value term and `-noclip` without the error clip.
pub fn controller_name(c: &scenario::ControllerSpec) -> String {
    let learned = |base: &str| {
        let deep = if c.critic_file.is_some() { "-deep" } else { "" };
        let huber = if c.position_cost.is_some() {
            "-huber"
        } else {
            ""
        };
        let sat = if c.critic_saturation.is_some() {
            "-sat"
        } else {
            ""
        };
        let kv = if c.critic_kinematic_value { "-kv" } else { "" };
        let ua = if c.critic_unactuated_value { "-ua" } else { "" };
        let clip = match c.error_clip {
            scenario::ErrorClipSpec::Off => "-noclip",
            _ => "",
        };
        format!("{base}{deep}{huber}{sat}{kv}{ua}{clip}")
    };
    match (c.kind, c.preset) {
        (ControllerKind::Learned, LearnedPreset::PaperLiteral) => learned("learned-paper-literal"),
        (ControllerKind::Learned, _) if c.integral.is_some() => learned("learned-integral"),
        (ControllerKind::Learned, _) => learned("learned"),
        (ControllerKind::Lqr, _) => "lqr".into(),
        (ControllerKind::Hinf, _) => "hinf".into(),
        (ControllerKind::Se3, _) => "se3".into(),
        (ControllerKind::Pid, _) => "pid".into(),
        (ControllerKind::OpenLoop, _) => "open_loop".into(),
    }
}

/// One run of a study: a shipped file, read, with the command's overrides applied.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Unique name (`logs/<name>.csv`): the scenario's name.
    pub name: String,
    /// Study.
    pub study: Study,
    /// Legend label.
    pub label: String,
    /// One-line description for the report: the scenario's.
    pub description: String,
    /// Controller name ([`controller_name`]).
    pub controller: String,
    /// The scenario flown.
    pub scenario: Scenario,
    /// The sweep point's parameters (path, value) for a run of a sweep file, in the sweep's
    /// order (the `list` entry's, then the grid's); empty for a file flown as written.
    pub params: Vec<(String, toml::Value)>,
    /// The run that continues this one (its `controller.after` names this file), flown
    /// right after it with the same controller.
    pub then: Option<Box<RunSpec>>,
}

impl RunSpec {
    /// This run and the runs that continue it, in flight order.
    pub fn chain(&self) -> Vec<&RunSpec> {
        let mut v = vec![self];
        while let Some(n) = &v.last().expect("non-empty").then {
            v.push(n);
        }
        v
    }

    /// Whether this run continues another (`controller.after`).
    pub fn continues(&self) -> bool {
        self.scenario.controller.after.is_some()
    }

    /// γ of the design.
    pub fn gamma(&self) -> f64 {
        self.scenario.controller.gamma
    }

    /// Window of the RMS / max position error, s (`sim.metrics_window`).
    pub fn window(&self) -> f64 {
        self.scenario.sim.metrics_window
    }
}

/// The attack study's default budget: the start sinusoid, the 48-pulse scan and one CMA-ES
/// generation (14 flights) per controller. With it the attack and γ studies' searches are
/// about half of the command's wall time (39 s, against 19 s with `--attack-budget 0`, on 2
/// threads with the default motor lag; README, "The paper's experiments"); a larger budget
/// searches longer.
pub const PAPER_ATTACK_BUDGET: usize = 63;

/// Overrides of the files' settings (the command's options); `None` keeps the file's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PaperConfig {
    /// Duration of every mission, s (the files: 60 s). The metrics window becomes
    /// `min(file's window, duration / 2)`.
    pub duration: Option<f64>,
    /// Duration of the runs that continue another (the attenuation test; the file: 30 s),
    /// with the same window rule.
    pub attenuation_duration: Option<f64>,
    /// Seed of every run (the files: 2026).
    pub seed: Option<u64>,
    /// Threads (0: rayon's default, one per core).
    pub threads: usize,
    /// Flights of the attack study per controller of the comparison (`None`: not run).
    pub attack_budget: Option<usize>,
}

impl PaperConfig {
    /// A short version (a few seconds of simulated time per run) for tests.
    pub fn quick(seconds: f64) -> Self {
        Self {
            duration: Some(seconds),
            attenuation_duration: Some(seconds),
            ..Self::default()
        }
    }
}

/// The origin a paper file's errors name.
pub fn origin(file: &str) -> String {
    format!("{SCENARIO_DIR}/{file}")
}

/// A paper file read as a scenario, with `cfg`'s overrides.
pub fn read_run(run: &PaperRun, cfg: &PaperConfig) -> Result<Scenario, ScenarioError> {
    let stem = run.file.trim_end_matches(".toml");
    let mut s = scenario::parse_as(run.text, &origin(run.file), stem)?;
    if let Some(seed) = cfg.seed {
        let seed = i64::try_from(seed).map_err(|_| {
            ScenarioError::invalid(&s.origin, "seed", format!("{seed} does not fit TOML"))
        })?;
        s = s.with_overrides(&[("seed", toml::Value::Integer(seed))])?;
    }
    let d = if s.controller.after.is_some() {
        cfg.attenuation_duration
    } else {
        cfg.duration
    };
    match d {
        Some(d) => s.with_duration(d),
        None => Ok(s),
    }
}

/// The runs of every study, in report order; a run that continues another is its `then`.
pub fn studies(cfg: &PaperConfig) -> Result<Vec<RunSpec>, PaperError> {
    let mut specs: Vec<(String, RunSpec)> = Vec::new();
    for run in &RUNS {
        let s = read_run(run, cfg)?;
        if s.document.contains_key("sweep") {
            for p in crate::sweep::expand(&s)? {
                let label = match run.label {
                    Label::SweepValues => sweep_label(&p.params),
                    Label::SweepController => controller_name(&p.scenario.controller),
                    Label::Text(t) => t.to_string(),
                    Label::NoiseSigma => crate::sweep::describe(&p.params),
                };
                specs.push((
                    run.file.to_string(),
                    RunSpec {
                        name: p.scenario.name.clone(),
                        study: run.study,
                        description: format!(
                            "{} ({})",
                            s.description,
                            crate::sweep::describe(&p.params)
                        ),
                        label,
                        controller: controller_name(&p.scenario.controller),
                        scenario: p.scenario,
                        params: p.params,
                        then: None,
                    },
                ));
            }
            continue;
        }
        let label = match run.label {
            Label::Text(t) => t.to_string(),
            Label::NoiseSigma => {
                format!("noise σ = {} m", s.perturbations.measurement.noise.position)
            }
            Label::SweepValues => s.name.clone(),
            Label::SweepController => controller_name(&s.controller),
        };
        specs.push((
            run.file.to_string(),
            RunSpec {
                name: s.name.clone(),
                study: run.study,
                label,
                description: s.description.clone(),
                controller: controller_name(&s.controller),
                scenario: s,
                params: Vec::new(),
                then: None,
            },
        ));
    }
    // Attach every continuation to the run it names by file name (as `saddle run` resolves
    // `controller.after` on disk); a file continued twice or naming no run is an error.
    let (mut followers, leaders): (Vec<_>, Vec<_>) =
        specs.into_iter().partition(|(_, r)| r.continues());
    fn take(file: &str, pool: &mut Vec<(String, RunSpec)>) -> Option<Box<RunSpec>> {
        let j = pool
            .iter()
            .position(|(_, r)| r.scenario.controller.after.as_deref() == Some(file))?;
        let (f, mut r) = pool.remove(j);
        r.then = take(&f, pool);
        Some(Box::new(r))
    }
    let mut out = Vec::new();
    for (file, mut r) in leaders {
        r.then = take(&file, &mut followers);
        out.push(r);
    }
    if let Some((file, r)) = followers.first() {
        return Err(PaperError::Scenario(ScenarioError::invalid(
            &origin(file),
            "controller.after",
            format!(
                "`{}` is not a run of the paper, or another run continues it already",
                r.scenario.controller.after.as_deref().unwrap_or_default()
            ),
        )));
    }
    Ok(out)
}

/// A sweep point's legend: its parameters' values joined by ` · ` (strings unquoted).
fn sweep_label(params: &[(String, toml::Value)]) -> String {
    params
        .iter()
        .map(|(_, v)| match v {
            toml::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
        .collect::<Vec<_>>()
        .join(" · ")
}

/// What a [`Backend`] returns for one flown mission.
#[derive(Clone, Debug)]
pub struct Flown {
    /// The time series (name and label set by the backend from the spec).
    pub trace: Trace,
    /// Divergence diagnostic, `None` if completed.
    pub divergence: Option<String>,
    /// Crash diagnostic (time and contact speed), `None` unless it hit the ground.
    pub crash: Option<String>,
    /// Critic error vs the hover GARE weights at the start and the end (learned runs).
    pub critic_rel_error: Option<(f64, f64)>,
    /// Learned runs: least-squares updates held (stack could not identify the critic) and
    /// targets rejected by the value-sign guard, counted from the controller's start.
    pub critic_updates_skipped: Option<(usize, usize)>,
    /// Learned runs: whether the critic learned from its data.
    pub critic_learned: Option<bool>,
    /// Runs that fly a pre-trained critic file: `‖∇²V̂(0) − 2P‖_F / ‖2P‖_F` of the end
    /// weights against the hover GARE's `P` (`pretrain::measure::hessian_error`).
    pub critic_hessian_rel_error: Option<f64>,
    /// `V̂(e(0))` for the L2-gain slack.
    pub value_at_start: Option<f64>,
    /// The hover-GARE value `e(0)ᵀ P e(0)` of the true initial error.
    pub gare_value_at_start: Option<f64>,
    /// Largest tilt over every control period, degrees, if the backend tracks it (finer than
    /// the log rate the trace is sampled at).
    pub max_tilt_deg: Option<f64>,
    /// The error box where the controller's policy is the game's (the learned controller's
    /// error clip, unbounded without it), for the L2-gain check of [`crate::report::dissipation`].
    pub policy_region: Option<[f64; 12]>,
}

/// Flies runs. Implementations write `logs/<name>.csv` themselves (at the log rate, with
/// their documented columns) into `log_dir`.
pub trait Backend: Sync {
    /// The settings every run shares (vehicle, bounds, rates), for the report.
    fn settings(&self, runs: &[RunSpec]) -> Settings;
    /// Flies `spec` and then the runs that continue it ([`RunSpec::chain`]), one [`Flown`]
    /// each in that order. An `Err` is a chain that could not be set up or flown.
    fn fly(&self, spec: &RunSpec, log_dir: &Path) -> Result<Vec<Flown>, FlyError>;
    /// The global study's value check of the pre-trained critic its runs fly, if the
    /// backend has one (default: none).
    fn value_check(&self, specs: &[RunSpec]) -> Option<ValueCheck> {
        let _ = specs;
        None
    }
}

/// The global study's value check: one row per envelope fraction, and the figure's data.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueCheck {
    /// The rows of `summary.json`.
    pub rows: Vec<crate::report::ValueCheckRow>,
    /// The figures' data: the held-out points of the first row, then of the saturated
    /// row when there is one.
    pub figures: Vec<crate::report::ValueFigure>,
}

/// Why `saddle paper` could not write its outputs (a diverged run is not an error).
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// The output directory cannot be created or written.
    #[error("output directory `{path}` is not writable: {source}")]
    Output {
        /// The directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Writing a figure, the summary or the report failed.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// A paper scenario file does not read (a defect of the build: the files are embedded).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The thread pool could not be built.
    #[error("thread pool: {0}")]
    Threads(#[source] rayon::ThreadPoolBuildError),
    /// The attack study could not build an attacked scenario's loop.
    #[error("attack study: {0}")]
    AttackSetUp(#[source] FlyError),
    /// The attack study's search failed.
    #[error("attack study: {0}")]
    AttackSearch(#[source] crate::attack::AttackError),
    /// Stopped by a cancellation ([`run_paper_with`]) before the outputs were written.
    #[error("interrupted after {flown} of {total} runs: no figure, summary or report written")]
    Interrupted {
        /// Runs flown (their logs are written).
        flown: usize,
        /// Runs of the paper.
        total: usize,
    },
}

/// What `saddle paper` produced.
#[derive(Clone, Debug)]
pub struct PaperOutcome {
    /// The summary written to `summary.json`.
    pub summary: Summary,
    /// The figures written.
    pub figures: Vec<Written>,
    /// Output directory.
    pub out: PathBuf,
}

/// The studies as the report presents them.
pub fn study_infos(runs: &[RunSpec]) -> Vec<StudyInfo> {
    let all: Vec<&RunSpec> = runs.iter().flat_map(|r| r.chain()).collect();
    let gamma = all
        .iter()
        .find(|r| r.study == Study::Main)
        .map_or(f64::NAN, |r| r.gamma());
    let attenuation = all.iter().find(|r| r.study == Study::Attenuation);
    let att_gamma = attenuation.map_or(f64::NAN, |r| r.gamma());
    let att_duration = attenuation.map_or(f64::NAN, |r| r.scenario.sim.duration);
    let f = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
    vec![
        StudyInfo {
            key: Study::Main,
            title: "Main mission (Figs 2-7)".into(),
            description: format!(
                "The paper's mission: circle of radius 5 m at 24 m, yaw π/8, start at the origin at \
                 rest, exploration during the first 10 s, the learned adversary acting throughout, \
                 γ = {}. The L2-gain slack must stay ≥ 0 from the entry into the error clip, where \
                 the learned policy is the game's (`l2_gain_slack_in_region_min`; from e(0) the \
                 quadratic V̂ does not bound the tilt-limited transfer, DESIGN.md §12); the plain \
                 attenuation ratio of this run is reported but proves nothing (large initial \
                 error, eq. 62).",
                gamma
            ),
            figures: f(figure_stems(Study::Main)),
        },
        StudyInfo {
            key: Study::Attenuation,
            title: "Attenuation test (Fig. 14, eq. 62)".into(),
            description: format!(
                "After the main mission the weights are frozen; the vehicle starts on the reference \
                 (e(0) = 0) and a finite-energy decaying sinusoid acts on every channel for {} s. \
                 The ratio ∫(Q + R_s)/∫|u_a|² must stay below γ² = {}.",
                att_duration,
                att_gamma * att_gamma
            ),
            figures: f(figure_stems(Study::Attenuation)),
        },
        StudyInfo {
            key: Study::Noise,
            title: "Noise study (Figs 8-10)".into(),
            description: "The main run (solid) and five runs with white measurement noise on what \
                 the controller sees (faded): two low levels, three high."
                .into(),
            figures: f(figure_stems(Study::Noise)),
        },
        StudyInfo {
            key: Study::Buffer,
            title: "Buffer study (Figs 11-13)".into(),
            description: "The history stack (the paper's experience-replay buffer) with no data, a \
                 small, the original and a large capacity."
                .into(),
            figures: f(figure_stems(Study::Buffer)),
        },
        StudyInfo {
            key: Study::PaperLiteral,
            title: "Paper-literal configuration".into(),
            description: "The laws exactly as printed, beside the default; reported whatever it does."
                .into(),
            figures: f(figure_stems(Study::PaperLiteral)),
        },
        StudyInfo {
            key: Study::Baselines,
            title: "Baselines on the same mission and adversary".into(),
            description: "Every controller meets the same hover-GARE worst-case adversary with the \
                 same tilt limit."
                .into(),
            figures: f(figure_stems(Study::Baselines)),
        },
        StudyInfo {
            key: Study::Integral,
            title: "Integral action under a constant push".into(),
            description: "The main mission with a constant exogenous push on the actuator channels \
                 (0.3 N of thrust, 1 mN m on roll and pitch) on top of the learned adversary, \
                 without and with integral action (`[controller.integral]`: the position error's \
                 integral as three more game states, 120 critic weights, compared with the \
                 augmented hover GARE). The RMS over the last window is the steady offset."
                .into(),
            figures: f(figure_stems(Study::Integral)),
        },
        StudyInfo {
            key: Study::Vehicles,
            title: "Every controller on every vehicle, motor lag on".into(),
            description: "The baselines study's mission and adversary on the Bebop 2, the Bebop 2 \
                 with a rotor limit of thrust-to-weight 2.5 (`bebop2_limited`; the BebopS set's is \
                 15, so its rotor limits never bind), the 30 g Crazyflie and the Hummingbird, with \
                 each vehicle's first-order motor lag on. Q, R and γ weigh the game's inputs in \
                 each vehicle's own units (`controller.input_scale = \"vehicle\"`: thrust against \
                 the weight, torques against their range), so one R means the same on all four. \
                 The controllers' model omits the motor lag; otherwise plant and model agree, so \
                 the RMS errors rank tracking, not robustness to model error."
                .into(),
            figures: f(figure_stems(Study::Vehicles)),
        },
        StudyInfo {
            key: Study::Mismatch,
            title: "Model mismatch: the plant is not the model".into(),
            description: "Every controller and the feed-forward are designed on the nominal Bebop 2 \
                 and flown on a plant that differs (`[truth]`): mass +15 %, inertia ±20 %, \
                 rotational drag 17×/9× the model's, a 30 ms motor lag, 1 cm position noise, and \
                 the model without drag; the first case is the exact model. Each without an \
                 adversary and with the baselines study's, for the learned controller without and \
                 with integral action and the four baselines. This table, not the nominal one, ranks \
                 the controllers: only here does a controller gain or lose by what it does not know."
                .into(),
            figures: f(figure_stems(Study::Mismatch)),
        },
        StudyInfo {
            key: Study::Gamma,
            title: "γ study: how close to γ* the claim holds".into(),
            description: "The main mission learned at γ = 4 (the paper's), 2, 1.5, 1.2 and 1.05, \
                 each against its own learned adversary; the hover game's γ* is 1.000, below \
                 which no saddle point exists. The critic error is against the hover GARE at each \
                 run's own γ, so it says whether the online learner still converges as γ \
                 approaches γ*. The attack search then runs on each frozen controller (the γ \
                 attack table below): the empirical gain must stay ≤ γ for the claim of eq. (62) \
                 to hold at that γ."
                .into(),
            figures: f(figure_stems(Study::Gamma)),
        },
        StudyInfo {
            key: Study::Global,
            title: "Global study: a critic for the whole mission, without the reference governor"
                .into(),
            description: "Beyond the paper. The quadratic critic (`learned`) and the shipped \
                 pre-trained critic of the paper's quadratic game (`learned-deep`: quadratic \
                 terms plus a frozen tanh network, `saddle pretrain`'s default file, learned \
                 online with a prior on its weights), each with the error clip and without it \
                 (`-noclip`), and without it in saturated coordinates (`-sat-noclip`: \
                 `controller.critic_saturation`, the critic at `c tanh(e/c)` with 1 m across, \
                 5 m vertically, 1 m/s across and 3 m/s vertically), the pre-trained one there \
                 with the file's kinematic value term (`-sat-kv-noclip`: \
                 `controller.critic_kinematic_value`, a term of the position and attitude \
                 errors fitted to the returns of that critic's greedy pair, which it leaves \
                 unchanged); and the flown deep critic, the second shipped file's, of the game \
                 whose position cost saturates (`-huber`: `controller.position_cost`, \
                 pseudo-Huber widths 0.5, 0.5, 2.5 m, the paper's cost to second order), in \
                 the same coordinates with its unactuated value term (`-ua`: \
                 `controller.critic_unactuated_value`, a term of the position and attitude \
                 errors and the velocity error across the thrust axis, fitted to the returns \
                 in place of the kinematic one), without the clip. Against the learned \
                 adversary: the main mission from the origin (`global_main-*`), then 20 seeded \
                 random starts over the pre-training envelope (25 m, π of yaw, 36° of tilt, \
                 5 m/s, 3 rad/s about the circle, 40 m up; `global_starts-*`, 30 s each); and \
                 the attenuation test from e(0) = 0 with the files' weights frozen \
                 (`global_attenuation-*`). Each run's cost integral is of its own game. The \
                 dissipation inequality from t = 0 is `l2_gain_slack_from_start_min` in \
                 summary.json. The checks above say which targets hold."
                .into(),
            figures: f(figure_stems(Study::Global)),
        },
    ]
}

fn writable_dir(path: &Path) -> Result<(), PaperError> {
    let err = |source| PaperError::Output {
        path: path.to_owned(),
        source,
    };
    crate::output::ensure_writable_dir(path).map_err(err)
}

/// Runs every study with `backend` and writes `out/{logs,figures}/`, `out/summary.json`
/// and `out/report.md`. Diverged or failed runs are reported, not fatal.
pub fn run_paper(
    cfg: &PaperConfig,
    backend: &dyn Backend,
    out: &Path,
) -> Result<PaperOutcome, PaperError> {
    run_paper_with(cfg, backend, out, &Cancel::new())
}

/// [`run_paper`] that stops when `cancel` is set: no run starts after it, the runs in flight
/// finish (their logs are written), neither attack study starts, and the result is
/// [`PaperError::Interrupted`] with no figure, summary or report written.
pub fn run_paper_with(
    cfg: &PaperConfig,
    backend: &dyn Backend,
    out: &Path,
    cancel: &Cancel,
) -> Result<PaperOutcome, PaperError> {
    let start = Instant::now();
    let logs = out.join("logs");
    let figs_dir = out.join("figures");
    for d in [out, &logs, &figs_dir] {
        writable_dir(d)?;
    }
    let specs = studies(cfg)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(PaperError::Threads)?;
    let threads = pool.current_num_threads();
    // Each spec's flights and wall time, `None` for one not started after a cancellation.
    type Flights = Option<(Result<Vec<Flown>, FlyError>, f64)>;
    let fly_all = || -> Vec<Flights> {
        specs
            .par_iter()
            .map(|spec| {
                if cancel.is_cancelled() {
                    return None;
                }
                let t0 = Instant::now();
                let r = backend.fly(spec, &logs);
                Some((r, t0.elapsed().as_secs_f64()))
            })
            .collect()
    };
    // The attack study and the value check read the scenarios, not the flights, so they
    // share the pool with the flights instead of waiting for the slowest of them: the
    // same results (each is deterministic on any pool), in less wall time.
    type Attacks = Result<
        (
            Option<crate::report::AttackStudy>,
            Option<crate::report::AttackStudy>,
        ),
        PaperError,
    >;
    let attacks = || -> Attacks {
        let Some(budget) = cfg.attack_budget else {
            return Ok((None, None));
        };
        let of = |study| {
            if cancel.is_cancelled() {
                return Ok(None);
            }
            attack_study(&specs, budget, study)
        };
        Ok((of(Study::Baselines)?, of(Study::Gamma)?))
    };
    let (results, (attack, value)) = pool.install(|| {
        rayon::join(fly_all, || {
            rayon::join(attacks, || backend.value_check(&specs))
        })
    });
    let interrupted = |flown: usize| PaperError::Interrupted {
        flown,
        total: specs.len(),
    };
    if cancel.is_cancelled() {
        return Err(interrupted(results.iter().flatten().count()));
    }
    let results = results.into_iter().flatten();

    let mut summaries = Vec::new();
    let mut traces: Vec<(String, Study, Trace)> = Vec::new();
    for (spec, (result, wall)) in specs.iter().zip(results) {
        let chain = spec.chain();
        let facts = |run: &RunSpec| RunFacts {
            study: run.study,
            controller: run.controller.clone(),
            description: run.description.clone(),
            gamma: run.gamma(),
            ..Default::default()
        };
        match result {
            Ok(flown) => {
                let share = wall / flown.len().max(1) as f64;
                for (run, f) in chain.iter().zip(flown) {
                    // A continuation (the attenuation test) starts on the reference with
                    // frozen weights: eq. (62)'s initial-state term plays no part, so no slack.
                    let continues = run.continues();
                    let facts = RunFacts {
                        divergence: f.divergence.clone(),
                        crash: f.crash.clone(),
                        critic_rel_error_vs_gare: f.critic_rel_error.map(|c| c.1),
                        critic_rel_error_vs_gare_initial: f.critic_rel_error.map(|c| c.0),
                        critic_held_updates: f.critic_updates_skipped.map(|c| c.0),
                        critic_rejected_targets: f.critic_updates_skipped.map(|c| c.1),
                        critic_learned: f.critic_learned,
                        critic_hessian_rel_error_vs_gare: f.critic_hessian_rel_error,
                        value_at_start: if continues { None } else { f.value_at_start },
                        gare_value_at_start: if continues {
                            None
                        } else {
                            f.gare_value_at_start
                        },
                        policy_region: f.policy_region,
                        wall_time_s: share,
                        ..facts(run)
                    };
                    let mut summary = RunSummary::from_trace(&f.trace, facts, run.window());
                    if let Some(tilt) = f.max_tilt_deg {
                        summary.max_tilt_deg = summary.max_tilt_deg.max(tilt);
                    }
                    summaries.push(summary);
                    traces.push((f.trace.name.clone(), run.study, f.trace));
                }
            }
            Err(e) => {
                let reason = e.to_string();
                for run in &chain {
                    summaries.push(RunSummary::from_trace(
                        &Trace::new(run.name.clone(), run.label.clone()),
                        RunFacts {
                            error: Some(reason.clone()),
                            wall_time_s: wall / chain.len() as f64,
                            ..facts(run)
                        },
                        run.window(),
                    ));
                }
            }
        }
    }

    let find = |name: &str| traces.iter().find(|t| t.0 == name).map(|t| &t.2);
    let of_study = |study: Study| {
        traces
            .iter()
            .filter(|t| t.1 == study)
            .map(|t| &t.2)
            .collect::<Vec<_>>()
    };
    let figs = PaperFigures {
        main: find("main"),
        noise: of_study(Study::Noise),
        buffer: of_study(Study::Buffer),
        attenuation: of_study(Study::Attenuation),
        gamma: specs
            .iter()
            .find(|r| r.study == Study::Main)
            .map_or(f64::NAN, RunSpec::gamma),
        comparison: of_study(Study::Baselines),
        global: traces
            .iter()
            .filter(|t| t.1 == Study::Global && t.0.starts_with("global_main"))
            .map(|t| &t.2)
            .collect(),
    };
    let (attack, gamma_attack) = attack?;
    let mut figures = write_paper_figures(&figs_dir, &figs)?;
    for f in value.iter().flat_map(|v| &v.figures) {
        figures.push(crate::report::figures::value_check(&figs_dir, f)?);
    }
    if let Some(a) = &attack {
        figures.push(crate::report::figures::attack_gains(&figs_dir, a)?);
    }
    if let Some(a) = &gamma_attack {
        figures.push(crate::report::figures::gamma_gains(&figs_dir, a)?);
    }
    figures.extend(crate::report::figures::mismatch(
        &figs_dir,
        &mismatch_runs(&specs, &summaries),
    )?);
    let summary = Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        settings: backend.settings(&specs),
        total_wall_time_s: start.elapsed().as_secs_f64(),
        threads,
        runs: summaries,
        attack,
        gamma_attack,
        value_check: value.map(|v| v.rows),
    };
    summary.write(&out.join("summary.json"))?;
    write_report(
        &out.join("report.md"),
        &summary,
        &study_infos(&specs),
        &figures,
    )?;
    Ok(PaperOutcome {
        summary,
        figures,
        out: out.to_owned(),
    })
}

/// The model-mismatch study's runs as its figures draw them: the case is the sweep point's
/// parameters other than the controller and the adversary (the study's grid), the adversary
/// its `adversary.kind`.
fn mismatch_runs(specs: &[RunSpec], summaries: &[RunSummary]) -> Vec<MismatchRun> {
    specs
        .iter()
        .flat_map(RunSpec::chain)
        .filter(|r| r.study == Study::Mismatch)
        .filter_map(|r| {
            let s = summaries.iter().find(|s| s.name == r.name)?;
            let case: Vec<(String, toml::Value)> = r
                .params
                .iter()
                .filter(|(p, _)| p != "controller" && p != "adversary.kind")
                .cloned()
                .collect();
            Some(MismatchRun {
                case: if case.is_empty() {
                    String::new()
                } else {
                    crate::sweep::describe(&case)
                },
                adversary: match r.scenario.adversary.kind {
                    scenario::AdversaryChoice::None => "none",
                    scenario::AdversaryChoice::Learned => "learned",
                    scenario::AdversaryChoice::WorstCaseGare => "worst_case_gare",
                }
                .to_string(),
                controller: r.controller.clone(),
                rms_m: s.rms_position_error_m,
                max_tilt_deg: s.max_tilt_deg,
                completed: s.error.is_none() && !s.diverged && s.crash.is_none(),
            })
        })
        .collect()
}

/// An attack study: [`crate::attack::search`] on every run of `study` (the comparison, or the
/// γ study) with the same energy, window, channels and seed for all, each from its file as the
/// study flies it (a learned controller frozen at the end of its flight). `None` when the
/// study has no runs.
fn attack_study(
    specs: &[RunSpec],
    budget: usize,
    study: Study,
) -> Result<Option<crate::report::AttackStudy>, PaperError> {
    use crate::attack::{attacked_scenario, hover_bound, search, AttackConfig};
    let acfg = AttackConfig {
        budget,
        ..AttackConfig::default()
    };
    let mut rows = Vec::new();
    for spec in specs.iter().filter(|r| r.study == study) {
        let t0 = Instant::now();
        let s = &spec.scenario;
        let a = attacked_scenario(s, &acfg, &s.origin)?;
        let prepared = if s.controller.kind == scenario::ControllerKind::Learned {
            crate::scenario::fly::Prepared::with_chain(&a, std::slice::from_ref(s))
        } else {
            crate::scenario::fly::Prepared::new(&a)
        }
        .map_err(PaperError::AttackSetUp)?;
        let bound = hover_bound(s, &a, &prepared, &s.origin).ok();
        let linear = bound.as_ref().map(|b| b.0.clone());
        // The hover loops' peak (0.82 rad/s) for a loop without a bound.
        let out = search(&prepared, linear.as_ref(), 0.82, &acfg, &|_, _| {})
            .map_err(PaperError::AttackSearch)?;
        rows.push(crate::report::AttackRow {
            run: spec.name.clone(),
            controller: spec.controller.clone(),
            gamma: spec.gamma(),
            linear_bound: linear.as_ref().map(|h| h.gain),
            linear_peak_rad_s: linear.as_ref().map(|h| h.frequency),
            linear_bound_source: bound.as_ref().map(|b| b.1),
            sinusoid_start_gain: out.start.gain,
            sinusoid_best_gain: out.sinusoid_best.gain,
            pulse: out
                .pulse
                .as_ref()
                .map(|(p, _)| [(p.channel + 1) as f64, p.amplitude, p.duration]),
            pulse_gain: out.pulse.as_ref().map(|(_, e)| e.gain),
            gain: out.best.gain,
            diverged_at_s: out.best.diverged_at_s,
            max_tilt_deg: out.best.max_tilt_deg,
            flights: out.evaluations,
            wall_time_s: t0.elapsed().as_secs_f64(),
        });
    }
    if rows.is_empty() {
        return Ok(None);
    }
    Ok(Some(crate::report::AttackStudy {
        energy: acfg.energy,
        budget,
        seed: acfg.seed,
        window_s: acfg.window,
        tail_s: acfg.tail,
        rows,
    }))
}

pub mod flight;
pub use flight::ScenarioBackend;
