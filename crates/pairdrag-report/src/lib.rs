//! # pairdrag-report
//!
//! Results of many runs. `pairdrag analyze DIR`: the paper's measurements from a run folder or a campaign folder
//! (docs/model.md §7.4, §8), written as `analysis.json`, `report.md` and figures (PNG and SVG).
//!
//! Runs are streamed one sample at a time ([`run::analyze_run`]); the replicas of a grid point
//! are merged (histograms, S(q) maps, cluster statistics) and their scalars averaged with the
//! standard error of the replica mean. Grid points are processed in parallel, each holding one
//! run's accumulators at a time, so memory does not grow with the campaign.
//!
//! The crate reads run folders (Parquet files, or the digests of reduced and parked runs) and
//! never drives a run: [`pipeline`] orchestrates, [`run`] accumulates one run, [`results`]
//! holds the merged measurements, [`digest`] and [`legs`] store them for runs whose Parquet
//! files are gone, [`figures`] and [`report`] render, [`claims`] sets the paper's claims beside
//! ours (the claims and their criteria are data, `claims/melrose2000.toml`), [`calibrate`]
//! fits the coat spring from analysed calibration campaigns, and [`export`] writes a run's
//! frames as a trajectory for OVITO, VMD and ASE.

pub mod analysis;
pub mod calibrate;
pub mod claims;
pub mod digest;
pub mod error;
pub mod export;
pub mod figures;
mod foreign;
pub mod labels;
pub mod legs;
pub mod options;
pub mod pipeline;
pub mod report;
pub mod results;
pub mod run;

pub use analysis::{Analysis, PointEntry, RunEntry, ANALYSIS_FILE, CLAIMS_FILE, FIGURES_DIR};
pub use error::AnalyzeError;
pub use options::AnalyzeOptions;
pub use pipeline::{analyze, analyze_with, analyze_with_progress, AnalyzeProgress, ReportOptions};
