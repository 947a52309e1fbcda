//! Quadratic monomials plus the centred output units of a frozen tanh network: a critic basis
//! richer than `eᵀPe` whose weights are still learned linearly (eq. 30).

use alloc::vec;
use alloc::vec::Vec;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{is_kept_mark, mark_part, Basis, BasisError, QuadraticBasis, KEPT_MARK};
use crate::math::{dot, same_bits, Real};

/// Largest width of either hidden layer.
///
/// [`Basis::eval`] and [`Basis::jacobian`] take no scratch argument, so they keep the hidden
/// activations in stack arrays of this many entries (2 KiB each); the products and the
/// Hessian use the caller's scratch instead.
pub const MAX_WIDTH: usize = 256;

/// Input scales `c` of the quadrotor's 12-state tracking error, in the error's order
/// (DESIGN.md §2: `[x, y, z, ψ, θ, φ, v_x, v_y, v_z, p, q, r]`).
///
/// The network sees `e_j / c_j`, so position errors up to 25 m, yaw up to `π`, roll and pitch
/// up to 0.7 rad, velocities up to 5 m/s and body rates up to 3 rad/s all enter as `|u_j| <= 1`,
/// where the Glorot-scaled first layer of [`QuadraticNetworkBasis::random`] neither
/// saturates nor stays linear.
pub const QUADROTOR_INPUT_SCALES: [Real; 12] = [
    25.0,
    25.0,
    25.0,
    core::f64::consts::PI,
    0.7,
    0.7,
    5.0,
    5.0,
    5.0,
    3.0,
    3.0,
    3.0,
];

/// Half-width of the uniform distribution of the biases drawn by
/// [`QuadraticNetworkBasis::random`].
///
/// Zero biases (Glorot's convention) would make every unit an odd function of `e`, so the
/// features could not represent the asymmetric parts of the error game's value (gravity, a
/// thrust that cannot pull). Biases in `[-1, 1]` put each unit's bend inside the scaled
/// envelope, where `tanh''` is largest near `|z| ≈ 0.66`.
pub const INIT_BIAS_HALF_WIDTH: Real = 1.0;

/// The units' activation `tanh z = 1 - 2 / (e^{2z} + 1)`, through one `exp`.
///
/// `libm::tanh` spends most of its time in `expm1`, which it needs for full relative
/// accuracy near `z = 0`; the features only need absolute accuracy (a unit's value is
/// weighted and summed, and the biases put `z` at O(1)), and this form is within a few
/// ulps of 1 absolutely everywhere, and exact at the saturation limits (`exp` overflows to
/// `inf`, giving 1; underflows to 0, giving -1). The centring subtracts `h(0)` computed with
/// the same function, so the features still vanish exactly at the reference.
#[inline]
fn activation(z: Real) -> Real {
    1.0 - 2.0 / (libm::exp(2.0 * z) + 1.0)
}

/// Shape of the network `n -> H1 -> H2`: state dimension and hidden widths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetworkDims {
    /// State dimension `n` (the network's input width).
    pub n: usize,
    /// Width `H1` of the first hidden layer.
    pub h1: usize,
    /// Width `H2` of the second hidden layer, whose units are the network features.
    pub h2: usize,
}

impl NetworkDims {
    /// Length of the flat parameter vector `θ = [W1, b1, W2, b2]`:
    /// `H1 n + H1 + H2 H1 + H2` (layout in [`QuadraticNetworkBasis::params`]).
    pub fn param_len(&self) -> usize {
        self.h1 * self.n + self.h1 + self.h2 * self.h1 + self.h2
    }

    /// Number of basis functions `L = n(n+1)/2 + H2`.
    pub fn basis_len(&self) -> usize {
        self.n * (self.n + 1) / 2 + self.h2
    }

    fn validate(&self) -> Result<(), BasisError> {
        if self.n == 0 {
            return Err(BasisError::ZeroDim);
        }
        for (layer, got) in [(1, self.h1), (2, self.h2)] {
            if got == 0 || got > MAX_WIDTH {
                return Err(BasisError::HiddenWidth {
                    layer,
                    got,
                    max: MAX_WIDTH,
                });
            }
        }
        Ok(())
    }
}

