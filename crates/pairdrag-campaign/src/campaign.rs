//! Many runs: a campaign's expanded runs on a rayon pool, resumable, shardable.
//!
//! * Folder: `OUT/<name>/` holds `campaign.toml` (the file as given), `manifest.json` (every
//!   run of the campaign, all shards, with its status) and the run folders
//!   `phi=…/pe=…/n=…/…/rep=…/`. A folder holding a *different* campaign (by
//!   [`Campaign::canonical_text`]) is refused before anything runs.
//! * Order: runs of this shard (`index mod N == K`; with `--only`, of the selected runs by
//!   position, [`RunSelection::runs_of_shard`]) by replica first (every grid point's
//!   replica 0, then every replica 1, …, so a campaign stopped part-way already has the whole
//!   grid), then by estimated cost, largest first, then by index; `jobs` worker threads take the next run from that list, each run in its
//!   own rayon pool of `threads_per_run` threads.
//! * Resume is the default: `DONE` runs are skipped, incomplete ones continue from their
//!   checkpoint, failed ones are reported again (not rerun). A failed run never stops the
//!   others; the report lists it and the binary exits 1.
//! * Status is read from the run folders themselves (DONE, summary.json, progress.json), the
//!   run locks (`_locks/<index>.lock`, flock held while a process runs it: running) and the
//!   failure records (`_failures/<index>.json`, for runs that failed before writing their
//!   own summary), so several processes (Slurm array tasks) can share one campaign folder;
//!   `manifest.json` is rewritten from that scan with a unique temporary name and a rename.
//! * A campaign file that only adds grid values or replicas to the one in the folder, or
//!   changes only a solver choice ([`SOLVER_KEYS`]: how a run is solved, not what is
//!   simulated), takes it over: the runs already there keep their ids, seeds and configs
//!   (a started run keeps the solver choice its run.json records, [`config_for_folder`]);
//!   runs not yet started take the new file's.

use crate::cost::estimated_cost;
use crate::run::{run_point, RunError, RunOptions, RunOutcome};
use crate::select::RunSelection;
pub use crate::slurm::slurm_script;
use crate::spec::{Campaign, RunSpec, Shard};
use pairdrag_core::config::Recorded;
use pairdrag_core::{Observer, ObserverError, Sample};
pub use pairdrag_io::campaign_folder::{
    lock_path, locked_elsewhere, open_lock, Manifest, ManifestEntry, RunState, LOCKS, MANIFEST,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

pub const CAMPAIGN_COPY: &str = "campaign.toml";
pub const PROGRESS: &str = "progress.json";
/// `_failures/<index>.json`: why a run failed before it could write its own summary.json.
pub const FAILURES: &str = "_failures";

/// A temporary name no other process (on any host sharing the folder) will pick.
fn unique_tmp(path: &Path) -> PathBuf {
    let nanos = SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let host = std::fs::read_to_string("/etc/hostname").unwrap_or_default();
    let tag = pairdrag_core::rng::hash_words(&[
        std::process::id() as u64,
        nanos as u64,
        crate::spec::fnv1a64(host.trim().as_bytes()),
    ]);
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".{tag:016x}.tmp"));
    path.with_file_name(name)
}

fn failure_path(campaign_dir: &Path, index: usize) -> PathBuf {
    campaign_dir.join(FAILURES).join(format!("{index}.json"))
}

/// A run whose progress.json is younger than this counts as running.
pub const RUNNING_WINDOW: Duration = Duration::from_secs(120);

#[derive(Clone, Debug)]
pub struct CampaignOptions {
    /// Results root; the campaign lives in `out_root/<name>`.
    pub out_root: PathBuf,
    pub jobs: usize,
    pub threads_per_run: usize,
    pub shard: Shard,
    /// `--only KEY=VALUE` terms ([`crate::select`]); the default selects every run.
    pub only: RunSelection,
    pub checkpoint_seconds: f64,
    /// Stop request ([`crate::run::RunOptions::stop`]): running runs checkpoint at their next
    /// sample and stop, and no further run starts.
    pub stop: Option<crate::run::StopFlag>,
    /// Run even when a run's memory estimate exceeds the machine's memory
    /// ([`crate::run::check_memory`]).
    pub ignore_memory_limit: bool,
}

