//! `pairdrag`: command-line front end. Thin: parse, call the library, print, exit codes
//! (0 success, 1 a failed run, 2 bad input).

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use pairdrag_campaign::{load_config, run_point, RunOptions, RunOutcome};
use pairdrag_core::{Observer, ObserverError, Sample};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};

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
        /// Output folder (created; must be absent or empty).
        #[arg(long)]
        out: PathBuf,
        /// Threads for this run (default: all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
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
        } => match load_config(&config) {
            Err(e) => {
                eprintln!("error: {e}");
                e.exit_code()
            }
            Ok(cfg) => {
                let mut progress = Progress::new(cfg.run.strain);
                let opts = RunOptions {
                    threads,
                    ..RunOptions::default()
                };
                let result = run_point(&cfg, &out, &opts, &mut progress);
                if let Some(b) = &progress.bar {
                    b.finish_and_clear();
                }
                match result {
                    Ok(RunOutcome::AlreadyDone) => 0,
                    Ok(RunOutcome::Finished(s)) => {
                        println!(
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
        },
    };
    std::process::exit(code);
}
