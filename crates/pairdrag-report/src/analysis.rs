//! `analysis.json`: what one analysis of a run or campaign folder found, per run and per grid
//! point, and the names of the files an analysis writes.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use crate::options::AnalyzeOptions;
use crate::results::{Estimate, Results};

/// Scalars and counts of one run.
#[derive(Clone, Debug, Serialize)]
pub struct RunEntry {
    pub id: String,
    pub folder: PathBuf,
    pub replica: u32,
    pub bond_rows: u64,
    pub samples: u64,
    pub frames: u64,
    pub scalars: BTreeMap<String, Estimate>,
    /// This run alone: fits, histograms, S(q) map, clusters, deformation, stress history.
    pub results: Results,
    /// Merged from the run's digest, not read from its Parquet files (absent when false).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub from_digest: bool,
}

/// A grid point: its replicas merged.
#[derive(Clone, Debug, Serialize)]
pub struct PointEntry {
    pub grid_point: Vec<(String, String)>,
    pub phi: f64,
    /// The imposed Pe; for a stress-controlled point the mean over its replicas of each run's
    /// mean realised rate ⟨γ̇τ_a⟩ (production window).
    pub pe: f64,
    /// The imposed shear stress σxy (kT/d³) of a stress-controlled point (absent under rate
    /// control).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_stress: Option<f64>,
    /// The runs carry the tangential lubrication modes (absent when false).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub shear_modes: bool,
    pub n: usize,
    pub replicas: usize,
    pub runs: Vec<String>,
    pub results: Results,
}

#[derive(Clone, Debug, Serialize)]
pub struct Skipped {
    pub id: String,
    pub reason: String,
}

/// `analysis.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Analysis {
    pub source: PathBuf,
    pub campaign: Option<String>,
    pub options: AnalyzeOptions,
    /// Bond rows of every analysed run (for a run merged from its digest, as counted when the
    /// digest was written).
    pub bond_rows: u64,
    pub wall_seconds: f64,
    /// Rows read from Parquet files in this analysis per wall second (digests left out).
    pub bond_rows_per_second: f64,
    pub points: Vec<PointEntry>,
    pub runs: Vec<RunEntry>,
    /// Unfinished runs (no DONE).
    pub skipped: Vec<Skipped>,
    /// Runs whose analysis failed (the others are still analysed; the command exits 1).
    pub failed: Vec<Skipped>,
}

pub const ANALYSIS_FILE: &str = "analysis.json";
pub const REPORT_FILE: &str = "report.md";
pub const CLAIMS_FILE: &str = "claims.json";
pub const FIGURES_DIR: &str = "figures";
