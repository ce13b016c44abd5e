//! The command line: subcommands and flags (clap). Described in docs/cli.md.

use clap::{Parser, Subcommand};
use pairdrag_campaign::select::OnlyTerm;
use pairdrag_campaign::spec::Shard;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "pairdrag",
    version,
    about = "Pair-drag Brownian simulation of sheared coated colloids"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// More log messages on stderr: -v what the runs do (start, resume, recovery), -vv
    /// checkpoints and packing, -vvv everything. RUST_LOG=module=level refines it.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Errors only: no progress lines or bars and no warnings on stderr (results still go to
    /// stdout).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run one state point into an output folder.
    Run {
        /// Run config (TOML; keys in docs/config.md).
        config: PathBuf,
        /// Output folder (created; must be absent or empty unless --resume).
        #[arg(long)]
        out: PathBuf,
        /// Threads for this run (default 0: one per 4000 particles, up to the cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Continue the run already in OUT (same config) from its checkpoint, after a
        /// SIGTERM / Ctrl-C stop or a crash; a finished run is left as it is.
        #[arg(long)]
        resume: bool,
        /// Run even if the memory estimate (64 MiB + 320 KiB per sphere) exceeds the
        /// machine's memory.
        #[arg(long)]
        ignore_memory_limit: bool,
    },
    /// Run (or resume) a campaign: a grid of state points × replicas.
    Campaign(CampaignArgs),
    /// Table of a campaign's runs: done / running / interrupted / failed / pending.
    Status {
        /// Campaign folder (OUT/<name>).
        dir: PathBuf,
    },
    /// Write an sbatch script that runs the campaign as a job array of shards.
    Slurm(SlurmArgs),
    /// Analyse a run or campaign folder: analysis.json, report.md and figures/ (PNG and SVG).
    Analyze(AnalyzeArgs),
    /// Digest the checkpointed part of every unfinished run (of a campaign folder, or one
    /// stopped run folder) into legs/ and remove its segments, so that run.json,
    /// checkpoint.bin and legs/ carry the run to another machine (docs/outputs.md, "Digests
    /// and legs"). Stop the runs first.
    Park {
        /// Campaign folder (OUT/<name>) or run folder.
        dir: PathBuf,
    },
    /// Write a run's frames as a trajectory for OVITO, VMD or ASE: extended XYZ or a LAMMPS
    /// text dump, with the Lees–Edwards offset as the triclinic tilt (docs/outputs.md,
    /// "Trajectories").
    Export(ExportArgs),
    /// Calibrate the coat spring (docs/model.md §3.3) from an analysed calibration campaign:
    /// REPORT.md and calibration.json with the k_c whose γ̇τ_c reaches 1 at the target Pe.
    Calibrate {
        /// The analysed campaign folders (each holding analysis.json), e.g.
        /// results/calibration results/calibration-floor.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write REPORT.md and calibration.json.
        #[arg(long, default_value = "results/reports/calibration")]
        out: PathBuf,
        /// Pe at which γ̇τ_c should first reach 1 (docs/model.md §3.3).
        #[arg(long, default_value_t = 200.0)]
        target_pe: f64,
        /// A Markdown file appended to REPORT.md as its "Reading" section.
        #[arg(long)]
        notes: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// A run folder (holding run.json) or a campaign folder (holding manifest.json).
    pub dir: PathBuf,
    /// Where to write analysis.json, report.md and figures/ (default: DIR itself).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// |f_lub| threshold in kT/d of Table 1's high-force subset (used below Pe = 300); the
    /// paper's value is 2000. Other high-force selections use quantiles (docs/model.md §8).
    #[arg(long, default_value_t = 2000.0)]
    pub high_force: f64,
    /// Strain window at the end of each run for the per-particle stress history.
    #[arg(long, default_value_t = 2.0)]
    pub history_window: f64,
    /// Threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Put the paper's claims (docs/model.md §9.2) side by side at the top of the report, and
    /// write claims.json.
    #[arg(long)]
    pub claims: bool,
    /// With --claims: a folder holding the analysis.json of another campaign the claims use
    /// (size-convergence, dt-check, hard-sphere-control, shear-modes); repeatable.
    #[arg(long = "with", value_name = "DIR")]
    pub with: Vec<PathBuf>,
    /// With --claims: TOML `claim-id = "reason"` lines, the reasons shown for disagreements,
    /// and `campaign = "reading"` lines, printed under that campaign's side table.
    #[arg(long)]
    pub notes: Option<PathBuf>,
    /// File name of the report in the output folder.
    #[arg(long, default_value = "report.md")]
    pub report_name: String,
    /// Also write each analysed run's digest (digest.json.gz) into its run folder: with
    /// run.json, summary.json and DONE it is a reduced run folder that analyses like the full
    /// one without the Parquet files (docs/outputs.md, "Digests and legs").
    #[arg(long)]
    pub digests: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ExportFormat {
    /// Extended XYZ (`Lattice` carries the tilt).
    Xyz,
    /// LAMMPS text dump (`ITEM: BOX BOUNDS xy xz yz`).
    Lammps,
}

#[derive(clap::Args)]
pub struct ExportArgs {
    /// Run folder (holding run.json and frames.parquet).
    pub dir: PathBuf,
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// Every K-th frame (frames 0, K, 2K, …).
    #[arg(long, default_value_t = 1, value_name = "K")]
    pub every: usize,
    /// Output file (default: DIR/trajectory.xyz or DIR/trajectory.lammpstrj).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(clap::Args)]
pub struct CampaignArgs {
    /// Campaign file (TOML: name, replicas, seed, [grid], [base]).
    pub file: PathBuf,
    /// Results root; the campaign goes to OUT/<name>/.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Runs at once (default: cores / threads-per-run).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Threads inside each run.
    #[arg(long, default_value_t = 1)]
    pub threads_per_run: usize,
    /// Run even if a run's memory estimate (64 MiB + 320 KiB per sphere) exceeds the
    /// machine's memory.
    #[arg(long)]
    pub ignore_memory_limit: bool,
    /// Only runs with index mod N == K (Slurm array tasks); with --only, the selected
    /// run at position p (in campaign order) when p mod N == K.
    #[arg(long, default_value = "0/1")]
    pub shard: Shard,
    /// Only runs whose id has KEY=VALUE (e.g. pe=1000, rep=2); repeat it: the same key
    /// means or, different keys and.
    #[arg(long, value_name = "KEY=VALUE")]
    pub only: Vec<OnlyTerm>,
    /// Print the expanded runs and the estimated cost; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Wall seconds between checkpoints of a run.
    #[arg(long, default_value_t = 300.0)]
    pub checkpoint_every: f64,
}

#[derive(clap::Args)]
pub struct SlurmArgs {
    pub file: PathBuf,
    /// Array tasks (shards).
    #[arg(long)]
    pub tasks: usize,
    /// Script path (default: stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Results root used by the tasks.
    #[arg(long, default_value = "results")]
    pub results: PathBuf,
    /// Runs at once inside each array element.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    #[arg(long, default_value_t = 1)]
    pub threads_per_run: usize,
    /// Only runs whose id has KEY=VALUE, as for `campaign` (the tasks split the selection).
    #[arg(long, value_name = "KEY=VALUE")]
    pub only: Vec<OnlyTerm>,
}
