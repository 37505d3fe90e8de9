//! `frictionlab init DIR --kind two-dof|block-only|driven`: a commented
//! `rig.toml` and `run.toml` to start from, which `params --rig` and `run`
//! accept as they are (the recording they name is the user's to put
//! there).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::write_bytes;
use crate::error::{Error, Result};

use crate::model::rig::RigFileKind;

fn run_toml(kind: RigFileKind) -> String {
    let (tare, speed) = match kind.belt() {
        None => ("", ""),
        Some(_) => (
            "# The recordings start with this many seconds at rest: the sensors'\n# offsets (leave out to use the rig file's offset_volts).\ntare_s = 1.0\n",
            "belt_speed_m_per_s = 0.0333   # this recording's belt speed (signed)\n",
        ),
    };
    format!(
        "# What `frictionlab run --manifest run.toml` does: identify one friction\n\
         # model from these recordings of this rig, then compare it with each.\n\
         # Paths are relative to this file.\n\
         rig = \"rig.toml\"\n\
         # The model is written to MODELS_DIR/NAME.json.\n\
         model = \"model\"\n\
         {tare}\n\
         # One [[recording]] table per recording (.lvm, .tdms, .csv, .parquet).\n\
         [[recording]]\n\
         file = \"recording.lvm\"\n\
         {speed}"
    )
}

/// What `init` wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InitReport {
    pub kind: RigFileKind,
    pub files: Vec<PathBuf>,
}

/// The rig file template of `kind`.
pub fn rig_template(kind: RigFileKind) -> &'static str {
    kind.template()
}

/// Writes `DIR/rig.toml` and `DIR/run.toml` (creating DIR); an existing
/// file of either name is refused, not overwritten.
///
/// # Errors
/// [`Error::Setting`] for an existing file, [`Error::Io`] otherwise.
pub fn init(dir: &Path, kind: RigFileKind) -> Result<InitReport> {
    let files = [dir.join("rig.toml"), dir.join("run.toml")];
    for f in &files {
        if f.exists() {
            return Err(Error::setting(
                "dir",
                f.display(),
                "a folder without rig.toml and run.toml (init does not overwrite them)",
            ));
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create", e))?;
    write_bytes(&files[0], rig_template(kind).as_bytes())?;
    write_bytes(&files[1], run_toml(kind).as_bytes())?;
    Ok(InitReport {
        kind,
        files: files.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_template_is_a_valid_rig_file() {
        let dir = std::env::temp_dir().join(format!("frictionlab-init-{}", std::process::id()));
        for kind in RigFileKind::ALL {
            let _ = std::fs::remove_dir_all(&dir);
            init(&dir, kind).unwrap();
            let rig = dir.join("rig.toml");
            assert_eq!(RigFileKind::of_file(&rig).unwrap(), kind);
            if kind.is_driven() {
                crate::driven::DrivenRigFile::read(&rig).unwrap();
            } else if kind.is_tribometer() {
                crate::model::tribometer_rig::TribometerRigFile::read(&rig).unwrap();
            } else {
                crate::model::rig::RigFile::read(&rig).unwrap();
            }
            crate::app::compare::Manifest::read(&dir.join("run.toml")).unwrap();
            // A second init refuses to overwrite.
            let e = init(&dir, kind).unwrap_err().to_string();
            assert!(e.contains("does not overwrite"), "{e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
