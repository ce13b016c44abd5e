//! Clusters of a threshold graph, their gyration tensors and the scaling of the gyration
//! eigenvalues with cluster size (docs/model.md §8.4).

use pairdrag_core::LeesEdwardsBox;

use crate::network::{check_box, lattice_shift, spanning_forest, Edge, NetworkError};
use crate::tensor::Sym3;

/// A connected component of a threshold graph.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Cluster {
    /// Particle indices, ascending.
    pub members: Vec<u32>,
    /// Unwrapped position of each member (same order) relative to the first member, accumulated
    /// from the edge vectors along a BFS spanning tree (docs/model.md §8.4). For a percolating
    /// cluster this is one of many inconsistent unwrappings.
    pub unwrapped: Vec<[f64; 3]>,
    /// The cluster wraps the periodic box: some loop of its edges closes with a nonzero lattice
    /// shift (docs/model.md §8.3). Its unwrapping, gyration tensor and deformation are then
    /// meaningless, so callers leave it out of those.
    pub wraps: bool,
}

/// Connected components with at least `min_size` particles of the graph `edges` (docs/model.md
/// §8.4). The caller selects the edges (|f_b| > f_thr, or h < h_thr); M = members.len().
/// Each component is unwrapped by accumulating edge vectors along a BFS spanning tree from its
/// lowest index (neighbours in edge order), so the result is deterministic. Sorted by size
/// descending, then by smallest member. Isolated particles are clusters of size 1. A cluster
/// `wraps` when an edge closes a loop whose mismatch u_i + vector − u_j is a nonzero lattice
/// vector of `bx` (as in [`crate::network::percolation`]).
/// Errors: as `percolation` (bad box, index out of range, non-finite vector, a mismatch that is
/// not a lattice vector of `bx`).
pub fn clusters(
    bx: &LeesEdwardsBox,
    n_particles: usize,
    edges: &[Edge],
    min_size: usize,
) -> Result<Vec<Cluster>, NetworkError> {
    check_box(bx)?;
    let forest = spanning_forest(n_particles, edges)?;
    let mut wraps = vec![false; forest.components.len()];
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let u = forest.unwrapped[i];
        let mismatch = [
            u[0] + e.vector[0] - forest.unwrapped[j][0],
            u[1] + e.vector[1] - forest.unwrapped[j][1],
            u[2] + e.vector[2] - forest.unwrapped[j][2],
        ];
        if lattice_shift(bx, mismatch)? != [0, 0, 0] {
            wraps[forest.component_of[i] as usize] = true;
        }
    }
    let mut out: Vec<Cluster> = forest
        .components
        .iter()
        .zip(&wraps)
        .filter(|(m, _)| m.len() >= min_size)
        .map(|(bfs_order, &wraps)| {
            let mut members = bfs_order.clone();
            members.sort_unstable();
            let root = forest.unwrapped[members[0] as usize];
            let unwrapped = members
                .iter()
                .map(|&k| {
                    let u = forest.unwrapped[k as usize];
                    [u[0] - root[0], u[1] - root[1], u[2] - root[2]]
                })
                .collect();
            Cluster {
                members,
                unwrapped,
                wraps,
            }
        })
        .collect();
    // components come out in order of their smallest member; a stable sort keeps that order
    // among equal sizes
    out.sort_by_key(|c| std::cmp::Reverse(c.members.len()));
    Ok(out)
}

