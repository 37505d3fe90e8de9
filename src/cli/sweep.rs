//! `sweep merge` and `sweep slurm`.

use std::path::PathBuf;

use clap::Subcommand;
use frictionlab::app::sweep::{self, SlurmRequest};
use frictionlab::table::Format;
use frictionlab::{Error, Result};

use super::{emit, out};

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Join the parts written with --shard into the table one process
    /// would have written; refuses parts of different sweeps and missing
    /// or duplicate shards.
    Merge {
        /// The part tables the shards wrote.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The merged table (.csv or .parquet).
        #[arg(long)]
        out: PathBuf,
        /// Print the report as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Write sweep.sbatch (a job array over the shards), merge.sbatch and
    /// submit.sh for a sweep given after `--` (bifurcation … or map …,
    /// without --out and --shard).
    Slurm {
        /// Number of array tasks (shards of the grid).
        #[arg(long)]
        shards: usize,
        /// CPUs per array task (also rayon's threads).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// Where the job script, the parts and the merged table go.
        #[arg(long)]
        out_dir: PathBuf,
        /// The part and merged tables' format.
        #[arg(long, value_enum, default_value = "csv")]
        format: Format,
        /// The Slurm partition to submit to (default: the cluster's).
        #[arg(long)]
        partition: Option<String>,
        /// Slurm time limit per task, e.g. 01:00:00.
        #[arg(long)]
        time: Option<String>,
        /// The sweep: `-- bifurcation --sweep alpha1 …`.
        #[arg(last = true, required = true)]
        command: Vec<String>,
    },
}

pub fn sweep(command: SweepCommand) -> Result<()> {
    match command {
        SweepCommand::Merge { parts, out, json } => emit(&sweep::merge(&parts, &out)?, json),
        SweepCommand::Slurm {
            shards,
            cpus_per_task,
            out_dir,
            format,
            partition,
            time,
            command,
        } => {
            let files = sweep::slurm(&SlurmRequest {
                shards,
                cpus_per_task,
                out_dir,
                format,
                partition,
                time_limit: time,
                binary: std::env::current_exe()
                    .map_err(|e| Error::io("the frictionlab binary", "locate", e))?,
                command,
            })?;
            for f in &files {
                out(format!("wrote {}", f.display()))?;
            }
            Ok(())
        }
    }
}
