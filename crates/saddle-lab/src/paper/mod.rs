//! `saddle paper`: the experiments of the paper's Section VI (issue 5 items 3-6) as a list of
//! runs, flown in parallel, written as logs, figures, `summary.json` and `report.md`.
//!
//! The studies are plain data ([`RunSpec`]): the main mission (Figs 2-7), the noise study
//! (Figs 8-10: the main run and five measurement-noise levels, two low and three high), the
//! buffer study (Figs 11-13: no data, a small, the original and a large history stack), the
//! paper-literal configuration, the baselines on the same mission and adversary, and the
//! attenuation test (Fig. 14, eq. 62: after learning, weights frozen, start on the reference,
//! finite-energy exogenous adversary). Who flies a run is a [`Backend`]: the orchestration
//! here knows nothing of the loop or the controllers, so it is tested with synthetic backends
//! and serves any simulation that can fill a [`Trace`].

use crate::report::figures::Written;
use crate::report::summary::SUMMARY_SCHEMA_VERSION;
use crate::report::{
    write_paper_figures, write_report, PaperFigures, ReportError, RunFacts, RunSummary, Settings,
    StudyInfo, Summary, Trace,
};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Which controller flies a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// The learned zero-sum-game controller in its default (converging) configuration.
    Learned,
    /// The learned controller with the laws as printed and `U[0,1]` initial weights.
    LearnedPaperLiteral,
    /// Saturated LQR state feedback from the hover linearization.
    Lqr,
    /// Saturated H∞ state feedback (GARE at γ) from the hover linearization.
    Hinf,
    /// The SE(3) geometric controller of Lee, Leok and McClamroch (2010).
    Se3,
    /// Cascaded PID.
    Pid,
}

impl ControllerKind {
    /// Name in logs and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Learned => "learned",
            Self::LearnedPaperLiteral => "learned-paper-literal",
            Self::Lqr => "lqr",
            Self::Hinf => "hinf",
            Self::Se3 => "se3",
            Self::Pid => "pid",
        }
    }

    /// Whether the controller learns (has critic weights to compare with the GARE).
    pub fn is_learned(self) -> bool {
        matches!(self, Self::Learned | Self::LearnedPaperLiteral)
    }
}

/// The adversary acting on a mission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AdversarySpec {
    /// The controller's own worst-case model (eqs 45, 52), as in the paper's runs.
    Learned,
    /// `u_a = γ⁻² kᵀ P e` with the hover-linearization GARE `P`: the same for every
    /// controller, so baselines and the learned controller meet the same adversary.
    WorstCaseGare,
    /// A finite-energy exogenous signal on every channel, `a e^{−t/τ} sin(ω t + φ_i)`
    /// (the attenuation test).
    DecayingSinusoid {
        /// Amplitude per channel (wrench units: N, N m).
        amplitude: [f64; 4],
        /// Angular frequency, rad/s.
        omega: f64,
        /// Decay time constant, s.
        tau: f64,
    },
}

/// Standard deviations of additive white measurement noise per state group.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseLevel {
    /// Position, m.
    pub position: f64,
    /// Euler angles, rad.
    pub angle: f64,
    /// Inertial velocity, m/s.
    pub velocity: f64,
    /// Body rates, rad/s.
    pub rate: f64,
}

impl NoiseLevel {
    /// A level scaled from one number `s`: position and velocity `s`, angles and rates `s/5`
    /// (an IMU's attitude is far better than a GNSS position).
    pub fn scaled(s: f64) -> Self {
        Self {
            position: s,
            angle: s / 5.0,
            velocity: s,
            rate: s / 5.0,
        }
    }
}

/// Size of the learner's history stack (the paper's "buffer").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BufferSize {
    /// The learner's default size.
    Original,
    /// No recorded data (the learner runs on the current sample only).
    None,
    /// A quarter of the original.
    Small,
    /// Four times the original.
    Large,
}

/// One run of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Unique name (`logs/<name>.csv`).
    pub name: String,
    /// Study key.
    pub study: &'static str,
    /// Legend label.
    pub label: String,
    /// One-line description for the report.
    pub description: String,
    /// Controller.
    pub controller: ControllerKind,
    /// Adversary.
    pub adversary: AdversarySpec,
    /// Measurement noise, if any.
    pub noise: Option<NoiseLevel>,
    /// History stack size (learned controllers).
    pub buffer: BufferSize,
    /// Duration, s.
    pub duration: f64,
    /// After the mission, freeze the weights and fly the attenuation test from `e(0) = 0`.
    pub then_attenuation: bool,
    /// Seed of the run's random streams.
    pub seed: u64,
}

