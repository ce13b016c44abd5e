//! The commands that read what runs wrote: `analyze`, `park`, `export`, `calibrate`.

use crate::cli::{AnalyzeArgs, ExportArgs, ExportFormat};
use crate::failure::{Failure, Outcome};
use crate::stdout::say;
use pairdrag_campaign::campaign::{run_state, RunState};
use pairdrag_report::calibrate::calibrate_and_write;
use pairdrag_report::export::{export_run, TrajectoryFormat};
use pairdrag_report::legs::{park, park_campaign, Parked};
use pairdrag_report::{analyze_with_progress, AnalyzeOptions, ReportOptions};
use std::path::{Path, PathBuf};

/// `pairdrag analyze`: the analysis and report of a campaign or run folder.
pub(crate) fn analyze_command(args: AnalyzeArgs) -> Outcome {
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
    crate::campaign_commands::check_threads("--threads", args.threads, true)?;
    let report_opts = report_options(&args)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| Failure::failed(format!("cannot start threads: {e}")))?;
    let display = crate::display::AnalyzeDisplay::new();
    let analysed = pool.install(|| {
        analyze_with_progress(
            &args.dir,
            args.out.as_deref(),
            &opts,
            &report_opts,
            &display,
        )
    });
    display.finish();
    let a = analysed?;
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

/// `pairdrag park`: the finished segments of a run, or of every run of a campaign, as legs.
pub(crate) fn park_command(dir: &Path) -> Outcome {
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

/// `pairdrag calibrate`: the coat calibration of analysed campaigns, into `out`.
pub(crate) fn calibrate_command(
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

/// `pairdrag export`: a run's frames as an extended-XYZ or LAMMPS trajectory.
pub(crate) fn export_command(args: ExportArgs) -> Outcome {
    if args.every == 0 {
        return Err(Failure::bad_input("--every must be at least 1"));
    }
    let format = match args.format {
        ExportFormat::Xyz => TrajectoryFormat::Xyz,
        ExportFormat::Lammps => TrajectoryFormat::Lammps,
    };
    let written = export_run(&args.dir, format, args.every, args.out.as_deref())?;
    say!(
        "wrote {} ({} frames, {} with contact numbers and particle stresses)",
        written.path.display(),
        written.frames,
        written.frames_with_bonds
    );
    Ok(0)
}
