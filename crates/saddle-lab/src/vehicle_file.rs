//! Vehicles from TOML files: a `[vehicle]` table, either complete or a preset with overrides.
//!
//! ```toml
//! [vehicle]
//! preset = "bebop2"          # optional: "bebop2", "crazyflie" or "hummingbird"
//! mass = 0.55                # any field of saddle_quad::vehicle::Vehicle overrides it
//! drag = { quadratic = [0.01, 0.01, 0.02] }   # nested tables merge key by key
//! aero = { translational_lift = 0.0 }          # RotorPy-form rotor/airframe aerodynamics
//! ```
//!
//! Without `preset` every field is required except `drag`, `aero` (omitted coefficients are
//! zero) and `gravity` (9.81). Unknown keys are errors. The vehicle is validated
//! ([`Vehicle::validate`]) before it is returned. Every error names the file (or `<string>`)
//! and the field. Examples for the presets live in `vehicles/*.toml` at the repository root.

use std::path::Path;

use saddle_quad::vehicle::{Aero, Drag, Vehicle, VehicleError};

/// Why a vehicle file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum VehicleFileError {
    /// The file could not be read.
    #[error("{origin}: cannot read vehicle file: {source}")]
    Io {
        /// The file.
        origin: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not TOML, or a field has the wrong type, is missing or unknown.
    #[error("{origin}: {message}")]
    Toml {
        /// The file, or `<string>`.
        origin: String,
        /// The parser's message (it names the key and, for syntax errors, the line).
        message: String,
    },
    /// There is no `[vehicle]` table.
    #[error("{origin}: missing [vehicle] table")]
    MissingTable {
        /// The file, or `<string>`.
        origin: String,
    },
    /// `preset` names no known vehicle.
    #[error("{origin}: field `vehicle.preset`: unknown preset `{name}` (known: bebop2, crazyflie, hummingbird)")]
    UnknownPreset {
        /// The file, or `<string>`.
        origin: String,
        /// The name given.
        name: String,
    },
    /// The parameters parse but are physically invalid.
    #[error("{origin}: {source}")]
    Invalid {
        /// The file, or `<string>`.
        origin: String,
        /// What is wrong, naming the field.
        #[source]
        source: VehicleError,
    },
}

/// The `[vehicle]` table as written: every field optional, so a preset can supply the rest.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleSpec {
    preset: Option<String>,
    mass: Option<f64>,
    inertia: Option<[f64; 3]>,
    arm: Option<f64>,
    thrust_coeff: Option<f64>,
    moment_coeff: Option<f64>,
    motor_time_constant: Option<f64>,
    max_rotor_speed: Option<f64>,
    rotor_inertia: Option<f64>,
    drag: Option<DragSpec>,
    aero: Option<AeroSpec>,
    gravity: Option<f64>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DragSpec {
    linear: Option<[f64; 3]>,
    quadratic: Option<[f64; 3]>,
    angular_linear: Option<[f64; 3]>,
    angular_quadratic: Option<[f64; 3]>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct AeroSpec {
    rotor_drag: Option<[f64; 3]>,
    translational_lift: Option<f64>,
    body_drag: Option<[f64; 3]>,
}

/// A vehicle document: one `[vehicle]` table and nothing else.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleDoc {
    vehicle: Option<VehicleSpec>,
}

/// Reads and validates the `[vehicle]` table of the TOML file at `path`.
pub fn load_vehicle(path: impl AsRef<Path>) -> Result<Vehicle, VehicleFileError> {
    let path = path.as_ref();
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| VehicleFileError::Io {
        origin: origin.clone(),
        source,
    })?;
    parse_vehicle_from(&text, &origin)
}

/// Parses and validates the `[vehicle]` table of a TOML document (errors say `<string>`).
pub fn parse_vehicle(text: &str) -> Result<Vehicle, VehicleFileError> {
    parse_vehicle_from(text, "<string>")
}

/// Parses a vehicle document, naming `origin` in errors. A vehicle document holds only the
/// `[vehicle]` table; use [`vehicle_from_table`] to read one embedded in a larger file.
/// Type and syntax errors quote the offending line of the document.
pub fn parse_vehicle_from(text: &str, origin: &str) -> Result<Vehicle, VehicleFileError> {
    let doc: VehicleDoc = toml::from_str(text).map_err(|e| VehicleFileError::Toml {
        origin: origin.to_string(),
        message: e.to_string().trim_end().to_string(),
    })?;
    let spec = doc.vehicle.ok_or_else(|| VehicleFileError::MissingTable {
        origin: origin.to_string(),
    })?;
    build(spec, origin)
}