/// Settings of the whole command.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperConfig {
    /// Mission duration, s (60 s by default: six minutes of the circle would add nothing
    /// the last 30 s window does not show).
    pub duration: f64,
    /// Duration of the attenuation test, s.
    pub attenuation_duration: f64,
    /// Attenuation level γ.
    pub gamma: f64,
    /// Window of the RMS / max position error, s.
    pub window: f64,
    /// Seed of every run (exploration, noise streams).
    pub seed: u64,
    /// Threads (0: rayon's default, one per core).
    pub threads: usize,
    /// The five noise levels of Figs 8-10 (two low, three high).
    pub noise_levels: [f64; 5],
}

impl Default for PaperConfig {
    fn default() -> Self {
        Self {
            duration: 60.0,
            attenuation_duration: 30.0,
            gamma: 4.0,
            window: 30.0,
            seed: 2026,
            threads: 0,
            noise_levels: [0.002, 0.01, 0.05, 0.1, 0.2],
        }
    }
}

impl PaperConfig {
    /// A short version (a few seconds of simulated time per run) for tests.
    pub fn quick(seconds: f64) -> Self {
        Self {
            duration: seconds,
            attenuation_duration: seconds,
            window: seconds / 2.0,
            ..Self::default()
        }
    }

    /// The attenuation test's adversary: a decaying sinusoid on every channel, finite energy.
    pub fn attenuation_adversary(&self) -> AdversarySpec {
        AdversarySpec::DecayingSinusoid {
            amplitude: [0.5, 0.01, 0.01, 0.005],
            omega: 2.0,
            tau: 5.0,
        }
    }
}

/// The runs of every study, in report order.
pub fn studies(cfg: &PaperConfig) -> Vec<RunSpec> {
    let mut runs = Vec::new();
    let mut push = |name: &str,
                    study: &'static str,
                    label: &str,
                    description: &str,
                    controller,
                    adversary,
                    noise,
                    buffer,
                    then_attenuation| {
        // One seed for every run: the learned runs differ only in what the study changes
        // (the exploration signal is the same), and `buffer_original` repeats `main`.
        let seed = cfg.seed;
        runs.push(RunSpec {
            name: name.into(),
            study,
            label: label.into(),
            description: description.into(),
            controller,
            adversary,
            noise,
            buffer,
            duration: cfg.duration,
            then_attenuation,
            seed,
        });
    };
    use AdversarySpec as A;
    use ControllerKind as C;
    push("main", "main", "main", "learned controller, learned adversary, no noise (Figs 2-7); then the attenuation test (Fig. 14)", C::Learned, A::Learned, None, BufferSize::Original, true);
    for (i, &s) in cfg.noise_levels.iter().enumerate() {
        let kind = if i < 2 { "low" } else { "high" };
        let level = NoiseLevel::scaled(s);
        push(
            &format!("noise{}", i + 1),
            "noise",
            &format!("noise σ = {s} m"),
            &format!(
                "{kind} noise: σ = {} m, {} rad, {} m/s, {} rad/s on position, angles, velocity, rates",
                level.position, level.angle, level.velocity, level.rate
            ),
            C::Learned,
            A::Learned,
            Some(level),
            BufferSize::Original,
            false,
        );
    }
    for (name, buffer, d) in [
        ("buffer_none", BufferSize::None, "no recorded data"),
        (
            "buffer_small",
            BufferSize::Small,
            "a quarter of the original stack",
        ),
        (
            "buffer_original",
            BufferSize::Original,
            "the original stack (same as main)",
        ),
        (
            "buffer_large",
            BufferSize::Large,
            "four times the original stack",
        ),
    ] {
        push(
            name,
            "buffer",
            name.trim_start_matches("buffer_"),
            d,
            C::Learned,
            A::Learned,
            None,
            buffer,
            false,
        );
    }
    push("paper_literal", "paper_literal", "paper-literal", "laws (35)/(41)/(47) as printed, recorded replay, U[0,1] initial weights, α = 10, α_uo = α_ua = 2", C::LearnedPaperLiteral, A::Learned, None, BufferSize::Original, false);
    for c in [C::Learned, C::Lqr, C::Hinf, C::Se3, C::Pid] {
        push(
            &format!("cmp_{}", c.name()),
            "baselines",
            c.name(),
            "hover-GARE worst-case adversary γ⁻² kᵀ P e, norm-bounded by its value at the learned controller's error clip, the same for every controller",
            c,
            A::WorstCaseGare,
            None,
            BufferSize::Original,
            false,
        );
    }
    runs
}

