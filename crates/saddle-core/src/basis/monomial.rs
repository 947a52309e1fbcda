//! General polynomial bases: each term is a monomial `Π_j x_j^{e_j}`.

use alloc::string::String;
use alloc::vec::Vec;

use super::{Basis, BasisError};
use crate::math::Real;

/// Integer power by repeated squaring (`core` has no `powi` without `std`).
#[inline]
fn ipow(mut x: Real, mut e: u32) -> Real {
    let mut acc = 1.0;
    while e > 0 {
        if e & 1 == 1 {
            acc *= x;
        }
        x *= x;
        e >>= 1;
    }
    acc
}

/// A basis of arbitrary monomials, e.g. `x1⁴` or `x1² x2`, for nonlinear critics.
///
/// Terms are stored sparsely (only the variables with a nonzero exponent), so evaluation and
/// both Jacobian products cost `O(Σ_t s_t²)` for terms with `s_t` variables each, and need no
/// scratch.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MonomialBasis {
    n: usize,
    /// `(variable, exponent)` pairs of all terms, concatenated.
    factors: Vec<(usize, u32)>,
    /// Term `t` owns `factors[starts[t]..starts[t + 1]]`.
    starts: Vec<usize>,
    names: Option<Vec<String>>,
}

impl MonomialBasis {
    /// Builds the basis from one exponent vector (length `n`) per term.
    ///
    /// Rejects: `n = 0`, no terms, a wrong-length exponent vector, a constant (all-zero)
    /// term, duplicate terms, and `names` of the wrong length. Without `names`, terms are
    /// named like `x1^2*x2`.
    pub fn new(
        n: usize,
        exponents: Vec<Vec<u32>>,
        names: Option<Vec<String>>,
    ) -> Result<Self, BasisError> {
        if n == 0 {
            return Err(BasisError::ZeroDim);
        }
        if exponents.is_empty() {
            return Err(BasisError::NoTerms);
        }
        for (term, e) in exponents.iter().enumerate() {
            if e.len() != n {
                return Err(BasisError::ExponentLength {
                    term,
                    got: e.len(),
                    expected: n,
                });
            }
            if e.iter().all(|&k| k == 0) {
                return Err(BasisError::ConstantTerm { term });
            }
            if let Some(first) = exponents[..term].iter().position(|f| f == e) {
                return Err(BasisError::DuplicateTerm {
                    first,
                    second: term,
                });
            }
        }
        if let Some(names) = &names {
            if names.len() != exponents.len() {
                return Err(BasisError::Dimension {
                    what: "names",
                    got: names.len(),
                    expected: exponents.len(),
                });
            }
        }
        let mut factors = Vec::new();
        let mut starts = Vec::with_capacity(exponents.len() + 1);
        for e in &exponents {
            starts.push(factors.len());
            factors.extend(
                e.iter()
                    .enumerate()
                    .filter(|(_, &k)| k > 0)
                    .map(|(j, &k)| (j, k)),
            );
        }
        starts.push(factors.len());
        Ok(Self {
            n,
            factors,
            starts,
            names,
        })
    }

    /// The quadratic terms `xᵢxⱼ` (`i <= j`, row-major) as a monomial basis: handy to extend
    /// a quadratic critic with higher-order terms. Same order as
    /// [`QuadraticBasis`](super::QuadraticBasis).
    pub fn quadratic_exponents(n: usize) -> Vec<Vec<u32>> {
        let mut out = Vec::with_capacity(n * (n + 1) / 2);
        for i in 0..n {
            for j in i..n {
                let mut e = alloc::vec![0; n];
                e[i] += 1;
                e[j] += 1;
                out.push(e);
            }
        }
        out
    }

    #[inline]
    fn term(&self, t: usize) -> &[(usize, u32)] {
        &self.factors[self.starts[t]..self.starts[t + 1]]
    }

    /// `∂(term t)/∂x_{f.0}` for the factor at position `a` of the term.
    #[inline]
    fn partial(term: &[(usize, u32)], a: usize, x: &[Real]) -> Real {
        let mut d = 1.0;
        for (b, &(j, e)) in term.iter().enumerate() {
            d *= if a == b {
                e as Real * ipow(x[j], e - 1)
            } else {
                ipow(x[j], e)
            };
        }
        d
    }
}

impl Basis for MonomialBasis {
    fn dim(&self) -> usize {
        self.n
    }

    fn len(&self) -> usize {
        self.starts.len() - 1
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        for (t, p) in phi[..self.len()].iter_mut().enumerate() {
            *p = self
                .term(t)
                .iter()
                .fold(1.0, |acc, &(j, e)| acc * ipow(x[j], e));
        }
    }

    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let n = self.n;
        let jac = &mut jac[..self.len() * n];
        jac.fill(0.0);
        for t in 0..self.len() {
            let term = self.term(t);
            for (a, &(j, _)) in term.iter().enumerate() {
                jac[t * n + j] = Self::partial(term, a, x);
            }
        }
    }

    fn write_name(&self, t: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        if t >= self.len() {
            return Err(core::fmt::Error);
        }
        if let Some(names) = &self.names {
            return out.write_str(&names[t]);
        }
        for (a, &(j, e)) in self.term(t).iter().enumerate() {
            if a > 0 {
                out.write_char('*')?;
            }
            if e == 1 {
                write!(out, "x{}", j + 1)?;
            } else {
                write!(out, "x{}^{}", j + 1, e)?;
            }
        }
        Ok(())
    }

    fn scratch_len(&self) -> usize {
        0
    }

    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        out[..self.n].fill(0.0);
        for (t, &wt) in w[..self.len()].iter().enumerate() {
            let term = self.term(t);
            for (a, &(j, _)) in term.iter().enumerate() {
                out[j] += wt * Self::partial(term, a, x);
            }
        }
    }

    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        for (t, o) in out[..self.len()].iter_mut().enumerate() {
            let term = self.term(t);
            *o = term
                .iter()
                .enumerate()
                .map(|(a, &(j, _))| Self::partial(term, a, x) * v[j])
                .sum();
        }
    }
}
