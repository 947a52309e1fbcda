//! The stepped loop and the reinforcement-learning environment against the loop they wrap:
//! driving `sim::Stepper` flies what `Sim::run` flies bit for bit, and an environment that
//! adds nothing to the scenario's controller reproduces `saddle run`'s flight, its rewards
//! summing to the game's integrand as the flight books it.

use saddle_lab::environment::{EnvError, EnvOptions, TrackingEnv, VecStepOut, VecTrackingEnv};
use saddle_lab::scenario::{self, fly, Scenario};
use saddle_lab::sim::{SimStatus, Stepper};

fn shipped(name: &str, duration: f64) -> Scenario {
    let path = scenario::shipped_dir().join(format!("{name}.toml"));
    scenario::load(&path)
        .expect("shipped scenario")
        .with_duration(duration)
        .expect("duration")
}

fn with(s: &Scenario, key: &str, value: toml::Value) -> Scenario {
    s.with_overrides(&[(key, value)]).expect("override")
}

#[test]
fn the_stepper_flies_what_run_flies_bit_for_bit() {
    // Measurement noise, a learned controller and its own adversary: every random stream
    // and the controller's state pass through the split.
    let s = shipped("paper/noise3", 1.5);
    let a = fly::stepping(&s).expect("build");
    let mut c1 = a.controller;
    let reference = a.sim.run(c1.as_mut());
    let b = fly::stepping(&s).expect("build");
    let mut c2 = b.controller;
    let mut stepper = Stepper::new(b.sim, true);
    while stepper.observe() {
        stepper.act(c2.as_mut());
    }
    let stepped = stepper.finish(c2.name());
    assert_eq!(stepped.status, reference.status);
    assert_eq!(stepped.log, reference.log);
    let (mut x, mut y) = (stepped.stats, reference.stats);
    (x.wall_time, y.wall_time) = (0.0, 0.0);
    assert_eq!(x, y);
    assert!(x.periods > 700, "{}", x.periods);
}

#[test]
fn a_residual_environment_with_zero_actions_is_the_scenario_flight() {
    let s = shipped("paper/cmp_lqr", 2.0);
    let flight = fly::fly(&s, None).expect("fly");
    let mut env = TrackingEnv::new(
        &s,
        EnvOptions {
            residual: true,
            ..Default::default()
        },
    )
    .expect("env");
    let mut obs = [0.0; 12];
    env.reset(Some(s.seed), &mut obs).expect("reset");
    let first = &flight.result.log.rows[0];
    assert_eq!(
        obs, first.error,
        "the first observation is the logged error"
    );
    let (mut total, mut steps) = (0.0, 0);
    loop {
        let out = env.step(&[0.0; 4], None, &mut obs).expect("step");
        total += out.reward;
        steps += 1;
        assert!(!out.terminated);
        if out.truncated {
            break;
        }
    }
    let st = env.stats().expect("stats");
    let fs = &flight.result.stats;
    assert_eq!(steps, fs.periods);
    assert_eq!(st.cost_integral, fs.cost_integral);
    assert_eq!(st.ua_energy, fs.ua_energy);
    assert_eq!(env.status(), Some(&SimStatus::Completed));
    let last = flight.result.log.rows.last().expect("rows");
    assert_eq!(
        obs, last.error,
        "the last observation is the logged final error"
    );
    // The rewards telescope to the flight's -(∫Q + R_s - γ²∫|u_a|²); summed one period at a
    // time they differ from the totals by rounding only (1000 terms: 1e-12 relative).
    let g2 = env.gamma() * env.gamma();
    let want = -(fs.cost_integral - g2 * fs.ua_energy);
    assert!(
        (total - want).abs() <= 1e-12 * want.abs().max(1.0),
        "{total} vs {want}"
    );
}

