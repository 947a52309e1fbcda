//! The loop itself (see the module docs of [`crate::sim`]).

use std::time::Instant;

use nalgebra::{Vector3, Vector4};

use saddle_core::integrate::Rk4;
use saddle_core::saturation::{SaturatedCost, Saturation};
use saddle_quad::control::{wrap_angle, ControlInput, Controller};
use saddle_quad::controllers::position_cost::pseudo_huber;
use saddle_quad::dynamics::{state, PlantState, RigidState};
use saddle_quad::flatness::Desired;
use saddle_quad::input_scale::InputScale;
use saddle_quad::kinematics::EulerTrig;
use saddle_quad::reference::FlatReference;

use super::divergence::{self, DivergenceCheck};
use super::log::{Log, LogRow, Observer};
use super::timing::{Part, Stopwatch};
use super::{RunStats, Sim, SimResult, SimStatus};
use crate::perturb::adversary::AdversaryRun;
use crate::perturb::dryden::{wind_acceleration, DrydenGust};
use crate::perturb::faults::{Fault, RotorFaults};
use crate::perturb::measurement::{MeasurementAttack, Window};
use crate::perturb::signals::SignalRun;
use crate::perturb::{stream, stream_rng as rng, AdversaryMap, AdversaryVector};

/// The observer, switched off after its first error.
struct Obs<'a> {
    inner: Option<&'a mut dyn Observer>,
    error: Option<String>,
}

impl Obs<'_> {
    fn call(&mut self, f: impl FnOnce(&mut dyn Observer) -> std::io::Result<()>) {
        if let Some(o) = self.inner.as_deref_mut() {
            if let Err(e) = f(o) {
                self.error = Some(e.to_string());
                self.inner = None;
            }
        }
    }
}

/// Values held over one control period, for the log.
#[derive(Clone, Copy, Default)]
struct Held {
    u: [f64; 4],
    u_o: [f64; 4],
    u_a: [f64; 6],
    thrusts: [f64; 4],
    value: Option<f64>,
    measured: Option<[f64; 12]>,
}

fn arr<const N: usize>(v: &nalgebra::SVector<f64, N>) -> [f64; N] {
    core::array::from_fn(|i| v[i])
}

fn error(rigid: &RigidState, desired: &Desired) -> RigidState {
    let mut e = rigid - desired.x;
    e[state::PSI] = wrap_angle(e[state::PSI]);
    e
}

/// The initial plant state: `[X; V]` from the configuration (absolute, or offsets from the
/// reference at 0) plus the seeded draw of its spread, rotors at the hover command. The
/// reference is feasible at 0 (checked by `Sim::new`).
pub(super) fn initial_state<R: FlatReference>(sim: &Sim<R>) -> PlantState {
    let ini = &sim.config.initial;
    let d = ini.drawn_offset(sim.config.seed);
    let mut rigid = RigidState::zeros();
    for i in 0..3 {
        rigid[state::POS + i] = ini.position[i] + d[i];
        rigid[state::EULER + i] = ini.euler[i] + d[3 + i];
        rigid[state::VEL + i] = ini.velocity[i] + d[6 + i];
        rigid[state::OMEGA + i] = ini.body_rates[i] + d[9 + i];
    }
    if ini.on_reference {
        if let Ok(d) = sim.reference.desired(0.0) {
            rigid += d.x;
        }
    }
    let hover = sim.plant.hover_state(&Vector3::zeros(), 0.0);
    state::plant_state(&rigid, &state::rotor_speeds(&hover))
}

/// The time, true state, reference and error at a control instant: what the loop observes
/// before it asks the controller.
#[derive(Clone, Copy, Debug)]
pub struct Observation {
    /// `t_k = k Δ` (s).
    pub t: f64,
    /// The true rigid-body state `[X; V]` (12).
    pub rigid: RigidState,
    /// The reference and its feed-forward at `t_k` (eq. 11).
    pub desired: Desired,
    /// The tracking error `e = [X - X_d; V - V_d]` (eq. 12), yaw wrapped.
    pub error: RigidState,
    /// Tilt from upright (rad).
    pub tilt: f64,
    /// What the controller sees: the true state through the measurement attacks and
    /// dropouts (the true state without them; equal to `rigid` where the flight stopped).
    pub measured: RigidState,
}

