//! `pairdrag`: command-line front end. Thin: parse, call the library, print, exit codes
//! (0 success, 1 a failed run, 2 bad input; a campaign stopped by SIGTERM or SIGINT exits
//! with 128 + the signal's number, 143 or 130, as a shell reports a process killed by it).

use clap::{Parser, Subcommand};
use indicatif::MultiProgress;
use indicatif::{ProgressBar, ProgressStyle};
use pairdrag_campaign::campaign::{
    campaign_status, config_for_folder, default_jobs, prepare_folder, run_campaign,
    scheduled_wall_seconds, slurm_script, CampaignOptions, CampaignProgress, RunState,
    CAMPAIGN_COPY,
};
use pairdrag_campaign::run::StopFlag;
use pairdrag_campaign::select::{OnlyTerm, RunSelection};
use pairdrag_campaign::spec::{Campaign, RunSpec, Shard};
use pairdrag_campaign::{load_config, run_point, RunOptions, RunOutcome};
use pairdrag_core::{Observer, ObserverError, Sample};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// `println!` that treats a closed stdout (`pairdrag … | head`, or a `tee` killed by the same
/// Ctrl-C) as the end of output instead of panicking: the messages are informational, the
/// exit code stays the command's.
macro_rules! say {
    ($($arg:tt)*) => {{
        let _ = print_stdout(&format!("{}\n", format_args!($($arg)*)));
    }};
}