/// Gyration tensor G = (1/M) Σ_k δr_k δr_kᵀ with δr_k = r_k − r_cm (docs/model.md §8.4); its
/// eigenvalues λ₁ ≥ λ₂ ≥ λ₃ (`Sym3::eigenvalues`) are squared principal lengths and
/// tr G = R_g². The centre of mass is subtracted first (two passes) to avoid cancellation.
pub fn gyration_tensor(points: &[[f64; 3]]) -> Result<Sym3, NetworkError> {
    if points.is_empty() {
        return Err(NetworkError::EmptyPoints);
    }
    if let Some(index) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(NetworkError::NonFinitePoint { index });
    }
    let m = points.len() as f64;
    let mut cm = [0.0; 3];
    for p in points {
        for a in 0..3 {
            cm[a] += p[a];
        }
    }
    let cm = cm.map(|c| c / m);
    let mut g = Sym3::default();
    for p in points {
        let d = [p[0] - cm[0], p[1] - cm[1], p[2] - cm[2]];
        g.add_assign(&Sym3::dyad(1.0, d, d));
    }
    Ok(g.scaled(1.0 / m))
}

/// λ ≈ prefactor · M^exponent.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PowerLaw {
    pub exponent: f64,
    /// Standard error of the least-squares slope (from the scatter about the line).
    pub exponent_err: f64,
    pub prefactor: f64,
    /// Number of bins in the fit.
    pub points: usize,
}

/// Clusters of one logarithmic size bin.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GyrationBin {
    /// Mean cluster size M in the bin.
    pub m_mean: f64,
    pub clusters: u64,
    /// Mean gyration eigenvalues λ₁ ≥ λ₂ ≥ λ₃ over the bin's clusters.
    pub lambda: [f64; 3],
    /// Principal radii √λ_i (of the mean λ_i; rounding-level negative λ read as 0).
    pub radius: [f64; 3],
}

/// Gyration eigenvalues against cluster size and their power-law fits λ_i ∝ M^ν_i.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GyrationScaling {
    /// Non-empty bins, ascending in M.
    pub bins: Vec<GyrationBin>,
    pub fits: [Option<PowerLaw>; 3],
}

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct BinSums {
    clusters: u64,
    m_sum: u64,
    lambda_sum: [f64; 3],
}

/// Bins clusters by size and averages their gyration eigenvalues (docs/model.md §8.4).
///
/// Bins are logarithmic with ratio 2^(1/2): bin k holds the sizes with 2^k ≤ M² < 2^(k+1)
/// (integer arithmetic, so the bin edges are exact). Accumulate per sample, `merge` in a fixed
/// order, then `finish`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GyrationAccumulator {
    bins: Vec<BinSums>,
}

/// Eigenvalues below this fraction of λ₁ are rounding noise (e.g. λ₂ of a straight rod) and
/// are left out of the fits, whose logarithm they would dominate.
const LAMBDA_FLOOR: f64 = 1e-12;

impl GyrationAccumulator {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a cluster through its unwrapped positions; clusters with M < 2 have no extent and
    /// are skipped.
    pub fn add(&mut self, cluster: &Cluster) -> Result<(), NetworkError> {
        self.add_points(&cluster.unwrapped)
    }

    /// Adds the gyration eigenvalues of one cluster given by its unwrapped positions (M ≥ 2;
    /// smaller point sets are skipped).
    pub fn add_points(&mut self, points: &[[f64; 3]]) -> Result<(), NetworkError> {
        let m = points.len() as u64;
        if m < 2 {
            return Ok(());
        }
        let lambda = gyration_tensor(points)?.eigenvalues();
        let k = (m * m).ilog2() as usize;
        if self.bins.len() <= k {
            self.bins.resize(k + 1, BinSums::default());
        }
        let b = &mut self.bins[k];
        b.clusters += 1;
        b.m_sum += m;
        for (s, l) in b.lambda_sum.iter_mut().zip(lambda) {
            *s += l;
        }
        Ok(())
    }