#[test]
fn the_agent_adversary_at_zero_is_the_scenario_without_adversary() {
    let base = shipped("paper/cmp_lqr", 1.0);
    let none = with(&base, "adversary.kind", toml::Value::String("none".into()));
    let flight = fly::fly(&none, None).expect("fly");
    let mut env = TrackingEnv::new(
        &base,
        EnvOptions {
            residual: true,
            agent_adversary: true,
            ..Default::default()
        },
    )
    .expect("env");
    assert_eq!(env.adversary_len(), 4);
    let mut obs = [0.0; 12];
    env.reset(Some(base.seed), &mut obs).expect("reset");
    while !env
        .step(&[0.0; 4], Some(&[0.0; 4]), &mut obs)
        .expect("step")
        .truncated
    {}
    let st = env.stats().expect("stats");
    assert_eq!(st.cost_integral, flight.result.stats.cost_integral);
    assert_eq!(st.ua_energy, 0.0);
    // A constant thrust push: the adversary's energy enters the reward with γ², and the
    // flight is no longer the undisturbed one.
    env.reset(Some(base.seed), &mut obs).expect("reset");
    let mut total = 0.0;
    loop {
        let out = env.step(&[0.0; 4], Some(&[0.5, 0.0, 0.0, 0.0]), &mut obs);
        let out = out.expect("step");
        total += out.reward;
        if out.truncated || out.terminated {
            break;
        }
    }
    let st = env.stats().expect("stats");
    assert!((st.ua_energy - 0.25 * 1.0).abs() < 1e-9, "{}", st.ua_energy);
    assert_ne!(st.cost_integral, flight.result.stats.cost_integral);
    let g2 = env.gamma() * env.gamma();
    assert!((total + st.cost_integral - g2 * st.ua_energy).abs() < 1e-9);
}

#[test]
fn free_actions_are_scaled_by_the_bound_and_episodes_are_seeded() {
    let s = shipped("paper/cmp_lqr", 0.5);
    let none = with(&s, "adversary.kind", toml::Value::String("none".into()));
    let opts = EnvOptions {
        observe_reference: true,
        initial_spread: [0.5, 0.2],
        ..Default::default()
    };
    let mut a = TrackingEnv::new(&none, opts).expect("env");
    let mut b = TrackingEnv::new(&none, opts).expect("env");
    let (mut oa, mut ob) = ([0.0; 24], [0.0; 24]);
    a.reset(Some(7), &mut oa).expect("reset");
    b.reset(Some(7), &mut ob).expect("reset");
    assert_eq!(oa, ob);
    b.reset(Some(8), &mut ob).expect("reset");
    assert_ne!(oa[..3], ob[..3], "another seed, another start");
    // reset(None) continues a stream seeded by the last explicit seed.
    a.reset(Some(7), &mut oa).expect("reset");
    a.reset(None, &mut oa).expect("reset");
    b.reset(Some(7), &mut ob).expect("reset");
    b.reset(None, &mut ob).expect("reset");
    assert_eq!(oa, ob);
    // The reference part of the observation is X_d, V_d at t = 0 (hover on the circle).
    assert!(oa[12..].iter().all(|x| x.is_finite()));
    // A full-thrust action is u_d + ū on the thrust channel.
    a.step(&[1.0, 0.0, 0.0, 0.0], None, &mut oa).expect("step");
    let (u, _) = a.last_inputs().expect("held");
    let bound = a.input_bound();
    let s0 = a.stats().expect("stats");
    assert!(s0.periods == 1);
    assert!(u[0] > bound[0], "{u:?} {bound:?}");
    // Actions beyond 1 are clipped: the same command as 1.
    b.reset(None, &mut ob).expect("reset");
    let mut c = TrackingEnv::new(&none, opts).expect("env");
    let mut oc = [0.0; 24];
    c.reset(Some(a.episode_seed()), &mut oc).expect("reset");
    c.step(&[5.0, 0.0, 0.0, 0.0], None, &mut oc).expect("step");
    assert_eq!(c.last_inputs(), a.last_inputs());
}

