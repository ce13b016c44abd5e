//! `pairdrag analyze DIR`: the paper's measurements from a run folder or a campaign folder
//! (physics.md §7.4, §8), written as `analysis.json`, `report.md` and PNG figures.
//!
//! Runs are streamed one sample at a time ([`run::analyze_run`]); the replicas of a grid point
//! are merged (histograms, S(q) maps, cluster statistics) and their scalars averaged with the
//! standard error of the replica mean. Grid points are processed in parallel, each holding one
//! run's accumulators at a time, so memory does not grow with the campaign.

pub mod claims;
pub mod digest;
pub mod figures;
pub mod legs;
pub mod report;
pub mod results;
pub mod run;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::campaign::Manifest;
use digest::RunDigest;
use results::{aggregate, results_of, Estimate, Mergeable, Results};

/// Settings of the analysis. Defaults are the choices documented in ARCHITECTURE.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeOptions {
    /// |f_lub| threshold (kT/d) of Table 1's high-force subset (the paper's Pe = 100 rows):
    /// 2×10³ kT/d as in the paper (physics.md §7.4).
    pub high_force: f64,
    /// The followed force clusters of the deformation tensor are bonds with |f_lub| above this
    /// quantile of the run's |f_lub| distribution. Quantiles, not absolute forces, because
    /// forces grow ~50-fold from Pe = 100 to 1000 and one absolute threshold selects everyone
    /// or no one.
    pub high_force_quantile: f64,
    /// High-force particles (partial S(q), local-φ histogram): this fraction of the particles
    /// of each frame, those with the largest maximum bond |f_lub|.
    pub high_force_particle_fraction: f64,
    /// Gap threshold (d) of the gap cluster graph h < h_thr (physics.md §8.4).
    pub gap_threshold: f64,
    /// Thresholds of the force-cluster graphs (physics.md §8.4), as quantiles of |f_lub|.
    pub cluster_quantiles: Vec<f64>,
    /// Strain window at the end of each run for the per-particle stress history (Fig. 3).
    pub history_window: f64,
    /// Particles followed in the stress history (the most compressed at the window start).
    pub tracked_particles: usize,
    /// Longest frame interval (strain) over which cluster deformation is measured.
    pub deformation_window_max: f64,
    /// Largest |q| of the S(q) map, 1/d.
    pub q_max: f64,
    /// Largest |q| searched by the string order parameter, 1/d.
    pub q_ring: f64,
    /// The single-exponential tail fit starts at this quantile of |f|.
    pub tail_quantile: f64,
    /// Voronoi faces at or below this area (d²) do not make neighbours (physics.md §8.1).
    pub min_face_area: f64,
    /// Blocks for batch-means errors of per-sample series.
    pub blocks: usize,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        let two_pi = 2.0 * std::f64::consts::PI;
        AnalyzeOptions {
            high_force: 2.0e3,
            high_force_quantile: 0.95,
            high_force_particle_fraction: 0.05,
            gap_threshold: 0.05,
            cluster_quantiles: vec![0.9, 0.95, 0.99],
            history_window: 2.0,
            tracked_particles: 3,
            deformation_window_max: 0.05,
            q_max: 1.5 * two_pi,
            q_ring: 1.25 * two_pi,
            tail_quantile: 0.9,
            min_face_area: 1e-6,
            blocks: 10,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// The folder or one of its files is missing or unreadable (exit code 2).
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    /// A measurement failed (exit code 1).
    #[error("{}{message}", run.as_ref().map(|r| format!("run {}: ", r.display())).unwrap_or_default())]
    Analysis {
        run: Option<PathBuf>,
        message: String,
    },
}

impl AnalyzeError {
    pub fn input(path: &Path, message: String) -> Self {
        AnalyzeError::Input {
            path: path.to_path_buf(),
            message,
        }
    }

    pub fn analysis(e: impl std::fmt::Display) -> Self {
        AnalyzeError::Analysis {
            run: None,
            message: e.to_string(),
        }
    }