    /// Adds another accumulator's sums (merge in a fixed order for bit-identical results).
    pub fn merge(&mut self, other: &GyrationAccumulator) {
        if self.bins.len() < other.bins.len() {
            self.bins.resize(other.bins.len(), BinSums::default());
        }
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            a.clusters += b.clusters;
            a.m_sum += b.m_sum;
            for (s, t) in a.lambda_sum.iter_mut().zip(b.lambda_sum) {
                *s += t;
            }
        }
    }

    /// Bin means and the fits λ_i = prefactor · M^ν_i: ordinary least squares of ln⟨λ_i⟩ on
    /// ln⟨M⟩ over the bins with ⟨M⟩ ≥ `min_m`, at least 2 clusters and ⟨λ_i⟩ > 10⁻¹² ⟨λ₁⟩.
    /// The slope's standard error is √(Σ residual² / (n − 2) / Σ (x − x̄)²), so a fit needs
    /// n ≥ 3 bins (otherwise `None`). The error reflects the bin-to-bin scatter, including
    /// any curvature of the log–log curve.
    pub fn finish(&self, min_m: f64) -> GyrationScaling {
        let bins: Vec<GyrationBin> = self
            .bins
            .iter()
            .filter(|b| b.clusters > 0)
            .map(|b| {
                let n = b.clusters as f64;
                let lambda = b.lambda_sum.map(|s| s / n);
                GyrationBin {
                    m_mean: b.m_sum as f64 / n,
                    clusters: b.clusters,
                    lambda,
                    radius: lambda.map(|l| l.max(0.0).sqrt()),
                }
            })
            .collect();
        let fits = [0, 1, 2].map(|i| {
            let (xs, ys): (Vec<f64>, Vec<f64>) = bins
                .iter()
                .filter(|b| {
                    b.m_mean >= min_m
                        && b.clusters >= 2
                        && b.lambda[i] > 0.0
                        && b.lambda[i] > LAMBDA_FLOOR * b.lambda[0]
                })
                .map(|b| (b.m_mean.ln(), b.lambda[i].ln()))
                .unzip();
            fit_line(&xs, &ys)
        });
        GyrationScaling { bins, fits }
    }
}

