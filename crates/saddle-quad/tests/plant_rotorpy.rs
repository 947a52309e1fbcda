//! saddle's plant against RotorPy 3.0.0 (`Multirotor` with `aero = True` and its motor lag) on
//! open-loop rotor-speed commands: the fixtures under `tests/fixtures/rotorpy/` are written by
//! `tools/rotorpy/generate_fixtures.py` (see `tools/rotorpy/README.md`), no Python is needed
//! here.
//!
//! Frames (the script's docstring has the derivation): RotorPy's z-up world and FLU body map
//! to NED and FRD by `P = diag(1, -1, -1)` (`x_ned = P x`, `Ω_frd = P Ω_flu`,
//! `R_ned = P R P`), and RotorPy's rotors r1..r4 are saddle's 3, 4, 1, 2. The fixtures are
//! already in saddle's frames and rotor order.
//!
//! saddle flies [`PlantConfig::rotorpy`] (rotor drag, translational lift, body-frame parasitic
//! drag, motor lag; no `D1`/`D2`, no rotor inertia, which RotorPy lacks) from each fixture's
//! first row, each row's rotor speeds played for 20 ms by the open-loop controller
//! ([`OpenLoop`], zero-order hold), and is compared with every later row
//! without resetting, so errors accumulate over the 1.6 s.
//!
//! Tolerance. RotorPy integrates each 20 ms interval with DOP853 at rtol = atol = 1e-12 on its
//! quaternion state; saddle integrates its Euler-angle state with fixed-step RK4 at h = 0.1 ms.
//! Both solve the same ODE in different coordinates, so the difference is the two integration
//! errors plus the fixtures' 12 significant digits (5e-12 relative per value, the start state
//! included). Measured (`cargo test -p saddle-quad --test plant_rotorpy -- --nocapture`, with
//! `SUBSTEPS` edited): the Hummingbird hover step (5 ms motor lag, the stiffest case) differs by
//! 7.2e-10 m at h = 1 ms and 4.2e-11 m at h = 0.5 ms (RK4's h⁴: 17x), so at h = 0.1 ms saddle's
//! own error is about 1e-13 m. What is left at h = 0.1 ms, at most 1.4e-11 m in position,
//! 1.7e-11 in angles, velocities and rates and 2.6e-11 relative in rotor speed over the ten
//! fixtures, is the fixtures' rounding and RotorPy's tolerance. The tolerances `1e-10` leave a
//! factor of about four over that floor. Switching any one term off, leaving the motor lag out
//! or numbering the rotors wrongly misses them by more than five orders of magnitude (asserted
//! below), so a wrong sign of any term (twice its effect) fails too.

use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::controllers::open_loop::{Command, Interpolation, OpenLoop};
use saddle_quad::dynamics::state::{self, PlantState};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;

/// Largest position difference accepted (m); see the module docs.
const POS_TOL: f64 = 1e-10;
/// Angles (rad), velocities (m/s) and body rates (rad/s): the same floor as the position.
const STATE_TOL: f64 = 1e-10;
/// Command hold and row spacing of the fixtures (s).
const DT: f64 = 0.02;
/// saddle's RK4 substeps per row (h = 0.1 ms).
const SUBSTEPS: usize = 200;
/// Rotor speeds, relative (see the module docs).
const ROTOR_TOL: f64 = 1e-10;

struct Row {
    t: f64,
    cmd: Vector4<f64>,
    s: PlantState,
}

fn fixture(name: &str) -> Vec<Row> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/rotorpy")
        .join(format!("{name}.csv"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,cmd1,cmd2,cmd3,cmd4,x,y,z,psi,theta,phi"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 21, "{l}");
            let rigid = state::rigid_state(
                &Vector3::new(v[5], v[6], v[7]),
                &Vector3::new(v[8], v[9], v[10]),
                &Vector3::new(v[11], v[12], v[13]),
                &Vector3::new(v[14], v[15], v[16]),
            );
            Row {
                t: v[0],
                cmd: Vector4::new(v[1], v[2], v[3], v[4]),
                s: state::plant_state(&rigid, &Vector4::new(v[17], v[18], v[19], v[20])),
            }
        })
        .collect()
}

/// Largest differences over a fixture: position, Euler angles, velocity, body rates (rotor
/// speeds relative to their value).
#[derive(Debug, Clone, Copy)]
struct Mismatch {
    pos: f64,
    angle: f64,
    vel: f64,
    rate: f64,
    rotor_rel: f64,
}

impl Mismatch {
    fn rigid(&self) -> f64 {
        self.angle.max(self.vel).max(self.rate)
    }
}

