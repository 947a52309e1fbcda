//! A stored point's own scratch ([`Basis::mark_kept`]): the products answered from the kept
//! linearisation agree with the plain products, at the same state again, after the state
//! changes (the kept part is recomputed, not reused) and back; a scratch that is merely long
//! enough, or full of another product's numbers, keeps nothing and gives the plain bits.
//! For the network basis alone, in saturated coordinates, the kinematic value term, and the
//! critic the global study flies (the network in saturated coordinates with the term). And
//! `eval_reusing`, which leaves the pass in the scratch for the products: `eval`'s bits.
//!
//! Tolerance of the network's products: the kept path sums the same products
//! `w_k σ'(z2_k) W2_ki σ'(z1_i) A_ij` as reverse and forward mode, grouped differently, so
//! each entry differs by rounding of at most `(H1 + H2 + n) ε` times the sum of the absolute
//! products. That sum is bounded by `M = Σ_k |w_k| Σ_i |W2_ki| Σ_j |A_ij|` (and the same with
//! `|v_j|` for the forward product), computed here from the flat parameters; the assertion
//! is `|kept - plain| <= 2 (H1 + H2 + n) ε (M + |plain|)`.

use proptest::prelude::*;
use saddle_core::basis::{
    kinematic_coefficients, Basis, KinematicValue, NetworkDims, QuadraticNetworkBasis,
    SaturatedCoordinates, Stacked, QUADROTOR_INPUT_SCALES,
};
use saddle_core::math::Real;

const EPS: Real = Real::EPSILON;

/// The global study's saturated coordinates: 1 m across, 5 m vertically, 1 m/s across and
/// 3 m/s vertically.
const WIDTHS: [Real; 12] = {
    const INF: Real = Real::INFINITY;
    [1.0, 1.0, 5.0, INF, INF, INF, 1.0, 1.0, 3.0, INF, INF, INF]
};

fn network(seed: u64) -> QuadraticNetworkBasis {
    let dims = NetworkDims {
        n: 12,
        h1: 32,
        h2: 32,
    };
    QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, seed).unwrap()
}

fn term(raw: &[Real]) -> KinematicValue {
    let c: Vec<Real> = raw[..kinematic_coefficients(6)]
        .iter()
        .map(|v| 0.3 * v)
        .collect();
    KinematicValue::new(12, &[5.0, 5.0, 5.0, 1.0, 0.5, 0.5], 3, 0.04, &c).unwrap()
}

/// The bound `M` of the module docs for the network features of `b` (inputs scaled by the
/// basis's own `c`, as its first layer sees them), with `|w|` or `|v|` weighting.
fn magnitude(b: &QuadraticNetworkBasis, w: &[Real], v: &[Real]) -> Real {
    let NetworkDims { n, h1, h2 } = b.dims();
    let q = b.len() - h2;
    let (w1, w2, c) = (b.w1(), b.w2(), b.input_scales());
    let row_sum = |i: usize| -> Real {
        (0..n)
            .map(|j| (w1[i * n + j] / c[j]).abs() * (1.0 + v[j].abs()))
            .sum()
    };
    let mut m = 0.0;
    for k in 0..h2 {
        let s: Real = (0..h1).map(|i| w2[k * h1 + i].abs() * row_sum(i)).sum();
        m += (1.0 + w[q + k].abs()) * s;
    }
    m
}

/// Products at `xs` in turn with a plain scratch and with a marked one, compared entry by
/// entry within `tol(plain entry)`.
fn agree<B: Basis>(
    b: &B,
    xs: &[Vec<Real>],
    w: &[Real],
    v: &[Real],
    tol: impl Fn(Real) -> Real,
) -> Result<(), TestCaseError> {
    let (n, l) = (b.dim(), b.len());
    let mut plain = vec![0.0; b.scratch_len()];
    let mut kept = vec![0.0; b.kept_scratch_len()];
    b.mark_kept(&mut kept);
    for x in xs {
        let (mut g0, mut g1) = (vec![0.0; n], vec![0.0; n]);
        b.jacobian_tr_mul(x, w, &mut g0, &mut plain);
        b.jacobian_tr_mul(x, w, &mut g1, &mut kept);
        for (a, c) in g0.iter().zip(&g1) {
            prop_assert!((a - c).abs() <= tol(*a), "∇V: plain {a}, kept {c}");
        }
        let (mut r0, mut r1) = (vec![0.0; l], vec![0.0; l]);
        b.jacobian_mul(x, v, &mut r0, &mut plain);
        b.jacobian_mul(x, v, &mut r1, &mut kept);
        for (a, c) in r0.iter().zip(&r1) {
            prop_assert!((a - c).abs() <= tol(*a), "ρ: plain {a}, kept {c}");
        }
    }
    Ok(())
}

