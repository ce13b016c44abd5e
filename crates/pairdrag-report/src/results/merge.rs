//! Accumulators → results: merged over the replicas of a grid point, then fitted.

use std::collections::BTreeMap;

use pairdrag_analysis::fit::{fit_exponential, fit_two_exponentials, Histogram, TwoExpFit};
use pairdrag_analysis::particle_stress::{autocorrelation_strain, StressHistory};
use pairdrag_analysis::radii::all_equal;
use pairdrag_analysis::structure::SqMap;
use serde::{Deserialize, Serialize};

use super::types::{
    mean_err, ClassFit, DeformationResults, Estimate, ForceResults, GraphResults, HistoryResults,
    PhiResults, Results, SqResults,
};
use crate::run::{ForceHistograms, GraphAcc, RunAccumulator};
use crate::{AnalyzeError, AnalyzeOptions};

/// The parts of [`RunAccumulator`] that merge over replicas (kept in a run's digest).
#[derive(Serialize, Deserialize)]
pub struct Mergeable {
    pub forces: ForceHistograms,
    pub voronoi_forces: ForceHistograms,
    pub local_phi: Histogram,
    pub local_phi_high: Histogram,
    pub local_phi_sums: [(f64, f64); 2],
    pub local_phi_volumes: (f64, f64),
    /// Some replica has unequal radii.
    pub unequal_radii: bool,
    pub sq: SqMap,
    pub sq_high: SqMap,
    pub frames: u64,
    pub graphs: Vec<GraphAcc>,
    pub deformation: [Vec<(usize, f64, f64)>; 2],
    pub deformation_window: Vec<f64>,
    pub history: Option<StressHistory>,
    pub history_start: f64,
}

impl Mergeable {
    /// Takes the mergeable parts of a finished run (no copies).
    pub fn of(acc: RunAccumulator) -> Mergeable {
        Mergeable {
            unequal_radii: !all_equal(&acc.meta.radii),
            local_phi_volumes: acc.local_phi_volumes,
            forces: acc.forces,
            voronoi_forces: acc.voronoi_forces,
            local_phi: acc.local_phi,
            local_phi_high: acc.local_phi_high,
            local_phi_sums: acc.local_phi_sums,
            sq: acc.sq,
            sq_high: acc.sq_high,
            frames: acc.frames,
            graphs: acc.graphs,
            deformation: acc.deformation,
            deformation_window: acc.deformation_window,
            history: acc.history,
            history_start: acc.history_start,
        }
    }

    /// Adds another replica; the stress history stays the first replica's.
    pub fn merge(&mut self, o: &Mergeable) -> Result<(), AnalyzeError> {
        let e = |m: String| AnalyzeError::analysis(m);
        self.forces.merge(&o.forces)?;
        self.voronoi_forces.merge(&o.voronoi_forces)?;
        self.local_phi
            .merge(&o.local_phi)
            .map_err(|x| e(x.to_string()))?;
        self.local_phi_high
            .merge(&o.local_phi_high)
            .map_err(|x| e(x.to_string()))?;
        for (a, b) in self.local_phi_sums.iter_mut().zip(o.local_phi_sums) {
            a.0 += b.0;
            a.1 += b.1;
        }
        self.local_phi_volumes.0 += o.local_phi_volumes.0;
        self.local_phi_volumes.1 += o.local_phi_volumes.1;
        self.unequal_radii |= o.unequal_radii;
        self.sq.merge(&o.sq).map_err(|x| e(x.to_string()))?;
        self.sq_high
            .merge(&o.sq_high)
            .map_err(|x| e(x.to_string()))?;
        self.frames += o.frames;
        for (a, b) in self.graphs.iter_mut().zip(&o.graphs) {
            a.gyration.merge(&b.gyration);
        }
        for (a, b) in self.deformation.iter_mut().zip(&o.deformation) {
            a.extend_from_slice(b);
        }
        self.deformation_window
            .extend_from_slice(&o.deformation_window);
        if self.history.is_none() {
            self.history = o.history.clone();
            self.history_start = o.history_start;
        }
        Ok(())
    }
}