/// Least-squares line y = a + ν x through n ≥ 3 points, as a power law (prefactor e^a).
fn fit_line(xs: &[f64], ys: &[f64]) -> Option<PowerLaw> {
    let n = xs.len();
    if n < 3 {
        return None;
    }
    let xm = xs.iter().sum::<f64>() / n as f64;
    let ym = ys.iter().sum::<f64>() / n as f64;
    let sxx: f64 = xs.iter().map(|x| (x - xm).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - xm) * (y - ym)).sum();
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    let ssr: f64 = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| (y - intercept - slope * x).powi(2))
        .sum();
    Some(PowerLaw {
        exponent: slope,
        exponent_err: (ssr / (n - 2) as f64 / sxx).sqrt(),
        prefactor: intercept.exp(),
        points: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::rng::SplitMix64;

    fn rod(m: usize) -> Vec<[f64; 3]> {
        (0..m).map(|k| [k as f64, 0.0, 0.0]).collect()
    }

    #[test]
    fn gyration_of_a_rod_is_exact() {
        for m in [2usize, 3, 10, 64] {
            let g = gyration_tensor(&rod(m)).unwrap();
            let l = g.eigenvalues();
            let expect = ((m * m - 1) as f64) / 12.0;
            assert!((l[0] - expect).abs() <= 1e-14 * expect, "{m}: {l:?}");
            assert!(l[1].abs() < 1e-12 && l[2].abs() < 1e-12, "{l:?}");
        }
        // a square tilted in the x–z plane: G = ¼[[1,0,1],[0,2,0],[1,0,1]], eigenvalues ½, ½, 0
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let sq = [
            [h, 0.0, h],
            [-h, 0.0, -h],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        let l = gyration_tensor(&sq).unwrap().eigenvalues();
        for (a, b) in l.iter().zip([0.5, 0.5, 0.0]) {
            assert!((a - b).abs() < 1e-14, "{l:?}");
        }
        assert_eq!(gyration_tensor(&[]), Err(NetworkError::EmptyPoints));
        assert_eq!(
            gyration_tensor(&[[0.0; 3], [f64::INFINITY, 0.0, 0.0]]),
            Err(NetworkError::NonFinitePoint { index: 1 })
        );
    }

    #[test]
    fn rods_scale_as_m_squared() {
        let mut acc = GyrationAccumulator::new();
        for m in 4..=64 {
            acc.add_points(&rod(m)).unwrap();
        }
        let s = acc.finish(4.0);
        let fit = s.fits[0].unwrap();
        assert!((fit.exponent - 2.0).abs() < 0.05, "{fit:?}");
        // bins 4..=11 of M² (M = 4…63, the M = 64 bin has one rod only)
        assert_eq!(fit.points, 8);
        // λ₂ = λ₃ = 0 exactly: no fit
        assert!(s.fits[1].is_none() && s.fits[2].is_none(), "{:?}", s.fits);
        // the first bin holds M = 4, 5: exact means
        let b = s.bins[0];
        assert_eq!((b.clusters, b.m_mean), (2, 4.5));
        let lam = (15.0 / 12.0 + 24.0 / 12.0) / 2.0;
        assert!((b.lambda[0] - lam).abs() < 1e-14 && (b.radius[0] - lam.sqrt()).abs() < 1e-14);
    }

    /// A random walk of m points with unit steps in uniformly random directions.
    fn random_walk(rng: &mut SplitMix64, m: usize) -> Vec<[f64; 3]> {
        let mut p = [0.0; 3];
        let mut out = Vec::with_capacity(m);
        for _ in 0..m {
            out.push(p);
            let v = [rng.normal(), rng.normal(), rng.normal()];
            let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            for a in 0..3 {
                p[a] += v[a] / r;
            }
        }
        out
    }

    #[test]
    fn random_walks_scale_as_m() {
        // One size per bin from 16 to 256 (ratio 1.5), 400 walks each. A gyration eigenvalue
        // of a random walk fluctuates by less than its mean, so each bin mean has relative
        // error below 1/√400 = 5%, and the slope over ln(256/16) ≈ 2.8 with 9 bins has a
        // standard error of about 0.01 (the fit reports 0.005–0.014 over seeds 1–5, whose
        // exponents all lie within 0.02 of 1). 0.05 allows ~4σ plus the finite-size curvature
        // at small M.
        let mut rng = SplitMix64::new(0x5eed_0001);
        let mut acc = GyrationAccumulator::new();
        for m in [16usize, 24, 32, 48, 64, 96, 128, 192, 256] {
            for _ in 0..400 {
                acc.add_points(&random_walk(&mut rng, m)).unwrap();
            }
        }
        let s = acc.finish(16.0);
        for fit in &s.fits {
            let fit = fit.unwrap();
            assert_eq!(fit.points, 9);
            assert!((fit.exponent - 1.0).abs() < 0.05, "{fit:?}");
            assert!(fit.exponent_err < 0.03, "{fit:?}");
        }
        // ⟨tr G⟩ = ⟨R_g²⟩ = (M² − 1)/(6M) exactly for a freely jointed chain of M points
        for b in &s.bins {
            let m = b.m_mean;
            let expect = (m * m - 1.0) / (6.0 * m);
            let tr: f64 = b.lambda.iter().sum();
            assert!((tr / expect - 1.0).abs() < 0.1, "{b:?} {expect}");
        }
    }

    #[test]
    fn merge_equals_adding_everything() {
        let mut rng = SplitMix64::new(7);
        let walks: Vec<_> = (0..20).map(|k| random_walk(&mut rng, 3 + k)).collect();
        let mut all = GyrationAccumulator::new();
        let (mut a, mut b) = (GyrationAccumulator::new(), GyrationAccumulator::new());
        for (k, w) in walks.iter().enumerate() {
            all.add_points(w).unwrap();
            if k < 10 {
                a.add_points(w)
            } else {
                b.add_points(w)
            }
            .unwrap();
        }
        a.merge(&b);
        let (x, y) = (all.finish(2.0), a.finish(2.0));
        assert_eq!(x.bins.len(), y.bins.len());
        for (p, q) in x.bins.iter().zip(&y.bins) {
            assert_eq!((p.clusters, p.m_mean), (q.clusters, q.m_mean));
            for i in 0..3 {
                assert!((p.lambda[i] - q.lambda[i]).abs() <= 1e-12 * p.lambda[0]);
            }
        }
        // single points are skipped
        let mut c = GyrationAccumulator::new();
        c.add_points(&[[1.0, 2.0, 3.0]]).unwrap();
        assert!(c.finish(1.0).bins.is_empty());
    }

    #[test]
    fn clusters_are_components_unwrapped_across_the_boundary() {
        // Box of length 10 in x: 8 — 9 — 0 wraps across x = Lx; 2 — 3 — 4 — 2 is a triangle;
        // 5 and 7 pair up; 1 and 6 are isolated.
        let e = |i, j, vector| Edge { i, j, vector };
        let edges = [
            e(3, 4, [0.0, 1.0, 0.0]),
            e(9, 0, [1.0, 0.0, 0.0]), // 9 at x = 9.5, 0 at x = 0.5
            e(8, 9, [1.0, 0.0, 0.0]),
            e(2, 3, [1.0, 0.0, 0.0]),
            e(4, 2, [-1.0, -1.0, 0.0]),
            e(7, 5, [0.0, 0.0, -1.0]),
        ];
        let bx = LeesEdwardsBox::new([10.0, 10.0, 10.0]);
        let cs = clusters(&bx, 10, &edges, 2).unwrap();
        assert!(cs.iter().all(|c| !c.wraps));
        let members: Vec<&[u32]> = cs.iter().map(|c| c.members.as_slice()).collect();
        assert_eq!(members, [&[0, 8, 9][..], &[2, 3, 4], &[5, 7]]);
        // relative to member 0 (x = 0.5): 8 sits two bonds back, 9 one bond back
        assert_eq!(
            cs[0].unwrapped,
            [[0.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
        );
        assert_eq!(
            cs[1].unwrapped,
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]
        );
        assert_eq!(cs[2].unwrapped, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        // min_size 1 adds the isolated particles, after the larger clusters, by index
        let all = clusters(&bx, 10, &edges, 1).unwrap();
        let singles: Vec<u32> = all[3..].iter().map(|c| c.members[0]).collect();
        assert_eq!(singles, [1, 6]);
        assert!(matches!(
            clusters(&bx, 5, &edges, 1),
            Err(NetworkError::IndexOutOfRange { .. })
        ));
    }

    #[test]
    fn a_chain_closing_through_the_box_wraps() {
        // Four particles at x = 0.5, 3, 5.5, 8 in a box of Lx = 10 with bonds of +2.5 along x:
        // the last bond, 3 → 0, closes the ring through x = Lx (mismatch one a₁). A separate
        // pair does not wrap.
        let bx = LeesEdwardsBox {
            lengths: [10.0, 6.0, 6.0],
            offset: 1.7,
        };
        let e = |i, j, x| Edge {
            i,
            j,
            vector: [x, 0.0, 0.0],
        };
        let edges = [
            e(0, 1, 2.5),
            e(1, 2, 2.5),
            e(2, 3, 2.5),
            e(3, 0, 2.5),
            e(4, 5, 1.0),
        ];
        let cs = clusters(&bx, 6, &edges, 2).unwrap();
        assert_eq!(cs.len(), 2);
        assert!(cs[0].wraps && cs[0].members == [0, 1, 2, 3]);
        assert!(!cs[1].wraps);
        // a mismatch that is no lattice vector of this box is an error
        let bad = [e(0, 1, 2.5), e(1, 0, 2.5)];
        assert!(matches!(
            clusters(&bx, 2, &bad, 2),
            Err(NetworkError::NotALatticeVector { .. })
        ));
    }
}
