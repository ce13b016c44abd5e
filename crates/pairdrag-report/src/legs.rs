//! Legs: an unfinished run carried to another machine by its checkpoint alone.
//!
//! A run longer than one machine's life (a Pe = 10⁴ run takes ~8 h) would lose everything it
//! wrote with that machine. `pairdrag park` digests the closed segments of an unfinished run
//! (those its checkpoint vouches for) into `legs/<from>-<to>.json.gz` and removes them; with
//! run.json and checkpoint.bin that is a few MB to carry or commit. On the next machine the run
//! resumes from the checkpoint (segments `0..from` are not needed: see `run.rs`), and when it
//! finishes its analysis is the legs' digests followed by the digest of its final Parquet
//! files, which hold the last leg's rows only (docs/outputs.md "Digests and legs").
//!
//! Joining legs ([`RunDigest::append`]): histograms, S(q) maps, cluster and deformation
//! statistics merge exactly as replicas do; the stress history is the last leg's; a scalar is
//! the mean of the legs' values weighted by their production samples (frames for the
//! per-frame ones), w_k = n_k/n, with the error √Σ(w_k e_k)² of independent blocks (legs are
//! tens of strain units, far longer than a correlation time). For a mean over samples the joined mean equals the whole run's; what
//! differs from one uninterrupted analysis is that each leg takes its force-bin width and its
//! |f_lub| quantile thresholds of the force clusters from its own rows (tried: reusing the
//! first leg's thresholds for the later legs came out further from the uninterrupted run on
//! a rehearsal, results/reports/melrose2000/HISTORY.md), that batch means are formed within legs, and that a ratio of
//! means becomes a weighted mean of the legs' ratios. Table 1 (partial stress,
//! fabric axes, the N₁ split) is the exception: legs carry its per-sample sums, so it is the
//! whole run's, exactly.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::digest::{RunDigest, DIGEST_VERSION};
use crate::results::Estimate;
use crate::{AnalyzeError, AnalyzeOptions};
use pairdrag_core::config::Recorded;
use pairdrag_io::campaign_folder::{lock_path, open_lock, Manifest, MANIFEST};
use pairdrag_io::legs::{digested_segments, leg_files, leg_name, LEGS_DIR};

/// The digest of segments `from..to` of a run.
#[derive(Serialize, Deserialize)]
pub struct Leg {
    pub version: u32,
    pub from: u32,
    pub to: u32,
    /// Bond rows of the leg (warm-up included).
    pub bond_rows: u64,
    /// `None` for a leg wholly inside the warm-up (no production samples).
    pub digest: Option<RunDigest>,
    /// Where it was read from.
    #[serde(skip)]
    pub path: PathBuf,
}

/// The run's legs in segment order, each checked to be what its file name says and of this
/// [`DIGEST_VERSION`].
pub fn read_legs(folder: &Path) -> Result<Vec<Leg>, AnalyzeError> {
    let mut legs = Vec::new();
    for (from, to, path) in leg_files(folder)? {
        let mut leg: Leg = crate::digest::read_gz_json(&path)?;
        if leg.version != DIGEST_VERSION {
            return Err(AnalyzeError::input(
                &path,
                format!(
                    "leg (segments {from}..{to}) of digest version {} but this analysis reads \
                     version {DIGEST_VERSION}; its rows are gone, so only an analysis of that \
                     version can use it",
                    leg.version
                ),
            ));
        }
        if (leg.from, leg.to) != (from, to) {
            return Err(AnalyzeError::input(
                &path,
                format!(
                    "holds segments {}..{}, not those of its name",
                    leg.from, leg.to
                ),
            ));
        }
        leg.path = path;
        legs.push(leg);
    }
    Ok(legs)
}

/// What [`park`] did with a run.
#[derive(Debug, PartialEq)]
pub enum Parked {
    /// Segments `from..to` digested into a new leg and removed.
    Leg { from: u32, to: u32, samples: u64 },
    /// Nothing new since the last leg (or no checkpoint yet).
    Nothing,
}

