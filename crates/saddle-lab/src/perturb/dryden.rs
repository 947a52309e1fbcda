//! Dryden turbulence (MIL-F-8785C, as restated in MIL-HDBK-1797), low-altitude form, as a
//! force disturbance through the vehicle's own drag.
//!
//! Shaping filters (`V` the airspeed, `L` the scale lengths, `σ` the intensities), driven by
//! unit white noise; their one-sided spectra integrate to `σ²`:
//!
//! ```text
//!   H_u(s) = σ_u sqrt(2 L_u / (π V)) / (1 + (L_u/V) s)
//!   H_v(s) = σ_v sqrt(L_v / (π V)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²     (same for w)
//! ```
//!
//! Low altitude (`h` in feet, `10 <= h <= 1000`): `L_w = h`, `L_u = L_v = h / (0.177 +
//! 0.000823 h)^1.2`, `σ_w = 0.1 W20`, `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`, with `W20`
//! the wind speed at 20 ft: 15 kt light, 30 kt moderate, 45 kt severe.
//!
//! Discretisation is exact at the control period (the sampled process has the continuous
//! one's covariance at the sample times): the first-order filter is an Ornstein-Uhlenbeck
//! step `x' = e^{-a dt} x + σ sqrt(1 - e^{-2a dt}) n`; the second-order one a 2-state
//! step `x' = Φ x + L n` with `Φ = e^{A dt}` and `L Lᵀ` the integral of the noise covariance
//! over the period (series for small `2a dt`, which would cancel in closed form). Each starts in
//! its stationary distribution.
//!
//! Axes: `u` along +x (north, the mean-wind direction), `v` along +y, `w` along +z (down).
//! The wind `W = mean_wind + gust` acts through the drag of eq. (6) on the air-relative
//! velocity: `δ1 += N1(v - W) - N1(v)` with the plant's drag terms (so the total drag is
//! `N1(v - W)`; with drag switched off in the plant the wind has no effect), held over each
//! control period.

use nalgebra::{Matrix2, Vector2, Vector3};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use saddle_quad::dynamics::Plant;
use saddle_quad::vehicle::Vehicle;

use saddle_core::check::{finite_all, positive, FieldError};

/// Fastest airspeed a gust model may be asked for (m/s): ten times a quadrotor's top speed.
pub const MAX_AIRSPEED: f64 = 200.0;

const FT: f64 = 0.3048;
const KNOT: f64 = 0.514444;

/// Turbulence intensity presets (MIL-F-8785C `W20`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Turbulence {
    /// `W20` = 15 kt (7.72 m/s).
    #[default]
    Light,
    /// `W20` = 30 kt.
    Moderate,
    /// `W20` = 45 kt.
    Severe,
}

impl Turbulence {
    /// `W20` (m/s).
    pub fn w20(&self) -> f64 {
        KNOT * match self {
            Turbulence::Light => 15.0,
            Turbulence::Moderate => 30.0,
            Turbulence::Severe => 45.0,
        }
    }
}

/// Dryden gust settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrydenConfig {
    /// Intensity preset. Default light.
    pub intensity: Turbulence,
    /// `W20` (m/s), overrides `intensity`. Default `None`.
    pub wind_speed_20ft: Option<f64>,
    /// Altitude above ground (m) for the scale lengths, clamped to [10, 1000] ft. Default 24 m
    /// (the paper's circle).
    pub altitude: f64,
    /// Airspeed `V` (m/s) that turns the frozen spatial field into time: the filters' corner
    /// frequencies are `V/L`. Default 5 m/s.
    pub airspeed: f64,
    /// Steady wind (m/s, NED) added to the gust. Default 0.
    pub mean_wind: [f64; 3],
    /// Intensities `[σ_u, σ_v, σ_w]` (m/s), overriding the MIL-F-8785C ones. Default `None`.
    pub sigma: Option<[f64; 3]>,
    /// Scale lengths `[L_u, L_v, L_w]` (m), overriding the MIL-F-8785C ones. Default `None`.
    pub length: Option<[f64; 3]>,
}

impl Default for DrydenConfig {
    fn default() -> Self {
        Self {
            intensity: Turbulence::Light,
            wind_speed_20ft: None,
            altitude: 24.0,
            airspeed: 5.0,
            mean_wind: [0.0; 3],
            sigma: None,
            length: None,
        }
    }
}

