//! Pairs inside the drag cutoff at one configuration, the resistance operator R built from
//! them, and the pair forcing vectors (physics.md §2, §5.1, §6.2).
//!
//! Squeeze mode only (translational unknowns u = v − γ̇ y e_x). For pair p = (i, j) with
//! n from i to j and r = |r_j − r_i|:
//!   (R u)_i = ζ u_i + Σ_p α_p [n_p·(u_i − u_j)] n_p                     (§6.2, matrix-free)
//!   F_E,i   = Σ_p α_p γ̇ r n_x n_y n_p        (affine forcing; −F_E,i on j)
//!   F_C,i   = −Σ_p F_c(h_p) n_p               (coat spring pushes i away from j)
//!   F_B,i   = Σ_p √(2α_p/Δt) ξ_p n_p + √(2ζ/Δt) ξ_i      (§5.1; −… on j)
//! Every per-particle sum runs over that particle's partners in index order (an adjacency
//! built from the pair list), never scattered, so the result is bit-identical for any thread
//! count.

use crate::laws::{PairLaw, PairTerms};
use crate::lees_edwards::LeesEdwardsBox;
use crate::neighbours::VerletList;
use crate::rng::normal_for;
use crate::vec3::{add, dot, norm, scale, sub, V3};
use rayon::prelude::*;

/// Particles per parallel task in per-particle loops: small systems stay on one thread.
pub const PARTICLE_CHUNK: usize = 256;

/// One pair inside the cutoff.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActivePair {
    pub i: u32,
    pub j: u32,
    /// Unit vector from i to j (minimum image).
    pub n: V3,
    /// Centre distance.
    pub r: f64,
    /// Surface gap r − 1.
    pub h: f64,
    pub terms: PairTerms,
}

impl ActivePair {
    /// Normal lubrication force, positive when it pushes the pair apart:
    /// f = α (v_i − v_j)·n = α [(u_i − u_j)·n − γ̇ r n_x n_y].
    #[inline]
    pub fn lubrication_force(&self, u: &[V3], rate: f64) -> f64 {
        let du = sub(u[self.i as usize], u[self.j as usize]);
        self.terms.alpha * (dot(du, self.n) - rate * self.r * self.n[0] * self.n[1])
    }
}

/// The closest pair of the Verlet list at a configuration (for overlap detection).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPair {
    pub i: u32,
    pub j: u32,
    pub gap: f64,
}

/// Pairs with h < h_c at one configuration, plus each particle's adjacency into them.
#[derive(Clone, Debug, Default)]
pub struct PairSet {
    pub pairs: Vec<ActivePair>,
    /// Adjacency rows: edges of particle k are `edges[row_start[k]..row_start[k+1]]`, each
    /// (pair index, sign): sign +1 when k is the pair's i, −1 when it is j.
    row_start: Vec<usize>,
    edges: Vec<(u32, f64)>,
    /// Per edge, the partner particle and g = √α n: the off-diagonal block of R is −g gᵀ,
    /// stored compactly (rank one) for the R·u product.
    edge_partner: Vec<u32>,
    edge_g: Vec<V3>,
    slots: Vec<(f64, Option<ActivePair>)>,
    fill: Vec<usize>,
    pub closest: Option<ClosestPair>,
}