/// Density (centre, count/(total·w)) of the non-empty bins after merging `group` bins at a time.
fn grouped_density(h: &Histogram, group: usize) -> Vec<(f64, f64)> {
    let total = h.total();
    let w = h.width * group as f64;
    h.counts
        .chunks(group)
        .enumerate()
        .filter(|(_, c)| c.iter().any(|&x| x > 0))
        .map(|(k, c)| {
            let n: u64 = c.iter().sum();
            ((k as f64 + 0.5) * w, n as f64 / (total as f64 * w))
        })
        .collect()
}

/// At most `max_bins` bins up to the last non-empty one (for figures and JSON).
fn rebin(h: &Histogram, max_bins: usize) -> Vec<(f64, f64)> {
    let used = h.counts.iter().rposition(|&c| c > 0).map_or(0, |k| k + 1);
    grouped_density(h, used.div_ceil(max_bins).max(1))
}

/// Bins of (about) `width`, a whole number of the histogram's bins.
fn rebin_to_width(h: &Histogram, width: f64) -> Vec<(f64, f64)> {
    grouped_density(h, ((width / h.width).round() as usize).max(1))
}

fn class_fit(
    class: &'static str,
    all: &Histogram,
    contact: &Histogram,
    opts: &AnalyzeOptions,
) -> ClassFit {
    let (two, two_err) = match fit_two_exponentials(all, 0.0) {
        Ok(f) => (Some(f), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let tail = all
        .quantile(opts.tail_quantile)
        .ok()
        .and_then(|cut| fit_exponential(all, cut).ok());
    let contact_only = fit_exponential(contact, 0.0).ok();
    let n_contact = contact.total();
    // Only a decisive two-component fit (finite errors, ΔAIC > 10) has a high-force component
    // to compare with the contacts.
    let decisive = |f: &TwoExpFit| {
        f.delta_aic > 10.0
            && [f.weight1_err, f.f1_err, f.f2_err]
                .iter()
                .all(|e| e.is_finite())
    };
    let (share, r_contact, r_other) = match &two {
        Some(f) if all.total() > 0 && decisive(f) => {
            let high = (1.0 - f.weight1) * f.n as f64;
            let share = (high > 0.0).then(|| n_contact as f64 / high);
            // Σ_k n_k r₂(f_k) over bin centres, for contacts and for the rest.
            let mut sum_c = 0.0;
            let mut sum_o = 0.0;
            for (k, (&na, &nc)) in all
                .counts
                .iter()
                .zip(contact.counts.iter().chain(std::iter::repeat(&0)))
                .enumerate()
            {
                if na == 0 {
                    continue;
                }
                let r = f.high_force_responsibility((k as f64 + 0.5) * all.width);
                sum_c += nc as f64 * r;
                sum_o += (na - nc) as f64 * r;
            }
            let n_other = all.total() - n_contact;
            (
                share,
                (n_contact > 0).then(|| sum_c / n_contact as f64),
                (n_other > 0).then(|| sum_o / n_other as f64),
            )
        }
        _ => (None, None, None),
    };
    ClassFit {
        class: class.to_string(),
        bonds: all.total(),
        contact_bonds: n_contact,
        two_exponentials: two,
        two_exponentials_error: two_err,
        tail,
        contact_only,
        contact_share_of_high_component: share,
        high_component_responsibility_contact: r_contact,
        high_component_responsibility_other: r_other,
        density: rebin(all, 120),
        contact_density: rebin(contact, 120)
            .into_iter()
            .map(|(f, d)| (f, d * n_contact as f64 / all.total().max(1) as f64))
            .collect(),
    }
}

fn force_results(h: &ForceHistograms, opts: &AnalyzeOptions) -> ForceResults {
    ForceResults {
        bin_width: h.all[0].width,
        classes: vec![
            class_fit("compression", &h.all[0], &h.contact[0], opts),
            class_fit("extension", &h.all[1], &h.contact[1], opts),
        ],
    }
}

fn peak_of(h: &Histogram) -> Option<f64> {
    rebin_to_width(h, 0.01)
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|p| p.0)
}

fn phi_results(m: &Mergeable) -> PhiResults {
    let (all, high, sums) = (&m.local_phi, &m.local_phi_high, &m.local_phi_sums);
    let means = |h: &Histogram, (sum, inv): (f64, f64)| {
        let n = h.total() as f64;
        if n > 0.0 {
            (Some(sum / n), Some(n / inv))
        } else {
            (None, None)
        }
    };
    let (mean, harmonic_mean) = means(all, sums[0]);
    let (high_force_mean, high_force_harmonic_mean) = means(high, sums[1]);
    PhiResults {
        particles: all.total(),
        mean,
        harmonic_mean,
        volume_fraction: (m.unequal_radii && m.local_phi_volumes.1 > 0.0)
            .then(|| m.local_phi_volumes.0 / m.local_phi_volumes.1),
        peak: peak_of(all),
        high_force_particles: high.total(),
        high_force_mean,
        high_force_harmonic_mean,
        high_force_peak: peak_of(high),
        histogram: rebin_to_width(all, 0.01),
        high_force_histogram: rebin_to_width(high, 0.01),
    }
}

fn deformation_results(m: &Mergeable, deformation: &[(usize, f64, f64)]) -> DeformationResults {
    let ratio: Vec<f64> = deformation.iter().map(|d| d.1).collect();
    let large: Vec<f64> = deformation
        .iter()
        .filter(|d| d.0 >= 10)
        .map(|d| d.1)
        .collect();
    let rotation: Vec<f64> = deformation.iter().map(|d| d.2).collect();
    DeformationResults {
        clusters: deformation.len(),
        mean_window: mean_err(&m.deformation_window).map(|e| e.mean),
        affine_ratio: mean_err(&ratio),
        affine_ratio_large: mean_err(&large),
        min_affine_ratio_large: large.iter().copied().reduce(f64::min),
        rotation_ratio: mean_err(&rotation),
    }
}

/// The results that come from the mergeable parts (everything but the scalars).
pub fn results_of(
    m: &Mergeable,
    scalars: BTreeMap<String, Estimate>,
    opts: &AnalyzeOptions,
) -> Results {
    let ring = 2.0 * std::f64::consts::PI;
    Results {
        scalars,
        forces: force_results(&m.forces, opts),
        voronoi_forces: force_results(&m.voronoi_forces, opts),
        local_phi: phi_results(m),
        structure: SqResults {
            frames: m.frames,
            peak: m.sq.peak(ring),
            high_force_peak: m.sq_high.peak(ring),
            map: m.sq.mean(),
            high_force_map: m.sq_high.mean(),
        },
        gyration: m
            .graphs
            .iter()
            .map(|g| GraphResults {
                name: g.graph.name(),
                graph: g.graph.clone(),
                scaling: g.gyration.finish(4.0),
            })
            .collect(),
        deformation: [
            deformation_results(m, &m.deformation[0]),
            deformation_results(m, &m.deformation[1]),
        ],
        stress_history: m.history.as_ref().map(|h| {
            let per_particle: Vec<f64> = (0..h.tracked.len())
                .filter_map(|slot| autocorrelation_strain(&h.min_series(slot)).ok().flatten())
                .collect();
            HistoryResults {
                start_strain: m.history_start,
                correlation_strain: mean_err(&per_particle).map(|e| e.mean),
                extreme_correlation_strain: autocorrelation_strain(&h.most_compressive_series())
                    .ok()
                    .flatten(),
                history: h.clone(),
            }
        }),
    }
}
