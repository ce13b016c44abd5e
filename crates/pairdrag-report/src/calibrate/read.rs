//! Step 2's numbers, read from analysed campaign folders, and the whole calibration of them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pairdrag_core::config::{CoatedLaw, ModelConfig};

use super::fit::{
    choose, coat, fit_calibration, with_coat, Calibration, CalibrationPoint, Measured,
    SettingCalibration,
};
use crate::analysis::Analysis;
use crate::results::Estimate;
use crate::run::read_meta;
use crate::AnalyzeError;

/// The scalar `key`, when it has a mean (a NaN mean, written as null, has none).
fn estimate(scalars: &BTreeMap<String, Estimate>, key: &str) -> Option<Measured> {
    let v = scalars.get(key)?;
    (!v.mean.is_nan()).then_some(Measured {
        mean: v.mean,
        err: v.err,
    })
}

/// The grid points of one analysed campaign folder (`dir/analysis.json`), each with the k_c
/// and κ₀ of its runs' recorded config; and the model of its first run.
fn read_points(
    dir: &Path,
    skipped: &mut Vec<String>,
) -> Result<(Vec<CalibrationPoint>, Vec<ModelConfig>), AnalyzeError> {
    let path = dir.join(crate::ANALYSIS_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        AnalyzeError::input(
            &path,
            format!("{e} (run `pairdrag analyze {}` first)", dir.display()),
        )
    })?;
    let analysis: Analysis = serde_json::from_str(&text)
        .map_err(|e| AnalyzeError::input(&path, format!("not an analysis.json: {e}")))?;
    let bad = |m: &str| AnalyzeError::input(&path, m.to_string());
    let mut points = Vec::new();
    let mut models = Vec::new();
    for p in &analysis.points {
        let pe = p.pe;
        // the run folder is the run id under the campaign folder (wherever it now lives)
        let id = p
            .runs
            .first()
            .ok_or_else(|| bad(&format!("point Pe = {pe}: no analysed run")))?;
        let folder = run_folder(dir, &analysis, id)?;
        let model = read_meta(&folder)?.config.model;
        let Some(c) = model.law.coated() else {
            return Err(bad(&format!(
                "{id}: the calibration is of the coated law; this run has law = \"hard_sphere\""
            )));
        };
        let scalars = &p.results.scalars;
        let (Some(gap), Some(gtc)) = (
            estimate(scalars, "criterion.contact_gap_median"),
            estimate(scalars, "criterion.gamma_tau_c"),
        ) else {
            // no contact bonds (or an analysis older than the criterion): said in the report
            skipped.push(format!(
                "{}: {id} has no criterion.* scalars (no contact bonds, or an analysis from \
                 before the criterion: rerun analyze)",
                dir.display()
            ));
            continue;
        };
        points.push(CalibrationPoint {
            spring_k: c.spring_k.get(),
            permeability_floor: c.permeability_floor.get(),
            spring_p: c.spring_p.get(),
            pe,
            replicas: p.replicas,
            contact_gap_median: gap,
            gamma_tau_c: gtc,
            viscosity: estimate(scalars, "viscosity"),
            contact_coordination: estimate(scalars, "contact_coordination"),
            contact_fraction: estimate(scalars, "contact_fraction"),
        });
        models.push(model);
    }
    Ok((points, models))
}

/// A run's folder: the run id under the analysed folder `dir` (the analysis was written into
/// the campaign folder), else under the analysis's `source` (it was written elsewhere with
/// `--out`).
fn run_folder(dir: &Path, analysis: &Analysis, id: &str) -> Result<PathBuf, AnalyzeError> {
    let tried = [dir.join(id), analysis.source.join(id)];
    tried
        .iter()
        .find(|f| f.join("run.json").exists())
        .cloned()
        .ok_or_else(|| {
            AnalyzeError::input(
                &tried[0],
                format!(
                    "run {id} not found (tried {})",
                    tried
                        .iter()
                        .map(|t| t.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
}

/// Reads the analysed campaign folders `dirs` and calibrates (steps 2–4). Every folder must
/// share the coat geometry and laws; k_c and κ₀ may vary (grid keys or base values).
pub fn calibrate(dirs: &[PathBuf], target_pe: f64) -> Result<Calibration, AnalyzeError> {
    let mut points = Vec::new();
    let mut models = Vec::new();
    let mut skipped = Vec::new();
    for dir in dirs {
        let (pts, m) = read_points(dir, &mut skipped)?;
        points.extend(pts);
        models.extend(m.into_iter().map(|m| (dir.clone(), m)));
    }
    // Only k_c, κ₀ and p may differ between the runs; the starting values of κ₀ and p (the
    // axes of step 4) are those of the defaults.
    let start = CoatedLaw::default();
    let common = |m: &ModelConfig| {
        with_coat(
            m,
            start.spring_k.get(),
            start.permeability_floor.get(),
            start.spring_p.get(),
        )
    };
    let (_, first) = models.first().ok_or_else(|| {
        AnalyzeError::input(
            dirs.first().map_or(Path::new("."), |d| d.as_path()),
            "no grid point with criterion scalars".to_string(),
        )
    })?;
    let model = common(first);
    if let Some((dir, _)) = models.iter().find(|(_, m)| common(m) != model) {
        return Err(AnalyzeError::input(
            dir,
            "its runs' [model] differs from the other campaigns' in more than spring_k, \
             permeability_floor and spring_p: they cannot be calibrated together"
                .to_string(),
        ));
    }
    points.sort_by(|a, b| {
        a.permeability_floor
            .total_cmp(&b.permeability_floor)
            .then(a.spring_p.total_cmp(&b.spring_p))
            .then(a.spring_k.total_cmp(&b.spring_k))
            .then(a.pe.total_cmp(&b.pe))
    });
    let highest_pe = points
        .iter()
        .map(|p| p.pe)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut by_setting: BTreeMap<(u64, u64), Vec<CalibrationPoint>> = BTreeMap::new();
    for p in &points {
        by_setting
            .entry((p.permeability_floor.to_bits(), p.spring_p.to_bits()))
            .or_default()
            .push(p.clone());
    }
    let settings: Vec<SettingCalibration> = by_setting
        .into_iter()
        .map(|((floor, p), pts)| {
            let k = coat(&model).spring_k.get();
            let m = with_coat(&model, k, f64::from_bits(floor), f64::from_bits(p));
            fit_calibration(&pts, &m, target_pe, highest_pe)
        })
        .collect();
    let chosen = choose(
        &settings,
        coat(&model).permeability_floor.get(),
        coat(&model).spring_p.get(),
    );
    Ok(Calibration {
        sources: dirs.to_vec(),
        target_pe,
        highest_pe,
        model,
        points,
        skipped,
        settings,
        chosen,
    })
}