/// What a [`Backend`] returns for one flown mission.
#[derive(Clone, Debug)]
pub struct Flown {
    /// The time series (name and label set by the backend from the spec).
    pub trace: Trace,
    /// Divergence diagnostic, `None` if completed.
    pub divergence: Option<String>,
    /// Critic error vs the hover GARE weights at the start and the end (learned runs).
    pub critic_rel_error: Option<(f64, f64)>,
    /// `V̂(e(0))` for the L2-gain slack.
    pub value_at_start: Option<f64>,
    /// The hover-GARE value `e(0)ᵀ P e(0)` of the true initial error.
    pub gare_value_at_start: Option<f64>,
    /// Largest tilt over every control period, degrees, if the backend tracks it (finer than
    /// the log rate the trace is sampled at).
    pub max_tilt_deg: Option<f64>,
    /// The error box where the controller's policy is the game's (the learned controller's
    /// error clip), for the L2-gain check of [`crate::report::dissipation`].
    pub policy_region: Option<[f64; 12]>,
}

/// Flies runs. Implementations write `logs/<name>.csv` themselves (at the log rate, with
/// their documented columns) into `log_dir`.
pub trait Backend: Sync {
    /// The settings every run shares (vehicle, bounds, rates), for the report.
    fn settings(&self, cfg: &PaperConfig) -> Settings;
    /// Flies `spec`; when `spec.then_attenuation`, returns the mission and then the
    /// attenuation test (named `attenuation`). An `Err` is a run that could not be set up.
    fn fly(&self, spec: &RunSpec, cfg: &PaperConfig, log_dir: &Path) -> Result<Vec<Flown>, String>;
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
    /// The thread pool could not be built.
    #[error("thread pool: {0}")]
    Threads(String),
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
pub fn study_infos(cfg: &PaperConfig) -> Vec<StudyInfo> {
    let f = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
    vec![
        StudyInfo {
            key: "main".into(),
            title: "Main mission (Figs 2-7)".into(),
            description: format!(
                "The paper's mission: circle of radius 5 m at 24 m, yaw π/8, start at the origin at \
                 rest, exploration during the first 10 s, the learned adversary acting throughout, \
                 γ = {}. `l2_gain_slack` must be ≥ 0; the plain attenuation ratio of this run is \
                 reported but proves nothing (large initial error, eq. 62).",
                cfg.gamma
            ),
            figures: f(&["fig02_trajectory_3d", "fig03_position_errors", "fig04_velocity_errors", "fig05_attitude", "fig06_operator", "fig07_adversary"]),
        },
        StudyInfo {
            key: "attenuation".into(),
            title: "Attenuation test (Fig. 14, eq. 62)".into(),
            description: format!(
                "After the main mission the weights are frozen; the vehicle starts on the reference \
                 (e(0) = 0) and a finite-energy decaying sinusoid acts on every channel for {} s. \
                 The ratio ∫(Q + R_s)/∫|u_a|² must stay below γ² = {}.",
                cfg.attenuation_duration,
                cfg.gamma * cfg.gamma
            ),
            figures: f(&["fig14_attenuation"]),
        },
        StudyInfo {
            key: "noise".into(),
            title: "Noise study (Figs 8-10)".into(),
            description: "The main run (solid) and five runs with white measurement noise on what \
                 the controller sees (faded): two low levels, three high."
                .into(),
            figures: f(&["fig08_noise_position_errors", "fig09_noise_operator", "fig10_noise_adversary"]),
        },
        StudyInfo {
            key: "buffer".into(),
            title: "Buffer study (Figs 11-13)".into(),
            description: "The history stack (the paper's experience-replay buffer) with no data, a \
                 small, the original and a large capacity."
                .into(),
            figures: f(&["fig11_buffer_position_errors", "fig12_buffer_operator", "fig13_buffer_adversary"]),
        },
        StudyInfo {
            key: "paper_literal".into(),
            title: "Paper-literal configuration".into(),
            description: "The laws exactly as printed, beside the default; reported whatever it does."
                .into(),
            figures: Vec::new(),
        },
        StudyInfo {
            key: "baselines".into(),
            title: "Baselines on the same mission and adversary".into(),
            description: "Every controller meets the same hover-GARE worst-case adversary with the \
                 same tilt limit."
                .into(),
            figures: f(&["cmp01_baselines_trajectory", "cmp02_baselines_error_tilt", "cmp03_baselines_operator"]),
        },
    ]
}

fn writable_dir(path: &Path) -> Result<(), PaperError> {
    let err = |source| PaperError::Output {
        path: path.to_owned(),
        source,
    };
    std::fs::create_dir_all(path).map_err(err)?;
    let probe = path.join(".saddle-write-probe");
    std::fs::write(&probe, b"").map_err(err)?;
    std::fs::remove_file(&probe).map_err(err)
}

/// Runs every study with `backend` and writes `out/{logs,figures}/`, `out/summary.json`
/// and `out/report.md`. Diverged or failed runs are reported, not fatal.
pub fn run_paper(
    cfg: &PaperConfig,
    backend: &dyn Backend,
    out: &Path,
) -> Result<PaperOutcome, PaperError> {
    let start = Instant::now();
    let logs = out.join("logs");
    let figs_dir = out.join("figures");
    for d in [out, &logs, &figs_dir] {
        writable_dir(d)?;
    }
    let specs = studies(cfg);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| PaperError::Threads(e.to_string()))?;
    let threads = pool.current_num_threads();
    let results: Vec<(Result<Vec<Flown>, String>, f64)> = pool.install(|| {
        specs
            .par_iter()
            .map(|spec| {
                let t0 = Instant::now();
                let r = backend.fly(spec, cfg, &logs);
                (r, t0.elapsed().as_secs_f64())
            })
            .collect()
    });

