//! Layout of the plant state, so nobody hard-codes offsets.
//!
//! The 16-state plant vector is `[X (6), V (6), ω1..ω4 (4)]` with the paper's configuration
//! `X = [x, y, z, ψ, θ, φ]` and velocities `V = [v (inertial), Ω = (p, q, r) (body)]`
//! (Section II, eqs 1-8). The first 12 entries are the rigid-body state `[X; V]` used by the
//! tracking-error system (eq. 13) and the Jacobians.

use saddle_core::math::{SVector, Vector3, Vector4};

/// The 16-state plant vector `[X; V; ω]`.
pub type PlantState = SVector<f64, 16>;
/// The 12-state rigid-body vector `[X; V]`.
pub type RigidState = SVector<f64, 12>;

/// Length of [`PlantState`].
pub const N_PLANT: usize = 16;
/// Length of [`RigidState`].
pub const N_RIGID: usize = 12;
/// Offset of the position `ξ = [x, y, z]` (NED, m).
pub const POS: usize = 0;
/// Offset of the Euler angles `[ψ, θ, φ]` (rad), paper order.
pub const EULER: usize = 3;
/// Index of the yaw `ψ`.
pub const PSI: usize = 3;
/// Index of the pitch `θ`.
pub const THETA: usize = 4;
/// Index of the roll `φ`.
pub const PHI: usize = 5;
/// Offset of the inertial velocity `v` (m/s).
pub const VEL: usize = 6;
/// Offset of the body rates `Ω = (p, q, r)` (rad/s).
pub const OMEGA: usize = 9;
/// Offset of the rotor speeds `ω1..ω4` (rad/s), plant state only.
pub const ROTOR: usize = 12;

/// Position `ξ` of a 12- or 16-state vector.
#[inline]
pub fn position<const N: usize>(s: &SVector<f64, N>) -> Vector3<f64> {
    s.fixed_rows::<3>(POS).into_owned()
}

/// Euler angles `[ψ, θ, φ]`.
#[inline]
pub fn euler<const N: usize>(s: &SVector<f64, N>) -> Vector3<f64> {
    s.fixed_rows::<3>(EULER).into_owned()
}

/// Inertial velocity `v`.
#[inline]
pub fn velocity<const N: usize>(s: &SVector<f64, N>) -> Vector3<f64> {
    s.fixed_rows::<3>(VEL).into_owned()
}

/// Body rates `Ω = (p, q, r)`.
#[inline]
pub fn body_rates<const N: usize>(s: &SVector<f64, N>) -> Vector3<f64> {
    s.fixed_rows::<3>(OMEGA).into_owned()
}

/// Rotor speeds `ω1..ω4` of a plant state.
#[inline]
pub fn rotor_speeds(s: &PlantState) -> Vector4<f64> {
    s.fixed_rows::<4>(ROTOR).into_owned()
}

/// The rigid-body part `[X; V]` of a plant state.
#[inline]
pub fn rigid(s: &PlantState) -> RigidState {
    s.fixed_rows::<N_RIGID>(0).into_owned()
}

/// A plant state from a rigid-body state and rotor speeds.
#[inline]
pub fn plant_state(rigid: &RigidState, rotor_speeds: &Vector4<f64>) -> PlantState {
    let mut s = PlantState::zeros();
    s.fixed_rows_mut::<N_RIGID>(0).copy_from(rigid);
    s.fixed_rows_mut::<4>(ROTOR).copy_from(rotor_speeds);
    s
}

/// A rigid-body state from its parts.
#[inline]
pub fn rigid_state(
    position: &Vector3<f64>,
    euler: &Vector3<f64>,
    velocity: &Vector3<f64>,
    body_rates: &Vector3<f64>,
) -> RigidState {
    let mut s = RigidState::zeros();
    s.fixed_rows_mut::<3>(POS).copy_from(position);
    s.fixed_rows_mut::<3>(EULER).copy_from(euler);
    s.fixed_rows_mut::<3>(VEL).copy_from(velocity);
    s.fixed_rows_mut::<3>(OMEGA).copy_from(body_rates);
    s
}
