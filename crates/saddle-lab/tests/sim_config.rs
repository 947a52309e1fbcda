//! SimConfig: TOML round trip, documented defaults, and errors that name the field.

use saddle_lab::perturb::{
    AdversaryKind, AdversaryMap, DrydenConfig, Fault, PerturbConfig, Ramp, Signal, Window,
};
use saddle_lab::sim::{SimConfig, SimError};

fn full() -> SimConfig {
    let mut c = SimConfig {
        seed: 42,
        ..SimConfig::default()
    };
    c.perturb = PerturbConfig {
        map: AdversaryMap::ForceTorque,
        adversary: AdversaryKind::Learned,
        signals: vec![
            Signal::Sinusoid {
                amplitude: vec![0.1; 6],
                frequency_hz: 0.5,
                phase: 0.1,
            },
            Signal::BandLimitedNoise {
                std: vec![0.01; 6],
                cutoff_hz: 3.0,
            },
        ],
        max_norm: Some(2.0),
        gust: Some(DrydenConfig::default()),
        faults: vec![
            Fault::RotorLoss {
                rotor: 1,
                fraction: 0.5,
                time: 30.0,
            },
            Fault::SensorDropout {
                start: 5.0,
                end: 6.0,
            },
        ],
        ..Default::default()
    };
    c.perturb.measurement.ramps.push(Ramp {
        start: 1.0,
        end: None,
        rate: [0.01; 12],
    });
    c.perturb.measurement.dropouts.push(Window {
        start: 2.0,
        end: 3.0,
    });
    c
}

#[test]
fn toml_round_trip_and_defaults() {
    let c = full();
    c.validate().unwrap();
    let text = toml::to_string(&c).unwrap();
    let back: SimConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, c);
    // An empty file is the documented defaults.
    let d: SimConfig = toml::from_str("").unwrap();
    assert_eq!(d, SimConfig::default());
    assert_eq!(
        (d.duration, d.control_period, d.plant_step),
        (100.0, 2e-3, 1e-3)
    );
    assert_eq!(
        (d.log.rate_hz, d.metrics_window, d.cost.gamma),
        (100.0, 30.0, 4.0)
    );
    // A tagged adversary from a hand-written file.
    let c: SimConfig = toml::from_str(
        "duration = 10.0\n[perturb.adversary]\nkind = \"learned\"\n\
         [[perturb.signals]]\nkind = \"step\"\namplitude = [1.0, 0.0, 0.0, 0.0]\ntime = 2.0\n",
    )
    .unwrap();
    assert_eq!(c.perturb.adversary, AdversaryKind::Learned);
    c.validate().unwrap();
}

#[test]
fn unknown_keys_are_errors_naming_the_key() {
    for (text, key) in [
        ("durtion = 3.0", "durtion"),
        ("[divergence]\nspeeed = 3.0", "speeed"),
        (
            "[[perturb.signals]]\nkind = \"step\"\namplitude = [1.0]\ntime = 0.0\nextra = 1",
            "extra",
        ),
        ("[perturb.adversary]\nkind = \"gare\"", "gare"),
    ] {
        let err = toml::from_str::<SimConfig>(text).unwrap_err().to_string();
        assert!(err.contains(key), "{text:?}: {err}");
    }
}

