//! The analysis of a folder: discover its runs, analyse each grid point's replicas (in
//! parallel), merge them, then write analysis.json, the figures, report.md and (with claims)
//! claims.json.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::analysis::{
    Analysis, PointEntry, RunEntry, Skipped, ANALYSIS_FILE, CLAIMS_FILE, FIGURES_DIR, REPORT_FILE,
};
use crate::digest::RunDigest;
use crate::results::{aggregate, results_of, Mergeable};
use crate::{claims, digest, figures, legs, report, results, run, AnalyzeError, AnalyzeOptions};
use pairdrag_io::campaign_folder::Manifest;

/// Runs its closure when dropped: each run of a point is reported done however its loop
/// iteration ends (analysed, skipped, failed).
struct Told<F: Fn()>(F);

impl<F: Fn()> Drop for Told<F> {
    fn drop(&mut self) {
        (self.0)()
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

/// Every finished run's Parquet files against the sizes and sums its summary.json recorded
/// (`files`; runs written before 2026-12-24 have none, reduced folders no Parquet files):
/// the runs with a damaged file, each with the file and what is wrong, before anything is
/// read or written.
fn damaged_runs(runs: &[RunRef]) -> Result<Vec<(String, PathBuf, String)>, AnalyzeError> {
    let found: Vec<Option<(String, PathBuf, String)>> = runs
        .par_iter()
        .map(|r| {
            if !pairdrag_io::is_done(&r.folder) {
                return Ok(None);
            }
            let Ok(summary) =
                pairdrag_io::read_json::<serde_json::Value>(&r.folder.join("summary.json"))
            else {
                return Ok(None);
            };
            let Some(files) = summary.get("files").and_then(|f| {
                serde_json::from_value::<pairdrag_io::file_sums::FileSums>(f.clone()).ok()
            }) else {
                return Ok(None);
            };
            for (name, want) in &files {
                let path = r.folder.join(name);
                if !path.exists() {
                    continue;
                }
                let damage = pairdrag_io::file_sums::damage(&path, want)
                    .map_err(|e| AnalyzeError::input(&path, e.to_string()))?;
                if let Some(why) = damage {
                    let why = format!("damaged: {why} (summary.json `files`)");
                    return Ok(Some((r.id.clone(), path, why)));
                }
            }
            Ok(None)
        })
        .collect::<Result<_, AnalyzeError>>()?;
    Ok(found.into_iter().flatten().collect())
}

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
            None => ("flow.pe".into(), pairdrag_io::format_f64(meta.pe)),
            Some(s) => ("flow.shear_stress".into(), pairdrag_io::format_f64(s)),
        };
        let grid_point = vec![
            ("system.phi".into(), pairdrag_io::format_f64(meta.phi)),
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
    done: &dyn Fn(&str),
) -> Result<PointOutcome, AnalyzeError> {
    let mut merged: Option<Mergeable> = None;
    let mut runs = Vec::new();
    let mut skipped = Vec::new();
    let mut failed = Vec::new();
    let mut meta = None;
    let mut rates = Vec::new();
    for r in refs {
        let _told = Told(|| done(&r.id));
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
    /// The paper's claims (docs/model.md §9.2) side by side, from this analysis and the extra
    /// analyses (the analysis.json of the other campaigns), with the notes' reasons; also
    /// written as claims.json.
    pub claims: Option<(Vec<Analysis>, claims::Notes)>,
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

impl ReportOptions {
    /// The claims' inputs read from files: the analysis.json of each side campaign folder in
    /// `with`, and the notes (TOML `claim-id = "reason"` and `campaign = "reading"` lines).
    /// Read before any analysis runs, so a missing or malformed one stops it at once.
    pub fn read_claims(
        with: &[PathBuf],
        notes: Option<&Path>,
    ) -> Result<(Vec<Analysis>, claims::Notes), AnalyzeError> {
        let extra = with
            .iter()
            .map(|dir| Analysis::read(&dir.join(ANALYSIS_FILE)))
            .collect::<Result<_, _>>()?;
        let notes = match notes {
            None => claims::Notes::default(),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .map_err(|e| AnalyzeError::input(p, e.to_string()))?;
                toml::from_str(&text).map_err(|e| AnalyzeError::input(p, e.to_string()))?
            }
        };
        Ok((extra, notes))
    }
}

/// What [`analyze_with_progress`] tells as it goes (the binary draws it; the library never
/// prints). Runs are weighed by the bytes of their files, which is what reading them costs.
pub trait AnalyzeProgress: Sync {
    /// The runs to read and their bytes (Parquet files, or the digest of a reduced folder).
    fn started(&self, _runs: usize, _bytes: u64) {}
    /// One run read (or skipped), with its bytes.
    fn run_done(&self, _id: &str, _bytes: u64) {}
    /// The runs are read; analysis.json, the figures and the report are being written.
    fn writing(&self) {}
}

impl AnalyzeProgress for () {}

/// Bytes of what the analysis reads of a run: its Parquet files, else its digest (at least 1).
fn run_bytes(folder: &Path) -> u64 {
    let size = |name: &str| std::fs::metadata(folder.join(name)).map_or(0, |m| m.len());
    let tables: u64 = [
        pairdrag_io::STRESS_FILE,
        pairdrag_io::BONDS_FILE,
        pairdrag_io::FRAMES_FILE,
    ]
    .into_iter()
    .map(size)
    .sum();
    if tables > 0 {
        tables
    } else {
        size(digest::DIGEST_FILE).max(1)
    }
}

/// [`analyze`] with report options.
pub fn analyze_with(
    dir: &Path,
    out: Option<&Path>,
    opts: &AnalyzeOptions,
    report_opts: &ReportOptions,
) -> Result<Analysis, AnalyzeError> {
    analyze_with_progress(dir, out, opts, report_opts, &())
}

/// [`analyze_with`], telling `progress` what it has done.
pub fn analyze_with_progress(
    dir: &Path,
    out: Option<&Path>,
    opts: &AnalyzeOptions,
    report_opts: &ReportOptions,
    progress: &dyn AnalyzeProgress,
) -> Result<Analysis, AnalyzeError> {
    let start = Instant::now();
    let (campaign, runs) = discover(dir)?;
    // a run with a damaged file is a failed run; with no other run, the input is unusable
    let damaged = damaged_runs(&runs)?;
    if !damaged.is_empty() && damaged.len() == runs.len() {
        let (_, path, why) = &damaged[0];
        return Err(AnalyzeError::input(path, why.clone()));
    }
    let runs: Vec<RunRef> = runs
        .into_iter()
        .filter(|r| damaged.iter().all(|(id, _, _)| *id != r.id))
        .collect();
    let out = out.unwrap_or(dir);
    let sizes: BTreeMap<String, u64> = runs
        .iter()
        .map(|r| (r.id.clone(), run_bytes(&r.folder)))
        .collect();
    progress.started(runs.len(), sizes.values().sum());
    let outcomes: Vec<PointOutcome> = group(runs)
        .par_iter()
        .map(|refs| {
            let done = |id: &str| progress.run_done(id, sizes.get(id).copied().unwrap_or(0));
            analyze_point(refs, opts, report_opts.write_digests, &done)
        })
        .collect::<Result<_, _>>()?;
    progress.writing();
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
    analysis
        .failed
        .extend(damaged.into_iter().map(|(id, path, why)| Skipped {
            id,
            reason: format!("{}: {why}", path.display()),
        }));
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
    std::fs::create_dir_all(out.join(FIGURES_DIR))
        .map_err(|e| AnalyzeError::input(out, format!("cannot create the output folder: {e}")))?;
    // The numbers first, so a figure that cannot be drawn loses nothing else.
    pairdrag_io::write_json_atomic(&out.join(ANALYSIS_FILE), &analysis)
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    let figures = figures::draw_all(&analysis, &out.join(FIGURES_DIR))?;
    let mut text = report::render(&analysis, &figures);
    if let Some((extra, notes)) = &report_opts.claims {
        let evaluated = claims::ClaimSet::melrose2000()?.evaluate(&analysis, extra);
        pairdrag_io::write_json_atomic(&out.join(CLAIMS_FILE), &evaluated)
            .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
        // the claims go first, after the report's opening paragraph
        let section = format!(
            "{}\n{}",
            claims::render(&evaluated, notes),
            claims::render_campaigns(&analysis, extra, notes)
        );
        let at = text.find("\n## ").map_or(text.len(), |i| i + 1);
        text.insert_str(at, &format!("{section}\n"));
    }
    pairdrag_io::write_bytes_atomic(&out.join(&report_opts.report_file), text.as_bytes())
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    Ok(analysis)
}