/// `φ(e) = [eᵢeⱼ (i <= j); h̃(e)]`: the quadratic basis followed by the `H2` centred output
/// units of a frozen two-layer tanh network.
///
/// The network is `h(e) = tanh(W2 tanh(W1 (e ⊘ c) + b1) + b2)` with fixed per-state input
/// scales `c` (e.g. [`QUADROTOR_INPUT_SCALES`]); the learner's critic weights multiply its
/// last hidden layer, so `V̂ = Wᵀφ` stays linear in `W` (eq. 30) and every critic law and the
/// least-squares targets apply unchanged. Only `W` is learned online; `θ = (W1, b1, W2, b2)`
/// is frozen (drawn by [`random`](Self::random) or pre-trained offline and loaded with
/// [`from_params`](Self::from_params)).
///
/// **Centring.** A value function has its minimum at the reference, `V(0) = 0` and
/// `∇V(0) = 0`. Each feature is therefore the remainder of its first-order Taylor expansion,
/// `h̃_k(e) = h_k(e) - h_k(0) - ∇h_k(0) e`, which vanishes with its gradient at `e = 0` for
/// every `θ`, so `V̂(0) = 0` and `∇V̂(0) = 0` hold for any critic weights (and the greedy
/// policies (20)-(21) command `u_d` on the reference). `h(0)` and `∇h(0)` are computed once
/// in the constructor by the same arithmetic as [`Basis::eval`] and [`Basis::jacobian`], so
/// at `e = 0` those two return exactly zero for the network part. The Hessian at the
/// reference is `∇²V̂(0) = 2P + Σ_k w_k ∇²h_k(0)`: the quadratic part's `P` is the local
/// (LQR) value only when the feature weights are zero. Centring to second order as well
/// would decouple the two, but the subtracted quadratic would make each feature grow like
/// `|e|²` far out instead of `|e|`, and cost `H2 n²` per evaluation.
///
/// **Cost.** `∇V̂ = ∇φᵀw` ([`Basis::jacobian_tr_mul`], the policies' hot path) is one forward
/// and one reverse pass, `O(n H1 + H1 H2 + n H2)`; `∇φ v` ([`Basis::jacobian_mul`], the
/// regressor (32)) is one forward pass and one tangent pass of the same order. Both work in
/// the caller's scratch ([`Basis::scratch_len`]), which also keeps the last forward pass
/// (`x` and both layers' activations, tagged with this network): a call at the same `x`
/// skips it, the tanh units being most of the cost, and the learner's regressor always
/// follows its greedy pair at the same state. A stored point's own scratch
/// ([`Basis::mark_kept`], [`Basis::kept_scratch_len`]) also keeps the features' Jacobian at
/// its state (`H2 n`, computed once per state in `O(H2 H1 n)`), and both products there are
/// `O(L n)`. No method allocates after construction.
///
/// **Quadratic form.** [`Basis::quadratic_form`] reports `V̂ = eᵀPe` only when every feature
/// weight is exactly zero: then `V̂` *is* the quadratic part's form for every `e` (the
/// features are finite, so `0 · h̃_k = 0`), and the learner's value-sign guard can test it
/// everywhere by Cholesky rather than at sampled points. With any nonzero feature weight
/// the form is not quadratic and it returns false.
///
/// ```
/// use saddle_core::basis::{Basis, NetworkDims, QuadraticNetworkBasis};
///
/// let dims = NetworkDims { n: 2, h1: 8, h2: 4 };
/// let b = QuadraticNetworkBasis::random(dims, &[1.0, 1.0], 7).unwrap();
/// assert_eq!(b.len(), 3 + 4); // x1², x1x2, x2², then h1..h4
///
/// // Every feature vanishes at the reference, and so does the critic's gradient.
/// let mut phi = [1.0; 7];
/// b.eval(&[0.0, 0.0], &mut phi);
/// assert!(phi.iter().all(|&p| p == 0.0));
/// let mut grad = [1.0; 2];
/// let mut scratch = vec![0.0; b.scratch_len()];
/// b.jacobian_tr_mul(&[0.0, 0.0], &[1.0; 7], &mut grad, &mut scratch);
/// assert!(grad.iter().all(|g| g.abs() < 1e-15));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct QuadraticNetworkBasis {
    dims: NetworkDims,
    quad: QuadraticBasis,
    /// `θ = [W1, b1, W2, b2]`, the layout of [`params`](Self::params).
    params: Vec<Real>,
    /// Input scales `c` (length `n`).
    scales: Vec<Real>,
    /// `A = W1 diag(1/c)` (row-major `H1 x n`): the first layer as seen by `e`.
    a: Vec<Real>,
    /// `h(0)` (length `H2`).
    h0: Vec<Real>,
    /// `∇h(0)` (row-major `H2 x n`).
    g0: Vec<Real>,
    /// The bits of the tag that marks this network's forward pass in a caller's scratch
    /// (`forward`): a quiet NaN whose payload hashes `θ` and `c`, so that no value a
    /// computation writes there can equal it, and equal networks share it.
    cache_tag: u64,
}

