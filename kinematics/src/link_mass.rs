//! Mass and inertia of the links, and the payload, from the arm file's
//! optional fields, with the defaults the presets use.
//!
//! ```toml
//! payload_kg = 0.0              # optional: a point mass carried at end 1 (kg)
//! [[joint]]
//! mass = 0.49                   # optional: the link this joint turns (kg)
//! inertia = [2e-4, 2e-4, 2e-4]  # optional: principal moments about its centre (kg m^2)
//! ```
//!
//! Defaults, where the numbers come from: a station arm (the SSRMS pattern)
//! carries its mass in the joint units at the ends and is light along its two
//! long booms. Scaled to a lab arm of this size that is one compact
//! harmonic-drive joint unit per link ([`ACTUATOR_MASS_KG`], after the Kinova
//! Gen3 lite: 5.4 kg over 6 joints and 0.76 m of reach) plus a carbon boom
//! ([`BOOM_MASS_KG_PER_M`], a 40 mm tube with its cabling) along the link's
//! DH segment; the inertia is that of a rod of the segment's length and
//! [`BOOM_RADIUS_M`], the same about every axis (a conservative bound, since
//! the joint unit's own inertia is not modelled apart).
use crate::error::FileError;
use crate::model::DhRow;
use crate::JOINTS;

/// Mass of one joint unit with its housing (kg).
pub const ACTUATOR_MASS_KG: f64 = 0.4;
/// Mass per metre of link boom (kg/m).
pub const BOOM_MASS_KG_PER_M: f64 = 1.5;
/// Radius of the boom, for the default inertia (m).
pub const BOOM_RADIUS_M: f64 = 0.03;
/// Largest mass of one link, and of the payload, that a file may give (kg).
pub const MAX_MASS_KG: f64 = 1_000.0;

/// The rigid-body properties of one link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkMass {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Principal moments of inertia about the link's centre of mass, along
    /// the axes of the link's DH frame (kg m^2).
    pub inertia_kg_m2: [f64; 3],
}

impl LinkMass {
    /// The default for a link of `row`: a joint unit plus a boom of the
    /// row's segment length, inertia of a rod of that length.
    pub fn default_for(row: &DhRow) -> LinkMass {
        let length = row.a.hypot(row.d);
        let mass_kg = ACTUATOR_MASS_KG + BOOM_MASS_KG_PER_M * length;
        let moment = mass_kg * (length * length / 12.0 + BOOM_RADIUS_M * BOOM_RADIUS_M / 2.0);
        LinkMass {
            mass_kg,
            inertia_kg_m2: [moment; 3],
        }
    }
}

/// What one `[[joint]]` says of its link's mass, as read.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MassEntry {
    pub mass: Option<f64>,
    pub inertia: Option<[f64; 3]>,
}

/// Every link's mass and inertia: the file's where it gives them (checked),
/// the default otherwise. A given mass without an inertia scales the
/// default inertia with it.
pub fn link_masses(
    entries: &[MassEntry; JOINTS],
    rows: &[DhRow; JOINTS],
    source_name: &str,
) -> Result<[LinkMass; JOINTS], FileError> {
    let mut out = [LinkMass::default_for(&rows[0]); JOINTS];
    for (i, (entry, row)) in entries.iter().zip(rows).enumerate() {
        let default = LinkMass::default_for(row);
        let mass_kg = match entry.mass {
            None => default.mass_kg,
            Some(m) if m.is_finite() && m > 0.0 && m <= MAX_MASS_KG => m,
            Some(m) => {
                return Err(FileError::invalid(
                    source_name,
                    format!("joint[{}].mass", i + 1),
                    m.to_string(),
                    &format!("must be a mass in kg above 0 and at most {MAX_MASS_KG}"),
                ))
            }
        };
        let inertia_kg_m2 = match entry.inertia {
            None => default
                .inertia_kg_m2
                .map(|moment| moment * mass_kg / default.mass_kg),
            Some(moments) => {
                check_inertia(&moments).map_err(|reason| {
                    FileError::invalid(
                        source_name,
                        format!("joint[{}].inertia", i + 1),
                        format!("{moments:?}"),
                        reason,
                    )
                })?;
                moments
            }
        };
        out[i] = LinkMass {
            mass_kg,
            inertia_kg_m2,
        };
    }
    Ok(out)
}

