//! `kind = "open_loop"`: a table of rotor speeds or wrenches flown against time.

use saddle_lab::scenario::{self, fly, ErrorKind};

fn doc(open_loop: &str) -> String {
    format!(
        "schema_version = 1\n[plant]\nlinear_drag = false\nquadratic_drag = false\nmotor_lag = false\n\
         [controller]\nkind = \"open_loop\"\n[controller.open_loop]\n{open_loop}\n\
         [adversary]\nkind = \"none\"\n[sim]\nduration = 0.5\nmetrics_window = 0.5\n"
    )
}

/// Four equal rotor speeds above hover from rest: no torque (equal thrusts cancel, and the
/// spins cancel in the gyroscopic term), so the vehicle climbs straight up at the constant
/// acceleration `a = (4 k_f ω² − m ḡ) / m`, and `z(t) = −a t²/2` (NED). Drag is off; RK4 is
/// exact on the quadratic, so the tolerance is rounding: 1e-12 m.
#[test]
fn equal_rotor_speeds_climb_at_the_thrust_acceleration() {
    let s = scenario::parse(
        &doc("table = [[0.0, 400.0, 400.0, 400.0, 400.0]]"),
        "ol.toml",
    )
    .unwrap();
    let f = fly::fly(&s, None).unwrap();
    assert!(!f.metrics.diverged);
    let v = saddle_quad::vehicle::Vehicle::bebop2();
    let a = (4.0 * v.thrust_coeff * 400.0 * 400.0 - v.mass * v.gravity) / v.mass;
    let row = f.result.log.rows.last().unwrap();
    let z = row.state[2];
    let t = row.t;
    assert!(t > 0.4, "{t}");
    assert!(
        (z + 0.5 * a * t * t).abs() < 1e-12,
        "z {z} against {}",
        -0.5 * a * t * t
    );
    assert!(row.state[0].abs() < 1e-12 && row.state[1].abs() < 1e-12);
}

/// The same climb with the motor lag on (the default plant): each rotor's speed relaxes from
/// hover `ω_h = sqrt(m ḡ / (4 k_f))` to the command `ω_c` as `ω(t) = ω_c + Δ e^{-t/τ}`,
/// `Δ = ω_h − ω_c`, `τ` the Bebop 2's motor time constant, so the climb is
///
/// ```text
///   h(t) = (4 k_f / m) [ω_c² t²/2 + 2 ω_c Δ τ (t − τ(1 − e^{-t/τ}))
///                       + Δ² τ/2 (t − τ/2 (1 − e^{-2t/τ}))] − ḡ t²/2,   z = −h.
/// ```
///
/// RK4 at h = 1 ms on `τ = 12.5 ms` errs by `O((h/τ)⁴)` on the rotor speeds; measured
/// 8.8e-11 m at 0.5 s, so 1e-9 m. The lag-free climb (the test above) is 7.0 mm higher, 10⁶
/// times the tolerance: a default that ignored the lag fails here.
#[test]
fn with_the_default_motor_lag_the_climb_follows_the_rotor_speed_transient() {
    let text =
        doc("table = [[0.0, 400.0, 400.0, 400.0, 400.0]]").replace("motor_lag = false\n", "");
    let s = scenario::parse(&text, "ol.toml").unwrap();
    assert!(s.plant.motor_lag, "the motor lag is on by default");
    let f = fly::fly(&s, None).unwrap();
    assert!(!f.metrics.diverged);
    let v = saddle_quad::vehicle::Vehicle::bebop2();
    let (kf, m, g, tau) = (v.thrust_coeff, v.mass, v.gravity, v.motor_time_constant);
    let wc = 400.0_f64;
    let d = (m * g / (4.0 * kf)).sqrt() - wc;
    let row = f.result.log.rows.last().unwrap();
    let t = row.t;
    let h = 4.0 * kf / m
        * (wc * wc * t * t / 2.0
            + 2.0 * wc * d * tau * (t - tau * (1.0 - (-t / tau).exp()))
            + d * d * tau / 2.0 * (t - tau / 2.0 * (1.0 - (-2.0 * t / tau).exp())))
        - g * t * t / 2.0;
    let z = row.state[2];
    assert!(t > 0.4, "{t}");
    assert!((z + h).abs() < 1e-9, "z {z} against {}", -h);
    let a = (4.0 * kf * wc * wc - m * g) / m;
    assert!(
        (z + 0.5 * a * t * t).abs() > 1e-3,
        "the lag changed nothing: z {z}"
    );
}

/// The same commands from a CSV file (header, comment) and from a table fly the same.
#[test]
fn a_csv_file_flies_as_its_table() {
    let dir = std::env::temp_dir().join(format!("saddle-open-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("cmd.csv"),
        "t,w1,w2,w3,w4\n# a roll pulse\n0.0, 400, 400, 400, 400\n0.1, 390, 410, 410, 390\n0.2, 400, 400, 400, 400\n",
    )
    .unwrap();
    let path = dir.join("ol.toml");
    std::fs::write(&path, doc("file = \"cmd.csv\"\ninterpolation = \"linear\"")).unwrap();
    let from_file = fly::fly(&scenario::load(&path).unwrap(), None).unwrap();
    let table = "interpolation = \"linear\"\ntable = [[0.0, 400.0, 400.0, 400.0, 400.0], \
                 [0.1, 390.0, 410.0, 410.0, 390.0], [0.2, 400.0, 400.0, 400.0, 400.0]]";
    let from_table = fly::fly(&scenario::parse(&doc(table), "ol.toml").unwrap(), None).unwrap();
    assert_eq!(from_file.result.log.rows, from_table.result.log.rows);
    // Rotors 2 and 3 faster: a positive roll torque (eq. 8), so the vehicle rolls.
    assert!(from_file.metrics.max_tilt_deg > 0.1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn open_loop_errors_name_the_key() {
    let check = |text: &str, field: &str, kind: ErrorKind| {
        let e = scenario::parse(text, "ol.toml").unwrap_err();
        assert_eq!((e.field.as_str(), e.kind), (field, kind), "{e}");
    };
    check(
        &doc("table = [[0.0, 400.0, 3000.0, 400.0, 400.0]]"),
        "controller.open_loop.table[0][2]",
        ErrorKind::Invalid,
    );
    check(
        &doc("table = [[0.0, 1.0, 1.0, 1.0, 1.0], [0.0, 1.0, 1.0, 1.0, 1.0]]"),
        "controller.open_loop.table[1][0]",
        ErrorKind::Invalid,
    );
    check(&doc(""), "controller.open_loop", ErrorKind::Invalid);
    check(
        &doc("file = \"missing.csv\""),
        "controller.open_loop.file",
        ErrorKind::Invalid,
    );
    check(
        "schema_version = 1\n[controller]\nkind = \"open_loop\"\n",
        "controller.open_loop",
        ErrorKind::Missing,
    );
    check(
        "schema_version = 1\n[controller]\nkind = \"lqr\"\n[controller.open_loop]\ntable = [[0.0, 1.0, 1.0, 1.0, 1.0]]\n",
        "controller.open_loop",
        ErrorKind::Invalid,
    );
}