/// Default concurrency: J = cores / T runs at once, so J × T ≤ cores.
pub fn default_jobs(threads_per_run: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (cores / threads_per_run.max(1)).max(1)
}

#[derive(Serialize, Deserialize)]
struct ProgressRecord {
    strain: f64,
    step: u64,
    /// See [`RateWindow`] (absent in files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seconds_per_strain: Option<f64>,
}

/// Wall seconds per strain unit over the last [`RateWindow::SPAN`] seconds of a run: the
/// cost per strain unit changes as a state thickens (steps per strain unit grow 125× over
/// the first 12 strain units of a Pe 10⁴ run), so a recent window predicts the rest of the
/// run better than the average since its start. Time the process spent stopped (SIGSTOP, a
/// Slurm suspend) is left out: a gap between samples more than [`RateWindow::PAUSE_FACTOR`]
/// times the one before, and longer than [`RateWindow::MIN_SPAN`], counts as one interval
/// like the one before it.
#[derive(Default)]
pub struct RateWindow {
    /// (running seconds since the run started in this process, strain), oldest first.
    points: std::collections::VecDeque<(f64, f64)>,
    /// Seconds left out as pauses so far.
    paused: f64,
}

impl RateWindow {
    /// Seconds of history kept.
    pub const SPAN: f64 = 600.0;
    /// Shortest history that gives a rate.
    pub const MIN_SPAN: f64 = 30.0;
    /// A gap this many times the previous sample interval is a pause.
    pub const PAUSE_FACTOR: f64 = 10.0;

    /// Adds a point (`seconds` of wall time since the run started in this process) and returns
    /// (t − t₀)/(γ − γ₀) in running time against the oldest point of the last [`Self::SPAN`]
    /// running seconds, once that spans at least [`Self::MIN_SPAN`] seconds and some strain.
    pub fn push(&mut self, seconds: f64, strain: f64) -> Option<f64> {
        let n = self.points.len();
        if n >= 2 {
            let last = self.points[n - 1].0;
            let previous = last - self.points[n - 2].0;
            let gap = seconds - self.paused - last;
            if gap > Self::MIN_SPAN && gap > Self::PAUSE_FACTOR * previous {
                self.paused += gap - previous;
            }
        }
        let seconds = seconds - self.paused;
        self.points.push_back((seconds, strain));
        while self.points.len() > 2 && seconds - self.points[1].0 >= Self::SPAN {
            self.points.pop_front();
        }
        let (t0, g0) = *self.points.front()?;
        (seconds - t0 >= Self::MIN_SPAN && strain > g0).then(|| (seconds - t0) / (strain - g0))
    }
}

/// The recent wall seconds per strain unit recorded in a run folder's progress.json.
pub fn recorded_rate(dir: &Path) -> Option<f64> {
    pairdrag_io::read_json::<ProgressRecord>(&dir.join(PROGRESS))
        .ok()?
        .seconds_per_strain
}

/// Where a run's summary.json says it got to on its clock: `time` for an equilibrium run
/// (its rate `pe` is 0), `strain` otherwise.
fn summary_progress(s: &serde_json::Value) -> Option<f64> {
    if s["pe"].as_f64() == Some(0.0) {
        s["time"].as_f64()
    } else {
        s["strain"].as_f64()
    }
}

/// The state of one run folder, with how far it got on its clock (strain; time in τ_a for
/// an equilibrium run).
pub fn run_state(dir: &Path) -> (RunState, f64, Option<String>) {
    let summary = || pairdrag_io::read_json::<serde_json::Value>(&dir.join("summary.json")).ok();
    if pairdrag_io::is_done(dir) {
        let strain = summary()
            .and_then(|s| summary_progress(&s))
            .unwrap_or(f64::NAN);
        return (RunState::Done, strain, None);
    }
    if let Some(s) = summary().filter(|s| s["status"] == "failed") {
        let strain = summary_progress(&s).unwrap_or(f64::NAN);
        return (
            RunState::Failed,
            strain,
            s["error"].as_str().map(String::from),
        );
    }
    if !dir.join("run.json").exists() {
        return (RunState::Pending, 0.0, None);
    }
    let progress = dir.join(PROGRESS);
    // a run carried here by its checkpoint (parked) has no progress.json yet
    let strain = pairdrag_io::read_json::<ProgressRecord>(&progress)
        .map(|p| p.strain)
        .unwrap_or_else(|_| {
            pairdrag_io::read_checkpoint(dir)
                .ok()
                .flatten()
                .map_or(0.0, |c| {
                    let equilibrium = serde_json::from_str::<Recorded>(&c.config_json)
                        .is_ok_and(|r| r.0.equilibrium());
                    if equilibrium {
                        c.snapshot.time
                    } else {
                        c.snapshot.strain
                    }
                })
        });
    let fresh = std::fs::metadata(&progress)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .is_some_and(|age| age < RUNNING_WINDOW);
    let state = if fresh {
        RunState::Running
    } else {
        RunState::Interrupted
    };
    (state, strain, None)
}

