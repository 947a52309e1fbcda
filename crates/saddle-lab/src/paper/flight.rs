//! The [`Backend`] that flies the studies: the `sim` loop with the Bebop 2 plant (drag on),
//! the paper's circle with its drag-compensated feed-forward, and the controllers of
//! `saddle_quad::controllers` (learned, and the baselines built by [`crate::baselines`]).

use super::{AdversarySpec, Backend, BufferSize, ControllerKind, Flown, PaperConfig, RunSpec};
use crate::baselines::{self, BaselineKind, GainOptions};
use crate::perturb::{AdversaryKind, GroupLevels, Signal};
use crate::quad_game::{HoverGame, WarmStart};
use crate::report::{Settings, Trace};
use crate::sim::{CsvWriter, InitialState, Log, Sim, SimConfig, SimResult, SimStatus};
use saddle_quad::control::Controller;
use saddle_quad::controllers::learned::{
    LearnedController, LearnedGame, LearnedSettings, CRITIC_LEN, ERROR_CLIP,
};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;
use std::path::Path;

/// Flies every run with the `sim` loop (see the module docs).
#[derive(Clone, Debug)]
pub struct SimBackend {
    plant: Plant,
    game: HoverGame,
    /// Warm start of the default learned controller: the CARE solution with `R` ×10, a
    /// stabilizing timid policy that is not the answer.
    warm: Vec<f64>,
}

impl SimBackend {
    /// The Bebop 2 with the Section VI hover game (γ from `cfg`).
    pub fn new(cfg: &PaperConfig) -> Result<Self, String> {
        let plant = Plant::bebop2();
        let settings = crate::quad_game::GameSettings {
            gamma: cfg.gamma,
            ..Default::default()
        };
        let game = HoverGame::new(&plant, settings).map_err(|e| e.to_string())?;
        let warm = game
            .warm_start(WarmStart::CareScaledR(10.0))
            .map_err(|e| e.to_string())?
            .as_slice()
            .to_vec();
        Ok(Self { plant, game, warm })
    }

    fn feed_forward(&self) -> Result<FeedForward<Circle>, String> {
        let v = self.plant.vehicle();
        let params = FlatnessParams::from_vehicle(v, DEFAULT_MAX_TILT)
            .and_then(|p| p.with_drag(&v.drag))
            .map_err(|e| e.to_string())?;
        Ok(FeedForward::new(Circle::paper(), params))
    }

    fn config(&self, spec: &RunSpec, cfg: &PaperConfig) -> SimConfig {
        let mut c = SimConfig {
            duration: spec.duration,
            seed: spec.seed,
            metrics_window: cfg.window.min(spec.duration),
            ..SimConfig::default()
        };
        c.cost.gamma = cfg.gamma;
        c.perturb.adversary = self.adversary(spec.adversary);
        if spec.adversary == AdversarySpec::WorstCaseGare {
            c.perturb.max_norm = Some(self.gare_adversary_bound());
        }
        c.perturb.signals = signals(spec.adversary);
        if let Some(n) = spec.noise {
            c.perturb.measurement.noise = GroupLevels {
                position: n.position,
                attitude: n.angle,
                velocity: n.velocity,
                body_rates: n.rate,
            };
        }
        c
    }

    /// Bound on `‖u_a‖` for the hover-GARE adversary: its value `γ⁻² Dᵀ P e` at the corner of
    /// the learned controller's error clip (angles and rates 0). Unbounded, `γ⁻² Dᵀ P e` on the
    /// mission's 24 m initial error asks for several times the hover thrust and no state
    /// feedback survives it; the learned adversary never exceeds what it computes from the
    /// clipped error, so this bound gives every controller the adversary the learned one meets.
    pub fn gare_adversary_bound(&self) -> f64 {
        let e = nalgebra::DVector::from_iterator(
            12,
            ERROR_CLIP
                .iter()
                .map(|c| if c.is_finite() { *c } else { 0.0 }),
        );
        let g = self.game.settings.gamma;
        (self.game.d.transpose() * self.game.p() * e / (g * g)).norm()
    }

    /// `e(0)ᵀ P e(0)` of the first logged error.
    fn gare_value(&self, log: &Log) -> Option<f64> {
        let e = nalgebra::DVector::from_row_slice(&log.rows.first()?.error);
        Some(e.dot(&(self.game.p() * &e)))
    }

