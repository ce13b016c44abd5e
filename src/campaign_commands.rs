//! The commands that run simulations or look at campaigns: `run`, `campaign`, `status`,
//! `slurm`.

use crate::cli::{CampaignArgs, SlurmArgs};
use crate::display::{CampaignDisplay, RunDisplay};
use crate::failure::{Failure, Outcome};
use crate::signals::stop_on_signals;
use crate::stdout::{print_stdout, say};
use pairdrag_campaign::campaign::{
    default_jobs, prepare_folder, run_campaign, slurm_script, CampaignOptions,
};
use pairdrag_campaign::select::{OnlyTerm, RunSelection};
use pairdrag_campaign::spec::{Campaign, Shard};
use pairdrag_campaign::status::{dry_run_table, status_table};
use pairdrag_campaign::{load_config, run_point, RunOptions, RunOutcome};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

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

/// Refuses a thread or job count above 4 per core of this machine (and 0 unless it means
/// "automatic"), naming the flag: more only oversubscribes the cores.
pub(crate) fn check_threads(flag: &str, value: usize, zero_is_auto: bool) -> Result<(), Failure> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let most = 4 * cores;
    if value == 0 && !zero_is_auto {
        return Err(Failure::bad_input(format!("{flag} must be at least 1")));
    }
    if value > most {
        return Err(Failure::bad_input(format!(
            "{flag} {value} is more than 4 per core ({cores} cores here, so at most {most})"
        )));
    }
    Ok(())
}

/// `pairdrag campaign`: the runs of a shard (or a dry-run table of them); SIGTERM / SIGINT
/// stop it with every running run checkpointed.
pub(crate) fn campaign_command(args: CampaignArgs) -> Outcome {
    let CampaignArgs {
        file,
        out,
        jobs,
        threads_per_run,
        shard,
        only,
        dry_run,
        checkpoint_every,
        ignore_memory_limit,
    } = args;
    if threads_per_run == 0 || jobs == Some(0) {
        return Err(Failure::bad_input(
            "--jobs and --threads-per-run must be at least 1",
        ));
    }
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
    // a dry run may plan for a bigger machine; this one runs here
    check_threads("--threads-per-run", threads_per_run, false)?;
    check_threads("--jobs", jobs, false)?;
    // before anything is written: one run too large for the machine refuses the campaign
    for spec in &mine {
        pairdrag_campaign::run::check_memory(spec.particles, ignore_memory_limit)
            .map_err(|e| Failure::bad_input(format!("{}: {}: {e}", file.display(), spec.id)))?;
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
        ignore_memory_limit,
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
pub(crate) fn run_command(
    config: &Path,
    out: &Path,
    threads: usize,
    resume: bool,
    ignore_memory_limit: bool,
) -> Outcome {
    check_threads("--threads", threads, true)?;
    let cfg = load_config(config)?;
    let (stop, signal) = stop_on_signals()?;
    if resume && !out.join("run.json").exists() {
        eprintln!(
            "note: {}: no run to resume there; starting it",
            out.display()
        );
    }
    let mut display = RunDisplay::new(cfg.run_length());
    let opts = RunOptions {
        threads,
        resume,
        stop: Some(stop),
        ignore_memory_limit,
        ..RunOptions::default()
    };
    let result = run_point(&cfg, out, &opts, &mut display);
    display.finish();
    match result? {
        RunOutcome::AlreadyDone => {
            say!("{}: already done; nothing to do", out.display());
            Ok(0)
        }
        RunOutcome::StoppedBeforeStart => {
            let signal = signal.load(Ordering::SeqCst);
            say!(
                "{}: stopped by signal {signal} during set-up; nothing was written",
                out.display()
            );
            Ok(128 + signal as i32)
        }
        RunOutcome::Stopped { strain, recovered } => {
            if let Some(note) = recovered {
                say!("{}: {note}", out.display());
            }
            let signal = signal.load(Ordering::SeqCst);
            let clock = if cfg.equilibrium() { "time" } else { "strain" };
            say!(
                "{}: stopped by signal {signal} at {clock} {strain:.4} and checkpointed; \
                 `pairdrag run {} --out {} --resume` continues it",
                out.display(),
                config.display(),
                out.display()
            );
            Ok(128 + signal as i32)
        }
        RunOutcome::Finished(s) => {
            if let Some(note) = &s.recovered {
                say!("{}: {note}", out.display());
            }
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

/// `pairdrag status`: the status table of a campaign folder.
pub(crate) fn status_command(dir: &Path) -> Outcome {
    let t = status_table(dir)?;
    Ok(print_stdout(&t.text)?.max(i32::from(t.any_failed)))
}

/// `pairdrag slurm`: an array job script for the campaign, printed or written to `--out`.
pub(crate) fn slurm_command(args: SlurmArgs) -> Outcome {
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