/// The state of a campaign's run: its folder, plus the run lock (running) and the campaign's
/// failure record (failed before the folder could say so).
fn campaign_run_state(
    campaign_dir: &Path,
    index: usize,
    folder: &Path,
) -> (RunState, f64, Option<String>) {
    let (mut state, strain, mut error) = run_state(&campaign_dir.join(folder));
    if state == RunState::Running
        && lock_path(campaign_dir, index).exists()
        && !locked_elsewhere(campaign_dir, index)
    {
        // fresh progress.json, but no process holds the run: killed moments ago
        state = RunState::Interrupted;
    }
    if matches!(state, RunState::Pending | RunState::Interrupted) {
        if locked_elsewhere(campaign_dir, index) {
            state = RunState::Running;
        } else if let Ok(v) =
            pairdrag_io::read_json::<serde_json::Value>(&failure_path(campaign_dir, index))
        {
            state = RunState::Failed;
            error = v["error"].as_str().map(String::from);
        }
    }
    (state, strain, error)
}

fn entry(campaign_dir: &Path, spec: &RunSpec) -> ManifestEntry {
    let (status, strain, error) = campaign_run_state(campaign_dir, spec.index, &spec.folder);
    ManifestEntry {
        index: spec.index,
        id: spec.id.clone(),
        folder: spec.folder.clone(),
        grid_point: spec.grid_point.clone(),
        replica: spec.replica,
        seed: spec.seed,
        strain_target: spec.config.run_length(),
        status,
        strain,
        error,
        seconds_per_strain: recorded_rate(&campaign_dir.join(&spec.folder)),
    }
}

/// Writes manifest.json from a scan of the run folders (per-process temporary name, rename).
pub fn write_manifest(campaign_dir: &Path, campaign: &Campaign) -> Result<Manifest, RunError> {
    let manifest = Manifest {
        campaign: campaign.name().to_string(),
        runs: campaign
            .runs()
            .iter()
            .map(|s| entry(campaign_dir, s))
            .collect(),
    };
    let path = campaign_dir.join(MANIFEST);
    let tmp = unique_tmp(&path);
    let text = serde_json::to_vec_pretty(&manifest).expect("manifest serialises");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .map_err(|e| RunError::BadInput(format!("{}: cannot write: {e}", path.display())))?;
    Ok(manifest)
}

/// Reads manifest.json and refreshes every status from the run folders.
pub fn campaign_status(campaign_dir: &Path) -> Result<Manifest, RunError> {
    let path = campaign_dir.join(MANIFEST);
    let mut m: Manifest = pairdrag_io::read_json(&path).map_err(|e| {
        RunError::BadInput(format!(
            "{e} (is {} a campaign folder?)",
            campaign_dir.display()
        ))
    })?;
    for e in &mut m.runs {
        let (status, strain, error) = campaign_run_state(campaign_dir, e.index, &e.folder);
        e.status = status;
        e.strain = strain;
        e.error = error;
        e.seconds_per_strain = recorded_rate(&campaign_dir.join(&e.folder));
    }
    Ok(m)
}

