//! `LearnedController::control` never touches the heap: a counting global allocator sees
//! zero allocations over many periods that include stack admissions and replacements,
//! least-squares target updates, exploration, and the frozen policy; for the default
//! (policy-iteration) and the paper-literal configurations, the default with integral
//! action, and the default with the network critic and the tilt barrier.
//!
//! This binary holds a single test so no other test allocates concurrently. The initial
//! weights here are U[0,1] (the warm start needs a Riccati solver, in saddle-lab):
//! allocation does not depend on convergence.

use saddle_core::basis::{NetworkDims, QuadraticNetworkBasis, QUADROTOR_INPUT_SCALES};
use saddle_core::learner::InitialWeights;
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::learned::{
    CriticBasis, IntegralAction, LearnedController, LearnedGame, LearnedSettings, NetworkCritic,
    TiltBarrier,
};
use saddle_quad::dynamics::{state, Plant};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn control_does_not_allocate() {
    let plant = Plant::bebop2();
    let v = *plant.vehicle();
    let ff = FeedForward::new(
        Circle::paper(),
        FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
            .unwrap()
            .with_drag(&v.drag)
            .unwrap(),
    );
    let mut pi = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0);
    pi.learner.init = InitialWeights::Uniform01;
    // A small stack so replacement is exercised, and every trajectory point offered.
    pi.learner.stack.capacity = Some(90);
    pi.learner.stack.off_trajectory.as_mut().unwrap().count = Some(85);
    pi.sample_box = [f64::INFINITY; 12];
    // Integral action (15 states, 120 weights). ξ grows by dt·e ≈ 4e-5 m s per call here,
    // so it stays inside its 0.05 sample box and every trajectory point is offered.
    let mut int = LearnedSettings::policy_iteration(vec![0.0; 120], 0.0)
        .with_integral(IntegralAction::default());
    int.learner.init = InitialWeights::Uniform01;
    int.learner.stack.capacity = Some(130);
    int.learner.stack.off_trajectory.as_mut().unwrap().count = Some(125);
    int.sample_box = [f64::INFINITY; 12];
    // The network critic (78 + 16 weights on a 12-16-16 network; the sizes do not change
    // where buffers live).
    let dims = NetworkDims {
        n: 12,
        h1: 16,
        h2: 16,
    };
    let net = QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, 3).unwrap();
    let mut deep = LearnedSettings::policy_iteration(vec![0.0; 94], 0.0);
    deep.learner.init = InitialWeights::Uniform01;
    // With the tilt barrier in Q, the game a pre-trained critic solves.
    deep.tilt_barrier = Some(TiltBarrier {
        rho: 10.0,
        limit: DEFAULT_MAX_TILT,
    });
    deep.learner.stack.capacity = Some(105);
    deep.learner.stack.off_trajectory.as_mut().unwrap().count = Some(100);
    deep.sample_box = [f64::INFINITY; 12];
    deep.critic = CriticBasis::Network(NetworkCritic {
        dims,
        input_scales: QUADROTOR_INPUT_SCALES.to_vec(),
        theta: net.params().to_vec(),
    });
    // The integral variant flies fewer calls (its 120-term stack replacements are the costly
    // part in a debug build); 120 still span stack admissions, replacements, LS updates
    // (every 0.1 s = 2 calls here) and the frozen policy.
    for (settings, calls) in [
        (pi, 400),
        (LearnedSettings::paper(), 400),
        (int, 120),
        (deep, 120),
    ] {
        let game = LearnedGame::new(plant, &settings).unwrap();
        let mut ctl = LearnedController::new(&game, settings).unwrap();
        let dt = 2e-3;
        let region = Region::new(GLOBAL);
        for k in 0..calls {
            let t = k as f64 * 0.05;
            let d = ff.desired(t).unwrap();
            // A measured state wandering around the reference.
            let mut s = d.x;
            for i in 0..12 {
                s[i] += 0.02 * ((i as f64 + 1.0) * 0.7 * t).sin();
            }
            s[state::PSI] += 0.01;
            if k == calls * 3 / 4 {
                ctl.freeze();
            }
            let out = ctl.control(&ControlInput {
                t,
                dt,
                measured: &s,
                desired: &d,
            });
            std::hint::black_box(out);
        }
        let change = region.change();
        assert_eq!(change.allocations + change.reallocations, 0);
        assert!(ctl.stack_diagnostics().trajectory_offered > 0);
    }
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    control_does_not_allocate();
    println!("error_system_learned_alloc: control_does_not_allocate ok");
}
