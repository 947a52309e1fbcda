//! What a file asks of the machine, known before any of it is allocated or flown.
//!
//! Every count of a problem or scenario file is bounded on its own (stack points, samples,
//! control periods, runs), but a product of reasonable counts can still be out of reach: a
//! 200-state problem with the online learner sizes a stack of `3L = 60 300` regressors of
//! `L = 20 100` weights (39 GB), and a million-run sweep of day-long flights takes years.
//! Such a request is refused at load time, naming the key that drives it, instead of
//! aborting when the buffers are allocated or running until it is killed.
//!
//! **Memory** is the peak heap the request sizes: the online learner's buffers counted by
//! [`saddle_core::learner::footprint`] (held within 1.5x of the measured peak by a test),
//! the in-memory flight log ([`Log::peak_bytes`]), and the dense
//! workspaces of the Riccati and policy-iteration solvers (counted generously, not measured
//! by a test), for every run that flies at once.
//!
//! **Time** is wall time on the threads asked for, from operation counts at the rates
//! measured on this project's 2-core machine (README, Performance), rounded up:
//! [`FLOP_RATE`] for the solvers' arithmetic; per control period of a flight
//! [`PERIOD_SECONDS`] (reference, controller, adversary, logging) and
//! [`PLANT_STEP_SECONDS`] per plant step, plus the learned controller's
//! [`LEARNED_PERIOD_SECONDS`], its least-squares targets at [`TARGET_POINT_SECONDS`] per
//! stack point and its stack offers at [`OFFER_SECONDS`] (scaled to the stack's size); a value
//! check's rollouts at [`ROLLOUT_SECONDS`] each. It is an
//! order of magnitude, not a prediction: it exists to refuse what is out of reach by
//! factors of ten or more, and the default limits leave room for that.
//!
//! Both limits ([`Limits`]) are overridable (`--max-memory`, `--max-time`).

use saddle_core::learner::{footprint, CriticLaw, LearnerConfig, Replay, Sizes};

use crate::policy_iteration as pi;
use crate::problem::{OnlineIntegrator, Problem, ProblemKind};
use crate::scenario::learner::preset_settings;
use crate::scenario::{ControllerKind, Scenario};
use crate::sim::Log;
use crate::solve::{learner_config, online_integrator, Method, SolveError};

/// Default memory limit: 8 GiB, a third of this project's 24 GiB machines, so that two
/// commands at their limits and the system still fit.
pub const DEFAULT_MAX_MEMORY: u64 = 8 << 30;

/// Default time limit: 24 hours of wall time.
pub const DEFAULT_MAX_TIME: f64 = 24.0 * 3600.0;

/// Dense arithmetic rate assumed for the solvers, flop/s (one core of the 2-core machine
/// sustains 1-3 Gflop/s on these kernels).
pub const FLOP_RATE: f64 = 1e9;

/// Wall time of one control period of a flight without a learner and its plant steps, s:
/// reference, controller, adversary and the CSV log (3.3 µs measured for the LQR baseline
/// on the paper's mission with its two plant steps, README Performance).
pub const PERIOD_SECONDS: f64 = 4e-6;

/// Wall time of one RK4 step of the plant, s (0.022 s for 60 000 steps measured: 0.37 µs).
pub const PLANT_STEP_SECONDS: f64 = 5e-7;

/// Extra wall time of one control period of the learned controller, s (its steady call,
/// 1.5 µs measured, and the stack offers between targets).
pub const LEARNED_PERIOD_SECONDS: f64 = 3e-6;

/// Wall time of one offer into a full stack of 234 points of 78 weights (the exact
/// replacement scan), s: 25-29 µs measured (README Performance, kernels).
pub const OFFER_SECONDS: f64 = 3e-5;

/// Wall time per stack point of one least-squares target of the learned controller, s
/// (0.174 s for 600 targets over 234 points measured: 1.24 µs).
pub const TARGET_POINT_SECONDS: f64 = 1.5e-6;

/// Wall time of one rollout of a value check on one thread, s (`pretrain::measure`): the
/// flown deep critic's 16 000 rollouts, its own pair's and the GARE quadratic's, from 8000
/// points of the whole envelope took 413 s on 2 threads, 52 ms each.
pub const ROLLOUT_SECONDS: f64 = 0.06;