/// A validated vehicle from the contents of a `[vehicle]` table (optional `preset` plus
/// overrides) embedded in another document, naming `origin` in errors.
pub fn vehicle_from_table(table: &toml::Table, origin: &str) -> Result<Vehicle, VehicleFileError> {
    let spec: VehicleSpec =
        toml::Value::Table(table.clone())
            .try_into()
            .map_err(|e: toml::de::Error| VehicleFileError::Toml {
                origin: origin.to_string(),
                message: format!("[vehicle]: {}", e.message()),
            })?;
    build(spec, origin)
}

fn build(spec: VehicleSpec, origin: &str) -> Result<Vehicle, VehicleFileError> {
    let base = match &spec.preset {
        Some(name) => {
            Some(
                Vehicle::preset(name).ok_or_else(|| VehicleFileError::UnknownPreset {
                    origin: origin.to_string(),
                    name: name.clone(),
                })?,
            )
        }
        None => None,
    };
    // A field from the table, else from the preset, else an error naming it.
    macro_rules! field {
        ($name:ident) => {
            match (spec.$name, &base) {
                (Some(v), _) => v,
                (None, Some(b)) => b.$name,
                (None, None) => {
                    return Err(VehicleFileError::Toml {
                        origin: origin.to_string(),
                        message: format!(
                            "missing field `vehicle.{}` (required without a `preset`)",
                            stringify!($name)
                        ),
                    })
                }
            }
        };
    }
    let base_drag = base.map(|b| b.drag).unwrap_or(Drag::ZERO);
    let d = spec.drag.unwrap_or_default();
    let base_aero = base.map(|b| b.aero).unwrap_or(Aero::ZERO);
    let a = spec.aero.unwrap_or_default();
    let vehicle = Vehicle {
        mass: field!(mass),
        inertia: field!(inertia),
        arm: field!(arm),
        thrust_coeff: field!(thrust_coeff),
        moment_coeff: field!(moment_coeff),
        motor_time_constant: field!(motor_time_constant),
        max_rotor_speed: field!(max_rotor_speed),
        rotor_inertia: field!(rotor_inertia),
        drag: Drag {
            linear: d.linear.unwrap_or(base_drag.linear),
            quadratic: d.quadratic.unwrap_or(base_drag.quadratic),
            angular_linear: d.angular_linear.unwrap_or(base_drag.angular_linear),
            angular_quadratic: d.angular_quadratic.unwrap_or(base_drag.angular_quadratic),
        },
        aero: Aero {
            rotor_drag: a.rotor_drag.unwrap_or(base_aero.rotor_drag),
            translational_lift: a.translational_lift.unwrap_or(base_aero.translational_lift),
            body_drag: a.body_drag.unwrap_or(base_aero.body_drag),
        },
        gravity: spec
            .gravity
            .unwrap_or(base.map(|b| b.gravity).unwrap_or(PAPER_GRAVITY)),
    };
    vehicle
        .validate()
        .map_err(|source| VehicleFileError::Invalid {
            origin: origin.to_string(),
            source,
        })?;
    Ok(vehicle)
}

/// The paper's `ḡ` (Section II), used when neither the file nor a preset gives `gravity`.
const PAPER_GRAVITY: f64 = 9.81;

#[cfg(test)]
mod tests {
    use super::*;

    fn repo_file(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../vehicles")
            .join(name)
    }

    /// The shipped example files spell out the presets exactly (shortest round-trip decimals).
    #[test]
    fn shipped_files_reproduce_the_presets() {
        for name in Vehicle::PRESETS {
            let v = load_vehicle(repo_file(&format!("{name}.toml"))).unwrap();
            assert_eq!(v, Vehicle::preset(name).unwrap(), "{name}");
        }
    }

    /// `Vehicle`'s own serde derive (used to write vehicles into run summaries) round-trips
    /// through a `[vehicle]` table exactly.
    #[test]
    fn serialized_vehicles_read_back_exactly() {
        for name in Vehicle::PRESETS {
            let v = Vehicle::preset(name).unwrap();
            let mut doc = toml::Table::new();
            doc.insert("vehicle".into(), toml::Value::try_from(v).unwrap());
            let text = toml::to_string(&doc).unwrap();
            assert_eq!(parse_vehicle(&text).unwrap(), v, "{text}");
        }
    }

