//! The adversarial tracking task of the paper as a reinforcement-learning environment: the
//! one simulation loop ([`crate::sim::Stepper`]) with the operator's correction `u_o` (and,
//! in the two-agent form, the adversary's `u_a`) supplied by the caller each control period.
//!
//! - **Observation:** the tracking error `e = [X - X_d; V - V_d]` (eq. 12) of the state the
//!   controller sees (through the scenario's measurement attacks), optionally followed by the
//!   reference `[X_d; V_d]`: 12 or 24 numbers.
//! - **Action:** `a ∈ [-1, 1]⁴`, the operator's correction in units of its saturation bounds,
//!   `u = u_d + ū ⊙ a` (eq. 13, `u_o = ū ⊙ a`), with `ū` the scenario's
//!   `controller.input_bound`, else the vehicle's authority about hover
//!   ([`saddle_quad::vehicle::Vehicle::hover_authority`]). With [`EnvOptions::residual`] the
//!   scenario's own controller computes `u` first and the action corrects it: `a = 0` flies
//!   the scenario's controller.
//! - **Adversary:** the scenario's (none, the hover-GARE worst case, the learned controller's
//!   worst case, signals, gusts, measurement attacks, faults), or in the two-agent form
//!   ([`EnvOptions::agent_adversary`]) `u_a` from the caller in SI units in the map's channels
//!   (4 wrench channels, N and N m, or 6 force/torque channels), plus the scenario's signals;
//!   the scenario's `adversary.max_norm` bounds it, and the game's box
//!   (`controller.adversary_bound`, by default half of `ū` on the actuator map) clamps it.
//! - **Reward:** `r_k = -(∫ Q(e) + R_s(u_o) dt - γ² ∫ ‖u_a‖² dt)` over the period, the
//!   integrand of the game's value (eqs 14-16) as the loop books it: `Q` by the trapezoid
//!   rule, `R_s` and `‖u_a‖²` exact under the zero-order hold. The adversary's reward is its
//!   negative (zero sum).
//! - **Episode end:** terminated when the tilt exceeds the scenario's
//!   `controller.tilt_limit_deg` (the mission's limit, 40° in the paper, which the loop itself
//!   only records), when the loop's divergence checks fire (non-finite state, position error,
//!   speed, body rate, the 80° tilt bound) or when the vehicle crashes; truncated at the
//!   scenario's duration.
//!
//! Deterministic: an episode's randomness (the scenario's noise streams and the start drawn
//! within [`EnvOptions::initial_spread`], mirrored above the ground where a draw would
//! start below it) comes from its seed; `reset(Some(s))` starts the
//! episode with seed `s`, `reset(None)` with the next seed of a ChaCha8 stream seeded by the
//! last explicit seed (the scenario's at first).

use nalgebra::{Vector4, Vector6};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use saddle_quad::control::{AdversaryInput, ControlInput, ControlOutput, Controller};
use saddle_quad::reference::AnyReference;

use crate::perturb::{stream, AdversaryKind, AdversaryMap};
use crate::scenario::fly::{stepping, FlyError};
use crate::scenario::{AdversaryChoice, Scenario};
use crate::sim::{InitialState, RunStats, Sim, SimError, SimStatus, Stepper};

/// How the environment wraps the scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnvOptions {
    /// Append the reference `[X_d; V_d]` (12) to the observed error.
    pub observe_reference: bool,
    /// The action corrects the scenario's own controller instead of the feed-forward.
    pub residual: bool,
    /// Two-agent form: the adversary's `u_a` comes with each step, replacing the scenario's
    /// adversary kind (its signals and other perturbations stay).
    pub agent_adversary: bool,
    /// Half-widths of the uniform draw of the start around the scenario's: position (m,
    /// each axis) and velocity (m/s, each axis). Default `[0, 0]`: the scenario's start.
    pub initial_spread: [f64; 2],
}

