//! The 12-state tracking-error game of eq. (13), built from the plant's rigid model.
//!
//! With the flat desired state `s_d`, its derivative `ṡ_d` and the feed-forward `u_d`
//! (eq. 11, [`Desired`]) set once per control period, the tracking error `e = s - s_d`
//! (eq. 12) obeys, for the operator's deviation `u_o = u - u_d` and an adversary `u_a`,
//!
//! ```text
//!   ė = f(e) + g(e) u_o + k(e) u_a,
//!   f(e) = F(s_d + e, u_d) - ṡ_d,      g(e) = ∂F/∂u (s_d + e, u_d)
//! ```
//!
//! with `F` the 12-state rigid model ([`Plant::rigid_model`]: gravity, Euler kinematics,
//! drag and gyroscopic torque as configured; ideal actuators). `f(0) = 0` because the
//! feed-forward is flat ([`crate::flatness`]); `g` is exact for the wrench terms and the
//! first-order (in `u_o`) form of the gyroscopic torque, which is not affine in `u`.
//!
//! The adversary input map `k(e)` is not given by the paper (DESIGN.md §3); two readings:
//! - [`AdversaryMap::Matched`] (the default): `k = g`, 4 channels (the adversary acts on the
//!   wrench, like an actuator attack; the paper's `W_ua` has 4 columns);
//! - [`AdversaryMap::ForceTorque`]: a force (N, inertial) and a torque (N m, body),
//!   `k = [0; 0; I₃/m; 𝕀⁻¹]` in row blocks `[ξ; η; v; Ω]`, 6 channels.
//!
//! [`TrackingError`] implements [`ControlAffine<12, 4, 4>`] (matched) and
//! [`ControlAffine<12, 4, 6>`] (force/torque), so `AsDyn::<_, 12, 4, P>` hands either to the
//! learner as a `DynSystem`; [`TrackingGame`] is the same `DynSystem` evaluated the cheap
//! way (one pass for `f` and `g` with only the input block of the plant Jacobian, `k = g`
//! copied), which the learned controller uses; both take the game's input units
//! ([`crate::input_scale`]: `g S`, matched `k = g S`). The reference point is interior-mutable:
//! the learner holds a shared reference to the system for its whole life while the
//! controller moves the reference point every period. It is stored as relaxed atomics
//! (`f64` bits) so the system stays `Sync` (the learner's problems are shareable by parallel
//! runs); a point set while another thread evaluates may be seen half-updated, so move it
//! only between evaluations (the controller does, in
//! [`crate::control::Controller::control`]).
//!
//! # Integral action (augmented error state)
//! [`IntegralTrackingError`] appends the integral of the position error
//! `ξ = ∫ e_pos dt` (3 states; optionally also the yaw error, a 4th) to `e`:
//!
//! ```text
//!   ė_aug = [f(e); C e] + [g(e); 0] u_o + [k(e); 0] u_a,      C = [I_ni  0]
//! ```
//!
//! (`ξ̇ = e_pos`, no input rows). It is a [`DynSystem`] with run-time sizes
//! (`n = 12 + ni`, `p` per map), so one type serves both adversary maps and both choices of
//! integrated components.

use core::sync::atomic::{AtomicU64, Ordering};

use saddle_core::math::{SMatrix, SVector, Vector3, Vector4};
use saddle_core::system::{ControlAffine, DynSystem};

use crate::dynamics::state::{self, RigidState};
use crate::dynamics::{Disturbance, Plant};
use crate::flatness::Desired;
use crate::input_scale::InputScale;
use crate::kinematics::EulerTrig;

/// `u_a` in the channels of an [`AdversaryMap`]: the first 4 entries for
/// [`AdversaryMap::Matched`], all 6 for [`AdversaryMap::ForceTorque`]; unused entries are 0.
/// One fixed size for both maps, so a simulation holds either without allocating.
pub type AdversaryVector = SVector<f64, 6>;