/// Heap per point and critic of a value check, bytes: the point (96), its two rollouts (32),
/// the sorted errors (16) and the two lines of `--csv` text (about 750), rounded up.
const VALUE_CHECK_POINT_BYTES: u64 = 1024;

/// The limits a request is checked against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest estimated peak heap, bytes.
    pub memory: u64,
    /// Largest estimated wall time, s.
    pub time: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            memory: DEFAULT_MAX_MEMORY,
            time: DEFAULT_MAX_TIME,
        }
    }
}

/// One estimated need: how much, the key of the file that drives it, and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Need<T> {
    /// The amount (bytes, or seconds).
    pub amount: T,
    /// Dotted path of the key that drives it (`online.stack.capacity`, `sweep.seeds`).
    pub field: String,
    /// What it is, in words (`a stack of 60300 regressors of 20100 weights`).
    pub detail: String,
}

/// What a request needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Peak heap, bytes, of every run that is in flight at once.
    pub memory: Need<u64>,
    /// Wall time on the threads asked for, s.
    pub time: Need<f64>,
}

/// A request above a limit (an input error: the file asks for more than the machine has).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ResourceError {
    /// Estimated memory above the limit.
    #[error(
        "field `{field}`: needs an estimated memory of {} ({detail}), above the limit of {}; \
         ask for less, or raise the limit with --max-memory",
        Bytes(*need),
        Bytes(*limit)
    )]
    Memory {
        /// The key that drives it.
        field: String,
        /// Estimated bytes.
        need: u64,
        /// The limit, bytes.
        limit: u64,
        /// What it is.
        detail: String,
    },
    /// Estimated wall time above the limit.
    #[error(
        "field `{field}`: needs an estimated wall time of {} ({detail}), above the limit of {}; \
         ask for less, or raise the limit with --max-time",
        Duration(*need),
        Duration(*limit)
    )]
    Time {
        /// The key that drives it.
        field: String,
        /// Estimated seconds.
        need: f64,
        /// The limit, s.
        limit: f64,
        /// What it is.
        detail: String,
    },
}

impl Estimate {
    /// `Ok` when both needs are within `limits`; memory is checked first.
    pub fn check(&self, limits: &Limits) -> Result<(), ResourceError> {
        if self.memory.amount > limits.memory {
            return Err(ResourceError::Memory {
                field: self.memory.field.clone(),
                need: self.memory.amount,
                limit: limits.memory,
                detail: self.memory.detail.clone(),
            });
        }
        // NaN (never produced by the estimates) would pass; infinity does not.
        if self.time.amount > limits.time {
            return Err(ResourceError::Time {
                field: self.time.field.clone(),
                need: self.time.amount,
                limit: limits.time,
                detail: self.time.detail.clone(),
            });
        }
        Ok(())
    }
}

/// Bytes in binary units, three significant digits (`39.2 GiB`).
#[derive(Clone, Copy, Debug)]
pub struct Bytes(pub u64);

impl core::fmt::Display for Bytes {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
        let mut v = self.0 as f64;
        let mut u = 0;
        while v >= 1024.0 && u + 1 < units.len() {
            v /= 1024.0;
            u += 1;
        }
        if u == 0 {
            write!(f, "{} B", self.0)
        } else {
            write!(f, "{v:.3} {}", units[u])
        }
    }
}

/// Seconds as the largest fitting unit (`3.2 h`, `41 d`, `2.1e6 years`).
#[derive(Clone, Copy, Debug)]
pub struct Duration(pub f64);

impl core::fmt::Display for Duration {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = self.0;
        let year = 365.25 * 86400.0;
        if !s.is_finite() {
            write!(f, "unbounded")
        } else if s < 120.0 {
            write!(f, "{s:.3} s")
        } else if s < 7200.0 {
            write!(f, "{:.3} min", s / 60.0)
        } else if s < 2.0 * 86400.0 {
            write!(f, "{:.3} h", s / 3600.0)
        } else if s < year {
            write!(f, "{:.3} days", s / 86400.0)
        } else {
            write!(f, "{:.3e} years", s / year)
        }
    }
}

