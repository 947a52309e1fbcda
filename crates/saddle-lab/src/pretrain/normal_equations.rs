//! The weighted linear least squares both value-term fits solve, by its normal equations:
//! rows are few dozen coefficients wide and thousands long, so accumulating `AᵀWA` and
//! factorising it once is the cheap and deterministic way (rows summed in point order).

use nalgebra::{DMatrix, DVector};

/// `AᵀWA` and `AᵀWy`, accumulated a row at a time.
pub(super) struct NormalEquations {
    ata: DMatrix<f64>,
    atb: DVector<f64>,
    rows: usize,
}

impl NormalEquations {
    /// For `nc` coefficients.
    pub(super) fn new(nc: usize) -> Self {
        Self {
            ata: DMatrix::zeros(nc, nc),
            atb: DVector::zeros(nc),
            rows: 0,
        }
    }

    /// The row `rᵀc = y` with weight `w2` on its square.
    pub(super) fn add(&mut self, r: &[f64], y: f64, w2: f64) {
        let nc = self.atb.len();
        for a in 0..nc {
            self.atb[a] += w2 * r[a] * y;
            for b in 0..nc {
                self.ata[(a, b)] += w2 * r[a] * r[b];
            }
        }
        self.rows += 1;
    }

    /// Rows added so far.
    pub(super) fn rows(&self) -> usize {
        self.rows
    }

    /// The coefficients, with a ridge of 1e-10 of the mean diagonal: far below the rows'
    /// scale, only there to keep the factorisation defined if the points leave a direction
    /// unexcited. `None` when the ridged equations are not positive definite.
    pub(super) fn solve(mut self) -> Option<DVector<f64>> {
        let nc = self.atb.len();
        let ridge = 1e-10 * self.ata.trace() / nc as f64;
        for a in 0..nc {
            self.ata[(a, a)] += ridge;
        }
        Some(self.ata.cholesky()?.solve(&self.atb))
    }
}