impl PairSet {
    /// Recomputes the pairs from the Verlet list at positions `pos` (unwrapped positions are
    /// fine: separations use the minimum image with this box's offset).
    pub fn update(&mut self, list: &VerletList, b: &LeesEdwardsBox, pos: &[V3], law: &PairLaw) {
        let n = pos.len();
        self.slots.resize(list.len(), (f64::INFINITY, None));
        self.slots
            .par_iter_mut()
            .with_min_len(1024)
            .enumerate()
            .for_each(|(k, slot)| {
                let (i, j) = (list.owner[k], list.partners[k]);
                let d = b.minimum_image(sub(pos[j as usize], pos[i as usize]));
                let r = norm(d);
                let h = r - 1.0;
                *slot = (
                    h,
                    (h < law.cutoff).then(|| ActivePair {
                        i,
                        j,
                        n: scale(1.0 / r, d),
                        r,
                        h,
                        terms: law.eval(h),
                    }),
                );
            });
        self.pairs.clear();
        self.closest = None;
        for (k, (h, p)) in self.slots.iter().enumerate() {
            if self.closest.is_none_or(|c| *h < c.gap) {
                self.closest = Some(ClosestPair {
                    i: list.owner[k],
                    j: list.partners[k],
                    gap: *h,
                });
            }
            if let Some(p) = p {
                self.pairs.push(*p);
            }
        }
        // adjacency: counting sort of half-edges by particle; pairs are ordered by (i, j),
        // so every row comes out sorted by partner index
        self.row_start.clear();
        self.row_start.resize(n + 1, 0);
        for p in &self.pairs {
            self.row_start[p.i as usize + 1] += 1;
            self.row_start[p.j as usize + 1] += 1;
        }
        for k in 1..=n {
            self.row_start[k] += self.row_start[k - 1];
        }
        self.edges.clear();
        self.edges.resize(2 * self.pairs.len(), (0, 0.0));
        self.fill.clear();
        self.fill.extend_from_slice(&self.row_start[..n]);
        for (idx, p) in self.pairs.iter().enumerate() {
            self.edges[self.fill[p.i as usize]] = (idx as u32, 1.0);
            self.fill[p.i as usize] += 1;
            self.edges[self.fill[p.j as usize]] = (idx as u32, -1.0);
            self.fill[p.j as usize] += 1;
        }
        let pairs = &self.pairs;
        self.edge_partner.resize(self.edges.len(), 0);
        self.edge_g.resize(self.edges.len(), [0.0; 3]);
        self.edge_partner
            .par_iter_mut()
            .zip(self.edge_g.par_iter_mut())
            .zip(self.edges.par_iter())
            .with_min_len(4096)
            .for_each(|((partner, g), &(p, sign))| {
                let pair = &pairs[p as usize];
                *partner = if sign > 0.0 { pair.j } else { pair.i };
                *g = scale(pair.terms.alpha.sqrt(), pair.n);
            });
    }

    pub fn n_particles(&self) -> usize {
        self.row_start.len().saturating_sub(1)
    }

    /// Edges (pair index, sign) of particle k.
    #[inline]
    pub fn edges_of(&self, k: usize) -> &[(u32, f64)] {
        &self.edges[self.row_start[k]..self.row_start[k + 1]]
    }

    /// out_k = Σ_{edges of k} sign · c_p · n_p for a per-pair scalar c_p: the gather that
    /// turns pair normal forces into particle forces.
    pub fn gather_normal(&self, c: impl Fn(&ActivePair) -> f64 + Sync, out: &mut [V3]) {
        out.par_chunks_mut(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(chunk, rows)| {
                for (o, row) in rows.iter_mut().enumerate() {
                    let k = chunk * PARTICLE_CHUNK + o;
                    let mut f = [0.0; 3];
                    for &(p, sign) in self.edges_of(k) {
                        let pair = &self.pairs[p as usize];
                        f = add(f, scale(sign * c(pair), pair.n));
                    }
                    *row = f;
                }
            });
    }

    /// F_E + F_C: affine forcing α γ̇ r n_x n_y minus the spring F_c, along n (on i).
    pub fn deterministic_forcing(&self, rate: f64, out: &mut [V3]) {
        self.gather_normal(
            |p| p.terms.alpha * rate * p.r * p.n[0] * p.n[1] - p.terms.spring.force,
            out,
        );
    }

    /// Brownian forcing times √Δt (so F_B = out/√Δt): pair noise √(2α_p) ξ_p n_p with
    /// ξ_p = N(0,1) keyed by (seed, step, i, j), and one-body noise √(2ζ) ξ_i keyed by
    /// (seed, step, i, N + component). kT = 1.
    pub fn brownian_forcing_unit(&self, seed: u64, step: u64, zeta: f64, out: &mut [V3]) {
        let n = self.n_particles() as u64;
        self.gather_normal(
            |p| (2.0 * p.terms.alpha).sqrt() * normal_for(&[seed, step, p.i as u64, p.j as u64]),
            out,
        );
        if zeta > 0.0 {
            let amp = (2.0 * zeta).sqrt();
            out.par_iter_mut()
                .with_min_len(PARTICLE_CHUNK)
                .enumerate()
                .for_each(|(k, f)| {
                    for (c, fc) in f.iter_mut().enumerate() {
                        *fc += amp * normal_for(&[seed, step, k as u64, n + c as u64]);
                    }
                });
        }
    }
}

