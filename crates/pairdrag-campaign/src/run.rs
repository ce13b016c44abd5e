//! One state point end to end: config → simulation → run folder.
//!
//! Order of work, chosen so that bad input leaves nothing behind: parse and validate the
//! config, build the initial configuration, and only then create the output folder. A run
//! that fails later (overlap, non-finite value, I/O error) still closes its Parquet files so
//! that everything written so far is readable, writes summary.json with `status = "failed"`
//! and the message, and writes no DONE.
//!
//! Resume (docs/outputs.md `checkpoint.bin`): the Parquet tables are written in segments
//! (`pairdrag_io::SegmentedWriters`); a checkpoint closes the current segment and then
//! records the simulation snapshot, the summary series and the number of complete segments.
//! On resume, segments after the checkpoint are deleted and the run continues from the
//! snapshot; the final merge re-cuts rows into fixed row groups, so the files come out
//! bit-identical to an uninterrupted run. Order at the end: merge, summary.json, DONE, then
//! remove the checkpoint and segments (a kill at any point leaves a resumable folder).
//! A stop request (`RunOptions::stop`, set by the binary on SIGTERM or SIGINT) makes the run
//! checkpoint at its next sample and return, leaving the folder as a kill right after that
//! checkpoint would, so a Slurm time limit or a Ctrl-C loses no simulated strain.

use pairdrag_core::config::{PeConvention, Recorded, RunConfig};
use pairdrag_core::summary::{Estimate, SummaryAccumulator};
use pairdrag_core::{Observer, ObserverError, Sample, Simulation};
use pairdrag_io::{
    is_done, read_checkpoint, remove_segments, segments_complete_from, standard_metadata,
    write_checkpoint, write_done, write_json_atomic, Checkpoint, SegmentedWriters, WriterOptions,
    CHECKPOINT_FILE,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a run did not finish. `BadInput` maps to exit code 2, the rest to 1.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    BadInput(String),
    #[error("run {dir} failed: {message}")]
    Failed { dir: PathBuf, message: String },
}

impl RunError {
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::BadInput(_) => 2,
            RunError::Failed { .. } => 1,
        }
    }
}

/// Reads and validates a run config. Relative `system.init` paths are resolved against the
/// config file's folder.
pub fn load_config(path: &Path) -> Result<RunConfig, RunError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| RunError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
    let mut cfg = RunConfig::from_toml(&text)
        .map_err(|e| RunError::BadInput(format!("{}: {}", path.display(), e.message.trim())))?;
    if let Some(init) = &cfg.system.init {
        cfg.system.init = Some(resolve_path(path.parent().unwrap_or(Path::new(".")), init));
    }
    cfg.validate()
        .map_err(|e| RunError::BadInput(format!("{}: {e}", path.display())))?;
    Ok(cfg)
}

/// `file` relative to `dir` (if relative), made canonical when it exists, so the resolved
/// config (run.json, Parquet metadata, the resume check) does not depend on the working
/// directory it was started from.
pub fn resolve_path(dir: &Path, file: &str) -> String {
    let p = Path::new(file);
    let joined = if p.is_relative() {
        dir.join(p)
    } else {
        p.to_path_buf()
    };
    std::fs::canonicalize(&joined)
        .unwrap_or(joined)
        .to_string_lossy()
        .into_owned()
}

pub fn pe_convention_name(c: PeConvention) -> &'static str {
    match c {
        PeConvention::SixPiEtaA3 => "6pi_eta_a3",
        PeConvention::EtaA3 => "eta_a3",
        PeConvention::EtaD3 => "eta_d3",
    }
}

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Threads of this run's rayon pool (0 = [`auto_threads`]).
    pub threads: usize,
    /// Continue a run already in the folder (campaigns, `run --resume`) instead of refusing a
    /// non-empty one.
    pub resume: bool,
    /// Wall seconds between checkpoints (besides the one at every bond row-group boundary).
    pub checkpoint_seconds: f64,
    /// Set (by the binary's SIGTERM/SIGINT handler) to stop at the next sample: the run writes
    /// a checkpoint there and returns [`RunOutcome::Stopped`], resumable with nothing lost.
    pub stop: Option<StopFlag>,
}

/// A request to stop, shared between a signal handler and the runs it should stop.
pub type StopFlag = std::sync::Arc<std::sync::atomic::AtomicBool>;

/// Whether a stop has been requested (false without a flag).
pub(crate) fn stop_requested(stop: &Option<StopFlag>) -> bool {
    stop.as_ref()
        .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: 0,
            resume: false,
            checkpoint_seconds: 300.0,
            stop: None,
        }
    }
}

