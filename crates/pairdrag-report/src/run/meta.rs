//! What a run folder says about the run: its recorded config, shear rate and radii.

use std::path::{Path, PathBuf};

use pairdrag_analysis::radii::check_radii;
use pairdrag_core::config::species_radii;
use pairdrag_core::RunConfig;
use serde::Deserialize;

use crate::AnalyzeError;

/// What run.json (and, for the realised rate and the radii, stress.parquet and the first frame)
/// tells the analysis.
#[derive(Clone, Debug, serde::Serialize, Deserialize)]
pub struct RunMeta {
    pub folder: PathBuf,
    #[serde(deserialize_with = "RunConfig::deserialize_record")]
    pub config: RunConfig,
    pub n: usize,
    pub phi: f64,
    /// The Pe (= γ̇τ_a) that normalises σ/Pe, sets the force-bin widths and picks the Table-1
    /// subset: the imposed rate under rate control; under stress control the mean realised
    /// rate ⟨γ̇⟩ over the production window (stress.parquet's `shear_rate`), so that σxy/Pe
    /// is a ratio of means, ⟨σxy⟩/⟨γ̇⟩.
    pub pe: f64,
    /// The imposed shear stress σxy (kT/d³) of a stress-controlled run.
    pub shear_stress: Option<f64>,
    pub lengths: [f64; 3],
    /// Lees–Edwards offset at strain 0 (d): the start frame's for a `system.start_from` run.
    /// Digests hold it only when it is not 0, so those of every other run stay as they were.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub initial_offset: f64,
    /// Particle radii (d), by particle: the first frame's, or without frames the config's
    /// species rule (`species_radii`) for the run's n. All 0.5 for monodisperse runs.
    pub radii: Vec<f64>,
}

impl RunMeta {
    pub fn volume(&self) -> f64 {
        self.lengths.iter().product()
    }
}

#[derive(Deserialize)]
struct RunRecord {
    #[serde(deserialize_with = "RunConfig::deserialize_record")]
    config: RunConfig,
    n: usize,
    phi: f64,
    box_lengths: [f64; 3],
    /// The frame a `system.start_from` run started from.
    #[serde(default)]
    start: Option<StartRecord>,
}