/// Flies the fixture's commands through `plant`, played by the open-loop controller (rotor
/// speeds, zero-order hold; permuted by `order`: saddle rotor `i` gets the fixture's command
/// `order[i]`), and returns the largest differences.
fn fly(rows: &[Row], plant: &Plant, order: [usize; 4]) -> Mismatch {
    let table: Vec<[f64; 5]> = rows[..rows.len() - 1]
        .iter()
        .map(|r| {
            [
                r.t,
                r.cmd[order[0]],
                r.cmd[order[1]],
                r.cmd[order[2]],
                r.cmd[order[3]],
            ]
        })
        .collect();
    let player = OpenLoop::new(
        plant.vehicle(),
        Command::RotorSpeeds,
        Interpolation::Hold,
        &table,
    )
    .unwrap();
    let mut s = rows[0].s;
    let mut rk4 = Rk4::new(&s);
    let h = DT / SUBSTEPS as f64;
    let mut m = Mismatch {
        pos: 0.0,
        angle: 0.0,
        vel: 0.0,
        rate: 0.0,
        rotor_rel: 0.0,
    };
    for k in 0..rows.len() - 1 {
        let u = player.wrench_at(rows[k].t);
        for j in 0..SUBSTEPS {
            let t = rows[k].t + j as f64 * h;
            plant
                .step_rk4(&mut rk4, t, &mut s, &u, &Disturbance::none(), h)
                .unwrap();
        }
        let r = &rows[k + 1].s;
        let d = s - r;
        let block = |off: usize| d.fixed_rows::<3>(off).amax();
        m.pos = m.pos.max(block(state::POS));
        m.angle = m.angle.max(block(state::EULER));
        m.vel = m.vel.max(block(state::VEL));
        m.rate = m.rate.max(block(state::OMEGA));
        let rel = d.fixed_rows::<4>(state::ROTOR).amax() / r.fixed_rows::<4>(state::ROTOR).amax();
        m.rotor_rel = m.rotor_rel.max(rel);
    }
    m
}

const SEQUENCES: [&str; 5] = [
    "hover_step",
    "roll_pulse",
    "pitch_pulse",
    "yaw_pulse",
    "mixed_sines",
];
const SADDLE_ORDER: [usize; 4] = [0, 1, 2, 3];

fn vehicles() -> [(&'static str, Vehicle); 2] {
    [
        ("hummingbird", Vehicle::hummingbird()),
        ("crazyflie", Vehicle::crazyflie()),
    ]
}

/// Every fixture agrees with saddle's plant to integration error.
#[test]
fn saddle_flies_rotorpys_trajectories() {
    for (veh_name, veh) in vehicles() {
        let plant = Plant::new(veh, PlantConfig::rotorpy()).unwrap();
        for seq in SEQUENCES {
            let rows = fixture(&format!("{veh_name}_{seq}"));
            assert_eq!(rows.len(), 81);
            let m = fly(&rows, &plant, SADDLE_ORDER);
            println!("{veh_name}_{seq}: {m:?}");
            assert!(m.pos < POS_TOL, "{veh_name}_{seq}: {m:?}");
            assert!(m.rigid() < STATE_TOL, "{veh_name}_{seq}: {m:?}");
            assert!(m.rotor_rel < ROTOR_TOL, "{veh_name}_{seq}: {m:?}");
        }
    }
}

/// The mismatch of a plant without one term, or with the rotors in the wrong order, exceeds the
/// tolerance by more than five orders of magnitude on the fixtures where the term acts: each
/// term (and its sign) is pinned by the agreement above.
#[test]
fn each_term_and_the_rotor_order_matter() {
    let full = PlantConfig::rotorpy();
    let variants: [(&str, PlantConfig); 4] = [
        (
            "rotor_drag off",
            PlantConfig {
                rotor_drag: false,
                ..full
            },
        ),
        (
            "translational_lift off",
            PlantConfig {
                translational_lift: false,
                ..full
            },
        ),
        (
            "body_drag off",
            PlantConfig {
                body_drag: false,
                ..full
            },
        ),
        (
            "motor_lag off",
            PlantConfig {
                motor_lag: false,
                ..full
            },
        ),
    ];
    // (vehicle, fixture, variant): the Crazyflie has no lift or parasitic drag in RotorPy.
    let cases = [
        ("hummingbird", "mixed_sines", 0),
        ("hummingbird", "roll_pulse", 1),
        ("hummingbird", "pitch_pulse", 2),
        ("hummingbird", "yaw_pulse", 3),
        ("crazyflie", "roll_pulse", 0),
        ("crazyflie", "hover_step", 0),
        ("crazyflie", "mixed_sines", 3),
    ];
    for (veh_name, seq, v) in cases {
        let veh = Vehicle::preset(veh_name).unwrap();
        let (what, cfg) = variants[v];
        let rows = fixture(&format!("{veh_name}_{seq}"));
        let m = fly(&rows, &Plant::new(veh, cfg).unwrap(), SADDLE_ORDER);
        println!("{veh_name}_{seq} with {what}: {m:?}");
        assert!(m.pos > 1e5 * POS_TOL, "{veh_name}_{seq} with {what}: {m:?}");
    }
    // Two wrong numberings: RotorPy's own order (r1..r4 as saddle's 1..4, which swaps the
    // diagonals and so reverses roll and pitch) and the numbering shifted by one corner (roll
    // becomes pitch, pitch becomes roll, yaw reverses).
    let wrong: [(&str, [usize; 4], &[&str]); 2] = [
        (
            "RotorPy's order",
            [2, 3, 0, 1],
            &["roll_pulse", "pitch_pulse"],
        ),
        (
            "shifted order",
            [1, 2, 3, 0],
            &["roll_pulse", "pitch_pulse", "yaw_pulse"],
        ),
    ];
    for (veh_name, veh) in vehicles() {
        let plant = Plant::new(veh, full).unwrap();
        for (what, order, seqs) in wrong {
            for seq in seqs {
                let rows = fixture(&format!("{veh_name}_{seq}"));
                let m = fly(&rows, &plant, order);
                println!("{veh_name}_{seq} in {what}: {m:?}");
                assert!(
                    m.rigid() > 1e5 * STATE_TOL,
                    "{veh_name}_{seq} in {what}: {m:?}"
                );
            }
        }
    }
}