/// Products with a scratch of `len` entries filled with `fill` (never marked) are the plain
/// products' bits.
fn unmarked_is_plain<B: Basis>(b: &B, x: &[Real], w: &[Real], v: &[Real], fill: Real, len: usize) {
    let (n, l) = (b.dim(), b.len());
    let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut plain = vec![0.0; b.scratch_len()];
    let mut long = vec![fill; len];
    for _ in 0..2 {
        let (mut g0, mut g1) = (vec![0.0; n], vec![0.0; n]);
        b.jacobian_tr_mul(x, w, &mut g0, &mut plain);
        b.jacobian_tr_mul(x, w, &mut g1, &mut long);
        assert_eq!(bits(&g0), bits(&g1));
        let (mut r0, mut r1) = (vec![0.0; l], vec![0.0; l]);
        b.jacobian_mul(x, v, &mut r0, &mut plain);
        b.jacobian_mul(x, v, &mut r1, &mut long);
        assert_eq!(bits(&r0), bits(&r1));
    }
}

fn point(u: &[Real], scale: Real) -> Vec<Real> {
    u.iter()
        .zip(QUADROTOR_INPUT_SCALES)
        .map(|(a, c)| scale * a * c)
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Kept and plain products agree for the network alone and in saturated coordinates, at
    /// a point, again at it, at a second point and back at the first.
    #[test]
    fn network_products_from_the_kept_jacobian(
        seed in 0u64..1000,
        u1 in prop::collection::vec(-1.0..1.0f64, 12),
        u2 in prop::collection::vec(-1.0..1.0f64, 12),
        wv in prop::collection::vec(-2.0..2.0f64, 110),
        v in prop::collection::vec(-3.0..3.0f64, 12),
    ) {
        let net = network(seed);
        let (x1, x2) = (point(&u1, 1.2), point(&u2, 0.3));
        let xs = [x1.clone(), x1.clone(), x2, x1];
        let m = magnitude(&net, &wv, &v);
        let NetworkDims { n, h1, h2 } = net.dims();
        let rounding = 2.0 * (h1 + h2 + n) as Real * EPS;
        agree(&net, &xs, &wv, &v, |a| rounding * (m + a.abs()))?;
        let sat = SaturatedCoordinates::new(net.clone(), &WIDTHS).unwrap();
        agree(&sat, &xs, &wv, &v, |a| rounding * (m + a.abs()))?;
    }

    /// The kinematic value term keeps its gradient, so its kept products are the plain bits;
    /// and so is the term's part of the flown critic, whose network part agrees as above.
    #[test]
    fn term_and_flown_critic_from_the_kept_scratch(
        seed in 0u64..1000,
        raw in prop::collection::vec(-1.0..1.0f64, kinematic_coefficients(6)),
        u1 in prop::collection::vec(-1.0..1.0f64, 12),
        u2 in prop::collection::vec(-1.0..1.0f64, 12),
        wv in prop::collection::vec(-2.0..2.0f64, 111),
        v in prop::collection::vec(-3.0..3.0f64, 12),
    ) {
        let t = term(&raw);
        let (x1, x2) = (point(&u1, 1.0), point(&u2, 0.2));
        let xs = [x1.clone(), x1.clone(), x2, x1];
        agree(&t, &xs, &wv[110..], &v, |_| 0.0)?;
        let net = network(seed);
        let m = magnitude(&net, &wv, &v);
        let NetworkDims { n, h1, h2 } = net.dims();
        let rounding = 2.0 * (h1 + h2 + n) as Real * EPS;
        let sat = SaturatedCoordinates::new(net, &WIDTHS).unwrap();
        let flown = Stacked::new(sat, t).unwrap();
        // ∇V̂ adds the term's gradient to the network's, one more rounding of its size.
        let grad_t = {
            let mut g = vec![0.0; 12];
            flown.second().jacobian_tr_mul(&xs[0], &wv[110..], &mut g, &mut []);
            g.iter().map(|x| x.abs()).fold(0.0, Real::max)
        };
        agree(&flown, &xs, &wv, &v, |a| rounding * (m + grad_t + a.abs()))?;
    }
}

