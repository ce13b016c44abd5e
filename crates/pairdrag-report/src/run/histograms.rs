//! Force histograms and thresholds: bins, the high-force cut and the bond subsets.

use std::path::Path;

use pairdrag_analysis::fit::Histogram;
use pairdrag_analysis::partial::{BondSubset, Split};
use pairdrag_core::{Bond, BondClass};
use serde::Deserialize;

use super::meta::RunMeta;
use crate::{AnalyzeError, AnalyzeOptions};

/// |f| histograms of one bond set, by lubrication class (0 = compression, 1 = extension), for
/// all bonds and for bonds with coats in contact.
#[derive(Clone, Debug, serde::Serialize, Deserialize)]
pub struct ForceHistograms {
    pub all: [Histogram; 2],
    pub contact: [Histogram; 2],
}

impl ForceHistograms {
    pub(super) fn new(width: f64) -> Result<Self, AnalyzeError> {
        let h = || Histogram::new(width).map_err(AnalyzeError::analysis);
        Ok(ForceHistograms {
            all: [h()?, h()?],
            contact: [h()?, h()?],
        })
    }

    pub(super) fn add(&mut self, b: &Bond) {
        let k = class_index(b.class);
        let f = b.f_lub.abs();
        self.all[k].add(f);
        if b.in_contact {
            self.contact[k].add(f);
        }
    }

    /// Adds another replica's histograms, at the coarser width when they differ
    /// ([`merge_histograms`]).
    pub fn merge(&mut self, o: &ForceHistograms) -> Result<(), AnalyzeError> {
        for k in 0..2 {
            merge_histograms(&mut self.all[k], &o.all[k])?;
            merge_histograms(&mut self.contact[k], &o.contact[k])?;
        }
        Ok(())
    }
}

pub fn class_index(c: BondClass) -> usize {
    match c {
        BondClass::Compression => 0,
        BondClass::Extension => 1,
    }
}

/// Force thresholds of one run, from quantiles of its production-window |f_lub| distribution.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Thresholds {
    /// Bin width of the run's force histograms, kT/d ([`force_bin_width`]).
    pub bin_width: f64,
    /// Quantiles of the force-cluster graphs: `cluster_quantiles`, plus `high_force_quantile`
    /// (whose clusters are followed for the deformation tensor) when it is not among them.
    pub quantiles: Vec<f64>,
    /// The |f_lub| threshold of each of `quantiles`, kT/d.
    pub clusters: Vec<f64>,
}

/// First pass: only the `strain` and `f_lub` columns, production window.
pub fn force_thresholds(
    bonds_path: &Path,
    meta: &RunMeta,
    opts: &AnalyzeOptions,
) -> Result<Thresholds, AnalyzeError> {
    let warmup = meta.config.run.warmup_strain;
    let read_error = |e: pairdrag_io::IoError| AnalyzeError::input(bonds_path, e.to_string());
    // Pass 1a: the largest force fixes the bin width (bounded bin count).
    let mut largest = 0.0f64;
    pairdrag_io::for_each_f64_columns(bonds_path, &["strain", "f_lub"], |c| {
        for (strain, f) in c[0].iter().zip(c[1]) {
            if *strain >= warmup && f.is_finite() {
                largest = largest.max(f.abs());
            }
        }
        Ok(())
    })
    .map_err(read_error)?;
    let width = force_bin_width(histogram_pe(meta), largest);
    let mut h = Histogram::new(width).map_err(AnalyzeError::analysis)?;
    pairdrag_io::for_each_f64_columns(bonds_path, &["strain", "f_lub"], |c| {
        for (strain, f) in c[0].iter().zip(c[1]) {
            if *strain >= warmup {
                h.add(f.abs());
            }
        }
        Ok(())
    })
    .map_err(read_error)?;
    let mut quantiles = opts.cluster_quantiles.clone();
    if !quantiles.contains(&opts.high_force_quantile) {
        quantiles.push(opts.high_force_quantile);
    }
    let clusters = quantiles
        .iter()
        .map(|&q| {
            h.quantile(q)
                .map_err(|e| AnalyzeError::analysis(format!("|f_lub| quantile {q}: {e}")))
        })
        .collect::<Result<_, _>>()?;
    Ok(Thresholds {
        bin_width: width,
        quantiles,
        clusters,
    })
}

/// The partial-stress subsets of Table 1, in output order.
pub fn partial_subsets(high_force: f64) -> Vec<(BondSubset, Split)> {
    vec![
        (BondSubset::Contact, Split::LubricationClass),
        (BondSubset::Contact, Split::NetForceSign),
        (BondSubset::ForceAbove(high_force), Split::LubricationClass),
        (BondSubset::ForceAbove(high_force), Split::NetForceSign),
    ]
}

/// Most bins of a force histogram (2 MB of counts each).
pub const MAX_FORCE_BINS: f64 = 262_144.0;

/// Force-histogram bin width: forces scale with Pe, so Pe/100 kT/d keeps ~100 bins per decay
/// length at every Pe (1 kT/d at Pe = 100; never below 0.01 kT/d), doubled as often as needed
/// to keep the largest force `largest` within [`MAX_FORCE_BINS`] bins (so a few outliers
/// cannot cost memory). Widths are the Pe rule times a power of two, so replicas merge.
pub fn force_bin_width(pe: f64, largest: f64) -> f64 {
    let mut w = (pe / 100.0).max(0.01);
    while largest / w > MAX_FORCE_BINS {
        w *= 2.0;
    }
    w
}

/// The Pe of [`force_bin_width`]: the run's Pe under rate control; under stress control the
/// realised ⟨Pe⟩ rounded to 100 × a power of two, so that the widths of replicas (whose ⟨Pe⟩
/// differ) stay powers of two apart and their histograms merge.
pub fn histogram_pe(meta: &RunMeta) -> f64 {
    match meta.shear_stress {
        None => meta.pe,
        // 2^k with k ≥ −6, so that the 0.01 kT/d floor of the width never applies
        Some(_) => 100.0 * (meta.pe / 100.0).log2().round().max(-6.0).exp2(),
    }
}

/// Merges `b` into `a`, first coarsening the finer one when their widths differ by a power of
/// two (replicas with different largest forces).
pub fn merge_histograms(a: &mut Histogram, b: &Histogram) -> Result<(), AnalyzeError> {
    let coarsen = |h: &Histogram, width: f64| -> Result<Histogram, AnalyzeError> {
        let ratio = width / h.width;
        let factor = ratio.round() as usize;
        if !factor.is_power_of_two() || (ratio - factor as f64).abs() > 1e-9 * ratio {
            return Err(AnalyzeError::analysis(format!(
                "force histograms of bin widths {} and {width} kT/d cannot be merged: their \
                 ratio is not a power of two",
                h.width
            )));
        }
        let mut out = Histogram::new(width).map_err(AnalyzeError::analysis)?;
        out.counts = h.counts.chunks(factor).map(|c| c.iter().sum()).collect();
        out.rejected = h.rejected;
        Ok(out)
    };
    if a.width < b.width {
        *a = coarsen(a, b.width)?;
    }
    if b.width < a.width {
        a.merge(&coarsen(b, a.width)?)
            .map_err(AnalyzeError::analysis)
    } else {
        a.merge(b).map_err(AnalyzeError::analysis)
    }
}
