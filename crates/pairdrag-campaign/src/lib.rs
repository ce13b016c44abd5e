//! # pairdrag-campaign
//!
//! The runner. [`run::run_point`] takes one run config to a finished run folder (run.json, the
//! Parquet files, summary.json, DONE); [`spec`] reads campaign files and expands their grids,
//! [`select`] picks runs by `--only` terms, and [`campaign`] schedules the runs of a campaign
//! (replicas, shards, resume, status), with [`slurm`] writing its job-array script. It never
//! analyses what a run measured: that is the report crate's.

pub mod campaign;
pub mod cost;
pub mod progress;
pub mod run;
pub mod select;
pub mod slurm;
pub mod spec;
pub mod status;

pub use run::{load_config, run_point, RunError, RunOptions, RunOutcome, RunSummary};
