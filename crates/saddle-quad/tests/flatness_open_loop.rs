//! Open-loop flight: the feed-forward `u_d` alone, fed to the rigid-body equations (6)-(7)
//! (drag, disturbances, gyroscopic torque and motor lag off), keeps the vehicle on the
//! reference. This is the end-to-end check that the flatness map inverts the dynamics.
//!
//! STAND-IN: until the `plant` branch's dynamics is merged, the plant here is this file's own
//! implementation of eqs (6)-(7) in the state `[X; V] = [ξ, ψ, θ, φ, v, Ω]` with the ZYX
//! Euler-rate kinematics of DESIGN.md section 2. It is written independently of
//! `saddle_quad::flatness` (its own rotation matrix and Euler-rate map).

use nalgebra::{Matrix3, SVector, Vector3};
use saddle_core::integrate::Rk4;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{Circle, FigureEight, FlatReference, YawProfile};

type State = SVector<f64, 12>;
const G: f64 = 9.81;

/// Eq. (5), written out again here so the plant does not share code with the map under test.
fn rotation(psi: f64, theta: f64, phi: f64) -> Matrix3<f64> {
    let (s1, c1) = psi.sin_cos();
    let (s2, c2) = theta.sin_cos();
    let (s3, c3) = phi.sin_cos();
    Matrix3::new(
        c2 * c1,
        s3 * s2 * c1 - c3 * s1,
        c3 * s2 * c1 + s3 * s1,
        c2 * s1,
        s3 * s2 * s1 + c3 * c1,
        c3 * s2 * s1 - s3 * c1,
        -s2,
        s3 * c2,
        c3 * c2,
    )
}

/// Eqs (6)-(7) with N1 = N2 = δ = G_a = 0, plus ξ' = v and the Euler-rate kinematics.
struct RigidBody {
    mass: f64,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
}

impl RigidBody {
    fn rhs(&self, y: &State, u: &nalgebra::Vector4<f64>, dy: &mut State) {
        let (psi, theta, phi) = (y[3], y[4], y[5]);
        let v = Vector3::new(y[6], y[7], y[8]);
        let w = Vector3::new(y[9], y[10], y[11]);
        let (sp, cp) = phi.sin_cos();
        let (tt, ct) = (theta.tan(), theta.cos());
        let r = rotation(psi, theta, phi);
        let vdot = Vector3::new(0.0, 0.0, G) - r.column(2) * (u[0] / self.mass);
        let tau = Vector3::new(u[1], u[2], u[3]);
        let wdot = self.inertia_inv * (tau - w.cross(&(self.inertia * w)));
        dy[0] = v.x;
        dy[1] = v.y;
        dy[2] = v.z;
        dy[3] = (sp * w.y + cp * w.z) / ct;
        dy[4] = cp * w.y - sp * w.z;
        dy[5] = w.x + sp * tt * w.y + cp * tt * w.z;
        dy[6] = vdot.x;
        dy[7] = vdot.y;
        dy[8] = vdot.z;
        dy[9] = wdot.x;
        dy[10] = wdot.y;
        dy[11] = wdot.z;
    }
}

/// Largest deviations seen during an open-loop flight.
#[derive(Debug, Default)]
struct Deviation {
    position: f64,
    attitude: f64,
    velocity: f64,
    body_rate: f64,
}

/// Flies `u_d(t)` open loop from the reference's own initial state with RK4 at step `h`,
/// the feed-forward evaluated at each stage time (no zero-order hold).
fn fly(
    reference: &impl FlatReference,
    mass: f64,
    inertia: Matrix3<f64>,
    h: f64,
    t_end: f64,
) -> Deviation {
    let params = FlatnessParams::new(mass, &inertia, G, DEFAULT_MAX_TILT).unwrap();
    let ff = FeedForward::new(reference, params);
    let body = RigidBody {
        mass,
        inertia,
        inertia_inv: inertia.try_inverse().unwrap(),
    };
    let mut y = ff.desired(0.0).unwrap().x;
    let mut rk4 = Rk4::new(&y);
    let steps = (t_end / h).round() as usize;
    let mut dev = Deviation::default();
    for k in 0..steps {
        let t = k as f64 * h;
        rk4.step(
            |s, ys, dys| {
                let u = ff.desired(s).unwrap().u;
                body.rhs(ys, &u, dys);
            },
            t,
            &mut y,
            h,
        );
        let e = y - ff.desired(t + h).unwrap().x;
        dev.position = dev.position.max(e.fixed_rows::<3>(0).norm());
        dev.attitude = dev.attitude.max(e.fixed_rows::<3>(3).amax());
        dev.velocity = dev.velocity.max(e.fixed_rows::<3>(6).norm());
        dev.body_rate = dev.body_rate.max(e.fixed_rows::<3>(9).amax());
    }
    dev
}

fn bebop_inertia() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(0.00389, 0.00389, 0.0078))
}

#[test]
fn paper_circle_is_flown_open_loop_within_a_micrometre() {
    // The brief's acceptance figure: 1e-6 m over 60 s at h = 1 ms. Why it is achievable:
    // the exact solution of the plant driven by u_d is the reference itself, so only RK4's
    // truncation (~h⁴ times fifth derivatives of a motion at ω = 0.1 rad/s: < 1e-15 per
    // step) and round-off (~1e-16 relative per step on O(10) states, accumulated over 6e4
    // steps and integrated up to four times through the open-loop chain
    // torque -> rate -> angle -> acceleration -> position) can separate them.
    let dev = fly(&Circle::paper(), 0.5, bebop_inertia(), 1e-3, 60.0);
    println!("paper circle, 60 s, h = 1 ms: {dev:?}");
    assert!(dev.position <= 1e-6, "{dev:?}");
}

#[test]
fn aggressive_figure_eight_converges_at_fourth_order() {
    // On a motion with tilts near 18° and a turning heading, the open-loop deviation is RK4's
    // global error: O(h⁴), so halving h must divide it by ~16 (measured: 15.997). Accept
    // 13..19, room for the O(h⁵) remainder; a deviation that does not scale as h⁴ (a
    // feed-forward bias, a zero-order-held input: O(h)) gives a ratio near 1 or 2.
    let mut f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap();
    f8.yaw = YawProfile {
        initial: 0.2,
        rate: 0.35,
    };
    let inertia = Matrix3::new(
        0.01, 0.001, -0.0005, 0.001, 0.012, 0.0008, -0.0005, 0.0008, 0.02,
    );
    let coarse = fly(&f8, 1.2, inertia, 8e-3, 10.0);
    let fine = fly(&f8, 1.2, inertia, 4e-3, 10.0);
    let ratio = coarse.position / fine.position;
    println!("figure eight: coarse {coarse:?}, fine {fine:?}, ratio {ratio}");
    assert!(ratio > 13.0 && ratio < 19.0, "ratio {ratio}");
    assert!(fine.position < 1e-4, "{fine:?}");
}