#[derive(Parser)]
#[command(
    name = "pairdrag",
    version,
    about = "Pair-drag Brownian simulation of sheared coated colloids"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one state point into an output folder.
    Run {
        /// Run config (TOML; see README "Config reference").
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
    /// Analyse a run or campaign folder: analysis.json, report.md and figures/*.png.
    Analyze(AnalyzeArgs),
    /// Digest the checkpointed part of every unfinished run (of a campaign folder, or one
    /// stopped run folder) into legs/ and remove its segments, so that run.json,
    /// checkpoint.bin and legs/ carry the run to another machine (ARCHITECTURE.md, "Run
    /// digests and legs"). Stop the runs first.
    Park {
        /// Campaign folder (OUT/<name>) or run folder.
        dir: PathBuf,
    },
    /// Calibrate the coat spring (physics.md §3.3) from an analysed calibration campaign:
    /// REPORT.md and calibration.json with the k_c whose γ̇τ_c reaches 1 at the target Pe.
    Calibrate {
        /// The analysed campaign folders (each holding analysis.json), e.g.
        /// results/calibration results/calibration-floor.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write REPORT.md and calibration.json.
        #[arg(long, default_value = "results/reports/calibration")]
        out: PathBuf,
        /// Pe at which γ̇τ_c should first reach 1 (physics.md §3.3 step 3).
        #[arg(long, default_value_t = 200.0)]
        target_pe: f64,
        /// A Markdown file appended to REPORT.md as its "Reading" section.
        #[arg(long)]
        notes: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
struct AnalyzeArgs {
    /// A run folder (holding run.json) or a campaign folder (holding manifest.json).
    dir: PathBuf,
    /// Where to write analysis.json, report.md and figures/ (default: DIR itself).
    #[arg(long)]
    out: Option<PathBuf>,
    /// |f_lub| threshold in kT/d of Table 1's high-force subset (used below Pe = 300); the
    /// paper's value is 2000. Other high-force selections use quantiles (see ARCHITECTURE.md).
    #[arg(long, default_value_t = 2000.0)]
    high_force: f64,
    /// Strain window at the end of each run for the per-particle stress history.
    #[arg(long, default_value_t = 2.0)]
    history_window: f64,
    /// Threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Put the paper's claims (physics.md §9.2) side by side at the top of the report, and
    /// write claims.json.
    #[arg(long)]
    claims: bool,
    /// With --claims: a folder holding the analysis.json of another campaign the claims use
    /// (size-convergence, dt-check, hard-sphere-control, shear-modes); repeatable.
    #[arg(long = "with", value_name = "DIR")]
    with: Vec<PathBuf>,
    /// With --claims: TOML `claim-id = "reason"` lines, the reasons shown for disagreements,
    /// and `campaign = "reading"` lines, printed under that campaign's side table.
    #[arg(long)]
    notes: Option<PathBuf>,
    /// File name of the report in the output folder.
    #[arg(long, default_value = "report.md")]
    report_name: String,
    /// Also write each analysed run's digest (digest.json.gz) into its run folder: with
    /// run.json, summary.json and DONE it is a reduced run folder that analyses like the full
    /// one without the Parquet files (ARCHITECTURE.md, "Run digests and
    /// legs").
    #[arg(long)]
    digests: bool,
}

#[derive(clap::Args)]
struct CampaignArgs {
    /// Campaign file (TOML: name, replicas, seed, [grid], [base]).
    file: PathBuf,
    /// Results root; the campaign goes to OUT/<name>/.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Runs at once (default: cores / threads-per-run).
    #[arg(long)]
    jobs: Option<usize>,
    /// Threads inside each run.
    #[arg(long, default_value_t = 1)]
    threads_per_run: usize,
    /// Only runs with index mod N == K (Slurm array tasks); with --only, the selected
    /// run at position p (in campaign order) when p mod N == K.
    #[arg(long, default_value = "0/1")]
    shard: Shard,
    /// Only runs whose id has KEY=VALUE (e.g. pe=1000, rep=2); repeat it: the same key
    /// means or, different keys and.
    #[arg(long, value_name = "KEY=VALUE")]
    only: Vec<OnlyTerm>,
    /// Print the expanded runs and the estimated cost; run nothing.
    #[arg(long)]
    dry_run: bool,
    /// Wall seconds between checkpoints of a run.
    #[arg(long, default_value_t = 300.0)]
    checkpoint_every: f64,
}

#[derive(clap::Args)]
struct SlurmArgs {
    file: PathBuf,
    /// Array tasks (shards).
    #[arg(long)]
    tasks: usize,
    /// Script path (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Results root used by the tasks.
    #[arg(long, default_value = "results")]
    results: PathBuf,
    /// Runs at once inside each task.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    #[arg(long, default_value_t = 1)]
    threads_per_run: usize,
    /// Only runs whose id has KEY=VALUE, as for `campaign` (the tasks split the selection).
    #[arg(long, value_name = "KEY=VALUE")]
    only: Vec<OnlyTerm>,
}

/// Campaign display: an overall bar and one line per active run on a terminal, plain log
/// lines otherwise.
struct CampaignDisplay {
    total_runs: usize,
    total_strain: f64,
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    state: Mutex<DisplayState>,
    start: Instant,
}

#[derive(Default)]
struct DisplayState {
    lines: HashMap<usize, ProgressBar>,
    strain: HashMap<usize, f64>,
    finished_strain: f64,
    finished: usize,
    last_log: Option<Instant>,
}

impl CampaignDisplay {
    fn new(runs: &[&RunSpec]) -> Self {
        let total_strain = runs.iter().map(|s| s.config.run.strain).sum();
        let terminal = std::io::stderr().is_terminal();
        let multi = terminal.then(MultiProgress::new);
        let overall = multi.as_ref().map(|m| {
            let b = m.add(ProgressBar::new(runs.len() as u64));
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:30} {pos}/{len} runs, {msg} [{elapsed_precise} < {eta_precise}]",
                )
                .expect("template"),
            );
            b
        });
        CampaignDisplay {
            total_runs: runs.len(),
            total_strain,
            multi,
            overall,
            state: Mutex::new(DisplayState::default()),
            start: Instant::now(),
        }
    }

    fn strain_done(st: &DisplayState) -> f64 {
        st.finished_strain + st.strain.values().sum::<f64>()
    }
}

impl CampaignProgress for CampaignDisplay {
    fn started(&self, spec: &RunSpec) {
        let mut st = self.state.lock().unwrap();
        if let Some(m) = &self.multi {
            let line = m.add(ProgressBar::new_spinner());
            line.set_message(format!("{} starting", spec.id));
            st.lines.insert(spec.index, line);
        } else {
            eprintln!(
                "[{:>7.1} s] start {}",
                self.start.elapsed().as_secs_f64(),
                spec.id
            );
        }
    }

