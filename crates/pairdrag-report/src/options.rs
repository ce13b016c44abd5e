//! Settings of the analysis (`pairdrag analyze` flags and their defaults).

use serde::{Deserialize, Serialize};

/// Settings of the analysis. Defaults are the choices documented in ARCHITECTURE.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalyzeOptions {
    /// |f_lub| threshold (kT/d) of Table 1's high-force subset (the paper's Pe = 100 rows):
    /// 2×10³ kT/d as in the paper (docs/model.md §7.4).
    pub high_force: f64,
    /// The followed force clusters of the deformation tensor are bonds with |f_lub| above this
    /// quantile of the run's |f_lub| distribution. Quantiles, not absolute forces, because
    /// forces grow ~50-fold from Pe = 100 to 1000 and one absolute threshold selects everyone
    /// or no one.
    pub high_force_quantile: f64,
    /// High-force particles (partial S(q), local-φ histogram): this fraction of the particles
    /// of each frame, those with the largest maximum bond |f_lub|.
    pub high_force_particle_fraction: f64,
    /// Gap threshold (d) of the gap cluster graph h < h_thr (docs/model.md §8.4).
    pub gap_threshold: f64,
    /// Thresholds of the force-cluster graphs (docs/model.md §8.4), as quantiles of |f_lub|.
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
    /// Voronoi faces at or below this area (d²) do not make neighbours (docs/model.md §8.1).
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