    let mut summaries = Vec::new();
    let mut traces: Vec<(String, &'static str, Trace)> = Vec::new();
    for (spec, (result, wall)) in specs.iter().zip(results) {
        match result {
            Ok(flown) => {
                let share = wall / flown.len().max(1) as f64;
                for (i, f) in flown.into_iter().enumerate() {
                    let attenuation = spec.then_attenuation && i == 1;
                    let study = if attenuation {
                        "attenuation"
                    } else {
                        spec.study
                    };
                    let description = if attenuation {
                        "frozen weights after the main mission, e(0) = 0, decaying sinusoid on every channel".to_string()
                    } else {
                        spec.description.clone()
                    };
                    let facts = RunFacts {
                        study: study.into(),
                        controller: spec.controller.name().into(),
                        description,
                        divergence: f.divergence.clone(),
                        error: None,
                        gamma: cfg.gamma,
                        critic_rel_error_vs_gare: f.critic_rel_error.map(|c| c.1),
                        critic_rel_error_vs_gare_initial: f.critic_rel_error.map(|c| c.0),
                        value_at_start: if attenuation { None } else { f.value_at_start },
                        gare_value_at_start: if attenuation {
                            None
                        } else {
                            f.gare_value_at_start
                        },
                        policy_region: f.policy_region,
                        wall_time_s: share,
                    };
                    let mut summary = RunSummary::from_trace(&f.trace, facts, cfg.window);
                    if let Some(tilt) = f.max_tilt_deg {
                        summary.max_tilt_deg = summary.max_tilt_deg.max(tilt);
                    }
                    summaries.push(summary);
                    traces.push((f.trace.name.clone(), study, f.trace));
                }
            }
            Err(reason) => {
                let s = RunSummary::from_trace(
                    &Trace::new(spec.name.clone(), spec.label.clone()),
                    RunFacts {
                        study: spec.study.into(),
                        controller: spec.controller.name().into(),
                        description: spec.description.clone(),
                        error: Some(reason),
                        gamma: cfg.gamma,
                        wall_time_s: wall,
                        ..Default::default()
                    },
                    cfg.window,
                );
                summaries.push(s);
            }
        }
    }

    let find = |name: &str| traces.iter().find(|t| t.0 == name).map(|t| &t.2);
    let of_study = |study: &str| {
        traces
            .iter()
            .filter(|t| t.1 == study)
            .map(|t| &t.2)
            .collect::<Vec<_>>()
    };
    let figs = PaperFigures {
        main: find("main"),
        noise: of_study("noise"),
        buffer: of_study("buffer"),
        attenuation: of_study("attenuation"),
        gamma: cfg.gamma,
        comparison: of_study("baselines"),
    };
    let figures = write_paper_figures(&figs_dir, &figs)?;
    let summary = Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        settings: backend.settings(cfg),
        total_wall_time_s: start.elapsed().as_secs_f64(),
        threads,
        runs: summaries,
    };
    summary.write(&out.join("summary.json"))?;
    write_report(
        &out.join("report.md"),
        &summary,
        &study_infos(cfg),
        &figures,
    )?;
    Ok(PaperOutcome {
        summary,
        figures,
        out: out.to_owned(),
    })
}

pub mod flight;
pub use flight::SimBackend;