/// Creates `out_root/<name>` with a copy of the campaign file, or checks that an existing
/// one holds the same campaign. Returns the campaign folder.
pub fn prepare_folder(
    campaign: &Campaign,
    source_text: &str,
    out_root: &Path,
) -> Result<PathBuf, RunError> {
    let dir = out_root.join(campaign.name());
    let copy = dir.join(CAMPAIGN_COPY);
    if copy.exists() {
        let text = std::fs::read_to_string(&copy)
            .map_err(|e| RunError::BadInput(format!("{}: {e}", copy.display())))?;
        let theirs = crate::spec::CampaignFile::from_toml(&text, &copy.to_string_lossy()).ok();
        let same = theirs
            .as_ref()
            .is_some_and(|f| f.canonical_text() == campaign.canonical_text());
        if !same && theirs.as_ref().is_some_and(|f| extends(&campaign.file, f)) {
            // more grid values or replicas, or another solver choice: existing runs keep
            // their ids, seeds and configs
            write_copy(&dir, source_text)?;
            return Ok(dir);
        }
        if !same {
            return Err(RunError::BadInput(format!(
                "{}: holds results of a different campaign file ({} differs from {}); \
                 nothing was changed: choose another --out or rename the campaign",
                dir.display(),
                copy.display(),
                campaign.source
            )));
        }
        return Ok(dir);
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| RunError::BadInput(format!("{}: cannot create: {e}", dir.display())))?;
    // several shards may start at once: unique temporary name, atomic rename, then check
    // that what landed is this campaign
    write_copy(&dir, source_text)?;
    prepare_folder(campaign, source_text, out_root)
}

fn write_copy(dir: &Path, source_text: &str) -> Result<(), RunError> {
    let copy = dir.join(CAMPAIGN_COPY);
    let tmp = unique_tmp(&copy);
    std::fs::write(&tmp, source_text)
        .and_then(|_| std::fs::rename(&tmp, &copy))
        .map_err(|e| RunError::BadInput(format!("{}: cannot write: {e}", copy.display())))
}

/// `[base]` keys (table, key) that choose how a run's equations are solved, not what they
/// are: the preconditioner changes the numbers only within the CG tolerance. A campaign file
/// that changes only these still [`extends`] its folder; each started run keeps its own.
pub const SOLVER_KEYS: &[(&str, &str)] = &[("run", "preconditioner")];

/// The base table without the [`SOLVER_KEYS`] (and without tables they leave empty).
fn without_solver_keys(base: &toml::Table) -> toml::Table {
    let mut base = base.clone();
    for (table, key) in SOLVER_KEYS {
        if let Some(toml::Value::Table(t)) = base.get_mut(*table) {
            t.remove(*key);
            if t.is_empty() {
                base.remove(*table);
            }
        }
    }
    base
}

/// Whether `new` only adds to `old` or changes a solver choice: same name, seed and base
/// (up to the [`SOLVER_KEYS`]), the same grid keys with every old value still present, and
/// at least as many replicas. Such a file may take over the folder; the runs already there
/// keep their ids, seeds and configs.
fn extends(new: &crate::spec::CampaignFile, old: &crate::spec::CampaignFile) -> bool {
    let json = |v: &toml::Value| serde_json::to_string(v).unwrap_or_default();
    let grid_ok = new.grid.len() == old.grid.len()
        && old.grid.iter().all(|(k, old_values)| {
            let (Some(toml::Value::Array(nv)), toml::Value::Array(ov)) =
                (new.grid.get(k), old_values)
            else {
                return false;
            };
            let have: Vec<String> = nv.iter().map(json).collect();
            ov.iter().all(|v| have.contains(&json(v)))
        });
    new.name == old.name
        && new.seed == old.seed
        && new.replicas >= old.replicas
        && json(&toml::Value::Table(without_solver_keys(&new.base)))
            == json(&toml::Value::Table(without_solver_keys(&old.base)))
        && grid_ok
}

/// The config a run folder continues with: `config` (from the campaign file) with the
/// solver choice ([`SOLVER_KEYS`]) the folder's run.json records, so a run started before
/// the campaign file changed its preconditioner finishes on the one it began with (its
/// checkpoint and files are of that config). A folder without a readable run.json (a run
/// not yet started) takes `config` as it is; any other difference is left for the run's
/// own resume check to refuse.
pub fn config_for_folder(
    config: &pairdrag_core::config::RunConfig,
    run_dir: &Path,
) -> pairdrag_core::config::RunConfig {
    let mut config = config.clone();
    let recorded = pairdrag_io::read_json::<serde_json::Value>(&run_dir.join("run.json"))
        .ok()
        .and_then(|r| serde_json::from_value(r["config"]["run"]["preconditioner"].clone()).ok());
    if let Some(choice) = recorded {
        config.run.preconditioner = choice;
    }
    config
}

