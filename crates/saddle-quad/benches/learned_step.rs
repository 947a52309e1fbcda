//! One `LearnedController::control` call on the paper's circle (default policy-iteration
//! configuration, 78-term critic, 234-point stack), in three flavours:
//! - `steady`: a period with neither stack admission nor LS update (most periods: at 500 Hz
//!   control, 0.1 s stack and LS periods, 49 of 50 calls);
//! - `with_ls_update`: a period that also recomputes the least-squares target (234 stack
//!   points re-evaluated, the fit solved by conjugate gradients on the last Cholesky factor
//!   or refactored), no stack offer;
//! - `with_ls_update_and_offer`: both the LS update and a stack offer into the full stack
//!   (the exact Chowdhary-Johnson scan), each call at a different state of a seeded cloud
//!   inside the sample box, so the offers are new points as in flight (the same state
//!   offered again and again would fill the stack with copies and hold the critic);
//! - `steady_network_critic`: the steady call with the network critic (quadratic plus a
//!   seeded, frozen 12-32-32 tanh network's 32 units, 110 weights);
//! - `steady_network_critic_saturated_kinematic_value`: the same network critic in the global
//!   study's saturated coordinates with a kinematic value term after it (111 weights), the
//!   critic that study flies (measured 3.39 µs against 2.54 µs without either and 0.76 µs for
//!   the quadratic critic, one run);
//! - `steady_network_critic_huber_saturated_unactuated_value`: the global study's flown deep
//!   critic, the network in those coordinates with the unactuated value term after it, in
//!   the game with a saturating position cost;
//! - `frozen`: the policy alone (learning stopped).
//!
//! Run with `cargo bench -p saddle-quad --bench learned_step`. Measured (release, 2-core
//! machine, load about 1-2): steady 1.5 µs, with_ls_update 0.12 ms, frozen 0.91 µs;
//! with_ls_update_and_offer in the README's performance section. The steady call evaluates the
//! policies, the plant model and the probe once (the inputs at `t`) and the least-squares
//! weight flow at the four RK4 stages. `examples/learned_steady.rs` is a driver for
//! `perf record` of the steady call.