/// A scratch that is long enough to be a stored point's but was never marked, whether zero or
/// full of another product's numbers (ones, NaNs), keeps nothing: the plain products' bits.
#[test]
fn an_unmarked_scratch_keeps_nothing() {
    let net = network(7);
    let raw: Vec<Real> = (0..kinematic_coefficients(6))
        .map(|i| ((i * 37 % 11) as Real - 5.0) / 5.0)
        .collect();
    let flown = Stacked::new(SaturatedCoordinates::new(net, &WIDTHS).unwrap(), term(&raw)).unwrap();
    let x = point(
        &[
            0.3, -0.5, 0.2, 0.9, -0.4, 0.1, 0.6, -0.2, 0.8, -0.7, 0.5, 0.05,
        ],
        1.0,
    );
    let w: Vec<Real> = (0..flown.len()).map(|i| (i as Real * 0.37).sin()).collect();
    let v: Vec<Real> = (0..12).map(|i| (i as Real * 0.71).cos()).collect();
    let len = flown.kept_scratch_len() + 5;
    for fill in [0.0, 1.0, Real::NAN] {
        unmarked_is_plain(&flown, &x, &w, &v, fill, len);
        unmarked_is_plain(flown.first(), &x, &w[..110], &v, fill, len);
        unmarked_is_plain(flown.second(), &x, &w[110..], &v, fill, len);
    }
}

/// `eval_reusing` is `eval` bit for bit, for the flown critic and its parts, with a fresh or
/// a used scratch; it leaves its pass in the scratch (which it writes), and the products
/// that follow at the same state are the plain products' bits.
#[test]
fn eval_reusing_is_eval_and_leaves_its_pass() {
    let raw: Vec<Real> = (0..kinematic_coefficients(6))
        .map(|i| ((i * 53 % 13) as Real - 6.0) / 6.0)
        .collect();
    let flown = Stacked::new(
        SaturatedCoordinates::new(network(3), &WIDTHS).unwrap(),
        term(&raw),
    )
    .unwrap();
    let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let w: Vec<Real> = (0..flown.len()).map(|i| (i as Real * 0.29).cos()).collect();
    let (l, n) = (flown.len(), flown.dim());
    let mut used = vec![0.0; flown.scratch_len()];
    for u in [
        [
            0.3, -0.5, 0.2, 0.9, -0.4, 0.1, 0.6, -0.2, 0.8, -0.7, 0.5, 0.05,
        ],
        [
            -0.1, 0.4, -0.6, 0.2, 0.3, -0.2, -0.5, 0.1, 0.0, 0.3, -0.4, 0.6,
        ],
    ] {
        let x = point(&u, 0.8);
        let (mut want, mut got) = (vec![0.0; l], vec![0.0; l]);
        flown.eval(&x, &mut want);
        let mut fresh = vec![0.0; flown.scratch_len()];
        flown.eval_reusing(&x, &mut got, &mut fresh);
        assert_eq!(bits(&got), bits(&want));
        assert!(fresh.iter().any(|&v| v != 0.0), "no pass was kept");
        flown.eval_reusing(&x, &mut got, &mut used);
        assert_eq!(bits(&got), bits(&want));
        let (mut g0, mut g1) = (vec![0.0; n], vec![0.0; n]);
        flown.jacobian_tr_mul(&x, &w, &mut g0, &mut vec![0.0; flown.scratch_len()]);
        flown.jacobian_tr_mul(&x, &w, &mut g1, &mut used);
        assert_eq!(bits(&g0), bits(&g1));
    }
}