    fn sample(&self, spec: &RunSpec, strain: f64, steps_per_second: f64) {
        let mut st = self.state.lock().unwrap();
        st.strain.insert(spec.index, strain);
        let done = Self::strain_done(&st);
        if let Some(line) = st.lines.get(&spec.index) {
            line.set_message(format!(
                "{}  strain {:.3}/{}  {:.0} steps/s",
                spec.id, strain, spec.config.run.strain, steps_per_second
            ));
            line.tick();
            if let Some(o) = &self.overall {
                o.set_message(format!("strain {done:.1}/{:.1}", self.total_strain));
            }
        } else if st
            .last_log
            .is_none_or(|t| t.elapsed() > Duration::from_secs(30))
        {
            st.last_log = Some(Instant::now());
            eprintln!(
                "[{:>7.1} s] {} strain {:.3}/{} ({:.0} steps/s); campaign strain {done:.1}/{:.1}",
                self.start.elapsed().as_secs_f64(),
                spec.id,
                strain,
                spec.config.run.strain,
                steps_per_second,
                self.total_strain
            );
        }
    }

    fn finished(&self, spec: &RunSpec, state: RunState, message: Option<&str>) {
        let mut st = self.state.lock().unwrap();
        st.strain.remove(&spec.index);
        st.finished += 1;
        st.finished_strain += spec.config.run.strain;
        if let Some(line) = st.lines.remove(&spec.index) {
            line.finish_and_clear();
        }
        let text = format!(
            "[{:>7.1} s] {} {} ({}/{} runs){}",
            self.start.elapsed().as_secs_f64(),
            state.as_str(),
            spec.id,
            st.finished,
            self.total_runs,
            message.map(|m| format!(": {m}")).unwrap_or_default()
        );
        match (&self.multi, &self.overall) {
            (Some(m), Some(o)) => {
                o.inc(1);
                let _ = m.println(text);
            }
            _ => eprintln!("{text}"),
        }
    }
}

/// Loads a campaign file; on error prints it and gives the exit code.
fn load_campaign(file: &Path) -> Result<Campaign, i32> {
    Campaign::load(file).map_err(|e| {
        eprintln!("error: {e}");
        e.exit_code()
    })
}

/// The `--only` selection of `file`'s campaign, or exit 2 after naming a term that selects
/// nothing (`RunSelection::check`).
fn checked_selection(
    terms: Vec<OnlyTerm>,
    campaign: &Campaign,
    file: &Path,
) -> Result<RunSelection, i32> {
    let only = RunSelection::new(terms);
    only.check(campaign).map_err(|e| {
        eprintln!("error: {}: {e}", file.display());
        2
    })?;
    Ok(only)
}

fn campaign_command(args: CampaignArgs) -> i32 {
    let CampaignArgs {
        file,
        out,
        jobs,
        threads_per_run,
        shard,
        only,
        dry_run,
        checkpoint_every,
    } = args;
    let campaign = match load_campaign(&file) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let only = match checked_selection(only, &campaign, &file) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let jobs = jobs.unwrap_or_else(|| default_jobs(threads_per_run));
    let mine = only.runs_of_shard(&campaign, shard);
    if !only.is_all() && mine.is_empty() {
        eprintln!(
            "error: {}: --only {only} selects no run of shard {shard}",
            file.display()
        );
        return 2;
    }
    if dry_run {
        let mut table = String::new();
        let _ = writeln!(
            table,
            "{:>5}  {:<48} {:>6} {:>8} {:>12}",
            "index", "run", "N", "strain", "core-hours"
        );
        for s in &mine {
            let _ = writeln!(
                table,
                "{:>5}  {:<48} {:>6} {:>8} {:>12.3}",
                s.index,
                s.id,
                s.particles,
                s.config.run.strain,
                Campaign::estimated_cost(s) / 3600.0
            );
        }
        let total: f64 = mine.iter().map(|s| Campaign::estimated_cost(s)).sum();
        let longest = mine
            .iter()
            .map(|s| Campaign::estimated_cost(s))
            .fold(0.0, f64::max);
        let wall = scheduled_wall_seconds(&mine, jobs);
        let selected = if only.is_all() {
            String::new()
        } else {
            format!(", --only {only}")
        };
        let _ = writeln!(
            table,
            "{} runs (shard {shard}{selected} of {} in all), estimated {:.2} core-hours (measured rates by law, Pe and N, good to about 2x), about {:.2} h wall with {jobs} jobs × {threads_per_run} threads (the longest run {:.2} h)",
            mine.len(),
            campaign.len(),
            total / 3600.0,
            wall / 3600.0,
            longest / 3600.0
        );
        return print_stdout(&table);
    }
    let text = match std::fs::read_to_string(&file) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {}: {e}", file.display());
            return 2;
        }
    };
    let dir = match prepare_folder(&campaign, &text, &out) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return e.exit_code();
        }
    };
    let (stop, signal) = match stop_on_signals() {
        Ok(flags) => flags,
        Err(code) => return code,
    };
    let display = CampaignDisplay::new(&mine);
    let opts = CampaignOptions {
        out_root: out,
        jobs,
        threads_per_run,
        shard,
        only,
        checkpoint_seconds: checkpoint_every,
        stop: Some(stop),
    };
    match run_campaign(&campaign, &dir, &opts, &display) {
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Ok(r) => {
            if let Some(o) = &display.overall {
                o.finish_and_clear();
            }
            say!(
                "{}: {} runs finished, {} already done, {} failed",
                dir.display(),
                r.done,
                r.skipped,
                r.failed.len()
            );
            for (id, msg) in &r.failed {
                say!("  failed {id}: {msg}");
            }
            let signal = signal.load(Ordering::SeqCst);
            if signal != 0 {
                say!(
                    "stopped by signal {signal}: {} runs checkpointed and stopped; the same \
                     command resumes them",
                    r.stopped
                );
                return 128 + signal as i32;
            }
            if r.failed.is_empty() {
                0
            } else {
                1
            }
        }
    }
}

