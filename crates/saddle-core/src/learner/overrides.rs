//! A partial [`LearnerConfig`] as a settings file writes it, laid over a base configuration.
//!
//! Every file that tunes the learner reads this one type, so every file spells a setting the
//! same way: the field names of [`LearnerConfig`], with its parts as nested tables
//! (`alpha`, `run.duration`, `stack.capacity`, `stack.off_trajectory.half_width`,
//! `exploration.until`, `init.warm_start.w0`, ...). A key that is absent keeps the base's
//! value, so the defaults stay in one place ([`LearnerConfig::default`],
//! [`LearnerConfig::paper`] or a caller's preset).

use alloc::borrow::Cow;
use alloc::vec::Vec;

use super::config::{
    ActorKind, CriticLaw, InitialWeights, LearnerConfig, OffTrajectory, Replay, Robustify,
};
use crate::check::FieldError;
use crate::math::Real;

/// Settings laid over a [`LearnerConfig`]: every key optional (see the module docs).
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct LearnerOverrides {
    /// [`LearnerConfig::critic`], replaced whole.
    pub critic: Option<CriticLaw>,
    /// [`LearnerConfig::replay`].
    pub replay: Option<Replay>,
    /// [`LearnerConfig::actor`].
    pub actor: Option<ActorKind>,
    /// [`LearnerConfig::alpha`].
    pub alpha: Option<Real>,
    /// [`LearnerConfig::alpha_uo`].
    pub alpha_uo: Option<Real>,
    /// [`LearnerConfig::alpha_ua`].
    pub alpha_ua: Option<Real>,
    /// [`LearnerConfig::robustify`], replaced whole (all three gains).
    pub robustify: Option<Robustify>,
    /// [`LearnerConfig::exploration`], key by key.
    pub exploration: ExplorationOverrides,
    /// [`LearnerConfig::init`].
    pub init: Option<InitOverride>,
    /// [`LearnerConfig::stack`], key by key.
    pub stack: StackOverrides,
    /// [`LearnerConfig::criteria`], key by key.
    pub criteria: CriteriaOverrides,
    /// [`LearnerConfig::run`], key by key.
    pub run: RunOverrides,
    /// [`LearnerConfig::seed`].
    pub seed: Option<u64>,
    /// [`LearnerConfig::reject_negative_targets`].
    pub reject_negative_targets: Option<bool>,
    /// [`LearnerConfig::prior_weight`].
    pub prior_weight: Option<Real>,
}

/// `exploration`: the keys of [`super::Exploration`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[allow(missing_docs)]
pub struct ExplorationOverrides {
    pub amplitude: Option<Real>,
    pub terms: Option<usize>,
    pub freq_min: Option<Real>,
    pub freq_max: Option<Real>,
    pub until: Option<Real>,
}

/// `init`: [`InitialWeights`], where a warm start may keep the base's `w0` or perturbation.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
pub enum InitOverride {
    /// [`InitialWeights::Uniform01`].
    Uniform01,
    /// [`InitialWeights::WarmStart`]; an absent key keeps the base's (which must then be a
    /// warm start too).
    WarmStart {
        /// Critic weights.
        #[cfg_attr(feature = "serde", serde(default))]
        w0: Option<Vec<Real>>,
        /// Relative perturbation.
        #[cfg_attr(feature = "serde", serde(default))]
        perturbation: Option<Real>,
    },
}

/// `stack`: the keys of [`super::StackConfig`].
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[allow(missing_docs)]
pub struct StackOverrides {
    pub capacity: Option<usize>,
    pub period: Option<Real>,
    pub rank_tol: Option<Real>,
    /// Key by key over the base's samples; the base must have some unless `half_width` is
    /// given.
    pub off_trajectory: Option<OffTrajectoryOverrides>,
    pub fill_after_full_rank: Option<bool>,
    pub replace_when_full: Option<bool>,
}

/// `stack.off_trajectory`: the keys of [`OffTrajectory`].
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[allow(missing_docs)]
pub struct OffTrajectoryOverrides {
    pub count: Option<usize>,
    pub half_width: Option<Vec<Real>>,
}