/// The resistance operator R = ζ I + Σ_p α_p (e_i − e_j)(e_i − e_j)ᵀ ⊗ n_p n_pᵀ.
#[derive(Clone, Copy)]
pub struct Resistance<'a> {
    pub pairs: &'a PairSet,
    /// Background drag ζ_bg (0 = off).
    pub zeta: f64,
}

impl Resistance<'_> {
    /// y = R u over each particle's edges (parallel over particles), with the off-diagonal
    /// blocks in the rank-one form −g gᵀ, g = √α n (assembled with the pair set). Measured
    /// against an assembled 3×3 BSR product in `benches/matvec.rs`.
    pub fn apply(&self, u: &[V3], y: &mut [V3]) {
        y.par_chunks_mut(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(chunk, rows)| self.apply_rows(u, chunk * PARTICLE_CHUNK, rows));
    }

    /// Rows `first..first + out.len()` of R u.
    #[inline]
    pub fn apply_rows(&self, u: &[V3], first: usize, out: &mut [V3]) {
        let ps = self.pairs;
        for (o, row) in out.iter_mut().enumerate() {
            let k = first + o;
            let uk = u[k];
            let mut acc = scale(self.zeta, uk);
            let edges = ps.row_start[k]..ps.row_start[k + 1];
            for (&other, &g) in ps.edge_partner[edges.clone()].iter().zip(&ps.edge_g[edges]) {
                acc = add(acc, scale(dot(sub(uk, u[other as usize]), g), g));
            }
            *row = acc;
        }
    }

    /// The 3×3 diagonal blocks ζI + Σ α nnᵀ, stored as [xx, yy, zz, xy, xz, yz].
    pub fn diagonal_blocks(&self, out: &mut [[f64; 6]]) {
        let ps = self.pairs;
        out.par_iter_mut()
            .with_min_len(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(k, d)| {
                let mut b = [self.zeta, self.zeta, self.zeta, 0.0, 0.0, 0.0];
                for &(p, _) in ps.edges_of(k) {
                    let pair = &ps.pairs[p as usize];
                    let (a, n) = (pair.terms.alpha, pair.n);
                    b[0] += a * n[0] * n[0];
                    b[1] += a * n[1] * n[1];
                    b[2] += a * n[2] * n[2];
                    b[3] += a * n[0] * n[1];
                    b[4] += a * n[0] * n[2];
                    b[5] += a * n[1] * n[2];
                }
                *d = b;
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ModelConfig;
    use crate::neighbours::build_verlet_list;

    pub(crate) fn pair_system(pos: Vec<V3>, lengths: [f64; 3]) -> (PairSet, PairLaw) {
        let law = PairLaw::from_model(&ModelConfig::default());
        let b = LeesEdwardsBox::new(lengths);
        let list = build_verlet_list(&b, &pos, 1.35);
        let mut ps = PairSet::default();
        ps.update(&list, &b, &pos, &law);
        (ps, law)
    }

    fn triangle() -> (PairSet, PairLaw) {
        pair_system(
            vec![[5.0, 5.0, 5.0], [6.01, 5.0, 5.0], [5.5, 5.9, 5.1]],
            [10.0; 3],
        )
    }

    #[test]
    fn rigid_motions_give_no_pair_force() {
        let (ps, _) = triangle();
        let r = Resistance {
            pairs: &ps,
            zeta: 0.0,
        };
        let pos = [[5.0, 5.0, 5.0], [6.01, 5.0, 5.0], [5.5, 5.9, 5.1]];
        let mut y = vec![[0.0; 3]; 3];
        // rigid translation
        r.apply(&[[0.3, -1.2, 0.7]; 3], &mut y);
        assert!(y.iter().flatten().all(|c| c.abs() < 1e-12), "{y:?}");
        // rigid rotation about an arbitrary axis through an arbitrary point
        let omega = [0.4, -0.9, 1.3];
        let u: Vec<V3> = pos
            .iter()
            .map(|&p| crate::vec3::cross(omega, sub(p, [1.0, 2.0, 3.0])))
            .collect();
        r.apply(&u, &mut y);
        assert!(y.iter().flatten().all(|c| c.abs() < 1e-10), "{y:?}");
    }

    #[test]
    fn pair_forces_obey_newtons_third_law() {
        let (ps, _) = triangle();
        let mut f = vec![[0.0; 3]; 3];
        ps.deterministic_forcing(1000.0, &mut f);
        let total = f.iter().fold([0.0; 3], |a, &b| add(a, b));
        assert!(total.iter().all(|c| c.abs() < 1e-9), "{total:?}");
        ps.brownian_forcing_unit(3, 17, 0.0, &mut f);
        let total = f.iter().fold([0.0; 3], |a, &b| add(a, b));
        assert!(total.iter().all(|c| c.abs() < 1e-12), "{total:?}");
        // and the resistance is symmetric: u·R w = w·R u, so action = reaction per pair
        let r = Resistance {
            pairs: &ps,
            zeta: 0.04,
        };
        let u = vec![[0.1, 0.2, -0.3], [0.5, -0.1, 0.0], [-0.2, 0.3, 0.4]];
        let w = vec![[1.0, 0.0, 0.2], [0.0, -0.7, 0.1], [0.3, 0.3, -0.3]];
        let (mut ru, mut rw) = (vec![[0.0; 3]; 3], vec![[0.0; 3]; 3]);
        r.apply(&u, &mut ru);
        r.apply(&w, &mut rw);
        let a: f64 = (0..3).map(|k| dot(w[k], ru[k])).sum();
        let b: f64 = (0..3).map(|k| dot(u[k], rw[k])).sum();
        assert!((a - b).abs() < 1e-12 * a.abs().max(1.0));
    }

    #[test]
    fn two_sphere_squeeze_is_reynolds_with_shift() {
        // gap 0.1 along x: α = 1/(2·0.1) − 1/(2·0.25) = 3; a relative velocity 2 along n
        // gives force 6 on each sphere along the line of centres, opposing the approach.
        let (ps, _) = pair_system(vec![[5.0, 5.0, 5.0], [6.1, 5.0, 5.0]], [10.0; 3]);
        assert_eq!(ps.pairs.len(), 1);
        assert!((ps.pairs[0].terms.alpha - 3.0).abs() < 1e-12);
        let r = Resistance {
            pairs: &ps,
            zeta: 0.0,
        };
        let mut y = vec![[0.0; 3]; 2];
        r.apply(&[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], &mut y);
        assert!((y[0][0] - 6.0).abs() < 1e-12 && (y[1][0] + 6.0).abs() < 1e-12);
        // a pair along x feels no affine forcing (n_x n_y = 0)
        let mut f = vec![[0.0; 3]; 2];
        ps.deterministic_forcing(1000.0, &mut f);
        assert!(f.iter().flatten().all(|c| c.abs() < 1e-12));
    }

    #[test]
    fn affine_forcing_sign_in_the_extension_quadrant() {
        // j up and to the right of i (n_x n_y > 0): the shear separates them and the drag
        // pulls i towards j, i.e. along +n.
        let s = 1.1 / 2f64.sqrt();
        let (ps, _) = pair_system(vec![[5.0, 5.0, 5.0], [5.0 + s, 5.0 + s, 5.0]], [10.0; 3]);
        let mut f = vec![[0.0; 3]; 2];
        ps.deterministic_forcing(100.0, &mut f);
        let a = ps.pairs[0].terms.alpha; // 1/0.2 − 2 = 3
        let want = a * 100.0 * 1.1 * 0.5 / 2f64.sqrt();
        assert!(
            (f[0][0] - want).abs() < 1e-9 && (f[0][1] - want).abs() < 1e-9,
            "{f:?}"
        );
        assert!((f[1][0] + want).abs() < 1e-9);
    }
}
