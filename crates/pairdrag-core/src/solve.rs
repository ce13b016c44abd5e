//! Preconditioned conjugate gradients for R u = b (docs/model.md §6.3): block-Jacobi
//! preconditioner (inverse 3×3 diagonal blocks), or a sparse Cholesky factor of R at an
//! earlier configuration ([`Preconditioner::Factor`], `crate::factor`), warm start from the
//! caller's u, stop at ‖r‖ ≤ tol·‖b‖. Without background drag R has zero modes; then the right-hand side and
//! every iterate are projected to zero mean velocity on each connected component of the drag
//! graph (the ζ → 0⁺ limit; an isolated particle gets u = 0).
//!
//! With background drag, the three uniform translations W = {1 ⊗ e_c} are deflated (Nicolaides
//! deflation, as in Saad et al., SIAM J. Sci. Comput. 21, 1909 (2000)): the pair terms do not
//! act on a uniform translation, so R W = (ζ_k e_c)_k and E = Wᵀ R W = (Σ_k ζ_k) I. The start
//! is corrected to x += W E⁻¹ Wᵀ r (so Wᵀ r = 0), and every preconditioned residual to
//! z −= W E⁻¹ (R W)ᵀ z, i.e. z_k −= Σ_j ζ_j z_j / Σ_j ζ_j on the translational rows. These modes
//! have eigenvalue ζ ≈ 10⁻⁷ of the diagonal scale; the one-body Brownian force excites them and
//! block Jacobi resolves them slowly (scripts/solver-study.py: 2192 → 813 iterations for a
//! Brownian right-hand side at Pe 3000, N = 500). The deterministic F_E + F_C has no net force,
//! but block-Jacobi residuals do, so it can gain too (709 → 707 at Pe 3000; 744 → 489 on a
//! fresh packing, tests below). The solution is that of R x = b; only the path to it changes.
//!
//! Dot products are summed over fixed chunks of particles and then in chunk order, so the
//! result does not depend on the number of threads.

use crate::factor::ResistanceFactor;
use crate::resistance::{Resistance, PARTICLE_CHUNK};
use crate::vec3::{add, dot, scale, sub, V3};
use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgStats {
    pub iterations: u32,
    /// Final ‖r‖/‖b‖.
    pub relative_residual: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SolveError {
    #[error("conjugate gradients did not converge: relative residual {relative_residual:.3e} after {iterations} iterations")]
    NotConverged {
        iterations: u32,
        relative_residual: f64,
    },
    #[error("conjugate gradients produced a non-finite value (after {iterations} iterations)")]
    NonFinite { iterations: u32 },
    #[error("{0}")]
    Factor(String),
}

/// Connected components of the drag graph, for the zero-mode projection.
#[derive(Clone, Debug, Default)]
pub struct Components {
    /// Component index of each particle.
    pub label: Vec<u32>,
    pub size: Vec<u32>,
}

impl Components {
    pub fn from_pairs(n: usize, pairs: impl Iterator<Item = (u32, u32)>) -> Components {
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        for (i, j) in pairs {
            let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
            if ri != rj {
                let (lo, hi) = (ri.min(rj), ri.max(rj));
                parent[hi as usize] = lo;
            }
        }
        let mut label = vec![u32::MAX; n];
        let mut root_label = vec![u32::MAX; n];
        let mut size = Vec::new();
        for k in 0..n {
            let root = find(&mut parent, k as u32) as usize;
            if root_label[root] == u32::MAX {
                root_label[root] = size.len() as u32;
                size.push(0);
            }
            label[k] = root_label[root];
            size[label[k] as usize] += 1;
        }
        Components { label, size }
    }

    /// Subtracts each component's mean (in particle order: deterministic).
    pub fn project(&self, v: &mut [V3], sums: &mut Vec<V3>) {
        sums.clear();
        sums.resize(self.size.len(), [0.0; 3]);
        for (k, x) in v.iter().enumerate() {
            let s = &mut sums[self.label[k] as usize];
            for c in 0..3 {
                s[c] += x[c];
            }
        }
        for (k, x) in v.iter_mut().enumerate() {
            let l = self.label[k] as usize;
            let m = 1.0 / self.size[l] as f64;
            for c in 0..3 {
                x[c] -= sums[l][c] * m;
            }
        }
    }
}

/// Reusable CG buffers (no allocation per solve once sized).
#[derive(Clone, Debug, Default)]
pub struct CgWorkspace {
    r: Vec<V3>,
    z: Vec<V3>,
    p: Vec<V3>,
    q: Vec<V3>,
    blocks: Vec<[f64; 6]>,
    inverse: Vec<[f64; 6]>,
    partials: Vec<f64>,
    pair_partials: Vec<(f64, f64)>,
    sums: Vec<V3>,
    vector_partials: Vec<(V3, V3)>,
}

/// The deflation of the uniform translations (module doc): the translational drag ζ_k and
/// its sum.
struct TranslationDeflation<'a> {
    zeta: &'a [f64],
    zeta_sum: f64,
}