#[derive(Deserialize)]
struct StartRecord {
    lees_edwards_offset: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

pub fn read_meta(folder: &Path) -> Result<RunMeta, AnalyzeError> {
    let path = folder.join("run.json");
    let record: RunRecord =
        pairdrag_io::read_json(&path).map_err(|e| AnalyzeError::input(&path, e.to_string()))?;
    let shear_stress = record.config.flow.shear_stress;
    let pe = match record.config.shear_rate() {
        Some(rate) => rate,
        None => mean_shear_rate(folder, record.config.run.warmup_strain)?,
    };
    // The requested φ (exact, as in the grid) unless the packing came from a file.
    let phi = if !record.config.system.from_file() {
        record.config.system.phi
    } else {
        record.phi
    };
    let radii = run_radii(folder, &record.config, record.n)?;
    Ok(RunMeta {
        folder: folder.to_path_buf(),
        n: record.n,
        phi,
        pe,
        shear_stress,
        lengths: record.box_lengths,
        initial_offset: record.start.map_or(0.0, |s| s.lees_edwards_offset),
        config: record.config,
        radii,
    })
}

/// Time-averaged realised shear rate Δγ/Δt of a stress-controlled run over its production
/// window (samples with strain ≥ `warmup`), from stress.parquet's `strain` and `time`
/// columns. (A mean of the per-sample `shear_rate` would weight fast stretches by strain:
/// samples are spaced in strain.)
pub fn mean_shear_rate(folder: &Path, warmup: f64) -> Result<f64, AnalyzeError> {
    let path = folder.join(pairdrag_io::STRESS_FILE);
    if !path.exists() {
        return Err(AnalyzeError::input(
            &path,
            "a stress-controlled run needs stress.parquet for its realised shear rate \
             (was [output] stress = false?)"
                .to_string(),
        ));
    }
    let mut first: Option<(f64, f64)> = None;
    let mut last = (f64::NAN, f64::NAN);
    let mut count = 0usize;
    pairdrag_io::for_each_f64_columns(&path, &["strain", "time"], |c| {
        for (strain, time) in c[0].iter().zip(c[1]) {
            if *strain >= warmup {
                first.get_or_insert((*strain, *time));
                last = (*strain, *time);
                count += 1;
            }
        }
        Ok::<(), pairdrag_io::IoError>(())
    })
    .map_err(|e| AnalyzeError::input(&path, e.to_string()))?;
    let mean = first.map_or(f64::NAN, |(g0, t0)| (last.0 - g0) / (last.1 - t0));
    if count < 2 || !(mean.is_finite() && mean > 0.0) {
        return Err(AnalyzeError::input(
            &path,
            format!(
                "no positive mean shear rate over the production window (strain ≥ {warmup}): \
                 {count} rows, Δγ/Δt = {mean}"
            ),
        ));
    }
    Ok(mean)
}

/// The run's radii: those of the first frame of frames.parquet; without frames those of the
/// init file when it has a radius column, else the config's species rule for `n` particles
/// (checked: n finite positive radii).
fn run_radii(folder: &Path, config: &RunConfig, n: usize) -> Result<Vec<f64>, AnalyzeError> {
    let path = folder.join(pairdrag_io::FRAMES_FILE);
    let first = if path.exists() {
        pairdrag_io::read_frames(&path)
            .and_then(|mut frames| frames.next().transpose())
            .map_err(|e| AnalyzeError::input(&path, e.to_string()))?
    } else {
        None
    };
    let (radii, source) = match (first, &config.system.init) {
        (Some(f), _) => (f.frame.radii, path),
        // the frame the run started from gives them (run.json records its resolved path)
        (None, None) if config.system.start_from.is_some() => {
            let from = Path::new(config.system.start_from.as_deref().unwrap_or_default());
            let last = pairdrag_io::read_last_frame(from)
                .map_err(|e| AnalyzeError::input(from, e.to_string()))?;
            (last.start.radii, last.file)
        }
        // an init file may give the radii itself (run.json records its resolved path)
        (None, Some(init)) => {
            let file = Path::new(init);
            let lengths = config.system.box_lengths.unwrap_or([f64::INFINITY; 3]);
            let (_, radii) = pairdrag_core::init::read_positions_csv(file, lengths)
                .map_err(|e| AnalyzeError::input(file, e.to_string()))?;
            let radii = radii.unwrap_or_else(|| {
                species_radii(n, config.system.size_ratio, config.system.large_fraction)
            });
            (radii, file.to_path_buf())
        }
        (None, None) => (
            species_radii(n, config.system.size_ratio, config.system.large_fraction),
            folder.join("run.json"),
        ),
    };
    check_radii(&radii, n).map_err(|e| AnalyzeError::input(&source, e.to_string()))?;
    Ok(radii)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Digests written before `system.start_from` have no `initial_offset` (0), and a run's
    /// meta with offset 0 writes none, so those digests stay as they were; a restarted run's
    /// offset is kept.
    #[test]
    fn the_offset_at_strain_0_is_written_only_when_it_is_not_0() {
        let meta = RunMeta {
            folder: PathBuf::from("run"),
            config: RunConfig::default(),
            n: 2,
            phi: 0.5,
            pe: 100.0,
            shear_stress: None,
            lengths: [5.0; 3],
            initial_offset: 0.0,
            radii: vec![0.5; 2],
        };
        let json = serde_json::to_value(&meta).unwrap();
        assert!(json.get("initial_offset").is_none(), "{json}");
        let back: RunMeta = serde_json::from_value(json).unwrap();
        assert_eq!(back.initial_offset, 0.0);
        let moved = RunMeta {
            initial_offset: 1.25,
            ..meta
        };
        let back: RunMeta = serde_json::from_value(serde_json::to_value(&moved).unwrap()).unwrap();
        assert_eq!(back.initial_offset, 1.25);
    }
}