    /// Names the run an error happened in.
    pub fn in_run(self, folder: &Path) -> Self {
        match self {
            AnalyzeError::Analysis { run: None, message } => AnalyzeError::Analysis {
                run: Some(folder.to_path_buf()),
                message,
            },
            other => other,
        }
    }

    pub fn exit_code(&self) -> i32 {
        match self {
            AnalyzeError::Input { .. } => 2,
            AnalyzeError::Analysis { .. } => 1,
        }
    }
}

/// One run to analyse.
#[derive(Clone, Debug)]
struct RunRef {
    id: String,
    folder: PathBuf,
    grid_point: Vec<(String, String)>,
    replica: u32,
}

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

/// The runs of a campaign folder (from manifest.json) or of a single run folder (run.json).
fn discover(dir: &Path) -> Result<(Option<String>, Vec<RunRef>), AnalyzeError> {
    if !dir.is_dir() {
        return Err(AnalyzeError::input(dir, "not a folder".into()));
    }
    let manifest_path = dir.join("manifest.json");
    if manifest_path.exists() {
        let manifest: Manifest = pairdrag_io::read_json(&manifest_path)
            .map_err(|e| AnalyzeError::input(&manifest_path, e.to_string()))?;
        let runs = manifest
            .runs
            .iter()
            .map(|r| RunRef {
                id: r.id.clone(),
                folder: dir.join(&r.folder),
                grid_point: r.grid_point.clone(),
                replica: r.replica,
            })
            .collect();
        return Ok((Some(manifest.campaign), runs));
    }
    if dir.join("run.json").exists() {
        let meta = run::read_meta(dir)?;
        let flow = match meta.shear_stress {
            None => ("flow.pe".into(), crate::spec::format_f64(meta.pe)),
            Some(s) => ("flow.shear_stress".into(), crate::spec::format_f64(s)),
        };
        let grid_point = vec![
            ("system.phi".into(), crate::spec::format_f64(meta.phi)),
            flow,
            ("system.n".into(), meta.n.to_string()),
        ];
        let id = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| ".".into());
        return Ok((
            None,
            vec![RunRef {
                id,
                folder: dir.to_path_buf(),
                grid_point,
                replica: 0,
            }],
        ));
    }
    Err(AnalyzeError::input(
        dir,
        "neither a campaign folder (manifest.json) nor a run folder (run.json)".into(),
    ))
}

/// Grid points in first-appearance order, each with its runs in replica order.
fn group(runs: Vec<RunRef>) -> Vec<Vec<RunRef>> {
    let mut points: Vec<Vec<RunRef>> = Vec::new();
    for r in runs {
        match points.iter_mut().find(|p| p[0].grid_point == r.grid_point) {
            Some(p) => p.push(r),
            None => points.push(vec![r]),
        }
    }
    for p in &mut points {
        p.sort_by_key(|r| r.replica);
    }
    points
}

struct PointOutcome {
    point: Option<PointEntry>,
    runs: Vec<RunEntry>,
    skipped: Vec<Skipped>,
    failed: Vec<Skipped>,
}

/// One run's digest: from its Parquet files (after the digests of its legs, if it has any:
/// [`legs`]), or, for a reduced run folder (a digest and no bonds.parquet), read back
/// ([`digest::RunDigest::read`]). With `write_digest` a digest made from the Parquet files
/// is also written into the run folder.
fn digest_of(
    r: &RunRef,
    opts: &AnalyzeOptions,
    write_digest: bool,
) -> Result<RunDigest, AnalyzeError> {
    if digest::is_reduced(&r.folder) {
        return RunDigest::read(&r.folder, opts);
    }
    let legs = legs::read_legs(&r.folder)?;
    for leg in &legs {
        if let Some(d) = &leg.digest {
            if d.options != *opts {
                return Err(AnalyzeError::input(
                    &leg.path,
                    format!(
                        "leg (segments {}..{}) parked under other analysis options than \
                         these; its rows are gone, so analyse this run with the options it \
                         was parked with (pairdrag park uses the defaults)",
                        leg.from, leg.to
                    ),
                ));
            }
        }
    }
    let bonds = r.folder.join(pairdrag_io::BONDS_FILE);
    // a run parked at its last checkpoint ends with no rows of its own: its legs hold them
    let nothing_left = !legs.is_empty()
        && (!bonds.exists()
            || pairdrag_io::count_rows(&bonds)
                .map_err(|e| AnalyzeError::input(&bonds, e.to_string()))?
                == 0);
    let d = if legs.is_empty() {
        RunDigest::of(run::analyze_run(&r.folder, opts)?, opts, false)?
    } else if nothing_left {
        let summary = results::summary_scalars(&r.folder);
        legs::join(&r.folder, legs, None, summary, opts)?
    } else {
        let last = RunDigest::of(run::analyze_run(&r.folder, opts)?, opts, true)?;
        legs::join(&r.folder, legs, Some(last), BTreeMap::new(), opts)?
    };
    if write_digest {
        d.write(&r.folder)?;
    }
    Ok(d)
}

