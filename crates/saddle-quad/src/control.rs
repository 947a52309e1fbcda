//! The controller interface: one trait for every controller, learned or baseline.
//!
//! Once per control period the simulation loop (or a flight computer) hands a controller the
//! measured rigid state (what the sensors report, possibly attacked), the flat desired state
//! ([`Desired`]: `X_d`, `V_d`, their derivative and the feed-forward `u_d` of eq. 11) and the
//! period, and receives a wrench command `u = [T, τ_φ, τ_θ, τ_ψ]` (eq. 8 order) with
//! diagnostics. Controllers are `no_std` and must not allocate in [`Controller::control`].

use crate::dynamics::state::RigidState;
use crate::flatness::Desired;
use nalgebra::{Vector4, Vector6};

/// What a controller sees in one control period.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// Time at the start of the period, s.
    pub t: f64,
    /// Control period (the command is held over it), s.
    pub dt: f64,
    /// Measured rigid state `[X; V]` (12), as the sensors report it.
    pub measured: &'a RigidState,
    /// Desired state and feed-forward input at `t`.
    pub desired: &'a Desired,
}

impl ControlInput<'_> {
    /// Tracking error `e = [X - X_d; V - V_d]` (eq. 12), with the yaw error wrapped to (-π, π].
    pub fn error(&self) -> RigidState {
        let mut e = self.measured - self.desired.x;
        let psi = crate::dynamics::state::PSI;
        e[psi] = wrap_angle(e[psi]);
        e
    }
}

/// What a controller returns for one control period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput {
    /// Wrench command `u = [T, τ_φ, τ_θ, τ_ψ]` sent to the mixer.
    pub u: Vector4<f64>,
    /// Deviation from the feed-forward, `u_o = u - u_d` (eq. 13).
    pub u_o: Vector4<f64>,
    /// The controller's own model of the worst-case adversary input (eqs 21, 45, 52), if it
    /// has one, in the channels of the game it plays; the simulation may apply it to the
    /// plant (the learned adversary).
    pub adversary: Option<AdversaryInput>,
    /// The controller's value estimate `V̂(e)` (eq. 30), if it has one.
    pub value: Option<f64>,
}

/// An adversary input `u_a` (eq. 13) in the channels of one adversary map `k(e)`
/// ([`crate::error_system::AdversaryMap`]): the matched map's 4 wrench channels, or the
/// force/torque map's 6 channels of the disturbances `δ1`, `δ2` of eqs (6)-(7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AdversaryInput {
    /// Actuator-matched (`k = g`): `[T_a, τ_a]` (N, N m), added to the wrench command.
    Wrench(Vector4<f64>),
    /// Force/torque: `[F (N, inertial); τ (N m, body)]`, entering as `δ1 = F/m`, `δ2 = τ`.
    ForceTorque(Vector6<f64>),
}

impl AdversaryInput {
    /// The channels as a slice (4 or 6 entries).
    pub fn as_slice(&self) -> &[f64] {
        match self {
            AdversaryInput::Wrench(a) => a.as_slice(),
            AdversaryInput::ForceTorque(a) => a.as_slice(),
        }
    }

    /// `‖u_a‖`.
    pub fn norm(&self) -> f64 {
        match self {
            AdversaryInput::Wrench(a) => a.norm(),
            AdversaryInput::ForceTorque(a) => a.norm(),
        }
    }
}

/// Cumulative counts of the work a controller did beyond evaluating its policy, so that a
/// timing report can attribute each control call's wall time (a learner's stack offers and
/// least-squares target updates cost far more than its steady periods).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkDone {
    /// Points offered to a history stack so far.
    pub stack_offers: usize,
    /// Critic targets recomputed so far (least-squares policy evaluations).
    pub target_updates: usize,
}

/// A quadrotor controller.
pub trait Controller {
    /// Short name used in logs and reports (e.g. `"lqr"`, `"learned"`).
    fn name(&self) -> &str;
    /// Returns to the initial condition (weights, integrators, filters).
    fn reset(&mut self);
    /// Computes the command for one control period. Learned controllers also advance their
    /// weights over the period here. Must not allocate.
    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput;
    /// What the controller has done so far beyond its policy; zero for a fixed-gain one.
    fn work_done(&self) -> WorkDone {
        WorkDone::default()
    }
}

/// Wraps an angle to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::PI;
    let mut w = libm::fmod(a + PI, 2.0 * PI);
    if w < 0.0 {
        w += 2.0 * PI;
    }
    let w = w - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::wrap_angle;
    use core::f64::consts::PI;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        // Exact for these inputs: fmod of multiples of 2π by 2π is computed exactly enough
        // that the results stay within a few ulps of the analytic value.
        for (a, w) in [
            (0.0, 0.0),
            (3.0 * PI, PI),
            (-PI, PI),
            (0.5, 0.5),
            (-7.0, -7.0 + 2.0 * PI),
        ] {
            assert!(
                (wrap_angle(a) - w).abs() < 1e-12,
                "{a} -> {}",
                wrap_angle(a)
            );
        }
    }
}