impl TranslationDeflation<'_> {
    /// (Σ_k r_k, Σ_k ζ_k z_k / Σ ζ) over the translational rows, in fixed chunks.
    fn sums(&self, r: &[V3], z: &[V3], partials: &mut Vec<(V3, V3)>) -> (V3, V3) {
        let n = self.zeta.len();
        r[..n]
            .par_chunks(PARTICLE_CHUNK)
            .zip(z[..n].par_chunks(PARTICLE_CHUNK))
            .zip(self.zeta.par_chunks(PARTICLE_CHUNK))
            .with_min_len(CHUNKS_PER_TASK)
            .map(|((r, z), zeta)| {
                let (mut sr, mut sz) = ([0.0; 3], [0.0; 3]);
                for k in 0..r.len() {
                    sr = add(sr, r[k]);
                    sz = add(sz, scale(zeta[k], z[k]));
                }
                (sr, sz)
            })
            .collect_into_vec(partials);
        let (mut sr, mut sz) = ([0.0; 3], [0.0; 3]);
        for (a, b) in partials.iter() {
            sr = add(sr, *a);
            sz = add(sz, *b);
        }
        (sr, scale(1.0 / self.zeta_sum, sz))
    }

    /// x += W E⁻¹ Wᵀ r and r −= R W E⁻¹ Wᵀ r: afterwards Σ_k r_k = 0.
    fn correct_start(&self, x: &mut [V3], r: &mut [V3], partials: &mut Vec<(V3, V3)>) {
        let (sr, _) = self.sums(r, r, partials);
        let c = scale(1.0 / self.zeta_sum, sr);
        for (k, &zeta) in self.zeta.iter().enumerate() {
            x[k] = add(x[k], c);
            r[k] = sub(r[k], scale(zeta, c));
        }
    }
}

/// Inverse of a symmetric 3×3 [xx, yy, zz, xy, xz, yz]; a tiny multiple of the trace is
/// added to the diagonal so a rank-deficient block (a particle with one or two pairs and no
/// background drag) still gives a usable preconditioner.
fn symmetric_inverse(b: [f64; 6], regularise: f64) -> [f64; 6] {
    let t = regularise * (b[0] + b[1] + b[2]) / 3.0;
    let (a, d, f) = (b[0] + t, b[1] + t, b[2] + t);
    let (bb, c, e) = (b[3], b[4], b[5]);
    let c00 = d * f - e * e;
    let c11 = a * f - c * c;
    let c22 = a * d - bb * bb;
    let c01 = c * e - bb * f;
    let c02 = bb * e - c * d;
    let c12 = bb * c - a * e;
    let det = a * c00 + bb * c01 + c * c02;
    if det.is_nan() || det.abs() == 0.0 {
        return [0.0; 6];
    }
    let s = 1.0 / det;
    [c00 * s, c11 * s, c22 * s, c01 * s, c02 * s, c12 * s]
}

#[inline]
fn apply_block(m: &[f64; 6], v: V3) -> V3 {
    [
        m[0] * v[0] + m[3] * v[1] + m[4] * v[2],
        m[3] * v[0] + m[1] * v[1] + m[5] * v[2],
        m[4] * v[0] + m[5] * v[1] + m[2] * v[2],
    ]
}

fn pdot(a: &[V3], b: &[V3], partials: &mut Vec<f64>) -> f64 {
    a.par_chunks(PARTICLE_CHUNK)
        .zip(b.par_chunks(PARTICLE_CHUNK))
        .with_min_len(CHUNKS_PER_TASK)
        .map(|(x, y)| x.iter().zip(y).map(|(u, v)| dot(*u, *v)).sum::<f64>())
        .collect_into_vec(partials);
    partials.iter().sum()
}

/// The correction d of a preconditioned residual z under the deflation (z_k − d on the
/// translational rows) and its effect on r·z: r·(z − d) = r·z − (Σ r)·d. Zero without.
fn residual_correction(
    deflation: Option<&TranslationDeflation>,
    r: &[V3],
    z: &[V3],
    partials: &mut Vec<(V3, V3)>,
) -> (V3, f64) {
    match deflation {
        Some(d) => {
            let (sr, mean) = d.sums(r, z, partials);
            (mean, dot(sr, mean))
        }
        None => ([0.0; 3], 0.0),
    }
}

/// The preconditioner M of the PCG.
pub enum Preconditioner<'f> {
    /// Inverse 3×3 diagonal blocks; with background drag and `deflate` the uniform
    /// translations are deflated (module doc).
    BlockJacobi { deflate: bool },
    /// M = R₀ = L Lᵀ of an earlier configuration ([`crate::factor`]).
    Factor(&'f mut ResistanceFactor),
}