fn field_of(c: &SimConfig) -> String {
    match c.validate() {
        Err(SimError::Config(e)) => e.field.into_owned(),
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn validate_names_the_field() {
    type Edit = Box<dyn Fn(&mut SimConfig)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|c| c.duration = -1.0), "duration"),
        (Box::new(|c| c.control_period = f64::NAN), "control_period"),
        (Box::new(|c| c.plant_step = 3e-3), "plant_step"),
        (Box::new(|c| c.plant_step = 0.7e-3), "plant_step"),
        (Box::new(|c| c.log.rate_hz = 50.0), "log.rate_hz"),
        (Box::new(|c| c.log.rate_hz = 300.0), "log.rate_hz"),
        (
            Box::new(|c| c.initial.position[1] = f64::INFINITY),
            "initial.position[1]",
        ),
        (Box::new(|c| c.divergence.speed = 0.0), "divergence.speed"),
        (Box::new(|c| c.cost.r[2] = 0.0), "cost.r[2]"),
        (Box::new(|c| c.cost.gamma = -4.0), "cost.gamma"),
        (Box::new(|c| c.metrics_window = 0.0), "metrics_window"),
        (
            Box::new(|c| {
                c.perturb.signals.push(Signal::Step {
                    amplitude: vec![1.0; 6],
                    time: 0.0,
                })
            }),
            "perturb.signals[0].amplitude",
        ),
        (
            Box::new(|c| {
                c.perturb.adversary = AdversaryKind::WorstCaseGare {
                    p: vec![vec![0.0; 12]; 11],
                    gamma: 4.0,
                }
            }),
            "perturb.adversary.p",
        ),
        (
            Box::new(|c| {
                let mut p = vec![vec![0.0; 12]; 12];
                p[3][1] = 1.0;
                c.perturb.adversary = AdversaryKind::WorstCaseGare { p, gamma: 4.0 }
            }),
            "perturb.adversary.p[3][1]",
        ),
        (
            Box::new(|c| {
                c.perturb.faults.push(Fault::StuckRotor {
                    rotor: 5,
                    time: 1.0,
                })
            }),
            "perturb.faults[0].rotor",
        ),
        (
            Box::new(|c| {
                c.perturb.faults.push(Fault::RotorLoss {
                    rotor: 1,
                    fraction: 1.5,
                    time: 1.0,
                })
            }),
            "perturb.faults[0].fraction",
        ),
        (
            Box::new(|c| {
                c.perturb.faults.push(Fault::RotorLoss {
                    rotor: 1,
                    fraction: 0.5,
                    time: 500.0,
                })
            }),
            "perturb.faults[0].time",
        ),
        (
            Box::new(|c| c.perturb.measurement.dropout_probability = 1.0),
            "perturb.measurement.dropout_probability",
        ),
        (
            Box::new(|c| {
                c.perturb.measurement.dropouts.push(Window {
                    start: 3.0,
                    end: 2.0,
                })
            }),
            "perturb.measurement.dropouts[0].end",
        ),
        (
            Box::new(|c| c.perturb.measurement.noise.velocity = -0.1),
            "perturb.measurement.noise.velocity",
        ),
        (
            Box::new(|c| {
                c.perturb.gust = Some(DrydenConfig {
                    airspeed: 0.0,
                    ..Default::default()
                })
            }),
            "perturb.gust.airspeed",
        ),
        (
            Box::new(|c| c.perturb.max_norm = Some(0.0)),
            "perturb.max_norm",
        ),
    ];
    for (i, (edit, field)) in cases.iter().enumerate() {
        let mut c = SimConfig::default();
        edit(&mut c);
        assert_eq!(field_of(&c), *field, "case {i}");
        let msg = c.validate().unwrap_err().to_string();
        assert!(msg.contains(field), "case {i}: {msg}");
    }
}

#[test]
fn worst_case_gare_from_a_matrix_is_validated() {
    let p = nalgebra::DMatrix::<f64>::identity(12, 12);
    let k = AdversaryKind::worst_case_gare(&p, 4.0).unwrap();
    assert_eq!(
        k.p_matrix().unwrap().0,
        nalgebra::SMatrix::<f64, 12, 12>::identity()
    );
    let bad = nalgebra::DMatrix::<f64>::identity(3, 3);
    let err = AdversaryKind::worst_case_gare(&bad, 4.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("adversary.p"), "{err}");
    assert!(AdversaryKind::worst_case_gare(&p, 0.0).is_err());
}

#[test]
fn a_sim_can_be_shared_across_threads() {
    // Sweeps run one Sim per scenario on rayon's pool and send results back.
    fn send_sync<T: Send + Sync>() {}
    fn send<T: Send>() {}
    send_sync::<saddle_lab::sim::Sim<saddle_quad::reference::AnyReference>>();
    send_sync::<SimConfig>();
    send::<saddle_lab::sim::SimResult>();
}
