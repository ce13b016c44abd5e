//! `pairdrag`: command-line front end. Thin: parse, call the library, print, exit codes
//! (0 success, 1 a failed run, 2 bad input; a campaign stopped by SIGTERM or SIGINT exits
//! with 128 + the signal's number, 143 or 130, as a shell reports a process killed by it).
//! Every command returns its outcome; [`main`] prints a failure once and exits with its code.
//! The commands and flags are described in docs/cli.md.

mod cli;
mod display;
mod failure;

use clap::Parser;
use cli::{AnalyzeArgs, CampaignArgs, Cli, Command, SlurmArgs};
use display::{CampaignDisplay, RunDisplay};
use failure::Failure;
use pairdrag_campaign::campaign::{
    default_jobs, prepare_folder, run_campaign, run_state, slurm_script, CampaignOptions, RunState,
};
use pairdrag_campaign::run::StopFlag;
use pairdrag_campaign::select::{OnlyTerm, RunSelection};
use pairdrag_campaign::spec::{Campaign, Shard};
use pairdrag_campaign::status::{dry_run_table, status_table};
use pairdrag_campaign::{load_config, run_point, RunOptions, RunOutcome};
use pairdrag_report::calibrate::calibrate_and_write;
use pairdrag_report::legs::{park, park_campaign, Parked};
use pairdrag_report::{analyze_with, AnalyzeOptions, ReportOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// `println!` that treats a closed stdout (`pairdrag … | head`, or a `tee` killed by the same
/// Ctrl-C) as the end of output instead of panicking: the messages are informational, the
/// exit code stays the command's.
macro_rules! say {
    ($($arg:tt)*) => {{
        let _ = print_stdout(&format!("{}\n", format_args!($($arg)*)));
    }};
}

/// What a command ends with when it did not fail: its exit code (0; 1 when some runs of a
/// campaign or analysis failed, listed already; 128 + the signal that stopped it).
type Outcome = Result<i32, Failure>;

/// The `--only` selection of `file`'s campaign; a term that selects nothing is bad input
/// (`RunSelection::check`).
fn checked_selection(
    terms: Vec<OnlyTerm>,
    campaign: &Campaign,
    file: &Path,
) -> Result<RunSelection, Failure> {
    let only = RunSelection::new(terms);
    only.check(campaign)
        .map_err(|e| Failure::bad_input(format!("{}: {e}", file.display())))?;
    Ok(only)
}

fn campaign_command(args: CampaignArgs) -> Outcome {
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
    let campaign = Campaign::load(&file)?;
    let only = checked_selection(only, &campaign, &file)?;
    let jobs = jobs.unwrap_or_else(|| default_jobs(threads_per_run));
    let mine = only.runs_of_shard(&campaign, shard);
    if !only.is_all() && mine.is_empty() {
        return Err(Failure::bad_input(format!(
            "{}: --only {only} selects no run of shard {shard}",
            file.display()
        )));
    }
    if dry_run {
        let table = dry_run_table(&campaign, &mine, &only, shard, jobs, threads_per_run);
        return print_stdout(&table);
    }
    let text = std::fs::read_to_string(&file)
        .map_err(|e| Failure::bad_input(format!("{}: {e}", file.display())))?;
    let dir = prepare_folder(&campaign, &text, &out)?;
    let (stop, signal) = stop_on_signals()?;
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
    let r = run_campaign(&campaign, &dir, &opts, &display)?;
    display.finish();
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
            "stopped by signal {signal}: {} runs checkpointed and stopped; the same command \
             resumes them",
            r.stopped
        );
        return Ok(128 + signal as i32);
    }
    Ok(i32::from(!r.failed.is_empty()))
}