/// One flight of the loop, a control period at a time: [`observe`](Self::observe) reads the
/// reference and checks the state at `t_k`, [`act`](Self::act) asks the controller and flies
/// the period. [`run`] alternates the two to the end; a caller that supplies the commands
/// itself (an environment for reinforcement learning) does the same through
/// [`crate::sim::Stepper`]. Everything the flight owns is its own: the simulation it flies
/// is passed to each call, always the one it was made from.
pub(super) struct Flight<'o, W> {
    cost: SaturatedCost,
    scale: InputScale,
    q: [f64; 12],
    adversary: AdversaryRun,
    signals: Vec<SignalRun>,
    gust: Option<DrydenGust>,
    attack: Option<MeasurementAttack>,
    faults: RotorFaults,
    with_measured: bool,
    keep_log: bool,
    log: Log,
    obs: Obs<'o>,
    s: PlantState,
    rk4: Rk4<PlantState>,
    stats: RunStats,
    held: Held,
    q_prev: f64,
    /// Pseudo-Huber widths of the position error's cost (`CostConfig::position_cost`).
    position_cost: Option<[f64; 3]>,
    /// The control period about to be flown.
    k: usize,
    /// How the flight stopped, once it has.
    status: Option<SimStatus>,
    /// What [`observe`](Self::observe) saw at `t_k`, for [`act`](Self::act).
    current: Option<Observation>,
    watch: W,
    wall: Instant,
}

impl<'o, W: Stopwatch> Flight<'o, W> {
    /// Set-up (allocates; the periods only push into the pre-sized log, and only when
    /// `keep_log`).
    pub(super) fn new<R: FlatReference>(
        sim: &Sim<R>,
        observer: Option<&'o mut dyn Observer>,
        watch: W,
        keep_log: bool,
    ) -> Self {
        let wall = Instant::now();
        let cfg = &sim.config;
        let plant = &sim.plant;
        let pcfg = &cfg.perturb;
        let dt = cfg.control_period;
        let scale = InputScale(cfg.cost.input_scale);
        let ubar = scale.from_wrench(&cfg.cost.ubar.unwrap_or([f64::INFINITY; 4]));
        let cost =
            SaturatedCost::diagonal(Saturation::new(&ubar).expect("ubar validated"), &cfg.cost.r)
                .expect("r validated");
        let yaw0 = sim.reference.reference().flat(0.0).yaw;
        let adversary = AdversaryRun::new(&pcfg.adversary, pcfg.map, plant, yaw0, &scale);
        let signals: Vec<SignalRun> = pcfg
            .signals
            .iter()
            .enumerate()
            .map(|(i, s)| SignalRun::new(s, dt, rng(cfg.seed, stream::SIGNAL + i as u64)))
            .collect();
        let gust = pcfg
            .gust
            .as_ref()
            .map(|g| DrydenGust::new(g, dt, rng(cfg.seed, stream::GUST)));
        let dropout_faults: Vec<Window> = pcfg
            .faults
            .iter()
            .filter_map(|f| match *f {
                Fault::SensorDropout { start, end } => Some(Window { start, end }),
                _ => None,
            })
            .collect();
        let attacked = pcfg.attacks_measurement();
        let attack = attacked.then(|| {
            MeasurementAttack::new(
                &pcfg.measurement,
                dropout_faults,
                rng(cfg.seed, stream::MEASUREMENT),
            )
        });
        let faults = RotorFaults::new(&pcfg.faults);
        let with_measured = cfg.log.measured.unwrap_or(attacked);
        // Sized for the whole run up to RESERVED_ROWS; a longer log grows as it fills (the only
        // allocation inside the loop, and only for such runs).
        let rows = if keep_log {
            Log::reserved_rows(cfg.periods() / cfg.log_decimation() + 2)
        } else {
            0
        };
        let log = Log::with_capacity(rows, with_measured);
        let mut obs = Obs {
            inner: observer,
            error: None,
        };
        obs.call(|o| o.begin(with_measured));
        let s = initial_state(sim);
        let rk4 = Rk4::new(&s);
        Self {
            cost,
            scale,
            q: cfg.cost.q,
            position_cost: cfg.cost.position_cost,
            adversary,
            signals,
            gust,
            attack,
            faults,
            with_measured,
            keep_log,
            log,
            obs,
            s,
            rk4,
            stats: RunStats::default(),
            held: Held::default(),
            q_prev: 0.0,
            k: 0,
            status: None,
            current: None,
            watch,
            wall,
        }
    }