/// One run: its entry and its mergeable accumulators.
fn analyze_one(
    r: &RunRef,
    opts: &AnalyzeOptions,
    write_digest: bool,
) -> Result<(RunEntry, Mergeable, run::RunMeta), AnalyzeError> {
    let from_digest = digest::is_reduced(&r.folder);
    let d = digest_of(r, opts, write_digest)?;
    let mut scalars = d.scalars;
    let results = results_of(&d.mergeable, BTreeMap::new(), opts);
    results::fit_scalars(&mut scalars, &results);
    let entry = RunEntry {
        id: r.id.clone(),
        folder: r.folder.clone(),
        replica: r.replica,
        bond_rows: d.bond_rows,
        samples: d.samples,
        frames: d.frames,
        scalars,
        results,
        from_digest,
    };
    Ok((entry, d.mergeable, d.meta))
}

fn analyze_point(
    refs: &[RunRef],
    opts: &AnalyzeOptions,
    write_digests: bool,
) -> Result<PointOutcome, AnalyzeError> {
    let mut merged: Option<Mergeable> = None;
    let mut runs = Vec::new();
    let mut skipped = Vec::new();
    let mut failed = Vec::new();
    let mut meta = None;
    let mut rates = Vec::new();
    for r in refs {
        if !pairdrag_io::is_done(&r.folder) {
            skipped.push(Skipped {
                id: r.id.clone(),
                reason: "not finished (no DONE)".into(),
            });
            continue;
        }
        let (entry, m, run_meta) = match analyze_one(r, opts, write_digests) {
            Ok(x) => x,
            Err(e) => {
                failed.push(Skipped {
                    id: r.id.clone(),
                    reason: e.to_string(),
                });
                continue;
            }
        };
        runs.push(entry);
        rates.push(run_meta.pe);
        meta.get_or_insert(run_meta);
        match &mut merged {
            None => merged = Some(m),
            Some(all) => all.merge(&m).map_err(|e| e.in_run(&r.folder))?,
        }
    }
    let point = match (merged, meta) {
        (Some(m), Some(meta)) => {
            let scalar_maps: Vec<_> = runs.iter().map(|r| &r.scalars).collect();
            let scalars = aggregate(&scalar_maps);
            let mut results = results_of(&m, scalars, opts);
            // Fits of the merged histograms replace nothing in the replica means; they are
            // the pooled fits shown in the figures.
            results::fit_scalars_pooled(&mut results);
            // rate control: the imposed Pe (the same for every replica)
            let pe = match meta.shear_stress {
                None => meta.pe,
                Some(_) => rates.iter().sum::<f64>() / rates.len() as f64,
            };
            Some(PointEntry {
                grid_point: refs[0].grid_point.clone(),
                phi: meta.phi,
                pe,
                shear_stress: meta.shear_stress,
                shear_modes: meta.config.model.shear_modes,
                n: meta.n,
                replicas: runs.len(),
                runs: runs.iter().map(|r| r.id.clone()).collect(),
                results,
            })
        }
        _ => None,
    };
    Ok(PointOutcome {
        point,
        runs,
        skipped,
        failed,
    })
}