/// `criteria`: the keys of [`super::Criteria`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[allow(missing_docs)]
pub struct CriteriaOverrides {
    pub window: Option<Real>,
    pub settle_tol: Option<Real>,
    pub residual_tol: Option<Real>,
    pub state_limit: Option<Real>,
    pub weight_limit: Option<Real>,
}

/// `run`: the keys of [`super::RunConfig`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[allow(missing_docs)]
pub struct RunOverrides {
    pub step: Option<Real>,
    pub duration: Option<Real>,
}

fn set<T: Clone>(dst: &mut T, src: &Option<T>) {
    if let Some(v) = src {
        *dst = v.clone();
    }
}

impl LearnerOverrides {
    /// `base` with every given key replaced. The result is not validated here
    /// ([`LearnerConfig::validate`] does that once, on the finished configuration); the
    /// error is a warm start or an off-trajectory table that is missing a key the base
    /// cannot supply.
    pub fn apply(&self, base: &LearnerConfig) -> Result<LearnerConfig, FieldError> {
        let mut c = base.clone();
        set(&mut c.critic, &self.critic);
        set(&mut c.replay, &self.replay);
        set(&mut c.actor, &self.actor);
        set(&mut c.alpha, &self.alpha);
        set(&mut c.alpha_uo, &self.alpha_uo);
        set(&mut c.alpha_ua, &self.alpha_ua);
        if let Some(r) = self.robustify {
            c.robustify = Some(r);
        }
        let (e, o) = (&mut c.exploration, &self.exploration);
        set(&mut e.amplitude, &o.amplitude);
        set(&mut e.terms, &o.terms);
        set(&mut e.freq_min, &o.freq_min);
        set(&mut e.freq_max, &o.freq_max);
        set(&mut e.until, &o.until);
        match &self.init {
            None => {}
            Some(InitOverride::Uniform01) => c.init = InitialWeights::Uniform01,
            Some(InitOverride::WarmStart { w0, perturbation }) => {
                let (base_w0, base_pert) = match &base.init {
                    InitialWeights::WarmStart { w0, perturbation } => {
                        (Some(w0.clone()), Some(*perturbation))
                    }
                    InitialWeights::Uniform01 => (None, None),
                };
                let missing = |key: &'static str| {
                    FieldError::invalid(
                        key,
                        "missing (the base configuration has no warm start to keep it from)",
                    )
                };
                c.init = InitialWeights::WarmStart {
                    w0: w0
                        .clone()
                        .or(base_w0)
                        .ok_or_else(|| missing("init.warm_start.w0"))?,
                    perturbation: perturbation
                        .or(base_pert)
                        .ok_or_else(|| missing("init.warm_start.perturbation"))?,
                };
            }
        }
        let (s, o) = (&mut c.stack, &self.stack);
        if o.capacity.is_some() {
            s.capacity = o.capacity;
        }
        set(&mut s.period, &o.period);
        set(&mut s.rank_tol, &o.rank_tol);
        set(&mut s.fill_after_full_rank, &o.fill_after_full_rank);
        set(&mut s.replace_when_full, &o.replace_when_full);
        if let Some(off) = &o.off_trajectory {
            let half_width = match (&off.half_width, &s.off_trajectory) {
                (Some(h), _) => h.clone(),
                (None, Some(b)) => b.half_width.clone(),
                (None, None) => {
                    return Err(FieldError::invalid(
                        "stack.off_trajectory.half_width",
                        "missing (the base configuration has no off-trajectory samples to \
                         keep it from)",
                    ))
                }
            };
            let count = off
                .count
                .or_else(|| s.off_trajectory.as_ref().and_then(|b| b.count));
            s.off_trajectory = Some(OffTrajectory { count, half_width });
        }
        let (k, o) = (&mut c.criteria, &self.criteria);
        set(&mut k.window, &o.window);
        set(&mut k.settle_tol, &o.settle_tol);
        set(&mut k.residual_tol, &o.residual_tol);
        set(&mut k.state_limit, &o.state_limit);
        set(&mut k.weight_limit, &o.weight_limit);
        set(&mut c.run.step, &self.run.step);
        set(&mut c.run.duration, &self.run.duration);
        set(&mut c.seed, &self.seed);
        set(
            &mut c.reject_negative_targets,
            &self.reject_negative_targets,
        );
        set(&mut c.prior_weight, &self.prior_weight);
        Ok(c)
    }

    /// The dotted paths of the keys given, in declaration order (the keys a caller checks
    /// against the ones its method uses).
    pub fn keys(&self) -> Vec<Cow<'static, str>> {
        let e = &self.exploration;
        let s = &self.stack;
        let k = &self.criteria;
        let mut keys: Vec<Cow<'static, str>> = Vec::new();
        let mut push = |given: bool, key: &'static str| {
            if given {
                keys.push(Cow::Borrowed(key));
            }
        };
        push(self.critic.is_some(), "critic");
        push(self.replay.is_some(), "replay");
        push(self.actor.is_some(), "actor");
        push(self.alpha.is_some(), "alpha");
        push(self.alpha_uo.is_some(), "alpha_uo");
        push(self.alpha_ua.is_some(), "alpha_ua");
        push(self.robustify.is_some(), "robustify");
        push(e.amplitude.is_some(), "exploration.amplitude");
        push(e.terms.is_some(), "exploration.terms");
        push(e.freq_min.is_some(), "exploration.freq_min");
        push(e.freq_max.is_some(), "exploration.freq_max");
        push(e.until.is_some(), "exploration.until");
        push(self.init.is_some(), "init");
        push(s.capacity.is_some(), "stack.capacity");
        push(s.period.is_some(), "stack.period");
        push(s.rank_tol.is_some(), "stack.rank_tol");
        let off = s.off_trajectory.as_ref();
        push(
            off.is_some_and(|o| o.count.is_some()),
            "stack.off_trajectory.count",
        );
        push(
            off.is_some_and(|o| o.half_width.is_some()),
            "stack.off_trajectory.half_width",
        );
        push(
            s.fill_after_full_rank.is_some(),
            "stack.fill_after_full_rank",
        );
        push(s.replace_when_full.is_some(), "stack.replace_when_full");
        push(k.window.is_some(), "criteria.window");
        push(k.settle_tol.is_some(), "criteria.settle_tol");
        push(k.residual_tol.is_some(), "criteria.residual_tol");
        push(k.state_limit.is_some(), "criteria.state_limit");
        push(k.weight_limit.is_some(), "criteria.weight_limit");
        push(self.run.step.is_some(), "run.step");
        push(self.run.duration.is_some(), "run.duration");
        push(self.seed.is_some(), "seed");
        push(
            self.reject_negative_targets.is_some(),
            "reject_negative_targets",
        );
        push(self.prior_weight.is_some(), "prior_weight");
        keys
    }
}

