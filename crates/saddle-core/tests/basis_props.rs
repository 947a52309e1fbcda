//! Critic bases: analytic Jacobians against finite differences, the fast Jacobian products
//! against the generic ones, and the quadratic weight <-> P convention (DESIGN.md §2).

mod common;

use common::generic::Generic;
use proptest::prelude::*;
use saddle_core::basis::{Basis, BasisError, MonomialBasis, QuadraticBasis};
use saddle_core::math::{DMatrix, Real};

fn name(b: &dyn Basis, i: usize) -> String {
    let mut s = String::new();
    b.write_name(i, &mut s).unwrap();
    s
}

/// Central differences of `φ` with step `h`, row-major `L x n`.
fn fd_jacobian(b: &dyn Basis, x: &[Real], h: Real) -> Vec<Real> {
    let (l, n) = (b.len(), b.dim());
    let mut jac = vec![0.0; l * n];
    let (mut up, mut dn) = (vec![0.0; l], vec![0.0; l]);
    for j in 0..n {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[j] += h;
        xm[j] -= h;
        b.eval(&xp, &mut up);
        b.eval(&xm, &mut dn);
        for i in 0..l {
            jac[i * n + j] = (up[i] - dn[i]) / (2.0 * h);
        }
    }
    jac
}

/// The paper's benchmark-3 basis extended with higher-order and mixed terms, on 3 states.
fn sample_monomials() -> MonomialBasis {
    MonomialBasis::new(
        3,
        vec![
            vec![2, 0, 0],
            vec![1, 1, 0],
            vec![0, 2, 0],
            vec![4, 0, 0],
            vec![2, 1, 0],
            vec![0, 3, 1],
            vec![1, 1, 1],
            vec![0, 0, 1],
        ],
        None,
    )
    .unwrap()
}

fn check_products(b: &dyn Basis, x: &[Real], w: &[Real], v: &[Real]) -> Result<(), TestCaseError> {
    let (l, n) = (b.len(), b.dim());
    let generic_scratch = l * n;
    let mut scratch = vec![0.0; b.scratch_len()];
    let mut scratch_g = vec![0.0; generic_scratch];
    let (mut g1, mut g2) = (vec![0.0; n], vec![0.0; n]);
    let (mut r1, mut r2) = (vec![0.0; l], vec![0.0; l]);
    b.jacobian_tr_mul(x, w, &mut g1, &mut scratch);
    b.jacobian_mul(x, v, &mut r1, &mut scratch);
    // Reference: the default implementations through a Jacobian-forming wrapper.
    let reference = Generic(b);
    reference.jacobian_tr_mul(x, w, &mut g2, &mut scratch_g);
    reference.jacobian_mul(x, v, &mut r2, &mut scratch_g);
    // Same products, summed in a different order: rounding only, 1e-13 of the magnitudes.
    let scale_g: Real = 1.0 + g2.iter().map(|a| a.abs()).fold(0.0, Real::max);
    for (a, b) in g1.iter().zip(&g2) {
        prop_assert!((a - b).abs() <= 1e-13 * scale_g, "grad {a} vs {b}");
    }
    let scale_r: Real = 1.0 + r2.iter().map(|a| a.abs()).fold(0.0, Real::max);
    for (a, b) in r1.iter().zip(&r2) {
        prop_assert!((a - b).abs() <= 1e-13 * scale_r, "rho {a} vs {b}");
    }
    Ok(())
}

