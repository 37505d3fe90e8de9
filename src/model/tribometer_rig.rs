//! The tribometer's `rig.toml`: the position of the moving body, the
//! friction force measured directly and, optionally, the normal force.
//!
//! ```toml
//! [rig]
//! kind = "tribometer"
//! normal_force_n = 4.8          # optional: a constant normal force
//!
//! [channels.displacement]       # volts = volts_per_unit·metres + offset_volts
//! column = "Position [mm]"
//! volts_per_unit = 1000.0
//!
//! [channels.friction]           # volts = volts_per_unit·newtons + offset_volts
//! column = "Friction [uN]"
//! volts_per_unit = -1.0e6       # negative: the sensor's sign is against the motion
//!
//! [channels.normal]             # optional: the coefficient sample by sample
//! column = "Normal [uN]"
//! volts_per_unit = 1.0e6
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::rig::{Channel, RigError, RigFileKind};

/// The whole tribometer `rig.toml`. Unknown keys anywhere are errors.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TribometerRigFile {
    pub rig: TribometerSection,
    pub channels: TribometerChannels,
}

/// The `[rig]` table of a tribometer.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TribometerSection {
    pub kind: RigFileKind,
    /// A constant normal force, N, where no channel measures it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_force_n: Option<f64>,
}

/// The position, friction and (optional) normal-force channels.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TribometerChannels {
    pub displacement: Channel,
    pub friction: Channel,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<Channel>,
}

impl TribometerRigFile {
    /// Reads and validates a tribometer `rig.toml`.
    ///
    /// # Errors
    /// A [`RigError`] naming the file and the key at fault.
    pub fn read(path: &Path) -> Result<TribometerRigFile, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        TribometerRigFile::parse(path, &text)
    }

    /// Parses and validates the text of a tribometer `rig.toml`; `path` is
    /// only used in messages.
    ///
    /// # Errors
    /// As [`TribometerRigFile::read`].
    pub fn parse(path: &Path, text: &str) -> Result<TribometerRigFile, RigError> {
        let file: TribometerRigFile = toml::from_str(text).map_err(|e| RigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        file.validate(path)?;
        Ok(file)
    }

    /// Checks the kind, the gains and the columns.
    ///
    /// # Errors
    /// [`RigError::Invalid`] naming the key at fault.
    pub fn validate(&self, path: &Path) -> Result<(), RigError> {
        let bad = |field: &str, expected: &str| RigError::Invalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            expected: expected.to_string(),
        };
        if !self.rig.kind.is_tribometer() {
            return Err(bad(
                "rig.kind",
                "\"tribometer\" (other kinds are read as their own rig files)",
            ));
        }
        if let Some(n) = self.rig.normal_force_n {
            if !(n.is_finite() && n > 0.0 && n < 1e12) {
                return Err(bad(
                    "rig.normal_force_n",
                    "a positive finite number (below 1e12)",
                ));
            }
        }
        let c = &self.channels;
        let mut roles = vec![("displacement", &c.displacement), ("friction", &c.friction)];
        if let Some(n) = &c.normal {
            roles.push(("normal", n));
        }
        for (role, ch) in &roles {
            if !(ch.volts_per_unit.is_finite() && ch.volts_per_unit != 0.0) {
                return Err(bad(
                    &format!("channels.{role}.volts_per_unit"),
                    "a finite, non-zero gain (volts per metre, or per newton; negative to flip a sign)",
                ));
            }
            if !ch.offset_volts.is_finite() {
                return Err(bad(
                    &format!("channels.{role}.offset_volts"),
                    "a finite offset in volts",
                ));
            }
        }
        for (i, (role, ch)) in roles.iter().enumerate() {
            if roles[..i]
                .iter()
                .any(|(_, other)| other.column == ch.column)
            {
                return Err(bad(
                    &format!("channels.{role}.column"),
                    "a column no other channel reads",
                ));
            }
        }
        if c.normal.is_some() && self.rig.normal_force_n.is_some() {
            return Err(bad(
                "rig.normal_force_n",
                "either a constant normal force or a `[channels.normal]`, not both",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIG: &str = include_str!("../../fixtures/tribometer/tribometer.toml");

    fn parse(text: &str) -> Result<TribometerRigFile, RigError> {
        TribometerRigFile::parse(Path::new("rig.toml"), text)
    }

    #[test]
    fn the_shipped_tribometer_rig_reads() {
        let rig = parse(RIG).unwrap();
        assert_eq!(rig.channels.friction.volts_per_unit, -1e6);
        assert_eq!(rig.channels.normal.unwrap().column, "Normal [uN]");
        assert_eq!(
            RigFileKind::declared(Path::new("r"), RIG).unwrap(),
            RigFileKind::Tribometer
        );
    }

    #[test]
    fn bad_keys_and_values_are_refused_by_name() {
        let e = parse(&RIG.replace("kind = \"tribometer\"", "kind = \"driven\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("rig.kind"), "{e}");
        let e = parse(&RIG.replace("volts_per_unit = -1.0e6", "volts_per_unit = 0.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("channels.friction.volts_per_unit"), "{e}");
        let e = parse(&RIG.replace("\"Normal [uN]\"", "\"Position [mm]\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("channels.normal.column"), "{e}");
        let e = parse(&RIG.replace("[rig]\n", "[rig]\nblock_mass_kg = 1.0\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("block_mass_kg"), "{e}");
        let both = RIG.replace(
            "kind = \"tribometer\"",
            "kind = \"tribometer\"\nnormal_force_n = 4.0",
        );
        assert!(parse(&both)
            .unwrap_err()
            .to_string()
            .contains("normal_force_n"));
    }
}