/// A size or a duration on the command line that cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{given}`: {expected}")]
pub struct LimitParseError {
    /// The text given.
    pub given: String,
    /// What was expected.
    pub expected: &'static str,
}

/// Splits `"16GiB"` / `"2.5 h"` into a finite positive number and its unit.
fn number_and_unit(s: &str) -> Option<(f64, &str)> {
    let t = s.trim();
    let end = t
        .find(|c: char| {
            !(c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-')
        })
        .unwrap_or(t.len());
    let v: f64 = t[..end].parse().ok()?;
    (v.is_finite() && v > 0.0).then_some((v, t[end..].trim()))
}

/// Reads a memory size: a positive number with a unit `B`, `KB`, `MB`, `GB`, `TB` (powers
/// of 1000) or `KiB`, `MiB`, `GiB`, `TiB` (powers of 1024); no unit means bytes.
pub fn parse_bytes(s: &str) -> Result<u64, LimitParseError> {
    let err = || LimitParseError {
        given: s.to_string(),
        expected: "expected a positive size such as 16GiB, 500MB or 1e9 (bytes)",
    };
    let (v, unit) = number_and_unit(s).ok_or_else(err)?;
    let scale = match unit.to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "kb" | "k" => 1e3,
        "mb" | "m" => 1e6,
        "gb" | "g" => 1e9,
        "tb" | "t" => 1e12,
        "kib" => 1024.0,
        "mib" => 1024.0 * 1024.0,
        "gib" => 1024.0 * 1024.0 * 1024.0,
        "tib" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        _ => return Err(err()),
    };
    let bytes = v * scale;
    if bytes >= 1.0 && bytes < u64::MAX as f64 {
        Ok(bytes as u64)
    } else {
        Err(err())
    }
}

/// Reads a duration: a positive number with a unit `s`, `min`, `h` or `d`; no unit means
/// seconds; `inf` switches the limit off.
pub fn parse_duration(s: &str) -> Result<f64, LimitParseError> {
    if s.trim().eq_ignore_ascii_case("inf") {
        return Ok(f64::INFINITY);
    }
    let err = || LimitParseError {
        given: s.to_string(),
        expected: "expected a positive duration such as 90s, 30min, 48h, 7d or inf",
    };
    let (v, unit) = number_and_unit(s).ok_or_else(err)?;
    let scale = match unit {
        "" | "s" => 1.0,
        "min" | "m" => 60.0,
        "h" => 3600.0,
        "d" => 86400.0,
        _ => return Err(err()),
    };
    Ok(v * scale)
}

/// `a * b` as bytes of reals, saturating.
fn real_bytes(a: usize, b: usize) -> u64 {
    (a as u64)
        .saturating_mul(b as u64)
        .saturating_mul(core::mem::size_of::<f64>() as u64)
}

