//! The driven rig's `rig.toml`: a body moved along a guide by a measured
//! drive force, its position sensor and its force channel.
//!
//! ```toml
//! [rig]
//! kind = "driven"
//! block_mass_kg = 95.0          # optional: absent (or --identify-mass) -> identified
//! belt_speed_m_per_s = 0.0      # the guide's speed (default 0: fixed)
//! normal_force_n = 10.0         # optional; needed only for --coefficient
//!
//! [channels.displacement]       # volts = volts_per_unit·metres + offset_volts
//! column = "position_m"
//! volts_per_unit = 1.0
//!
//! [channels.force]              # volts = volts_per_unit·newtons + offset_volts
//! column = "motor_voltage_v"
//! volts_per_unit = 0.028449
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::rig::{Channel, Conditioning, RigError, RigFileKind};

/// The whole driven `rig.toml`. Unknown keys anywhere are errors.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenRigFile {
    pub rig: DrivenSection,
    pub channels: DrivenChannels,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conditioning: Option<Conditioning>,
}

/// The `[rig]` table of a driven rig.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenSection {
    pub kind: RigFileKind,
    /// The moving mass, kg; absent: identified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub block_mass_kg: Option<f64>,
    /// The guide's speed, m/s (0: a fixed guide).
    #[serde(default)]
    pub belt_speed_m_per_s: f64,
    /// The normal force, N: only for fitting F/N (`--coefficient`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_force_n: Option<f64>,
}

/// The position sensor and the drive-force channel.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DrivenChannels {
    pub displacement: Channel,
    pub force: Channel,
}

/// A validated driven rig.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrivenRig {
    pub mass_kg: Option<f64>,
    pub guide_speed_m_per_s: f64,
    pub normal_force_n: Option<f64>,
}

/// Whether the rig file at `path` describes a driven rig
/// ([`RigFileKind::of_file`]).
///
/// # Errors
/// As [`RigFileKind::of_file`].
pub fn is_driven(path: &Path) -> Result<bool, RigError> {
    Ok(RigFileKind::of_file(path)?.is_driven())
}

impl DrivenRigFile {
    /// Reads and validates a driven `rig.toml`.
    ///
    /// # Errors
    /// A [`RigError`] naming the file and the key at fault.
    pub fn read(path: &Path) -> Result<DrivenRigFile, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let file: DrivenRigFile = toml::from_str(&text).map_err(|e| RigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        file.physical(path)?;
        Ok(file)
    }

    /// The validated rig; `path` is only used in messages.
    ///
    /// # Errors
    /// [`RigError::Invalid`] naming the key at fault.
    pub fn physical(&self, path: &Path) -> Result<DrivenRig, RigError> {
        let bad = |field: &str, expected: &str| RigError::Invalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            expected: expected.to_string(),
        };
        let r = &self.rig;
        if !r.kind.is_driven() {
            return Err(bad(
                "rig.kind",
                "\"driven\" (a belt rig is read as a RigFile)",
            ));
        }
        for (field, v) in [
            ("rig.block_mass_kg", r.block_mass_kg),
            ("rig.normal_force_n", r.normal_force_n),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0 && v < 1e12) {
                    return Err(bad(field, "a positive finite number (below 1e12)"));
                }
            }
        }
        if !(r.belt_speed_m_per_s.is_finite() && r.belt_speed_m_per_s.abs() < 1e6) {
            return Err(bad(
                "rig.belt_speed_m_per_s",
                "a finite signed guide speed in m/s (0 for a fixed guide)",
            ));
        }
        for (role, ch) in [
            ("displacement", &self.channels.displacement),
            ("force", &self.channels.force),
        ] {
            if !(ch.volts_per_unit.is_finite() && ch.volts_per_unit != 0.0) {
                return Err(bad(
                    &format!("channels.{role}.volts_per_unit"),
                    "a finite, non-zero gain (volts per metre, or per newton)",
                ));
            }
            if !ch.offset_volts.is_finite() {
                return Err(bad(
                    &format!("channels.{role}.offset_volts"),
                    "a finite offset in volts",
                ));
            }
        }
        if self.channels.displacement.column == self.channels.force.column {
            return Err(bad(
                "channels.force.column",
                "a column other than the displacement's",
            ));
        }
        Ok(DrivenRig {
            mass_kg: r.block_mass_kg,
            guide_speed_m_per_s: r.belt_speed_m_per_s,
            normal_force_n: r.normal_force_n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG: &str = r#"
[rig]
kind = "driven"
block_mass_kg = 95.0
normal_force_n = 10.0

[channels.displacement]
column = "position_m"
volts_per_unit = 1.0

[channels.force]
column = "motor_voltage_v"
volts_per_unit = 0.028449
"#;

    fn parse(text: &str) -> Result<DrivenRig, RigError> {
        let file: DrivenRigFile = toml::from_str(text).map_err(|e| RigError::Parse {
            path: "rig.toml".into(),
            message: e.to_string(),
        })?;
        file.physical(Path::new("rig.toml"))
    }

    #[test]
    fn the_issue_example_reads_with_a_fixed_guide_by_default() {
        let rig = parse(RIG).unwrap();
        assert_eq!(rig.mass_kg, Some(95.0));
        assert_eq!(rig.guide_speed_m_per_s, 0.0);
        assert_eq!(
            RigFileKind::declared(Path::new("r"), RIG).unwrap(),
            RigFileKind::Driven
        );
    }

    #[test]
    fn unknown_keys_and_bad_values_are_refused_by_name() {
        let unknown = RIG.replace("normal_force_n = 10.0", "k1_n_per_m = 3.0");
        let e = parse(&unknown).unwrap_err().to_string();
        assert!(e.contains("k1_n_per_m"), "{e}");
        let negative = RIG.replace("block_mass_kg = 95.0", "block_mass_kg = -1.0");
        let e = parse(&negative).unwrap_err().to_string();
        assert!(e.contains("rig.block_mass_kg"), "{e}");
        let zero_gain = RIG.replace("volts_per_unit = 0.028449", "volts_per_unit = 0.0");
        let e = parse(&zero_gain).unwrap_err().to_string();
        assert!(e.contains("channels.force.volts_per_unit"), "{e}");
        let no_force = RIG.split("[channels.force]").next().unwrap().to_string();
        let e = parse(&no_force).unwrap_err().to_string();
        assert!(e.contains("force"), "{e}");
    }
}