/// Why an environment cannot be made or stepped.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The scenario cannot be built (names the file and field).
    #[error(transparent)]
    Fly(#[from] FlyError),
    /// A start the plant refuses.
    #[error("{0}")]
    Start(#[from] SimError),
    /// A bad option or action: the field and what is wrong with it.
    #[error("{field}: {message}")]
    Input {
        /// The option or argument (`action[2]`, `initial_spread`, `adversary.kind`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// `step` before the first `reset`, or after the episode ended.
    #[error("the episode has ended or not begun: call reset first")]
    NeedsReset,
}

fn input(field: impl Into<String>, message: impl Into<String>) -> EnvError {
    EnvError::Input {
        field: field.into(),
        message: message.into(),
    }
}

/// The caller's command as a controller of the loop: the feed-forward (or the scenario's
/// controller) plus the scaled action, and the agent adversary's input if any.
struct Agent {
    base: Option<Box<dyn Controller + Send>>,
    u_o: Vector4<f64>,
    adversary: Option<AdversaryInput>,
}

impl Controller for Agent {
    fn name(&self) -> &str {
        "agent"
    }

    fn reset(&mut self) {
        if let Some(b) = self.base.as_mut() {
            b.reset();
        }
    }

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let mut out = match self.base.as_mut() {
            Some(b) => b.control(input),
            None => ControlOutput {
                u: input.desired.u,
                ..Default::default()
            },
        };
        out.u += self.u_o;
        out.u_o = out.u - input.desired.u;
        if self.adversary.is_some() {
            out.adversary = self.adversary;
        }
        out
    }
}

/// The outcome of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The operator's reward for the period (the adversary's is its negative).
    pub reward: f64,
    /// The loop's divergence checks fired, or the vehicle crashed.
    pub terminated: bool,
    /// The scenario's duration was reached.
    pub truncated: bool,
}

/// One vehicle's tracking task; see the module docs.
pub struct TrackingEnv {
    template: Sim<AnyReference>,
    stepper: Option<Stepper<AnyReference>>,
    agent: Agent,
    options: EnvOptions,
    bound: [f64; 4],
    gamma: f64,
    map: AdversaryMap,
    initial: InitialState,
    /// The altitude coordinate `z` (NED) of the scenario's start.
    initial_z0: f64,
    seeds: ChaCha8Rng,
    seed: u64,
    booked: (f64, f64),
    /// The mission's tilt limit (rad).
    tilt_limit: f64,
    /// The episode ended at the tilt limit.
    over_tilt: bool,
}

impl TrackingEnv {
    /// The environment of `scenario` (built as `saddle run` builds it).
    pub fn new(scenario: &Scenario, options: EnvOptions) -> Result<Self, EnvError> {
        let [sp, sv] = options.initial_spread;
        if !(sp >= 0.0 && sv >= 0.0 && sp.is_finite() && sv.is_finite()) {
            return Err(input(
                "initial_spread",
                format!("[{sp}, {sv}]: half-widths must be finite and >= 0 (m, m/s)"),
            ));
        }
        if !options.residual
            && !options.agent_adversary
            && scenario.adversary.kind == AdversaryChoice::Learned
        {
            return Err(input(
                "adversary.kind",
                "\"learned\" is the learned controller's own worst case, which a caller's \
                 policy does not have: fly it with residual (the scenario's controller \
                 under the action), or choose \"none\", \"worst_case_gare\" or the agent \
                 adversary",
            ));
        }
        let built = stepping(scenario)?;
        let mut template = built.sim;
        if options.agent_adversary {
            template.perturb_mut().adversary = AdversaryKind::Learned;
        }
        let bound = scenario
            .controller
            .input_bound
            .unwrap_or_else(|| built.model.vehicle().hover_authority());
        let seed = scenario.seed;
        let initial_z0 = template.initial_state()[saddle_quad::dynamics::state::POS + 2];
        Ok(Self {
            initial_z0,
            initial: template.config().initial,
            map: template.config().perturb.map,
            template,
            stepper: None,
            agent: Agent {
                base: options.residual.then_some(built.controller),
                u_o: Vector4::zeros(),
                adversary: None,
            },
            options,
            bound,
            gamma: scenario.controller.gamma,
            seeds: ChaCha8Rng::seed_from_u64(seed),
            seed,
            booked: (0.0, 0.0),
            tilt_limit: scenario.controller.tilt_limit_deg.to_radians(),
            over_tilt: false,
        })
    }