/// What `saddle solve` of `problem` with `method` needs, on one thread. An input error of
/// the method's settings (a key it ignores) is returned as such.
pub fn solve(problem: &Problem, method: Method) -> Result<Estimate, SolveError> {
    let (n, m, p) = (problem.n(), problem.m(), problem.p());
    let basis = problem.basis();
    let l = basis.len();
    let states = match &problem.kind {
        ProblemKind::Linear(_) => "problem.A",
        ProblemKind::Nonlinear(_) => "problem.f",
    };
    // The problem's own matrices and the dense workspaces of the Riccati, γ* and Kleinman
    // solvers, counted at 48 matrices of 2n x 2n (a 100-state game's Riccati solve measured
    // 7.5 MB of resident memory above the process's own, against 15 MB counted).
    let dense = real_bytes(48 * 4 * n, n);
    // One real Schur decomposition of the 2n x 2n Hamiltonian, 25 (2n)³ flops (a 200-state
    // CARE measured 1.6 s, the count at FLOP_RATE 1.6 s), and γ*'s bisection about 40 more
    // when there is an adversary.
    let schur = 25.0 * (2.0 * n as f64).powi(3);
    let solves = if p > 0 { 41.0 } else { 1.0 };
    Ok(match method {
        Method::Riccati => Estimate {
            memory: Need {
                amount: dense,
                field: states.into(),
                detail: format!("dense Riccati workspaces of {n} states"),
            },
            time: Need {
                amount: solves * schur / FLOP_RATE,
                field: states.into(),
                detail: format!("Schur decompositions of the {0} x {0} Hamiltonian", 2 * n),
            },
        },
        Method::Pi => {
            let iterations = problem.pi.max_iterations.unwrap_or(50) as f64;
            match &problem.kind {
                ProblemKind::Linear(_) => Estimate {
                    memory: Need {
                        amount: dense,
                        field: states.into(),
                        detail: format!("dense policy-iteration workspaces of {n} states"),
                    },
                    time: Need {
                        amount: (solves + iterations) * schur / FLOP_RATE,
                        field: states.into(),
                        detail: format!("{iterations} Lyapunov solves of {n} states"),
                    },
                },
                ProblemKind::Nonlinear(_) => {
                    let samples = problem.pi.samples.unwrap_or((20 * l).max(200));
                    let per = 2 * n + n * (m + p) + 2 + 2 * l;
                    // Each evaluated pair's horizon test (policy_iteration::PolicyCheck):
                    // 32 trajectories, each stage two basis-gradient products and the model,
                    // counted at 4ln + 2n(m + p) + 20n flops, with as many stage evaluations
                    // as RK4 at 10 ms would take (2000 steps of 4): an adaptive step takes
                    // far fewer on the shipped games, so this bounds the time from above.
                    let check = pi::StabilityCheck::default();
                    let steps = match check.integrator {
                        pi::HorizonIntegrator::Rk4 { step } => (check.horizon / step).ceil(),
                        pi::HorizonIntegrator::Dopri5 { .. } => (check.horizon / 0.01).ceil(),
                    };
                    let stage = (4 * l * n + 2 * n * (m + p) + 20 * n) as f64;
                    let horizon = check.max_trajectories as f64 * steps * 4.0 * stage;
                    Estimate {
                        memory: Need {
                            amount: real_bytes(samples, per).saturating_add(real_bytes(4 * l, l)),
                            field: "pi.samples".into(),
                            detail: format!("{samples} samples of {l} basis terms"),
                        },
                        time: Need {
                            amount: iterations
                                * (samples as f64 * (2.0 * (l * (n + l)) as f64) + horizon)
                                / FLOP_RATE,
                            field: "pi.samples".into(),
                            detail: format!(
                                "{iterations} least-squares evaluations over {samples} samples, \
                                 each pair's closed loop simulated from {} of them",
                                check.max_trajectories
                            ),
                        },
                    }
                }
            }
        }
        Method::Online | Method::OnlinePaper => {
            let cfg = learner_config(problem, method, 0)?;
            let sizes = Sizes {
                n,
                m,
                p,
                l,
                basis_scratch: basis.kept_scratch_len(),
                basis_keeps_pass: basis.scratch_keeps_pass(),
                autonomous: problem.system().autonomous(),
                quadratic_cost: problem.bounds().is_none(),
                quadratic_basis: saddle_core::learner::is_quadratic_form(&*basis),
            };
            let print = footprint(sizes, &cfg);
            let cap = cfg.stack.capacity.unwrap_or((3 * l).max(60));
            let field = if cfg.stack.capacity.is_some() {
                "online.stack.capacity"
            } else {
                states
            };
            let memory = Need {
                amount: (print.total() as u64).saturating_add(dense),
                field: field.into(),
                detail: format!(
                    "a stack of {cap} regressors of {l} weights and {l} x {l} Gram matrices"
                ),
            };
            let duration = cfg.run.duration;
            let evaluations = match online_integrator(problem, method) {
                OnlineIntegrator::Rk4 => 4.0 * duration / cfg.run.step,
                // The step control takes at least one step of six stages per stack period.
                OnlineIntegrator::Dopri5 => 6.0 * duration / cfg.stack.period,
            };
            let per_point = match cfg.replay {
                Replay::Reevaluated => 2 * l * n + 2 * n * (1 + m + p),
                Replay::Recorded => 2 * l,
            };
            // A least-squares target re-evaluates the stack's rows and solves by conjugate
            // gradients (at most PCG_MAX_STEPS); about one in ten forms and factors the Gram
            // afresh (36 of 601 measured on the paper's mission).
            let targets = duration / cfg.stack.period;
            let pcg = saddle_core::learner::least_squares::PCG_MAX_STEPS;
            let flops = evaluations * (cap * per_point + 2 * l * n) as f64
                + targets * (2 * cap * l * (2 + pcg)) as f64
                + targets / 10.0 * (2 * cap * l * l + l * l * l / 3) as f64;
            Estimate {
                memory,
                time: Need {
                    amount: flops / FLOP_RATE,
                    field: "online.run.duration".into(),
                    detail: format!(
                        "{evaluations:.3e} evaluations of the augmented state over {duration:.3e} s, \
                         each re-evaluating {cap} stack points"
                    ),
                },
            }
        }
        Method::OnlineSync => {
            // The method's own settings (the problem file has no keys for them): a horizon
            // of `duration`, checked every `step`, with at most DOPRI5_MAX_STEPS steps of
            // seven stages per check (more is a `Stalled` divergence), or one RK4 step of
            // four stages per `step`. The bound, not the typical count (hundreds of steps
            // per simulated second on the shipped problems).
            use saddle_core::synchronous::{SyncIntegrator, SyncSettings, DOPRI5_MAX_STEPS};
            let cfg = SyncSettings::default();
            let checks = (cfg.duration / cfg.step).ceil();
            let (evaluations, what) = match cfg.integrator {
                SyncIntegrator::Rk4 => (4.0 * checks, "RK4 steps"),
                SyncIntegrator::Dopri5 { .. } => (
                    7.0 * checks * DOPRI5_MAX_STEPS as f64,
                    "checks of at most 10 000 Dopri5 steps",
                ),
            };
            Estimate {
                memory: Need {
                    amount: real_bytes(8 * l, l + n).saturating_add(dense),
                    field: states.into(),
                    detail: format!("the synchronous learner's buffers of {l} weights"),
                },
                time: Need {
                    amount: evaluations * (8 * l * (n + m + p)) as f64 / FLOP_RATE,
                    field: "method".into(),
                    detail: format!("{checks:.3e} {what} over its {} s horizon", cfg.duration),
                },
            }
        }
    })
}