/// A scratch folder outside the run, removed when dropped.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Digests the segments of the unfinished run `folder` that its checkpoint vouches for and
/// that no leg holds yet, writes them as a leg, then removes those segments. The caller makes
/// sure no process runs the run meanwhile ([`park_campaign`] holds its
/// lock). The leg is written before anything is removed, and segments a leg holds are removed
/// again on resume, so neither a crash nor a failed removal counts a row twice. Rate control
/// only: a stress-controlled leg's realised rate would need the stress rows of all legs.
pub fn park(folder: &Path, opts: &AnalyzeOptions) -> Result<Parked, AnalyzeError> {
    if pairdrag_io::is_done(folder) {
        return Ok(Parked::Nothing);
    }
    let ckpt = pairdrag_io::read_checkpoint(folder)
        .map_err(|e| AnalyzeError::input(folder, e.to_string()))?;
    let Some(ckpt) = ckpt else {
        return Ok(Parked::Nothing);
    };
    let from = digested_segments(folder)?;
    // leftovers of an interrupted removal: their rows are in a leg already
    pairdrag_io::remove_segments_below(folder, from)
        .map_err(|e| AnalyzeError::input(folder, e.to_string()))?;
    let to = ckpt.segments;
    if to <= from {
        return Ok(Parked::Nothing);
    }
    let run_json = folder.join("run.json");
    let record: serde_json::Value = pairdrag_io::read_json(&run_json)
        .map_err(|e| AnalyzeError::input(&run_json, e.to_string()))?;
    let config = serde_json::from_value::<Recorded>(record["config"].clone())
        .map_err(|e| AnalyzeError::input(&run_json, format!("config: {e}")))?
        .0;
    if config.equilibrium() {
        // a leg keeps only what the sheared-run analysis reads, and analyze refuses these
        return Err(AnalyzeError::input(
            folder,
            "an equilibrium run (flow.pe = 0) cannot be parked (its legs would keep nothing of \
             what its own checks read: stress, bonds, frames); stop it and resume it in place"
                .into(),
        ));
    }
    if config.flow.stress_controlled() {
        return Err(AnalyzeError::input(
            folder,
            "a stress-controlled run cannot be parked (its realised rate needs the stress rows \
             of every leg); let it finish on this machine"
                .into(),
        ));
    }
    let (bond_rows, samples, digest) = if ckpt.snapshot.strain < config.run.warmup_strain {
        // wholly inside the warm-up: nothing to analyse, only rows to count
        let before: u64 = read_legs(folder)?.iter().map(|l| l.bond_rows).sum();
        (ckpt.bond_rows.saturating_sub(before), 0, None)
    } else {
        digest_segments(folder, from, to, &run_json, &config, opts)?
    };
    let leg = Leg {
        version: DIGEST_VERSION,
        from,
        to,
        bond_rows,
        digest,
        path: PathBuf::new(),
    };
    let path = folder.join(LEGS_DIR).join(leg_name(from, to));
    crate::digest::write_gz_json(&path, &leg)?;
    pairdrag_io::remove_segments_below(folder, to)
        .map_err(|e| AnalyzeError::input(folder, e.to_string()))?;
    Ok(Parked::Leg { from, to, samples })
}

/// Segments `from..to` of the run analysed: (bond rows, production samples, digest).
fn digest_segments(
    folder: &Path,
    from: u32,
    to: u32,
    run_json: &Path,
    config: &pairdrag_core::RunConfig,
    opts: &AnalyzeOptions,
) -> Result<(u64, u64, Option<RunDigest>), AnalyzeError> {
    // the leg's rows as final Parquet files, in a scratch run folder outside the run
    let scratch = Scratch(std::env::temp_dir().join(format!(
        "pairdrag-park-{}-{}",
        std::process::id(),
        next_scratch_number()
    )));
    std::fs::create_dir_all(&scratch.0)
        .map_err(|e| AnalyzeError::input(&scratch.0, e.to_string()))?;
    std::fs::copy(run_json, scratch.0.join("run.json"))
        .map_err(|e| AnalyzeError::input(run_json, e.to_string()))?;
    let options = pairdrag_io::WriterOptions::from_output(&config.output, Vec::new());
    pairdrag_io::merge_segment_range(folder, from, to, &scratch.0, &options)
        .map_err(|e| AnalyzeError::input(folder, e.to_string()))?;
    let named = |e: AnalyzeError| {
        AnalyzeError::analysis(format!("segments {from}..{to}: {e}")).in_run(folder)
    };
    let acc = crate::run::analyze_run(&scratch.0, opts).map_err(named)?;
    let bond_rows = acc.bond_rows;
    let samples = acc.samples;
    let digest = if samples == 0 {
        None
    } else {
        let mut d = RunDigest::of(acc, opts, true).map_err(named)?;
        d.meta.folder = folder.to_path_buf();
        Some(d)
    };
    Ok((bond_rows, samples, digest))
}