/// How the adversary enters the error dynamics, the map `k(e)` of eq. (13) (DESIGN.md §3).
/// One type for the game (the learner's `k`) and for the simulation that applies `u_a` to
/// the plant, so the two cannot disagree. In files it is `"actuator"` (or `"matched"`) and
/// `"force_torque"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum AdversaryMap {
    /// Actuator-matched, `k = g`: 4 channels on the wrench `[T, τ_φ, τ_θ, τ_ψ]` (the paper's
    /// `W_ua` has 4 columns). A simulation adds them to the wrench command before the mixer,
    /// so rotor limits and faults act on them too.
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "actuator", alias = "matched"))]
    Matched,
    /// Force/torque, `δ1`, `δ2` of eqs (6)-(7): an inertial force (N) and a body torque
    /// (N m), 6 channels `[F; τ]` with `δ1 = F/m`, `δ2 = τ`, so `k = [0; 0; I₃/m; 𝕀⁻¹]`.
    /// A 4-channel wrench adversary `[T_a, τ_a]` is applied as the body wrench it stands
    /// for, `F = -T_a R e3`, `τ = τ_a` ([`Self::from_wrench`]), bypassing the mixer and the
    /// rotor limits.
    ForceTorque,
}

impl AdversaryMap {
    /// Number of adversary channels `p`.
    pub fn channels(self) -> usize {
        match self {
            AdversaryMap::Matched => 4,
            AdversaryMap::ForceTorque => 6,
        }
    }

    /// The plant disturbance that a force/torque adversary input `[F; τ]` produces
    /// (`δ1 = F/m`, `δ2 = τ`), for a simulation that applies it through `k`.
    pub fn force_torque_disturbance(plant: &Plant, d: &SVector<f64, 6>) -> Disturbance {
        let inv_m = 1.0 / plant.vehicle().mass;
        Disturbance {
            accel: d.fixed_rows::<3>(0) * inv_m,
            torque: d.fixed_rows::<3>(3).into_owned(),
        }
    }

    /// `k` (12 x 6, unused columns 0) at hover of `plant` with yaw `yaw`: the hover
    /// linearization's `B` for [`Matched`](Self::Matched), its `D diag(1/m, 1/m, 1/m, 1, 1,
    /// 1)` for [`ForceTorque`](Self::ForceTorque) (so that `k u_a` takes `u_a` in N and N m).
    pub fn hover_k(self, plant: &Plant, yaw: f64) -> SMatrix<f64, 12, 6> {
        let lin = plant.hover_linearization(yaw);
        let mut k = SMatrix::<f64, 12, 6>::zeros();
        match self {
            AdversaryMap::Matched => k.fixed_columns_mut::<4>(0).copy_from(&lin.b),
            AdversaryMap::ForceTorque => {
                let inv_m = 1.0 / plant.vehicle().mass;
                for j in 0..6 {
                    let s = if j < 3 { inv_m } else { 1.0 };
                    k.set_column(j, &(lin.d.column(j) * s));
                }
            }
        }
        k
    }

    /// The channels of a 4-entry (wrench) adversary `[T_a, τ_a]` given the body z axis
    /// `R e3` (see [`ForceTorque`](Self::ForceTorque)).
    pub fn from_wrench(self, a: &Vector4<f64>, body_z: &Vector3<f64>) -> AdversaryVector {
        let mut out = AdversaryVector::zeros();
        match self {
            AdversaryMap::Matched => out.fixed_rows_mut::<4>(0).copy_from(a),
            AdversaryMap::ForceTorque => {
                out.fixed_rows_mut::<3>(0).copy_from(&(body_z * -a[0]));
                out.fixed_rows_mut::<3>(3).copy_from(&a.fixed_rows::<3>(1));
            }
        }
        out
    }

    /// Applies `u_a` to the wrench command `u` of a vehicle of mass `mass`: returns the
    /// command the mixer receives and the plant disturbance `δ`.
    pub fn apply(
        self,
        ua: &AdversaryVector,
        u: &Vector4<f64>,
        mass: f64,
    ) -> (Vector4<f64>, Disturbance) {
        match self {
            AdversaryMap::Matched => (u + ua.fixed_rows::<4>(0), Disturbance::none()),
            AdversaryMap::ForceTorque => (
                *u,
                Disturbance {
                    accel: ua.fixed_rows::<3>(0) / mass,
                    torque: ua.fixed_rows::<3>(3).into_owned(),
                },
            ),
        }
    }
}

/// The reference point of the error system: `s_d`, `ṡ_d`, `u_d`, and the two rotor
/// quantities of the model at `u_d` that the drift and the input map share: the spin
/// `σ(u_d)` ([`Plant::model_spin`]) and its sensitivity `∂σ/∂u (u_d)`
/// ([`Plant::spin_sensitivity`]). Both depend on `u_d` alone, so they are evaluated once
/// per reference point instead of at every evaluation of `f` and `g`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    s: RigidState,
    sdot: RigidState,
    u: Vector4<f64>,
    spin: f64,
    dspin: Vector4<f64>,
}