/// `pairdrag run`: one state point. SIGTERM / SIGINT checkpoint it at its next sample and exit
/// 128 + the signal's number; `--resume` continues it from there, bit-identical to an
/// uninterrupted run (as a campaign resumes its runs).
fn run_command(config: &Path, out: &Path, threads: usize, resume: bool) -> i32 {
    let cfg = match load_config(config) {
        Ok(cfg) => cfg,
        Err(e) => {
            eprintln!("error: {e}");
            return e.exit_code();
        }
    };
    let (stop, signal) = match stop_on_signals() {
        Ok(flags) => flags,
        Err(code) => return code,
    };
    if resume && !out.join("run.json").exists() {
        eprintln!(
            "note: {}: no run to resume there; starting it",
            out.display()
        );
    }
    let mut progress = Progress::new(cfg.run.strain);
    let opts = RunOptions {
        threads,
        resume,
        stop: Some(stop),
        ..RunOptions::default()
    };
    let result = run_point(&cfg, out, &opts, &mut progress);
    if let Some(b) = &progress.bar {
        b.finish_and_clear();
    }
    match result {
        Ok(RunOutcome::AlreadyDone) => {
            say!("{}: already done; nothing to do", out.display());
            0
        }
        Ok(RunOutcome::Stopped { strain }) => {
            let signal = signal.load(Ordering::SeqCst);
            say!(
                "{}: stopped by signal {signal} at strain {strain:.4} and checkpointed; \
                 `pairdrag run {} --out {} --resume` continues it",
                out.display(),
                config.display(),
                out.display()
            );
            128 + signal as i32
        }
        Ok(RunOutcome::Finished(s)) => {
            say!(
                "{}: viscosity (sigma_xy/Pe) = {:.4} ± {:.4}, N1/Pe = {:.4}, N2/Pe = {:.4}, \
                 contact coordination = {:.2}, {} steps, {} rejected, {:.1} s",
                out.display(),
                s.viscosity,
                s.viscosity_err,
                s.n1_over_pe,
                s.n2_over_pe,
                s.contact_coordination,
                s.steps,
                s.rejected_steps,
                s.wall_seconds
            );
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

/// SIGTERM (a Slurm time limit, `kill`) and SIGINT (Ctrl-C) ask a campaign (or `run`) to
/// stop: every running run checkpoints at its next sample and returns, and no other run
/// starts. A second signal ends the process at once. Returns the stop flag and the number of
/// the signal that set it (0 while none has), or the exit code after printing why not.
fn stop_on_signals() -> Result<(StopFlag, Arc<AtomicUsize>), i32> {
    install_stop_handlers().map_err(|e| {
        eprintln!("error: cannot install the SIGTERM/SIGINT handlers: {e}");
        1
    })
}

fn install_stop_handlers() -> std::io::Result<(StopFlag, Arc<AtomicUsize>)> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = StopFlag::default();
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [SIGTERM, SIGINT] {
        // handlers run in registration order: the shutdown sees the flag a first signal set
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop))?;
        // the number before the flag: whoever sees the flag set also sees which signal
        signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize)?;
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    Ok((stop, signal))
}