/// Analyses `dir` (a run or campaign folder) and writes analysis.json, report.md and the
/// figures into `out` (default: `dir`).
pub fn analyze(
    dir: &Path,
    out: Option<&Path>,
    opts: &AnalyzeOptions,
) -> Result<Analysis, AnalyzeError> {
    analyze_with(dir, out, opts, &ReportOptions::default())
}

/// What goes into the report besides the analysis itself.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// The report's file name (default `report.md`).
    pub report_file: String,
    /// The paper's claims (physics.md §9.2) side by side, from this analysis and the extra
    /// analyses (analysis.json values of the other campaigns), with the notes' reasons; also
    /// written as claims.json.
    pub claims: Option<(Vec<serde_json::Value>, claims::Notes)>,
    /// Write each analysed run's digest (`digest.json.gz`) into its run folder, so that the
    /// run can later be merged without its Parquet files ([`digest`]).
    pub write_digests: bool,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            report_file: REPORT_FILE.to_string(),
            claims: None,
            write_digests: false,
        }
    }
}

/// [`analyze`] with report options.
pub fn analyze_with(
    dir: &Path,
    out: Option<&Path>,
    opts: &AnalyzeOptions,
    report_opts: &ReportOptions,
) -> Result<Analysis, AnalyzeError> {
    let start = Instant::now();
    let (campaign, runs) = discover(dir)?;
    let out = out.unwrap_or(dir);
    std::fs::create_dir_all(out.join(FIGURES_DIR))
        .map_err(|e| AnalyzeError::input(out, format!("cannot create the output folder: {e}")))?;
    let outcomes: Vec<PointOutcome> = group(runs)
        .par_iter()
        .map(|refs| analyze_point(refs, opts, report_opts.write_digests))
        .collect::<Result<_, _>>()?;
    let mut analysis = Analysis {
        source: dir.to_path_buf(),
        campaign,
        options: opts.clone(),
        bond_rows: 0,
        wall_seconds: 0.0,
        bond_rows_per_second: 0.0,
        points: Vec::new(),
        runs: Vec::new(),
        skipped: Vec::new(),
        failed: Vec::new(),
    };
    for o in outcomes {
        analysis.points.extend(o.point);
        analysis.runs.extend(o.runs);
        analysis.skipped.extend(o.skipped);
        analysis.failed.extend(o.failed);
    }
    if analysis.runs.is_empty() {
        return Err(match analysis.failed.first() {
            Some(f) => AnalyzeError::Analysis {
                run: None,
                message: format!("every run failed; first: {}: {}", f.id, f.reason),
            },
            None => AnalyzeError::input(dir, "no finished run to analyse".into()),
        });
    }
    analysis.bond_rows = analysis.runs.iter().map(|r| r.bond_rows).sum();
    analysis.wall_seconds = start.elapsed().as_secs_f64();
    // the rate of the rows read here, not of those merged from digests
    let read: u64 = analysis
        .runs
        .iter()
        .filter(|r| !r.from_digest)
        .map(|r| r.bond_rows)
        .sum();
    analysis.bond_rows_per_second = read as f64 / analysis.wall_seconds;
    // The numbers first, so a figure that cannot be drawn loses nothing else.
    pairdrag_io::write_json_atomic(&out.join(ANALYSIS_FILE), &analysis)
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    let figures = figures::draw_all(&analysis, &out.join(FIGURES_DIR))?;
    let mut text = report::render(&analysis, &figures);
    if let Some((extra, notes)) = &report_opts.claims {
        let main = serde_json::to_value(&analysis).map_err(AnalyzeError::analysis)?;
        let evaluated = claims::evaluate(&main, extra);
        pairdrag_io::write_json_atomic(&out.join(CLAIMS_FILE), &evaluated)
            .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
        // the claims go first, after the report's opening paragraph
        let section = format!(
            "{}\n{}",
            claims::render(&evaluated, notes),
            claims::render_campaigns(&main, extra, notes)
        );
        let at = text.find("\n## ").map_or(text.len(), |i| i + 1);
        text.insert_str(at, &format!("{section}\n"));
    }
    pairdrag_io::write_bytes_atomic(&out.join(&report_opts.report_file), text.as_bytes())
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    Ok(analysis)
}