impl QuadraticNetworkBasis {
    /// Builds the basis from explicit layers: `w1` row-major `H1 x n`, `b1` of length `H1`,
    /// `w2` row-major `H2 x H1`, `b2` of length `H2`, and the input scales `c` (length `n`).
    ///
    /// The dimensions are read from `scales`, `b1` and `b2`. Rejects `n = 0`, a hidden width
    /// of 0 or above [`MAX_WIDTH`], a matrix of the wrong size, a scale that is not finite
    /// and positive, and a non-finite parameter.
    pub fn from_layers(
        w1: &[Real],
        b1: &[Real],
        w2: &[Real],
        b2: &[Real],
        scales: &[Real],
    ) -> Result<Self, BasisError> {
        let dims = NetworkDims {
            n: scales.len(),
            h1: b1.len(),
            h2: b2.len(),
        };
        dims.validate()?;
        let NetworkDims { n, h1, h2 } = dims;
        for (what, got, expected) in [
            ("W1 (H1 x n, row-major)", w1.len(), h1 * n),
            ("W2 (H2 x H1, row-major)", w2.len(), h2 * h1),
        ] {
            if got != expected {
                return Err(BasisError::Dimension {
                    what,
                    got,
                    expected,
                });
            }
        }
        let mut params = Vec::with_capacity(dims.param_len());
        for (what, part) in [("W1", w1), ("b1", b1), ("W2", w2), ("b2", b2)] {
            if let Some(index) = part.iter().position(|v| !v.is_finite()) {
                return Err(BasisError::NonFiniteParameter { what, index });
            }
            params.extend_from_slice(part);
        }
        Self::build(dims, scales, params)
    }

    /// Builds the basis from the flat parameter vector `θ` of [`params`](Self::params) (length
    /// [`NetworkDims::param_len`]) and the input scales `c` (length `n`).
    ///
    /// Rejects what [`from_layers`](Self::from_layers) rejects; a non-finite entry is reported
    /// by its index in `θ`.
    pub fn from_params(
        dims: NetworkDims,
        scales: &[Real],
        params: &[Real],
    ) -> Result<Self, BasisError> {
        dims.validate()?;
        if params.len() != dims.param_len() {
            return Err(BasisError::Dimension {
                what: "network parameters θ",
                got: params.len(),
                expected: dims.param_len(),
            });
        }
        if let Some(index) = params.iter().position(|v| !v.is_finite()) {
            return Err(BasisError::NonFiniteParameter {
                what: "network parameters θ",
                index,
            });
        }
        Self::build(dims, scales, params.to_vec())
    }

    /// A network drawn from a [`ChaCha8Rng`] seeded with `seed`: Glorot-uniform weights,
    /// `W_l ~ U(-a_l, a_l)` with `a_l = sqrt(6 / (fan_in + fan_out))`, and biases
    /// `~ U(-b, b)` with `b` = [`INIT_BIAS_HALF_WIDTH`].
    ///
    /// Entries are drawn in the order of `θ` ([`params`](Self::params)), so the same seed
    /// and dimensions give bit-identical parameters on every platform.
    pub fn random(dims: NetworkDims, scales: &[Real], seed: u64) -> Result<Self, BasisError> {
        dims.validate()?;
        let NetworkDims { n, h1, h2 } = dims;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let glorot = |fan_in: usize, fan_out: usize| libm::sqrt(6.0 / (fan_in + fan_out) as Real);
        let b = INIT_BIAS_HALF_WIDTH;
        let mut params = Vec::with_capacity(dims.param_len());
        for (count, half) in [
            (h1 * n, glorot(n, h1)),
            (h1, b),
            (h2 * h1, glorot(h1, h2)),
            (h2, b),
        ] {
            params.extend((0..count).map(|_| rng.random_range(-half..half)));
        }
        Self::build(dims, scales, params)
    }