impl LearnerOverrides {
    /// An error for the first key given that the finished configuration `cfg` ignores:
    /// `alpha_uo`/`alpha_ua` with greedy actors (they have no actor weights to tune),
    /// `reject_negative_targets` without the least-squares critic (the only law that fits
    /// a target it could reject). A key that changes nothing would make a user believe the
    /// run used it.
    pub fn check_used(&self, cfg: &LearnerConfig) -> Result<(), FieldError> {
        let overrides = self;
        if cfg.actor == ActorKind::Greedy {
            for (given, key) in [
                (overrides.alpha_uo.is_some(), "alpha_uo"),
                (overrides.alpha_ua.is_some(), "alpha_ua"),
            ] {
                if given {
                    return Err(FieldError::invalid(
                        key,
                        "is not used with greedy actors (actor = \"greedy\" has no actor weights \
                     to tune); remove it, or choose actor = \"paper\" or \
                     \"gradient_structured\"",
                    ));
                }
            }
        }
        if overrides.reject_negative_targets.is_some()
            && !matches!(cfg.critic, CriticLaw::LeastSquares { .. })
        {
            return Err(FieldError::invalid(
                "reject_negative_targets",
                "is only used by the least-squares critic (critic = { least_squares = { ... } }); \
             remove it",
            ));
        }
        Ok(())
    }
}
