//! What the analysis reports per run and per grid point: the result types and `Estimate`.

use std::collections::BTreeMap;

use pairdrag_analysis::clusters::GyrationScaling;
use pairdrag_analysis::fit::{ExpFit, TwoExpFit};
use pairdrag_analysis::partial::MeanErr;
use pairdrag_analysis::particle_stress::StressHistory;
use pairdrag_analysis::structure::SqPoint;
use serde::{Deserialize, Serialize};

use crate::foreign;
use crate::foreign::null_as_nan;
use crate::run::Graph;

/// A mean with its standard error (`None` when it cannot be estimated).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// JSON writes a NaN mean as null; it reads back as NaN.
    #[serde(deserialize_with = "null_as_nan")]
    pub mean: f64,
    pub err: Option<f64>,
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

/// Mean and standard error over `values` (no error for one value); None for none.
pub(super) fn mean_err(values: &[f64]) -> Option<Estimate> {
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