    /// Checks the scales, then computes the derived data: `A = W1 diag(1/c)`, `h(0)` and
    /// `∇h(0)` by the evaluation code itself, so the centring cancels exactly at `e = 0`.
    fn build(dims: NetworkDims, scales: &[Real], params: Vec<Real>) -> Result<Self, BasisError> {
        let NetworkDims { n, h1, h2 } = dims;
        if scales.len() != n {
            return Err(BasisError::Dimension {
                what: "input scales c",
                got: scales.len(),
                expected: n,
            });
        }
        // A subnormal scale is refused too: its inverse overflows to infinity.
        if let Some(index) = scales.iter().position(|c| !(c.is_normal() && *c > 0.0)) {
            return Err(BasisError::InputScale { index });
        }
        let inv: Vec<Real> = scales.iter().map(|c| 1.0 / c).collect();
        let a = params[..h1 * n]
            .chunks_exact(n)
            .flat_map(|row| row.iter().zip(&inv).map(|(w, s)| w * s))
            .collect();
        // FNV-1a over the parameters' and the scales' bits.
        let hash = params
            .iter()
            .chain(scales)
            .fold(0xcbf2_9ce4_8422_2325_u64, |h, v| {
                (h ^ v.to_bits()).wrapping_mul(0x0000_0100_0000_01b3)
            });
        let mut basis = Self {
            dims,
            quad: QuadraticBasis::new(n),
            params,
            scales: scales.to_vec(),
            a,
            h0: vec![0.0; h2],
            g0: vec![0.0; h2 * n],
            cache_tag: 0x7ff8_0000_0000_0000 | (hash & 0x0007_ffff_ffff_ffff) | 1,
        };
        // With h(0) = 0 and ∇h(0) = 0 stored, eval and jacobian at 0 return h(0) and ∇h(0)
        // exactly (x - 0 = x, and every product with e = 0 is zero).
        let zero = vec![0.0; n];
        let q = basis.quad.len();
        let mut phi = vec![0.0; q + h2];
        basis.eval(&zero, &mut phi);
        let mut jac = vec![0.0; (q + h2) * n];
        basis.jacobian(&zero, &mut jac);
        basis.h0.copy_from_slice(&phi[q..]);
        basis.g0.copy_from_slice(&jac[q * n..]);
        Ok(basis)
    }

    /// The network's shape.
    pub fn dims(&self) -> NetworkDims {
        self.dims
    }

    /// The flat network parameters `θ`, in this order (all matrices row-major):
    ///
    /// | block | entries | offset |
    /// |---|---|---|
    /// | `W1` (`H1 x n`), `(W1)_ij` at `i n + j` | `H1 n` | 0 |
    /// | `b1` | `H1` | `H1 n` |
    /// | `W2` (`H2 x H1`), `(W2)_ki` at `k H1 + i` | `H2 H1` | `H1 (n + 1)` |
    /// | `b2` | `H2` | `H1 (n + 1) + H2 H1` |
    ///
    /// The input scales are not part of `θ`: they fix the units the network sees and are
    /// not trained ([`input_scales`](Self::input_scales)). A weights file stores the dims,
    /// the scales and `θ`; [`from_params`](Self::from_params) rebuilds the same basis.
    pub fn params(&self) -> &[Real] {
        &self.params
    }

    /// The input scales `c` (the network sees `e ⊘ c`).
    pub fn input_scales(&self) -> &[Real] {
        &self.scales
    }

    /// First-layer weights `W1`, row-major `H1 x n`.
    pub fn w1(&self) -> &[Real] {
        &self.params[..self.dims.h1 * self.dims.n]
    }

    /// First-layer biases `b1` (length `H1`).
    pub fn b1(&self) -> &[Real] {
        let o = self.dims.h1 * self.dims.n;
        &self.params[o..o + self.dims.h1]
    }

    /// Second-layer weights `W2`, row-major `H2 x H1`.
    pub fn w2(&self) -> &[Real] {
        let o = self.dims.h1 * (self.dims.n + 1);
        &self.params[o..o + self.dims.h2 * self.dims.h1]
    }

    /// Second-layer biases `b2` (length `H2`).
    pub fn b2(&self) -> &[Real] {
        let o = self.dims.h1 * (self.dims.n + 1) + self.dims.h2 * self.dims.h1;
        &self.params[o..o + self.dims.h2]
    }