impl DrydenConfig {
    /// Checks ranges.
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        if let Some(w) = self.wind_speed_20ft {
            saddle_core::check::non_negative(&format!("{field}.wind_speed_20ft"), w)?;
        }
        positive(&format!("{field}.altitude"), self.altitude)?;
        positive(&format!("{field}.airspeed"), self.airspeed)?;
        if self.airspeed > MAX_AIRSPEED {
            return Err(FieldError::invalid(
                format!("{field}.airspeed"),
                format!(
                    "{} m/s is above {MAX_AIRSPEED} m/s, beyond any multirotor (the turbulence \
                     time scales L/V would vanish)",
                    self.airspeed
                ),
            ));
        }
        finite_all(&format!("{field}.mean_wind"), &self.mean_wind)?;
        if let Some(s) = &self.sigma {
            for (i, x) in s.iter().enumerate() {
                saddle_core::check::non_negative(&format!("{field}.sigma[{i}]"), *x)?;
            }
        }
        if let Some(l) = &self.length {
            for (i, x) in l.iter().enumerate() {
                positive(&format!("{field}.length[{i}]"), *x)?;
            }
        }
        Ok(())
    }

    /// `([σ_u, σ_v, σ_w], [L_u, L_v, L_w])` in SI units (overrides applied).
    pub fn intensities_and_lengths(&self) -> ([f64; 3], [f64; 3]) {
        let h = (self.altitude / FT).clamp(10.0, 1000.0);
        let den = 0.177 + 0.000823 * h;
        let w20 = self.wind_speed_20ft.unwrap_or(self.intensity.w20());
        let sw = 0.1 * w20;
        let su = sw / libm::pow(den, 0.4);
        let lu = h / libm::pow(den, 1.2) * FT;
        let sigma = self.sigma.unwrap_or([su, su, sw]);
        let length = self.length.unwrap_or([lu, lu, h * FT]);
        (sigma, length)
    }
}

/// `∫₀ᵀ sⁿ e^{-k s} ds` for n = 0, 1, 2 without cancellation for small `kT`.
fn exp_moments(k: f64, t: f64) -> [f64; 3] {
    let x = k * t;
    if x < 0.5 {
        // Tⁿ⁺¹ Σ_j (-x)^j / (j! (n + 1 + j)); 30 terms reach 0.5^30/30! (far below 1 ulp).
        let mut out = [0.0; 3];
        for (n, o) in out.iter_mut().enumerate() {
            let mut term = 1.0; // (-x)^j / j!
            let mut sum = 0.0;
            for j in 0..30 {
                sum += term / (n + 1 + j) as f64;
                term *= -x / (j + 1) as f64;
            }
            *o = sum * libm::pow(t, (n + 1) as f64);
        }
        out
    } else {
        let e = libm::exp(-x);
        [
            (1.0 - e) / k,
            (1.0 - e * (1.0 + x)) / (k * k),
            (2.0 - e * (2.0 + 2.0 * x + x * x)) / (k * k * k),
        ]
    }
}

/// One second-order Dryden channel `σ sqrt(L/(πV)) (1 + √3 τ s)/(1 + τ s)²`, `a = 1/τ`:
/// `x1' = x2`, `x2' = -a² x1 - 2a x2 + η` (unit intensity), `y = c (a² x1 + √3 a x2)`,
/// `c = σ / sqrt(a)` (stationary `Var x = diag(1/(4a³), 1/(4a))`, so `Var y = σ²`).
#[derive(Clone, Debug)]
struct SecondOrder {
    phi: Matrix2<f64>,
    chol: Matrix2<f64>,
    out: Vector2<f64>,
    x: Vector2<f64>,
}

impl SecondOrder {
    fn new(sigma: f64, a: f64, dt: f64, rng: &mut ChaCha8Rng) -> Self {
        let e = libm::exp(-a * dt);
        // e^{At} = e^{-at} (I + (A + aI) t), A + aI = [[a, 1], [-a², -a]] (nilpotent).
        let phi = Matrix2::new(1.0 + a * dt, dt, -a * a * dt, 1.0 - a * dt) * e;
        // e^{As} b = e^{-as} [s, 1 - a s]: integrate its outer product.
        let [i0, i1, i2] = exp_moments(2.0 * a, dt);
        let q11 = i2;
        let q12 = i1 - a * i2;
        let q22 = i0 - 2.0 * a * i1 + a * a * i2;
        let l11 = libm::sqrt(q11);
        let l21 = q12 / l11;
        let l22 = libm::sqrt((q22 - l21 * l21).max(0.0));
        let chol = Matrix2::new(l11, 0.0, l21, l22);
        let c = sigma / libm::sqrt(a);
        let out = Vector2::new(c * a * a, c * libm::sqrt(3.0) * a);
        let x = Vector2::new(
            super::normal(rng) / libm::sqrt(4.0 * a * a * a),
            super::normal(rng) / libm::sqrt(4.0 * a),
        );
        Self { phi, chol, out, x }
    }