    fn adversary(&self, a: AdversarySpec) -> AdversaryKind {
        match a {
            AdversarySpec::Learned => AdversaryKind::Learned,
            AdversarySpec::WorstCaseGare => {
                let p = self.game.p();
                AdversaryKind::WorstCaseGare {
                    p: (0..12)
                        .map(|i| (0..12).map(|j| p[(i, j)]).collect())
                        .collect(),
                    gamma: self.game.settings.gamma,
                }
            }
            AdversarySpec::DecayingSinusoid { .. } => AdversaryKind::None,
        }
    }

    fn learned_settings(&self, spec: &RunSpec) -> LearnedSettings {
        let mut s = match spec.controller {
            ControllerKind::LearnedPaperLiteral => LearnedSettings::paper(),
            _ => LearnedSettings::policy_iteration(self.warm.clone(), 0.0),
        };
        s.gamma = self.game.settings.gamma;
        s.learner.seed = spec.seed;
        // The learner's defaults: capacity 3L = 234, off-trajectory samples 2L = 156 (L = 78).
        // The study scales both (a larger capacity alone is never filled: trajectory points
        // are offered only inside the sample box, near the end of the transient).
        let (cap, off) = (3 * CRITIC_LEN, 2 * CRITIC_LEN);
        let (capacity, count) = match spec.buffer {
            BufferSize::Original => (None, None),
            // The learner refuses an empty stack; one slot and no off-trajectory sample is
            // the closest to "no data at all" that it accepts.
            BufferSize::None => (Some(1), Some(0)),
            BufferSize::Small => (Some(cap / 4), Some(off / 4)),
            BufferSize::Large => (Some(cap * 4), Some(off * 4)),
        };
        s.learner.stack.capacity = capacity.or(s.learner.stack.capacity);
        if let (Some(o), Some(n)) = (s.learner.stack.off_trajectory.as_mut(), count) {
            o.count = Some(n);
        }
        s
    }

    fn fly_one(
        &self,
        sim: &Sim<Circle>,
        ctl: &mut dyn Controller,
        log: &Path,
    ) -> Result<SimResult, String> {
        let mut writer = CsvWriter::create(log).map_err(|e| format!("{}: {e}", log.display()))?;
        let result = sim.run_observed(ctl, &mut writer);
        writer
            .flush()
            .map_err(|e| format!("{}: {e}", log.display()))?;
        if let Some(e) = &result.observer_error {
            return Err(format!("log {}: {e}", log.display()));
        }
        Ok(result)
    }
}

/// The exogenous signals of an adversary spec (sim units: Hz, 1/s).
fn signals(a: AdversarySpec) -> Vec<Signal> {
    match a {
        AdversarySpec::DecayingSinusoid {
            amplitude,
            omega,
            tau,
        } => vec![Signal::DecayingSinusoid {
            amplitude: amplitude.to_vec(),
            frequency_hz: omega / core::f64::consts::TAU,
            decay_rate: 1.0 / tau,
            start: 0.0,
        }],
        _ => Vec::new(),
    }
}

/// The sim's log as a report trace (the first four adversary channels: the matched map).
pub fn trace_of(log: &Log, name: &str, label: &str) -> Trace {
    let mut tr = Trace::new(name, label);
    for r in &log.rows {
        let ua = [r.u_a[0], r.u_a[1], r.u_a[2], r.u_a[3]];
        tr.push(
            r.t,
            r.state,
            r.desired,
            r.u_o,
            ua,
            r.cost_integral,
            r.ua_energy,
        );
    }
    if log.rows.iter().any(|r| r.value.is_some()) {
        tr.value = log
            .rows
            .iter()
            .map(|r| r.value.unwrap_or(f64::NAN))
            .collect();
    }
    tr
}

fn divergence(status: &SimStatus) -> Option<String> {
    match status {
        SimStatus::Completed => None,
        SimStatus::Diverged { t, check, .. } => Some(format!("t = {t:.2} s: {check:?}")),
    }
}