    /// How the flight stopped, or `None` while it goes on.
    pub(super) fn status(&self) -> Option<&SimStatus> {
        self.status.as_ref()
    }

    /// The counters and integrals so far.
    pub(super) fn stats(&self) -> &RunStats {
        &self.stats
    }

    /// The last observation (`None` before the first [`observe`](Self::observe)).
    pub(super) fn current(&self) -> Option<&Observation> {
        self.current.as_ref()
    }

    /// The command `u` and adversary input `u_a` held over the last period flown (`None`
    /// before the first).
    pub(super) fn last_held(&self) -> Option<([f64; 4], [f64; 6])> {
        (self.stats.periods > 0).then_some((self.held.u, self.held.u_a))
    }

    /// The 16-state plant vector `[X; V; ω]`.
    pub(super) fn plant_state(&self) -> &PlantState {
        &self.s
    }

    fn row(&self, o: &Observation) -> LogRow {
        let held = &self.held;
        LogRow {
            t: o.t,
            state: arr(&o.rigid),
            desired: arr(&o.desired.x),
            error: arr(&o.error),
            u: held.u,
            u_d: arr(&o.desired.u),
            u_o: held.u_o,
            u_a: held.u_a,
            thrusts: held.thrusts,
            tilt: o.tilt,
            value: held.value,
            cost_integral: self.stats.cost_integral,
            ua_energy: self.stats.ua_energy,
            measured: if self.with_measured {
                held.measured
            } else {
                None
            },
        }
    }

    fn push(&mut self, o: &Observation) {
        let r = self.row(o);
        self.obs.call(|ob| ob.sample(&r));
        if self.keep_log {
            self.log.rows.push(r);
        }
    }

