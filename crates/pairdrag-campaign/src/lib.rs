//! # pairdrag-campaign
//!
//! Runs state points. [`run::run_point`] takes one run config to a finished run folder
//! (run.json, the Parquet files, summary.json, DONE); the campaign scheduler (grids, replicas,
//! shards, `--only` selections, resume) builds on it.

pub mod analyze;
pub mod calibrate;
pub mod campaign;
pub mod run;
pub mod select;
pub mod spec;

pub use run::{load_config, run_point, RunError, RunOptions, RunOutcome, RunSummary};
