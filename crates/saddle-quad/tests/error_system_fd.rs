//! The tracking-error game (eq. 13) against the plant's rigid model: `g` and `k` by central
//! differences of `F(s, u, δ)`, the Jacobian of `f` against the plant's analytic `∂F/∂s`,
//! the control-affine remainder, `f(0) = 0` along the paper's circle (flatness), and the
//! one-pass evaluation the learner uses ([`TrackingGame`]) against the separate `f`, `g`, `k`.

use saddle_core::math::{SMatrix, SVector, Vector4};
use saddle_core::system::{AsDyn, ControlAffine, DynSystem};
use saddle_quad::dynamics::{spin_sum, Disturbance, Plant, PlantConfig, RigidState};
use saddle_quad::error_system::{AdversaryMap, TrackingError, TrackingGame};
use saddle_quad::flatness::{Desired, FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;
use saddle_quad::vehicle::Vehicle;

fn feed_forward(v: &Vehicle) -> FeedForward<Circle> {
    let params = FlatnessParams::from_vehicle(v, DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&v.drag)
        .unwrap();
    FeedForward::new(Circle::paper(), params)
}

/// A deterministic, moderately large error: 0.3 m, 0.2 rad, 0.5 m/s, 0.4 rad/s scale, every
/// component non-zero so every term of the Jacobians is exercised.
fn sample_error(k: usize) -> RigidState {
    let scale = [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.5, 0.5, 0.5, 0.4, 0.4, 0.4];
    RigidState::from_fn(|i, _| scale[i] * ((1.7 * (i + 1) as f64 + 0.9 * k as f64).sin()))
}

fn systems() -> Vec<(&'static str, Plant, Desired)> {
    let mut out = Vec::new();
    for (name, v) in [
        ("bebop2", Vehicle::bebop2()),
        ("crazyflie", Vehicle::crazyflie()),
    ] {
        let ff = feed_forward(&v);
        for t in [0.0, 7.3, 31.0] {
            out.push((
                name,
                Plant::new(v, PlantConfig::default()).unwrap(),
                ff.desired(t).unwrap(),
            ));
        }
    }
    out
}

/// `g(e) = ∂F/∂u` at `u_d`: central differences with step `h = 1e-5 · max(1, |u_d|)`.
/// `F` is affine in `u` except for the gyroscopic term `J_r σ(u)`, whose second derivative is
/// `O(J_r / (k_f ω³))`, so the truncation error `h²/6 F'''` is far below the rounding error
/// `eps |F| / h ≈ 2e-16 · 300 / 5e-5 ≈ 1.2e-9` (|F| <= ~300 for the body-rate rows at these
/// errors). Tolerance 1e-7 relative to `max |g|` (≥ 2 for every vehicle) leaves a 100x margin.
#[test]
fn input_map_matches_central_differences() {
    for (name, plant, d) in systems() {
        let sys = TrackingError::new(plant);
        sys.set_desired(&d);
        for k in 0..5 {
            let e = sample_error(k);
            let g = sys.input_map(&e);
            let s = sys.state_of(&e);
            let mut fd = SMatrix::<f64, 12, 4>::zeros();
            for j in 0..4 {
                let h = 1e-5 * d.u[j].abs().max(1.0);
                let (mut up, mut um) = (d.u, d.u);
                up[j] += h;
                um[j] -= h;
                let col = (plant.rigid_model(&s, &up, &Disturbance::none())
                    - plant.rigid_model(&s, &um, &Disturbance::none()))
                    / (2.0 * h);
                fd.set_column(j, &col);
            }
            let err = (g - fd).amax() / g.amax();
            assert!(err < 1e-7, "{name} k={k}: g vs FD {err:e}");
            // The matched adversary map is g itself.
            let km: SMatrix<f64, 12, 4> = ControlAffine::<12, 4, 4>::k(&sys, &e);
            assert_eq!(km, g);
        }
    }
}

/// `k` (force/torque) against differences of `F` in the disturbance `δ = [F/m; τ]`. `F` is
/// affine in `δ`, so central differences are exact up to rounding `eps |F| / h` with
/// `h = 1e-3`: about 1e-11 absolute; tolerance 1e-9 absolute.
#[test]
fn force_torque_map_matches_differences() {
    for (name, plant, d) in systems() {
        let sys = TrackingError::new(plant);
        sys.set_desired(&d);
        let e = sample_error(2);
        let k: SMatrix<f64, 12, 6> = ControlAffine::<12, 4, 6>::k(&sys, &e);
        let s = sys.state_of(&e);
        let h = 1e-3;
        for j in 0..6 {
            let mut dv = SVector::<f64, 6>::zeros();
            dv[j] = h;
            let dp = AdversaryMap::force_torque_disturbance(&plant, &dv);
            let dm = AdversaryMap::force_torque_disturbance(&plant, &(-dv));
            let col =
                (plant.rigid_model(&s, &d.u, &dp) - plant.rigid_model(&s, &d.u, &dm)) / (2.0 * h);
            let err = (col - k.column(j)).amax();
            assert!(err < 1e-9, "{name} channel {j}: {err:e}");
        }
    }
}

/// `∂f/∂e` equals the plant's analytic `∂F/∂s` at `s_d + e`: central differences with
/// `h = 1e-6` per state; truncation `h² |F'''|/6` with `|F'''| <= ~1e3` (the body-rate rows
/// scale with `1/J ~ 257` and the quadratic drag is only C¹: `h²`-level jumps) gives ~1e-10,
/// rounding `eps |F|/h ~ 6e-8`. Tolerance 1e-6 relative to `max |∂F/∂s|` (≥ 9.81).
#[test]
fn drift_jacobian_matches_plant_jacobian() {
    for (name, plant, d) in systems() {
        let sys = TrackingError::new(plant);
        sys.set_desired(&d);
        for k in 0..3 {
            let e = sample_error(k);
            let a = plant.rigid_jacobians(&sys.state_of(&e), &d.u).a;
            let h = 1e-6;
            let mut fd = SMatrix::<f64, 12, 12>::zeros();
            for j in 0..12 {
                let (mut ep, mut em) = (e, e);
                ep[j] += h;
                em[j] -= h;
                fd.set_column(j, &((sys.drift(&ep) - sys.drift(&em)) / (2.0 * h)));
            }
            let err = (a - fd).amax() / a.amax();
            assert!(err < 1e-6, "{name} k={k}: ∂f/∂e vs ∂F/∂s {err:e}");
        }
    }
}

/// The control-affine form is the first-order expansion of `F` in `u_o`: the remainder
/// `F(s_d + e, u_d + u_o) - ṡ_d - f(e) - g(e) u_o` comes only from the gyroscopic term's
/// `sqrt` rotor speeds. It must be second order: halving `u_o` divides it by ~4 (ratio in
/// [3, 5]), unless it is already at rounding level (< 1e-12). Without the gyroscopic term
/// `F` is exactly affine in `u`: remainder at rounding level (1e-12 absolute, |F| ~ 300).
#[test]
fn control_affine_remainder_is_second_order() {
    for (name, plant, d) in systems() {
        let sys = TrackingError::new(plant);
        sys.set_desired(&d);
        let e = sample_error(1);
        let s = sys.state_of(&e);
        // 10 % of hover thrust and torques of 1 % of hover thrust times the arm: every rotor
        // keeps a positive thrust (the rotor-speed model has a kink at zero thrust).
        let veh = plant.vehicle();
        let (th, l) = (veh.hover_thrust(), veh.moment_arm());
        let dir = Vector4::new(
            0.1 * th,
            0.01 * th * l,
            -0.015 * th * l,
            0.005 * th * veh.moment_coeff,
        );
        let rem = |c: f64| {
            let uo = dir * c;
            (plant.rigid_model(&s, &(d.u + uo), &Disturbance::none())
                - d.xdot
                - sys.drift(&e)
                - sys.input_map(&e) * uo)
                .amax()
        };
        let (r1, r2) = (rem(1.0), rem(0.5));
        assert!(
            r1 < 1e-12 || (r1 / r2 > 3.0 && r1 / r2 < 5.0),
            "{name}: remainder {r1:e} -> {r2:e}"
        );

        let ideal = Plant::new(
            *plant.vehicle(),
            PlantConfig {
                gyroscopic: false,
                ..PlantConfig::default()
            },
        )
        .unwrap();
        let sys = TrackingError::new(ideal);
        sys.set_desired(&d);
        let uo = dir;
        let r = (ideal.rigid_model(&s, &(d.u + uo), &Disturbance::none())
            - d.xdot
            - sys.drift(&e)
            - sys.input_map(&e) * uo)
            .amax();
        assert!(r < 1e-12, "{name}: no-gyro remainder {r:e}");
    }
}

/// `f(0) = 0` along the paper's circle: the flat feed-forward (with drag) reproduces `ṡ_d`.
/// The feed-forward does not compensate the rotors' gyroscopic torque (flatness module
/// docs), so with it on `f(0)` equals exactly that torque's `𝕀⁻¹ G_a(s_d, u_d)` (about 1e-9
/// on the circle: `|Ω_d| ≈ 5e-4 rad/s`); with it off `f(0)` is rounding: terms of size
/// g = 9.81 cancel, so ~1e-14. Tolerance 1e-12 absolute (about 100 ulps of g) for both.
#[test]
fn drift_vanishes_on_the_circle() {
    let v = Vehicle::bebop2();
    let ff = feed_forward(&v);
    let plant = Plant::bebop2();
    let no_gyro = Plant::new(
        v,
        PlantConfig {
            gyroscopic: false,
            ..PlantConfig::default()
        },
    )
    .unwrap();
    let sys = TrackingError::new(plant);
    let sys0 = TrackingError::new(no_gyro);
    let dsys = AsDyn::<_, 12, 4, 4>(TrackingError::new(plant));
    let (mut worst, mut worst0, mut gyro_max): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for i in 0..=630 {
        let t = 0.1 * i as f64;
        let d = ff.desired(t).unwrap();
        sys.set_desired(&d);
        sys0.set_desired(&d);
        let zero = RigidState::zeros();
        // 𝕀⁻¹ G_a with G_a = -J_r σ Ω × e3 = J_r σ (-q, p, 0).
        let thrusts = plant.mixer().thrusts(&d.u);
        let sigma = spin_sum(&thrusts.map(|t| (t.max(0.0) / v.thrust_coeff).sqrt()));
        let js = v.rotor_inertia * sigma;
        let inv_i = plant.inverse_inertia();
        let mut gyro = RigidState::zeros();
        gyro[9] = -js * d.x[10] * inv_i[0];
        gyro[10] = js * d.x[9] * inv_i[1];
        gyro_max = gyro_max.max(gyro.amax());
        worst = worst.max((sys.drift(&zero) - gyro).amax());
        worst0 = worst0.max(sys0.drift(&zero).amax());
        // Through the DynSystem view too (what the learner sees).
        dsys.0.set_desired(&d);
        let (mut f, mut g, mut k) = ([0.0; 12], [0.0; 48], [0.0; 48]);
        dsys.eval(&[0.0; 12], &mut f, &mut g, &mut k);
        let fv = RigidState::from_column_slice(&f);
        worst = worst.max((fv - gyro).amax());
        assert_eq!(dsys.n(), 12);
        assert_eq!((dsys.m(), dsys.p()), (4, 4));
    }
    eprintln!("|f(0)| on the circle: gyroscopic part up to {gyro_max:e}, rest {worst:e}, no-gyro {worst0:e}");
    assert!(
        worst < 1e-12,
        "max |f(0) - J^-1 G_a| on the circle: {worst:e}"
    );
    assert!(
        worst0 < 1e-12,
        "max |f(0)| without gyroscopic torque: {worst0:e}"
    );
    // Hover point: zero drift at e = 0 and the hover input map.
    let hover = TrackingError::new(plant);
    let f0 = hover.drift(&RigidState::zeros());
    assert!(f0.amax() < 1e-14, "{f0:?}");
    let b = plant.hover_linearization(0.0).b;
    assert_eq!(hover.input_map(&RigidState::zeros()), b);
}

/// Largest `|a - b|` over `max(max |b|, 1e-300)`, entrywise over two column-major slices.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(1e-300, |m: f64, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0, |m: f64, (x, y)| m.max((x - y).abs()))
        / scale
}