impl Point {
    fn new(plant: &Plant, s: RigidState, sdot: RigidState, u: Vector4<f64>) -> Self {
        let dspin = if plant.config().gyroscopic {
            plant.spin_sensitivity(&u)
        } else {
            Vector4::zeros()
        };
        Self {
            s,
            sdot,
            u,
            spin: plant.model_spin(&u),
            dspin,
        }
    }
}

/// Number of reals in a [`Point`].
const POINT_LEN: usize = 33;

/// A [`Point`] in relaxed atomics (`f64` bits).
#[derive(Debug)]
struct AtomicPoint([AtomicU64; POINT_LEN]);

impl AtomicPoint {
    fn new(p: &Point) -> Self {
        let a = Self(core::array::from_fn(|_| AtomicU64::new(0)));
        a.set(p);
        a
    }

    fn set(&self, p: &Point) {
        // Through contiguous slices (nalgebra's chained element iterators do not unroll).
        let (s, rest) = self.0.split_at(12);
        let (sdot, rest) = rest.split_at(12);
        let (u, rest) = rest.split_at(4);
        let store = |slots: &[AtomicU64], vals: &[f64]| {
            for (slot, v) in slots.iter().zip(vals) {
                slot.store(v.to_bits(), Ordering::Relaxed);
            }
        };
        store(s, p.s.as_slice());
        store(sdot, p.sdot.as_slice());
        store(u, p.u.as_slice());
        store(&rest[..1], &[p.spin]);
        store(&rest[1..], p.dspin.as_slice());
    }

    fn get(&self) -> Point {
        let v = |i: usize| f64::from_bits(self.0[i].load(Ordering::Relaxed));
        Point {
            s: RigidState::from_fn(|i, _| v(i)),
            sdot: RigidState::from_fn(|i, _| v(12 + i)),
            u: Vector4::from_fn(|i, _| v(24 + i)),
            spin: v(28),
            dspin: Vector4::from_fn(|i, _| v(29 + i)),
        }
    }
}

impl Clone for AtomicPoint {
    fn clone(&self) -> Self {
        Self::new(&self.get())
    }
}

/// The tracking-error game system of eq. (13) for one plant (see the module docs).
#[derive(Clone, Debug)]
pub struct TrackingError {
    plant: Plant,
    point: AtomicPoint,
}

impl TrackingError {
    /// The error system of `plant`, initially about hover at the origin with yaw 0 (call
    /// [`TrackingError::set_desired`] before use).
    pub fn new(plant: Plant) -> Self {
        let s = RigidState::zeros();
        Self {
            point: AtomicPoint::new(&Point::new(
                &plant,
                s,
                RigidState::zeros(),
                plant.hover_input(),
            )),
            plant,
        }
    }

    /// The plant whose rigid model defines `F`.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Moves the reference point to `desired` (once per control period). Takes `&self`:
    /// the learner keeps borrowing the system meanwhile.
    pub fn set_desired(&self, desired: &Desired) {
        self.point
            .set(&Point::new(&self.plant, desired.x, desired.xdot, desired.u));
    }

    /// The current reference point `(s_d, ṡ_d, u_d)`.
    pub fn reference(&self) -> (RigidState, RigidState, Vector4<f64>) {
        let p = self.point.get();
        (p.s, p.sdot, p.u)
    }

    /// The actual state `s_d + e`.
    #[inline]
    pub fn state_of(&self, e: &RigidState) -> RigidState {
        self.point.get().s + e
    }

    /// Drift `f(e) = F(s_d + e, u_d) - ṡ_d`.
    pub fn drift(&self, e: &RigidState) -> RigidState {
        let p = self.point.get();
        self.plant
            .rigid_model(&(p.s + e), &p.u, &Disturbance::none())
            - p.sdot
    }

    /// Operator input map `g(e) = ∂F/∂u (s_d + e, u_d)` (12 x 4).
    pub fn input_map(&self, e: &RigidState) -> SMatrix<f64, 12, 4> {
        let p = self.point.get();
        self.plant.rigid_jacobians(&(p.s + e), &p.u).b
    }

