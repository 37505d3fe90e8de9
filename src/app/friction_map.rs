//! `frictionlab friction-map TABLE --out model.json`: a friction map from a
//! table of steady points (constant-speed tests: one friction value per
//! speed), the branch forms fitted as for recordings.

use std::path::Path;

use crate::error::{Error, Result};
use crate::identify::map::SteadyPoint;
use crate::identify::{self, FrictionModel, IdentifyOptions, Quantity};
use crate::table::{f64_column, TableError};

/// The columns a table of steady points has: `speed_m_per_s` and
/// `friction_n` (signed as the speed), optionally `stderr_n` (the friction's
/// standard error) and `normal_n` (the normal force, for the coefficient).
pub const COLUMNS: [&str; 4] = ["speed_m_per_s", "friction_n", "stderr_n", "normal_n"];

/// Reads a table of steady points in the model's `quantity` (the
/// coefficient needs `normal_n`).
///
/// # Errors
/// [`Error::Table`] naming the file, column and row of a missing column or
/// a bad value (a speed of 0, an error ≤ 0, a normal force ≤ 0).
pub fn read_points(path: &Path, quantity: Quantity) -> Result<Vec<SteadyPoint>> {
    let df = crate::table::read(path)?;
    let has = |name: &str| df.column(name).is_some();
    let speed = f64_column(&df, COLUMNS[0], path)?;
    let friction = f64_column(&df, COLUMNS[1], path)?;
    let stderr = if has(COLUMNS[2]) {
        Some(f64_column(&df, COLUMNS[2], path)?)
    } else {
        None
    };
    let normal = match (quantity, has(COLUMNS[3])) {
        (Quantity::Coefficient, _) | (_, true) => Some(f64_column(&df, COLUMNS[3], path)?),
        _ => None,
    };
    let bad = |column: &str, row: usize, message: String| {
        Error::from(TableError::Value {
            path: path.to_path_buf(),
            column: column.to_string(),
            row: row + 1,
            message,
        })
    };
    let mut points = Vec::with_capacity(speed.len());
    for (row, (&v, &f)) in speed.iter().zip(&friction).enumerate() {
        if v == 0.0 {
            return Err(bad(
                COLUMNS[0],
                row,
                "0: a steady point slides (a speed ≠ 0, signed)".into(),
            ));
        }
        let se = stderr.as_ref().map(|s| s[row]);
        if let Some(e) = se.filter(|e| *e <= 0.0) {
            return Err(bad(
                COLUMNS[2],
                row,
                format!("{e}: expected a standard error > 0"),
            ));
        }
        let n = normal.as_ref().map(|n| n[row]);
        if let Some(n) = n.filter(|n| *n <= 0.0) {
            return Err(bad(
                COLUMNS[3],
                row,
                format!("{n}: expected a normal force > 0"),
            ));
        }
        let (value, se) = match (quantity, n) {
            (Quantity::Coefficient, Some(n)) => (f / n, se.map(|e| e / n)),
            _ => (f, se),
        };
        points.push(SteadyPoint {
            input: format!("{}:{}", path.display(), row + 2),
            speed_m_per_s: v,
            friction: value,
            stderr: se,
        });
    }
    Ok(points)
}

/// `friction-map`: the map fitted to the table at `path`, written to `out`
/// (nothing is written when the fit fails).
///
/// # Errors
/// [`Error`] naming the table's file, column and row, or why no map could
/// be fitted (too few speeds, a form that cannot be fitted).
pub fn friction_map(path: &Path, options: &IdentifyOptions, out: &Path) -> Result<FrictionModel> {
    let points = read_points(path, options.quantity)?;
    let mut model =
        identify::fit_steady_points(&points, options).map_err(|e| Error::from(e).at(path))?;
    model.provenance.input = vec![path.display().to_string()];
    model.provenance.sha256 =
        vec![crate::util::sha256::file_sha256(path).map_err(|e| Error::io(path, "read", e))?];
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create", e))?;
    }
    // The map's figure beside the model (NAME.map.svg, NAME.map.png),
    // written before the model so that a model file always has its figure.
    if let Some(fig) =
        crate::report::figures::friction_map(&model).map_err(crate::report::ReportError::from)?
    {
        let r = crate::report::Rendered::of(&fig, (900, 500))?;
        crate::table::write_bytes(&out.with_extension("map.svg"), r.svg.as_bytes())?;
        crate::table::write_bytes(&out.with_extension("map.png"), &r.png)?;
    }
    super::identify::write_model(out, &model)?;
    Ok(model)
}