fn calibrate_command(dirs: &[PathBuf], out: &Path, target_pe: f64, notes: Option<&Path>) -> i32 {
    if !(target_pe.is_finite() && target_pe > 0.0) {
        eprintln!("error: --target-pe must be a positive number, got {target_pe}");
        return 2;
    }
    let notes = match notes.map(std::fs::read_to_string).transpose() {
        Ok(n) => n,
        Err(e) => {
            eprintln!("error: --notes: {e}");
            return 2;
        }
    };
    match pairdrag_campaign::calibrate::calibrate_and_write(dirs, out, target_pe, notes.as_deref())
    {
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Ok(c) => {
            let report = out.join("REPORT.md");
            let ch = &c.chosen;
            match (ch.spring_k, ch.permeability_floor, ch.spring_p) {
                (Some(k), Some(f), Some(p)) => say!(
                    "spring_k = {k} kT/d^2, permeability_floor = {f}, spring_p = {p} ({}); \
                     back near 1 at Pe = {}: {} -> {}",
                    ch.how,
                    c.highest_pe,
                    ch.returns_near_one
                        .map_or("not measured", |b| if b { "yes" } else { "no" }),
                    report.display()
                ),
                _ => say!("no calibrated setting: {} -> {}", ch.how, report.display()),
            }
            0
        }
    }
}

/// The report options of `analyze`: the extra analyses and the notes are read here, so a
/// missing or malformed one stops before any analysis runs.
fn report_options(args: &AnalyzeArgs) -> Result<pairdrag_campaign::analyze::ReportOptions, String> {
    use pairdrag_campaign::analyze::{ReportOptions, ANALYSIS_FILE};
    if !args.claims && (!args.with.is_empty() || args.notes.is_some()) {
        return Err("--with and --notes need --claims".into());
    }
    if args.report_name.is_empty()
        || args.report_name.contains('/')
        || args.report_name == "."
        || args.report_name == ".."
    {
        return Err(format!(
            "--report-name must be a plain file name, got {:?}",
            args.report_name
        ));
    }
    let mut opts = ReportOptions {
        report_file: args.report_name.clone(),
        claims: None,
        write_digests: args.digests,
    };
    if args.claims {
        let mut extra = Vec::new();
        for dir in &args.with {
            let path = dir.join(ANALYSIS_FILE);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("--with {}: {e}", path.display()))?;
            extra.push(
                serde_json::from_str(&text)
                    .map_err(|e| format!("--with {}: not valid JSON: {e}", path.display()))?,
            );
        }
        let notes = match &args.notes {
            None => Default::default(),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .map_err(|e| format!("--notes {}: {e}", p.display()))?;
                toml::from_str(&text).map_err(|e| format!("--notes {}: {e}", p.display()))?
            }
        };
        opts.claims = Some((extra, notes));
    }
    Ok(opts)
}

fn park_command(dir: &Path) -> i32 {
    use pairdrag_campaign::analyze::legs::{park, Parked};
    use pairdrag_campaign::analyze::AnalyzeOptions;
    use pairdrag_campaign::campaign::{run_state, RunState};
    let opts = AnalyzeOptions::default();
    let outcomes = if dir.join("manifest.json").exists() {
        match pairdrag_campaign::campaign::park_campaign(dir, &opts) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("error: {e}");
                return e.exit_code();
            }
        }
    } else if dir.join("run.json").exists() {
        // no campaign lock to hold: a run folder alone must have stopped writing progress
        if run_state(dir).0 == RunState::Running {
            eprintln!(
                "error: {}: its progress.json is fresh, so it may be running; stop it and try \
                 again in two minutes",
                dir.display()
            );
            return 2;
        }
        vec![(dir.display().to_string(), park(dir, &opts))]
    } else {
        eprintln!(
            "error: {}: neither a campaign folder (manifest.json) nor a run folder (run.json)",
            dir.display()
        );
        return 2;
    };
    let (mut parked, mut code) = (0, 0);
    for (id, outcome) in outcomes {
        match outcome {
            Ok(Parked::Leg { from, to, samples }) => {
                say!("{id}: segments {from}..{to} parked ({samples} production samples)");
                parked += 1;
            }
            Ok(Parked::Nothing) => {}
            Err(e) => {
                eprintln!("error: {id}: {e}");
                code = code.max(e.exit_code());
            }
        }
    }
    say!("parked: {parked} runs");
    code
}