    /// The quadratic part: terms `0..n(n+1)/2` of this basis are its terms, in its order.
    pub fn quadratic(&self) -> &QuadraticBasis {
        &self.quad
    }

    /// Scratch length (in `Real`s) of [`hessian`](Self::hessian): `2 H1 + H2 + H2 n`.
    pub fn hessian_scratch_len(&self) -> usize {
        let NetworkDims { n, h1, h2 } = self.dims;
        2 * h1 + h2 + h2 * n
    }

    /// Writes the Hessian `∇²V̂(x)` of `V̂ = wᵀφ` at `x`, row-major `n x n` (exactly
    /// symmetric), for the mixed derivatives of the HJI residual (eq. 28) in a pre-training.
    ///
    /// With `z1 = A x + b1`, `z2 = W2 tanh(z1) + b2`, `A = W1 diag(1/c)`, `σ = tanh`,
    /// `J2 = ∂z2/∂x = W2 diag(σ'(z1)) A` and feature weights `w_h`:
    ///
    /// ```text
    /// ∇²V̂ = ∇²(w_qᵀ q) + J2ᵀ diag(w_h ∘ σ''(z2)) J2 + Aᵀ diag(σ''(z1) ∘ W2ᵀ(w_h ∘ σ'(z2))) A
    /// ```
    ///
    /// (the centring is affine in `x` and drops out), with `σ' = 1 - σ²` and
    /// `σ'' = -2σσ'`. Cost `O(H2 H1 n + (H1 + H2) n²)`; `scratch` holds at least
    /// [`hessian_scratch_len`](Self::hessian_scratch_len) entries.
    pub fn hessian(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let NetworkDims { n, h1, h2 } = self.dims;
        let q = self.quad.len();
        let (x, out) = (&x[..n], &mut out[..n * n]);
        let (wq, wh) = (&w[..q], &w[q..q + h2]);
        // ∇²(Σ w_ij xᵢxⱼ): 2 w_ii on the diagonal, w_ij off it.
        let mut k = 0;
        for i in 0..n {
            out[i * n + i] = 2.0 * wq[k];
            k += 1;
            for j in i + 1..n {
                out[i * n + j] = wq[k];
                out[j * n + i] = wq[k];
                k += 1;
            }
        }
        let (a1, rest) = scratch[..self.hessian_scratch_len()].split_at_mut(h1);
        let (d1, rest) = rest.split_at_mut(h1);
        let (c2, j2) = rest.split_at_mut(h2);
        self.hidden1(x, a1);
        // c2 = w_h ∘ σ''(z2); d1 accumulates W2ᵀ (w_h ∘ σ'(z2)).
        d1.fill(0.0);
        for ((c, row), (&b, &wk)) in c2
            .iter_mut()
            .zip(self.w2().chunks_exact(h1))
            .zip(self.b2().iter().zip(wh))
        {
            let a = activation(dot(row, a1) + b);
            let s = 1.0 - a * a;
            *c = -2.0 * wk * a * s;
            let g = wk * s;
            for (d, &wki) in d1.iter_mut().zip(row) {
                *d += g * wki;
            }
        }
        // d1 ∘= σ''(z1), then a1 becomes σ'(z1).
        for (d, a) in d1.iter_mut().zip(a1.iter_mut()) {
            let s = 1.0 - *a * *a;
            *d *= -2.0 * *a * s;
            *a = s;
        }
        // J2 = W2 diag(σ'(z1)) A.
        for (jrow, w2row) in j2.chunks_exact_mut(n).zip(self.w2().chunks_exact(h1)) {
            jrow.fill(0.0);
            for ((&wki, &s), arow) in w2row.iter().zip(a1.iter()).zip(self.a.chunks_exact(n)) {
                let c = wki * s;
                for (o, &aij) in jrow.iter_mut().zip(arow) {
                    *o += c * aij;
                }
            }
        }
        // Upper triangle of Σ_k c2_k J2_kᵀ J2_k + Σ_i d1_i A_iᵀ A_i, then mirrored.
        let terms = c2
            .iter()
            .zip(j2.chunks_exact(n))
            .chain(d1.iter().zip(self.a.chunks_exact(n)));
        for (&c, r) in terms {
            for (i, &ri) in r.iter().enumerate() {
                let ci = c * ri;
                for (o, &rj) in out[i * n + i..(i + 1) * n].iter_mut().zip(&r[i..]) {
                    *o += ci * rj;
                }
            }
        }
        for i in 0..n {
            for j in i + 1..n {
                out[j * n + i] = out[i * n + j];
            }
        }
    }

