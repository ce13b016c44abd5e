//! Legs: an unfinished run carried to another machine by its checkpoint alone.
//!
//! A run longer than one machine's life (a Pe = 10⁴ run takes ~8 h) would lose everything it
//! wrote with that machine. `pairdrag park` digests the closed segments of an unfinished run
//! (those its checkpoint vouches for) into `legs/<from>-<to>.json.gz` and removes them; with
//! run.json and checkpoint.bin that is a few MB to carry or commit. On the next machine the run
//! resumes from the checkpoint (segments `0..from` are not needed: see `run.rs`), and when it
//! finishes its analysis is the legs' digests followed by the digest of its final Parquet
//! files, which hold the last leg's rows only (ARCHITECTURE.md, "Run digests").
//!
//! Joining legs ([`RunDigest::append`]): histograms, S(q) maps, cluster and deformation
//! statistics merge exactly as replicas do; the stress history is the last leg's; a scalar is
//! the mean of the legs' values weighted by their production samples, n_k/n, with the error
//! √Σ(n_k/n · e_k)² of independent blocks (legs are ≥ tens of strain units, far longer than a
//! correlation time). For a mean over samples the joined mean equals the whole run's; what
//! differs from one uninterrupted analysis is that each leg takes its force-bin width and its
//! |f_lub| quantile thresholds from its own rows, that batch means are formed within legs, and
//! that a ratio of means (a stress-controlled run's σ/Pe, the N₁ split) becomes a weighted
//! mean of the legs' ratios.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::digest::{RunDigest, DIGEST_VERSION};
use super::results::Estimate;
use super::{AnalyzeError, AnalyzeOptions};

/// Folder of a run's leg digests.
pub const LEGS_DIR: &str = "legs";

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
}

fn leg_path(folder: &Path, from: u32, to: u32) -> PathBuf {
    folder
        .join(LEGS_DIR)
        .join(format!("{from:05}-{to:05}.json.gz"))
}

/// The run's legs in segment order, checked to follow each other from segment 0.
pub fn read_legs(folder: &Path) -> Result<Vec<Leg>, AnalyzeError> {
    let dir = folder.join(LEGS_DIR);
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| AnalyzeError::input(&dir, e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".json.gz"))
        .collect();
    names.sort();
    let mut legs: Vec<Leg> = Vec::with_capacity(names.len());
    for path in names {
        let leg: Leg = super::digest::read_gz_json(&path)?;
        if leg.version != DIGEST_VERSION {
            return Err(AnalyzeError::input(
                &path,
                format!(
                    "leg of digest version {} but this analysis writes version \
                     {DIGEST_VERSION}; the run's earlier rows cannot be re-analysed",
                    leg.version
                ),
            ));
        }
        let expected = legs.last().map_or(0, |l| l.to);
        if leg.from != expected || leg.to <= leg.from {
            return Err(AnalyzeError::input(
                &path,
                format!(
                    "leg covers segments {}..{} but the legs before it end at {expected}",
                    leg.from, leg.to
                ),
            ));
        }
        legs.push(leg);
    }
    Ok(legs)
}

/// Segments `0..digested_segments` of the run are in its legs (0 without legs).
pub fn digested_segments(folder: &Path) -> Result<u32, AnalyzeError> {
    Ok(read_legs(folder)?.last().map_or(0, |l| l.to))
}

/// Removes the legs of a run that starts over (its checkpoint was not usable).
pub fn remove_legs(folder: &Path) -> std::io::Result<()> {
    let dir = folder.join(LEGS_DIR);
    if dir.exists() {
        std::fs::remove_dir_all(dir)?;
    }
    Ok(())
}

/// What [`park`] did with a run.
#[derive(Debug, PartialEq)]
pub enum Parked {
    /// Segments `from..to` digested into a new leg and removed.
    Leg { from: u32, to: u32, samples: u64 },
    /// Nothing new since the last leg (or no checkpoint yet).
    Nothing,
}

/// Digests the segments of the unfinished run `folder` that its checkpoint vouches for and
/// that no leg holds yet, writes them as a leg, then removes those segments. The run must
/// not be running. The leg is written before anything is removed, so a crash loses nothing.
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
    let to = ckpt.segments;
    if to <= from {
        return Ok(Parked::Nothing);
    }
    // the leg's rows as final Parquet files, in a scratch run folder beside the run
    let scratch = folder.join(LEGS_DIR).join("scratch");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).map_err(|e| AnalyzeError::input(&scratch, e.to_string()))?;
    let run_json = folder.join("run.json");
    std::fs::copy(&run_json, scratch.join("run.json"))
        .map_err(|e| AnalyzeError::input(&run_json, e.to_string()))?;
    let meta = super::run::read_meta(folder)?;
    let options = pairdrag_io::WriterOptions::from_output(&meta.config.output, Vec::new());
    pairdrag_io::merge_segment_range(folder, from, to, &scratch, &options)
        .map_err(|e| AnalyzeError::input(folder, e.to_string()))?;
    let acc = super::run::analyze_run(&scratch, opts).map_err(|e| e.in_run(folder))?;
    let bond_rows = acc.bond_rows;
    let samples = acc.samples;
    let digest = if samples == 0 {
        None
    } else {
        let mut d = RunDigest::of(acc, opts)?;
        d.meta.folder = folder.to_path_buf();
        Some(d)
    };
    let leg = Leg {
        version: DIGEST_VERSION,
        from,
        to,
        bond_rows,
        digest,
    };
    super::digest::write_gz_json(&leg_path(folder, from, to), &leg)?;
    let _ = std::fs::remove_dir_all(&scratch);
    for k in from..to {
        let d = folder.join(pairdrag_io::PARTS_DIR).join(format!("{k:05}"));
        std::fs::remove_dir_all(&d).map_err(|e| AnalyzeError::input(&d, e.to_string()))?;
    }
    Ok(Parked::Leg { from, to, samples })
}

