//! Minimum-snap / minimum-jerk piecewise polynomial through waypoints, at rest at both ends.
//!
//! For each flat output `y ∈ {x, y, z, ψ}` independently, the trajectory minimises
//! `∫ (y^(k))² dt` (`k = 4` snap, `k = 3` jerk) over all `H^k` functions that pass through the
//! waypoints at their times and have derivatives `1 .. k-1` zero at the first and last one.
//! The minimiser is the interpolating spline of degree `2k - 1` that is `C^(2k-2)` at every
//! interior knot (the Euler-Lagrange equation `y^(2k) = 0` on each segment, with the natural
//! conditions at the free interior derivatives; de Boor, *A Practical Guide to Splines*,
//! ch. XIII). So minimum snap is a degree-7 spline, `C^6` at the knots; minimum jerk a
//! degree-5 spline, `C^4`. The 2k coefficients of each segment are found by one banded LU
//! solve at construction (all four outputs share the matrix; ordered knot by knot, each
//! condition couples two neighbouring segments); evaluation is allocation-free.
//!
//! Outside `[t_first, t_last]` the trajectory holds the end waypoint at rest.
//!
//! Conditioning: the exact minimum-snap coefficients grow like the ratio of adjacent segment
//! durations to the 6th power. Ratios up to ~1e3 build fine; beyond, construction returns
//! [`ReferenceError::SingularKnots`] rather than a trajectory that misses its waypoints
//! (accepted only with a backward error below 1e-10 and the waypoints met to 1e-8 of the data
//! scale). Banded LU with partial pivoting: cost linear in the number of segments.

use super::band::Band;
use super::{FlatOutput, FlatReference, ReferenceError};
use alloc::vec;
use alloc::vec::Vec;
use saddle_core::check::{finite, finite_all, FieldError};
use saddle_core::math::{Real, Vector3};

/// Largest number of coefficients per segment (degree 7).
const MAX_COEFFS: usize = 8;
/// Flat outputs interpolated: x, y, z, ψ.
const AXES: usize = 4;

/// A waypoint: where to be, facing where, and when.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Waypoint {
    /// Time (s); strictly increasing along the list.
    pub time: Real,
    /// Position (m, NED).
    pub position: Vector3<Real>,
    /// Heading (rad), interpolated as given (not wrapped: unwrap the list yourself).
    pub yaw: Real,
}

impl Waypoint {
    /// A waypoint.
    pub fn new(time: Real, position: Vector3<Real>, yaw: Real) -> Self {
        Self {
            time,
            position,
            yaw,
        }
    }
}

/// Which derivative's energy the polynomial minimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Smoothness {
    /// Minimise `∫ snap²`: degree 7, `C^6` at interior knots, velocity, acceleration and
    /// jerk zero at both ends.
    #[default]
    MinimumSnap,
    /// Minimise `∫ jerk²`: degree 5, `C^4` at interior knots, velocity and acceleration zero
    /// at both ends (the snap jumps at the ends then).
    MinimumJerk,
}

impl Smoothness {
    /// The derivative `k` whose square is integrated (4 for snap, 3 for jerk).
    pub const fn minimised_derivative(self) -> usize {
        match self {
            Smoothness::MinimumSnap => 4,
            Smoothness::MinimumJerk => 3,
        }
    }

    /// Polynomial degree `2k - 1` of each segment.
    pub const fn degree(self) -> usize {
        2 * self.minimised_derivative() - 1
    }

    /// Highest derivative continuous at interior knots, `2k - 2`.
    pub const fn continuity(self) -> usize {
        2 * self.minimised_derivative() - 2
    }
}

/// A minimum-snap or minimum-jerk trajectory through waypoints (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct PolynomialTrajectory {
    smoothness: Smoothness,
    /// Knot times `t_0 < ... < t_n`.
    times: Vec<Real>,
    /// Per segment, per axis (x, y, z, ψ): coefficients `c_j` of `Σ c_j τ^j`, with the local
    /// time `τ = (t - t_i) / (t_{i+1} - t_i) ∈ [0, 1]` (unused high coefficients are zero).
    coeffs: Vec<[[Real; MAX_COEFFS]; AXES]>,
}

/// Falling factorial `j (j-1) ... (j-r+1)` = `j! / (j-r)!` (1 for `r = 0`, 0 for `r > j`).
const fn falling_const(j: usize, r: usize) -> Real {
    if r > j {
        return 0.0;
    }
    let mut p = 1.0;
    let mut m = 0;
    while m < r {
        p *= (j - m) as Real;
        m += 1;
    }
    p
}