/// The learner configuration of `s`'s learned controller (its preset with the file's
/// `[controller.learner]` keys), `None` for another controller.
fn learned_config(s: &Scenario) -> Option<LearnerConfig> {
    if s.controller.kind != ControllerKind::Learned {
        return None;
    }
    let base = preset_settings(s.controller.preset, None).learner;
    // The keys were checked when the file was read; a failure here leaves the preset's.
    Some(match &s.controller.learner {
        Some(o) => o.apply(&base).unwrap_or(base),
        None => base,
    })
}

/// What one flight of `s` needs: its in-memory log ([`Log::peak_bytes`]), its learner
/// (the quadratic critic of the 12 error states and the integral states, sized by the core),
/// and its control periods and least-squares targets.
pub fn flight(s: &Scenario) -> Estimate {
    let periods = s.sim.periods().max(1) as f64;
    let substeps = s.sim.substeps() as f64;
    let rows = s.sim.periods() / s.sim.log_decimation() + 2;
    let log = Log::peak_bytes(rows);
    let mut seconds = periods * (PERIOD_SECONDS + substeps * PLANT_STEP_SECONDS);
    let (mut learner, mut cap) = (0u64, 0usize);
    if let Some(cfg) = learned_config(s) {
        let n = 12
            + s.controller
                .integral
                .as_ref()
                .map_or(0, |i| i.action().states());
        let l = n * (n + 1) / 2;
        let sizes = Sizes {
            n,
            m: 4,
            p: 6,
            l,
            basis_scratch: 0,
            basis_keeps_pass: false,
            autonomous: true,
            quadratic_cost: false,
            // The hover game's quadratic critic (a critic file's network is not counted).
            quadratic_basis: true,
        };
        learner = footprint(sizes, &cfg).total() as u64;
        cap = cfg.stack.capacity.unwrap_or((3 * l).max(60));
        // The controller schedules at most one offer and one target per control period.
        let dt = s.sim.control_period;
        let target_period = match cfg.critic {
            CriticLaw::LeastSquares { period } => period,
            _ => cfg.stack.period,
        }
        .max(dt);
        let offer_period = cfg.stack.period.max(dt);
        // An offer into a full stack scans it: its cost grows as the points times L².
        let scan = cap as f64 * (l * l) as f64 / (234.0 * 78.0 * 78.0);
        seconds += periods * LEARNED_PERIOD_SECONDS
            + s.sim.duration / target_period * cap as f64 * TARGET_POINT_SECONDS
            + s.sim.duration / offer_period * scan * OFFER_SECONDS;
    }
    Estimate {
        memory: Need {
            amount: log.saturating_add(learner),
            field: if learner > log {
                "controller.learner.stack.capacity".into()
            } else {
                "sim.duration".into()
            },
            detail: if learner > 0 {
                format!(
                    "a log of {rows} samples at {} Hz and a learner stack of {cap} points",
                    s.sim.log.rate_hz
                )
            } else {
                format!("a log of {rows} samples at {} Hz", s.sim.log.rate_hz)
            },
        },
        time: Need {
            amount: seconds,
            field: "sim.duration".into(),
            detail: format!(
                "{periods:.3e} control periods of {} s, {substeps} plant steps each",
                s.sim.control_period
            ),
        },
    }
}