impl Backend for SimBackend {
    fn settings(&self, cfg: &PaperConfig) -> Settings {
        let sim = SimConfig::default();
        Settings {
            vehicle: "Parrot Bebop 2 (BebopS parameters), drag on".into(),
            tilt_limit_deg: DEFAULT_MAX_TILT.to_degrees(),
            u_bar: None,
            tilt_mechanism: format!(
                "learned: error fed to the policy clipped to {:?} (horizontal position, vertical, \
                 horizontal velocity, vertical velocity); baselines: thrust-vector cap at the tilt limit",
                [ERROR_CLIP[0], ERROR_CLIP[2], ERROR_CLIP[6], ERROR_CLIP[8]]
            ),
            gamma: cfg.gamma,
            learning_rates: [10.0, 2.0, 2.0],
            exploration_s: 10.0,
            control_rate_hz: 1.0 / sim.control_period,
            plant_step_s: sim.plant_step,
            log_rate_hz: sim.log.rate_hz,
            duration_s: cfg.duration,
            window_s: cfg.window,
            adversary: "learned worst case (eqs 45, 52), actuator-matched k = g, acting throughout; \
                 baselines study: the hover-GARE worst case γ⁻² kᵀPe for every controller"
                .into(),
            reference: "circle r = 5 m at 24 m (z_d = −24, NED), x_d = 5 cos(t/10), y_d = 5 sin(t/10), \
                 ψ_d = π/8; start at the origin at rest"
                .into(),
        }
    }

    fn fly(&self, spec: &RunSpec, cfg: &PaperConfig, log_dir: &Path) -> Result<Vec<Flown>, String> {
        let ff = self.feed_forward()?;
        let sim =
            Sim::new(self.plant, ff.clone(), self.config(spec, cfg)).map_err(|e| e.to_string())?;
        let log = log_dir.join(format!("{}.csv", spec.name));
        if !spec.controller.is_learned() {
            let kind = match spec.controller {
                ControllerKind::Lqr => BaselineKind::Lqr,
                ControllerKind::Hinf => BaselineKind::Hinf,
                ControllerKind::Se3 => BaselineKind::Se3,
                _ => BaselineKind::Pid,
            };
            let opts = GainOptions {
                gamma: cfg.gamma,
                ..GainOptions::paper()
            };
            let mut ctl = baselines::build(kind, &self.plant, &opts).map_err(|e| e.to_string())?;
            let r = self.fly_one(&sim, &mut ctl, &log)?;
            return Ok(vec![Flown {
                trace: trace_of(&r.log, &spec.name, &spec.label),
                divergence: divergence(&r.status),
                critic_rel_error: None,
                value_at_start: r.stats.initial_value,
                gare_value_at_start: self.gare_value(&r.log),
                max_tilt_deg: Some(r.stats.max_tilt.to_degrees()),
                policy_region: None,
            }]);
        }
        let settings = self.learned_settings(spec);
        let game = LearnedGame::new(self.plant, &settings).map_err(|e| e.to_string())?;
        let mut ctl = LearnedController::new(&game, settings).map_err(|e| e.to_string())?;
        let initial = self.game.critic_rel_error(ctl.initial_weights());
        let r = self.fly_one(&sim, &mut ctl, &log)?;
        let mut out = vec![Flown {
            trace: trace_of(&r.log, &spec.name, &spec.label),
            divergence: divergence(&r.status),
            critic_rel_error: Some((initial, self.game.critic_rel_error(ctl.weights()))),
            value_at_start: r.stats.initial_value,
            gare_value_at_start: self.gare_value(&r.log),
            max_tilt_deg: Some(r.stats.max_tilt.to_degrees()),
            policy_region: Some(ctl.settings().error_clip),
        }];
        if spec.then_attenuation {
            // Eq. (62) without its initial-state term: frozen weights, start on the reference
            // (e(0) = 0), a finite-energy exogenous adversary only.
            ctl.freeze();
            let frozen = self.game.critic_rel_error(ctl.weights());
            let mut c = self.config(spec, cfg);
            c.duration = cfg.attenuation_duration;
            c.metrics_window = cfg.window.min(c.duration);
            c.perturb.adversary = AdversaryKind::None;
            c.perturb.max_norm = None;
            c.perturb.signals = signals(cfg.attenuation_adversary());
            c.initial = InitialState {
                on_reference: true,
                ..InitialState::default()
            };
            let sim = Sim::new(self.plant, ff, c).map_err(|e| e.to_string())?;
            let r = self.fly_one(&sim, &mut ctl, &log_dir.join("attenuation.csv"))?;
            out.push(Flown {
                trace: trace_of(&r.log, "attenuation", "attenuation test"),
                divergence: divergence(&r.status),
                critic_rel_error: Some((initial, frozen)),
                value_at_start: None,
                gare_value_at_start: None,
                max_tilt_deg: Some(r.stats.max_tilt.to_degrees()),
                policy_region: Some(ctl.settings().error_clip),
            });
        }
        Ok(out)
    }
}