    /// The start of period `k`: the reference, the error, the cost of the period just flown,
    /// the divergence and ground checks, at `k = n` the end, and what the controller will
    /// see (the measurement attacks). Returns whether the flight goes on (the controller is to
    /// be asked).
    pub(super) fn observe<R: FlatReference>(&mut self, sim: &Sim<R>) -> bool {
        if self.status.is_some() {
            return false;
        }
        let cfg = &sim.config;
        let dt = cfg.control_period;
        let k = self.k;
        let t = k as f64 * dt;
        let desired = match sim.reference.desired(t) {
            Ok(d) => d,
            Err(e) => {
                self.status = Some(SimStatus::Diverged {
                    t,
                    check: DivergenceCheck::Reference {
                        message: e.to_string(),
                    },
                    state: arr(&self.s),
                });
                return false;
            }
        };
        let rigid = state::rigid(&self.s);
        let e = error(&rigid, &desired);
        let (q, widths) = (&self.q, &self.position_cost);
        let qe: f64 = (0..12)
            .map(|i| match widths {
                Some(c) if i < 3 => q[i] * pseudo_huber(e[i], c[i]),
                _ => q[i] * e[i] * e[i],
            })
            .sum();
        if k > 0 {
            // Q over the period just flown, trapezoid rule.
            self.stats.cost_integral += 0.5 * dt * (self.q_prev + qe);
        }
        self.q_prev = qe;
        self.stats.sim_time = t;
        let tilt = divergence::tilt(&rigid);
        if tilt.is_finite() {
            self.stats.max_tilt = self.stats.max_tilt.max(tilt);
        }
        let mut o = Observation {
            t,
            rigid,
            desired,
            error: e,
            tilt,
            measured: rigid,
        };
        self.current = Some(o);
        self.watch.lap(Part::Reference);
        if let Some(check) = divergence::check(&cfg.divergence, &rigid, &e) {
            self.push(&o);
            self.status = Some(SimStatus::Diverged {
                t,
                check,
                state: arr(&self.s),
            });
            return false;
        }
        let descent = rigid[state::VEL + 2];
        if cfg.ground.below(rigid[state::POS + 2]) && descent > cfg.touchdown_speed {
            self.push(&o);
            self.status = Some(SimStatus::Crashed {
                t,
                contact_speed: descent,
                state: arr(&self.s),
            });
            return false;
        }
        if k == cfg.periods() {
            if k % cfg.log_decimation() == 0 {
                self.push(&o);
            }
            self.status = Some(SimStatus::Completed);
            return false;
        }
        if let Some(a) = self.attack.as_mut() {
            let (m, dropped) = a.measure(t, &rigid);
            self.stats.dropped_measurements += dropped as usize;
            o.measured = m;
            self.current = Some(o);
        }
        self.watch.lap(Part::Perturbation);
        true
    }