/// What a value check of `critics` of a file's critics at `points` held-out points needs
/// on `threads` threads: at most two rollouts a point and critic (the file's critic's and
/// the GARE quadratic's), and the points, rollouts and CSV text of each. `field` names the flag or
/// key that sets the points.
pub fn value_check(points: usize, critics: usize, threads: usize, field: &str) -> Estimate {
    let rollouts = 2.0 * points as f64 * critics as f64;
    Estimate {
        memory: Need {
            amount: (points as u64)
                .saturating_mul(critics as u64)
                .saturating_mul(VALUE_CHECK_POINT_BYTES),
            field: field.into(),
            detail: format!("{points} points for {critics} critics"),
        },
        time: Need {
            amount: rollouts * ROLLOUT_SECONDS / threads.max(1) as f64,
            field: field.into(),
            detail: format!("{rollouts:.3e} rollouts on {} threads", threads.max(1)),
        },
    }
}

/// What flying `runs` on `threads` worker threads needs: the memory of the `threads`
/// largest runs at once, and the total time shared by the threads. `field` names the key
/// that makes the runs many (`sweep.seeds`), for the time.
pub fn flights(runs: &[&Scenario], threads: usize, field: &str) -> Estimate {
    let threads = threads.max(1).min(runs.len().max(1));
    let mut each: Vec<Estimate> = runs.iter().map(|s| flight(s)).collect();
    each.sort_by_key(|e| std::cmp::Reverse(e.memory.amount));
    let memory = each
        .iter()
        .take(threads)
        .fold(0u64, |acc, e| acc.saturating_add(e.memory.amount));
    let total: f64 = each.iter().map(|e| e.time.amount).sum();
    let Some(largest) = each.first() else {
        return Estimate {
            memory: Need {
                amount: 0,
                field: field.into(),
                detail: "no runs".into(),
            },
            time: Need {
                amount: 0.0,
                field: field.into(),
                detail: "no runs".into(),
            },
        };
    };
    let one = runs.len() == 1;
    Estimate {
        memory: Need {
            amount: memory,
            field: largest.memory.field.clone(),
            detail: if one {
                largest.memory.detail.clone()
            } else {
                format!(
                    "{threads} runs at once, the largest {}",
                    largest.memory.detail
                )
            },
        },
        time: Need {
            amount: total / threads as f64,
            field: if one {
                largest.time.field.clone()
            } else {
                field.into()
            },
            detail: if one {
                largest.time.detail.clone()
            } else {
                format!(
                    "{} runs on {threads} threads; --shard splits them across processes",
                    runs.len()
                )
            },
        },
    }
}