/// What a campaign driver shows while it runs.
pub trait CampaignProgress: Sync {
    fn started(&self, spec: &RunSpec);
    fn sample(&self, spec: &RunSpec, strain: f64, steps_per_second: f64);
    /// `strain` is what the run added to the campaign's total (its target strain on success).
    fn finished(&self, spec: &RunSpec, state: RunState, message: Option<&str>);
}

/// No display.
pub struct Silent;

impl CampaignProgress for Silent {
    fn started(&self, _: &RunSpec) {}
    fn sample(&self, _: &RunSpec, _: f64, _: f64) {}
    fn finished(&self, _: &RunSpec, _: RunState, _: Option<&str>) {}
}

/// Per-run observer: forwards progress and keeps progress.json fresh (every ~5 s).
struct RunProgress<'a> {
    spec: &'a RunSpec,
    dir: PathBuf,
    shown: &'a dyn CampaignProgress,
    last_write: Instant,
    last_step: (Instant, u64),
    started: Instant,
    rate: RateWindow,
}

impl Observer for RunProgress<'_> {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        let (t0, step0) = self.last_step;
        let dt = t0.elapsed().as_secs_f64();
        let rate = if dt > 0.0 {
            s.step.saturating_sub(step0) as f64 / dt
        } else {
            0.0
        };
        self.last_step = (Instant::now(), s.step);
        self.shown.sample(self.spec, s.progress, rate);
        let seconds_per_strain = self
            .rate
            .push(self.started.elapsed().as_secs_f64(), s.progress);
        if self.last_write.elapsed() > Duration::from_secs(5) || s.index == 0 {
            let rec = ProgressRecord {
                strain: s.progress,
                step: s.step,
                seconds_per_strain,
            };
            // a progress file is a courtesy: failing to write it must not fail the run
            let _ = pairdrag_io::write_json_atomic(&self.dir.join(PROGRESS), &rec);
            self.last_write = Instant::now();
        }
        Ok(())
    }
}

/// How a campaign (or one shard of it) ended.
#[derive(Clone, Debug, Default)]
pub struct CampaignReport {
    pub done: usize,
    pub skipped: usize,
    /// Runs stopped on request at a checkpoint (resumable).
    pub stopped: usize,
    pub failed: Vec<(String, String)>,
}

