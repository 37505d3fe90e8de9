//! Sharded sweeps: `--shard I/N` computes a contiguous block of a sweep's
//! grid and writes, beside its table, `TABLE.part.json` with the sweep's
//! full definition and its SHA-256; `sweep merge` joins the parts into the
//! table one process would have written; `sweep slurm` writes the batch
//! scripts that run the parts as a Slurm job array and the merge as a
//! dependent job.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{write_bytes, SimulateSpec};
use crate::error::{read_text, Error, Result};
use crate::util::sha256::hex_digest;

pub use crate::error::PART_SCHEMA;

pub use crate::error::SweepError;

/// Shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with 1 ≤ I ≤ N.
    ///
    /// # Errors
    /// [`SweepError::Shard`].
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::Shard {
            text: text.to_string(),
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The half-open block of `total` grid points this shard computes:
    /// contiguous, in grid order, sizes differing by at most one.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        let lo = (self.index - 1) * total / self.count;
        let hi = self.index * total / self.count;
        lo..hi
    }
}

/// The model part of a sweep's definition, as JSON with sorted keys.
pub fn spec_definition(spec: &SimulateSpec) -> serde_json::Value {
    serde_json::json!({
        "params": spec.params,
        "law": spec.law.map(|l| l.as_str()),
        "conventions": spec.conventions.map(|c| c.as_str()),
        "contact": spec.contact.map(|c| c.as_str()),
        "rig_kind": spec.rig_kind.map(|r| r.as_str()),
        "x0": spec.x0,
        "rtol": spec.rtol,
        "atol": spec.atol,
    })
}

/// The SHA-256 of a definition's canonical JSON (serde_json sorts keys).
pub fn definition_hash(definition: &serde_json::Value) -> String {
    hex_digest(definition.to_string().as_bytes())
}

/// The sidecar of one part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartFile {
    pub schema: String,
    pub definition: serde_json::Value,
    pub definition_sha256: String,
    pub shard: Shard,
    /// The grid points `[lo, hi)` the part holds.
    pub grid_range: [usize; 2],
    pub grid_points: usize,
    pub rows: usize,
}

impl PartFile {
    /// The sidecar of shard `shard` holding the grid points `range` of
    /// `grid_points`, in `rows` table rows, of the sweep `definition`.
    pub fn new(
        definition: serde_json::Value,
        shard: Shard,
        range: std::ops::Range<usize>,
        grid_points: usize,
        rows: usize,
    ) -> PartFile {
        PartFile {
            schema: PART_SCHEMA.into(),
            definition_sha256: definition_hash(&definition),
            definition,
            shard,
            grid_range: [range.start, range.end],
            grid_points,
            rows,
        }
    }
}

/// `TABLE.part.json` beside `TABLE`.
pub fn part_path(table: &Path) -> PathBuf {
    let mut name = table
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".part.json");
    table.with_file_name(name)
}

/// Writes a part's sidecar (after its table).
///
/// # Errors
/// [`Error`] for I/O.
pub fn write_part(table: &Path, part: &PartFile) -> Result<()> {
    let json = serde_json::to_string_pretty(part).expect("a part serialises");
    write_bytes(&part_path(table), json.as_bytes())
}

/// What `sweep merge` did.
#[derive(Debug, Clone, Serialize)]
pub struct MergeReport {
    pub parts: usize,
    pub rows: usize,
    pub definition_sha256: String,
    pub output: PathBuf,
}

/// `sweep merge PARTS… --out FILE`: checks that the parts are the shards
/// 1…N of one sweep, each once, and joins their tables in shard order.
/// CSV parts are joined line by line (the merged file is byte for byte
/// what one process writes); Parquet parts read and stacked.
///
/// # Errors
/// [`Error`] naming the part at fault: another sweep, a missing or
/// duplicate shard, a different table layout; nothing is written then.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<MergeReport> {
    if parts.is_empty() {
        return Err(SweepError::NoParts.into());
    }
    let mut loaded = Vec::new();
    for p in parts {
        loaded.push((p.clone(), load_part(p)?));
    }
    let first = &loaded[0].1;
    let by_index = by_shard(&loaded)?;
    let format = crate::table::Format::of(out)?;
    for (p, _) in &loaded {
        if crate::table::Format::of(p)? != format {
            return Err(SweepError::Format { part: p.clone() }.into());
        }
    }
    let rows = match format {
        crate::table::Format::Csv => merge_csv(&by_index, out)?,
        crate::table::Format::Parquet => merge_parquet(&by_index, out)?,
    };
    Ok(MergeReport {
        parts: loaded.len(),
        rows,
        definition_sha256: first.definition_sha256.clone(),
        output: out.to_path_buf(),
    })
}

