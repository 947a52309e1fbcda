//! The loop itself (see the module docs of [`crate::sim`]).

use std::time::Instant;

use nalgebra::{Vector3, Vector4};

use saddle_core::integrate::Rk4;
use saddle_core::saturation::{SaturatedCost, Saturation};
use saddle_quad::control::{wrap_angle, ControlInput, Controller};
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
/// reference at 0), rotors at the hover command. The reference is feasible at 0 (checked by
/// `Sim::new`).
pub(super) fn initial_state<R: FlatReference>(sim: &Sim<R>) -> PlantState {
    let ini = &sim.config.initial;
    let mut rigid = RigidState::zeros();
    for i in 0..3 {
        rigid[state::POS + i] = ini.position[i];
        rigid[state::EULER + i] = ini.euler[i];
        rigid[state::VEL + i] = ini.velocity[i];
        rigid[state::OMEGA + i] = ini.body_rates[i];
    }
    if ini.on_reference {
        if let Ok(d) = sim.reference.desired(0.0) {
            rigid += d.x;
        }
    }
    let hover = sim.plant.hover_state(&Vector3::zeros(), 0.0);
    state::plant_state(&rigid, &state::rotor_speeds(&hover))
}

pub(super) fn run<R: FlatReference, W: Stopwatch>(
    sim: &Sim<R>,
    controller: &mut dyn Controller,
    observer: Option<&mut dyn Observer>,
    mut watch: W,
) -> SimResult {
    let wall = Instant::now();
    let cfg = &sim.config;
    let plant = &sim.plant;
    let pcfg = &cfg.perturb;
    let map = pcfg.map;
    let dt = cfg.control_period;
    let h = cfg.plant_step;
    let sub = cfg.substeps();
    let n = cfg.periods();
    let dec = cfg.log_decimation();
    let mass = plant.vehicle().mass;

    // Set-up (allocates; the loop below only pushes into the pre-sized log).
    let scale = InputScale(cfg.cost.input_scale);
    let ubar = scale.from_wrench(&cfg.cost.ubar.unwrap_or([f64::INFINITY; 4]));
    let cost =
        SaturatedCost::diagonal(Saturation::new(&ubar).expect("ubar validated"), &cfg.cost.r)
            .expect("r validated");
    let q = cfg.cost.q;
    let yaw0 = sim.reference.reference().flat(0.0).yaw;
    let adversary = AdversaryRun::new(&pcfg.adversary, map, plant, yaw0, &scale);
    let mut signals: Vec<SignalRun> = pcfg
        .signals
        .iter()
        .enumerate()
        .map(|(i, s)| SignalRun::new(s, dt, rng(cfg.seed, stream::SIGNAL + i as u64)))
        .collect();
    let mut gust = pcfg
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
    let mut attack = attacked.then(|| {
        MeasurementAttack::new(
            &pcfg.measurement,
            dropout_faults,
            rng(cfg.seed, stream::MEASUREMENT),
        )
    });
    let mut faults = RotorFaults::new(&pcfg.faults);
    let with_measured = cfg.log.measured.unwrap_or(attacked);
    // Sized for the whole run up to RESERVED_ROWS; a longer log grows as it fills (the only
    // allocation inside the loop, and only for such runs).
    let mut log = Log::with_capacity(Log::reserved_rows(n / dec + 2), with_measured);
    let mut obs = Obs {
        inner: observer,
        error: None,
    };
    obs.call(|o| o.begin(with_measured));

    let mut s = initial_state(sim);
    let mut rk4 = Rk4::new(&s);
    let mut stats = RunStats::default();
    let mut held = Held::default();
    let mut q_prev = 0.0;
    let mut status = SimStatus::Completed;

    let row = |t: f64,
               rigid: &RigidState,
               desired: &Desired,
               e: &RigidState,
               held: &Held,
               stats: &RunStats,
               tilt: f64| LogRow {
        t,
        state: arr(rigid),
        desired: arr(&desired.x),
        error: arr(e),
        u: held.u,
        u_d: arr(&desired.u),
        u_o: held.u_o,
        u_a: held.u_a,
        thrusts: held.thrusts,
        tilt,
        value: held.value,
        cost_integral: stats.cost_integral,
        ua_energy: stats.ua_energy,
        measured: if with_measured { held.measured } else { None },
    };

    watch.start();
    'periods: for k in 0..=n {
        let t = k as f64 * dt;
        let desired = match sim.reference.desired(t) {
            Ok(d) => d,
            Err(e) => {
                status = SimStatus::Diverged {
                    t,
                    check: DivergenceCheck::Reference {
                        message: e.to_string(),
                    },
                    state: arr(&s),
                };
                break;
            }
        };
        let rigid = state::rigid(&s);
        let e = error(&rigid, &desired);
        let qe: f64 = (0..12).map(|i| q[i] * e[i] * e[i]).sum();
        if k > 0 {
            // Q over the period just flown, trapezoid rule.
            stats.cost_integral += 0.5 * dt * (q_prev + qe);
        }
        q_prev = qe;
        stats.sim_time = t;
        let tilt = divergence::tilt(&rigid);
        if tilt.is_finite() {
            stats.max_tilt = stats.max_tilt.max(tilt);
        }
        watch.lap(Part::Reference);
        if let Some(check) = divergence::check(&cfg.divergence, &rigid, &e) {
            let r = row(t, &rigid, &desired, &e, &held, &stats, tilt);
            obs.call(|o| o.sample(&r));
            log.rows.push(r);
            status = SimStatus::Diverged {
                t,
                check,
                state: arr(&s),
            };
            break;
        }
        let descent = rigid[state::VEL + 2];
        if cfg.ground.below(rigid[state::POS + 2]) && descent > cfg.touchdown_speed {
            let r = row(t, &rigid, &desired, &e, &held, &stats, tilt);
            obs.call(|o| o.sample(&r));
            log.rows.push(r);
            status = SimStatus::Crashed {
                t,
                contact_speed: descent,
                state: arr(&s),
            };
            break;
        }
        if k == n {
            if k % dec == 0 {
                let r = row(t, &rigid, &desired, &e, &held, &stats, tilt);
                obs.call(|o| o.sample(&r));
                log.rows.push(r);
            }
            break;
        }

        // What the controller sees.
        let measured = match attack.as_mut() {
            Some(a) => {
                let (m, dropped) = a.measure(t, &rigid);
                stats.dropped_measurements += dropped as usize;
                m
            }
            None => rigid,
        };
        watch.lap(Part::Perturbation);
        watch.before_controller(controller);
        let out = controller.control(&ControlInput {
            t,
            dt,
            measured: &measured,
            desired: &desired,
        });
        watch.after_controller(controller);
        if !out.u.iter().all(|x| x.is_finite()) {
            let r = row(t, &rigid, &desired, &e, &held, &stats, tilt);
            obs.call(|o| o.sample(&r));
            log.rows.push(r);
            status = SimStatus::Diverged {
                t,
                check: DivergenceCheck::NonFiniteCommand,
                state: arr(&s),
            };
            break;
        }
        if k == 0 {
            stats.initial_value = out.value;
        }
        let u_o: Vector4<f64> = out.u - desired.u;

        // The adversary and the exogenous signals, in the map's channels.
        let trig = EulerTrig::new(&state::euler(&rigid));
        let (mut ua, missing) = adversary.input(map, &e, out.adversary.as_ref(), &trig.body_z());
        stats.missing_learned_adversary += missing as usize;
        for sig in signals.iter_mut() {
            ua += sig.sample(t);
        }
        if let Some(b) = pcfg.max_norm {
            let nrm = ua.norm();
            if nrm > b {
                ua *= b / nrm;
            }
        }
        let ua: AdversaryVector = ua;
        let (u_cmd, mut dist) = map.apply(&ua, &out.u, mass);
        if let Some(c) = &pcfg.disturbance {
            dist.accel += Vector3::from(c.accel);
            dist.torque += Vector3::from(c.torque);
        }
        if let Some(g) = gust.as_mut() {
            let wind = g.mean_wind() + g.sample();
            dist.accel += wind_acceleration(plant, &state::velocity(&rigid), &wind);
        }
        let u_cmd = if faults.is_empty() {
            u_cmd
        } else {
            faults.apply(plant, t, &u_cmd)
        };
        let act = plant.actuation(&u_cmd);
        if act.clamp.any() {
            stats.rotor_clamped_periods += 1;
        }
        let (wrench, _) = plant.actual_wrench(&s, &act);
        held = Held {
            u: arr(&out.u),
            u_o: arr(&u_o),
            u_a: arr(&ua),
            thrusts: arr(&plant.mixer().thrusts(&wrench)),
            value: out.value,
            measured: Some(arr(&measured)),
        };
        watch.lap(Part::Perturbation);
        if k % dec == 0 {
            let r = row(t, &rigid, &desired, &e, &held, &stats, tilt);
            obs.call(|o| o.sample(&r));
            log.rows.push(r);
        }
        watch.lap(Part::Logging);

        // R_s and ‖u_a‖² are constant over the period (zero-order hold): exact.
        stats.cost_integral += dt * cost.cost(&scale.from_wrench(&arr(&u_o)));
        stats.ua_energy += dt * adversary_energy(&ua, map, &scale);
        stats.periods = k + 1;

        for j in 0..sub {
            let tj = t + j as f64 * h;
            if let Err(err) = plant.step_rk4(&mut rk4, tj, &mut s, &u_cmd, &dist, h) {
                let rigid = state::rigid(&s);
                let desired = sim.reference.desired(tj).unwrap_or(desired);
                let e = error(&rigid, &desired);
                stats.sim_time = tj;
                let r = row(
                    tj,
                    &rigid,
                    &desired,
                    &e,
                    &held,
                    &stats,
                    divergence::tilt(&rigid),
                );
                obs.call(|o| o.sample(&r));
                log.rows.push(r);
                status = SimStatus::Diverged {
                    t: tj,
                    check: DivergenceCheck::from_plant(&err),
                    state: arr(&s),
                };
                break 'periods;
            }
        }
        watch.lap(Part::Plant);
    }

    obs.call(|o| o.end(&status));
    stats.wall_time = wall.elapsed().as_secs_f64();
    SimResult {
        controller: controller.name().to_string(),
        status,
        log,
        stats,
        observer_error: obs.error,
        timing: watch.timing(),
    }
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