    /// `(f(e), g(e))` together, equal to ([`TrackingError::drift`],
    /// [`TrackingError::input_map`]) but cheaper: one read of the reference point, one
    /// evaluation of the Euler trig at `s_d + e` for both `F` and `R e3` (eq. 6), the rotor
    /// spin of `u_d` and its sensitivity from the reference point, and only the `B` block of
    /// the plant Jacobian ([`Plant::input_jacobian_with`]), not `A` (12 x 12) and `D`. The
    /// learner evaluates this wherever it evaluates the policies (eq. 13): the applied
    /// inputs, RK4 stages that predict the state, every stack point of a least-squares
    /// update.
    pub fn drift_and_input_map(&self, e: &RigidState) -> (RigidState, SMatrix<f64, 12, 4>) {
        let p = self.point.get();
        let s = p.s + e;
        let trig = EulerTrig::new(&state::euler(&s));
        let f = self
            .plant
            .rigid_body_with(&trig, &s, &p.u, p.spin, &Disturbance::none())
            - p.sdot;
        let g = self
            .plant
            .input_jacobian_with(&trig, &state::body_rates(&s), &p.dspin);
        (f, g)
    }

    /// Force/torque adversary map `[0; 0; I₃/m; 𝕀⁻¹]` (12 x 6), constant.
    pub fn force_torque_map(&self) -> SMatrix<f64, 12, 6> {
        let mut k = SMatrix::<f64, 12, 6>::zeros();
        let inv_m = 1.0 / self.plant.vehicle().mass;
        let inv_i = self.plant.inverse_inertia();
        for i in 0..3 {
            k[(state::VEL + i, i)] = inv_m;
            k[(state::OMEGA + i, 3 + i)] = inv_i[i];
        }
        k
    }
}

impl ControlAffine<12, 4, 4> for TrackingError {
    fn f(&self, x: &SVector<f64, 12>) -> SVector<f64, 12> {
        self.drift(x)
    }
    fn g(&self, x: &SVector<f64, 12>) -> SMatrix<f64, 12, 4> {
        self.input_map(x)
    }
    /// Actuator-matched adversary: `k = g`.
    fn k(&self, x: &SVector<f64, 12>) -> SMatrix<f64, 12, 4> {
        self.input_map(x)
    }
}

impl ControlAffine<12, 4, 6> for TrackingError {
    fn f(&self, x: &SVector<f64, 12>) -> SVector<f64, 12> {
        self.drift(x)
    }
    fn g(&self, x: &SVector<f64, 12>) -> SMatrix<f64, 12, 4> {
        self.input_map(x)
    }
    /// Force/torque adversary: `k = [0; 0; I₃/m; 𝕀⁻¹]`.
    fn k(&self, _x: &SVector<f64, 12>) -> SMatrix<f64, 12, 6> {
        self.force_torque_map()
    }
}

/// The 12-state tracking-error game with its adversary map as the learner's [`DynSystem`]
/// (`n = 12`, `m = 4`, `p` per map): `f` and `g` from
/// [`TrackingError::drift_and_input_map`], and for the matched map `k = g` copied rather
/// than evaluated again. Equal to `AsDyn::<TrackingError, 12, 4, P>`, which evaluates the
/// full plant Jacobian once for `g` and once more for `k`.
#[derive(Clone, Debug)]
pub struct TrackingGame {
    error: TrackingError,
    map: AdversaryMap,
    scale: InputScale,
}

impl TrackingGame {
    /// The game of `plant` with adversary map `map`.
    pub fn new(plant: Plant, map: AdversaryMap) -> Self {
        Self {
            error: TrackingError::new(plant),
            map,
            scale: InputScale::SI,
        }
    }

    /// The same game in scaled inputs `ũ = S⁻¹ u` ([`InputScale`]): `g S`, and `k = g S` for
    /// the matched map (the force/torque map's channels stay in N and N m).
    pub fn with_input_scale(mut self, scale: InputScale) -> Self {
        self.scale = scale;
        self
    }

    /// The error system (its reference point is the one used here).
    pub fn tracking_error(&self) -> &TrackingError {
        &self.error
    }
}

impl DynSystem for TrackingGame {
    fn n(&self) -> usize {
        state::N_RIGID
    }
    fn m(&self) -> usize {
        4
    }
    fn p(&self) -> usize {
        self.map.channels()
    }
    fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], k: &mut [f64]) {
        self.error.eval_game(self.map, &self.scale, 0, x, f, g, k);
    }
    /// `k = g` for the matched map.
    fn adversary_matched(&self) -> bool {
        self.map == AdversaryMap::Matched
    }
}