/// A number no other park of this process has used.
fn next_scratch_number() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::SeqCst)
}

/// Joins the legs of a run (in order) and the digest of its final Parquet files; `None` when
/// those hold no production sample (the run was parked at its last checkpoint), and then the
/// run's summary.json scalars (`summary`) are put in, which only the finished run has.
pub fn join(
    folder: &Path,
    legs: Vec<Leg>,
    last: Option<RunDigest>,
    summary: BTreeMap<String, Estimate>,
    opts: &AnalyzeOptions,
) -> Result<RunDigest, AnalyzeError> {
    let mut warmup_rows = 0;
    let mut digests = Vec::new();
    for leg in legs {
        match leg.digest {
            Some(d) => digests.push(d),
            None => warmup_rows += leg.bond_rows,
        }
    }
    digests.extend(last);
    let mut parts = digests.into_iter();
    let mut joined = parts.next().ok_or_else(|| {
        AnalyzeError::analysis("no production samples in the run or its legs").in_run(folder)
    })?;
    for d in parts {
        joined.append(d)?;
    }
    joined.bond_rows += warmup_rows;
    joined.weights.clear();
    // Table 1 from the joined per-sample sums: the whole run's values, batch means included
    if let Some(partial) = joined.partial.take() {
        crate::results::partial_scalars(&mut joined.scalars, &partial, &joined.meta, opts.blocks)?;
    }
    joined.scalars.extend(summary);
    Ok(joined)
}

impl RunDigest {
    /// Appends the next leg of the same run (see the module notes for the rules).
    pub fn append(&mut self, later: RunDigest) -> Result<(), AnalyzeError> {
        let (sa, fa) = (self.samples, self.frames);
        let (sb, fb) = (later.samples, later.frames);
        let weight = |w: &BTreeMap<String, f64>, k: &str, samples: u64, frames: u64| {
            w.get(k).copied().unwrap_or(if per_frame(k) {
                frames as f64
            } else {
                samples as f64
            })
        };
        let mut scalars = BTreeMap::new();
        let mut weights = BTreeMap::new();
        let keys: std::collections::BTreeSet<&String> =
            self.scalars.keys().chain(later.scalars.keys()).collect();
        for k in keys {
            let a = self.scalars.get(k).filter(|e| !e.mean.is_nan());
            let b = later.scalars.get(k).filter(|e| !e.mean.is_nan());
            let wa = a.map_or(0.0, |_| weight(&self.weights, k, sa, fa));
            let wb = b.map_or(0.0, |_| weight(&later.weights, k, sb, fb));
            let e = match (a, b) {
                (Some(a), Some(b)) => join_estimates(a, wa, b, wb),
                (Some(x), None) | (None, Some(x)) => *x,
                // NaN in both: keep it
                (None, None) => *self
                    .scalars
                    .get(k)
                    .or(later.scalars.get(k))
                    .expect("a key of one of the two maps"),
            };
            scalars.insert(k.clone(), e);
            weights.insert(k.clone(), wa + wb);
        }
        self.scalars = scalars;
        self.weights = weights;
        let history = later.mergeable.history.clone();
        let history_start = later.mergeable.history_start;
        self.mergeable.merge(&later.mergeable)?;
        if history.is_some() {
            self.mergeable.history = history;
            self.mergeable.history_start = history_start;
        }
        self.partial = match (self.partial.take(), later.partial) {
            (Some(mut a), Some(b)) if a.len() == b.len() => {
                for (x, y) in a.iter_mut().zip(&b) {
                    x.append(y).map_err(AnalyzeError::analysis)?;
                }
                Some(a)
            }
            _ => None,
        };
        self.bond_rows += later.bond_rows;
        self.samples += later.samples;
        self.frames += later.frames;
        Ok(())
    }
}

