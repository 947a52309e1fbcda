//! The loop allocates only at set-up: a run of 5 s makes exactly as many heap allocations as
//! a run of 0.5 s, with every perturbation on and the CSV observer attached (the log is
//! pre-sized, the CSV writer formats fields straight into its buffer). A flight stepped
//! from outside without a log (`sim::Stepper`) allocates nothing at all after its set-up.
//!
//! This binary holds a single test so no other test allocates concurrently.

mod common;

use common::{hover_sim, Pd};
use saddle_lab::perturb::{
    AdversaryKind, DrydenConfig, Fault, GroupLevels, MeasurementConfig, PerturbConfig, Signal,
};
use saddle_lab::sim::{CsvWriter, SimConfig, SimStatus, Stepper};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn config(duration: f64) -> SimConfig {
    let mut p = vec![vec![0.0; 12]; 12];
    for (i, row) in p.iter_mut().enumerate() {
        row[i] = 1e-3;
    }
    SimConfig {
        duration,
        perturb: PerturbConfig {
            adversary: AdversaryKind::WorstCaseGare { p, gamma: 4.0 },
            signals: vec![
                Signal::BandLimitedNoise {
                    std: vec![0.01; 4],
                    cutoff_hz: 2.0,
                },
                Signal::Sinusoid {
                    amplitude: vec![0.01, 0.0, 0.0, 0.0],
                    frequency_hz: 1.0,
                    phase: 0.0,
                },
            ],
            max_norm: Some(0.5),
            gust: Some(DrydenConfig::default()),
            measurement: MeasurementConfig {
                noise: GroupLevels {
                    position: 0.01,
                    ..Default::default()
                },
                dropout_probability: 0.01,
                ..Default::default()
            },
            faults: vec![Fault::RotorLoss {
                rotor: 3,
                fraction: 0.1,
                time: 0.2,
            }],
            ..Default::default()
        },
        ..SimConfig::default()
    }
}

fn allocations(duration: f64) -> usize {
    let sim = hover_sim(config(duration));
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let mut csv = CsvWriter::new(std::io::sink(), false);
    let region = Region::new(GLOBAL);
    let r = sim.run_observed(&mut pd, &mut csv);
    let stats = region.change();
    assert_eq!(r.status, SimStatus::Completed);
    assert!(r.observer_error.is_none());
    stats.allocations + stats.reallocations
}

fn run_allocations_do_not_grow_with_duration() {
    // The counting allocator is global and libtest's main thread may allocate at any moment
    // (a few allocations seen once in a while); the minimum over repeats excludes it.
    let min_of = |d: f64| (0..3).map(|_| allocations(d)).min().unwrap();
    let short = min_of(0.5);
    let long = min_of(5.0);
    assert_eq!(short, long, "per-period allocations: {short} vs {long}");
}

fn stepped_periods_allocate_nothing() {
    let sim = hover_sim(config(2.0));
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let counts = (0..3)
        .map(|_| {
            let mut stepper = Stepper::new(sim.clone(), false);
            let region = Region::new(GLOBAL);
            let mut periods = 0;
            while stepper.observe() {
                stepper.act(&mut pd);
                periods += 1;
            }
            let stats = region.change();
            assert_eq!(stepper.status(), Some(&SimStatus::Completed));
            assert_eq!(periods, 1000);
            stats.allocations + stats.reallocations
        })
        .min()
        .unwrap();
    assert_eq!(counts, 0, "allocations over 1000 stepped periods");
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    run_allocations_do_not_grow_with_duration();
    println!("sim_alloc: run_allocations_do_not_grow_with_duration ok");
    stepped_periods_allocate_nothing();
    println!("sim_alloc: stepped_periods_allocate_nothing ok");
}