impl TrackingError {
    /// Writes `[f(e); e[..ni]]`, `[g(e) S; 0]` and `[k(e); 0]` column-major with
    /// `n = 12 + ni` rows for the adversary map `map` (`ni = 0`: the 12-state game; the
    /// matched `k` is the scaled `g S`).
    #[allow(clippy::too_many_arguments)]
    fn eval_game(
        &self,
        map: AdversaryMap,
        scale: &InputScale,
        ni: usize,
        x: &[f64],
        f: &mut [f64],
        g: &mut [f64],
        k: &mut [f64],
    ) {
        const N: usize = state::N_RIGID;
        let n = N + ni;
        let e = RigidState::from_column_slice(&x[..N]);
        let (fe, mut gm) = self.drift_and_input_map(&e);
        scale.scale_columns(&mut gm);
        f[..N].copy_from_slice(fe.as_slice());
        if ni == 0 {
            // The 12-state game: fixed-size copies (no per-column loop).
            g[..N * 4].copy_from_slice(gm.as_slice());
            match map {
                AdversaryMap::Matched => k[..N * 4].copy_from_slice(gm.as_slice()),
                AdversaryMap::ForceTorque => {
                    k[..N * 6].copy_from_slice(self.force_torque_map().as_slice())
                }
            }
            return;
        }
        f[N..n].copy_from_slice(&x[..ni]);
        write_rows(gm.as_slice(), N, n, &mut g[..n * 4]);
        match map {
            AdversaryMap::Matched => write_rows(gm.as_slice(), N, n, &mut k[..n * 4]),
            AdversaryMap::ForceTorque => {
                let km = self.force_torque_map();
                write_rows(km.as_slice(), N, n, &mut k[..n * 6]);
            }
        }
    }
}

/// The tracking-error game augmented with the integral of the position error (and
/// optionally the yaw error): `n = 12 + ni` states, `ξ̇ = e[..ni]` (module docs).
///
/// The components integrated are the first `ni` of `e = [x, y, z, ψ, θ, φ, ...]` (DESIGN.md
/// §2 order): `ni = 3` is the position, `ni = 4` adds the yaw.
#[derive(Clone, Debug)]
pub struct IntegralTrackingError {
    inner: TrackingError,
    map: AdversaryMap,
    scale: InputScale,
    ni: usize,
}

impl IntegralTrackingError {
    /// Number of integrated components without yaw (the position).
    pub const POSITION: usize = 3;
    /// Number of integrated components with yaw (position and yaw).
    pub const POSITION_YAW: usize = 4;

    /// The augmented game of `plant` with adversary map `map`, integrating the position
    /// error and, if `yaw`, the yaw error.
    pub fn new(plant: Plant, map: AdversaryMap, yaw: bool) -> Self {
        Self {
            inner: TrackingError::new(plant),
            map,
            scale: InputScale::SI,
            ni: if yaw {
                Self::POSITION_YAW
            } else {
                Self::POSITION
            },
        }
    }

    /// The same game in scaled inputs ([`TrackingGame::with_input_scale`]).
    pub fn with_input_scale(mut self, scale: InputScale) -> Self {
        self.scale = scale;
        self
    }

    /// The underlying 12-state error system (its reference point is the one used here).
    pub fn tracking_error(&self) -> &TrackingError {
        &self.inner
    }

    /// Number of integral states `ni` (3 or 4).
    pub fn integral_states(&self) -> usize {
        self.ni
    }
}

impl DynSystem for IntegralTrackingError {
    fn n(&self) -> usize {
        state::N_RIGID + self.ni
    }
    fn m(&self) -> usize {
        4
    }
    fn p(&self) -> usize {
        self.map.channels()
    }
    /// `f_aug = [f(e); e[..ni]]`, `g_aug = [g(e); 0]`, `k_aug = [k(e); 0]`, column-major with
    /// `n = 12 + ni` rows; the 12-state part is [`TrackingError`]'s, so without the integral
    /// rows it is bit-identical to the 12-state game.
    fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], k: &mut [f64]) {
        self.inner
            .eval_game(self.map, &self.scale, self.ni, x, f, g, k);
    }
    /// `k_aug = g_aug` for the matched map.
    fn adversary_matched(&self) -> bool {
        self.map == AdversaryMap::Matched
    }
}

/// Copies a column-major `rows x c` matrix into a column-major `n x c` one (`n >= rows`),
/// zeroing the extra rows.
fn write_rows(src: &[f64], rows: usize, n: usize, dst: &mut [f64]) {
    for (dcol, scol) in dst.chunks_exact_mut(n).zip(src.chunks_exact(rows)) {
        dcol[..rows].copy_from_slice(scol);
        dcol[rows..].iter_mut().for_each(|v| *v = 0.0);
    }
}