    #[inline]
    fn sample(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        let y = self.out.dot(&self.x);
        let n = Vector2::new(super::normal(rng), super::normal(rng));
        self.x = self.phi * self.x + self.chol * n;
        y
    }
}

/// The run-time gust generator.
#[derive(Clone, Debug)]
pub struct DrydenGust {
    u_phi: f64,
    u_drive: f64,
    u: f64,
    v: SecondOrder,
    w: SecondOrder,
    mean: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl DrydenGust {
    /// The generator for `config` sampled every `dt` seconds, seeded with `rng` (its own
    /// stream). `config` must be valid.
    pub fn new(config: &DrydenConfig, dt: f64, mut rng: ChaCha8Rng) -> Self {
        let (sigma, length) = config.intensities_and_lengths();
        let a = length.map(|l| config.airspeed / l);
        let u_phi = libm::exp(-a[0] * dt);
        let u = sigma[0] * super::normal(&mut rng);
        let v = SecondOrder::new(sigma[1], a[1], dt, &mut rng);
        let w = SecondOrder::new(sigma[2], a[2], dt, &mut rng);
        Self {
            u_phi,
            u_drive: sigma[0] * libm::sqrt(1.0 - u_phi * u_phi),
            u,
            v,
            w,
            mean: Vector3::from(config.mean_wind),
            rng,
        }
    }

    /// Gust velocity (m/s, NED, without the mean wind) over the current period; advances one
    /// period.
    #[inline]
    pub fn sample(&mut self) -> Vector3<f64> {
        let u = self.u;
        self.u = self.u_phi * self.u + self.u_drive * super::normal(&mut self.rng);
        let v = self.v.sample(&mut self.rng);
        let w = self.w.sample(&mut self.rng);
        Vector3::new(u, v, w)
    }

    /// The steady wind.
    pub fn mean_wind(&self) -> Vector3<f64> {
        self.mean
    }
}

/// `δ1` of wind `wind` on `plant` moving at `v`: `N1(v - W) - N1(v)` with
/// `N1(v) = -(D1 v + D1q |v|∘v)/m` (eq. 6), each drag term as switched in the plant.
#[inline]
pub fn wind_acceleration(plant: &Plant, v: &Vector3<f64>, wind: &Vector3<f64>) -> Vector3<f64> {
    let veh: &Vehicle = plant.vehicle();
    let lin = if plant.config().linear_drag { 1.0 } else { 0.0 };
    let quad = if plant.config().quadratic_drag {
        1.0
    } else {
        0.0
    };
    let n1 = |x: &Vector3<f64>| {
        Vector3::from_fn(|i, _| {
            -(lin * veh.drag.linear[i] * x[i] + quad * veh.drag.quadratic[i] * x[i].abs() * x[i])
                / veh.mass
        })
    };
    n1(&(v - wind)) - n1(v)
}

#[cfg(test)]
mod tests {
    use super::exp_moments;

    #[test]
    fn exp_moments_series_and_closed_form_agree_at_the_switch() {
        // Both branches are accurate near x = 0.5 (no cancellation there): 1e-14 relative.
        let k = 2.0;
        for t in [0.2499, 0.25, 0.2501] {
            let s = exp_moments(k, t);
            let x = k * t;
            let e = (-x).exp();
            let c = [
                (1.0 - e) / k,
                (1.0 - e * (1.0 + x)) / (k * k),
                (2.0 - e * (2.0 + 2.0 * x + x * x)) / (k * k * k),
            ];
            for n in 0..3 {
                assert!(
                    (s[n] - c[n]).abs() <= 1e-13 * c[n],
                    "n {n}: {} vs {}",
                    s[n],
                    c[n]
                );
            }
        }
    }
}