    /// The rest of period `k` after [`observe`](Self::observe) returned `true`: the
    /// controller's command on what it sees, the adversary and the exogenous inputs, the log row, the
    /// exact `R_s` and `‖u_a‖²` of the held period, and the plant's RK4 steps.
    pub(super) fn act<R: FlatReference>(&mut self, sim: &Sim<R>, controller: &mut dyn Controller) {
        let Some(o) = self.current.filter(|_| self.status.is_none()) else {
            return;
        };
        let cfg = &sim.config;
        let plant = &sim.plant;
        let pcfg = &cfg.perturb;
        let map = pcfg.map;
        let dt = cfg.control_period;
        let h = cfg.plant_step;
        let mass = plant.vehicle().mass;
        let (k, t, rigid, desired) = (self.k, o.t, o.rigid, o.desired);
        let (e, measured) = (o.error, o.measured);
        self.watch.before_controller(controller);
        let out = controller.control(&ControlInput {
            t,
            dt,
            measured: &measured,
            desired: &desired,
        });
        self.watch.after_controller(controller);
        if !out.u.iter().all(|x| x.is_finite()) {
            self.push(&o);
            self.status = Some(SimStatus::Diverged {
                t,
                check: DivergenceCheck::NonFiniteCommand,
                state: arr(&self.s),
            });
            return;
        }
        if k == 0 {
            self.stats.initial_value = out.value;
        }
        let u_o: Vector4<f64> = out.u - desired.u;

        // The adversary and the exogenous signals, in the map's channels.
        let trig = EulerTrig::new(&state::euler(&rigid));
        let (mut ua, missing) =
            self.adversary
                .input(map, &e, out.adversary.as_ref(), &trig.body_z());
        self.stats.missing_learned_adversary += missing as usize;
        for sig in self.signals.iter_mut() {
            ua += sig.sample(t);
        }
        if let Some(b) = pcfg.max_norm {
            let nrm = ua.norm();
            if nrm > b {
                ua *= b / nrm;
            }
        }
        // The game's admissible box, the same clamp as the learned worst case's.
        let bound = pcfg.channel_bound.as_ref().map(|b| &b[..]);
        saddle_core::learner::clamp_adversary(ua.as_mut_slice(), bound);
        let ua: AdversaryVector = ua;
        let (u_cmd, mut dist) = map.apply(&ua, &out.u, mass);
        if let Some(c) = &pcfg.disturbance {
            dist.accel += Vector3::from(c.accel);
            dist.torque += Vector3::from(c.torque);
        }
        if let Some(g) = self.gust.as_mut() {
            let wind = g.mean_wind() + g.sample();
            dist.accel += wind_acceleration(plant, &state::velocity(&rigid), &wind);
        }
        let u_cmd = if self.faults.is_empty() {
            u_cmd
        } else {
            self.faults.apply(plant, t, &u_cmd)
        };
        let act = plant.actuation(&u_cmd);
        if act.clamp.any() {
            self.stats.rotor_clamped_periods += 1;
        }
        let (wrench, _) = plant.actual_wrench(&self.s, &act);
        self.held = Held {
            u: arr(&out.u),
            u_o: arr(&u_o),
            u_a: arr(&ua),
            thrusts: arr(&plant.mixer().thrusts(&wrench)),
            value: out.value,
            measured: Some(arr(&measured)),
        };
        self.watch.lap(Part::Perturbation);
        if k % cfg.log_decimation() == 0 {
            self.push(&o);
        }
        self.watch.lap(Part::Logging);

        // R_s and ‖u_a‖² are constant over the period (zero-order hold): exact.
        self.stats.cost_integral += dt * self.cost.cost(&self.scale.from_wrench(&arr(&u_o)));
        self.stats.ua_energy += dt * adversary_energy(&ua, map, &self.scale);
        self.stats.periods = k + 1;

        for j in 0..cfg.substeps() {
            let tj = t + j as f64 * h;
            if let Err(err) = plant.step_rk4(&mut self.rk4, tj, &mut self.s, &u_cmd, &dist, h) {
                let rigid = state::rigid(&self.s);
                let desired = sim.reference.desired(tj).unwrap_or(desired);
                let e = error(&rigid, &desired);
                self.stats.sim_time = tj;
                let at = Observation {
                    t: tj,
                    rigid,
                    desired,
                    error: e,
                    tilt: divergence::tilt(&rigid),
                    measured: rigid,
                };
                self.push(&at);
                self.status = Some(SimStatus::Diverged {
                    t: tj,
                    check: DivergenceCheck::from_plant(&err),
                    state: arr(&self.s),
                });
                return;
            }
        }
        self.watch.lap(Part::Plant);
        self.k += 1;
    }

    /// The result, the observer ended.
    pub(super) fn finish(mut self, controller: &str) -> SimResult {
        let status = self.status.take().unwrap_or(SimStatus::Completed);
        self.obs.call(|o| o.end(&status));
        self.stats.wall_time = self.wall.elapsed().as_secs_f64();
        SimResult {
            controller: controller.to_string(),
            status,
            log: self.log,
            stats: self.stats,
            observer_error: self.obs.error,
            timing: self.watch.timing(),
        }
    }
}

pub(super) fn run<R: FlatReference, W: Stopwatch>(
    sim: &Sim<R>,
    controller: &mut dyn Controller,
    observer: Option<&mut dyn Observer>,
    watch: W,
) -> SimResult {
    let mut flight = Flight::new(sim, observer, watch, true);
    flight.watch.start();
    while flight.observe(sim) {
        flight.act(sim, controller);
    }
    flight.finish(controller.name())
}

/// `|u_a|²` in the game's units: `|S⁻¹ u_a|²` on the actuator-matched map's 4 wrench
/// channels, the plain `|u_a|²` in SI units and on the force/torque map's 6 channels (N,
/// N m).
fn adversary_energy(ua: &AdversaryVector, map: AdversaryMap, scale: &InputScale) -> f64 {
    if map == AdversaryMap::Matched && !scale.is_si() {
        (0..4).map(|j| (ua[j] / scale.0[j]).powi(2)).sum()
    } else {
        ua.norm_squared()
    }
}