/// `FALLING[r][j] = j! / (j-r)!`, the factor of `c_j τ^(j-r)` in the r-th derivative.
const FALLING: [[Real; MAX_COEFFS]; MAX_COEFFS] = {
    let mut t = [[0.0; MAX_COEFFS]; MAX_COEFFS];
    let mut r = 0;
    while r < MAX_COEFFS {
        let mut j = 0;
        while j < MAX_COEFFS {
            t[r][j] = falling_const(j, r);
            j += 1;
        }
        r += 1;
    }
    t
};

/// Falling factorial `j! / (j-r)!` for `j, r < 8` (table lookup).
#[inline]
fn falling(j: usize, r: usize) -> Real {
    FALLING[r][j]
}

impl PolynomialTrajectory {
    /// Builds the trajectory through `waypoints` (at least 2, strictly increasing times,
    /// finite values). Allocates; solves one banded `2kn x 2kn` system for `n` segments.
    pub fn new(waypoints: &[Waypoint], smoothness: Smoothness) -> Result<Self, ReferenceError> {
        validate_waypoints(waypoints)?;
        let k = smoothness.minimised_derivative();
        let nc = 2 * k;
        let n = waypoints.len() - 1;
        let size = nc * n;
        let h: Vec<Real> = waypoints
            .windows(2)
            .map(|w| w[1].time - w[0].time)
            .collect();

        // The conditions, knot by knot, so that each row couples at most two neighbouring
        // segments and the matrix is banded: at each knot the interpolation of the segment
        // ending there, the continuity rows, the interpolation of the segment starting there;
        // at the ends, the rest conditions.
        let values = |w: &Waypoint| [w.position.x, w.position.y, w.position.z, w.yaw];
        let mut rows: Vec<Row> = Vec::with_capacity(size);
        let start_of = |i: usize| Row::interpolation(vec![(i * nc, 1.0)], values(&waypoints[i]));
        let end_of = |i: usize| {
            Row::interpolation(
                (0..nc).map(|j| (i * nc + j, 1.0)).collect(),
                values(&waypoints[i + 1]),
            )
        };
        rows.push(start_of(0));
        // Rest at both ends: derivatives 1 .. k-1 vanish (the scale 1/h^r drops out).
        for r in 1..k {
            rows.push(Row::condition(vec![(r, falling(r, r))]));
        }
        for i in 1..n {
            rows.push(end_of(i - 1));
            // Continuity of derivatives 1 .. 2k-2 at knot i. In local time,
            // y_{i-1}^(r)(1) / h_{i-1}^r = y_i^(r)(0) / h_i^r; multiplied through by
            // h_{i-1}^r and scaled to unit max-norm for conditioning.
            let ratio = h[i - 1] / h[i];
            for r in 1..=smoothness.continuity() {
                let mut entries: Vec<(usize, Real)> =
                    (r..nc).map(|j| ((i - 1) * nc + j, falling(j, r))).collect();
                entries.push((i * nc + r, -falling(r, r) * libm::pow(ratio, r as Real)));
                rows.push(Row::condition(entries).normalised());
            }
            rows.push(start_of(i));
        }
        rows.push(end_of(n - 1));
        for r in 1..k {
            rows.push(Row::condition(
                (r..nc).map(|j| ((n - 1) * nc + j, falling(j, r))).collect(),
            ));
        }
        debug_assert_eq!(rows.len(), size);

        let (mut kl, mut ku) = (0, 0);
        for (i, row) in rows.iter().enumerate() {
            for &(j, _) in &row.entries {
                kl = kl.max(i.saturating_sub(j));
                ku = ku.max(j.saturating_sub(i));
            }
        }
        let mut a = Band::zeros(size, kl, ku);
        let mut b = vec![0.0; size * AXES];
        for (i, row) in rows.iter().enumerate() {
            for &(j, v) in &row.entries {
                a.set(i, j, v);
            }
            b[i * AXES..(i + 1) * AXES].copy_from_slice(&row.rhs);
        }

        let singular = || {
            let shortest = h.iter().copied().fold(Real::INFINITY, Real::min);
            let longest = h.iter().copied().fold(0.0, Real::max);
            ReferenceError::SingularKnots { shortest, longest }
        };
        let x = a.solve(&b, AXES).ok_or_else(singular)?;
        // A numerically singular LU can still return garbage: accept the solve only if its
        // normwise backward error |A x - b| / (|A| |x| + |b|) (infinity norms) is at the
        // level of a backward-stable LU (~n ε, 1e-13 for 50 segments); 1e-10 leaves margin.
        // Besides, the waypoints must be met in data units (the interpolation rows): 1e-8 of
        // the data scale. A small backward error alone does not ensure it when the
        // coefficients are huge: segment durations differing by ~1e4 make the exact
        // minimum-snap coefficients grow like that ratio to the 6th power.
        let amax = |v: &[Real]| v.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
        let r = a.residual(&x, &b, AXES);
        let backward = amax(&r) / (a.norm_inf() * amax(&x) + amax(&b)).max(Real::MIN_POSITIVE);
        let interpolation = rows
            .iter()
            .enumerate()
            .filter(|(_, row)| row.interpolation)
            .map(|(i, _)| amax(&r[i * AXES..(i + 1) * AXES]))
            .fold(0.0, Real::max);
        if !x.iter().all(|v| v.is_finite())
            || backward > 1e-10
            || interpolation > 1e-8 * (1.0 + amax(&b))
        {
            return Err(singular());
        }

        let mut coeffs = Vec::with_capacity(n);
        for i in 0..n {
            let mut seg = [[0.0; MAX_COEFFS]; AXES];
            for (ax, c) in seg.iter_mut().enumerate() {
                for (j, cj) in c.iter_mut().take(nc).enumerate() {
                    *cj = x[(i * nc + j) * AXES + ax];
                }
            }
            coeffs.push(seg);
        }
        Ok(Self {
            smoothness,
            times: waypoints.iter().map(|w| w.time).collect(),
            coeffs,
        })
    }