    /// `a1 = tanh(A x + b1)` (length `H1`).
    #[inline]
    fn hidden1(&self, x: &[Real], a1: &mut [Real]) {
        let n = self.dims.n;
        for ((a, row), &b) in a1
            .iter_mut()
            .zip(self.a.chunks_exact(n))
            .zip(self.b1().iter())
        {
            *a = activation(dot(row, x) + b);
        }
    }

    /// Length of the forward-pass cache at the end of the scratch: the tag, `x`, `σ(z1)` and
    /// `σ(z2)`.
    fn cache_len(&self) -> usize {
        1 + self.dims.n + self.dims.h1 + self.dims.h2
    }

    /// The activations `(σ(z1), σ(z2))` of both layers at `x`, kept in `cache`
    /// ([`Self::cache_len`] entries) and computed only when `cache` does not already hold
    /// them for this network at this `x` (bit for bit). The learner forms each point's
    /// regressor (eq. 32, [`Basis::jacobian_mul`]) right after its greedy pair (eqs 20-21,
    /// [`Basis::jacobian_tr_mul`]) at the same state with the same scratch, and the tanh
    /// units are most of either's cost, so the second pass reuses the first's. The values
    /// are the ones the pass would compute, so results do not depend on a hit.
    fn forward<'s>(&self, x: &[Real], cache: &'s mut [Real]) -> (&'s [Real], &'s [Real], bool) {
        let NetworkDims { n, h1, h2 } = self.dims;
        let (tag, rest) = cache.split_at_mut(1);
        let (xs, rest) = rest.split_at_mut(n);
        let (a1, rest) = rest.split_at_mut(h1);
        let a2 = &mut rest[..h2];
        let hit = tag[0].to_bits() == self.cache_tag && same_bits(xs, x);
        if !hit {
            self.hidden1(x, a1);
            for (a, (row, &b)) in a2.iter_mut().zip(self.w2().chunks_exact(h1).zip(self.b2())) {
                *a = activation(dot(row, a1) + b);
            }
            xs.copy_from_slice(x);
            tag[0] = Real::from_bits(self.cache_tag);
        }
        (a1, a2, hit)
    }

    /// Length of the kept part of a stored point's scratch, after [`Basis::scratch_len`]:
    /// its mark, whether the Jacobian below is that of the cached pass, and the network
    /// features' Jacobian `∂h̃/∂x` (`H2 x n`, row-major).
    fn kept_len(&self) -> usize {
        2 + self.dims.h2 * self.dims.n
    }

    /// The network features' Jacobian rows at the pass `(a1, a2)` into `jh` (`H2 x n`):
    /// `∂h̃_k/∂x = σ'(z2_k) Σ_i (W2)_ki σ'(z1_i) A_i - ∇h_k(0)`, `O(H2 H1 n)`.
    fn feature_jacobian(&self, a1: &[Real], a2: &[Real], jh: &mut [Real]) {
        let NetworkDims { n, h1, .. } = self.dims;
        for ((jrow, w2row), (&a, g0row)) in jh
            .chunks_exact_mut(n)
            .zip(self.w2().chunks_exact(h1))
            .zip(a2.iter().zip(self.g0.chunks_exact(n)))
        {
            jrow.fill(0.0);
            for ((&wki, &ai), arow) in w2row.iter().zip(a1).zip(self.a.chunks_exact(n)) {
                let c = wki * (1.0 - ai * ai);
                for (o, &aij) in jrow.iter_mut().zip(arow) {
                    *o += c * aij;
                }
            }
            let s = 1.0 - a * a;
            for (o, &g) in jrow.iter_mut().zip(g0row) {
                *o = s * *o - g;
            }
        }
    }

    /// The parts of a scratch: the work vectors, the pass's cache, and the kept part when
    /// the scratch is a marked stored point's ([`Basis::mark_kept`]).
    fn split_scratch<'s>(
        &self,
        scratch: &'s mut [Real],
    ) -> (&'s mut [Real], &'s mut [Real], Option<&'s mut [Real]>) {
        let (h1, h2) = (self.dims.h1, self.dims.h2);
        let (plain, rest) = scratch.split_at_mut(self.scratch_len());
        let (work, cache) = plain.split_at_mut(h1 + h2);
        let kept = rest
            .get_mut(..self.kept_len())
            .filter(|k| is_kept_mark(k[0]));
        (work, cache, kept)
    }

    /// The kept Jacobian at `x` (computing the pass and the Jacobian if the scratch holds
    /// another state's), for a marked scratch.
    fn kept_jacobian<'s>(
        &self,
        x: &[Real],
        cache: &mut [Real],
        kept: &'s mut [Real],
    ) -> &'s [Real] {
        let (a1, a2, hit) = self.forward(x, cache);
        let (flags, jh) = kept.split_at_mut(2);
        if !hit || !is_kept_mark(flags[1]) {
            self.feature_jacobian(a1, a2, jh);
            flags[1] = KEPT_MARK;
        }
        jh
    }
}