    /// Length of the observation: 12, or 24 with the reference.
    pub fn observation_len(&self) -> usize {
        if self.options.observe_reference {
            24
        } else {
            12
        }
    }

    /// Channels of the agent adversary's `u_a` (4 matched, 6 force/torque).
    pub fn adversary_len(&self) -> usize {
        self.map.channels()
    }

    /// The bounds `ū` (N, N m) that an action of 1 stands for.
    pub fn input_bound(&self) -> [f64; 4] {
        self.bound
    }

    /// The game's attenuation level γ (the reward's weight on `‖u_a‖²` is `γ²`).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The control period (s), the duration of a step.
    pub fn control_period(&self) -> f64 {
        self.template.config().control_period
    }

    /// The scenario's duration (s), where an episode is truncated.
    pub fn duration(&self) -> f64 {
        self.template.config().duration
    }

    /// The options the environment was made with.
    pub fn options(&self) -> &EnvOptions {
        &self.options
    }

    /// The seed of the current episode.
    pub fn episode_seed(&self) -> u64 {
        self.seed
    }

    /// Starts an episode and writes its first observation into `obs`
    /// ([`observation_len`](Self::observation_len) numbers).
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        self.check_obs(obs)?;
        let seed = match seed {
            Some(s) => {
                self.seeds = ChaCha8Rng::seed_from_u64(s);
                s
            }
            None => self.seeds.next_u64(),
        };
        let mut initial = self.initial;
        let [sp, sv] = self.options.initial_spread;
        if sp > 0.0 || sv > 0.0 {
            let mut rng = crate::perturb::stream_rng(seed, stream::ENVIRONMENT);
            for i in 0..3 {
                initial.position[i] += sp * (2.0 * rng.random::<f64>() - 1.0);
                initial.velocity[i] += sv * (2.0 * rng.random::<f64>() - 1.0);
            }
            // A start drawn below the ground is mirrored above it (NED: up is -z).
            if let Some(h) = self.template.config().ground.altitude() {
                let z_ground = -h;
                let z0 = self.initial_z0 + (initial.position[2] - self.initial.position[2]);
                if z0 > z_ground {
                    initial.position[2] -= 2.0 * (z0 - z_ground);
                }
            }
        }
        let sim = self.template.with_start(seed, initial)?;
        self.seed = seed;
        self.agent.reset();
        self.agent.u_o = Vector4::zeros();
        self.agent.adversary = None;
        let mut stepper = Stepper::new(sim, false);
        // A start the divergence checks or the tilt limit already reject is an episode of
        // no steps.
        stepper.observe();
        self.booked = (0.0, 0.0);
        self.stepper = Some(stepper);
        self.write_obs(obs);
        self.over_tilt = self.tilt() > self.tilt_limit;
        Ok(())
    }

    /// Flies one control period with `action` (4 numbers in [-1, 1], clipped) and, in the
    /// two-agent form, `adversary` ([`adversary_len`](Self::adversary_len) numbers, SI);
    /// writes the next observation into `obs`.
    pub fn step(
        &mut self,
        action: &[f64],
        adversary: Option<&[f64]>,
        obs: &mut [f64],
    ) -> Result<StepOutcome, EnvError> {
        self.check_obs(obs)?;
        if action.len() != 4 {
            return Err(input(
                "action",
                format!("expected 4 numbers, found {}", action.len()),
            ));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(input(format!("action[{i}]"), "not a finite number"));
        }
        let ua = match (self.options.agent_adversary, adversary) {
            (true, Some(ua)) => {
                let p = self.adversary_len();
                if ua.len() != p {
                    return Err(input(
                        "adversary",
                        format!(
                            "expected {p} numbers (the map's channels), found {}",
                            ua.len()
                        ),
                    ));
                }
                if let Some(i) = ua.iter().position(|a| !a.is_finite()) {
                    return Err(input(format!("adversary[{i}]"), "not a finite number"));
                }
                Some(match self.map {
                    AdversaryMap::Matched => AdversaryInput::Wrench(Vector4::from_column_slice(ua)),
                    AdversaryMap::ForceTorque => {
                        AdversaryInput::ForceTorque(Vector6::from_column_slice(ua))
                    }
                })
            }
            (true, None) => {
                return Err(input(
                    "adversary",
                    "the two-agent environment needs the adversary's input with every step",
                ))
            }
            (false, Some(_)) => {
                return Err(input(
                    "adversary",
                    "given, but the environment plays the scenario's adversary (make it with \
                     the agent adversary)",
                ))
            }
            (false, None) => None,
        };
        if self.done() {
            return Err(EnvError::NeedsReset);
        }
        let Some(stepper) = self.stepper.as_mut() else {
            return Err(EnvError::NeedsReset);
        };
        self.agent.u_o = Vector4::from_fn(|i, _| self.bound[i] * action[i].clamp(-1.0, 1.0));
        self.agent.adversary = ua;
        stepper.act(&mut self.agent);
        stepper.observe();
        let stats = stepper.stats();
        let (cost, energy) = (stats.cost_integral, stats.ua_energy);
        let reward = -((cost - self.booked.0) - self.gamma * self.gamma * (energy - self.booked.1));
        self.booked = (cost, energy);
        let (mut terminated, mut truncated) = match stepper.status() {
            None => (false, false),
            Some(SimStatus::Completed) => (false, true),
            Some(_) => (true, false),
        };
        self.write_obs(obs);
        if !terminated && self.tilt() > self.tilt_limit {
            (terminated, truncated, self.over_tilt) = (true, false, true);
        }
        Ok(StepOutcome {
            reward,
            terminated,
            truncated,
        })
    }

    /// The episode so far, or as it ended (`None` before the first reset): counters and
    /// integrals.
    pub fn stats(&self) -> Option<&RunStats> {
        self.stepper.as_ref().map(|s| s.stats())
    }

    /// How the loop ended the episode (`None` while it goes on, before the first reset, or
    /// when the episode ended at the tilt limit: [`over_tilt_limit`](Self::over_tilt_limit)).
    pub fn status(&self) -> Option<&SimStatus> {
        self.stepper.as_ref().and_then(|s| s.status())
    }

    /// The episode ended because the tilt exceeded the mission's limit.
    pub fn over_tilt_limit(&self) -> bool {
        self.over_tilt
    }

    /// The episode has ended, or none has begun: [`step`](Self::step) needs a
    /// [`reset`](Self::reset).
    pub fn done(&self) -> bool {
        self.over_tilt || self.stepper.as_ref().is_none_or(|s| s.status().is_some())
    }

    /// The time of the last observation (s; 0 before the first reset).
    pub fn time(&self) -> f64 {
        self.observation().map_or(0.0, |o| o.t)
    }

    /// The tilt at the last observation (rad; 0 before the first reset).
    pub fn tilt(&self) -> f64 {
        self.observation().map_or(0.0, |o| o.tilt)
    }

    fn observation(&self) -> Option<&crate::sim::Observation> {
        self.stepper.as_ref().and_then(|s| s.observation())
    }

    /// The last command sent (wrench `u`, N and N m) and adversary input `u_a` (the map's
    /// channels; 4 or 6 numbers, zero-padded to 6), `None` before the first step.
    pub fn last_inputs(&self) -> Option<([f64; 4], [f64; 6])> {
        self.stepper.as_ref().and_then(|s| s.last_held())
    }

    fn check_obs(&self, obs: &[f64]) -> Result<(), EnvError> {
        let n = self.observation_len();
        if obs.len() != n {
            return Err(input(
                "obs",
                format!(
                    "the buffer holds {} numbers, the observation {n}",
                    obs.len()
                ),
            ));
        }
        Ok(())
    }

    fn write_obs(&self, obs: &mut [f64]) {
        let Some(o) = self.observation() else {
            return;
        };
        let mut e = o.measured - o.desired.x;
        e[saddle_quad::dynamics::state::PSI] =
            saddle_quad::control::wrap_angle(e[saddle_quad::dynamics::state::PSI]);
        obs[..12].copy_from_slice(e.as_slice());
        if self.options.observe_reference {
            obs[12..].copy_from_slice(o.desired.x.as_slice());
        }
    }
}