    /// The smoothness this trajectory was built with.
    pub fn smoothness(&self) -> Smoothness {
        self.smoothness
    }

    /// Knot (waypoint) times.
    pub fn knot_times(&self) -> &[Real] {
        &self.times
    }

    /// Number of polynomial segments (waypoints - 1).
    pub fn segments(&self) -> usize {
        self.coeffs.len()
    }

    /// Time of the first waypoint.
    pub fn start_time(&self) -> Real {
        self.times[0]
    }

    /// Time of the last waypoint.
    pub fn end_time(&self) -> Real {
        self.times[self.times.len() - 1]
    }

    /// Segment index and its duration for `t` in `[t_0, t_n]` (the right one at a knot).
    #[inline]
    fn locate(&self, t: Real) -> (usize, Real) {
        let n = self.coeffs.len();
        let i = self.times[1..n].partition_point(|&tk| tk <= t);
        (i, self.times[i + 1] - self.times[i])
    }

    /// Derivative `order` (0 = value) of output `axis` (0 = x, 1 = y, 2 = z, 3 = ψ) at `t`,
    /// for any order (zero beyond the degree). Outside the time span: the end value at rest.
    pub fn derivative(&self, axis: usize, order: usize, t: Real) -> Real {
        let axis = axis.min(AXES - 1);
        let n = self.coeffs.len();
        let nc = 2 * self.smoothness.minimised_derivative();
        let (seg, tau) = if t < self.times[0] || t > self.times[n] {
            if order > 0 {
                return 0.0;
            }
            if t < self.times[0] {
                (0, 0.0)
            } else {
                (n - 1, 1.0)
            }
        } else {
            let (i, h) = self.locate(t);
            (i, (t - self.times[i]) / h)
        };
        let h = self.times[seg + 1] - self.times[seg];
        eval_local(&self.coeffs[seg][axis], nc, order, tau) * inv_pow(h, order)
    }
}

impl PolynomialTrajectory {
    /// Derivative `order` of output `axis` on segment `segment` at local time
    /// `tau ∈ [0, 1]` (0 = the segment's first knot, 1 = its last), or `None` for a segment or
    /// axis out of range. Evaluates one polynomial piece exactly, so one-sided limits at a
    /// knot (`tau = 1` of the left piece, `tau = 0` of the right) can be compared.
    pub fn segment_derivative(
        &self,
        segment: usize,
        axis: usize,
        order: usize,
        tau: Real,
    ) -> Option<Real> {
        let c = self.coeffs.get(segment)?.get(axis)?;
        let h = self.times[segment + 1] - self.times[segment];
        let nc = 2 * self.smoothness.minimised_derivative();
        Some(eval_local(c, nc, order, tau) * inv_pow(h, order))
    }
}

