//! A run's digest (`digest.json.gz` in its folder): everything the campaign analysis takes
//! from a finished run — its scalars with their batch-means errors, its mergeable
//! accumulators (full-resolution histograms, S(q) maps, cluster statistics), its metadata —
//! so that the run can be merged into a grid point without its Parquet files.
//!
//! Why: a run's bonds.parquet is hundreds of MB and is not committed; a digest is about half a
//! MB gzipped (516 KB for a 60-strain N = 500 run at Pe 1000). A folder holding `run.json`, `summary.json`, `DONE` and the digest (a *reduced*
//! run folder) analyses exactly like the full one: the report is rebuilt bit for bit from
//! digests on a machine that never had the bond files (docs/outputs.md, "Digests and
//! legs").
//!
//! A digest is valid only for the analysis that wrote it: it records [`DIGEST_VERSION`] and
//! the [`AnalyzeOptions`], and reading one written under other options or another version is
//! an error naming the run (re-analyse the full run folder to refresh it).

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::Path;

use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use serde::{Deserialize, Serialize};

use crate::results::{run_scalars, Estimate, Mergeable};
use crate::run::{RunAccumulator, RunMeta};
use crate::{AnalyzeError, AnalyzeOptions};

/// File name of a run's digest inside its run folder.
pub const DIGEST_FILE: &str = "digest.json.gz";

/// Bumped whenever what a run's analysis computes changes (an accumulator, a scalar's
/// definition), so that stale digests are refused rather than merged with new runs.
pub const DIGEST_VERSION: u32 = 1;

/// One finished run's analysis, as merged into its grid point.
#[derive(Serialize, Deserialize)]
pub struct RunDigest {
    /// [`DIGEST_VERSION`] of the analysis that wrote it.
    pub version: u32,
    /// The options it was analysed with.
    pub options: AnalyzeOptions,
    pub meta: RunMeta,
    pub bond_rows: u64,
    pub samples: u64,
    pub frames: u64,
    /// The run's scalars (`run_scalars`), before the fits of its histograms are added.
    pub scalars: BTreeMap<String, Estimate>,
    pub mergeable: Mergeable,
    /// A leg's (or a legged run's last part's) partial-stress accumulators: the per-sample
    /// sums of Table 1, so that joined legs give the whole run's Table 1 (fabric axes cannot
    /// be averaged). Absent from a finished run's digest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partial: Option<Vec<pairdrag_analysis::partial::PartialStress>>,
    /// While legs are joined: the samples (or frames) behind each scalar so far.
    #[serde(skip)]
    pub weights: BTreeMap<String, f64>,
}

impl RunDigest {
    /// The digest of a run's (or a leg's) accumulators; an error without production samples.
    /// A leg's (`leg`) keeps its partial-stress accumulators for the join.
    pub fn of(
        acc: RunAccumulator,
        opts: &AnalyzeOptions,
        leg: bool,
    ) -> Result<RunDigest, AnalyzeError> {
        if acc.samples == 0 {
            return Err(AnalyzeError::analysis(format!(
                "no production samples (none at strain ≥ warmup_strain = {})",
                acc.meta.config.run.warmup_strain
            ))
            .in_run(&acc.meta.folder));
        }
        let scalars = run_scalars(&acc, opts)?;
        let partial = leg.then(|| acc.partial.clone());
        Ok(RunDigest {
            version: DIGEST_VERSION,
            options: opts.clone(),
            bond_rows: acc.bond_rows,
            samples: acc.samples,
            frames: acc.frames,
            meta: acc.meta.clone(),
            scalars,
            mergeable: Mergeable::of(acc),
            partial,
            weights: BTreeMap::new(),
        })
    }

    /// Writes `folder/digest.json.gz` (temporary name, then rename).
    pub fn write(&self, folder: &Path) -> Result<(), AnalyzeError> {
        write_gz_json(&folder.join(DIGEST_FILE), self)
    }

    /// Reads `folder/digest.json.gz`, refusing one written by another [`DIGEST_VERSION`] or
    /// under other options than `opts`.
    pub fn read(folder: &Path, opts: &AnalyzeOptions) -> Result<RunDigest, AnalyzeError> {
        let path = folder.join(DIGEST_FILE);
        let mut digest: RunDigest = read_gz_json(&path)?;
        digest.check(&path, opts)?;
        digest.meta.folder = folder.to_path_buf();
        Ok(digest)
    }

    /// Refuses a digest of another [`DIGEST_VERSION`] or other options than `opts`.
    pub fn check(&self, path: &Path, opts: &AnalyzeOptions) -> Result<(), AnalyzeError> {
        if self.version != DIGEST_VERSION {
            return Err(AnalyzeError::input(
                path,
                format!(
                    "digest version {} but this analysis writes version {DIGEST_VERSION}; \
                     re-analyse the full run folder to refresh it",
                    self.version
                ),
            ));
        }
        if self.options != *opts {
            return Err(AnalyzeError::input(
                path,
                format!(
                    "digest written under other analysis options ({}) than these ({}); \
                     re-analyse the full run folder with these options",
                    options_text(&self.options),
                    options_text(opts)
                ),
            ));
        }
        Ok(())
    }
}

/// Writes `value` as gzipped JSON to `path` (temporary name, then rename).
pub fn write_gz_json<T: Serialize>(path: &Path, value: &T) -> Result<(), AnalyzeError> {
    let json = serde_json::to_vec(value).map_err(AnalyzeError::analysis)?;
    let mut gz = GzEncoder::new(Vec::new(), flate2::Compression::default());
    let bytes = gz
        .write_all(&json)
        .and_then(|_| gz.finish())
        .map_err(|e| AnalyzeError::input(path, format!("cannot compress: {e}")))?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| AnalyzeError::input(dir, e.to_string()))?;
    }
    pairdrag_io::write_bytes_atomic(path, &bytes)
        .map_err(|e| AnalyzeError::input(path, e.to_string()))
}

/// Reads gzipped JSON from `path`.
pub fn read_gz_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, AnalyzeError> {
    let bytes = std::fs::read(path).map_err(|e| AnalyzeError::input(path, e.to_string()))?;
    let mut json = Vec::new();
    GzDecoder::new(bytes.as_slice())
        .read_to_end(&mut json)
        .map_err(|e| AnalyzeError::input(path, format!("not a gzip file: {e}")))?;
    serde_json::from_slice(&json)
        .map_err(|e| AnalyzeError::input(path, format!("not a run digest: {e}")))
}

/// The options that differ are easiest to see in JSON.
fn options_text(o: &AnalyzeOptions) -> String {
    serde_json::to_string(o).unwrap_or_default()
}

/// Whether `folder` is a reduced run folder: a digest but no bonds.parquet to analyse.
pub fn is_reduced(folder: &Path) -> bool {
    folder.join(DIGEST_FILE).is_file() && !folder.join(pairdrag_io::BONDS_FILE).exists()
}