/// The sidecar of the part table `p`, read and checked: its schema, and
/// its definition not edited since it was written.
fn load_part(p: &Path) -> Result<PartFile> {
    let side = part_path(p);
    let text = read_text(&side)?;
    let part: PartFile = serde_json::from_str(&text).map_err(|e| Error::Syntax {
        path: side.clone(),
        message: e.to_string(),
    })?;
    if part.schema != PART_SCHEMA {
        return Err(SweepError::Schema {
            sidecar: side,
            found: part.schema,
        }
        .into());
    }
    if definition_hash(&part.definition) != part.definition_sha256 {
        return Err(SweepError::Edited { sidecar: side }.into());
    }
    Ok(part)
}

/// The parts by shard index, checked to be shards of the first part's
/// sweep and shard count, each shard once and none missing.
fn by_shard(loaded: &[(PathBuf, PartFile)]) -> Result<BTreeMap<usize, &(PathBuf, PartFile)>> {
    let (first_path, first) = &loaded[0];
    let count = first.shard.count;
    let mut by_index: BTreeMap<usize, &(PathBuf, PartFile)> = BTreeMap::new();
    for entry in loaded {
        let (p, part) = entry;
        if part.definition_sha256 != first.definition_sha256 {
            let short = |h: &str| h.chars().take(12).collect::<String>();
            return Err(SweepError::OtherSweep {
                part: p.clone(),
                first: first_path.clone(),
                found: short(&part.definition_sha256),
                expected: short(&first.definition_sha256),
            }
            .into());
        }
        if part.shard.count != count {
            return Err(SweepError::ShardCount {
                part: p.clone(),
                index: part.shard.index,
                count: part.shard.count,
                expected: count,
            }
            .into());
        }
        if let Some((other, _)) = by_index.insert(part.shard.index, entry) {
            return Err(SweepError::Duplicate {
                part: p.clone(),
                other: other.clone(),
                index: part.shard.index,
                count,
            }
            .into());
        }
    }
    let missing: Vec<String> = (1..=count)
        .filter(|i| !by_index.contains_key(i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(SweepError::Missing { missing }.into());
    }
    Ok(by_index)
}

/// Joins CSV parts in shard order into `out` (one header, which every
/// part must share); returns the rows written.
fn merge_csv(by_index: &BTreeMap<usize, &(PathBuf, PartFile)>, out: &Path) -> Result<usize> {
    let mut rows = 0;
    let mut merged = String::new();
    let mut header: Option<String> = None;
    for (p, part) in by_index.values() {
        let text = read_text(p)?;
        let mut lines = text.split_inclusive('\n');
        let h = lines.next().unwrap_or_default().to_string();
        match &header {
            None => {
                merged.push_str(&h);
                header = Some(h);
            }
            Some(first) if *first != h => {
                return Err(SweepError::Columns { part: p.clone() }.into());
            }
            Some(_) => {}
        }
        let body: Vec<&str> = lines.collect();
        if body.len() != part.rows {
            return Err(SweepError::Rows {
                part: p.clone(),
                found: body.len(),
                expected: part.rows,
            }
            .into());
        }
        rows += body.len();
        merged.extend(body);
    }
    write_bytes(out, merged.as_bytes())?;
    Ok(rows)
}

/// Stacks Parquet parts in shard order into `out`; returns the rows
/// written.
fn merge_parquet(by_index: &BTreeMap<usize, &(PathBuf, PartFile)>, out: &Path) -> Result<usize> {
    let mut rows = 0;
    let mut frame: Option<crate::table::Table> = None;
    for (p, part) in by_index.values() {
        let df = crate::table::read(p)?;
        if df.rows() != part.rows {
            return Err(SweepError::Rows {
                part: p.clone(),
                found: df.rows(),
                expected: part.rows,
            }
            .into());
        }
        rows += df.rows();
        frame = Some(match frame {
            None => df,
            Some(mut acc) => {
                acc.append(df).map_err(|message| SweepError::Join {
                    part: p.clone(),
                    message,
                })?;
                acc
            }
        });
    }
    frame.expect("at least one part").write(out)?;
    Ok(rows)
}

/// What `sweep slurm` needs.
#[derive(Debug, Clone)]
pub struct SlurmRequest {
    pub shards: usize,
    pub cpus_per_task: usize,
    pub out_dir: PathBuf,
    /// The part and merged tables' format.
    pub format: crate::table::Format,
    pub partition: Option<String>,
    pub time_limit: Option<String>,
    /// The frictionlab binary the jobs run.
    pub binary: PathBuf,
    /// The sweep command and its arguments (bifurcation or map), without
    /// --out and --shard.
    pub command: Vec<String>,
}

/// Single-quotes a word for sh.
fn sh_quote(word: &str) -> String {
    if !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,:+@%".contains(c))
    {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// `sweep slurm`: writes `sweep.sbatch` (a job array over the shards),
/// `merge.sbatch` and `submit.sh` (the array, then the merge with
/// `--dependency=afterok`) into `out_dir`.
///
/// # Errors
/// [`Error`] for bad settings or I/O.
pub fn slurm(req: &SlurmRequest) -> Result<Vec<PathBuf>> {
    if req.shards == 0 {
        return Err(Error::setting("shards", 0, "at least 1 shard"));
    }
    if req.cpus_per_task == 0 {
        return Err(Error::setting("cpus_per_task", 0, "at least 1 CPU"));
    }
    match req.command.first().map(String::as_str) {
        Some("bifurcation") | Some("map") => {}
        _ => {
            return Err(SweepError::Slurm {
                message: "expected the sweep after --: bifurcation … or map …",
            }
            .into())
        }
    }
    if req.command.iter().any(|a| {
        a == "--out"
            || a.starts_with("--out=")
            || a == "--shard"
            || a.starts_with("--shard=")
            || a == "--plot"
    }) {
        return Err(SweepError::Slurm {
            message: "leave --out, --shard and --plot to the scripts",
        }
        .into());
    }
    std::fs::create_dir_all(&req.out_dir).map_err(|e| Error::io(&req.out_dir, "create", e))?;
    let dir = req
        .out_dir
        .canonicalize()
        .map_err(|e| Error::io(&req.out_dir, "resolve", e))?;
    let d = sh_quote(&dir.display().to_string());
    let bin = sh_quote(&req.binary.display().to_string());
    let args: Vec<String> = req.command.iter().map(|a| sh_quote(a)).collect();
    let mut header = String::from("#!/bin/bash\n");
    if let Some(p) = &req.partition {
        header.push_str(&format!("#SBATCH --partition={}\n", sh_quote(p)));
    }
    if let Some(t) = &req.time_limit {
        header.push_str(&format!("#SBATCH --time={}\n", sh_quote(t)));
    }
    let ext = req.format.extension();
    let sweep = format!(
        "{header}#SBATCH --job-name=frictionlab-sweep\n#SBATCH --array=1-{n}\n#SBATCH --cpus-per-task={c}\n#SBATCH --output={d}/slurm-%A_%a.out\n# One shard of the sweep per array task; rayon uses the task's CPUs.\nset -euo pipefail\nexport RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-{c}}}\"\n{bin} {args} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --out {d}/part-\"${{SLURM_ARRAY_TASK_ID}}\".{ext}\n",
        n = req.shards,
        c = req.cpus_per_task,
        args = args.join(" "),
    );
    let parts: Vec<String> = (1..=req.shards)
        .map(|i| format!("{d}/part-{i}.{ext}"))
        .collect();
    let merge = format!(
        "{header}#SBATCH --job-name=frictionlab-merge\n#SBATCH --cpus-per-task=1\n#SBATCH --output={d}/slurm-merge-%j.out\n# Joins the shards into the table one process would have written.\nset -euo pipefail\n{bin} sweep merge {} --out {d}/sweep.{ext}\n",
        parts.join(" ")
    );
    let submit = format!(
        "#!/bin/bash\n# Submits the sweep's job array and the merge, which runs when every shard has succeeded.\nset -euo pipefail\ncd {d}\narray=$(sbatch --parsable sweep.sbatch)\nmerge=$(sbatch --parsable --dependency=afterok:\"${{array%%;*}}\" merge.sbatch)\necho \"array job $array, merge job $merge: {d}/sweep.{ext}\"\n"
    );
    let mut written = Vec::new();
    for (name, text) in [
        ("sweep.sbatch", sweep),
        ("merge.sbatch", merge),
        ("submit.sh", submit),
    ] {
        let path = dir.join(name);
        write_bytes(&path, text.as_bytes())?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755));
        }
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_tile_the_grid_in_order() {
        for total in [1, 7, 1601, 10] {
            for count in 1..=8 {
                let mut next = 0;
                for index in 1..=count {
                    let r = Shard { index, count }.range(total);
                    assert_eq!(r.start, next);
                    assert!(r.len() + 1 >= total / count && r.len() <= total / count + 1);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        assert!(
            Shard::parse("0/4").is_err()
                && Shard::parse("5/4").is_err()
                && Shard::parse("x").is_err()
        );
        assert_eq!(Shard::parse("3/4").unwrap(), Shard { index: 3, count: 4 });
    }

    #[test]
    fn sh_quote_protects_words() {
        assert_eq!(sh_quote("alpha1=2.5"), "alpha1=2.5");
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), "'it'\\''s'");
    }
}