impl Basis for QuadraticNetworkBasis {
    fn dim(&self) -> usize {
        self.dims.n
    }

    fn len(&self) -> usize {
        self.dims.basis_len()
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let NetworkDims { n, h1, h2 } = self.dims;
        let q = self.quad.len();
        let x = &x[..n];
        self.quad.eval(x, &mut phi[..q]);
        let mut buf = [0.0; MAX_WIDTH];
        let a1 = &mut buf[..h1];
        self.hidden1(x, a1);
        for (p, ((row, &b), (&h0, g0))) in phi[q..q + h2].iter_mut().zip(
            self.w2()
                .chunks_exact(h1)
                .zip(self.b2())
                .zip(self.h0.iter().zip(self.g0.chunks_exact(n))),
        ) {
            *p = (activation(dot(row, a1) + b) - h0) - dot(g0, x);
        }
    }

    /// Through the pass kept in `scratch` (computed there on a miss), so that the greedy pair
    /// at the same `x` next reuses it; the same arithmetic as [`Basis::eval`].
    fn eval_reusing(&self, x: &[Real], phi: &mut [Real], scratch: &mut [Real]) {
        let NetworkDims { n, h2, .. } = self.dims;
        let q = self.quad.len();
        let x = &x[..n];
        self.quad.eval(x, &mut phi[..q]);
        let (_, cache, _) = self.split_scratch(scratch);
        let (_, a2, _) = self.forward(x, cache);
        for (p, (&a, (&h0, g0))) in phi[q..q + h2]
            .iter_mut()
            .zip(a2.iter().zip(self.h0.iter().zip(self.g0.chunks_exact(n))))
        {
            *p = (a - h0) - dot(g0, x);
        }
    }

