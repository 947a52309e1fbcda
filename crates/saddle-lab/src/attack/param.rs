//! The attack's parametrisation: a sum of windowed sinusoids, sampled at the control period
//! and held (the adversary's zero-order hold), scaled to a fixed energy `∫|u_a|² dt = E`.
//!
//! Component `j` is `g_j(t) (a_j cos ω_j t + b_j sin ω_j t)` with a Gaussian envelope
//! `g_j(t) = exp(−½((t − c_j)/s_j)²)` times a cosine taper over the first and last tenth of
//! the attack window `[0, T_a)` (so every attack starts and ends at 0), and vector amplitudes
//! `a_j, b_j` over the adversary channels. Coordinates of one component (`2p + 3` for `p`
//! channels): `ln(ω_j/ω₀)`, `a_j ⊘ s`, `b_j ⊘ s`, `c_j` through a logistic onto the window,
//! `ln(s_j/T_a)`; `s` is a per-channel scale (from the linear bound's direction) so that a
//! unit step in any coordinate is a comparable change of the signal. Energy is fixed after
//! sampling, so the search explores shapes, never the scale.

/// The map from coordinates to sampled attacks.
#[derive(Clone, Debug, PartialEq)]
pub struct Parametrisation {
    /// Adversary channels `p`.
    pub channels: usize,
    /// Sinusoids `K`.
    pub components: usize,
    /// Attack window `T_a` (s).
    pub window: f64,
    /// Control period (s): one sample per period.
    pub period: f64,
    /// Energy `E = Σ Δ |u_k|²`.
    pub energy: f64,
    /// Reference frequency ω₀ (rad/s) of the log-frequency coordinate.
    pub omega0: f64,
    /// Per-channel amplitude scale `s`.
    pub scale: Vec<f64>,
}

impl Parametrisation {
    /// Coordinates per component.
    fn per(&self) -> usize {
        2 * self.channels + 3
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.components * self.per()
    }

    /// Samples of the window.
    pub fn samples_len(&self) -> usize {
        (self.window / self.period).round() as usize
    }

    /// The attack of coordinates `x`, one row per control period, energy `E`; `None` if the
    /// signal is 0 or not finite.
    pub fn samples(&self, x: &[f64]) -> Option<Vec<Vec<f64>>> {
        let p = self.channels;
        let n = self.samples_len();
        let mut rows = vec![vec![0.0; p]; n];
        for j in 0..self.components {
            let c = &x[j * self.per()..(j + 1) * self.per()];
            let w = self.omega0 * c[0].exp();
            let centre = self.window / (1.0 + (-c[1 + 2 * p]).exp());
            let width = self.window * c[2 + 2 * p].exp();
            for (k, row) in rows.iter_mut().enumerate() {
                let t = k as f64 * self.period;
                let g = (-0.5 * ((t - centre) / width).powi(2)).exp() * self.taper(t);
                let (cs, sn) = ((w * t).cos(), (w * t).sin());
                for i in 0..p {
                    row[i] += g * self.scale[i] * (c[1 + i] * cs + c[1 + p + i] * sn);
                }
            }
        }
        let e: f64 = rows.iter().flatten().map(|v| v * v).sum::<f64>() * self.period;
        if !(e > 0.0 && e.is_finite()) {
            return None;
        }
        let k = (self.energy / e).sqrt();
        for v in rows.iter_mut().flatten() {
            *v *= k;
        }
        Some(rows)
    }

    /// The cosine taper: rises over the first tenth of the window, falls over the last.
    fn taper(&self, t: f64) -> f64 {
        let edge = 0.1 * self.window;
        let s = if t < edge {
            t / edge
        } else if t > self.window - edge {
            (self.window - t) / edge
        } else {
            1.0
        };
        0.5 - 0.5 * (core::f64::consts::PI * s.clamp(0.0, 1.0)).cos()
    }

    /// The start: component 0 is the sinusoid `direction_i sin(ω t + phase_i)` at `ω = ω₀`
    /// with an envelope as wide as the window; the others have zero amplitude at `ω₀ 2^{±j}`.
    pub fn start(&self, direction: &[f64], phase: &[f64]) -> Vec<f64> {
        let p = self.channels;
        let mut x = vec![0.0; self.dim()];
        for j in 0..self.components {
            let c = &mut x[j * self.per()..(j + 1) * self.per()];
            let octave = if j % 2 == 1 {
                (j / 2 + 1) as f64
            } else {
                -((j / 2) as f64)
            };
            c[0] = octave * core::f64::consts::LN_2;
            if j == 0 {
                for i in 0..p {
                    // d sin(ωt + φ) = d sin φ cos ωt + d cos φ sin ωt.
                    c[1 + i] = direction[i] * phase[i].sin() / self.scale[i];
                    c[1 + p + i] = direction[i] * phase[i].cos() / self.scale[i];
                }
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn par() -> Parametrisation {
        Parametrisation {
            channels: 2,
            components: 3,
            window: 10.0,
            period: 0.01,
            energy: 0.7,
            omega0: 2.0,
            scale: vec![1.0, 0.1],
        }
    }

    #[test]
    fn every_attack_has_the_budgeted_energy_and_zero_ends() {
        let p = par();
        let x: Vec<f64> = (0..p.dim())
            .map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.3)
            .collect();
        let rows = p.samples(&x).unwrap();
        assert_eq!(rows.len(), 1000);
        let e: f64 = rows.iter().flatten().map(|v| v * v).sum::<f64>() * p.period;
        // Rescaled once: equal to rounding.
        assert!((e - 0.7).abs() < 1e-12, "{e}");
        assert!(rows[0].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn the_start_is_the_given_sinusoid() {
        let p = par();
        let x = p.start(&[0.6, 0.8], &[0.0, 1.0]);
        let rows = p.samples(&x).unwrap();
        // In the flat middle of the window, up to the envelope (exp(-½(Δt/T)²) near 1) the
        // channel ratio is 0.6 sin(ωt) : 0.8 sin(ωt + 1).
        let k = 500;
        let t = k as f64 * p.period;
        let r = rows[k][0] / rows[k][1];
        let expect = 0.6 * (2.0 * t).sin() / (0.8 * (2.0 * t + 1.0).sin());
        assert!(
            (r - expect).abs() < 1e-9 * expect.abs().max(1.0),
            "{r} vs {expect}"
        );
        // Zero coordinates give no signal.
        assert!(p.samples(&vec![0.0; p.dim()]).is_none());
    }
}