#[test]
fn bad_calls_are_typed_errors_naming_the_argument() {
    let s = shipped("paper/cmp_lqr", 0.2);
    let mut env = TrackingEnv::new(&s, EnvOptions::default()).expect("env");
    let mut obs = [0.0; 12];
    assert!(matches!(
        env.step(&[0.0; 4], None, &mut obs),
        Err(EnvError::NeedsReset)
    ));
    env.reset(None, &mut obs).expect("reset");
    let e = env.step(&[0.0; 3], None, &mut obs).unwrap_err();
    assert!(e.to_string().starts_with("action:"), "{e}");
    let e = env
        .step(&[0.0, f64::NAN, 0.0, 0.0], None, &mut obs)
        .unwrap_err();
    assert!(e.to_string().starts_with("action[1]:"), "{e}");
    let e = env.step(&[0.0; 4], Some(&[0.0; 4]), &mut obs).unwrap_err();
    assert!(e.to_string().starts_with("adversary:"), "{e}");
    let e = env.reset(None, &mut [0.0; 5]).unwrap_err();
    assert!(e.to_string().starts_with("obs:"), "{e}");
    let spread = EnvOptions {
        initial_spread: [-1.0, 0.0],
        ..Default::default()
    };
    let e = TrackingEnv::new(&s, spread).err().expect("refused");
    assert!(e.to_string().starts_with("initial_spread:"), "{e}");
    // The learned controller's own adversary needs the learned controller.
    let learned = shipped("paper/main", 0.2);
    let e = TrackingEnv::new(&learned, EnvOptions::default())
        .err()
        .expect("refused");
    assert!(e.to_string().starts_with("adversary.kind:"), "{e}");
}

#[test]
fn a_flipping_policy_terminates_at_the_mission_tilt_limit() {
    let s = shipped("paper/cmp_lqr", 5.0);
    let none = with(&s, "adversary.kind", toml::Value::String("none".into()));
    let mut env = TrackingEnv::new(&none, EnvOptions::default()).expect("env");
    let mut obs = [0.0; 12];
    env.reset(Some(1), &mut obs).expect("reset");
    let mut ended = None;
    for k in 0..2500 {
        // Full roll torque: the vehicle rolls past the tilt bound.
        let out = env
            .step(&[0.0, 1.0, 0.0, 0.0], None, &mut obs)
            .expect("step");
        if out.terminated || out.truncated {
            ended = Some((k, out));
            break;
        }
    }
    let (k, out) = ended.expect("the episode ended");
    assert!(out.terminated && !out.truncated);
    // The mission's 40° limit ends it, before the loop's own 80° divergence bound would.
    assert!(env.over_tilt_limit() && env.status().is_none());
    let limit = s.controller.tilt_limit_deg.to_radians();
    assert!(
        env.tilt() > limit && env.tilt() < limit + 0.05,
        "{}",
        env.tilt()
    );
    assert!(k > 10, "{k}");
    assert!(matches!(
        env.step(&[0.0; 4], None, &mut obs),
        Err(EnvError::NeedsReset)
    ));
}

#[test]
fn the_vector_environment_steps_each_copy_as_alone_and_autoresets_next_step() {
    let s = shipped("paper/cmp_lqr", 0.02);
    let opts = EnvOptions {
        residual: true,
        ..Default::default()
    };
    let n = 3;
    let mut v = VecTrackingEnv::new(&s, opts, n).expect("vec");
    let mut single = TrackingEnv::new(&s, opts).expect("env");
    let mut obs = vec![0.0; n * 12];
    v.reset(Some(40), &mut obs).expect("reset");
    let mut o1 = [0.0; 12];
    single.reset(Some(41), &mut o1).expect("reset");
    assert_eq!(&obs[12..24], &o1);
    let periods = (0.02f64 / single.control_period()).round() as usize;
    let (mut rewards, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
    let actions = vec![0.1; n * 4];
    for k in 0..periods {
        v.step(
            &actions,
            None,
            VecStepOut {
                obs: &mut obs,
                rewards: &mut rewards,
                terminated: &mut term,
                truncated: &mut trunc,
            },
        )
        .expect("step");
        let out = single.step(&[0.1; 4], None, &mut o1).expect("step");
        assert_eq!(&obs[12..24], &o1);
        assert_eq!(rewards[1], out.reward);
        assert_eq!(trunc[1], k + 1 == periods);
    }
    assert!(trunc.iter().all(|&t| t));
    // The next step resets: reward 0, no flags, the first observation of a new episode.
    v.step(
        &actions,
        None,
        VecStepOut {
            obs: &mut obs,
            rewards: &mut rewards,
            terminated: &mut term,
            truncated: &mut trunc,
        },
    )
    .expect("autoreset");
    assert!(rewards.iter().all(|&r| r == 0.0));
    assert!(!term.iter().any(|&t| t) && !trunc.iter().any(|&t| t));
    assert_eq!(v.envs()[0].time(), 0.0);
    let e = VecTrackingEnv::new(&s, opts, 0).err().expect("refused");
    assert!(e.to_string().starts_with("num_envs:"), "{e}");
}
