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

mod error;
mod folder;
mod point;
mod record;
mod start;

pub use error::RunError;
pub(crate) use point::stop_requested;
pub use point::{
    auto_threads, check_memory, machine_memory_bytes, memory_estimate_bytes, run_point, RunOptions,
    RunOutcome, StopFlag,
};
pub use record::{pe_convention_name, peak_rss_mb, RunSummary};
pub use start::resolve_start;

use pairdrag_core::config::RunConfig;
use std::path::Path;

/// Reads and validates a run config. Relative `system.init` and `system.start_from` paths are
/// resolved against the config file's folder; a `start_from` run's N and box are those of its
/// source ([`resolve_start`]).
pub fn load_config(path: &Path) -> Result<RunConfig, RunError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| RunError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
    let mut cfg = RunConfig::from_toml(&text)
        .map_err(|e| RunError::BadInput(format!("{}: {e}", path.display())))?;
    resolve_paths(&mut cfg, path.parent().unwrap_or(Path::new(".")));
    let at = |e: &dyn std::fmt::Display| RunError::BadInput(format!("{}: {e}", path.display()));
    cfg.validate().map_err(|e| at(&e))?;
    resolve_start(&mut cfg).map_err(|e| at(&e))?;
    if let (Some(init), Some(lengths)) = (&cfg.system.init, cfg.system.box_lengths) {
        use pairdrag_core::init::{read_positions_csv, InitError};
        let (pos, _) = read_positions_csv(Path::new(init), lengths).map_err(|e| match e {
            // these name the file already
            InitError::Csv { .. } | InitError::Io { .. } => at(&e),
            other => at(&format!("system.init = {init}: {other}")),
        })?;
        cfg.system.n = pairdrag_core::config::n_of_file(&cfg, pos.len()).map_err(|e| at(&e))?;
    }
    Ok(cfg)
}

/// Resolves relative `system.init` and `system.start_from` paths against `dir`.
pub fn resolve_paths(cfg: &mut RunConfig, dir: &Path) {
    for file in [&mut cfg.system.init, &mut cfg.system.start_from]
        .into_iter()
        .flatten()
    {
        *file = resolve_path(dir, file);
    }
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