/// `pairdrag run`: one state point. SIGTERM / SIGINT checkpoint it at its next sample and exit
/// 128 + the signal's number; `--resume` continues it from there, bit-identical to an
/// uninterrupted run (as a campaign resumes its runs).
fn run_command(config: &Path, out: &Path, threads: usize, resume: bool) -> Outcome {
    let cfg = load_config(config)?;
    let (stop, signal) = stop_on_signals()?;
    if resume && !out.join("run.json").exists() {
        eprintln!(
            "note: {}: no run to resume there; starting it",
            out.display()
        );
    }
    let mut display = RunDisplay::new(cfg.run.strain);
    let opts = RunOptions {
        threads,
        resume,
        stop: Some(stop),
        ..RunOptions::default()
    };
    let result = run_point(&cfg, out, &opts, &mut display);
    display.finish();
    match result? {
        RunOutcome::AlreadyDone => {
            say!("{}: already done; nothing to do", out.display());
            Ok(0)
        }
        RunOutcome::Stopped { strain } => {
            let signal = signal.load(Ordering::SeqCst);
            say!(
                "{}: stopped by signal {signal} at strain {strain:.4} and checkpointed; \
                 `pairdrag run {} --out {} --resume` continues it",
                out.display(),
                config.display(),
                out.display()
            );
            Ok(128 + signal as i32)
        }
        RunOutcome::Finished(s) => {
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
            Ok(0)
        }
    }
}

/// SIGTERM (a Slurm time limit, `kill`) and SIGINT (Ctrl-C) ask a campaign (or `run`) to
/// stop: every running run checkpoints at its next sample and returns, and no other run
/// starts. A second signal ends the process at once. Returns the stop flag and the number of
/// the signal that set it (0 while none has).
fn stop_on_signals() -> Result<(StopFlag, Arc<AtomicUsize>), Failure> {
    install_stop_handlers()
        .map_err(|e| Failure::failed(format!("cannot install the SIGTERM/SIGINT handlers: {e}")))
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

fn calibrate_command(
    dirs: &[PathBuf],
    out: &Path,
    target_pe: f64,
    notes: Option<&Path>,
) -> Outcome {
    if !(target_pe.is_finite() && target_pe > 0.0) {
        return Err(Failure::bad_input(format!(
            "--target-pe must be a positive number, got {target_pe}"
        )));
    }
    let notes = notes
        .map(std::fs::read_to_string)
        .transpose()
        .map_err(|e| Failure::bad_input(format!("--notes: {e}")))?;
    let c = calibrate_and_write(dirs, out, target_pe, notes.as_deref())?;
    let report = out.join("REPORT.md");
    let ch = &c.chosen;
    match (ch.spring_k, ch.permeability_floor, ch.spring_p) {
        (Some(k), Some(f), Some(p)) => say!(
            "spring_k = {k} kT/d^2, permeability_floor = {f}, spring_p = {p} ({}); back near 1 \
             at Pe = {}: {} -> {}",
            ch.how,
            c.highest_pe,
            ch.returns_near_one
                .map_or("not measured", |b| if b { "yes" } else { "no" }),
            report.display()
        ),
        _ => say!("no calibrated setting: {} -> {}", ch.how, report.display()),
    }
    Ok(0)
}

/// The report options of `analyze`: the extra analyses and the notes are read here, so a
/// missing or malformed one stops before any analysis runs.
fn report_options(args: &AnalyzeArgs) -> Result<ReportOptions, Failure> {
    let bad = Failure::bad_input;
    if !args.claims && (!args.with.is_empty() || args.notes.is_some()) {
        return Err(bad("--with and --notes need --claims".to_string()));
    }
    if args.report_name.is_empty()
        || args.report_name.contains('/')
        || args.report_name == "."
        || args.report_name == ".."
    {
        return Err(bad(format!(
            "--report-name must be a plain file name, got {:?}",
            args.report_name
        )));
    }
    let mut opts = ReportOptions {
        report_file: args.report_name.clone(),
        claims: None,
        write_digests: args.digests,
    };
    if args.claims {
        opts.claims = Some(ReportOptions::read_claims(
            &args.with,
            args.notes.as_deref(),
        )?);
    }
    Ok(opts)
}

fn park_command(dir: &Path) -> Outcome {
    let opts = AnalyzeOptions::default();
    let outcomes = if dir.join("manifest.json").exists() {
        park_campaign(dir, &opts)?
    } else if dir.join("run.json").exists() {
        // no campaign lock to hold: a run folder alone must have stopped writing progress
        if run_state(dir).0 == RunState::Running {
            return Err(Failure::bad_input(format!(
                "{}: its progress.json is fresh, so it may be running; stop it and try again \
                 in two minutes",
                dir.display()
            )));
        }
        vec![(dir.display().to_string(), park(dir, &opts))]
    } else {
        return Err(Failure::bad_input(format!(
            "{}: neither a campaign folder (manifest.json) nor a run folder (run.json)",
            dir.display()
        )));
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
    Ok(code)
}

fn analyze_command(args: AnalyzeArgs) -> Outcome {
    for (name, v) in [
        ("--high-force", args.high_force),
        ("--history-window", args.history_window),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Failure::bad_input(format!(
                "{name} must be a positive number, got {v}"
            )));
        }
    }
    let opts = AnalyzeOptions {
        high_force: args.high_force,
        history_window: args.history_window,
        ..AnalyzeOptions::default()
    };
    let report_opts = report_options(&args)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| Failure::failed(format!("cannot start threads: {e}")))?;
    let a = pool.install(|| analyze_with(&args.dir, args.out.as_deref(), &opts, &report_opts))?;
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
    Ok(i32::from(!a.failed.is_empty()))
}