fn analyze_command(args: AnalyzeArgs) -> i32 {
    use pairdrag_campaign::analyze::{analyze_with, AnalyzeOptions};
    for (name, v) in [
        ("--high-force", args.high_force),
        ("--history-window", args.history_window),
    ] {
        if !(v.is_finite() && v > 0.0) {
            eprintln!("error: {name} must be a positive number, got {v}");
            return 2;
        }
    }
    let opts = AnalyzeOptions {
        high_force: args.high_force,
        history_window: args.history_window,
        ..AnalyzeOptions::default()
    };
    let report_opts = match report_options(&args) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start threads: {e}");
            return 1;
        }
    };
    match pool.install(|| analyze_with(&args.dir, args.out.as_deref(), &opts, &report_opts)) {
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Ok(a) => {
            let out = args.out.as_deref().unwrap_or(&args.dir);
            say!(
                "{}: {} runs, {} grid points, {} bond rows in {:.1} s ({:.2e} rows/s) -> {}",
                args.dir.display(),
                a.runs.len(),
                a.points.len(),
                a.bond_rows,
                a.wall_seconds,
                a.bond_rows_per_second,
                out.join(&args.report_name).display()
            );
            for s in &a.skipped {
                say!("skipped {}: {}", s.id, s.reason);
            }
            for f in &a.failed {
                eprintln!("error: {}: {}", f.id, f.reason);
            }
            if a.failed.is_empty() {
                0
            } else {
                1
            }
        }
    }
}

/// Writes `text` to stdout; 0, or 1 with the error printed. A reader that has gone
/// (`pairdrag status DIR | head`) is not an error: the rest is dropped, where `println!` would
/// panic on the closed pipe.
fn print_stdout(text: &str) -> i32 {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => 0,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: cannot write to stdout: {e}");
            1
        }
    }
}

fn status_command(dir: PathBuf) -> i32 {
    match campaign_status(&dir) {
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Ok(m) => {
            // the dry-run estimates of runs with no measured rate yet (from the folder's copy
            // of the campaign file, with the solver choice a started run keeps; without the
            // copy those runs get no estimate)
            let estimates: HashMap<usize, f64> = Campaign::load(&dir.join(CAMPAIGN_COPY))
                .map(|c| {
                    c.runs()
                        .iter()
                        .map(|s| {
                            let mut s = s.clone();
                            s.config = config_for_folder(&s.config, &dir.join(&s.folder));
                            (s.index, Campaign::estimated_cost(&s))
                        })
                        .collect()
                })
                .unwrap_or_default();
            let mut table = String::new();
            let _ = writeln!(
                table,
                "{:<12} {:>14} {:>9} {:>8}  run",
                "status", "strain", "s/strain", "h left"
            );
            let mut counts: HashMap<&str, usize> = HashMap::new();
            let (mut measured, mut estimated) = ((0usize, 0.0f64), (0usize, 0.0f64));
            for e in &m.runs {
                *counts.entry(e.status.as_str()).or_default() += 1;
                let open = matches!(
                    e.status,
                    RunState::Running | RunState::Interrupted | RunState::Pending
                );
                let left = (e.strain_target - e.strain).max(0.0);
                let hours = match (open, e.seconds_per_strain, estimates.get(&e.index)) {
                    (true, Some(rate), _) => {
                        let h = left * rate / 3600.0;
                        measured = (measured.0 + 1, measured.1 + h);
                        format!("{h:.2}")
                    }
                    (true, None, Some(cost)) => {
                        let h = cost * left / e.strain_target.max(f64::MIN_POSITIVE) / 3600.0;
                        estimated = (estimated.0 + 1, estimated.1 + h);
                        format!("{h:.2}*")
                    }
                    _ => String::new(),
                };
                let rate = e
                    .seconds_per_strain
                    .filter(|_| open)
                    .map_or_else(String::new, |r| format!("{r:.1}"));
                let _ = writeln!(
                    table,
                    "{:<12} {:>6.2}/{:<7} {rate:>9} {hours:>8}  {}{}",
                    e.status.as_str(),
                    e.strain,
                    e.strain_target,
                    e.id,
                    e.error
                        .as_deref()
                        .map(|m| format!("  ({m})"))
                        .unwrap_or_default()
                );
            }
            let order = ["done", "running", "interrupted", "failed", "pending"];
            let summary: Vec<String> = order
                .iter()
                .map(|k| format!("{} {k}", counts.get(k).copied().unwrap_or(0)))
                .collect();
            let _ = writeln!(
                table,
                "{}: {} runs: {}",
                m.campaign,
                m.runs.len(),
                summary.join(", ")
            );
            if measured.0 + estimated.0 > 0 {
                let _ = writeln!(
                    table,
                    "about {:.1} core-hours left: {} runs at their recent rate (s/strain, the \
                     last ~10 min of the process that ran them), {} by the dry-run estimate (*)",
                    measured.1 + estimated.1,
                    measured.0,
                    estimated.0
                );
            }
            print_stdout(&table).max(i32::from(counts.contains_key("failed")))
        }
    }
}

