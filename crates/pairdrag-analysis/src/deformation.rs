//! Effective deformation tensor of a cluster over a short strain window (docs/model.md §8.5).

use pairdrag_core::vec3::sub;
use pairdrag_core::LeesEdwardsBox;

use crate::network::{check_box, lattice_shift, NetworkError};
use crate::tensor::Sym3;

/// Bad input to the deformation functions.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DeformationError {
    #[error("{what}: lengths {left} and {right} differ")]
    LengthMismatch {
        what: &'static str,
        left: usize,
        right: usize,
    },
    #[error("non-finite position or displacement")]
    NonFinite,
    #[error("strain window {0} must be finite and positive")]
    BadWindow(f64),
    #[error("all reference positions coincide")]
    Degenerate,
    #[error("box lengths differ between the frames: {start:?} and {end:?}")]
    BoxMismatch { start: [f64; 3], end: [f64; 3] },
    #[error("member {index} is outside the frame of {n} particles")]
    IndexOutOfRange { index: u32, n: usize },
    #[error(transparent)]
    Network(#[from] NetworkError),
}

/// Best affine description of a cluster's motion over a strain window.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Deformation {
    /// Displacement gradient A (rows: displacement component, columns: position component),
    /// Δr_k − Δr_cm ≈ A δr_k. Affine simple shear by Δγ: A = [[0, Δγ, 0], [0, 0, 0], [0, 0, 0]].
    pub a: [[f64; 3]; 3],
    /// Eigenvalues of E = (A + Aᵀ)/2, descending. Affine shear: Δγ/2, 0, −Δγ/2.
    pub strain_eigenvalues: [f64; 3],
    /// W_xy = ½(A_xy − A_yx), the xy component of the antisymmetric part W = (A − Aᵀ)/2.
    /// Sign: a small counter-clockwise rotation by θ about +z has A_xy = −θ, A_yx = +θ, so the
    /// rotation angle about +z is −W_xy. Affine shear gives W_xy = +Δγ/2, i.e. a rotation by
    /// −Δγ/2 about z, the solvent rotation Ω∞ = −(γ̇/2) e_z of docs/model.md §0.
    pub rotation_xy: f64,
    /// max_i |eig_i E| / (Δγ/2): 1 for affine motion, 0 for a rigid cluster.
    pub affine_ratio: f64,
}

/// The fit needs M ≥ 4 particles (docs/model.md §8.5).
const MIN_MEMBERS: usize = 4;
/// Eigenvalues of Σ δr δrᵀ below this fraction of the largest are treated as zero in the
/// pseudo-inverse (planar or linear clusters).
const PINV_CUTOFF: f64 = 1e-10;