/// run.json: what was run, by what, when.
#[derive(Serialize)]
struct RunRecord<'a> {
    config: &'a RunConfig,
    seed: u64,
    /// The imposed γ̇τ_a; absent under stress control (the rate is in stress.parquet).
    #[serde(skip_serializing_if = "Option::is_none")]
    shear_rate: Option<f64>,
    pe_convention: &'static str,
    pe_definition: &'static str,
    n: usize,
    phi: f64,
    box_lengths: [f64; 3],
    program: &'static str,
    version: &'static str,
    git_commit: &'static str,
    threads: usize,
    start_unix_seconds: u64,
    units: Units,
}

#[derive(Serialize)]
struct Units {
    length: &'static str,
    force: &'static str,
    time: &'static str,
    stress: &'static str,
}

const UNITS: Units = Units {
    length: "d",
    force: "kT/d",
    time: "6 pi eta a^3 / kT",
    stress: "kT/d^3",
};

/// summary.json (docs/outputs.md field names, plus errors and cost figures).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub status: String,
    pub error: Option<String>,
    pub viscosity: f64,
    pub viscosity_err: f64,
    pub relative_viscosity: f64,
    pub relative_viscosity_err: f64,
    /// σxy/Pe with the stress in kT/a³ (8 times smaller), docs/model.md §1.3.
    pub viscosity_kt_per_a3: f64,
    pub n1_over_pe: f64,
    pub n1_over_pe_err: f64,
    pub n2_over_pe: f64,
    pub n2_over_pe_err: f64,
    pub brownian_viscosity: f64,
    pub contact_fraction: f64,
    pub contact_fraction_err: f64,
    pub contact_coordination: f64,
    pub contact_coordination_err: f64,
    pub bonds_per_particle: f64,
    /// Background-drag power over shear power σxy·γ̇ (should be ≪ 1, docs/model.md §4).
    pub background_drag_power_fraction: f64,
    pub production_samples: usize,
    pub warmup_strain: f64,
    pub strain: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub solves: u64,
    pub cg_iterations_per_solve: f64,
    pub steps_per_strain: f64,
    pub wall_seconds: f64,
    pub wall_seconds_per_strain: f64,
    /// Wall seconds by part of the step loop (`pairdrag_core::StageTimes`), over every
    /// process that ran the run from strain `time_split_from_strain` (the time an interrupted
    /// process spent after its last checkpoint is not in it, as in `wall_seconds`).
    pub time_split: pairdrag_core::StageTimes,
    /// Which docs/model.md §6.4 limit set the accepted steps' Δt (counts, same span as
    /// `time_split`).
    pub dt_limits: pairdrag_core::DtLimitCounts,
    /// Where `time_split` and `dt_limits` start: 0, or the strain of a checkpoint written
    /// before they were kept in it (`PDCKPT04` or older) that the run resumed from.
    pub time_split_from_strain: f64,
    /// Peak resident memory of the process in MB (Linux `VmHWM`; shared by the runs of one
    /// campaign process), when known.
    pub peak_rss_mb: Option<f64>,
    pub threads: usize,
    /// The CG preconditioner the run used, "factor" or "block_jacobi": what
    /// `run.preconditioner` resolved to (run.json keeps "auto" implicit).
    pub preconditioner: &'static str,
    /// Mean shear rate γ̇τ_a of the production window (the imposed Pe under rate control,
    /// the realised mean rate under stress control; viscosities are then ⟨σ⟩/⟨γ̇⟩).
    pub pe: f64,
    pub pe_err: f64,
    /// Stress control: the target σxy in kT/d³.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_stress: Option<f64>,
    pub n: usize,
    pub phi: f64,
}

/// The process's peak resident set size in MB, from /proc/self/status (Linux).
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn est(e: Estimate) -> (f64, f64) {
    (e.mean, e.err)
}

/// Forwards every sample to the writers, the summary and the progress observer, and counts
/// bond rows (a checkpoint is due whenever they cross a row-group boundary).
struct Tee<'a> {
    writers: &'a mut SegmentedWriters,
    summary: &'a mut SummaryAccumulator,
    progress: &'a mut (dyn Observer + Send),
    bond_rows: u64,
}

impl Observer for Tee<'_> {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        self.writers.sample(s)?;
        self.summary.sample(s)?;
        self.bond_rows += s.bonds.len() as u64;
        self.progress.sample(s)
    }
}