use std::hint::black_box;

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use saddle_core::basis::{
    kinematic_coefficients, KinematicValue, NetworkDims, QuadraticNetworkBasis,
    QUADROTOR_INPUT_SCALES,
};
use saddle_core::learner::InitialWeights;
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::learned::{
    CriticBasis, LearnedController, LearnedGame, LearnedSettings, NetworkCritic,
};
use saddle_quad::controllers::position_cost::PositionCost;
use saddle_quad::dynamics::state::RigidState;
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{Desired, FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;
use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

/// The steady call of `ctl`: one call at t = 0 first, so that its admission and LS update
/// are done; then every call in the loop runs at the same t (no admission / LS update is
/// due within the period).
fn bench_steady(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    ctl: &mut LearnedController<'_>,
    s: &RigidState,
    d: &Desired,
    dt: f64,
) {
    let _ = ctl.control(&ControlInput {
        t: 0.0,
        dt,
        measured: s,
        desired: d,
    });
    group.bench_function(name, |b| {
        b.iter(|| {
            black_box(ctl.control(&ControlInput {
                t: 0.05,
                dt,
                measured: black_box(s),
                desired: d,
            }))
        })
    });
}

fn bench(c: &mut Criterion) {
    let plant = Plant::bebop2();
    let v = *plant.vehicle();
    let ff = FeedForward::new(
        Circle::paper(),
        FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
            .unwrap()
            .with_drag(&v.drag)
            .unwrap(),
    );
    let mut settings = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0);
    settings.learner.init = InitialWeights::Uniform01;
    let game = LearnedGame::new(plant, &settings).unwrap();
    let d = ff.desired(3.0).unwrap();
    let mut s = d.x;
    s[0] += 0.02;
    s[4] += 0.005;
    let dt = 2e-3;

    let mut group = c.benchmark_group("learned_control");
    let mut ctl = LearnedController::new(&game, settings.clone()).unwrap();
    bench_steady(&mut group, "steady", &mut ctl, &s, &d, dt);
    let mut quiet = settings.clone();
    // A box no state is inside: no trajectory point is offered to the stack.
    quiet.sample_box = [1e-300; 12];
    let mut ctl = LearnedController::new(&game, quiet).unwrap();
    let mut t = 0.0;
    group.bench_function("with_ls_update", |b| {
        b.iter(|| {
            t += 0.1;
            black_box(ctl.control(&ControlInput {
                t,
                dt,
                measured: black_box(&s),
                desired: &d,
            }))
        })
    });
    let mut ctl = LearnedController::new(&game, settings.clone()).unwrap();
    let mut t = 0.0;
    // States inside the default sample box (a few cm, cm/s and mrad around the reference),
    // from a fixed linear congruential sequence.
    let mut v: u64 = 7;
    let cloud: Vec<_> = (0..256)
        .map(|_| {
            let mut x = d.x;
            for i in 0..12 {
                v = v
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = ((v >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                x[i] += 0.5 * settings.sample_box[i] * u;
            }
            x
        })
        .collect();
    let mut k = 0;
    group.bench_function("with_ls_update_and_offer", |b| {
        b.iter(|| {
            // Each call is 0.1 s later: an LS update and a stack offer are due every call.
            t += 0.1;
            k = (k + 1) % cloud.len();
            black_box(ctl.control(&ControlInput {
                t,
                dt,
                measured: black_box(&cloud[k]),
                desired: &d,
            }))
        })
    });
    let diag = ctl.stack_diagnostics();
    println!(
        "with_ls_update_and_offer: {} of {} offers admitted, {} updates held, condition {:.2e}",
        diag.trajectory_admitted, diag.trajectory_offered, diag.held_updates, diag.condition
    );
    // The same steady call with the network critic (78 quadratic weights plus the 32 units
    // of a seeded 12-32-32 tanh network), beside the quadratic one in this process.
    let dims = NetworkDims {
        n: 12,
        h1: 32,
        h2: 32,
    };
    let net = QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, 7).unwrap();
    let mut deep = settings.clone();
    deep.learner.init = InitialWeights::Uniform01;
    deep.learner.stack.capacity = Some(3 * (78 + dims.h2));
    deep.critic = CriticBasis::Network(NetworkCritic {
        dims,
        input_scales: QUADROTOR_INPUT_SCALES.to_vec(),
        theta: net.params().to_vec(),
    });
    let deep_game = LearnedGame::new(plant, &deep).unwrap();
    let mut ctl = LearnedController::new(&deep_game, deep.clone()).unwrap();
    bench_steady(&mut group, "steady_network_critic", &mut ctl, &s, &d, dt);
    // The network critic in the global study's saturated coordinates with a kinematic value
    // term after it (the study's flown critic; the term's coefficients are of the shipped
    // file's size, their values do not change the cost).
    let inf = f64::INFINITY;
    let mut kv = deep.clone();
    kv.critic_saturation = Some([1.0, 1.0, 5.0, inf, inf, inf, 1.0, 1.0, 3.0, inf, inf, inf]);
    let mut c = vec![0.01; kinematic_coefficients(6)];
    c[0] = 7.7;
    kv.critic_kinematic_value = Some(
        KinematicValue::new(
            12,
            &[25.0, 25.0, 25.0, core::f64::consts::PI, 0.63, 0.63],
            3,
            0.04,
            &c,
        )
        .unwrap(),
    );
    kv.learner.stack.capacity = Some(3 * (78 + dims.h2 + 1));
    let kv_game = LearnedGame::new(plant, &kv).unwrap();
    let kv_settings = kv.clone();
    let mut ctl = LearnedController::new(&kv_game, kv).unwrap();
    bench_steady(
        &mut group,
        "steady_network_critic_saturated_kinematic_value",
        &mut ctl,
        &s,
        &d,
        dt,
    );
    // The global study's flown deep critic: the network in the same coordinates with the
    // unactuated value term after it, in the game with the saturating position cost (the
    // shipped file's widths and term size; the coefficients' values do not change the cost).
    let mut ua = kv_settings;
    ua.critic_kinematic_value = None;
    ua.position_cost = PositionCost::new([0.5, 0.5, 2.5]).unwrap();
    let mut c = vec![0.01; UNACTUATED_FEATURES];
    c[0] = 1.0;
    ua.critic_unactuated_value = Some(
        UnactuatedValue::new(
            core::f64::consts::FRAC_PI_8,
            &[25.0, 25.0, 25.0, core::f64::consts::PI, 0.63, 0.63],
            0.04,
            25.0,
            &c,
        )
        .unwrap(),
    );
    let ua_game = LearnedGame::new(plant, &ua).unwrap();
    let mut ctl = LearnedController::new(&ua_game, ua).unwrap();
    bench_steady(
        &mut group,
        "steady_network_critic_huber_saturated_unactuated_value",
        &mut ctl,
        &s,
        &d,
        dt,
    );
    let mut ctl = LearnedController::new(&game, settings).unwrap();
    ctl.freeze();
    group.bench_function("frozen", |b| {
        b.iter(|| {
            black_box(ctl.control(&ControlInput {
                t: 1.0,
                dt,
                measured: black_box(&s),
                desired: &d,
            }))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