/// Least-squares affine fit of a cluster's displacements (docs/model.md §8.5):
///
/// A = [Σ_k (Δr_k − Δr_cm) δr_kᵀ] [Σ_k δr_k δr_kᵀ]⁺,  δr_k = r_k − r_cm at t₀,
///
/// which minimises Σ_k |Δr_k − Δr_cm − A δr_k|² (the uniform translation drops out). The
/// pseudo-inverse ⁺ inverts Σ δr δrᵀ on its eigenvectors with eigenvalue above 10⁻¹⁰ of the
/// largest (the symmetric matrix's SVD), so a planar or linear cluster gives the in-plane
/// (in-line) gradient and zero columns along the missing directions.
///
/// `reference`: unwrapped cluster positions at t₀ (e.g. `Cluster::unwrapped`);
/// `displacement`: their displacements over the window, consistent with the same images (see
/// [`unwrap_displacements`]); `strain_window`: Δγ_w = γ̇ Δt > 0, used for the affine ratio.
/// Then E_c = (A + Aᵀ)/2 is compared with the affine eigenvalues ±Δγ_w/2, 0 and W_xy with the
/// affine +Δγ_w/2 (see [`Deformation::rotation_xy`] for the sign).
///
/// Returns `Ok(None)` for M < 4, `Err` for mismatched lengths, non-finite input, a bad window,
/// or coincident reference points.
pub fn affine_fit(
    reference: &[[f64; 3]],
    displacement: &[[f64; 3]],
    strain_window: f64,
) -> Result<Option<Deformation>, DeformationError> {
    if reference.len() != displacement.len() {
        return Err(DeformationError::LengthMismatch {
            what: "reference and displacement",
            left: reference.len(),
            right: displacement.len(),
        });
    }
    if !(strain_window.is_finite() && strain_window > 0.0) {
        return Err(DeformationError::BadWindow(strain_window));
    }
    let finite = |v: &[[f64; 3]]| v.iter().flatten().all(|c| c.is_finite());
    if !finite(reference) || !finite(displacement) {
        return Err(DeformationError::NonFinite);
    }
    if reference.len() < MIN_MEMBERS {
        return Ok(None);
    }
    let rc = mean(reference);
    let dc = mean(displacement);
    let mut s = Sym3::default();
    let mut c = [[0.0; 3]; 3];
    for (r, d) in reference.iter().zip(displacement) {
        let dr = sub(*r, rc);
        let dd = sub(*d, dc);
        s.add_assign(&Sym3::dyad(1.0, dr, dr));
        for (row, x) in c.iter_mut().zip(dd) {
            for (cell, y) in row.iter_mut().zip(dr) {
                *cell += x * y;
            }
        }
    }
    let (values, vectors) = s.eigen();
    // finite input: S is positive semi-definite, zero only for coincident points
    if values[0] <= 0.0 {
        return Err(DeformationError::Degenerate);
    }
    let mut s_pinv = [[0.0; 3]; 3];
    for (l, v) in values.iter().zip(vectors) {
        if *l > PINV_CUTOFF * values[0] {
            for p in 0..3 {
                for q in 0..3 {
                    s_pinv[p][q] += v[p] * v[q] / l;
                }
            }
        }
    }
    let mut a = [[0.0; 3]; 3];
    for p in 0..3 {
        for q in 0..3 {
            a[p][q] = (0..3).map(|k| c[p][k] * s_pinv[k][q]).sum();
        }
    }
    let e = Sym3([
        a[0][0],
        a[1][1],
        a[2][2],
        0.5 * (a[0][1] + a[1][0]),
        0.5 * (a[0][2] + a[2][0]),
        0.5 * (a[1][2] + a[2][1]),
    ]);
    let strain_eigenvalues = e.eigenvalues();
    let largest = strain_eigenvalues[0].abs().max(strain_eigenvalues[2].abs());
    Ok(Some(Deformation {
        a,
        strain_eigenvalues,
        rotation_xy: 0.5 * (a[0][1] - a[1][0]),
        affine_ratio: largest / (0.5 * strain_window),
    }))
}

fn mean(points: &[[f64; 3]]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in points {
        for a in 0..3 {
            m[a] += p[a];
        }
    }
    m.map(|c| c / points.len() as f64)
}