/// Writes `text` to stdout. A reader that has gone (`pairdrag status DIR | head`) is not an
/// error: the rest is dropped, where `println!` would panic on the closed pipe.
fn print_stdout(text: &str) -> Outcome {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(0),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(0),
        Err(e) => Err(Failure::failed(format!("cannot write to stdout: {e}"))),
    }
}

fn status_command(dir: &Path) -> Outcome {
    let t = status_table(dir)?;
    Ok(print_stdout(&t.text)?.max(i32::from(t.any_failed)))
}

fn slurm_command(args: SlurmArgs) -> Outcome {
    let SlurmArgs {
        file,
        tasks,
        out,
        results,
        jobs,
        threads_per_run,
        only,
    } = args;
    let campaign = Campaign::load(&file)?;
    if tasks == 0 || jobs == 0 || threads_per_run == 0 {
        return Err(Failure::bad_input(
            "--tasks, --jobs and --threads-per-run must be at least 1",
        ));
    }
    let only = checked_selection(only, &campaign, &file)?;
    // an array element past the last run would have nothing to do (with --only it would exit
    // 2); the grid is a full product, so terms that each match (checked) select a run
    let selected = only.runs_of_shard(&campaign, Shard::ALL).len();
    if tasks > selected {
        return Err(Failure::bad_input(format!(
            "{}: --tasks {tasks} is more than the {selected} runs to share out; use --tasks {selected} or fewer",
            file.display()
        )));
    }
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let binary = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("pairdrag"));
    // Slurm opens the --output file before the script runs, so its folder must exist now
    let logs = abs(&results).join(campaign.name()).join("slurm");
    std::fs::create_dir_all(&logs).map_err(|e| {
        Failure::bad_input(format!(
            "{}: cannot create the log folder: {e}",
            logs.display()
        ))
    })?;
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
        Some(path) => {
            std::fs::write(&path, script)
                .map_err(|e| Failure::bad_input(format!("{}: {e}", path.display())))?;
            eprintln!(
                "wrote {} (submit with: sbatch {})",
                path.display(),
                path.display()
            );
            Ok(0)
        }
    }
}

fn main() {
    let cli = Cli::parse();
    let outcome = match cli.command {
        Command::Run {
            config,
            out,
            threads,
            resume,
        } => run_command(&config, &out, threads, resume),
        Command::Campaign(args) => campaign_command(args),
        Command::Status { dir } => status_command(&dir),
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
    let code = outcome.unwrap_or_else(|f| {
        eprintln!("error: {}", f.message);
        f.code
    });
    std::process::exit(code);
}