/// How a call to [`run_point`] ended when it did not fail.
#[derive(Clone, Debug)]
pub enum RunOutcome {
    /// The run ran (from the start or from its checkpoint) to completion.
    Finished(Box<RunSummary>),
    /// The folder already held a finished run (`DONE`); nothing was done.
    AlreadyDone,
    /// Stopped on request ([`RunOptions::stop`]) at a sample, just after a checkpoint there:
    /// the folder is an interrupted run that resumes from `strain` with nothing lost.
    Stopped { strain: f64 },
}

fn bad(msg: String) -> RunError {
    RunError::BadInput(msg)
}

/// What an existing run folder holds, for resuming.
enum Existing {
    Nothing,
    Done,
    Failed(String),
    /// Started; maybe with a checkpoint.
    Incomplete(Option<Box<Checkpoint>>),
}

fn inspect(out: &Path, config_json: &str, resume: bool) -> Result<Existing, RunError> {
    if !out.exists() {
        return Ok(Existing::Nothing);
    }
    let entries: Vec<String> = std::fs::read_dir(out)
        .map_err(|e| bad(format!("{}: cannot read output folder: {e}", out.display())))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    if entries.is_empty() {
        return Ok(Existing::Nothing);
    }
    if !resume {
        return Err(bad(format!(
            "{}: output folder is not empty; choose a new folder, or pass --resume to continue \
             the run in it (nothing was written)",
            out.display()
        )));
    }
    let run_json = out.join("run.json");
    if !run_json.exists() {
        // killed before run.json was complete: only temporary files can be there
        if entries.iter().all(|e| e.ends_with(".tmp")) {
            return Ok(Existing::Nothing);
        }
        return Err(bad(format!(
            "{}: folder holds files but no run.json; it is not a pairdrag run folder",
            out.display()
        )));
    }
    let record: serde_json::Value =
        pairdrag_io::read_json(&run_json).map_err(|e| bad(e.to_string()))?;
    let ours: serde_json::Value = serde_json::from_str(config_json).expect("config JSON parses");
    // compare resolved configs, so that a folder written before a key existed (with that
    // key's default) still counts as the same run; its checkpoint, whose JSON differs, is
    // not used (its segments have the older columns): such a run restarts
    let same = record.get("config").and_then(resolved_config) == resolved_config(&ours);
    if !same {
        return Err(bad(format!(
            "{}: holds a run of a different configuration; it is left untouched",
            out.display()
        )));
    }
    if is_done(out) {
        return Ok(Existing::Done);
    }
    if let Ok(summary) = pairdrag_io::read_json::<serde_json::Value>(&out.join("summary.json")) {
        if summary["status"] == "failed" {
            let msg = summary["error"].as_str().unwrap_or("failed").to_string();
            return Ok(Existing::Failed(msg));
        }
    }
    let ckpt = read_checkpoint(out).map_err(|e| bad(e.to_string()))?;
    // segments before `digested` were parked into legs (`pairdrag park`) and are not needed
    let digested = pairdrag_io::legs::digested_segments(out).map_err(|e| bad(e.to_string()))?;
    let usable = |c: &pairdrag_io::Checkpoint| -> Result<(), String> {
        if c.config_json != config_json {
            return Err("its config differs from this one's".into());
        }
        if c.segments < digested {
            return Err(format!(
                "it is older than the legs (segment {} < {digested})",
                c.segments
            ));
        }
        match segments_complete_from(out, digested, c.segments) {
            Ok(true) => Ok(()),
            Ok(false) => Err(format!(
                "segments {digested}..{} are not all there",
                c.segments
            )),
            Err(e) => Err(e.to_string()),
        }
    };
    let ckpt = match ckpt {
        Some(c) => match usable(&c) {
            Ok(()) => Some(Box::new(c)),
            // the legs hold rows no restart would bring back: never drop them silently
            Err(why) if digested > 0 => {
                return Err(bad(format!(
                    "{}: has legs (segments 0..{digested} parked) but its checkpoint cannot \
                     be resumed: {why}; remove legs/ and checkpoint.bin to start it over",
                    out.display()
                )))
            }
            Err(_) => None,
        },
        None if digested > 0 => {
            return Err(bad(format!(
                "{}: has legs (segments 0..{digested} parked) but no checkpoint.bin; remove \
                 legs/ to start it over",
                out.display()
            )))
        }
        None => None,
    };
    if ckpt.is_some() {
        // segments a leg holds, left by an interrupted park: never merge them twice
        pairdrag_io::remove_segments_below(out, digested).map_err(|e| bad(e.to_string()))?;
    }
    Ok(Existing::Incomplete(ckpt))
}

