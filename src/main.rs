//! `pairdrag`: command-line front end. Thin: parse, call the library, print, exit codes
//! (0 success, 1 a failed run, 2 bad input; a campaign stopped by SIGTERM or SIGINT exits
//! with 128 + the signal's number, 143 or 130, as a shell reports a process killed by it).
//! Every command returns its outcome; [`main`] prints a failure once and exits with its code.
//! The commands and flags are described in docs/cli.md.

mod campaign_commands;
mod cli;
mod display;
mod failure;
mod logging;
mod report_commands;
mod signals;
mod stdout;

use campaign_commands::{campaign_command, run_command, slurm_command, status_command};
use clap::Parser;
use cli::{Cli, Command};
use report_commands::{analyze_command, calibrate_command, export_command, park_command};

fn main() {
    let cli = Cli::parse();
    logging::init(cli.verbose, cli.quiet);
    let outcome = match cli.command {
        Command::Run {
            config,
            out,
            threads,
            resume,
            ignore_memory_limit,
        } => run_command(&config, &out, threads, resume, ignore_memory_limit),
        Command::Campaign(args) => campaign_command(args),
        Command::Status { dir } => status_command(&dir),
        Command::Slurm(args) => slurm_command(args),
        Command::Analyze(args) => analyze_command(args),
        Command::Park { dir } => park_command(&dir),
        Command::Export(args) => export_command(args),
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