proptest! {
    /// Quadratic Jacobian == central differences. φ is quadratic, so the central difference
    /// has no truncation error; only rounding, eps·|φ|/h ~ 2e-16·100/1e-4 = 2e-10 for
    /// |x| <= 10, hence 1e-8 absolute.
    #[test]
    fn quadratic_jacobian_matches_fd(x in proptest::collection::vec(-10.0..10.0f64, 1..9)) {
        let b = QuadraticBasis::new(x.len());
        let mut jac = vec![0.0; b.len() * b.dim()];
        b.jacobian(&x, &mut jac);
        let fd = fd_jacobian(&b, &x, 1e-4);
        for (a, f) in jac.iter().zip(&fd) {
            prop_assert!((a - f).abs() <= 1e-8, "{a} vs {f}");
        }
    }

    /// Monomial Jacobian == central differences. Degree <= 4 and |x| <= 2, so
    /// |φ'''| <= 4!·2 = 48 and with h = 1e-4 the truncation (h²/6)|φ'''| <= 8e-8; rounding
    /// eps·|φ|/h <= 2e-16·16/1e-4 ~ 3e-11. Tolerance 1e-6 absolute.
    #[test]
    fn monomial_jacobian_matches_fd(x in proptest::array::uniform3(-2.0..2.0f64)) {
        let b = sample_monomials();
        let mut jac = vec![0.0; b.len() * b.dim()];
        b.jacobian(&x, &mut jac);
        let fd = fd_jacobian(&b, &x, 1e-4);
        for (a, f) in jac.iter().zip(&fd) {
            prop_assert!((a - f).abs() <= 1e-6, "{a} vs {f}");
        }
    }

    /// Random monomial bases (n <= 4, exponents <= 3, duplicates and constants dropped):
    /// Jacobian == central differences and fast products == defaults. Total degree <= 12
    /// and |x| <= 1.5 give |φ'''| <= 12·11·10·1.5⁹ ~ 5e4 and |φ| <= 1.5¹² ~ 130; with
    /// h = 1e-6 the truncation (h²/6)|φ'''| is <= 1e-8 and the rounding eps·|φ|/h <= 3e-8.
    /// Tolerance 1e-6 absolute.
    #[test]
    fn random_monomial_bases(
        n in 1usize..5,
        raw in proptest::collection::vec(proptest::collection::vec(0u32..4, 4), 1..12),
        x in proptest::collection::vec(-1.5..1.5f64, 4),
        w in proptest::collection::vec(-2.0..2.0f64, 12),
    ) {
        let mut exps: Vec<Vec<u32>> = Vec::new();
        for e in raw {
            let e = e[..n].to_vec();
            if e.iter().any(|&k| k > 0) && !exps.contains(&e) {
                exps.push(e);
            }
        }
        prop_assume!(!exps.is_empty());
        let b = MonomialBasis::new(n, exps, None).unwrap();
        let x = &x[..n];
        let mut jac = vec![0.0; b.len() * n];
        b.jacobian(x, &mut jac);
        let fd = fd_jacobian(&b, x, 1e-6);
        for (a, f) in jac.iter().zip(&fd) {
            prop_assert!((a - f).abs() <= 1e-6, "{a} vs {f}");
        }
        check_products(&b, x, &w[..b.len()], x)?;
    }

    /// The O(L) products ∇φᵀw and ∇φv equal the Jacobian-forming defaults.
    #[test]
    fn fast_products_match_defaults(
        n in 1usize..13,
        seed in proptest::collection::vec(-5.0..5.0f64, 3 * 90),
    ) {
        let b = QuadraticBasis::new(n);
        let l = b.len();
        let (x, rest) = seed.split_at(n);
        let (v, w) = rest.split_at(n);
        check_products(&b, x, &w[..l], v)?;
        let m = sample_monomials();
        check_products(&m, &seed[..3], &seed[3..3 + m.len()], &seed[20..23])?;
    }

    /// Weights <-> P round-trip exactly (doubling and halving are exact in binary floating
    /// point), and Wᵀφ(x) = xᵀPx up to rounding of two differently ordered sums.
    #[test]
    fn weights_and_p_roundtrip(
        n in 1usize..13,
        entries in proptest::collection::vec(-3.0..3.0f64, 144),
        x in proptest::collection::vec(-2.0..2.0f64, 12),
    ) {
        let b = QuadraticBasis::new(n);
        let a = DMatrix::from_fn(n, n, |i, j| entries[i * 12 + j]);
        let p = (&a + a.transpose()) * 0.5;
        let w = b.weights_from_p(&p).unwrap();
        let p2 = b.p_from_weights(w.as_slice()).unwrap();
        prop_assert_eq!(&p2, &p);
        prop_assert_eq!(b.weights_from_p(&p2).unwrap(), w.clone());
        // A non-symmetric matrix gives the weights of its symmetric part.
        prop_assert_eq!(b.weights_from_p(&a).unwrap(), w.clone());

        let x = &x[..n];
        let mut phi = vec![0.0; b.len()];
        b.eval(x, &mut phi);
        let v_basis: Real = w.iter().zip(&phi).map(|(a, b)| a * b).sum();
        let xv = nalgebra::DVector::from_column_slice(x);
        let v_quad = (xv.transpose() * &p * &xv)[(0, 0)];
        let scale: Real = phi.iter().zip(w.iter()).map(|(a, b)| (a * b).abs()).sum::<Real>() + 1e-300;
        prop_assert!((v_basis - v_quad).abs() <= 1e-13 * scale, "{v_basis} vs {v_quad}");

        // ∇V = ∇φᵀW = 2 P x.
        let mut grad = vec![0.0; n];
        b.jacobian_tr_mul(x, w.as_slice(), &mut grad, &mut []);
        let exact = &p * &xv * 2.0;
        for i in 0..n {
            prop_assert!((grad[i] - exact[i]).abs() <= 1e-12 * (1.0 + exact[i].abs()));
        }
    }

    /// The monomial basis built from the quadratic exponents is the quadratic basis.
    #[test]
    fn monomial_quadratic_equals_quadratic(x in proptest::collection::vec(-3.0..3.0f64, 1..8)) {
        let n = x.len();
        let q = QuadraticBasis::new(n);
        let m = MonomialBasis::new(n, MonomialBasis::quadratic_exponents(n), None).unwrap();
        prop_assert_eq!(q.len(), m.len());
        let (mut a, mut b) = (vec![0.0; q.len()], vec![0.0; q.len()]);
        q.eval(&x, &mut a);
        m.eval(&x, &mut b);
        prop_assert_eq!(&a, &b);
        let (mut ja, mut jb) = (vec![0.0; q.len() * n], vec![0.0; q.len() * n]);
        q.jacobian(&x, &mut ja);
        m.jacobian(&x, &mut jb);
        prop_assert_eq!(&ja, &jb);
        for i in 0..q.len() {
            prop_assert_eq!(name(&q, i), name(&m, i));
        }
    }
}

