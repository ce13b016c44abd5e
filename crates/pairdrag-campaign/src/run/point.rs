//! One run, from an empty or resumable folder to a finished one.

use super::error::{bad, RunError};
use super::folder::{inspect, lock_folder, remove_leftovers, Existing};
use super::record::{pe_convention_name, summarise, write_run_record, Measured, RunSummary};
use super::start::resolve_start;
use pairdrag_core::config::RunConfig;
use pairdrag_core::summary::SummaryAccumulator;
use pairdrag_core::{Observer, ObserverError, Sample, Simulation};
use pairdrag_io::LastFrame;
use pairdrag_io::{
    keep_segment_checkpoint, remove_segments, standard_metadata, write_checkpoint, write_done,
    write_json_atomic, Checkpoint, SegmentedWriters, WriterOptions, BONDS_FILE, CHECKPOINT_FILE,
    FRAMES_FILE, STRESS_FILE,
};
use std::path::Path;
use std::time::Instant;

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
    /// Run even when [`memory_estimate_bytes`] exceeds the machine's memory.
    pub ignore_memory_limit: bool,
}

/// Peak memory of a run of N spheres, an upper estimate: 64 MiB + 320 KiB per sphere
/// [ASSUMED]. The largest peaks measured (summary.json `peak_rss_mb`, 2026-12-24): 637 MB at
/// N = 2000, 132 MB at N = 500.
pub fn memory_estimate_bytes(n: usize) -> u64 {
    (64u64 << 20) + 320 * 1024 * n as u64
}

