//! Open-loop playback: the vehicle flies a table of commands against time, whatever its
//! state. It reproduces a peer simulator's trajectory from the same rotor commands (the
//! plant's cross-checks against RotorPy are flown this way) and drives identification runs.
//!
//! Each row is `(t, c₁, c₂, c₃, c₄)`: rotor speeds `ω₁..ω₄` (rad/s, mapped to thrusts
//! `k_f ω²` and through the mixer of eq. (8) to the wrench) or the wrench
//! `[T, τ_φ, τ_θ, τ_ψ]` itself. Between rows the command is held (zero-order hold, the
//! default) or interpolated linearly; before the first row it is the first row, after the
//! last the last. A command is looked up by bisection, so a call costs `O(log rows)` and
//! allocates nothing.

use alloc::vec::Vec;

use nalgebra::Vector4;
use saddle_core::check::FieldError;

use crate::control::{ControlInput, ControlOutput, Controller};
use crate::mixer::Mixer;
use crate::vehicle::Vehicle;

/// What the table's four columns command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Command {
    /// Rotor speeds `ω₁..ω₄`, rad/s, each in `[0, ω_max]`.
    #[default]
    RotorSpeeds,
    /// The wrench `[T, τ_φ, τ_θ, τ_ψ]`, N and N m (the rotor limits still act in the plant).
    Wrench,
}

/// How a command between two rows is formed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    /// The last row at or before `t` (zero-order hold).
    #[default]
    Hold,
    /// Linear between the rows around `t`.
    Linear,
}

/// The open-loop controller (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct OpenLoop {
    times: Vec<f64>,
    values: Vec<[f64; 4]>,
    command: Command,
    interpolation: Interpolation,
    mixer: Mixer,
    thrust_coeff: f64,
}

impl OpenLoop {
    /// The playback of `rows` (`[t, c₁, c₂, c₃, c₄]`) for `vehicle`. Errors name
    /// `table[i]` (or `table[i][j]`): at least one row, finite entries, times strictly
    /// increasing, rotor speeds in `[0, ω_max]`.
    pub fn new(
        vehicle: &Vehicle,
        command: Command,
        interpolation: Interpolation,
        rows: &[[f64; 5]],
    ) -> Result<Self, FieldError> {
        if rows.is_empty() {
            return Err(FieldError::invalid("table", "needs at least one row"));
        }
        for (i, row) in rows.iter().enumerate() {
            if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                return Err(FieldError::invalid(
                    alloc::format!("table[{i}][{j}]"),
                    alloc::format!("must be finite, got {}", row[j]),
                ));
            }
            if i > 0 && row[0] <= rows[i - 1][0] {
                return Err(FieldError::invalid(
                    alloc::format!("table[{i}][0]"),
                    alloc::format!(
                        "times must increase strictly: {} after {}",
                        row[0],
                        rows[i - 1][0]
                    ),
                ));
            }
            if command == Command::RotorSpeeds {
                let max = vehicle.max_rotor_speed;
                if let Some(j) = (1..5).find(|&j| row[j] < 0.0 || row[j] > max) {
                    return Err(FieldError::invalid(
                        alloc::format!("table[{i}][{j}]"),
                        alloc::format!(
                            "rotor speed {} rad/s is outside [0, {max}] (max_rotor_speed)",
                            row[j]
                        ),
                    ));
                }
            }
        }
        Ok(Self {
            times: rows.iter().map(|r| r[0]).collect(),
            values: rows.iter().map(|r| [r[1], r[2], r[3], r[4]]).collect(),
            command,
            interpolation,
            mixer: Mixer::new(vehicle),
            thrust_coeff: vehicle.thrust_coeff,
        })
    }

    /// The table's four columns at time `t` (module docs).
    pub fn columns_at(&self, t: f64) -> [f64; 4] {
        // Rows with time <= t.
        let k = self.times.partition_point(|&ti| ti <= t);
        if k == 0 {
            return self.values[0];
        }
        let i = k - 1;
        if self.interpolation == Interpolation::Hold || i + 1 == self.times.len() {
            return self.values[i];
        }
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let s = (t - t0) / (t1 - t0);
        let (a, b) = (self.values[i], self.values[i + 1]);
        core::array::from_fn(|j| a[j] + s * (b[j] - a[j]))
    }

    /// The wrench commanded at time `t`.
    pub fn wrench_at(&self, t: f64) -> Vector4<f64> {
        let c = Vector4::from(self.columns_at(t));
        match self.command {
            Command::Wrench => c,
            Command::RotorSpeeds => self.mixer.wrench(&c.map(|w| self.thrust_coeff * w * w)),
        }
    }
}

impl Controller for OpenLoop {
    fn name(&self) -> &str {
        "open_loop"
    }

    /// Stateless: the command depends on time alone.
    fn reset(&mut self) {}

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let u = self.wrench_at(input.t);
        ControlOutput {
            u,
            u_o: u - input.desired.u,
            adversary: None,
            value: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cf() -> Vehicle {
        Vehicle::crazyflie()
    }

    #[test]
    fn hold_and_linear_interpolate_as_documented() {
        let rows = [[0.0, 1.0, 2.0, 3.0, 4.0], [1.0, 3.0, 2.0, 1.0, 0.0]];
        let hold = OpenLoop::new(&cf(), Command::Wrench, Interpolation::Hold, &rows).unwrap();
        let lin = OpenLoop::new(&cf(), Command::Wrench, Interpolation::Linear, &rows).unwrap();
        assert_eq!(hold.columns_at(-1.0), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(hold.columns_at(0.5), [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(hold.columns_at(1.0), [3.0, 2.0, 1.0, 0.0]);
        assert_eq!(hold.columns_at(9.0), [3.0, 2.0, 1.0, 0.0]);
        assert_eq!(lin.columns_at(0.25), [1.5, 2.0, 2.5, 3.0]);
        assert_eq!(lin.columns_at(9.0), [3.0, 2.0, 1.0, 0.0]);
    }

    #[test]
    fn equal_rotor_speeds_give_the_thrust_and_no_torque() {
        let v = cf();
        let w = 2000.0;
        let c = OpenLoop::new(
            &v,
            Command::RotorSpeeds,
            Interpolation::Hold,
            &[[0.0, w, w, w, w]],
        )
        .unwrap();
        let u = c.wrench_at(0.0);
        // Four equal thrusts sum exactly (the mixer pairs its sums) and cancel in torque.
        assert_eq!(u[0], 4.0 * v.thrust_coeff * w * w);
        assert_eq!((u[1], u[2], u[3]), (0.0, 0.0, 0.0));
    }

    #[test]
    fn bad_tables_name_the_entry() {
        let v = cf();
        let e = OpenLoop::new(&v, Command::Wrench, Interpolation::Hold, &[]).unwrap_err();
        assert_eq!(e.field, "table");
        let rows = [[0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]];
        let e = OpenLoop::new(&v, Command::Wrench, Interpolation::Hold, &rows).unwrap_err();
        assert_eq!(e.field, "table[1][0]");
        let rows = [[0.0, 0.0, 3000.0, 0.0, 0.0]];
        let e = OpenLoop::new(&v, Command::RotorSpeeds, Interpolation::Hold, &rows).unwrap_err();
        assert_eq!(e.field, "table[0][2]");
        let rows = [[0.0, 0.0, f64::NAN, 0.0, 0.0]];
        let e = OpenLoop::new(&v, Command::Wrench, Interpolation::Hold, &rows).unwrap_err();
        assert_eq!(e.field, "table[0][2]");
    }
}