/// [`TrackingGame`] (one pass: shared Euler trig, the rotor spin of `u_d` and its sensitivity
/// cached with the reference point, only the `B` block of the plant Jacobian, `k = g`
/// copied) against `AsDyn` over [`TrackingError`]'s `drift` / `input_map` (the full
/// [`Plant::rigid_jacobians`]), for both adversary maps, with drag and gyroscopic torque on
/// and off, on the circle and at a feed-forward whose roll torque switches rotors off (the
/// `T_i <= 0` branch of `∂σ/∂u`). The two evaluate the same expressions in the same order,
/// so they agree to rounding; tolerance 1e-12 relative to each block's largest entry.
#[test]
fn one_pass_game_matches_separate_evaluations() {
    let v = Vehicle::bebop2();
    let configs = [
        PlantConfig::default(),
        PlantConfig::ideal(),
        PlantConfig {
            quadratic_drag: false,
            ..PlantConfig::default()
        },
    ];
    let mut points: Vec<Desired> = systems().into_iter().map(|(_, _, d)| d).collect();
    let mut rotor_off = points[1];
    // τ_φ / l = 2 T: two rotors at T_i = -T/4 < 0.
    rotor_off.u[1] = 2.0 * rotor_off.u[0] * Plant::bebop2().mixer().arm;
    points.push(rotor_off);
    let mut worst: f64 = 0.0;
    for cfg in configs {
        let plant = Plant::new(v, cfg).unwrap();
        for map in [AdversaryMap::Matched, AdversaryMap::ForceTorque] {
            let fast = TrackingGame::new(plant, map);
            let slow = TrackingError::new(plant);
            let p = map.channels();
            assert_eq!((fast.n(), fast.m(), fast.p()), (12, 4, p));
            for d in &points {
                fast.tracking_error().set_desired(d);
                slow.set_desired(d);
                for k in 0..5 {
                    let e = sample_error(k);
                    let (mut f, mut g, mut kk) = ([0.0; 12], [0.0; 48], [0.0; 72]);
                    let (mut f0, mut g0, mut k0) = ([0.0; 12], [0.0; 48], [0.0; 72]);
                    fast.eval(e.as_slice(), &mut f, &mut g, &mut kk);
                    match map {
                        AdversaryMap::Matched => AsDyn::<_, 12, 4, 4>(slow.clone()).eval(
                            e.as_slice(),
                            &mut f0,
                            &mut g0,
                            &mut k0,
                        ),
                        AdversaryMap::ForceTorque => AsDyn::<_, 12, 4, 6>(slow.clone()).eval(
                            e.as_slice(),
                            &mut f0,
                            &mut g0,
                            &mut k0,
                        ),
                    }
                    let errs = [
                        rel_diff(&f, &f0),
                        rel_diff(&g, &g0),
                        rel_diff(&kk[..12 * p], &k0[..12 * p]),
                    ];
                    let err = errs.iter().fold(0.0, |m: f64, v| m.max(*v));
                    assert!(err <= 1e-12, "{cfg:?} {map:?} k={k}: f, g, k rel {errs:?}");
                    worst = worst.max(err);
                    let (fe, ge) = slow.drift_and_input_map(&e);
                    assert!(rel_diff(fe.as_slice(), f0.as_slice()) <= 1e-12);
                    assert!(rel_diff(ge.as_slice(), &g0) <= 1e-12);
                }
            }
        }
    }
    eprintln!("one-pass vs separate f, g, k: worst relative difference {worst:e}");
}

