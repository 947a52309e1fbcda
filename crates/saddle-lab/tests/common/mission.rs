//! The learned controller on the paper's mission (Section VI), flown through the one
//! simulation loop: `Sim` with the learned adversary acting throughout, and a [`Traced`]
//! wrapper that records what the loop cannot see (the critic's distance from the hover GARE
//! once a second, the largest `|u_o|`, the freeze time).

use saddle_lab::perturb::{AdversaryKind, AdversaryMap, ConstantDisturbance, PerturbConfig};
use saddle_lab::quad_game::HoverGame;
use saddle_lab::sim::{InitialState, Sim, SimConfig, SimResult, SimStatus};
use saddle_quad::control::{ControlInput, ControlOutput, Controller, WorkDone};
use saddle_quad::controllers::learned::{LearnedController, LearningStatus, StackDiagnostics};
use saddle_quad::dynamics::{state, Plant};
use saddle_quad::flatness::FeedForward;
use saddle_quad::reference::FlatReference;

/// What to fly.
#[derive(Clone, Copy, Debug)]
pub struct Mission {
    /// Flight time, s.
    pub duration: f64,
    /// RMS and mean position errors are taken over the last `rms_window` seconds.
    pub rms_window: f64,
    /// Freeze learning at this time (None: learn throughout).
    pub freeze_at: Option<f64>,
    /// Start position (NED, m), at rest, level, yaw 0.
    pub start: [f64; 3],
    /// A constant push on top of the learned adversary.
    pub disturbance: Option<ConstantDisturbance>,
}

impl Default for Mission {
    /// 60 s, RMS over the last 30 s, learning throughout, from the origin, no push (the
    /// loop's defaults: control at 500 Hz, plant step 1 ms).
    fn default() -> Self {
        Self {
            duration: 60.0,
            rms_window: 30.0,
            freeze_at: None,
            start: [0.0; 3],
            disturbance: None,
        }
    }
}

/// What a mission measured.
#[derive(Clone, Debug)]
pub struct MissionReport {
    /// The loop's outcome (log at 100 Hz, statistics).
    pub result: SimResult,
    /// Time reached, s.
    pub t_end: f64,
    /// Largest `|θ|` and `|φ|` over every control period, degrees.
    pub max_pitch_deg: f64,
    pub max_roll_deg: f64,
    /// RMS and mean of `|ξ - ξ_d|` over the last `rms_window` seconds of the log, and at
    /// the end, m.
    pub rms_position_error: f64,
    pub mean_position_error: f64,
    pub final_position_error: f64,
    /// Relative error of the critic's quadratic part against the game's GARE weights at the
    /// start and at the end.
    pub critic_rel_error_vs_gare_initial: f64,
    pub critic_rel_error_vs_gare_final: f64,
    /// `(t, critic relative error)` once per second.
    pub critic_trace: Vec<(f64, f64)>,
    /// Stack diagnostics and learning status at the end.
    pub stack: StackDiagnostics,
    pub learning: LearningStatus,
    /// Largest `|u_o|` per channel, `[N, N m, N m, N m]`.
    pub max_abs_uo: [f64; 4],
}

impl MissionReport {
    pub fn completed(&self) -> bool {
        self.result.status == SimStatus::Completed
    }
}

/// The learned controller with a recorder around it: it freezes learning at `freeze_at`,
/// and samples the critic's distance from the GARE once a second.
pub struct Traced<'c, 'g> {
    pub ctl: &'c mut LearnedController<'g>,
    pub game: &'c HoverGame,
    pub freeze_at: Option<f64>,
    pub per_second: usize,
    pub calls: usize,
    pub trace: Vec<(f64, f64)>,
    pub max_abs_uo: [f64; 4],
    pub max_pitch: f64,
    pub max_roll: f64,
}

