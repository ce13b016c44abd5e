//! Accumulators → results: scalars with errors, force fits, local φ, S(q), cluster scaling,
//! deformation and stress history, per run and merged over the replicas of a grid point.

use std::collections::BTreeMap;
use std::path::Path;

use pairdrag_analysis::clusters::GyrationScaling;
use pairdrag_analysis::fit::{fit_exponential, fit_two_exponentials, ExpFit, Histogram, TwoExpFit};
use pairdrag_analysis::partial::{
    batch_means, ratio_of_means, BondSubset, HalfResult, MeanErr, PartialStress, Split,
};
use pairdrag_analysis::particle_stress::{autocorrelation_strain, StressHistory};
use pairdrag_analysis::radii::all_equal;
use pairdrag_analysis::structure::{SqMap, SqPoint};
use pairdrag_core::units::RELATIVE_VISCOSITY_FACTOR;
use serde::{Deserialize, Serialize};

use crate::run::{ForceHistograms, Graph, GraphAcc, RunAccumulator};
use crate::{foreign, AnalyzeError, AnalyzeOptions};

/// A mean with its standard error (`None` when it cannot be estimated).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// JSON writes a NaN mean as null; it reads back as NaN.
    #[serde(deserialize_with = "null_as_nan")]
    pub mean: f64,
    pub err: Option<f64>,
}

/// A JSON number, or null (what serde_json writes for NaN and ±∞) as NaN.
pub(crate) fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl From<MeanErr> for Estimate {
    fn from(m: MeanErr) -> Self {
        Estimate {
            mean: m.mean,
            err: m.err,
        }
    }
}