/// The game in scaled inputs is the SI game with `g S` (and the matched `k = g S`): the
/// products by `S` are the only change, to the last bit, and the force/torque map's `k`
/// stays in N and N m.
#[test]
fn scaled_inputs_multiply_the_input_columns_only() {
    use saddle_quad::input_scale::InputScale;
    let plant = Plant::new(Vehicle::crazyflie(), Default::default()).unwrap();
    let scale = InputScale::of_vehicle(plant.vehicle());
    let x = [
        0.3, -0.2, 0.1, 0.2, -0.1, 0.15, 0.4, -0.3, 0.2, 0.5, -0.4, 0.3,
    ];
    for map in [AdversaryMap::Matched, AdversaryMap::ForceTorque] {
        let p = map.channels();
        let si = TrackingGame::new(plant, map);
        let sc = TrackingGame::new(plant, map).with_input_scale(scale);
        let (mut f0, mut g0, mut k0) = ([0.0; 12], [0.0; 48], vec![0.0; 12 * p]);
        let (mut f1, mut g1, mut k1) = ([0.0; 12], [0.0; 48], vec![0.0; 12 * p]);
        si.eval(&x, &mut f0, &mut g0, &mut k0);
        sc.eval(&x, &mut f1, &mut g1, &mut k1);
        assert_eq!(f0, f1);
        for j in 0..4 {
            for i in 0..12 {
                assert_eq!(g1[j * 12 + i], g0[j * 12 + i] * scale.0[j]);
            }
        }
        match map {
            AdversaryMap::Matched => assert_eq!(k1[..48], g1[..]),
            AdversaryMap::ForceTorque => assert_eq!(k0, k1),
        }
    }
}