/// Displacements over a short window of the cluster members, from wrapped (Eulerian) frames,
/// consistent with the cluster's unwrapped `reference` geometry at t₀ (docs/model.md §8.5).
///
/// A wrapped position at time t is the continuous trajectory minus a lattice vector of the
/// lattice at t: an image above (y + Ly) moves with the affine flow, so its x shift grows with
/// the offset, and a particle that crossed y = Ly at t_c sits at r(t) − a₂(t) for all t > t_c.
/// Hence the true displacement of particle k (including the affine motion γ̇ y Δt) is the
/// minimum image, in the lattice at t₁ (`bx_end`), of w_k(t₁) − w_k(t₀).
///
/// The cluster's reference position of k is an image of its wrapped position,
/// ref_k − ref_0 = w_k − w_0 + n_k·a(t₀), found with the lattice at t₀ (`bx_start`). That image
/// moves with the affine flow too, by an extra n_k,y ΔΔx e_x, where ΔΔx = Δγ Ly is the change
/// of offset over the window, taken as (offset₁ − offset₀) wrapped into [−Lx/2, Lx/2). So the
/// returned displacement is min_image₁(w_k(t₁) − w_k(t₀)) + n_k,y ΔΔx e_x.
///
/// Validity (a short window): every true displacement, affine part Δγ y included, lies in the
/// minimum-image domain (|Δy| < Ly/2, then |Δx| < Lx/2 and |Δz| < Lz/2), and Δγ Ly < Lx/2.
///
/// `start`, `end`: all wrapped positions at t₀ and t₁; `members`: the cluster's particle
/// indices; `reference`: its unwrapped positions at t₀ in the same order (`Cluster::unwrapped`
/// from the t₀ bonds; any origin). For a single particle pass its own position (or zero).
pub fn unwrap_displacements(
    bx_start: &LeesEdwardsBox,
    bx_end: &LeesEdwardsBox,
    start: &[[f64; 3]],
    end: &[[f64; 3]],
    members: &[u32],
    reference: &[[f64; 3]],
) -> Result<Vec<[f64; 3]>, DeformationError> {
    check_box(bx_start)?;
    check_box(bx_end)?;
    if bx_start.lengths != bx_end.lengths {
        return Err(DeformationError::BoxMismatch {
            start: bx_start.lengths,
            end: bx_end.lengths,
        });
    }
    if start.len() != end.len() {
        return Err(DeformationError::LengthMismatch {
            what: "start and end frames",
            left: start.len(),
            right: end.len(),
        });
    }
    if members.len() != reference.len() {
        return Err(DeformationError::LengthMismatch {
            what: "members and reference",
            left: members.len(),
            right: reference.len(),
        });
    }
    if let Some(&index) = members.iter().find(|&&m| m as usize >= start.len()) {
        return Err(DeformationError::IndexOutOfRange {
            index,
            n: start.len(),
        });
    }
    let used_finite = members.iter().zip(reference).all(|(&m, r)| {
        let m = m as usize;
        [start[m], end[m], *r]
            .iter()
            .flatten()
            .all(|c| c.is_finite())
    });
    if !used_finite {
        return Err(DeformationError::NonFinite);
    }
    let Some(&first) = members.first() else {
        return Ok(Vec::new());
    };
    let lx = bx_start.lengths[0];
    let mut offset_change = bx_end.offset - bx_start.offset;
    offset_change -= lx * (offset_change / lx).round();

    let w0 = start[first as usize];
    let r0 = reference[0];
    members
        .iter()
        .zip(reference)
        .map(|(&m, r)| {
            let m = m as usize;
            let image = sub(sub(*r, r0), sub(start[m], w0));
            let n = lattice_shift(bx_start, image)?;
            let mut d = bx_end.minimum_image(sub(end[m], start[m]));
            d[0] += n[1] as f64 * offset_change;
            Ok(d)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::rng::SplitMix64;
    use pairdrag_core::vec3::{add, V3};

    fn random_cloud(seed: u64, m: usize, centre: V3, half: f64) -> Vec<V3> {
        let mut rng = SplitMix64::new(seed);
        (0..m)
            .map(|_| centre.map(|c| c + half * (2.0 * rng.uniform() - 1.0)))
            .collect()
    }

    fn apply(a: [[f64; 3]; 3], t: V3, points: &[V3]) -> Vec<V3> {
        points
            .iter()
            .map(|r| {
                let mut d = t;
                for p in 0..3 {
                    for q in 0..3 {
                        d[p] += a[p][q] * r[q];
                    }
                }
                d
            })
            .collect()
    }

    fn assert_matrix(a: [[f64; 3]; 3], b: [[f64; 3]; 3], tol: f64) {
        for p in 0..3 {
            for q in 0..3 {
                assert!((a[p][q] - b[p][q]).abs() < tol, "{a:?} vs {b:?}");
            }
        }
    }

    fn shear(g: f64) -> [[f64; 3]; 3] {
        [[0.0, g, 0.0], [0.0; 3], [0.0; 3]]
    }

    #[test]
    fn affine_shear_is_recovered_exactly() {
        let g = 0.02;
        let r = random_cloud(11, 30, [3.0, -2.0, 7.0], 1.5);
        let d = apply(shear(g), [0.3, -0.1, 0.05], &r);
        let f = affine_fit(&r, &d, g).unwrap().unwrap();
        assert_matrix(f.a, shear(g), 1e-12);
        for (e, x) in f.strain_eigenvalues.iter().zip([g / 2.0, 0.0, -g / 2.0]) {
            assert!((e - x).abs() < 1e-12, "{:?}", f.strain_eigenvalues);
        }
        assert!((f.affine_ratio - 1.0).abs() < 1e-12, "{}", f.affine_ratio);
        assert!((f.rotation_xy - g / 2.0).abs() < 1e-12);
    }

    #[test]
    fn any_linear_map_is_recovered() {
        let a = [
            [0.01, -0.03, 0.02],
            [0.004, -0.02, 0.015],
            [-0.01, 0.007, 0.01],
        ];
        let r = random_cloud(12, 12, [0.0; 3], 2.0);
        let f = affine_fit(&r, &apply(a, [1.0, 2.0, 3.0], &r), 0.05)
            .unwrap()
            .unwrap();
        assert_matrix(f.a, a, 1e-12);
        assert!((f.rotation_xy - 0.5 * (a[0][1] - a[1][0])).abs() < 1e-12);
    }

    #[test]
    fn rigid_rotation_has_no_strain() {
        // Counter-clockwise rotation by θ about +z plus a translation: A = R − I exactly, so
        // E = diag(cos θ − 1, cos θ − 1, 0) (second order, |E| = θ²/2) and W_xy = −sin θ.
        let theta: f64 = 1e-3;
        let (c, s) = (theta.cos(), theta.sin());
        let a = [[c - 1.0, -s, 0.0], [s, c - 1.0, 0.0], [0.0; 3]];
        let r = random_cloud(13, 20, [5.0, 5.0, 5.0], 1.0);
        let f = affine_fit(&r, &apply(a, [0.2, 0.0, -0.4], &r), 0.01)
            .unwrap()
            .unwrap();
        let expect = [0.0, c - 1.0, c - 1.0];
        for (e, x) in f.strain_eigenvalues.iter().zip(expect) {
            assert!((e - x).abs() < 1e-13, "{:?}", f.strain_eigenvalues);
            assert!(e.abs() <= 0.5 * theta * theta * (1.0 + 1e-6));
        }
        assert!((f.rotation_xy + s).abs() < 1e-13, "{}", f.rotation_xy);
        assert!(f.affine_ratio < theta, "{}", f.affine_ratio);
    }

    #[test]
    fn planar_cluster_uses_the_pseudo_inverse() {
        let g = 0.03;
        let r: Vec<V3> = random_cloud(14, 10, [1.0, 1.0, 0.0], 1.0)
            .into_iter()
            .map(|p| [p[0], p[1], 2.5])
            .collect();
        let f = affine_fit(&r, &apply(shear(g), [0.0, 0.1, 0.2], &r), g)
            .unwrap()
            .unwrap();
        assert_matrix(f.a, shear(g), 1e-12);
        assert!((f.affine_ratio - 1.0).abs() < 1e-12);
        // a linear cluster along y sees the shear as ∂Δx/∂y alone
        let line: Vec<V3> = (0..5).map(|k| [0.0, k as f64 * 0.9, 0.0]).collect();
        let f = affine_fit(&line, &apply(shear(g), [0.0; 3], &line), g)
            .unwrap()
            .unwrap();
        assert_matrix(f.a, shear(g), 1e-12);
    }

    #[test]
    fn small_or_bad_clusters() {
        let r = random_cloud(15, 3, [0.0; 3], 1.0);
        assert_eq!(affine_fit(&r, &r, 0.01), Ok(None));
        let same = [[1.0, 2.0, 3.0]; 4];
        assert_eq!(
            affine_fit(&same, &same, 0.01),
            Err(DeformationError::Degenerate)
        );
        let r4 = random_cloud(16, 4, [0.0; 3], 1.0);
        assert!(matches!(
            affine_fit(&r4, &r, 0.01),
            Err(DeformationError::LengthMismatch { .. })
        ));
        assert_eq!(
            affine_fit(&r4, &r4, 0.0),
            Err(DeformationError::BadWindow(0.0))
        );
        let mut nan = r4.clone();
        nan[2][1] = f64::NAN;
        assert_eq!(
            affine_fit(&nan, &r4, 0.01),
            Err(DeformationError::NonFinite)
        );
    }

    fn boxes(g: f64) -> (LeesEdwardsBox, LeesEdwardsBox) {
        let b0 = LeesEdwardsBox {
            lengths: [10.0, 10.0, 10.0],
            offset: 8.5,
        };
        // offset 8.5 + 10 Δγ wraps past Lx for Δγ > 0.15; use Δγ = 0.2 to test that too
        (b0, b0.with_strain(0.85 + g))
    }

    #[test]
    fn particles_crossing_the_boundaries_get_their_true_displacement() {
        let g = 0.2;
        let (b0, b1) = boxes(g);
        assert!((b1.offset - 0.5).abs() < 1e-12);
        let start = [
            [5.0, 9.9, 5.0],
            [1.0, 0.1, 9.95],
            [9.99, 5.0, 5.0],
            [4.0, 4.0, 4.0],
        ];
        let truth = [
            [0.02, 0.2, -0.05], // up through y = Ly: x jumps back by the offset at t₁
            [-0.01, -0.3, 0.1], // down through y = 0 and up through z = Lz
            [0.05, 0.0, 0.0],   // through x = Lx
            [0.8, 0.01, 0.0],   // inside the box (affine motion Δγ·y = 0.8)
        ];
        let end: Vec<V3> = start
            .iter()
            .zip(truth)
            .map(|(s, d)| b1.wrap(add(*s, d)))
            .collect();
        // the wrapped end of the first particle is far from its start
        assert!(end[0][1] < 0.2 && (end[0][0] - (5.02 - 0.5)).abs() < 1e-12);
        for (k, t) in truth.iter().enumerate() {
            let d = unwrap_displacements(&b0, &b1, &start, &end, &[k as u32], &[[0.0; 3]]).unwrap();
            for a in 0..3 {
                assert!((d[0][a] - t[a]).abs() < 1e-12, "{k}: {d:?}");
            }
        }
    }

    #[test]
    fn cluster_straddling_the_sheared_boundary_deforms_affinely() {
        // A cluster around the corner (9.5, 10, 0.2), unwrapped at t₀, moving with the affine
        // flow of its own wrapped y plus a common drift; half of it sits in images.
        let g = 0.2;
        let (b0, b1) = boxes(g);
        let reference = random_cloud(17, 40, [9.5, 10.0, 0.2], 1.5);
        let start: Vec<V3> = reference.iter().map(|u| b0.wrap(*u)).collect();
        let images = reference.iter().filter(|u| u[1] >= 10.0).count();
        assert!(images > 5 && images < 35, "{images}");
        let drift = [0.1, -0.3, 0.2];
        let end: Vec<V3> = start
            .iter()
            .map(|w| b1.wrap(add(*w, [g * w[1] + drift[0], drift[1], drift[2]])))
            .collect();
        let members: Vec<u32> = (0..40).collect();
        let d = unwrap_displacements(&b0, &b1, &start, &end, &members, &reference).unwrap();
        let f = affine_fit(&reference, &d, g).unwrap().unwrap();
        assert_matrix(f.a, shear(g), 1e-12);
        assert!((f.affine_ratio - 1.0).abs() < 1e-12);
        // without the image correction (each particle as its own reference) the fit is wrong
        let own: Vec<V3> = members
            .iter()
            .map(|&m| unwrap_displacements(&b0, &b1, &start, &end, &[m], &[[0.0; 3]]).unwrap()[0])
            .collect();
        let wrong = affine_fit(&reference, &own, g).unwrap().unwrap();
        assert!((wrong.a[0][1] - g).abs() > 0.1 * g, "{:?}", wrong.a);
    }

    #[test]
    fn unwrap_rejects_bad_input() {
        let (b0, b1) = boxes(0.01);
        let p = [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]];
        let z = [[0.0; 3]];
        assert!(matches!(
            unwrap_displacements(&b0, &b1, &p, &p[..1], &[0], &z),
            Err(DeformationError::LengthMismatch { .. })
        ));
        assert!(matches!(
            unwrap_displacements(&b0, &b1, &p, &p, &[0, 1], &z),
            Err(DeformationError::LengthMismatch { .. })
        ));
        assert_eq!(
            unwrap_displacements(&b0, &b1, &p, &p, &[2], &z),
            Err(DeformationError::IndexOutOfRange { index: 2, n: 2 })
        );
        let other = LeesEdwardsBox::new([10.0, 10.0, 12.0]);
        assert!(matches!(
            unwrap_displacements(&b0, &other, &p, &p, &[0], &z),
            Err(DeformationError::BoxMismatch { .. })
        ));
        // a reference that is not an image of the wrapped positions
        assert!(matches!(
            unwrap_displacements(&b0, &b1, &p, &p, &[0, 1], &[[0.0; 3], [0.3, 0.0, 0.0]]),
            Err(DeformationError::Network(
                NetworkError::NotALatticeVector { .. }
            ))
        ));
    }
}