/// The first search direction from the residual in `ws.r` (at the start and at a restart):
/// the deflation's start correction, z = M⁻¹r (projected), p = z − d; returns r·z.
fn first_direction(
    x: &mut [V3],
    components: Option<&Components>,
    deflation: Option<&TranslationDeflation>,
    factor: Option<&mut ResistanceFactor>,
    ws: &mut CgWorkspace,
) -> f64 {
    if let Some(d) = deflation {
        d.correct_start(x, &mut ws.r, &mut ws.vector_partials);
    }
    if let Some(f) = factor {
        ws.z.copy_from_slice(&ws.r);
        f.solve_in_place(&mut ws.z);
    } else {
        for ((z, r), m) in ws.z.iter_mut().zip(&ws.r).zip(&ws.inverse) {
            *z = apply_block(m, *r);
        }
    }
    if let Some(c) = components {
        c.project(&mut ws.z, &mut ws.sums);
    }
    let (mean, rz_shift) = residual_correction(deflation, &ws.r, &ws.z, &mut ws.vector_partials);
    ws.p.copy_from_slice(&ws.z);
    let n_translational = deflation.map_or(0, |d| d.zeta.len());
    ws.p[..n_translational]
        .iter_mut()
        .for_each(|p| *p = sub(*p, mean));
    pdot(&ws.r, &ws.z, &mut ws.partials) - rz_shift
}

/// Chunks of [`PARTICLE_CHUNK`] particles per parallel work item in the CG passes: a CG iteration
/// is only a few microseconds of work at N ≈ 500, so splitting it finer costs more in
/// synchronisation than it gains on 2 cores. The partition into chunks, and so every partial
/// sum, does not depend on this.
const CHUNKS_PER_TASK: usize = 16;

/// Solves R x = b by PCG, starting from the x passed in. `components` enables the
/// zero-mode projection (use it when ζ = 0). On convergence the true residual b − Rx is
/// recomputed; the reported residual is that one (accepted up to 10·tol).
///
/// Each iteration is three fused parallel passes over fixed chunks of particles:
/// (1) q = R p with the partial sums of p·q; (2) x += αp, r −= αq, z = M⁻¹r with the partial
/// sums of r·z and r·r; (3) p = z + βp. With background drag one more O(N) pass between (2)
/// and (3) sums Σ r_k and Σ ζ_k z_k for the deflation of the uniform translations (module doc).
pub fn solve(
    op: &Resistance,
    components: Option<&Components>,
    b: &[V3],
    x: &mut [V3],
    tol: f64,
    max_iterations: u32,
    ws: &mut CgWorkspace,
) -> Result<CgStats, SolveError> {
    let m = Preconditioner::BlockJacobi { deflate: true };
    pcg(op, components, b, x, tol, max_iterations, ws, m)
}