/// `n` copies of one environment stepped in one call, with the autoreset of Gymnasium's
/// vector environments in its default "next step" mode: the step after an episode ended
/// resets that copy (its action ignored, reward 0, neither terminated nor truncated) and
/// returns its first observation.
pub struct VecTrackingEnv {
    envs: Vec<TrackingEnv>,
    needs_reset: Vec<bool>,
}

impl VecTrackingEnv {
    /// `n ≥ 1` environments of `scenario`, each built on its own.
    pub fn new(scenario: &Scenario, options: EnvOptions, n: usize) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(input("num_envs", "must be at least 1"));
        }
        let envs = (0..n)
            .map(|_| TrackingEnv::new(scenario, options))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            envs,
            needs_reset: vec![true; n],
        })
    }

    /// The environments.
    pub fn envs(&self) -> &[TrackingEnv] {
        &self.envs
    }

    /// Resets every copy, copy `i` with seed `seed + i` (or each its next seed), writing the
    /// `n x observation_len` observations row by row into `obs`.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        let d = self.envs[0].observation_len();
        self.check(obs.len(), d, "obs")?;
        for (i, (env, o)) in self.envs.iter_mut().zip(obs.chunks_mut(d)).enumerate() {
            env.reset(seed.map(|s| s.wrapping_add(i as u64)), o)?;
        }
        self.needs_reset.fill(false);
        for (flag, env) in self.needs_reset.iter_mut().zip(&self.envs) {
            *flag = env.done();
        }
        Ok(())
    }

    /// Steps every copy: `actions` is `n x 4` row by row, `adversary` `n x adversary_len`
    /// in the two-agent form; writes the observations, rewards and end flags.
    pub fn step(
        &mut self,
        actions: &[f64],
        adversary: Option<&[f64]>,
        out: VecStepOut<'_>,
    ) -> Result<(), EnvError> {
        let d = self.envs[0].observation_len();
        let p = self.envs[0].adversary_len();
        self.check(actions.len(), 4, "actions")?;
        self.check(out.obs.len(), d, "obs")?;
        self.check(out.rewards.len(), 1, "rewards")?;
        self.check(out.terminated.len(), 1, "terminated")?;
        self.check(out.truncated.len(), 1, "truncated")?;
        if let Some(a) = adversary {
            self.check(a.len(), p, "adversary")?;
        }
        for (i, env) in self.envs.iter_mut().enumerate() {
            let o = &mut out.obs[i * d..(i + 1) * d];
            if self.needs_reset[i] {
                env.reset(None, o)?;
                out.rewards[i] = 0.0;
                out.terminated[i] = false;
                out.truncated[i] = false;
                self.needs_reset[i] = env.done();
                continue;
            }
            let ua = adversary.map(|a| &a[i * p..(i + 1) * p]);
            let s = env.step(&actions[i * 4..(i + 1) * 4], ua, o)?;
            out.rewards[i] = s.reward;
            out.terminated[i] = s.terminated;
            out.truncated[i] = s.truncated;
            self.needs_reset[i] = s.terminated || s.truncated;
        }
        Ok(())
    }

    fn check(&self, len: usize, per: usize, field: &str) -> Result<(), EnvError> {
        let n = self.envs.len();
        if len != n * per {
            return Err(input(
                field,
                format!("expected {n} x {per} = {} numbers, found {len}", n * per),
            ));
        }
        Ok(())
    }
}

/// Where [`VecTrackingEnv::step`] writes, one entry (or row) per copy.
pub struct VecStepOut<'a> {
    /// Observations, `n x observation_len` row by row.
    pub obs: &'a mut [f64],
    /// Rewards.
    pub rewards: &'a mut [f64],
    /// Terminated flags.
    pub terminated: &'a mut [bool],
    /// Truncated flags.
    pub truncated: &'a mut [bool],
}