/// The machine's memory: `PAIRDRAG_MACHINE_MEMORY` (bytes) if set, which tests use to be
/// independent of the machine, else MemTotal of /proc/meminfo; `None` where neither is read.
pub fn machine_memory_bytes() -> Option<u64> {
    if let Some(v) = std::env::var("PAIRDRAG_MACHINE_MEMORY")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return Some(v);
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses a run of `n` spheres whose memory estimate exceeds the machine's memory (naming
/// both), unless `ignore` (`--ignore-memory-limit`).
pub fn check_memory(n: usize, ignore: bool) -> Result<(), String> {
    let need = memory_estimate_bytes(n);
    match machine_memory_bytes() {
        Some(have) if need > have && !ignore => Err(format!(
            "system.n = {n} needs about {:.1} GB (64 MiB + 320 KiB per sphere), more than the \
             machine's {:.1} GB; --ignore-memory-limit runs it anyway",
            need as f64 / 1e9,
            have as f64 / 1e9
        )),
        _ => Ok(()),
    }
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
            ignore_memory_limit: false,
        }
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
    /// the folder is an interrupted run that resumes from `strain` (the time in τ_a for an
    /// equilibrium run) with nothing lost; `recovered` as in summary.json.
    Stopped {
        strain: f64,
        recovered: Option<String>,
    },
    /// Stopped on request during set-up (making or restoring the configuration), before
    /// anything was written to the folder.
    StoppedBeforeStart,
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
    // a run from another run's frame records that run's N and box
    let mut cfg = cfg.clone();
    let start_frame =
        resolve_start(&mut cfg).map_err(|e| bad(format!("{}: {e}", out.display())))?;
    check_memory(cfg.system.n, opts.ignore_memory_limit)
        .map_err(|e| bad(format!("{}: {e}", out.display())))?;
    // run.json and the Parquet metadata record the config with every default written out
    let resolved = cfg.resolved();
    let cfg = &resolved;
    let config_json = serde_json::to_string(cfg).expect("config serialises");
    let existing = inspect(out, &config_json, opts.resume)?;
    let recovered = match &existing {
        Existing::Incomplete(_, note) => note.clone(),
        _ => None,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(auto_threads(opts.threads, cfg))
        .build()
        .map_err(|e| bad(format!("--threads {}: {e}", opts.threads)))?;
    let threads = pool.current_num_threads();
    let start = Instant::now();
    let stop = || stop_requested(&opts.stop);
    let started = start_simulation(cfg, out, existing, &pool, &stop, start_frame.as_ref());
    if stop() {
        // asked to stop during set-up (the packing ends early): nothing has been written yet
        return Ok(RunOutcome::StoppedBeforeStart);
    }
    let Some((mut sim, ckpt)) = started? else {
        return Ok(RunOutcome::AlreadyDone);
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
        write_run_record(cfg, &sim, threads, out, start_frame.as_ref()).map_err(cleanup)?;
    }
    make_reserve(out).map_err(cleanup)?;
    let meta = standard_metadata(&config_json, pe_convention_name(cfg.flow.pe_convention));
    let options = WriterOptions::from_output(&cfg.output, meta);
    let first_segment = ckpt.as_ref().map_or(0, |c| c.segments);
    let mut writers =
        SegmentedWriters::open(out, &options, first_segment).map_err(|e| cleanup(e.to_string()))?;
    let mut summary = resumed_summary(cfg, sim.n_particles(), ckpt.as_deref(), out)?;
    let stepping = Stepping {
        cfg,
        opts,
        out,
        config_json: &config_json,
        start,
        wall_before: ckpt.as_ref().map_or(0.0, |c| c.wall_seconds),
        measured_before: ckpt.as_ref().map_or(Measured::default(), |c| Measured {
            stage_times: c.stage_times,
            dt_limits: c.dt_limits,
            from_strain: c.measured_from_strain,
        }),
        recovered,
        box_muller_noise: ckpt.as_ref().is_some_and(|c| c.box_muller_noise),
    };
    let bond_rows = ckpt.as_ref().map_or(0, |c| c.bond_rows);
    match &ckpt {
        Some(c) => log::info!(
            "{}: resuming at step {} from the checkpoint after segment {} ({} threads)",
            out.display(),
            c.snapshot.step,
            c.segments,
            threads
        ),
        None => log::info!(
            "{}: starting, {} particles, {} threads",
            out.display(),
            sim.n_particles(),
            threads
        ),
    }
    if let Some(note) = &stepping.recovered {
        log::warn!("{}: {note}", out.display());
    }
    let result = pool.install(|| {
        stepping.step_to_end(&mut sim, &mut writers, &mut summary, progress, bond_rows)
    });
    if let Ok(true) = result {
        // leave the folder as a kill at this checkpoint would: segments and checkpoint.bin,
        // no merge, no summary.json (the next segment is opened lazily, so none is open)
        drop(writers);
        return Ok(RunOutcome::Stopped {
            strain: sim.progress(),
            recovered: stepping.recovered,
        });
    }
    stepping.finish(&sim, &summary, writers, result, threads)
}

/// Space kept in the run folder from the start (1 MiB), removed just before summary.json
/// is written: a run that fails because the disk is full still records its first error.
pub(super) const RESERVE_FILE: &str = "summary.reserve";
const RESERVE_BYTES: usize = 1 << 20;

fn make_reserve(out: &Path) -> Result<(), String> {
    let p = out.join(RESERVE_FILE);
    if p.exists() {
        return Ok(());
    }
    // not zeros: a compressing file system would store those in no space at all
    let bytes: Vec<u8> = (0..RESERVE_BYTES)
        .map(|k| (k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15).to_le_bytes()[7])
        .collect();
    pairdrag_io::write_bytes_atomic(&p, &bytes)
        .map_err(|e| format!("{e} (space kept for summary.json)"))
}

/// Writes summary.json into the space of the reserve.
fn write_summary(out: &Path, s: &RunSummary) -> Result<(), pairdrag_io::IoError> {
    let _ = std::fs::remove_file(out.join(RESERVE_FILE));
    write_json_atomic(&out.join("summary.json"), s)
}

/// The simulation to run, restored from the folder's checkpoint or new (from `start_frame`
/// when the config has `system.start_from`); `None` when the folder holds a finished run (its
/// leftovers removed), the run's error when a failed one.
fn start_simulation(
    cfg: &RunConfig,
    out: &Path,
    existing: Existing,
    pool: &rayon::ThreadPool,
    stop: &(dyn Fn() -> bool + Sync),
    start_frame: Option<&LastFrame>,
) -> Result<Option<(Simulation, Option<Box<Checkpoint>>)>, RunError> {
    match existing {
        Existing::Done => {
            remove_leftovers(out);
            Ok(None)
        }
        Existing::Failed(message) => {
            remove_leftovers(out);
            Err(RunError::Failed {
                dir: out.to_path_buf(),
                message,
            })
        }
        Existing::Incomplete(Some(c), _) => {
            let sim = pool
                .install(|| Simulation::restore(cfg, c.snapshot.clone()))
                .map_err(|e| bad(e.to_string()))?;
            Ok(Some((sim, Some(c))))
        }
        Existing::Nothing | Existing::Incomplete(None, _) => {
            let sim = pool
                .install(|| match start_frame {
                    Some(last) => Simulation::from_frame(cfg, last.start.clone()),
                    None => Simulation::new_unless_stopped(cfg, stop),
                })
                .map_err(|e| bad(e.to_string()))?;
            Ok(Some((sim, None)))
        }
    }
}

/// The summary accumulator: carried on from the checkpoint, or new.
fn resumed_summary(
    cfg: &RunConfig,
    n: usize,
    ckpt: Option<&Checkpoint>,
    out: &Path,
) -> Result<SummaryAccumulator, RunError> {
    let mut summary = match ckpt {
        Some(c) => {
            SummaryAccumulator::from_series(cfg.warmup_length(), n, c.summary_series.clone())
                .ok_or_else(|| bad(format!("{}: checkpoint summary is damaged", out.display())))?
        }
        None => SummaryAccumulator::new(cfg.warmup_length(), n),
    };
    summary.stress_controlled = cfg.flow.stress_controlled();
    summary.clock = cfg.clock();
    Ok(summary)
}

/// What the stepping loop needs besides the simulation and its observers.
struct Stepping<'a> {
    cfg: &'a RunConfig,
    opts: &'a RunOptions,
    out: &'a Path,
    config_json: &'a str,
    /// When this process started the run.
    start: Instant,
    /// Wall time and measurements of the earlier processes of a resumed run.
    wall_before: f64,
    measured_before: Measured,
    /// What the resume recovered from a damaged segment (summary.json `recovered`).
    recovered: Option<String>,
    /// The run drew Box–Muller deviates before its checkpoint: kept in every later one.
    box_muller_noise: bool,
}

