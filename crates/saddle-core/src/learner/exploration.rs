//! The probing signal added to the operator while learning (the paper's "mild exploration"
//! during the first seconds, Section VI): a sum of seeded sinusoids per channel.

use alloc::vec::Vec;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::config::Exploration;
use crate::math::Real;

/// Frequencies and phases drawn once; evaluation never allocates.
///
/// The last evaluation is kept: an RK4 step asks for the probe at `t`, `t + h/2` twice and
/// `t + h`, and a control loop asks again at `t` for the applied input, so about half the
/// `sin` calls are repeats. The memo is keyed on the exact time, so results are unchanged.
#[derive(Clone, Debug)]
pub struct Probe {
    amplitude: Real,
    until: Real,
    terms: usize,
    /// `m * terms` frequencies (rad/s), channel-major.
    freq: Vec<Real>,
    /// `m * terms` phases (rad).
    phase: Vec<Real>,
    /// Time of the memoised value (NaN: none yet).
    memo_t: Real,
    /// The probe at `memo_t`, per channel.
    memo: Vec<Real>,
}

impl Probe {
    /// Draws `terms` frequencies in `[freq_min, freq_max]` and phases in `[0, 2π)` per channel.
    pub fn new(cfg: &Exploration, m: usize, rng: &mut ChaCha8Rng) -> Self {
        let count = m * cfg.terms;
        let mut freq = Vec::with_capacity(count);
        let mut phase = Vec::with_capacity(count);
        for _ in 0..count {
            let f = if cfg.freq_max > cfg.freq_min {
                rng.random_range(cfg.freq_min..cfg.freq_max)
            } else {
                cfg.freq_min
            };
            freq.push(f);
            phase.push(rng.random_range(0.0..core::f64::consts::TAU));
        }
        Self {
            amplitude: cfg.amplitude,
            until: cfg.until,
            terms: cfg.terms,
            freq,
            phase,
            memo_t: Real::NAN,
            memo: alloc::vec![0.0; m],
        }
    }

    /// True while the probe is on at time `t`.
    pub fn active(&self, t: Real) -> bool {
        self.amplitude > 0.0 && t < self.until
    }

    /// Adds the probe at time `t` to `u`; `|probe_j| <= amplitude` on every channel.
    pub fn add(&mut self, t: Real, u: &mut [Real]) {
        if !self.active(t) {
            return;
        }
        if t.to_bits() != self.memo_t.to_bits() {
            let scale = self.amplitude / self.terms as Real;
            for (j, pj) in self.memo.iter_mut().enumerate() {
                let mut s = 0.0;
                for q in 0..self.terms {
                    let i = j * self.terms + q;
                    s += libm::sin(self.freq[i] * t + self.phase[i]);
                }
                *pj = scale * s;
            }
            self.memo_t = t;
        }
        for (uj, pj) in u.iter_mut().zip(&self.memo) {
            *uj += pj;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bounded_seeded_and_switched_off() {
        let cfg = Exploration {
            amplitude: 0.3,
            terms: 5,
            freq_min: 1.0,
            freq_max: 20.0,
            until: 2.0,
        };
        let mut a = Probe::new(&cfg, 2, &mut ChaCha8Rng::seed_from_u64(7));
        let mut b = Probe::new(&cfg, 2, &mut ChaCha8Rng::seed_from_u64(7));
        for i in 0..400 {
            let t = i as Real * 0.01;
            let (mut ua, mut ub) = ([0.0; 2], [0.0; 2]);
            a.add(t, &mut ua);
            b.add(t, &mut ub);
            assert_eq!(ua, ub, "same seed, same signal");
            assert!(ua.iter().all(|v| v.abs() <= 0.3 + 1e-15));
            if t >= 2.0 {
                assert_eq!(ua, [0.0; 2]);
            }
        }
    }

    /// The memo returns exactly what a fresh evaluation gives, in RK4 order and backwards.
    #[test]
    fn memo_is_exact() {
        let cfg = Exploration {
            amplitude: 0.2,
            terms: 4,
            freq_min: 0.5,
            freq_max: 30.0,
            until: 5.0,
        };
        let mut memo = Probe::new(&cfg, 4, &mut ChaCha8Rng::seed_from_u64(3));
        let fresh = memo.clone();
        let h = 1e-3;
        for t in [
            0.1,
            0.1 + 0.5 * h,
            0.1 + 0.5 * h,
            0.1 + h,
            0.1 + h,
            0.1,
            4.9,
            0.1,
        ] {
            let (mut a, mut b) = ([0.5; 4], [0.5; 4]);
            memo.add(t, &mut a);
            fresh.clone().add(t, &mut b);
            assert_eq!(a.map(Real::to_bits), b.map(Real::to_bits), "t = {t}");
            assert_ne!(a, [0.5; 4], "the probe is on at t = {t}");
        }
    }
}