/// PCG with the preconditioner `m` ([`solve`] is block Jacobi with the deflation). A
/// factor needs background drag and no zero-mode projection (`components` is None).
#[allow(clippy::too_many_arguments)]
pub fn pcg(
    op: &Resistance,
    components: Option<&Components>,
    b: &[V3],
    x: &mut [V3],
    tol: f64,
    max_iterations: u32,
    ws: &mut CgWorkspace,
    m: Preconditioner,
) -> Result<CgStats, SolveError> {
    let n = b.len();
    for v in [&mut ws.r, &mut ws.z, &mut ws.p, &mut ws.q] {
        v.resize(n, [0.0; 3]);
    }
    let (deflate, mut factor) = match m {
        Preconditioner::BlockJacobi { deflate } => (deflate, None),
        Preconditioner::Factor(f) => (false, Some(f)),
    };
    debug_assert!(factor.is_none() || (components.is_none() && op.has_drag()));
    // sized even when unused: pass (2) zips over it
    ws.inverse.resize(n, [0.0; 6]);
    if factor.is_none() {
        ws.blocks.resize(n, [0.0; 6]);
        op.diagonal_blocks(&mut ws.blocks);
        let regularise = if op.has_drag() { 1e-12 } else { 1e-3 };
        ws.inverse
            .par_iter_mut()
            .with_min_len(PARTICLE_CHUNK)
            .zip(ws.blocks.par_iter())
            .for_each(|(inv, blk)| *inv = symmetric_inverse(*blk, regularise));
    }
    let deflation =
        (deflate && components.is_none() && op.has_drag()).then(|| TranslationDeflation {
            zeta: &op.drag.translational,
            zeta_sum: op.drag.translational.iter().sum(),
        });

    // r = P(b) − R x, with x projected too
    ws.r.copy_from_slice(b);
    if let Some(c) = components {
        c.project(&mut ws.r, &mut ws.sums);
        c.project(x, &mut ws.sums);
    }
    let b_norm = pdot(&ws.r, &ws.r, &mut ws.partials).sqrt();
    if b_norm == 0.0 {
        x.iter_mut().for_each(|v| *v = [0.0; 3]);
        return Ok(CgStats {
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    op.apply(x, &mut ws.q);
    for (r, q) in ws.r.iter_mut().zip(&ws.q) {
        *r = sub(*r, *q);
    }
    let mut rz = first_direction(x, components, deflation.as_ref(), factor.as_deref_mut(), ws);
    let mut r_norm = pdot(&ws.r, &ws.r, &mut ws.partials).sqrt();
    let mut it = 0u32;
    let mut pairs_partials = std::mem::take(&mut ws.pair_partials);
    let mut restarts = 0;
    loop {
        if r_norm <= tol * b_norm {
            // the recursively updated residual drifts in long, ill-conditioned solves:
            // check the true one, and restart from it (at most twice) if it is too large
            op.apply(x, &mut ws.q);
            for ((r, q), bk) in ws.r.iter_mut().zip(&ws.q).zip(b) {
                *r = sub(*bk, *q);
            }
            if let Some(c) = components {
                c.project(&mut ws.r, &mut ws.sums);
            }
            r_norm = pdot(&ws.r, &ws.r, &mut ws.partials).sqrt();
            if r_norm <= 10.0 * tol * b_norm || restarts == 2 {
                break;
            }
            restarts += 1;
            rz = first_direction(x, components, deflation.as_ref(), factor.as_deref_mut(), ws);
            if deflation.is_some() {
                // the start correction changed r
                r_norm = pdot(&ws.r, &ws.r, &mut ws.partials).sqrt();
            }
        }
        if it >= max_iterations {
            return Err(SolveError::NotConverged {
                iterations: it,
                relative_residual: r_norm / b_norm,
            });
        }
        // (1) q = R p and p·q (fused per chunk for squeeze only; with rotations the force and
        // torque rows of a particle come from one pass, then p·q over the same chunks)
        let p = &ws.p;
        if op.pairs.rotations {
            op.apply(p, &mut ws.q);
            pdot(p, &ws.q, &mut ws.partials);
        } else {
            ws.q.par_chunks_mut(PARTICLE_CHUNK)
                .enumerate()
                .with_min_len(CHUNKS_PER_TASK)
                .map(|(c, q)| {
                    op.apply_rows(p, c * PARTICLE_CHUNK, q);
                    let first = c * PARTICLE_CHUNK;
                    q.iter()
                        .zip(&p[first..first + q.len()])
                        .map(|(a, b)| dot(*a, *b))
                        .sum::<f64>()
                })
                .collect_into_vec(&mut ws.partials);
        }
        let pq: f64 = ws.partials.iter().sum();
        let alpha = rz / pq;
        if !alpha.is_finite() {
            return Err(SolveError::NonFinite { iterations: it });
        }
        // (2) x += αp, r −= αq, z = M⁻¹ r, with r·z and r·r (z and r·z after the pass with a
        // factor: its triangular solves are sequential over all unknowns)
        let blocks = factor.is_none();
        x.par_chunks_mut(PARTICLE_CHUNK)
            .zip(ws.r.par_chunks_mut(PARTICLE_CHUNK))
            .zip(ws.z.par_chunks_mut(PARTICLE_CHUNK))
            .zip(ws.p.par_chunks(PARTICLE_CHUNK))
            .zip(ws.q.par_chunks(PARTICLE_CHUNK))
            .zip(ws.inverse.par_chunks(PARTICLE_CHUNK))
            .with_min_len(CHUNKS_PER_TASK)
            .map(|(((((x, r), z), p), q), m)| {
                let (mut rz, mut rr) = (0.0, 0.0);
                for k in 0..x.len() {
                    x[k] = add(x[k], scale(alpha, p[k]));
                    r[k] = sub(r[k], scale(alpha, q[k]));
                    if blocks {
                        z[k] = apply_block(&m[k], r[k]);
                        rz += dot(r[k], z[k]);
                    }
                    rr += dot(r[k], r[k]);
                }
                (rz, rr)
            })
            .collect_into_vec(&mut pairs_partials);
        let mut rz_new: f64 = pairs_partials.iter().map(|t| t.0).sum();
        r_norm = pairs_partials.iter().map(|t| t.1).sum::<f64>().sqrt();
        if let Some(f) = factor.as_deref_mut() {
            ws.z.copy_from_slice(&ws.r);
            f.solve_in_place(&mut ws.z);
            rz_new = pdot(&ws.r, &ws.z, &mut ws.partials);
        }
        if let Some(c) = components {
            c.project(&mut ws.z, &mut ws.sums);
            rz_new = pdot(&ws.r, &ws.z, &mut ws.partials);
        }
        let (mean, rz_shift) =
            residual_correction(deflation.as_ref(), &ws.r, &ws.z, &mut ws.vector_partials);
        rz_new -= rz_shift;
        let n_translational = deflation.as_ref().map_or(0, |d| d.zeta.len());
        it += 1;
        if !r_norm.is_finite() {
            return Err(SolveError::NonFinite { iterations: it });
        }
        // (3) p = z + βp (z − d on the translational rows with deflation)
        let beta = rz_new / rz;
        rz = rz_new;
        ws.p.par_chunks_mut(PARTICLE_CHUNK)
            .zip(ws.z.par_chunks(PARTICLE_CHUNK))
            .enumerate()
            .with_min_len(CHUNKS_PER_TASK)
            .for_each(|(c, (p, z))| {
                let first = c * PARTICLE_CHUNK;
                for (o, (pk, zk)) in p.iter_mut().zip(z).enumerate() {
                    let zk = if first + o < n_translational {
                        sub(*zk, mean)
                    } else {
                        *zk
                    };
                    *pk = add(zk, scale(beta, *pk));
                }
            });
    }
    ws.pair_partials = pairs_partials;
    Ok(CgStats {
        iterations: it,
        relative_residual: r_norm / b_norm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resistance::{BackgroundDrag, PairSet};

    /// Block Jacobi without the deflation.
    const PLAIN: Preconditioner = Preconditioner::BlockJacobi { deflate: false };

    fn random_cluster() -> (PairSet, Vec<V3>) {
        let law = crate::laws::PairLaw::from_model(&crate::config::ModelConfig::default());
        let lengths = [4.2; 3];
        let pos = crate::init::random_packing(&vec![0.5; 60], lengths, 0.005, 11).unwrap();
        let b = crate::LeesEdwardsBox::new(lengths);
        let list = crate::neighbours::build_verlet_list(&b, &pos, 1.35);
        let mut ps = PairSet::default();
        ps.update(&list, &b, &pos, &vec![0.5; pos.len()], &law);
        (ps, pos)
    }

    #[test]
    fn pcg_solves_with_background_drag() {
        let (mut ps, _) = random_cluster();
        let n = 60;
        let mut f = vec![[0.0; 3]; n];
        ps.deterministic_forcing(1000.0, &mut f);
        let op = Resistance {
            pairs: &ps,
            drag: &BackgroundDrag::uniform(ps.n_particles(), 0.04),
        };
        let mut x = vec![[0.0; 3]; n];
        let mut ws = CgWorkspace::default();
        let st = solve(&op, None, &f, &mut x, 1e-10, 10_000, &mut ws).unwrap();
        assert!(st.iterations > 0 && st.relative_residual <= 1e-10);
        let mut rx = vec![[0.0; 3]; n];
        op.apply(&x, &mut rx);
        let err: f64 = rx
            .iter()
            .zip(&f)
            .map(|(a, b)| crate::vec3::norm(sub(*a, *b)))
            .sum();
        let scale: f64 = f.iter().map(|v| crate::vec3::norm(*v)).sum();
        assert!(err / scale < 1e-8, "{}", err / scale);
        // warm start from the solution converges at once
        let st2 = solve(&op, None, &f, &mut x, 1e-8, 10_000, &mut ws).unwrap();
        assert!(st2.iterations <= 2, "{st2:?}");
    }

    /// Relative distance ‖a − b‖ / ‖b‖.
    fn distance(a: &[V3], b: &[V3]) -> f64 {
        let d: f64 = a
            .iter()
            .zip(b)
            .map(|(p, q)| dot(sub(*p, *q), sub(*p, *q)))
            .sum();
        (d / b.iter().map(|q| dot(*q, *q)).sum::<f64>()).sqrt()
    }

    /// Relative residual ‖R x − b‖ / ‖b‖.
    fn residual(op: &Resistance, x: &[V3], b: &[V3]) -> f64 {
        let mut rx = vec![[0.0; 3]; x.len()];
        op.apply(x, &mut rx);
        distance(&rx, b)
    }

    /// A dense random packing (φ = 0.54, coated law; every second sphere of radius
    /// `large_radius`, the others 1/2) and one unit Brownian force (pairwise plus one-body),
    /// with background drag 0.01·6πηa_k.
    fn brownian_system(
        n: usize,
        shear_modes: bool,
        large_radius: f64,
    ) -> (PairSet, BackgroundDrag, Vec<V3>) {
        moved_system(n, shear_modes, large_radius, 0.0)
    }

    /// [`brownian_system`] with every sphere k moved by `shift`·(sin 1.7k, cos 2.3k,
    /// sin(0.9k + 1)) (a nearby configuration).
    fn moved_system(
        n: usize,
        shear_modes: bool,
        large_radius: f64,
        shift: f64,
    ) -> (PairSet, BackgroundDrag, Vec<V3>) {
        let model = crate::config::ModelConfig {
            shear_modes,
            ..Default::default()
        };
        let law = crate::laws::PairLaw::from_model(&model);
        let radii: Vec<f64> = (0..n)
            .map(|k| if k % 2 == 1 { large_radius } else { 0.5 })
            .collect();
        let volume: f64 = radii
            .iter()
            .map(|a| 4.0 / 3.0 * std::f64::consts::PI * a * a * a)
            .sum();
        let l = (volume / 0.54).cbrt();
        let mut pos = crate::init::random_packing(&radii, [l; 3], 0.005, 3).unwrap();
        for (k, p) in pos.iter_mut().enumerate() {
            let t = k as f64;
            let d = [(1.7 * t).sin(), (2.3 * t).cos(), (0.9 * t + 1.0).sin()];
            *p = add(*p, scale(shift, d));
        }
        let b = crate::LeesEdwardsBox::new([l; 3]);
        let list = crate::neighbours::build_verlet_list(&b, &pos, 2.0 * large_radius + 0.35);
        let mut ps = PairSet::default();
        ps.update(&list, &b, &pos, &radii, &law);
        let drag = BackgroundDrag::new(&radii, 0.01, shear_modes);
        let mut f = vec![[0.0; 3]; ps.unknowns()];
        ps.brownian_forcing_unit(7, 0, &drag, &mut f);
        (ps, drag, f)
    }

    #[test]
    fn deflating_the_uniform_translations_cuts_the_brownian_solve_to_the_same_solution() {
        // squeeze only, with shear modes, and bidisperse (ζ_k differ: W is no eigenvector of
        // the preconditioned operator, the deflation must still be exact)
        for (shear_modes, large) in [(false, 0.5), (true, 0.5), (false, 0.7)] {
            let (ps, drag, f) = brownian_system(500, shear_modes, large);
            let op = Resistance {
                pairs: &ps,
                drag: &drag,
            };
            let m = f.len();
            let mut ws = CgWorkspace::default();
            let (mut plain, mut deflated) = (vec![[0.0; 3]; m], vec![[0.0; 3]; m]);
            let st_plain = pcg(&op, None, &f, &mut plain, 1e-8, 100_000, &mut ws, PLAIN).unwrap();
            let st = solve(&op, None, &f, &mut deflated, 1e-8, 100_000, &mut ws).unwrap();
            // the same system solved: both residuals within the tolerance (up to the 10× the
            // true-residual check accepts), and the two solutions agree
            assert!(residual(&op, &plain, &f) <= 1e-7, "{shear_modes}");
            assert!(residual(&op, &deflated, &f) <= 1e-7, "{shear_modes}");
            let diff: f64 = plain
                .iter()
                .zip(&deflated)
                .map(|(a, b)| dot(sub(*a, *b), sub(*a, *b)))
                .sum();
            let size: f64 = plain.iter().map(|a| dot(*a, *a)).sum();
            assert!(
                (diff / size).sqrt() < 1e-4,
                "{shear_modes}: {}",
                (diff / size).sqrt()
            );
            // and in far fewer iterations (measured: 841 against 1488 squeeze only, 477 against
            // 1005 with shear modes, 1106 against 1858 bidisperse)
            assert!(
                (st.iterations as f64) < 0.7 * st_plain.iterations as f64,
                "{shear_modes}: {st:?} against {st_plain:?}"
            );
        }
    }

    #[test]
    fn deflation_solves_a_force_free_right_hand_side_no_slower() {
        // pair forces only (no net force): b has no uniform part, but the block-Jacobi
        // residuals do, so deflation can still help (744 -> 489 iterations here)
        let (mut ps, _, _) = brownian_system(500, false, 0.5);
        let drag = BackgroundDrag::new(&vec![0.5; 500], 0.01, false);
        let mut f = vec![[0.0; 3]; 500];
        ps.deterministic_forcing(1000.0, &mut f);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        let mut ws = CgWorkspace::default();
        let (mut plain, mut deflated) = (vec![[0.0; 3]; 500], vec![[0.0; 3]; 500]);
        let a = pcg(&op, None, &f, &mut plain, 1e-6, 100_000, &mut ws, PLAIN).unwrap();
        let b = solve(&op, None, &f, &mut deflated, 1e-6, 100_000, &mut ws).unwrap();
        assert!(b.iterations <= a.iterations, "{a:?} {b:?}");
        assert!(residual(&op, &deflated, &f) <= 1e-5);
        // against a tight reference, the deflated solution is no less accurate: at 1e-6 the
        // plain solve leaves most of its error in the slow uniform translation
        let mut reference = vec![[0.0; 3]; 500];
        pcg(
            &op,
            None,
            &f,
            &mut reference,
            1e-12,
            100_000,
            &mut ws,
            PLAIN,
        )
        .unwrap();
        let error = |x: &[V3]| distance(x, &reference);
        let (e_plain, e_deflated) = (error(&plain), error(&deflated));
        // measured: plain 1.3e-3, deflated 1.2e-4
        assert!(e_deflated <= e_plain, "{e_deflated} > {e_plain}");
    }

    /// A factor inverts the R it was built from, in AMD's order or any other (k ↦ 7k + 3
    /// mod 500, not its own inverse), and an order that is not a permutation is refused.
    #[test]
    fn the_factor_inverts_the_resistance_it_was_built_from() {
        let (ps, drag, _) = brownian_system(500, false, 0.5);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        let shuffled: Vec<usize> = (0..500).map(|k| (7 * k + 3) % 500).collect();
        let x: Vec<V3> = (0..500)
            .map(|k| {
                let t = k as f64;
                [(0.37 * t).sin(), (1.3 * t).cos(), (0.11 * t * t).sin()]
            })
            .collect();
        for order in [None, Some(&shuffled)] {
            let mut factor = match order {
                None => ResistanceFactor::new(&op).unwrap(),
                Some(o) => ResistanceFactor::with_particle_order(&op, o).unwrap(),
            };
            assert_eq!(factor.particles(), 500);
            let mut b = vec![[0.0; 3]; 500];
            op.apply(&x, &mut b);
            factor.solve_in_place(&mut b);
            // a direct solve: round-off times the condition number (measured 2.7e-12)
            assert!(distance(&b, &x) < 1e-9, "{order:?}: {:e}", distance(&b, &x));
        }
        for bad in [vec![0; 500], (0..499).collect(), (1..501).collect()] {
            let err = ResistanceFactor::with_particle_order(&op, &bad).unwrap_err();
            assert_eq!(
                err,
                crate::factor::FactorError::NotAPermutation(bad.len(), 500)
            );
        }
    }

    /// `order` is the elimination order (position → particle): on a star, a hub particle 0
    /// with six leaves on an octahedron (gaps 0.02 d; the leaves 0.44 d apart, beyond the
    /// cutoff), eliminating the hub last leaves L as sparse as R, eliminating it first fills
    /// in every pair of leaves. Read as its inverse, the hub-last order [1, …, 6, 0] would put
    /// the hub second and fill in almost as much.
    #[test]
    fn the_particle_order_is_the_elimination_order() {
        let law = crate::laws::PairLaw::from_model(&crate::config::ModelConfig::default());
        let c = 5.0;
        let mut pos = vec![[c; 3]];
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let mut p = [c; 3];
                p[axis] += sign * 1.02;
                pos.push(p);
            }
        }
        let radii = vec![0.5; 7];
        let b = crate::LeesEdwardsBox::new([10.0; 3]);
        let list = crate::neighbours::build_verlet_list(&b, &pos, 1.35);
        let mut ps = PairSet::default();
        ps.update(&list, &b, &pos, &radii, &law);
        assert_eq!(ps.pairs.len(), 6, "hub-leaf pairs only");
        let drag = BackgroundDrag::new(&radii, 0.01, false);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        let values = |order: &[usize]| {
            ResistanceFactor::with_particle_order(&op, order)
                .unwrap()
                .factor_values()
        };
        let (hub_first, hub_last) = (
            values(&[0, 1, 2, 3, 4, 5, 6]),
            values(&[1, 2, 3, 4, 5, 6, 0]),
        );
        let hub_second = values(&[6, 0, 1, 2, 3, 4, 5]);
        // lower triangle of L in 3×3 blocks (6 values on the diagonal, 9 off it): hub last,
        // 6 leaves × (6 + 9) + 6; hub second, leaf 6 (15), the hub with five leaves left
        // (6 + 45), then a clique of five (5 × 6 + 10 × 9); hub first, 6 + 54, then a clique
        // of six (6 × 6 + 15 × 9)
        assert_eq!((hub_last, hub_second, hub_first), (96, 186, 231));
    }

    /// The factor of a nearby configuration preconditions R to the same solution as block
    /// Jacobi, in a few iterations instead of hundreds.
    #[test]
    fn a_stale_factor_solves_a_nearby_resistance_in_a_few_iterations() {
        let (old, drag, _) = moved_system(500, false, 0.5, 0.0);
        let (now, _, f) = moved_system(500, false, 0.5, 2e-4);
        let mut factor = ResistanceFactor::new(&Resistance {
            pairs: &old,
            drag: &drag,
        })
        .unwrap();
        let op = Resistance {
            pairs: &now,
            drag: &drag,
        };
        let mut ws = CgWorkspace::default();
        let (mut jacobi, mut stale) = (vec![[0.0; 3]; 500], vec![[0.0; 3]; 500]);
        let a = solve(&op, None, &f, &mut jacobi, 1e-8, 100_000, &mut ws).unwrap();
        let m = Preconditioner::Factor(&mut factor);
        let b = pcg(&op, None, &f, &mut stale, 1e-8, 100_000, &mut ws, m).unwrap();
        assert!(residual(&op, &stale, &f) <= 1e-7);
        assert!(
            distance(&stale, &jacobi) < 1e-6,
            "{:e}",
            distance(&stale, &jacobi)
        );
        // measured: 8 against 838 (tolerance 1e-8)
        assert!(b.iterations <= 10 && a.iterations > 200, "{a:?} {b:?}");
        // the factor of R itself: one iteration
        let mut exact = ResistanceFactor::new(&op).unwrap();
        let mut x = vec![[0.0; 3]; 500];
        let m = Preconditioner::Factor(&mut exact);
        let c = pcg(&op, None, &f, &mut x, 1e-8, 100_000, &mut ws, m).unwrap();
        assert_eq!(c.iterations, 1, "{c:?}");
    }

    #[test]
    fn the_factor_refuses_shear_modes_and_zero_drag() {
        let (ps, drag, _) = brownian_system(60, true, 0.5);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        let err = ResistanceFactor::new(&op).unwrap_err();
        assert_eq!(err, crate::factor::FactorError::Unsupported);
        let (ps, _, _) = brownian_system(60, false, 0.5);
        let none = BackgroundDrag::uniform(60, 0.0);
        let op = Resistance {
            pairs: &ps,
            drag: &none,
        };
        let err = ResistanceFactor::new(&op).unwrap_err();
        assert_eq!(err, crate::factor::FactorError::Unsupported);
    }

    #[test]
    fn zero_mode_projection_without_background_drag() {
        let (mut ps, _) = random_cluster();
        let n = 60;
        let comps = Components::from_pairs(n, ps.pairs.iter().map(|p| (p.i, p.j)));
        let mut f = vec![[0.0; 3]; n];
        ps.deterministic_forcing(100.0, &mut f);
        let op = Resistance {
            pairs: &ps,
            drag: &BackgroundDrag::uniform(ps.n_particles(), 0.0),
        };
        // add a uniform force: it is a pure zero-mode component and must be projected away
        let f_shifted: Vec<V3> = f.iter().map(|v| add(*v, [1.0, 2.0, 3.0])).collect();
        let mut x = vec![[0.5; 3]; n];
        let mut ws = CgWorkspace::default();
        solve(
            &op,
            Some(&comps),
            &f_shifted,
            &mut x,
            1e-10,
            20_000,
            &mut ws,
        )
        .unwrap();
        // the mean velocity of each component is zero
        let mut sums = vec![[0.0; 3]; comps.size.len()];
        for (k, v) in x.iter().enumerate() {
            sums[comps.label[k] as usize] = add(sums[comps.label[k] as usize], *v);
        }
        assert!(sums.iter().flatten().all(|c| c.abs() < 1e-9), "{sums:?}");
        let mut rx = vec![[0.0; 3]; n];
        op.apply(&x, &mut rx);
        let err: f64 = rx
            .iter()
            .zip(&f)
            .map(|(a, b)| crate::vec3::norm(sub(*a, *b)))
            .sum();
        let scale: f64 = f.iter().map(|v| crate::vec3::norm(*v)).sum();
        assert!(err / scale < 1e-7, "{}", err / scale);
    }

    #[test]
    fn components_label_connected_sets() {
        let c = Components::from_pairs(5, [(0, 1), (3, 4), (1, 0)].into_iter());
        assert_eq!(c.label, vec![0, 0, 1, 2, 2]);
        assert_eq!(c.size, vec![2, 1, 2]);
        let mut v = vec![
            [1.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [5.0, 1.0, 1.0],
            [0.0; 3],
            [2.0, 2.0, 2.0],
        ];
        c.project(&mut v, &mut vec![]);
        assert_eq!(v[0], [-1.0, 0.0, 0.0]);
        assert_eq!(v[2], [0.0; 3]);
        assert_eq!(v[4], [1.0, 1.0, 1.0]);
    }

    #[test]
    fn block_inverse() {
        let b = [4.0, 5.0, 6.0, 1.0, 0.5, -0.3];
        let inv = symmetric_inverse(b, 0.0);
        for e in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
            let back = apply_block(&b, apply_block(&inv, e));
            assert!(sub(back, e).iter().all(|c| c.abs() < 1e-14));
        }
    }
}