impl Stepping<'_> {
    /// Steps to the end strain, checkpointing at samples where the bond rows cross a row
    /// group, the checkpoint interval is due, or a stop is asked for. Ok(true): stopped on
    /// request at a checkpoint; Ok(false): reached the end strain.
    fn step_to_end(
        &self,
        sim: &mut Simulation,
        writers: &mut SegmentedWriters,
        summary: &mut SummaryAccumulator,
        progress: &mut (dyn Observer + Send),
        mut bond_rows: u64,
    ) -> Result<bool, String> {
        let cfg = self.cfg;
        let rows_per_group = cfg.output.row_group_rows as u64;
        let end = cfg.run_length();
        let mut last_checkpoint = Instant::now();
        loop {
            let mut tee = Tee {
                writers: &mut *writers,
                summary: &mut *summary,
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
            let crossed =
                cfg.output.bonds && rows_after / rows_per_group > bond_rows / rows_per_group;
            bond_rows = rows_after;
            let due = last_checkpoint.elapsed().as_secs_f64() >= self.opts.checkpoint_seconds;
            let stop = stop_requested(&self.opts.stop);
            if sampled && (crossed || due || stop) {
                self.checkpoint(sim, writers, summary, bond_rows)?;
                last_checkpoint = Instant::now();
                if stop {
                    return Ok(true);
                }
            }
        }
    }

    /// Closes the open segment and writes checkpoint.bin.
    fn checkpoint(
        &self,
        sim: &Simulation,
        writers: &mut SegmentedWriters,
        summary: &SummaryAccumulator,
        bond_rows: u64,
    ) -> Result<(), String> {
        let segments = writers.close_segment().map_err(|e| e.to_string())?;
        let c = Checkpoint {
            config_json: self.config_json.to_string(),
            segments,
            bond_rows,
            wall_seconds: self.wall_before + self.start.elapsed().as_secs_f64(),
            snapshot: sim.snapshot(),
            summary_series: summary.to_series(),
            stage_times: self.measured_before.stage_times + sim.stage_times(),
            dt_limits: self.measured_before.dt_limits + sim.dt_limit_counts(),
            measured_from_strain: self.measured_before.from_strain,
            box_muller_noise: self.box_muller_noise,
        };
        write_checkpoint(self.out, &c).map_err(|e| e.to_string())?;
        log::debug!(
            "{}: checkpoint at step {} after segment {segments}",
            self.out.display(),
            c.snapshot.step
        );
        if segments > 0 {
            keep_segment_checkpoint(self.out, segments - 1).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// Closes and merges the files whatever happened, so what was written stays readable;
    /// writes summary.json, and DONE when the run succeeded (its checkpoint and segments go).
    fn finish(
        &self,
        sim: &Simulation,
        summary: &SummaryAccumulator,
        writers: SegmentedWriters,
        result: Result<bool, String>,
        threads: usize,
    ) -> Result<RunOutcome, RunError> {
        let out = self.out;
        let closed = writers.finish().and_then(|()| {
            pairdrag_io::file_sums::sum_files(out, &[STRESS_FILE, BONDS_FILE, FRAMES_FILE])
        });
        let wall = self.wall_before + self.start.elapsed().as_secs_f64();
        // the run's own error first; a merge that failed after it is added to it
        let error: Option<String> = match (&result, &closed) {
            (Err(e), Ok(_)) => Some(e.clone()),
            (Err(e), Err(m)) => Some(format!("{e}; then merging the segments failed: {m}")),
            (Ok(_), Err(m)) => Some(format!("merging the segments failed: {m}")),
            (Ok(_), Ok(_)) => None,
        };
        let mut s = summarise(
            self.cfg,
            sim,
            summary,
            wall,
            self.measured_before,
            threads,
            error.clone(),
        );
        s.recovered = self.recovered.clone();
        let merged = match closed {
            Ok(files) => {
                s.files = files;
                true
            }
            Err(_) => {
                // the segments and checkpoint are all there is: kept, and the run resumes
                // (and merges again) once the cause, a full disk say, is removed
                s.status = "interrupted".into();
                false
            }
        };
        let failed = |message: String| RunError::Failed {
            dir: out.to_path_buf(),
            message,
        };
        write_summary(out, &s).map_err(|e| {
            failed(format!(
                "{}; {e}",
                error.as_deref().unwrap_or("writing summary.json failed")
            ))
        })?;
        if let Some(message) = error {
            if merged {
                // the merged files are the record now; the checkpoint and segments would not
                // match them
                let _ = std::fs::remove_file(out.join(CHECKPOINT_FILE));
                let _ = remove_segments(out);
            }
            return Err(failed(message));
        }
        write_done(out).map_err(|e| failed(e.to_string()))?;
        let _ = std::fs::remove_file(out.join(CHECKPOINT_FILE));
        remove_segments(out).map_err(|e| failed(e.to_string()))?;
        Ok(RunOutcome::Finished(Box::new(s)))
    }
}