impl Controller for Traced<'_, '_> {
    fn name(&self) -> &str {
        self.ctl.name()
    }
    fn reset(&mut self) {
        self.ctl.reset()
    }
    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        if self.freeze_at.is_some_and(|tf| input.t >= tf) {
            self.ctl.freeze();
        }
        self.max_pitch = self.max_pitch.max(input.measured[state::THETA].abs());
        self.max_roll = self.max_roll.max(input.measured[state::PHI].abs());
        let out = self.ctl.control(input);
        for (m, v) in self.max_abs_uo.iter_mut().zip(out.u_o.iter()) {
            *m = m.max(v.abs());
        }
        self.calls += 1;
        if self.calls % self.per_second == 0 {
            self.trace.push((
                self.calls as f64 * input.dt,
                self.game
                    .critic_rel_error(&self.ctl.weights()[..self.game.critic.len()]),
            ));
        }
        out
    }
    fn work_done(&self) -> WorkDone {
        self.ctl.work_done()
    }
}

/// Flies `ctl` along `ff` through `Sim` with the learned adversary acting throughout, in the
/// channels of the controller's game (`map`), and measures (see [`MissionReport`]).
pub fn fly<R: FlatReference + Clone>(
    plant: &Plant,
    ff: &FeedForward<R>,
    ctl: &mut LearnedController<'_>,
    game: &HoverGame,
    map: AdversaryMap,
    mission: &Mission,
) -> MissionReport {
    let config = SimConfig {
        duration: mission.duration,
        metrics_window: mission.rms_window,
        initial: InitialState {
            position: mission.start,
            ..InitialState::default()
        },
        perturb: PerturbConfig {
            map,
            adversary: AdversaryKind::Learned,
            disturbance: mission.disturbance,
            ..PerturbConfig::default()
        },
        ..SimConfig::default()
    };
    let sim = Sim::new(*plant, ff.clone(), config).expect("mission settings are valid");
    let initial = game.critic_rel_error(&ctl.initial_weights()[..game.critic.len()]);
    let per_second = (1.0 / sim.config().control_period).round() as usize;
    let mut traced = Traced {
        ctl,
        game,
        freeze_at: mission.freeze_at,
        per_second,
        calls: 0,
        trace: vec![(0.0, initial)],
        max_abs_uo: [0.0; 4],
        max_pitch: 0.0,
        max_roll: 0.0,
    };
    let result = sim.run(&mut traced);
    assert_eq!(
        result.stats.missing_learned_adversary, 0,
        "the loop applied the controller's adversary model in every period"
    );
    let (rms, mean) = window_errors(&result, mission.rms_window);
    let last = result.log.rows.last().expect("a run logs its start");
    let final_err = last.error[..3].iter().map(|e| e * e).sum::<f64>().sqrt();
    MissionReport {
        t_end: result.stats.sim_time,
        max_pitch_deg: traced.max_pitch.to_degrees(),
        max_roll_deg: traced.max_roll.to_degrees(),
        rms_position_error: rms,
        mean_position_error: mean,
        final_position_error: final_err,
        critic_rel_error_vs_gare_initial: initial,
        critic_rel_error_vs_gare_final: game
            .critic_rel_error(&traced.ctl.weights()[..game.critic.len()]),
        critic_trace: traced.trace,
        stack: traced.ctl.stack_diagnostics(),
        learning: traced.ctl.status(),
        max_abs_uo: traced.max_abs_uo,
        result,
    }
}

/// RMS and mean position error over the log's samples in the last `window` seconds.
fn window_errors(result: &SimResult, window: f64) -> (f64, f64) {
    let t_end = result.log.rows.last().map_or(0.0, |r| r.t);
    let errs: Vec<f64> = result
        .log
        .rows
        .iter()
        .filter(|r| r.t >= t_end - window - 1e-9)
        .map(|r| r.error[..3].iter().map(|e| e * e).sum::<f64>().sqrt())
        .collect();
    let n = errs.len() as f64;
    (
        (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        errs.iter().sum::<f64>() / n,
    )
}
