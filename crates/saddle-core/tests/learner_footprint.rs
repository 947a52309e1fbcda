//! `learner::footprint` bounds the heap a learner really takes: for each case, the peak of
//! live heap bytes while the learner is built and run is at most the footprint, and the
//! footprint is at most 1.5x that peak plus 96 KiB.
//!
//! The factor is the slack the footprint allows itself on purpose (per-point scratch and the
//! integrator's stages are counted generously); the 96 KiB is its fixed allowance for small
//! buffers, which dominates only the smallest problems. A buffer added to the learner without
//! being counted makes the first inequality fail; a term counted twice, the second.
//!
//! This binary runs its cases one after another without the libtest harness
//! (`harness = false`), so that no other thread allocates while a peak is measured.

use peakmem_alloc::{PeakMemAlloc, PeakMemAllocTrait, INSTRUMENTED_SYSTEM};
use std::alloc::System;

use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    footprint, CriticLaw, LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState,
    RunConfig, Sizes,
};
use saddle_core::math::DMatrix;
use saddle_core::saturation::{SaturatedCost, Saturation};
use saddle_core::system::LinearSystem;

#[global_allocator]
static GLOBAL: &PeakMemAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Peak live heap bytes above the level at entry while `f` runs.
fn peak_of(f: impl FnOnce()) -> usize {
    GLOBAL.reset_peak_memory();
    f();
    GLOBAL.get_peak_memory()
}

/// A stable `n`-state game with `m` operator and `p` adversary inputs: `A = -I` plus a
/// small coupling, so that every run stays finite over its short horizon.
fn system(n: usize, m: usize, p: usize) -> LinearSystem {
    let a = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            -1.0
        } else {
            0.1 * (((i * 7 + j * 3) % 5) as f64 - 2.0) / n as f64
        }
    });
    let b = DMatrix::from_fn(n, m, |i, j| if i % m == j { 1.0 } else { 0.0 });
    let d = DMatrix::from_fn(n, p, |i, j| if (i + 1) % p.max(1) == j { 0.5 } else { 0.0 });
    LinearSystem { a, b, d }
}

struct Case {
    name: &'static str,
    n: usize,
    m: usize,
    p: usize,
    saturated: bool,
    cfg: LearnerConfig,
}

fn cases() -> Vec<Case> {
    let short = |critic: CriticLaw, capacity: Option<usize>, duration: f64| {
        let mut c = LearnerConfig {
            critic,
            run: RunConfig {
                step: 0.01,
                duration,
            },
            ..LearnerConfig::default()
        };
        c.stack.capacity = capacity;
        c
    };
    let ls = CriticLaw::LeastSquares { period: 0.1 };
    let mut explore = short(CriticLaw::Gradient, Some(80), 0.3);
    explore.exploration.terms = 400;
    vec![
        Case {
            name: "2 states, defaults",
            n: 2,
            m: 1,
            p: 1,
            saturated: false,
            cfg: short(ls.clone(), None, 0.5),
        },
        Case {
            name: "8 states, least squares",
            n: 8,
            m: 2,
            p: 2,
            saturated: false,
            cfg: short(ls.clone(), None, 0.5),
        },
        Case {
            name: "8 states, saturated, value iteration",
            n: 8,
            m: 2,
            p: 1,
            saturated: true,
            cfg: short(CriticLaw::ValueIteration, None, 0.3),
        },
        Case {
            name: "12 states, value iteration, stack model",
            n: 12,
            m: 3,
            p: 2,
            saturated: false,
            cfg: short(CriticLaw::ValueIteration, Some(400), 0.3),
        },
        Case {
            name: "20 states, gradient, many probing terms",
            n: 20,
            m: 2,
            p: 2,
            saturated: false,
            cfg: explore,
        },
        Case {
            name: "6 states, the paper's configuration",
            n: 6,
            m: 2,
            p: 2,
            saturated: true,
            cfg: LearnerConfig {
                run: RunConfig {
                    step: 0.01,
                    duration: 0.5,
                },
                ..LearnerConfig::paper()
            },
        },
        Case {
            name: "30 states, least squares",
            n: 30,
            m: 2,
            p: 1,
            saturated: false,
            cfg: short(ls, None, 0.25),
        },
    ]
}

fn check(case: &Case) -> Result<(), String> {
    let sys = system(case.n, case.m, case.p);
    let basis = QuadraticBasis::new(case.n);
    let q = QuadraticState(DMatrix::identity(case.n, case.n));
    let quad = QuadraticInput::scalar(case.m, 1.0).map_err(|e| e.to_string())?;
    let sat = SaturatedCost::new(
        Saturation::new(&vec![2.0; case.m]).map_err(|e| e.to_string())?,
        DMatrix::identity(case.m, case.m),
    )
    .map_err(|e| e.to_string())?;
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: if case.saturated { &sat } else { &quad },
        gamma: 5.0,
        adversary_bound: None,
    };
    let predicted = footprint(Sizes::of(&pb), &case.cfg);
    let x0 = vec![0.5; case.n];
    let mut status = None;
    let peak = peak_of(|| {
        let run = OnlineRun::new(pb, case.cfg.clone(), &x0).expect("valid configuration");
        status = Some(run.run().status);
    });
    let total = predicted.total();
    println!(
        "{:<42} peak {:>10} B, footprint {:>10} B ({:.2}x; stack {}, gram {}, cache {}, other {}), {:?}",
        case.name,
        peak,
        total,
        total as f64 / peak as f64,
        predicted.stack,
        predicted.gram,
        predicted.cache,
        predicted.other,
        status.expect("ran"),
    );
    if total < peak {
        return Err(format!(
            "{}: footprint {total} B is below the measured peak {peak} B",
            case.name
        ));
    }
    if total as f64 > 1.5 * peak as f64 + 96.0 * 1024.0 {
        return Err(format!(
            "{}: footprint {total} B is above 1.5x the measured peak {peak} B + 96 KiB",
            case.name
        ));
    }
    Ok(())
}

fn main() {
    let failures: Vec<String> = cases().iter().filter_map(|c| check(c).err()).collect();
    if !failures.is_empty() {
        eprintln!("{}", failures.join("\n"));
        std::process::exit(1);
    }
}