/// Principal moments a rigid body can have: positive, finite, and each at
/// most the sum of the other two.
fn check_inertia(m: &[f64; 3]) -> Result<(), &'static str> {
    if !m.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err("every principal moment must be a positive number (kg m^2)");
    }
    let [a, b, c] = *m;
    // A little slack for moments written rounded.
    let slack = 1e-9 * (a + b + c);
    if a > b + c + slack || b > a + c + slack || c > a + b + slack {
        return Err("each principal moment must be at most the sum of the other two");
    }
    Ok(())
}

/// The payload carried at end 1 (kg): 0 when the file gives none.
pub fn payload(value: Option<f64>, source_name: &str) -> Result<f64, FileError> {
    match value {
        None => Ok(0.0),
        Some(m) if m.is_finite() && (0.0..=MAX_MASS_KG).contains(&m) => Ok(m),
        Some(m) => Err(FileError::invalid(
            source_name,
            "payload_kg".to_string(),
            m.to_string(),
            &format!("must be a mass in kg from 0 to {MAX_MASS_KG}"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ArmModel;

    fn rows() -> [DhRow; JOINTS] {
        ArmModel::preset("default").expect("default arm").rows
    }

    #[test]
    fn absent_fields_give_a_joint_unit_plus_its_boom() {
        let rows = rows();
        let masses = link_masses(&[MassEntry::default(); JOINTS], &rows, "t").unwrap();
        // Joint 3 turns the 0.3 m upper boom (a = 0.3, d = 0.06).
        let expected = ACTUATOR_MASS_KG + BOOM_MASS_KG_PER_M * 0.3f64.hypot(0.06);
        assert!((masses[2].mass_kg - expected).abs() < 1e-12);
        assert!(
            masses[2].mass_kg > masses[0].mass_kg,
            "a boom link is heavier"
        );
    }

    #[test]
    fn given_mass_scales_the_inertia_and_given_inertia_is_kept() {
        let rows = rows();
        let mut entries = [MassEntry::default(); JOINTS];
        entries[0].mass = Some(2.0 * LinkMass::default_for(&rows[0]).mass_kg);
        entries[1].inertia = Some([0.01, 0.02, 0.025]);
        let masses = link_masses(&entries, &rows, "t").unwrap();
        let default = LinkMass::default_for(&rows[0]);
        assert!((masses[0].inertia_kg_m2[0] - 2.0 * default.inertia_kg_m2[0]).abs() < 1e-15);
        assert_eq!(masses[1].inertia_kg_m2, [0.01, 0.02, 0.025]);
    }

    #[test]
    fn impossible_values_are_refused_naming_the_field() {
        let rows = rows();
        let mut entries = [MassEntry::default(); JOINTS];
        entries[4].mass = Some(-1.0);
        let err = link_masses(&entries, &rows, "arm.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("arm.toml") && err.contains("joint[5].mass"),
            "{err}"
        );
        let mut entries = [MassEntry::default(); JOINTS];
        entries[6].inertia = Some([0.01, 0.01, 0.05]);
        let err = link_masses(&entries, &rows, "arm.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("joint[7].inertia"), "{err}");
        assert!(payload(Some(f64::NAN), "arm.toml").is_err());
        assert_eq!(payload(None, "arm.toml"), Ok(0.0));
    }
}

#[cfg(test)]
mod file_tests {
    use crate::ArmModel;

    #[test]
    fn the_arm_file_s_fields_reach_the_model() {
        let text = include_str!("../../config/arms/default.toml")
            .replacen(
                "name = \"default\"",
                "name = \"loaded\"\npayload_kg = 2.5",
                1,
            )
            .replacen("radius = 0.02", "radius = 0.02\nmass = 1.25", 1);
        let arm = ArmModel::from_toml_str(&text, "loaded.toml").expect("valid arm");
        assert_eq!(arm.payload_kg, 2.5);
        assert_eq!(arm.link_masses[0].mass_kg, 1.25);
        let preset = ArmModel::preset("default").expect("default arm");
        assert_eq!(preset.payload_kg, 0.0);
        assert_eq!(arm.link_masses[1], preset.link_masses[1]);
        let bad = text.replacen("mass = 1.25", "mass = \"heavy\"", 1);
        assert!(ArmModel::from_toml_str(&bad, "bad.toml").is_err());
    }
}