/// Runs this shard's runs of the campaign in `dir` (from [`prepare_folder`]), those that
/// `opts.only` selects.
pub fn run_campaign(
    campaign: &Campaign,
    dir: &Path,
    opts: &CampaignOptions,
    shown: &dyn CampaignProgress,
) -> Result<CampaignReport, RunError> {
    write_manifest(dir, campaign)?;
    let mut todo = opts.only.runs_of_shard(campaign, opts.shard);
    in_run_order(&mut todo);
    let next = AtomicUsize::new(0);
    let report = Mutex::new(CampaignReport::default());
    let manifest_lock = Mutex::new(());
    // J plain threads take runs from the list; each run installs its own rayon pool of T
    // threads. (An outer rayon pool would busy-wait in `install` across pools: measured,
    // --jobs 2 then ran slower than --jobs 1 on 2 cores.)
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1) {
            scope.spawn(|| loop {
                if crate::run::stop_requested(&opts.stop) {
                    return;
                }
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(spec) = todo.get(k) else { return };
                let run_dir = dir.join(&spec.folder);
                // one process per run at a time (a local campaign beside a Slurm array, a
                // resubmission while old tasks live): skip a run another process holds
                let lock = open_lock(dir, spec.index).ok();
                if let Some(f) = &lock {
                    if matches!(f.try_lock(), Err(std::fs::TryLockError::WouldBlock)) {
                        report.lock().expect("report lock").skipped += 1;
                        shown.finished(spec, RunState::Running, Some("running in another process"));
                        continue;
                    }
                }
                shown.started(spec);
                let mut progress = RunProgress {
                    spec,
                    dir: run_dir.clone(),
                    shown,
                    last_write: Instant::now(),
                    last_step: (Instant::now(), 0),
                    started: Instant::now(),
                    rate: RateWindow::default(),
                };
                let run_opts = RunOptions {
                    threads: opts.threads_per_run,
                    resume: true,
                    checkpoint_seconds: opts.checkpoint_seconds,
                    stop: opts.stop.clone(),
                    ignore_memory_limit: opts.ignore_memory_limit,
                };
                let config = config_for_folder(&spec.config, &run_dir);
                let result = run_point(&config, &run_dir, &run_opts, &mut progress);
                let _ = std::fs::remove_file(run_dir.join(PROGRESS));
                let failure = failure_path(dir, spec.index);
                match &result {
                    // record failures the run folder cannot show (it may not be ours to write)
                    Err(e) => {
                        let _ = std::fs::create_dir_all(dir.join(FAILURES));
                        let _ = pairdrag_io::write_json_atomic(
                            &failure,
                            &serde_json::json!({"id": spec.id, "error": e.to_string()}),
                        );
                    }
                    Ok(_) => {
                        let _ = std::fs::remove_file(&failure);
                    }
                }
                drop(lock);
                let mut r = report.lock().expect("report lock");
                match result {
                    Ok(RunOutcome::Finished(s)) => {
                        r.done += 1;
                        shown.finished(spec, RunState::Done, s.recovered.as_deref());
                    }
                    Ok(RunOutcome::StoppedBeforeStart) => {
                        r.stopped += 1;
                        shown.finished(spec, RunState::Pending, Some("stopped during set-up"));
                    }
                    Ok(RunOutcome::AlreadyDone) => {
                        r.skipped += 1;
                        shown.finished(spec, RunState::Done, Some("already done"));
                    }
                    Ok(RunOutcome::Stopped { strain, recovered }) => {
                        r.stopped += 1;
                        let mut why = format!("stopped at strain {strain:.3} (checkpointed)");
                        if let Some(note) = recovered {
                            why = format!("{note}; {why}");
                        }
                        shown.finished(spec, RunState::Interrupted, Some(&why));
                    }
                    Err(e) => {
                        let msg = e.to_string();
                        r.failed.push((spec.id.clone(), msg.clone()));
                        shown.finished(spec, RunState::Failed, Some(&msg));
                    }
                }
                drop(r);
                let _guard = manifest_lock.lock().expect("manifest lock");
                let _ = write_manifest(dir, campaign);
            });
        }
    });
    write_manifest(dir, campaign)?;
    let mut r = report.into_inner().expect("report lock");
    r.failed.sort();
    Ok(r)
}

/// The order runs are started in: replica first, then estimated cost (largest first), then
/// index (see the module doc).
pub fn in_run_order(todo: &mut [&RunSpec]) {
    todo.sort_by(|a, b| {
        a.replica
            .cmp(&b.replica)
            .then(estimated_cost(b).total_cmp(&estimated_cost(a)))
            .then(a.index.cmp(&b.index))
    });
}

/// Wall seconds of `runs` on `jobs` workers: started in [`in_run_order`], each run on the
/// first worker to come free, each taking its [`estimated_cost`] (a run is one
/// process, so extra workers do not shorten it).
pub fn scheduled_wall_seconds(runs: &[&RunSpec], jobs: usize) -> f64 {
    let mut order = runs.to_vec();
    in_run_order(&mut order);
    let mut free_at = vec![0.0f64; jobs.max(1)];
    for spec in order {
        let first = free_at
            .iter_mut()
            .min_by(|a, b| a.total_cmp(b))
            .expect("at least one worker");
        *first += estimated_cost(spec);
    }
    free_at.into_iter().fold(0.0, f64::max)
}

#[cfg(test)]
mod order_tests {
    use super::*;