/// Joins the legs of a run (in order) and the digest of its final Parquet files.
pub fn join(legs: Vec<Leg>, last: RunDigest) -> Result<RunDigest, AnalyzeError> {
    let mut joined: Option<RunDigest> = None;
    let mut warmup_rows = 0;
    for leg in legs {
        match (leg.digest, &mut joined) {
            (None, _) => warmup_rows += leg.bond_rows,
            (Some(d), None) => joined = Some(d),
            (Some(d), Some(j)) => j.append(d)?,
        }
    }
    let mut joined = match joined {
        None => last,
        Some(mut j) => {
            j.append(last)?;
            j
        }
    };
    joined.bond_rows += warmup_rows;
    Ok(joined)
}

impl RunDigest {
    /// Appends the next leg of the same run (see the module notes for the rules).
    pub fn append(&mut self, later: RunDigest) -> Result<(), AnalyzeError> {
        self.scalars = join_scalars(
            &self.scalars,
            (self.samples, self.frames),
            &later.scalars,
            (later.samples, later.frames),
        );
        let history = later.mergeable.history.clone();
        let history_start = later.mergeable.history_start;
        self.mergeable.merge(&later.mergeable)?;
        if history.is_some() {
            self.mergeable.history = history;
            self.mergeable.history_start = history_start;
        }
        self.bond_rows += later.bond_rows;
        self.samples += later.samples;
        self.frames += later.frames;
        // summary.json's whole-run values (and the realised rate) come with the last leg
        self.meta.pe = later.meta.pe;
        Ok(())
    }
}

/// Whether a scalar is a mean over frames (the Voronoi and S(q) measurements), not samples.
fn per_frame(key: &str) -> bool {
    key.starts_with("voronoi.") || key == "string_order"
}

/// Weighted means of two legs' scalars — by production samples, or by frames for the
/// per-frame ones — with errors as independent blocks; a key one leg lacks (summary.json's,
/// which only the finished run has) is the other leg's value.
fn join_scalars(
    a: &BTreeMap<String, Estimate>,
    (samples_a, frames_a): (u64, u64),
    b: &BTreeMap<String, Estimate>,
    (samples_b, frames_b): (u64, u64),
) -> BTreeMap<String, Estimate> {
    let mut out = a.clone();
    for (k, eb) in b {
        let (na, nb) = if per_frame(k) {
            (frames_a as f64, frames_b as f64)
        } else {
            (samples_a as f64, samples_b as f64)
        };
        let joined = match a.get(k) {
            None => *eb,
            Some(ea) if na + nb == 0.0 => *ea,
            Some(ea) => {
                let (wa, wb) = (na / (na + nb), nb / (na + nb));
                Estimate {
                    mean: wa * ea.mean + wb * eb.mean,
                    err: match (ea.err, eb.err) {
                        (Some(x), Some(y)) => Some(((wa * x).powi(2) + (wb * y).powi(2)).sqrt()),
                        _ => None,
                    },
                }
            }
        };
        out.insert(k.clone(), joined);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalars_join_as_sample_weighted_means_with_independent_errors() {
        let e = |mean, err| Estimate { mean, err };
        let a = BTreeMap::from([
            ("x".to_string(), e(1.0, Some(0.3))),
            ("y".to_string(), e(2.0, None)),
        ]);
        let b = BTreeMap::from([
            ("x".to_string(), e(4.0, Some(0.4))),
            ("y".to_string(), e(5.0, Some(1.0))),
            ("viscosity".to_string(), e(7.0, Some(0.1))),
        ]);
        // 100 samples then 300: weights 1/4 and 3/4
        let j = join_scalars(&a, (100, 10), &b, (300, 30));
        assert_eq!(j["x"].mean, 0.25 * 1.0 + 0.75 * 4.0);
        let err = ((0.25f64 * 0.3).powi(2) + (0.75f64 * 0.4).powi(2)).sqrt();
        assert_eq!(j["x"].err, Some(err));
        assert_eq!(j["y"], e(0.25 * 2.0 + 0.75 * 5.0, None));
        assert_eq!(j["viscosity"], e(7.0, Some(0.1)));
        assert_eq!(j.len(), 3);
        // per-frame scalars weigh by frames: 30 frames then 10 give 3/4 and 1/4
        let v = |m| BTreeMap::from([("voronoi.coordination".to_string(), e(m, None))]);
        let j = join_scalars(&v(14.0), (100, 30), &v(10.0), (300, 10));
        assert_eq!(j["voronoi.coordination"].mean, 0.75 * 14.0 + 0.25 * 10.0);
    }
}