/// A recorded config with every default filled in and resolved (`None` if it does not parse).
fn resolved_config(v: &serde_json::Value) -> Option<serde_json::Value> {
    let cfg = serde_json::from_value::<Recorded>(v.clone()).ok()?.0;
    serde_json::to_value(cfg.resolved()).ok()
}

/// Threads for a run: `requested`, or with 0 one per 4000 particles up to the core count.
/// On 2 cores a second thread did not pay at N ≤ 2000 (scripts/bench-run.sh, two runs:
/// N = 500: 27.0 / 25.6 s per strain unit on 1 thread, 39.6 / 31.4 on 2; N = 2000: 200 / 211
/// on 1, 178 / 225 on 2): the CG, which dominates, stays serial below 4096 particles.
pub fn auto_threads(requested: usize, cfg: &RunConfig) -> usize {
    if requested > 0 {
        return requested;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (cfg.system.n / 4000).clamp(1, cores)
}

/// Removes what a kill between DONE (or a failure record) and the final clean-up left: the
/// checkpoint, the segments and temporary files.
fn remove_leftovers(out: &Path) {
    let _ = std::fs::remove_file(out.join(CHECKPOINT_FILE));
    let _ = remove_segments(out);
    if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// An exclusive flock on the run folder, held while a process runs it.
fn lock_folder(out: &Path) -> Result<std::fs::File, String> {
    let folder = std::fs::File::open(out)
        .map_err(|e| format!("{}: cannot open output folder: {e}", out.display()))?;
    match folder.try_lock() {
        Ok(()) => Ok(folder),
        Err(std::fs::TryLockError::WouldBlock) => Err(format!(
            "{}: another process is running this run folder (nothing was written)",
            out.display()
        )),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(format!("{}: cannot lock output folder: {e}", out.display()))
        }
    }
}

/// Runs one state point into `out`.
///
/// Without `opts.resume` the folder must be absent or empty. With it (the campaign runner,
/// `pairdrag run --resume`), a folder holding the same config is continued: `DONE` means
/// nothing to do; a failed run is reported again, not rerun; an incomplete one continues from
/// `checkpoint.bin` (or starts over if it has none) and ends bit-identical to an uninterrupted
/// run. A folder another process is running (flock on the folder) is refused. A checkpoint is
/// written whenever the bond rows cross a row-group boundary and every
/// `opts.checkpoint_seconds` of wall time. `progress` sees every sample (`&mut ()` for none).
/// When `opts.stop` is set the run checkpoints at its next sample and returns
/// [`RunOutcome::Stopped`] without merging its segments.
pub fn run_point(
    cfg: &RunConfig,
    out: &Path,
    opts: &RunOptions,
    progress: &mut (dyn Observer + Send),
) -> Result<RunOutcome, RunError> {
    cfg.validate().map_err(|e| bad(e.to_string()))?;
    // run.json and the Parquet metadata record the config with every default written out
    let resolved = cfg.resolved();
    let cfg = &resolved;
    let config_json = serde_json::to_string(cfg).expect("config serialises");
    let existing = inspect(out, &config_json, opts.resume)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(auto_threads(opts.threads, cfg))
        .build()
        .map_err(|e| bad(format!("--threads {}: {e}", opts.threads)))?;
    let threads = pool.current_num_threads();
    let start = Instant::now();
    let (mut sim, ckpt) = match existing {
        Existing::Done => {
            remove_leftovers(out);
            return Ok(RunOutcome::AlreadyDone);
        }
        Existing::Failed(message) => {
            remove_leftovers(out);
            return Err(RunError::Failed {
                dir: out.to_path_buf(),
                message,
            });
        }
        Existing::Incomplete(Some(c)) => {
            let sim = pool
                .install(|| Simulation::restore(cfg, c.snapshot.clone()))
                .map_err(|e| bad(e.to_string()))?;
            (sim, Some(c))
        }
        Existing::Nothing | Existing::Incomplete(None) => {
            let sim = pool
                .install(|| Simulation::new(cfg))
                .map_err(|e| bad(e.to_string()))?;
            (sim, None)
        }
    };
    let created = !out.exists();
    std::fs::create_dir_all(out).map_err(|e| {
        bad(format!(
            "{}: cannot create output folder: {e}",
            out.display()
        ))
    })?;
    let cleanup = |msg: String| {
        if created {
            let _ = std::fs::remove_dir_all(out);
        }
        bad(msg)
    };
    // One process per run folder: a second `run --resume` (a Slurm requeue while the first
    // is still checkpointing) would delete the segments the first is writing. flock on the
    // folder itself, so no lock file changes what the folder holds; released at exit.
    let _folder_lock = lock_folder(out).map_err(cleanup)?;
    if ckpt.is_none() {
        let record = RunRecord {
            config: cfg,
            seed: cfg.system.seed,
            shear_rate: cfg.shear_rate(),
            pe_convention: pe_convention_name(cfg.flow.pe_convention),
            pe_definition: cfg.flow.pe_convention.describe(),
            n: sim.n_particles(),
            phi: sim.volume_fraction(),
            box_lengths: sim.box_lengths(),
            program: "pairdrag",
            version: env!("CARGO_PKG_VERSION"),
            git_commit: env!("PAIRDRAG_GIT_COMMIT"),
            threads,
            start_unix_seconds: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
            units: UNITS,
        };
        write_json_atomic(&out.join("run.json"), &record).map_err(|e| cleanup(e.to_string()))?;
    }
    let meta = standard_metadata(&config_json, pe_convention_name(cfg.flow.pe_convention));
    let options = WriterOptions::from_output(&cfg.output, meta);
    let first_segment = ckpt.as_ref().map_or(0, |c| c.segments);
    let mut writers =
        SegmentedWriters::open(out, &options, first_segment).map_err(|e| cleanup(e.to_string()))?;
    let n = sim.n_particles();
    let mut summary = match &ckpt {
        Some(c) => {
            SummaryAccumulator::from_series(cfg.run.warmup_strain, n, c.summary_series.clone())
                .ok_or_else(|| bad(format!("{}: checkpoint summary is damaged", out.display())))?
        }
        None => SummaryAccumulator::new(cfg.run.warmup_strain, n),
    };
    summary.stress_controlled = cfg.flow.stress_controlled();
    let wall_before = ckpt.as_ref().map_or(0.0, |c| c.wall_seconds);
    let measured_before = ckpt.as_ref().map_or(Measured::default(), |c| Measured {
        stage_times: c.stage_times,
        dt_limits: c.dt_limits,
        from_strain: c.measured_from_strain,
    });
    let mut bond_rows = ckpt.as_ref().map_or(0, |c| c.bond_rows);
    let rows_per_group = cfg.output.row_group_rows as u64;
    let end = cfg.run.strain;
    let mut last_checkpoint = Instant::now();
    // Ok(true): stopped on request at a checkpoint; Ok(false): reached the end strain
    let result: Result<bool, String> = pool.install(|| loop {
        let mut tee = Tee {
            writers: &mut writers,
            summary: &mut summary,
            progress: &mut *progress,
            bond_rows,
        };
        let stepped = sim.advance(end, &mut tee).map_err(|e| e.to_string())?;
        let rows_after = tee.bond_rows;
        let sampled = match stepped {
            pairdrag_core::Advanced::Reached => return Ok(false),
            pairdrag_core::Advanced::Sampled => true,
            pairdrag_core::Advanced::Stepped => false,
        };
        let crossed = cfg.output.bonds && rows_after / rows_per_group > bond_rows / rows_per_group;
        bond_rows = rows_after;
        let due = last_checkpoint.elapsed().as_secs_f64() >= opts.checkpoint_seconds;
        let stop = stop_requested(&opts.stop);
        if sampled && (crossed || due || stop) {
            let segments = writers.close_segment().map_err(|e| e.to_string())?;
            let c = Checkpoint {
                config_json: config_json.clone(),
                segments,
                bond_rows,
                wall_seconds: wall_before + start.elapsed().as_secs_f64(),
                snapshot: sim.snapshot(),
                summary_series: summary.to_series(),
                stage_times: measured_before.stage_times + sim.stage_times(),
                dt_limits: measured_before.dt_limits + sim.dt_limit_counts(),
                measured_from_strain: measured_before.from_strain,
            };
            write_checkpoint(out, &c).map_err(|e| e.to_string())?;
            last_checkpoint = Instant::now();
            if stop {
                return Ok(true);
            }
        }
    });
    if let Ok(true) = result {
        // leave the folder as a kill at this checkpoint would: segments and checkpoint.bin,
        // no merge, no summary.json (the next segment is opened lazily, so none is open)
        drop(writers);
        return Ok(RunOutcome::Stopped {
            strain: sim.strain(),
        });
    }
    // close and merge the files whatever happened, so what was written stays readable
    let closed = writers.finish();
    let wall = wall_before + start.elapsed().as_secs_f64();
    let error: Option<String> = match (&result, &closed) {
        (Err(e), _) => Some(e.clone()),
        (Ok(_), Err(e)) => Some(e.to_string()),
        _ => None,
    };
    let s = summarise(
        cfg,
        &sim,
        &summary,
        wall,
        measured_before,
        threads,
        error.clone(),
    );
    let failed = |message: String| RunError::Failed {
        dir: out.to_path_buf(),
        message,
    };
    write_json_atomic(&out.join("summary.json"), &s).map_err(|e| failed(e.to_string()))?;
    if let Some(message) = error {
        // the merged files are the record now; the checkpoint and segments would not match
        let _ = std::fs::remove_file(out.join(CHECKPOINT_FILE));
        let _ = remove_segments(out);
        return Err(failed(message));
    }
    write_done(out).map_err(|e| failed(e.to_string()))?;
    let _ = std::fs::remove_file(out.join(CHECKPOINT_FILE));
    remove_segments(out).map_err(|e| failed(e.to_string()))?;
    Ok(RunOutcome::Finished(Box::new(s)))
}

/// What the earlier processes of a resumed run measured (from its checkpoint), and the
/// strain those totals start at.
#[derive(Clone, Copy, Debug, Default)]
struct Measured {
    stage_times: pairdrag_core::StageTimes,
    dt_limits: pairdrag_core::DtLimitCounts,
    from_strain: f64,
}

/// `wall` and `before` cover the earlier processes of a resumed run as well as this one's
/// `sim`.
fn summarise(
    cfg: &RunConfig,
    sim: &Simulation,
    summary: &SummaryAccumulator,
    wall: f64,
    before: Measured,
    threads: usize,
    error: Option<String>,
) -> RunSummary {
    let stats = sim.stats();
    let nums = summary.numbers();
    let (viscosity, viscosity_err) = est(nums.viscosity);
    let (relative_viscosity, relative_viscosity_err) = est(nums.relative_viscosity);
    let (n1_over_pe, n1_over_pe_err) = est(nums.n1_over_pe);
    let (n2_over_pe, n2_over_pe_err) = est(nums.n2_over_pe);
    let (contact_fraction, contact_fraction_err) = est(nums.contact_fraction);
    let (contact_coordination, contact_coordination_err) = est(nums.contact_coordination);
    let strain = sim.strain();
    RunSummary {
        status: if error.is_none() { "done" } else { "failed" }.into(),
        error,
        viscosity,
        viscosity_err,
        relative_viscosity,
        relative_viscosity_err,
        viscosity_kt_per_a3: viscosity * pairdrag_core::units::STRESS_D3_TO_A3,
        n1_over_pe,
        n1_over_pe_err,
        n2_over_pe,
        n2_over_pe_err,
        brownian_viscosity: nums.brownian_viscosity.mean,
        contact_fraction,
        contact_fraction_err,
        contact_coordination,
        contact_coordination_err,
        bonds_per_particle: nums.bonds_per_particle.mean,
        background_drag_power_fraction: nums.background_drag_power_fraction,
        production_samples: nums.samples,
        warmup_strain: cfg.run.warmup_strain,
        strain,
        steps: stats.steps,
        rejected_steps: stats.rejected_steps,
        solves: stats.solves,
        cg_iterations_per_solve: stats.cg_iterations as f64 / (stats.solves.max(1)) as f64,
        steps_per_strain: stats.steps as f64 / strain.max(f64::MIN_POSITIVE),
        wall_seconds: wall,
        wall_seconds_per_strain: wall / strain.max(f64::MIN_POSITIVE),
        time_split: before.stage_times + sim.stage_times(),
        dt_limits: before.dt_limits + sim.dt_limit_counts(),
        time_split_from_strain: before.from_strain,
        peak_rss_mb: peak_rss_mb(),
        threads,
        preconditioner: if pairdrag_core::sim::uses_factor(cfg, sim.n_particles()) {
            "factor"
        } else {
            "block_jacobi"
        },
        pe: match cfg.shear_rate() {
            Some(rate) => rate,
            None => nums.shear_rate.mean,
        },
        pe_err: if cfg.flow.stress_controlled() {
            nums.shear_rate.err
        } else {
            0.0
        },
        shear_stress: cfg.flow.shear_stress,
        n: sim.n_particles(),
        phi: sim.volume_fraction(),
    }
}