    #[test]
    fn every_grid_point_gets_its_first_replica_before_any_second_one() {
        let text = "name = \"o\"\nreplicas = 2\nseed = 1\n[grid]\npe = [1000.0, 3000.0]\n\
                    n = [50, 200]\n[base.run]\nstrain = 1.0\nwarmup_strain = 0.5\n";
        let c = Campaign::from_toml(text, "o.toml").unwrap();
        let mut todo: Vec<&RunSpec> = c.runs().iter().collect();
        in_run_order(&mut todo);
        let ids: Vec<&str> = todo.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(
            ids,
            // within a replica by estimated cost: N first, then Pe 3000 above Pe 1000
            [
                "phi=0.54/pe=3000/n=200/rep=0",
                "phi=0.54/pe=1000/n=200/rep=0",
                "phi=0.54/pe=3000/n=50/rep=0",
                "phi=0.54/pe=1000/n=50/rep=0",
                "phi=0.54/pe=3000/n=200/rep=1",
                "phi=0.54/pe=1000/n=200/rep=1",
                "phi=0.54/pe=3000/n=50/rep=1",
                "phi=0.54/pe=1000/n=50/rep=1",
            ]
        );
    }

    /// Three replicas of a cheap and a dear run on 2 workers: the dear replicas 1 and 2 queue
    /// behind replica 0, so the wall time is two dear runs plus a cheap one, not half the total.
    #[test]
    fn the_wall_time_counts_runs_queued_behind_long_ones() {
        let text = "name = \"w\"\nreplicas = 3\nseed = 1\n[grid]\npe = [1000.0, 10000.0]\n\
                    n = [500]\n[base.run]\nstrain = 60.0\nwarmup_strain = 10.0\n";
        let c = Campaign::from_toml(text, "w.toml").unwrap();
        let runs: Vec<&RunSpec> = c.runs().iter().collect();
        // the block-Jacobi table over the stale factor's speed-up (N = 500 uses it)
        let (cheap, dear) = (500.0 * 60.0 * 0.045 / 1.31, 500.0 * 60.0 * 2.9 / 3.8);
        // worker A: dear, cheap, dear; worker B: cheap, dear, cheap
        let wall = scheduled_wall_seconds(&runs, 2);
        assert!((wall - (2.0 * dear + cheap)).abs() < 1e-6, "{wall}");
        assert!(wall > c.runs().iter().map(estimated_cost).sum::<f64>() / 2.0);
        // one worker: the total; as many workers as runs: the longest run
        assert!(
            (scheduled_wall_seconds(&runs, 1) - c.runs().iter().map(estimated_cost).sum::<f64>())
                .abs()
                < 1e-6
        );
        assert!((scheduled_wall_seconds(&runs, 6) - dear).abs() < 1e-6);
    }
}

#[cfg(test)]
mod solver_change_tests {
    use super::*;
    use crate::spec::CampaignFile;
    use pairdrag_core::config::{PreconditionerChoice, RunConfig};

    fn file(base_run: &str) -> CampaignFile {
        let text = format!(
            "name = \"e\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100.0]\n[base.run]\n\
             warmup_strain = 0.5\n{base_run}"
        );
        CampaignFile::from_toml(&text, "e.toml").unwrap()
    }

    /// Of `[base]`, only the preconditioner may change (or come and go: absent is "auto").
    #[test]
    fn only_the_solver_choice_may_change_in_base() {
        let old = file("preconditioner = \"factor\"\n");
        assert!(extends(&file("preconditioner = \"auto\"\n"), &old));
        assert!(extends(&file(""), &old));
        assert!(extends(&old, &file("")));
        let tolerance = file("preconditioner = \"factor\"\ncg_tolerance = 1e-7\n");
        assert!(!extends(&tolerance, &old));
        assert!(!extends(&file("strain = 2.0\n"), &file("")));
    }

    /// A folder's run.json decides the preconditioner; an empty folder leaves the config.
    #[test]
    fn a_started_run_keeps_the_preconditioner_its_run_json_records() {
        let dir = tempfile::tempdir().unwrap();
        let mut config = RunConfig::default();
        config.run.preconditioner = PreconditionerChoice::BlockJacobi;
        assert_eq!(config_for_folder(&config, dir.path()), config);
        let mut recorded = config.clone();
        recorded.run.preconditioner = PreconditionerChoice::Factor;
        recorded.run.strain = 99.0; // not adopted: the run's own resume check refuses it
        let record = serde_json::json!({ "config": recorded });
        std::fs::write(dir.path().join("run.json"), record.to_string()).unwrap();
        let mut expected = config.clone();
        expected.run.preconditioner = PreconditionerChoice::Factor;
        assert_eq!(config_for_folder(&config, dir.path()), expected);
    }
}