#[test]
fn quadratic_layout_is_pinned() {
    let b = QuadraticBasis::new(12);
    assert_eq!(b.len(), 78);
    assert_eq!(b.dim(), 12);
    assert_eq!(b.scratch_len(), 0);
    assert_eq!(name(&b, 0), "x1^2");
    assert_eq!(name(&b, 1), "x1*x2");
    assert_eq!(name(&b, 11), "x1*x12");
    assert_eq!(name(&b, 12), "x2^2");
    assert_eq!(name(&b, 77), "x12^2");
    assert!(b.write_name(78, &mut String::new()).is_err());
    for i in 0..12 {
        for j in i..12 {
            let k = b.index(i, j);
            let expect = if i == j {
                format!("x{}^2", i + 1)
            } else {
                format!("x{}*x{}", i + 1, j + 1)
            };
            assert_eq!(name(&b, k), expect);
            assert_eq!(b.index(j, i), k);
        }
    }
    let mut phi = [0.0; 3];
    QuadraticBasis::new(2).eval(&[2.0, 3.0], &mut phi);
    assert_eq!(phi, [4.0, 6.0, 9.0]);
}

#[test]
fn references_and_boxes_keep_the_fast_paths() {
    let q = QuadraticBasis::new(4);
    let boxed: Box<dyn Basis> = Box::new(q);
    let by_ref = &q;
    assert_eq!((boxed.scratch_len(), by_ref.scratch_len()), (0, 0));
    assert_eq!((boxed.len(), boxed.dim()), (10, 4));
    let x = [1.0, 2.0, 3.0, 4.0];
    let w = [1.0; 10];
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    boxed.jacobian_tr_mul(&x, &w, &mut a, &mut []);
    q.jacobian_tr_mul(&x, &w, &mut b, &mut []);
    assert_eq!(a, b);
    assert_eq!(name(&boxed, 9), "x4^2");
}

#[test]
fn weight_convention_is_pinned() {
    // DESIGN.md §2: weight of x_i² is P_ii, of x_i x_j (i < j) is 2 P_ij.
    let b = QuadraticBasis::new(2);
    let p = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 3.0]);
    assert_eq!(b.weights_from_p(&p).unwrap().as_slice(), &[1.0, 4.0, 3.0]);
    // Benchmark 3 (DESIGN.md §5): V* = 0.5 x1² + x2², W* = [0.5, 0, 1].
    let p = b.p_from_weights(&[0.5, 0.0, 1.0]).unwrap();
    assert_eq!(p, DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.0]));
    assert_eq!(
        b.p_from_weights(&[1.0, 2.0]),
        Err(BasisError::Dimension {
            what: "weights W",
            got: 2,
            expected: 3
        })
    );
    assert!(b.weights_from_p(&DMatrix::identity(3, 3)).is_err());
}

#[test]
fn monomial_names_and_validation() {
    let b = sample_monomials();
    assert_eq!(name(&b, 0), "x1^2");
    assert_eq!(name(&b, 1), "x1*x2");
    assert_eq!(name(&b, 5), "x2^3*x3");
    assert_eq!(name(&b, 7), "x3");
    let named = MonomialBasis::new(
        1,
        vec![vec![2], vec![4]],
        Some(vec!["p^2".into(), "p^4".into()]),
    )
    .unwrap();
    assert_eq!(name(&named, 1), "p^4");
    let mut phi = [0.0; 2];
    named.eval(&[-3.0], &mut phi);
    assert_eq!(phi, [9.0, 81.0]);

    assert_eq!(
        MonomialBasis::new(0, vec![vec![]], None),
        Err(BasisError::ZeroDim)
    );
    assert_eq!(
        MonomialBasis::new(2, vec![], None),
        Err(BasisError::NoTerms)
    );
    assert_eq!(
        MonomialBasis::new(2, vec![vec![1, 0], vec![1]], None),
        Err(BasisError::ExponentLength {
            term: 1,
            got: 1,
            expected: 2
        })
    );
    assert_eq!(
        MonomialBasis::new(2, vec![vec![0, 0]], None),
        Err(BasisError::ConstantTerm { term: 0 })
    );
    assert_eq!(
        MonomialBasis::new(2, vec![vec![1, 1], vec![2, 0], vec![1, 1]], None),
        Err(BasisError::DuplicateTerm {
            first: 0,
            second: 2
        })
    );
    assert_eq!(
        MonomialBasis::new(2, vec![vec![1, 1]], Some(vec![])),
        Err(BasisError::Dimension {
            what: "names",
            got: 0,
            expected: 1
        })
    );
}