/// Fits of one class (compression or extension) of one bond set (docs/model.md §8.2).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ClassFit {
    pub class: String,
    pub bonds: u64,
    pub contact_bonds: u64,
    /// Sum of two exponentials by binned maximum likelihood on f ≥ 0.
    #[serde(deserialize_with = "foreign::option_two_exp_fit")]
    pub two_exponentials: Option<TwoExpFit>,
    pub two_exponentials_error: Option<String>,
    /// Single exponential on the tail f ≥ the `tail_quantile` quantile.
    #[serde(deserialize_with = "foreign::option_exp_fit")]
    pub tail: Option<ExpFit>,
    /// Single exponential fitted to the contact bonds alone, f ≥ 0.
    #[serde(deserialize_with = "foreign::option_exp_fit")]
    pub contact_only: Option<ExpFit>,
    /// N_contact / ((1 − w) N): 1 when the high-force component is exactly the contacts.
    pub contact_share_of_high_component: Option<f64>,
    /// Mean posterior probability of the f₂ component over contact / non-contact bonds.
    pub high_component_responsibility_contact: Option<f64>,
    pub high_component_responsibility_other: Option<f64>,
    /// P(|f|) on a coarse grid (≤ 120 bins) for figures: (f, density over all bonds of the class).
    pub density: Vec<(f64, f64)>,
    pub contact_density: Vec<(f64, f64)>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ForceResults {
    /// Bin width of the fitted histograms, kT/d.
    pub bin_width: f64,
    pub classes: Vec<ClassFit>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PhiResults {
    pub particles: u64,
    /// Arithmetic mean of φᵢ.
    pub mean: Option<f64>,
    /// 1/⟨1/φᵢ⟩ = N (π/6) / Σ Vᵢ for equal spheres: exactly the box φ when the cells tile the
    /// box (a check).
    pub harmonic_mean: Option<f64>,
    /// Unequal radii only: Σ (4/3)π aᵢ³ / Σ Vᵢ, exactly the box φ when the (radical) cells
    /// tile the box (the check that replaces `harmonic_mean`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume_fraction: Option<f64>,
    /// Centre of the fullest bin of a 0.01-wide rebinning.
    pub peak: Option<f64>,
    pub high_force_particles: u64,
    pub high_force_mean: Option<f64>,
    pub high_force_harmonic_mean: Option<f64>,
    pub high_force_peak: Option<f64>,
    /// (φ, density) on 0.01 bins.
    pub histogram: Vec<(f64, f64)>,
    pub high_force_histogram: Vec<(f64, f64)>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SqResults {
    pub frames: u64,
    /// Largest frame-averaged S inside the first neighbour ring, |q| ≤ 2π/d.
    #[serde(deserialize_with = "foreign::option_sq_point")]
    pub peak: Option<SqPoint>,
    #[serde(deserialize_with = "foreign::option_sq_point")]
    pub high_force_peak: Option<SqPoint>,
    #[serde(deserialize_with = "foreign::vec_sq_point")]
    pub map: Vec<SqPoint>,
    #[serde(deserialize_with = "foreign::vec_sq_point")]
    pub high_force_map: Vec<SqPoint>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct DeformationResults {
    /// Contact clusters (M ≥ 4, not wrapping the box) followed over one frame interval.
    pub clusters: usize,
    pub mean_window: Option<f64>,
    /// max |eig E_c| / (Δγ/2), all followed clusters and those with M ≥ 10.
    pub affine_ratio: Option<Estimate>,
    pub affine_ratio_large: Option<Estimate>,
    pub min_affine_ratio_large: Option<f64>,
    /// ½(A_xy − A_yx) / (Δγ/2): 1 for the affine rotation.
    pub rotation_ratio: Option<Estimate>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GraphResults {
    pub name: String,
    pub graph: Graph,
    /// Gyration scaling of the clusters that do not wrap the box.
    #[serde(deserialize_with = "foreign::GyrationScalingDef::deserialize")]
    pub scaling: GyrationScaling,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HistoryResults {
    pub start_strain: f64,
    /// Strain lag where the autocorrelation of a tracked particle's λ_min drops below 1/e,
    /// averaged over the tracked particles that have one.
    pub correlation_strain: Option<f64>,
    /// The same for the system's most compressive eigenvalue (an extreme over particles).
    pub extreme_correlation_strain: Option<f64>,
    pub history: StressHistory,
}

/// Everything reported for one run or one grid point.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Results {
    pub scalars: BTreeMap<String, Estimate>,
    pub forces: ForceResults,
    pub voronoi_forces: ForceResults,
    pub local_phi: PhiResults,
    pub structure: SqResults,
    /// One per cluster graph: contact, gap, force quantiles.
    pub gyration: Vec<GraphResults>,
    /// Contact clusters, then high-force clusters.
    pub deformation: [DeformationResults; 2],
    pub stress_history: Option<HistoryResults>,
}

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

fn mean_err(values: &[f64]) -> Option<Estimate> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let err = (values.len() >= 2).then(|| {
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (var / n).sqrt()
    });
    Some(Estimate { mean, err })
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

fn put(map: &mut BTreeMap<String, Estimate>, key: impl Into<String>, e: Estimate) {
    map.insert(key.into(), e);
}

fn series(map: &mut BTreeMap<String, Estimate>, key: &str, values: &[f64], blocks: usize) {
    if let Ok(m) = batch_means(values, blocks) {
        put(map, key, m.into());
    }
}

pub fn subset_key(subset: &BondSubset, split: &Split) -> String {
    let s = match subset {
        BondSubset::Contact => "contact",
        BondSubset::ForceAbove(_) => "high_force",
        BondSubset::All => "all",
    };
    let p = match split {
        Split::LubricationClass => "lub_class",
        Split::NetForceSign => "net_sign",
    };
    format!("table1.{s}.{p}")
}

fn half(map: &mut BTreeMap<String, Estimate>, prefix: &str, h: &HalfResult) {
    put(map, format!("{prefix}.visco"), h.sigma_xy_over_pe.into());
    put(map, format!("{prefix}.n1_over_pe"), h.n1_over_pe.into());
    put(map, format!("{prefix}.n2_over_pe"), h.n2_over_pe.into());
    let exact = |v| Estimate { mean: v, err: None };
    put(
        map,
        format!("{prefix}.bonds_per_sample"),
        exact(h.mean_bonds),
    );
    if let Some(f) = h.fraction_of_all_bonds {
        put(map, format!("{prefix}.fraction_of_bonds"), exact(f));
    }
    if let Some(f) = &h.fabric {
        put(map, format!("{prefix}.fabric_x"), exact(f.axis[0]));
        put(map, format!("{prefix}.fabric_y"), exact(f.axis[1]));
        put(
            map,
            format!("{prefix}.fabric_angle_deg"),
            exact(f.angle_deg),
        );
    }
}

/// summary.json's whole-run means (and `<key>_err` errors) of a run folder; none without one.
pub fn summary_scalars(folder: &Path) -> BTreeMap<String, Estimate> {
    let mut map = BTreeMap::new();
    let summary_path = folder.join("summary.json");
    if let Ok(summary) = pairdrag_io::read_json::<serde_json::Value>(&summary_path) {
        for key in [
            "viscosity",
            "relative_viscosity",
            "n1_over_pe",
            "n2_over_pe",
            "brownian_viscosity",
            "cg_iterations_per_solve",
            "steps_per_strain",
            "wall_seconds_per_strain",
        ] {
            if let Some(mean) = summary.get(key).and_then(|v| v.as_f64()) {
                let err = summary.get(format!("{key}_err")).and_then(|v| v.as_f64());
                put(&mut map, key, Estimate { mean, err });
            }
        }
    }
    map
}

/// Scalars of one run: summary.json's means, production-window series with batch-means errors,
/// Table 1 and the stress split by part.
pub fn run_scalars(
    acc: &RunAccumulator,
    opts: &AnalyzeOptions,
) -> Result<BTreeMap<String, Estimate>, AnalyzeError> {
    let folder = &acc.meta.folder;
    let mut map = summary_scalars(folder);
    let b = opts.blocks;
    series(&mut map, "contact_fraction", &acc.contact_fraction, b);
    series(
        &mut map,
        "contact_coordination",
        &acc.contact_coordination,
        b,
    );
    series(
        &mut map,
        "voronoi.contact_fraction",
        &acc.voronoi_contact_fraction,
        b,
    );
    series(
        &mut map,
        "voronoi.contact_coordination",
        &acc.voronoi_contact_coordination,
        b,
    );
    series(
        &mut map,
        "voronoi.coordination",
        &acc.voronoi_coordination,
        b,
    );
    series(
        &mut map,
        "voronoi.pairs_with_pair_term",
        &acc.voronoi_pairs_with_pair_term,
        b,
    );
    series(
        &mut map,
        "voronoi.pair_terms_that_are_voronoi",
        &acc.pair_terms_that_are_voronoi,
        b,
    );
    series(&mut map, "percolating_fraction", &acc.percolates, b);
    series(
        &mut map,
        "percolation_dimension",
        &acc.percolation_dimension,
        b,
    );
    series(
        &mut map,
        "largest_contact_cluster_fraction",
        &acc.largest_contact_cluster,
        b,
    );
    series(&mut map, "string_order", &acc.string_order, b);
    series(
        &mut map,
        "criterion.contact_gap_median",
        &acc.contact_gap_median,
        b,
    );
    series(&mut map, "criterion.gamma_tau_c", &acc.gamma_tau_c, b);
    for g in &acc.graphs {
        let key = format!("clusters.{}.wrapping_fraction", g.graph.name());
        series(&mut map, &key, &g.wrapping_fraction, b);
    }

    partial_scalars(&mut map, &acc.partial, &acc.meta, b)?;
    stress_part_scalars(&mut map, acc, b)?;
    Ok(map)
}

/// Table 1's scalars of the partial-stress accumulators (docs/model.md §7.4): each subset's
/// compression / extension / total σxy/Pe, N₁/Pe, N₂/Pe, bond counts and fabric, and the
/// extension share of N₁.
pub fn partial_scalars(
    map: &mut BTreeMap<String, Estimate>,
    partial: &[PartialStress],
    meta: &crate::run::RunMeta,
    blocks: usize,
) -> Result<(), AnalyzeError> {
    let volume = meta.volume();
    for p in partial {
        let r = p
            .finish(volume, meta.pe, blocks)
            .map_err(|e| AnalyzeError::analysis(e.to_string()).in_run(&meta.folder))?;
        let key = subset_key(&r.subset, &r.split);
        half(map, &format!("{key}.compression"), &r.compression);
        half(map, &format!("{key}.extension"), &r.extension);
        half(map, &format!("{key}.total"), &r.total);
        if let Some(s) = r.extension_n1_share {
            put(
                map,
                format!("{key}.extension_n1_share"),
                Estimate { mean: s, err: None },
            );
        }
    }
    Ok(())
}

/// σxy/Pe and N1/Pe of each stress part over the production window (docs/model.md §7.3), with
/// Pe = the run's [`crate::run::RunMeta::pe`]. For a stress-controlled run these, and the
/// flow-curve scalars, are time averages over the production window: `viscosity` =
/// ⟨σxy⟩_t/⟨γ̇⟩_t, `relative_viscosity` = 1 + (3π/4)·that, `n1_over_pe`, `n2_over_pe`,
/// `brownian_viscosity` likewise, and `shear_rate` = Δγ/Δt (batch-means errors; the delta
/// method for the ratios).
fn stress_part_scalars(
    map: &mut BTreeMap<String, Estimate>,
    acc: &RunAccumulator,
    blocks: usize,
) -> Result<(), AnalyzeError> {
    let path = acc.meta.folder.join(pairdrag_io::STRESS_FILE);
    if !path.exists() {
        return Ok(());
    }
    let rows =
        pairdrag_io::read_stress(&path).map_err(|e| AnalyzeError::input(&path, e.to_string()))?;
    let warmup = acc.meta.config.run.warmup_strain;
    let pe = acc.meta.pe;
    let rows: Vec<_> = rows.into_iter().filter(|r| r.strain >= warmup).collect();
    type Part = fn(&pairdrag_io::StressRow) -> pairdrag_core::StressTensor;
    let parts: [(&str, Part); 4] = [
        ("coat_lubrication", |r| r.parts.coat_lubrication),
        ("outer_lubrication", |r| r.parts.outer_lubrication),
        ("spring", |r| r.parts.spring),
        ("brownian", |r| r.parts.brownian),
    ];
    if acc.meta.shear_stress.is_none() {
        for (name, part) in parts {
            let xy: Vec<f64> = rows.iter().map(|r| part(r).xy / pe).collect();
            let n1: Vec<f64> = rows.iter().map(|r| part(r).n1() / pe).collect();
            series(map, &format!("stress_parts.{name}.visco"), &xy, blocks);
            series(map, &format!("stress_parts.{name}.n1_over_pe"), &n1, blocks);
        }
        return Ok(());
    }
    // Stress control: samples are spaced in strain while the rate fluctuates, so averages
    // are over time. Sample i ≥ 1 stands for the interval (t_{i−1}, t_i] of duration Δt_i and
    // strain Δγ_i; ⟨x⟩_t/⟨γ̇⟩_t = Σ x_i Δt_i / Σ Δγ_i (as summary.json,
    // `pairdrag_core::summary::per_strain_time_average`). A plain mean over samples would
    // weight fast-flowing stretches by their strain instead of their duration.
    let dt: Vec<f64> = rows.windows(2).map(|w| w[1].time - w[0].time).collect();
    let dg: Vec<f64> = rows.windows(2).map(|w| w[1].strain - w[0].strain).collect();
    let later = rows.get(1..).unwrap_or(&[]);
    let per_strain = |of: &dyn Fn(&pairdrag_io::StressRow) -> f64| {
        let x: Vec<f64> = later.iter().zip(&dt).map(|(r, t)| of(r) * t).collect();
        ratio_of_means(&x, &dg, blocks).ok()
    };
    if let Ok(m) = ratio_of_means(&dg, &dt, blocks) {
        put(map, "shear_rate", m.into());
    }
    for (name, part) in parts {
        if let Some(m) = per_strain(&|r| part(r).xy) {
            put(map, format!("stress_parts.{name}.visco"), m.into());
        }
        if let Some(m) = per_strain(&|r| part(r).n1()) {
            put(map, format!("stress_parts.{name}.n1_over_pe"), m.into());
        }
    }
    type Of = fn(&pairdrag_io::StressRow) -> f64;
    let ratios: [(&str, Of); 4] = [
        ("viscosity", |r| r.total.xy),
        ("n1_over_pe", |r| r.total.n1()),
        ("n2_over_pe", |r| r.total.n2()),
        ("brownian_viscosity", |r| r.parts.brownian.xy),
    ];
    // summary.json's values are replaced by these (the same definition, recomputed from the
    // file so that every scalar of the analysis has one source)
    for key in ratios.iter().map(|r| r.0).chain(["relative_viscosity"]) {
        map.remove(key);
    }
    for (key, of) in ratios {
        if let Some(m) = per_strain(&of) {
            if key == "viscosity" {
                let relative = Estimate {
                    mean: 1.0 + RELATIVE_VISCOSITY_FACTOR * m.mean,
                    err: m.err.map(|e| RELATIVE_VISCOSITY_FACTOR * e),
                };
                put(map, "relative_viscosity", relative);
            }
            put(map, key, m.into());
        }
    }
    Ok(())
}

/// Mean over replicas with the standard error of that mean (spread / √R) when R ≥ 2; a single
/// replica keeps its own (batch-means) error.
pub fn aggregate(runs: &[&BTreeMap<String, Estimate>]) -> BTreeMap<String, Estimate> {
    let mut keys: Vec<&String> = runs.iter().flat_map(|m| m.keys()).collect();
    keys.sort();
    keys.dedup();
    let mut out = BTreeMap::new();
    for key in keys {
        let values: Vec<Estimate> = runs.iter().filter_map(|m| m.get(key)).copied().collect();
        let e = if values.len() == 1 {
            values[0]
        } else {
            let means: Vec<f64> = values.iter().map(|v| v.mean).collect();
            mean_err(&means).expect("non-empty")
        };
        out.insert(key.clone(), e);
    }
    out
}

/// Scalars taken from the histogram-based results (fits, peaks, exponents), so they are
/// averaged over replicas like the others.
pub fn fit_scalars(map: &mut BTreeMap<String, Estimate>, r: &Results) {
    fit_scalars_prefixed(map, r, "");
}

/// The same scalars from a grid point's pooled (merged) histograms, under `pooled.`.
pub fn fit_scalars_pooled(r: &mut Results) {
    let mut map = std::mem::take(&mut r.scalars);
    fit_scalars_prefixed(&mut map, r, "pooled.");
    r.scalars = map;
}

fn fit_scalars_prefixed(map: &mut BTreeMap<String, Estimate>, r: &Results, prefix: &str) {
    let with = |mean: f64, err: f64| Estimate {
        mean,
        err: err.is_finite().then_some(err),
    };
    let exact = |mean: f64| Estimate { mean, err: None };
    for (set, forces) in [("force", &r.forces), ("voronoi_force", &r.voronoi_forces)] {
        for c in &forces.classes {
            let k = format!("{prefix}{set}.{}", c.class);
            if let Some(f) = &c.two_exponentials {
                put(map, format!("{k}.weight1"), with(f.weight1, f.weight1_err));
                put(map, format!("{k}.f1"), with(f.f1, f.f1_err));
                put(map, format!("{k}.f2"), with(f.f2, f.f2_err));
                put(map, format!("{k}.delta_aic"), exact(f.delta_aic));
            }
            if let Some(t) = &c.tail {
                put(map, format!("{k}.tail_scale"), with(t.scale, t.scale_err));
            }
            if let Some(t) = &c.contact_only {
                put(
                    map,
                    format!("{k}.contact_scale"),
                    with(t.scale, t.scale_err),
                );
            }
            if let Some(s) = c.contact_share_of_high_component {
                put(
                    map,
                    format!("{k}.contact_share_of_high_component"),
                    exact(s),
                );
            }
            if let Some(s) = c.high_component_responsibility_contact {
                put(map, format!("{k}.high_responsibility_contact"), exact(s));
            }
            if let Some(s) = c.high_component_responsibility_other {
                put(map, format!("{k}.high_responsibility_other"), exact(s));
            }
        }
    }
    let phi = &r.local_phi;
    for (key, v) in [
        ("local_phi.mean", phi.mean),
        ("local_phi.harmonic_mean", phi.harmonic_mean),
        ("local_phi.volume_fraction", phi.volume_fraction),
        ("local_phi.peak", phi.peak),
        ("local_phi.high_force_mean", phi.high_force_mean),
        ("local_phi.high_force_peak", phi.high_force_peak),
    ] {
        if let Some(v) = v {
            put(map, format!("{prefix}{key}"), exact(v));
        }
    }
    for (key, p) in [
        ("sq.peak", &r.structure.peak),
        ("sq.high_force_peak", &r.structure.high_force_peak),
    ] {
        if let Some(p) = p {
            put(map, format!("{prefix}{key}.s"), exact(p.s));
            put(map, format!("{prefix}{key}.qx"), exact(p.qx));
            put(map, format!("{prefix}{key}.qy"), exact(p.qy));
        }
    }
    let graphs: Vec<(String, &GyrationScaling)> = r
        .gyration
        .iter()
        .map(|g| (format!("gyration.{}", g.name), &g.scaling))
        .collect();
    for (key, g) in graphs {
        for (i, fit) in g.fits.iter().enumerate() {
            if let Some(f) = fit {
                put(
                    map,
                    format!("{prefix}{key}.nu{}", i + 1),
                    with(f.exponent, f.exponent_err),
                );
            }
        }
    }
    for (name, d) in ["contact", "force"].iter().zip(&r.deformation) {
        let k = format!("{prefix}deformation.{name}");
        if let Some(e) = d.affine_ratio_large {
            put(map, format!("{k}.affine_ratio_large"), e);
        }
        if let Some(e) = d.affine_ratio {
            put(map, format!("{k}.affine_ratio"), e);
        }
        if let Some(e) = d.rotation_ratio {
            put(map, format!("{k}.rotation_ratio"), e);
        }
        if let Some(v) = d.min_affine_ratio_large {
            put(map, format!("{k}.min_affine_ratio_large"), exact(v));
        }
    }
    if let Some(c) = r
        .stress_history
        .as_ref()
        .and_then(|h| h.extreme_correlation_strain)
    {
        put(
            map,
            format!("{prefix}stress_history.extreme_correlation_strain"),
            exact(c),
        );
    }
    if let Some(c) = r.stress_history.as_ref().and_then(|h| h.correlation_strain) {
        put(
            map,
            format!("{prefix}stress_history.correlation_strain"),
            exact(c),
        );
    }
}