    #[test]
    fn preset_with_overrides_merges_nested_tables() {
        let v = parse_vehicle(
            r#"
            [vehicle]
            preset = "hummingbird"
            mass = 0.6
            drag = { quadratic = [0.0, 0.0, 0.0] }
            aero = { translational_lift = 1e-3 }
            "#,
        )
        .unwrap();
        let h = Vehicle::hummingbird();
        assert_eq!(v.mass, 0.6);
        assert_eq!(v.drag.quadratic, [0.0; 3]);
        assert_eq!(v.drag.linear, h.drag.linear);
        assert_eq!(v.inertia, h.inertia);
        assert_eq!(v.aero.translational_lift, 1e-3);
        assert_eq!(v.aero.rotor_drag, h.aero.rotor_drag);
        assert_eq!(v.aero.body_drag, h.aero.body_drag);
    }

    #[test]
    fn a_complete_table_needs_no_preset_and_defaults_drag_and_gravity() {
        let v = parse_vehicle(
            r#"
            [vehicle]
            mass = 1.0
            inertia = [0.0082, 0.0082, 0.0149]
            arm = 0.2
            thrust_coeff = 1e-5
            moment_coeff = 0.02
            motor_time_constant = 0.02
            max_rotor_speed = 1200
            rotor_inertia = 2e-5
            "#,
        )
        .unwrap();
        assert_eq!(v.gravity, 9.81);
        assert_eq!(v.drag, saddle_quad::vehicle::Drag::ZERO);
        assert_eq!(v.aero, Aero::ZERO);
        assert_eq!(v.max_rotor_speed, 1200.0);
    }

    #[test]
    fn errors_name_the_origin_and_the_field() {
        let cases: [(&str, &[&str]); 11] = [
            (
                "[vehicle]\npreset = \"bebop2\"\naero = { rotor_drag = [1e-4, -1e-4, 0] }\n",
                &["<string>", "aero.rotor_drag[1]", "non-negative"],
            ),
            (
                "[vehicle]\npreset = \"bebop2\"\naero = { translational_lift = nan }\n",
                &["aero.translational_lift", "finite"],
            ),
            (
                "[vehicle]\npreset = \"bebop2\"\naero = { k_h = 1e-3 }\n",
                &["<string>", "k_h"],
            ),
            (
                "[vehicle]\npreset = \"bebop2\"\nmas = 1.0\n",
                &["<string>", "mas"],
            ),
            (
                "[vehicle]\npreset = \"bebop2\"\nmass = -1.0\n",
                &["<string>", "mass", "positive"],
            ),
            (
                "[vehicle]\npreset = \"x500\"\n",
                &["vehicle.preset", "x500"],
            ),
            ("[vehicle]\npreset = 3\n", &["preset = 3", "string"]),
            (
                "[vehicle]\nmass = 1.0\n",
                &["<string>", "missing field `vehicle.inertia`"],
            ),
            (
                "[vehicle]\npreset = \"bebop2\"\nmass = \"a\"\n",
                &["line 3", "mass = \"a\""],
            ),
            ("[vehicl]\nmass = 1.0\n", &["vehicl"]),
            ("vehicle = 1\n", &["vehicle = 1"]),
        ];
        for (text, needles) in cases {
            let msg = parse_vehicle(text).unwrap_err().to_string();
            for n in needles {
                assert!(msg.contains(n), "`{msg}` lacks `{n}`");
            }
        }
        let nested = parse_vehicle("[vehicle]\npreset = \"bebop2\"\ndrag = { lin = [0, 0, 0] }\n")
            .unwrap_err()
            .to_string();
        assert!(nested.contains("lin"), "{nested}");
        assert!(matches!(
            parse_vehicle("[other]\nx = 1\n"),
            Err(VehicleFileError::Toml { .. })
        ));
        // Embedded in another document.
        let doc: toml::Table = "[vehicle]\npreset = \"crazyflie\"\nmass = 0.031\n"
            .parse()
            .unwrap();
        let toml::Value::Table(t) = &doc["vehicle"] else {
            panic!()
        };
        let v = vehicle_from_table(t, "scenario.toml").unwrap();
        assert_eq!(v.mass, 0.031);
        let mut bad = t.clone();
        bad.insert("arm".into(), toml::Value::String("x".into()));
        let e = vehicle_from_table(&bad, "scenario.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("scenario.toml:"), "{e}");
        assert!(matches!(
            parse_vehicle(""),
            Err(VehicleFileError::MissingTable { .. })
        ));
        let e = load_vehicle("/nonexistent/v.toml").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/v.toml: cannot read"),
            "{e}"
        );
        // Syntax errors carry the line.
        let e = parse_vehicle("[vehicle]\nmass = = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
    }
}