/// Whether a scalar is a mean over frames (the Voronoi and S(q) measurements), not samples.
fn per_frame(key: &str) -> bool {
    key.starts_with("voronoi.") || key == "string_order"
}

/// The weighted mean of two legs' values (weights: their production samples, or frames),
/// with the error of independent blocks; without both errors, no error.
fn join_estimates(a: &Estimate, na: f64, b: &Estimate, nb: f64) -> Estimate {
    if na + nb == 0.0 {
        return *a;
    }
    let (wa, wb) = (na / (na + nb), nb / (na + nb));
    Estimate {
        mean: wa * a.mean + wb * b.mean,
        err: match (a.err, b.err) {
            (Some(x), Some(y)) => Some(((wa * x).powi(2) + (wb * y).powi(2)).sqrt()),
            _ => None,
        },
    }
}

/// `pairdrag park`: every unfinished run of the campaign folder with a checkpoint gets its
/// closed segments digested into a leg ([`park`]), so that run.json,
/// checkpoint.bin and legs/ carry it to another machine. Each run is parked holding its run
/// lock, so no runner can start it meanwhile; a run another process holds is reported, not
/// parked. One run's failure does not stop the others: every run's outcome is returned.
pub fn park_campaign(
    campaign_dir: &Path,
    opts: &AnalyzeOptions,
) -> Result<ParkOutcomes, AnalyzeError> {
    let path = campaign_dir.join(MANIFEST);
    let manifest: Manifest =
        pairdrag_io::read_json(&path).map_err(|e| AnalyzeError::input(&path, e.to_string()))?;
    let mut outcomes = Vec::new();
    for r in &manifest.runs {
        let folder = campaign_dir.join(&r.folder);
        if !folder.is_dir() || pairdrag_io::is_done(&folder) {
            continue;
        }
        let lock = open_lock(campaign_dir, r.index)
            .map_err(|e| AnalyzeError::input(&lock_path(campaign_dir, r.index), e.to_string()));
        let outcome = lock.and_then(|f| match f.try_lock() {
            Ok(()) => park(&folder, opts).map_err(|e| e.in_run(&folder)),
            Err(std::fs::TryLockError::WouldBlock) => Err(AnalyzeError::input(
                &folder,
                "is running in another process; stop it before parking".into(),
            )),
            Err(std::fs::TryLockError::Error(e)) => Err(AnalyzeError::input(
                &lock_path(campaign_dir, r.index),
                e.to_string(),
            )),
        });
        outcomes.push((r.id.clone(), outcome));
    }
    Ok(outcomes)
}

/// Each unfinished run's id and what parking it did.
pub type ParkOutcomes = Vec<(String, Result<Parked, AnalyzeError>)>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_join_as_weighted_means_with_independent_errors() {
        let e = |mean, err| Estimate { mean, err };
        // 100 samples then 300: weights 1/4 and 3/4
        let j = join_estimates(&e(1.0, Some(0.3)), 100.0, &e(4.0, Some(0.4)), 300.0);
        assert_eq!(j.mean, 0.25 * 1.0 + 0.75 * 4.0);
        let err = ((0.25f64 * 0.3).powi(2) + (0.75f64 * 0.4).powi(2)).sqrt();
        assert_eq!(j.err, Some(err));
        let j = join_estimates(&e(2.0, None), 100.0, &e(5.0, Some(1.0)), 300.0);
        assert_eq!(j, e(0.25 * 2.0 + 0.75 * 5.0, None));
        assert!(per_frame("voronoi.coordination") && per_frame("string_order"));
        assert!(!per_frame("contact_coordination"));
    }
}
