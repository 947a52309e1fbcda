//! Profiling driver for the learned controller's steady control call (the `steady` case of
//! `benches/learned_step.rs`): `calls` calls at a fixed time, reported as the fastest of 100
//! batches (robust to a shared machine) and the mean. For `perf record -g`:
//!
//! ```text
//! cargo run --release -p saddle-quad --example learned_steady -- 100000
//! cargo run --release -p saddle-quad --example learned_steady -- 100000 network
//! ```
//!
//! With `network` the critic is the quadratic basis plus a seeded, frozen 12-32-32 tanh
//! network (the `steady_network_critic` bench case).

use std::hint::black_box;
use std::time::Instant;

use saddle_core::learner::InitialWeights;
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::learned::{LearnedController, LearnedGame, LearnedSettings};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;

fn main() {
    let calls: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100_000);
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
    if std::env::args().nth(2).as_deref() == Some("network") {
        use saddle_core::basis::{NetworkDims, QuadraticNetworkBasis, QUADROTOR_INPUT_SCALES};
        use saddle_quad::controllers::learned::{CriticBasis, NetworkCritic};
        let dims = NetworkDims {
            n: 12,
            h1: 32,
            h2: 32,
        };
        let net = QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, 7).unwrap();
        settings.learner.stack.capacity = Some(3 * (78 + dims.h2));
        settings.critic = CriticBasis::Network(NetworkCritic {
            dims,
            input_scales: QUADROTOR_INPUT_SCALES.to_vec(),
            theta: net.params().to_vec(),
        });
    }
    let game = LearnedGame::new(plant, &settings).unwrap();
    let d = ff.desired(3.0).unwrap();
    let mut s = d.x;
    s[0] += 0.02;
    s[4] += 0.005;
    let dt = 2e-3;
    let mut ctl = LearnedController::new(&game, settings).unwrap();
    let input = |t| ControlInput {
        t,
        dt,
        measured: &s,
        desired: &d,
    };
    let _ = ctl.control(&input(0.0));
    let batches = 100;
    let per = (calls / batches).max(1);
    let (mut best, mut total) = (f64::INFINITY, 0.0);
    for _ in 0..batches {
        let start = Instant::now();
        for _ in 0..per {
            black_box(ctl.control(black_box(&input(0.05))));
        }
        let el = start.elapsed().as_secs_f64() / per as f64;
        best = best.min(el);
        total += el;
    }
    println!(
        "steady control: best batch {:.3} us/call, mean {:.3} us/call ({} calls)",
        best * 1e6,
        total / batches as f64 * 1e6,
        per * batches
    );
}