fn slurm_command(args: SlurmArgs) -> i32 {
    let SlurmArgs {
        file,
        tasks,
        out,
        results,
        jobs,
        threads_per_run,
        only,
    } = args;
    let campaign = match load_campaign(&file) {
        Ok(c) => c,
        Err(code) => return code,
    };
    if tasks == 0 || jobs == 0 || threads_per_run == 0 {
        eprintln!("error: --tasks, --jobs and --threads-per-run must be at least 1");
        return 2;
    }
    let only = match checked_selection(only, &campaign, &file) {
        Ok(o) => o,
        Err(code) => return code,
    };
    // a task past the last run would have nothing to do (with --only it would exit 2); the
    // grid is a full product, so terms that each match (checked) select at least one run
    let selected = only.runs_of_shard(&campaign, Shard::ALL).len();
    if tasks > selected {
        eprintln!(
            "error: {}: --tasks {tasks} is more than the {selected} runs to share out; use --tasks {selected} or fewer",
            file.display()
        );
        return 2;
    }
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let binary = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("pairdrag"));
    // Slurm opens the --output file before the script runs, so its folder must exist now
    let logs = abs(&results).join(campaign.name()).join("slurm");
    if let Err(e) = std::fs::create_dir_all(&logs) {
        eprintln!(
            "error: {}: cannot create the log folder: {e}",
            logs.display()
        );
        return 2;
    }
    let script = slurm_script(
        &campaign,
        &abs(&file),
        &abs(&results),
        tasks,
        jobs,
        threads_per_run,
        &only,
        &binary,
    );
    match out {
        None => print_stdout(&script),
        Some(path) => match std::fs::write(&path, script) {
            Ok(()) => {
                eprintln!(
                    "wrote {} (submit with: sbatch {})",
                    path.display(),
                    path.display()
                );
                0
            }
            Err(e) => {
                eprintln!("error: {}: {e}", path.display());
                2
            }
        },
    }
}

/// Progress: an indicatif bar on a terminal, plain lines every ~10 s otherwise.
struct Progress {
    total: f64,
    bar: Option<ProgressBar>,
    last_line: Instant,
    start: Instant,
}

impl Progress {
    fn new(total: f64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(1000);
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:40} strain {msg} [{elapsed_precise} < {eta_precise}]",
                )
                .expect("template"),
            );
            b
        });
        Progress {
            total,
            bar,
            last_line: Instant::now(),
            start: Instant::now(),
        }
    }
}

impl Observer for Progress {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        let frac = (s.strain / self.total).clamp(0.0, 1.0);
        let msg = format!(
            "{:.3}/{} visc {:.3} step {} cg {:.0}",
            s.strain,
            self.total,
            s.viscosity(),
            s.step,
            s.solver_iterations
        );
        if let Some(b) = &self.bar {
            b.set_position((frac * 1000.0) as u64);
            b.set_message(msg);
        } else if self.last_line.elapsed() > Duration::from_secs(10) {
            eprintln!(
                "[{:>7.1} s] strain {msg}",
                self.start.elapsed().as_secs_f64()
            );
            self.last_line = Instant::now();
        }
        Ok(())
    }
}

fn main() {
    let cli = Cli::parse();
    let code = match cli.command {
        Command::Run {
            config,
            out,
            threads,
            resume,
        } => run_command(&config, &out, threads, resume),
        Command::Campaign(args) => campaign_command(args),
        Command::Status { dir } => status_command(dir),
        Command::Slurm(args) => slurm_command(args),
        Command::Analyze(args) => analyze_command(args),
        Command::Park { dir } => park_command(&dir),
        Command::Calibrate {
            dirs,
            out,
            target_pe,
            notes,
        } => calibrate_command(&dirs, &out, target_pe, notes.as_deref()),
    };
    std::process::exit(code);
}
