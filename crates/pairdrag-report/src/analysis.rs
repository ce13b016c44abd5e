//! `analysis.json`: what one analysis of a run or campaign folder found, per run and per grid
//! point, and the names of the files an analysis writes. It reads back into these types
//! ([`Analysis::read`]): the claims and the calibration read the analyses of other campaigns.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::foreign::null_as_nan;
use crate::options::AnalyzeOptions;
use crate::results::{Estimate, Results};
use crate::AnalyzeError;

/// Scalars and counts of one run.
#[derive(Clone, Debug, Serialize, Deserialize)]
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
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub from_digest: bool,
}

/// A grid point: its replicas merged.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PointEntry {
    pub grid_point: Vec<(String, String)>,
    pub phi: f64,
    /// The imposed Pe; for a stress-controlled point the mean over its replicas of each run's
    /// mean realised rate ⟨γ̇τ_a⟩ (production window).
    pub pe: f64,
    /// The imposed shear stress σxy (kT/d³) of a stress-controlled point (absent under rate
    /// control).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_stress: Option<f64>,
    /// The runs carry the tangential lubrication modes (absent when false).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shear_modes: bool,
    pub n: usize,
    pub replicas: usize,
    pub runs: Vec<String>,
    pub results: Results,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Skipped {
    pub id: String,
    pub reason: String,
}

/// `analysis.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Analysis {
    pub source: PathBuf,
    pub campaign: Option<String>,
    pub options: AnalyzeOptions,
    /// Bond rows of every analysed run (for a run merged from its digest, as counted when the
    /// digest was written).
    pub bond_rows: u64,
    #[serde(deserialize_with = "null_as_nan")]
    pub wall_seconds: f64,
    /// Rows read from Parquet files in this analysis per wall second (digests left out).
    #[serde(deserialize_with = "null_as_nan")]
    pub bond_rows_per_second: f64,
    pub points: Vec<PointEntry>,
    pub runs: Vec<RunEntry>,
    /// Unfinished runs (no DONE).
    pub skipped: Vec<Skipped>,
    /// Runs whose analysis failed (the others are still analysed; the command exits 1).
    pub failed: Vec<Skipped>,
}

impl Analysis {
    /// Reads an analysis.json back.
    pub fn read(path: &Path) -> Result<Analysis, AnalyzeError> {
        let text =
            std::fs::read_to_string(path).map_err(|e| AnalyzeError::input(path, e.to_string()))?;
        serde_json::from_str(&text)
            .map_err(|e| AnalyzeError::input(path, format!("not an analysis.json: {e}")))
    }
}

pub const ANALYSIS_FILE: &str = "analysis.json";
pub const REPORT_FILE: &str = "report.md";
pub const CLAIMS_FILE: &str = "claims.json";
pub const FIGURES_DIR: &str = "figures";

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn committed(campaign: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../results/reports/melrose2000")
            .join(campaign)
            .join(ANALYSIS_FILE)
    }

    /// Serialize → deserialize → serialize gives the same text.
    fn round_trips(text: &str) {
        let a: Analysis = serde_json::from_str(text).unwrap();
        let again = serde_json::to_string_pretty(&a).unwrap();
        let b: Analysis = serde_json::from_str(&again).unwrap();
        assert_eq!(serde_json::to_string_pretty(&b).unwrap(), again);
        // and what was read writes back byte for byte (as pairdrag_io::write_json_atomic
        // writes it)
        assert_eq!(format!("{again}\n"), text);
    }

    #[test]
    fn a_committed_analysis_reads_back_into_the_types() {
        let path = committed("shear-modes");
        let a = Analysis::read(&path).unwrap();
        assert_eq!(a.campaign.as_deref(), Some("shear-modes"));
        assert!(!a.points.is_empty());
        assert!(a.points.iter().all(|p| p.shear_modes));
        assert!(a.points[0].results.scalars.contains_key("viscosity"));
        round_trips(&std::fs::read_to_string(&path).unwrap());
    }

    #[test]
    fn every_committed_analysis_round_trips() {
        for c in [
            "",
            "dt-check",
            "hard-sphere-control",
            "shear-modes",
            "size-convergence",
        ] {
            round_trips(&std::fs::read_to_string(committed(c)).unwrap());
        }
    }

    #[test]
    fn not_an_analysis_is_a_typed_input_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(ANALYSIS_FILE);
        std::fs::write(&path, r#"{"points": []}"#).unwrap();
        let e = Analysis::read(&path).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("not an analysis.json"), "{e}");
    }
}