    /// Network rows: `∂h̃_k/∂x = σ'(z2_k) Σ_i (W2)_ki σ'(z1_i) A_i - ∇h_k(0)`.
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let NetworkDims { n, h1, h2 } = self.dims;
        let q = self.quad.len();
        let x = &x[..n];
        let (jq, jh) = jac[..(q + h2) * n].split_at_mut(q * n);
        self.quad.jacobian(x, jq);
        let (mut buf1, mut buf2) = ([0.0; MAX_WIDTH], [0.0; MAX_WIDTH]);
        let (a1, a2) = (&mut buf1[..h1], &mut buf2[..h2]);
        self.hidden1(x, a1);
        for (a, (row, &b)) in a2.iter_mut().zip(self.w2().chunks_exact(h1).zip(self.b2())) {
            *a = activation(dot(row, a1) + b);
        }
        self.feature_jacobian(a1, a2, jh);
    }

    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        let q = self.quad.len();
        if i < q {
            self.quad.write_name(i, out)
        } else if i < q + self.dims.h2 {
            write!(out, "h{}", i - q + 1)
        } else {
            Err(core::fmt::Error)
        }
    }

    /// `H1 + H2` of work (the back-propagated or tangent vector of the first layer, the
    /// second layer's), then the cache of the last forward pass (`1 + n + H1 + H2`: its tag,
    /// `x` and both layers' activations; the type's docs). Any buffer of this length will do;
    /// one kept across calls (and written only by this basis) lets a call reuse the last
    /// forward pass.
    fn scratch_len(&self) -> usize {
        self.dims.h1 + self.dims.h2 + self.cache_len()
    }

    /// The forward pass at the last `x` stays at the end of the scratch (`forward`).
    fn scratch_keeps_pass(&self) -> bool {
        true
    }

    /// [`Basis::scratch_len`], then the mark, a flag and the features' Jacobian (`H2 n`):
    /// at a stored point each product is then `O(L n)` rather than `O(H1 H2)`.
    fn kept_scratch_len(&self) -> usize {
        self.scratch_len() + self.kept_len()
    }

    fn mark_kept(&self, scratch: &mut [Real]) {
        mark_part(&mut scratch[self.scratch_len()..self.kept_scratch_len()]);
    }

    /// True only when every feature weight is exactly zero (see the type's docs); then `P`
    /// is the quadratic part's.
    fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        let q = self.quad.len();
        if w[q..q + self.dims.h2].iter().all(|&wk| wk == 0.0) {
            self.quad.quadratic_form(&w[..q], p)
        } else {
            false
        }
    }

    /// Always the quadratic part's `P`: each centred feature `h̃_k` grows at most linearly
    /// (`h_k` is bounded, `∇h_k(0) e` linear), so `eᵀPe` dominates far out.
    fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.quad.quadratic_form(&w[..self.quad.len()], p)
    }

    /// Reverse mode: `∇V̂ = ∇(w_qᵀq) + Aᵀ(σ'(z1) ∘ W2ᵀ(w_h ∘ σ'(z2))) - ∇h(0)ᵀ w_h` (eq. 27),
    /// `O(n H1 + H1 H2 + n H2)`.
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let NetworkDims { n, h1, h2 } = self.dims;
        let q = self.quad.len();
        let (x, out) = (&x[..n], &mut out[..n]);
        let wh = &w[q..q + h2];
        self.quad.jacobian_tr_mul(x, &w[..q], out, &mut []);
        let (work, cache, kept) = self.split_scratch(scratch);
        if let Some(kept) = kept {
            let jh = self.kept_jacobian(x, cache, kept);
            for (&wk, jrow) in wh.iter().zip(jh.chunks_exact(n)) {
                for (o, &d) in out.iter_mut().zip(jrow) {
                    *o += wk * d;
                }
            }
            return;
        }
        let (d1, g2) = work.split_at_mut(h1);
        let (a1, a2, _) = self.forward(x, cache);
        for (g, (&a, &wk)) in g2.iter_mut().zip(a2.iter().zip(wh)) {
            *g = wk * (1.0 - a * a);
        }
        d1.fill(0.0);
        for ((&g, row), (&wk, g0row)) in g2
            .iter()
            .zip(self.w2().chunks_exact(h1))
            .zip(wh.iter().zip(self.g0.chunks_exact(n)))
        {
            for (d, &wki) in d1.iter_mut().zip(row) {
                *d += g * wki;
            }
            for (o, &g0) in out.iter_mut().zip(g0row) {
                *o -= wk * g0;
            }
        }
        for ((&d, &a), arow) in d1.iter().zip(a1.iter()).zip(self.a.chunks_exact(n)) {
            let c = d * (1.0 - a * a);
            for (o, &aij) in out.iter_mut().zip(arow) {
                *o += c * aij;
            }
        }
    }

    /// Forward (tangent) mode: `(∇h̃ v)_k = σ'(z2_k) (W2 (σ'(z1) ∘ A v))_k - ∇h_k(0) v`; with
    /// `v = ẋ` the regressor `ρ` (eq. 32).
    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let NetworkDims { n, h1, h2 } = self.dims;
        let q = self.quad.len();
        let (x, v) = (&x[..n], &v[..n]);
        self.quad.jacobian_mul(x, v, &mut out[..q], &mut []);
        let (work, cache, kept) = self.split_scratch(scratch);
        if let Some(kept) = kept {
            let jh = self.kept_jacobian(x, cache, kept);
            for (o, jrow) in out[q..q + h2].iter_mut().zip(jh.chunks_exact(n)) {
                *o = dot(jrow, v);
            }
            return;
        }
        let t1 = &mut work[..h1];
        let (a1, a2, _) = self.forward(x, cache);
        for ((t, &a), arow) in t1.iter_mut().zip(a1.iter()).zip(self.a.chunks_exact(n)) {
            *t = (1.0 - a * a) * dot(arow, v);
        }
        for (o, ((&a, row), g0row)) in out[q..q + h2].iter_mut().zip(
            a2.iter()
                .zip(self.w2().chunks_exact(h1))
                .zip(self.g0.chunks_exact(n)),
        ) {
            *o = (1.0 - a * a) * dot(row, t1) - dot(g0row, v);
        }
    }
}