/// Derivative `order` with respect to the local time `τ` of `Σ_{j<nc} c_j τ^j`, by Horner.
#[inline]
fn eval_local(c: &[Real; MAX_COEFFS], nc: usize, order: usize, tau: Real) -> Real {
    if order >= nc {
        return 0.0;
    }
    let f = &FALLING[order];
    let mut acc = 0.0;
    for j in (order..nc).rev() {
        acc = acc * tau + f[j] * c[j];
    }
    acc
}

/// `h^-r`, the chain-rule factor from local time `τ = (t - t_i) / h` to `t`.
#[inline]
fn inv_pow(h: Real, r: usize) -> Real {
    let inv = 1.0 / h;
    let mut p = 1.0;
    for _ in 0..r {
        p *= inv;
    }
    p
}

/// One condition on the coefficients: its non-zero entries, its right-hand side for the four
/// outputs, and whether it makes a segment meet a waypoint.
struct Row {
    entries: Vec<(usize, Real)>,
    rhs: [Real; AXES],
    interpolation: bool,
}

impl Row {
    fn interpolation(entries: Vec<(usize, Real)>, rhs: [Real; AXES]) -> Self {
        Self {
            entries,
            rhs,
            interpolation: true,
        }
    }

    /// A homogeneous condition (continuity or rest).
    fn condition(entries: Vec<(usize, Real)>) -> Self {
        Self {
            entries,
            rhs: [0.0; AXES],
            interpolation: false,
        }
    }

    /// Scaled to unit max-norm (its right-hand side is zero), for conditioning.
    fn normalised(mut self) -> Self {
        let m = self.entries.iter().fold(0.0, |m: Real, e| m.max(e.1.abs()));
        if m > 0.0 {
            for e in &mut self.entries {
                e.1 /= m;
            }
        }
        self
    }
}

fn validate_waypoints(waypoints: &[Waypoint]) -> Result<(), ReferenceError> {
    if waypoints.len() < 2 {
        return Err(ReferenceError::TooFewWaypoints {
            count: waypoints.len(),
        });
    }
    for (index, w) in waypoints.iter().enumerate() {
        // The path is built only when a check fails.
        let under = |e: FieldError| {
            let path = alloc::format!("waypoints[{index}].{}", e.field);
            e.renamed(path)
        };
        finite("time", w.time).map_err(under)?;
        finite_all("position", w.position.as_slice()).map_err(under)?;
        finite("yaw", w.yaw).map_err(under)?;
        if index > 0 {
            let previous = waypoints[index - 1].time;
            if w.time <= previous {
                return Err(ReferenceError::NonIncreasingTime {
                    index,
                    time: w.time,
                    previous,
                });
            }
        }
    }
    Ok(())
}

impl FlatReference for PolynomialTrajectory {
    fn flat(&self, t: Real) -> FlatOutput {
        let n = self.coeffs.len();
        if t < self.times[0] || t > self.times[n] {
            let (seg, tau) = if t < self.times[0] {
                (0, 0.0)
            } else {
                (n - 1, 1.0)
            };
            let nc = 2 * self.smoothness.minimised_derivative();
            let c = &self.coeffs[seg];
            let p = |ax: usize| eval_local(&c[ax], nc, 0, tau);
            return FlatOutput::at_rest(Vector3::new(p(0), p(1), p(2)), p(3));
        }
        let (seg, h) = self.locate(t);
        let tau = (t - self.times[seg]) / h;
        let nc = 2 * self.smoothness.minimised_derivative();
        let c = &self.coeffs[seg];
        let mut d = [[0.0; AXES]; 5];
        for (order, row) in d.iter_mut().enumerate() {
            let scale = inv_pow(h, order);
            for (ax, v) in row.iter_mut().enumerate() {
                *v = eval_local(&c[ax], nc, order, tau) * scale;
            }
        }
        let v3 = |r: &[Real; AXES]| Vector3::new(r[0], r[1], r[2]);
        FlatOutput {
            position: v3(&d[0]),
            velocity: v3(&d[1]),
            acceleration: v3(&d[2]),
            jerk: v3(&d[3]),
            snap: v3(&d[4]),
            yaw: d[0][3],
            yaw_rate: d[1][3],
            yaw_acceleration: d[2][3],
        }
    }
}
