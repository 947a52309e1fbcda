//! Error cases of the Riccati and Lyapunov solvers: each names the problem.

use nalgebra::DMatrix;
use saddle_lab::riccati::{
    care, gamma_star, gare, lyapunov, GammaOptions, InputError, LyapunovError, RiccatiError,
};

fn mat(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, v)
}

fn vl() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let a = mat(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    );
    (a, mat(3, 1, &[0.0, 0.0, 1.0]), mat(3, 1, &[1.0, 0.0, 0.0]))
}

#[test]
fn non_stabilizable_pair_has_no_solution() {
    // The unstable mode x1 (eigenvalue +1) is not reached by B.
    let a = mat(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = mat(2, 1, &[0.0, 1.0]);
    let err = care(&a, &b, &DMatrix::identity(2, 2), &mat(1, 1, &[1.0])).unwrap_err();
    assert!(err.is_no_solution(), "{err}");
    // Also through γ*: the error from the CARE limit comes back.
    let d = mat(2, 1, &[1.0, 1.0]);
    let err = gamma_star(&a, &b, &d, &DMatrix::identity(2, 2), &mat(1, 1, &[1.0])).unwrap_err();
    assert!(err.is_no_solution(), "{err}");
}

#[test]
fn uncontrollable_mode_on_imaginary_axis_is_rejected() {
    // Eigenvalue 0 unreachable by B and observed by Q: Hamiltonian eigenvalue 0.
    let a = mat(2, 2, &[0.0, 0.0, 0.0, -1.0]);
    let b = mat(2, 1, &[0.0, 1.0]);
    let err = care(&a, &b, &DMatrix::identity(2, 2), &mat(1, 1, &[1.0])).unwrap_err();
    assert!(
        matches!(err, RiccatiError::ImaginaryAxisEigenvalues { .. }),
        "{err}"
    );
}

#[test]
fn gamma_below_gamma_star_fails() {
    let (a, b, d) = vl();
    let q = DMatrix::identity(3, 3);
    let r = mat(1, 1, &[1.0]);
    for gamma in [3.0, 2.0, 1.0, 0.5] {
        let err = gare(&a, &b, &d, &q, &r, gamma).unwrap_err();
        assert!(err.is_no_solution(), "γ = {gamma}: {err}");
    }
}

#[test]
fn bad_dimensions_name_the_matrix() {
    let (a, _, d) = vl();
    let b_bad = mat(2, 1, &[0.0, 1.0]);
    let err = care(&a, &b_bad, &DMatrix::identity(3, 3), &mat(1, 1, &[1.0])).unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::Dimension {
            matrix: "B",
            expected_rows: 3,
            rows: 2,
            ..
        })
    ));
    let (_, b, _) = vl();
    let err = gare(
        &a,
        &b,
        &d,
        &DMatrix::identity(2, 2),
        &mat(1, 1, &[1.0]),
        5.0,
    )
    .unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::Dimension { matrix: "Q", .. })
    ));
    let err = gare(
        &a,
        &b,
        &d,
        &DMatrix::identity(3, 3),
        &DMatrix::identity(2, 2),
        5.0,
    )
    .unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::Dimension { matrix: "R", .. })
    ));
    let a_rect = DMatrix::zeros(3, 2);
    let err = lyapunov(&a_rect, &DMatrix::identity(3, 3)).unwrap_err();
    assert!(matches!(
        err,
        LyapunovError::Input(InputError::Dimension { matrix: "A", .. })
    ));
}

#[test]
fn r_not_positive_definite() {
    let (a, b, d) = vl();
    let q = DMatrix::identity(3, 3);
    for r in [0.0, -1.0] {
        let err = care(&a, &b, &q, &mat(1, 1, &[r])).unwrap_err();
        assert!(
            matches!(
                err,
                RiccatiError::Input(InputError::NotPositiveDefinite { matrix: "R", .. })
            ),
            "{err}"
        );
    }
    let err = gare(&a, &b, &d, &q, &mat(1, 1, &[-2.0]), 5.0).unwrap_err();
    assert!(err.to_string().contains("matrix R"), "{err}");
}

#[test]
fn q_indefinite_asymmetric_or_nan() {
    let (a, b, _) = vl();
    let r = mat(1, 1, &[1.0]);
    let mut q = DMatrix::identity(3, 3);
    q[(1, 1)] = -0.5;
    let err = care(&a, &b, &q, &r).unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::NotPositiveSemidefinite { matrix: "Q", .. })
    ));
    let mut q = DMatrix::identity(3, 3);
    q[(0, 2)] = 0.3;
    let err = care(&a, &b, &q, &r).unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::NotSymmetric { matrix: "Q", .. })
    ));
    let mut a_nan = a.clone();
    a_nan[(1, 0)] = f64::NAN;
    let err = care(&a_nan, &b, &DMatrix::identity(3, 3), &r).unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::NotFinite {
            matrix: "A",
            row: 1,
            col: 0
        })
    ));
}

#[test]
fn bad_gamma_and_options() {
    let (a, b, d) = vl();
    let q = DMatrix::identity(3, 3);
    let r = mat(1, 1, &[1.0]);
    for gamma in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = gare(&a, &b, &d, &q, &r, gamma).unwrap_err();
        assert!(matches!(
            err,
            RiccatiError::Input(InputError::InvalidGamma { .. })
        ));
    }
    let opts = GammaOptions {
        relative_tolerance: 0.0,
        ..GammaOptions::default()
    };
    let err = saddle_lab::riccati::gamma_star_with(&a, &b, &d, &q, &r, &opts).unwrap_err();
    assert!(matches!(
        err,
        RiccatiError::Input(InputError::InvalidOption {
            name: "relative_tolerance",
            ..
        })
    ));
}

#[test]
fn lyapunov_singular_operator() {
    // Eigenvalues +1 and -1 sum to zero.
    let a = mat(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let err = lyapunov(&a, &DMatrix::identity(2, 2)).unwrap_err();
    assert!(matches!(err, LyapunovError::Singular { .. }), "{err}");
}