#[cfg(test)]
mod status_tests {
    use super::*;

    /// Seconds per strain unit against the oldest point of the last 600 s, once it spans
    /// 30 s and some strain.
    #[test]
    fn the_rate_is_taken_over_the_last_ten_minutes() {
        let mut w = RateWindow::default();
        assert_eq!(w.push(0.0, 1.0), None);
        assert_eq!(w.push(20.0, 1.125), None, "shorter than MIN_SPAN");
        assert_eq!(w.push(40.0, 1.25), Some(160.0));
        // the strain stands still (a long sample interval): no rate from a zero span
        let mut still = RateWindow::default();
        still.push(0.0, 2.0);
        assert_eq!(still.push(60.0, 2.0), None);
        // 100 s per strain unit for 1000 s, then 800 s: the window forgets the start
        let mut w = RateWindow::default();
        for k in 0..=10 {
            w.push(100.0 * k as f64, k as f64);
        }
        let mut last = None;
        for k in 1..=10 {
            last = w.push(1000.0 + 100.0 * k as f64, 10.0 + 0.125 * k as f64);
        }
        // at t = 2000 the oldest point kept is the last one ≥ 600 s old: t = 1400, γ = 10.5
        assert_eq!(last, Some(600.0 / 0.75));
    }

    /// 10 s per 0.1 strain unit, then the process is stopped for an hour: the hour counts as
    /// one 10 s interval, so the rate stays 100 s per strain unit; a slowdown of less than
    /// 10× per interval is real and counts.
    #[test]
    fn a_pause_is_left_out_of_the_rate() {
        let mut w = RateWindow::default();
        for k in 0..=10 {
            w.push(10.0 * k as f64, 0.1 * k as f64);
        }
        let after = w.push(100.0 + 3600.0, 1.1);
        assert!((after.unwrap() - 100.0).abs() < 1e-9, "{after:?}");
        let next = w.push(3700.0 + 10.0, 1.2);
        assert!((next.unwrap() - 100.0).abs() < 1e-9, "{next:?}");
        // 10 s, then 90 s per interval: 9× is a slowdown, not a pause
        let mut slow = RateWindow::default();
        for k in 0..=3 {
            slow.push(10.0 * k as f64, 0.1 * k as f64);
        }
        let r = slow.push(30.0 + 90.0, 0.4).unwrap();
        assert!((r - 120.0 / 0.4).abs() < 1e-9, "{r}");
    }

    /// A run whose progress.json is fresh but whose lock nobody holds was killed a moment ago
    /// (interrupted); while a process holds the lock it is running.
    #[test]
    fn fresh_progress_without_the_lock_is_interrupted() {
        let camp = tempfile::tempdir().unwrap();
        let folder = Path::new("pe=1000/rep=0");
        let run = camp.path().join(folder);
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join("run.json"), "{}").unwrap();
        let rec = ProgressRecord {
            strain: 1.5,
            step: 10,
            seconds_per_strain: Some(42.0),
        };
        pairdrag_io::write_json_atomic(&run.join(PROGRESS), &rec).unwrap();
        // no lock file at all (a run started outside a campaign): fresh progress means running
        assert_eq!(
            campaign_run_state(camp.path(), 0, folder).0,
            RunState::Running
        );
        std::fs::create_dir_all(camp.path().join(LOCKS)).unwrap();
        let lock = std::fs::File::create(lock_path(camp.path(), 0)).unwrap();
        assert_eq!(
            campaign_run_state(camp.path(), 0, folder),
            (RunState::Interrupted, 1.5, None)
        );
        lock.lock().unwrap();
        assert_eq!(
            campaign_run_state(camp.path(), 0, folder).0,
            RunState::Running
        );
        assert_eq!(recorded_rate(&run), Some(42.0));
        // a progress.json from before the rate was recorded still reads
        std::fs::write(run.join(PROGRESS), r#"{"strain": 2.0, "step": 20}"#).unwrap();
        assert_eq!(recorded_rate(&run), None);
        assert_eq!(campaign_run_state(camp.path(), 0, folder).1, 2.0);
    }
}
