//! Pairs inside the drag cutoff at one configuration, the resistance operator R built from
//! them, and the pair forcing vectors (docs/model.md §2, §5.1, §6.2).
//!
//! Unknowns: non-affine velocities u_k = v_k − γ̇ y_k e_x (N vectors), followed, with shear
//! modes, by w_k = ω_k − Ω∞ (another N vectors: a 2N-vector slice of `[f64; 3]`). For pair
//! p = (i, j), n from i to j, r = |r_j − r_i|, lever arms l_i = f_i r, l_j = f_j r with
//! f_i + f_j = 1 ([`lever_fraction`]; r/2 each for equal spheres):
//!   squeeze   (R x)_i ∋ α_n [n·(u_i − u_j)] n
//!   sliding   s = (I − nn)(u_i − u_j) + (l_i w_i + l_j w_j) × n,
//!             (R x)_i ∋ α_t s,  (R x)_j ∋ −α_t s,  torques (R x)_{w_i} ∋ l_i α_t n × s, (R x)_{w_j} ∋ l_j α_t n × s
//!   pumping   q = (I − nn)(w_i − w_j),  (R x)_{w_i} ∋ α_p q,  (R x)_{w_j} ∋ −α_p q
//!   drag      (R x)_k ∋ ζ_k u_k,  (R x)_{w_k} ∋ ζ_r,k w_k
//! Rigid translation and rotation of any pair give s = q = 0 for every r (l_i + l_j = r), so
//! the pair terms are frame invariant; both torques balance the moment of the sliding force.
//! Forcing on i (−… on j for forces, the same sign for the sliding torques), E∞n = (γ̇/2)(n_y, n_x, 0):
//!   F_E,i = α_n γ̇ r n_x n_y n + α_t r (I − nn) E∞n,   T_E,i = l_i r α_t n × E∞n
//!   F_C,i = −F_c(h) n   (the coat spring pushes i away from j)
//!   F_B   = Σ_modes √(2α_m/Δt) ξ_m B_mᵀ + one-body √(2ζ/Δt) ξ  (§5.1; B_m the mode's row)
//! Every per-particle sum runs over that particle's partners in index order (an adjacency
//! built from the pair list), never scattered, so the result is bit-identical for any thread
//! count.

use crate::laws::{lever_fraction, reduced_radius, PairLaw, PairTerms};
use crate::lees_edwards::LeesEdwardsBox;
use crate::neighbours::VerletList;
use crate::rng::normal_for;
use crate::vec3::{add, cross, dot, norm, scale, sub, V3};
use rayon::prelude::*;

/// Particles per parallel work item in per-particle loops: small systems stay on one thread.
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
    /// Surface gap r − (a_i + a_j).
    pub h: f64,
    /// Lever arms of the sliding mode, l_i = f_i r and l_j = f_j r ([`lever_fraction`]).
    pub lever_i: f64,
    pub lever_j: f64,
    pub terms: PairTerms,
}

/// A Verlet-list pair beyond the cutoff (no drag yet): what the Brownian limit of its
/// approach needs (`timestep.rs` `approach_limit`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeyondPair {
    pub i: u32,
    pub j: u32,
    /// Unit vector from i to j (minimum image).
    pub n: V3,
    /// Surface gap r − (a_i + a_j), at least the cutoff.
    pub h: f64,
    /// Reduced radius a_i a_j/(a_i + a_j).
    pub rstar: f64,
}

/// E∞·n per unit shear rate: (n_y, n_x, 0)/2.
#[inline]
fn strain_rate_on(n: V3) -> V3 {
    [0.5 * n[1], 0.5 * n[0], 0.0]
}

/// Two unit vectors completing n to a right-handed orthonormal frame (a pure function of n,
/// so both partners of a pair see the same basis).
#[inline]
pub fn tangent_basis(n: V3) -> (V3, V3) {
    let a = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() <= n[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let t1 = cross(n, a);
    let t1 = scale(1.0 / norm(t1), t1);
    (t1, cross(n, t1))
}

impl ActivePair {
    /// Normal lubrication force, positive when it pushes the pair apart:
    /// f = α (v_i − v_j)·n = α [(u_i − u_j)·n − γ̇ r n_x n_y].
    #[inline]
    pub fn lubrication_force(&self, u: &[V3], rate: f64) -> f64 {
        let du = sub(u[self.i as usize], u[self.j as usize]);
        self.terms.alpha * (dot(du, self.n) - rate * self.r * self.n[0] * self.n[1])
    }

    /// Sliding velocity s = (I − nn)(u_i − u_j) + (l_i w_i + l_j w_j) × n − r(I − nn)E∞n for
    /// the unknowns x = (u, w) of `n_particles` particles (the affine part included).
    #[inline]
    pub fn sliding_velocity(&self, x: &[V3], n_particles: usize, rate: f64) -> V3 {
        let (i, j) = (self.i as usize, self.j as usize);
        let n = self.n;
        let du = sub(x[i], x[j]);
        let du_t = sub(du, scale(dot(du, n), n));
        let spin = add(
            scale(self.lever_i, x[n_particles + i]),
            scale(self.lever_j, x[n_particles + j]),
        );
        let en = strain_rate_on(n);
        let en_t = sub(en, scale(dot(en, n), n));
        sub(add(du_t, cross(spin, n)), scale(rate * self.r, en_t))
    }

    /// Tangential lubrication force on i, −α_t s (zero without shear modes; j gets +α_t s).
    #[inline]
    pub fn tangential_force(&self, x: &[V3], n_particles: usize, rate: f64) -> V3 {
        if self.terms.alpha_t == 0.0 || x.len() < 2 * n_particles {
            return [0.0; 3];
        }
        scale(
            -self.terms.alpha_t,
            self.sliding_velocity(x, n_particles, rate),
        )
    }
}

/// The closest pair of the Verlet list at a configuration (for overlap detection).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPair {
    pub i: u32,
    pub j: u32,
    pub gap: f64,
}

/// One half-edge of a pair with shear modes, seen from its particle k: e points from k to the
/// partner, l_self/l_other are the lever arms of k and of the partner.
#[derive(Clone, Copy, Debug, Default)]
struct ShearEdge {
    e: V3,
    alpha_n: f64,
    alpha_t: f64,
    alpha_p: f64,
    l_self: f64,
    l_other: f64,
}

/// One-body drag relative to the affine flow (docs/model.md §4): ζ_k = f·6πηa_k on u_k and,
/// with rotations, ζ_r,k = f·8πηa_k³ on w_k (f = model.background_drag).
#[derive(Clone, Debug, Default)]
pub struct BackgroundDrag {
    pub translational: Vec<f64>,
    /// Empty without rotations.
    pub rotational: Vec<f64>,
}

impl BackgroundDrag {
    /// From the radii (in d) and the fraction f of Stokes drag.
    pub fn new(radii: &[f64], fraction: f64, rotations: bool) -> BackgroundDrag {
        use crate::units::{ETA, STOKES_DRAG};
        use std::f64::consts::PI;
        BackgroundDrag {
            // 6πηa_k = STOKES_DRAG·(a_k/0.5): exactly STOKES_DRAG for unit spheres
            translational: radii
                .iter()
                .map(|a| fraction * (STOKES_DRAG * (a / crate::laws::RADIUS)))
                .collect(),
            rotational: if rotations {
                radii
                    .iter()
                    .map(|a| fraction * 8.0 * PI * ETA * a * a * a)
                    .collect()
            } else {
                Vec::new()
            },
        }
    }
    /// The same ζ for n particles without rotations (tests and benches).
    pub fn uniform(n: usize, zeta: f64) -> BackgroundDrag {
        BackgroundDrag {
            translational: vec![zeta; n],
            rotational: Vec::new(),
        }
    }
    /// Any drag at all (then R is positive definite and needs no zero-mode projection).
    pub fn is_on(&self) -> bool {
        self.translational.iter().any(|&z| z > 0.0)
    }
}

/// Pairs with h < h_c at one configuration, plus each particle's adjacency into them.
#[derive(Clone, Debug, Default)]
pub struct PairSet {
    pub pairs: Vec<ActivePair>,
    /// Shear modes on: the unknowns are (u, w), 2N vectors.
    pub rotations: bool,
    /// Adjacency rows: edges of particle k are `edges[row_start[k]..row_start[k+1]]`, each
    /// (pair index, sign): sign +1 when k is the pair's i, −1 when it is j.
    row_start: Vec<usize>,
    edges: Vec<(u32, f64)>,
    /// Per edge, the partner particle and g = √α n: the off-diagonal block of R is −g gᵀ,
    /// stored compactly (rank one) for the squeeze-only R·u product.
    edge_partner: Vec<u32>,
    edge_g: Vec<V3>,
    /// Per edge with shear modes.
    edge_shear: Vec<ShearEdge>,
    /// Scratch: each pair's forcing load (reused by every forcing gather).
    loads: Vec<PairLoad>,
    /// Per list entry: the gap, the unit vector i → j and the pair when inside the cutoff.
    slots: Vec<(f64, V3, Option<ActivePair>)>,
    fill: Vec<usize>,
    pub closest: Option<ClosestPair>,
    /// Keep the list pairs beyond the cutoff in `beyond` (stage 0 of a Brownian run).
    pub track_beyond: bool,
    /// The list pairs beyond the cutoff, in list order, when `track_beyond`.
    pub beyond: Vec<BeyondPair>,
}

impl PairSet {
    /// Recomputes the pairs from the Verlet list at positions `pos` with particle radii
    /// `radii` (unwrapped positions are fine: separations use the minimum image with this
    /// box's offset).
    pub fn update(
        &mut self,
        list: &VerletList,
        b: &LeesEdwardsBox,
        pos: &[V3],
        radii: &[f64],
        law: &PairLaw,
    ) {
        let n = pos.len();
        self.rotations = law.shear_modes;
        self.slots
            .resize(list.len(), (f64::INFINITY, [0.0; 3], None));
        self.slots
            .par_iter_mut()
            .with_min_len(1024)
            .enumerate()
            .for_each(|(k, slot)| {
                let (i, j) = (list.owner[k], list.partners[k]);
                let d = b.minimum_image(sub(pos[j as usize], pos[i as usize]));
                let r = norm(d);
                let (ai, aj) = (radii[i as usize], radii[j as usize]);
                let contact = ai + aj;
                let h = r - contact;
                let n = scale(1.0 / r, d);
                *slot = (
                    h,
                    n,
                    (h < law.cutoff).then(|| ActivePair {
                        i,
                        j,
                        n,
                        r,
                        h,
                        lever_i: r * lever_fraction(ai, aj),
                        lever_j: r * lever_fraction(aj, ai),
                        terms: law.eval_pair(h, ai, aj),
                    }),
                );
            });
        self.pairs.clear();
        self.beyond.clear();
        self.closest = None;
        for (k, (h, n, p)) in self.slots.iter().enumerate() {
            let (i, j) = (list.owner[k], list.partners[k]);
            if self.closest.is_none_or(|c| *h < c.gap) {
                self.closest = Some(ClosestPair { i, j, gap: *h });
            }
            if let Some(p) = p {
                self.pairs.push(*p);
            } else if self.track_beyond {
                self.beyond.push(BeyondPair {
                    i,
                    j,
                    n: *n,
                    h: *h,
                    rstar: reduced_radius(radii[i as usize], radii[j as usize]),
                });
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
        if self.rotations {
            self.edge_shear
                .resize(self.edges.len(), ShearEdge::default());
            self.edge_shear
                .par_iter_mut()
                .zip(self.edges.par_iter())
                .with_min_len(4096)
                .for_each(|(se, &(p, sign))| {
                    let pair = &pairs[p as usize];
                    let (l_self, l_other) = if sign > 0.0 {
                        (pair.lever_i, pair.lever_j)
                    } else {
                        (pair.lever_j, pair.lever_i)
                    };
                    *se = ShearEdge {
                        e: scale(sign, pair.n),
                        alpha_n: pair.terms.alpha,
                        alpha_t: pair.terms.alpha_t,
                        alpha_p: pair.terms.alpha_p,
                        l_self,
                        l_other,
                    };
                });
        } else {
            self.edge_shear.clear();
        }
    }

    pub fn n_particles(&self) -> usize {
        self.row_start.len().saturating_sub(1)
    }

    /// Length of the unknown vector: N, or 2N with rotations.
    pub fn unknowns(&self) -> usize {
        if self.rotations {
            2 * self.n_particles()
        } else {
            self.n_particles()
        }
    }

    /// Edges (pair index, sign) of particle k.
    #[inline]
    pub fn edges_of(&self, k: usize) -> &[(u32, f64)] {
        &self.edges[self.row_start[k]..self.row_start[k + 1]]
    }

    /// Generalised pair forcing on the unknowns (`out` has [`Self::unknowns`] entries): for
    /// particle k, Σ over its pairs of sign·c_p·n_p + sign·t_p (force rows) and
    /// lever_k·τ_p + sign·ρ_p (torque rows), where `per_pair` returns (c_p, t_p, τ_p, ρ_p)
    /// as seen by the pair's i: a normal amplitude, a tangential force, a torque shared by
    /// both partners per unit lever arm, and a torque acting oppositely on the two.
    fn gather(&mut self, per_pair: impl Fn(&ActivePair) -> PairLoad + Sync, out: &mut [V3]) {
        // each pair's load once (into a reused buffer), then every particle sums its own
        // edges in order
        let mut loads = std::mem::take(&mut self.loads);
        self.pairs
            .par_iter()
            .with_min_len(1024)
            .map(&per_pair)
            .collect_into_vec(&mut loads);
        self.gather_loads(&loads, out);
        self.loads = loads;
    }

    fn gather_loads(&self, loads: &[PairLoad], out: &mut [V3]) {
        let n = self.n_particles();
        let (forces, torques) = out.split_at_mut(n);
        let rotations = self.rotations;
        self.sum_over_edges(forces, |mut f, p, sign| {
            let load = &loads[p];
            f = add(f, scale(sign * load.normal, self.pairs[p].n));
            if rotations {
                f = add(f, scale(sign, load.tangential));
            }
            f
        });
        if !rotations {
            return;
        }
        torques
            .par_chunks_mut(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(chunk, rows)| {
                for (o, row) in rows.iter_mut().enumerate() {
                    let k = chunk * PARTICLE_CHUNK + o;
                    let mut t = [0.0; 3];
                    for &(p, sign) in self.edges_of(k) {
                        let pair = &self.pairs[p as usize];
                        let load = &loads[p as usize];
                        let lever = if sign > 0.0 {
                            pair.lever_i
                        } else {
                            pair.lever_j
                        };
                        t = add(t, scale(lever, load.shared_torque));
                        t = add(t, scale(sign, load.opposite_torque));
                    }
                    *row = t;
                }
            });
    }

    /// F_E + F_C: the affine forcing at shear rate γ̇ (α_n γ̇ r n_x n_y along n, plus with
    /// shear modes α_t r (I − nn)E∞n and the torques l r α_t n × E∞n) minus the spring
    /// forces F_c along n when `springs`.
    pub fn forcing(&mut self, rate: f64, springs: bool, out: &mut [V3]) {
        let rotations = self.rotations;
        self.gather(
            |p| {
                let spring = if springs { p.terms.spring.force } else { 0.0 };
                let normal = p.terms.alpha * rate * p.r * p.n[0] * p.n[1] - spring;
                if !rotations || p.terms.alpha_t == 0.0 {
                    return PairLoad {
                        normal,
                        ..PairLoad::default()
                    };
                }
                let en = strain_rate_on(p.n);
                let en_t = sub(en, scale(dot(en, p.n), p.n));
                let a = p.terms.alpha_t * rate * p.r;
                PairLoad {
                    normal,
                    tangential: scale(a, en_t),
                    shared_torque: scale(a, cross(p.n, en)),
                    opposite_torque: [0.0; 3],
                }
            },
            out,
        );
    }

    /// F_E + F_C at shear rate γ̇ (springs included).
    pub fn deterministic_forcing(&mut self, rate: f64, out: &mut [V3]) {
        self.forcing(rate, true, out);
    }

    /// Brownian forcing times √Δt (so F_B = out/√Δt), kT = 1, docs/model.md §5.1:
    /// squeeze √(2α_n) ξ₀ n keyed by (seed, step, i, j); with shear modes sliding
    /// √(2α_t) ξ_m (t_m on i, −t_m on j, torques l_i n × t_m and l_j n × t_m) and pumping
    /// √(2α_p) ξ_m (torques t_m on i, −t_m on j), with (t_1, t_2) = [`tangent_basis`] and ξ_m
    /// keyed by (seed, step, i, j, m), m = 1, 2 (sliding), 3, 4 (pumping); one-body
    /// √(2ζ_k) ξ keyed by (seed, step, k, N + c) on u_k and (seed, step, k, N + 3 + c) on w_k.
    pub fn brownian_forcing_unit(
        &mut self,
        seed: u64,
        step: u64,
        drag: &BackgroundDrag,
        out: &mut [V3],
    ) {
        let n = self.n_particles();
        let rotations = self.rotations;
        self.gather(
            |p| {
                let key = |m: u64| {
                    if m == 0 {
                        normal_for(&[seed, step, p.i as u64, p.j as u64])
                    } else {
                        normal_for(&[seed, step, p.i as u64, p.j as u64, m])
                    }
                };
                let normal = (2.0 * p.terms.alpha).sqrt() * key(0);
                if !rotations {
                    return PairLoad {
                        normal,
                        ..PairLoad::default()
                    };
                }
                let (t1, t2) = tangent_basis(p.n);
                let at = (2.0 * p.terms.alpha_t).sqrt();
                let slide = add(scale(at * key(1), t1), scale(at * key(2), t2));
                let mut pump = [0.0; 3];
                if p.terms.alpha_p > 0.0 {
                    let ap = (2.0 * p.terms.alpha_p).sqrt();
                    pump = add(scale(ap * key(3), t1), scale(ap * key(4), t2));
                }
                PairLoad {
                    normal,
                    tangential: slide,
                    shared_torque: cross(p.n, slide),
                    opposite_torque: pump,
                }
            },
            out,
        );
        let nn = n as u64;
        if drag.is_on() {
            out[..n]
                .par_iter_mut()
                .with_min_len(PARTICLE_CHUNK)
                .enumerate()
                .for_each(|(k, f)| {
                    let amp = (2.0 * drag.translational[k]).sqrt();
                    for (c, fc) in f.iter_mut().enumerate() {
                        *fc += amp * normal_for(&[seed, step, k as u64, nn + c as u64]);
                    }
                });
            if rotations {
                out[n..]
                    .par_iter_mut()
                    .with_min_len(PARTICLE_CHUNK)
                    .enumerate()
                    .for_each(|(k, t)| {
                        let amp = (2.0 * drag.rotational[k]).sqrt();
                        for (c, tc) in t.iter_mut().enumerate() {
                            *tc += amp * normal_for(&[seed, step, k as u64, nn + 3 + c as u64]);
                        }
                    });
            }
        }
    }

    /// Each pair's squeeze noise of [`Self::brownian_forcing_unit`], √(2α_n) ξ₀ (the force on
    /// i along n, times √Δt), in pair order, into `out`.
    pub fn normal_noise_unit(&self, seed: u64, step: u64, out: &mut Vec<f64>) {
        self.pairs
            .par_iter()
            .with_min_len(1024)
            .map(|p| {
                (2.0 * p.terms.alpha).sqrt() * normal_for(&[seed, step, p.i as u64, p.j as u64])
            })
            .collect_into_vec(out);
    }

    /// The probe of the turning correction (docs/model.md §5.2): √(2α_n) η_p per pair, η_p
    /// keyed by (seed, step, i, j, 5), a stream no other noise uses, in pair order.
    pub fn turning_probe_unit(&self, seed: u64, step: u64, out: &mut Vec<f64>) {
        self.pairs
            .par_iter()
            .with_min_len(1024)
            .map(|p| {
                (2.0 * p.terms.alpha).sqrt()
                    * normal_for(&[seed, step, p.i as u64, p.j as u64, TURNING_STREAM])
            })
            .collect_into_vec(out);
    }

    /// Force rows: for each particle k, Σ over its pairs p of sign·v_p, v_p as seen by the
    /// pair's i (+v_p on i, −v_p on j); torque rows zero. Summed in each particle's edge
    /// order: deterministic.
    pub fn gather_pair_vectors(&self, v: &[V3], out: &mut [V3]) {
        let n = self.n_particles();
        let (forces, torques) = out.split_at_mut(n);
        self.sum_over_edges(forces, |f, p, sign| add(f, scale(sign, v[p])));
        torques.iter_mut().for_each(|t| *t = [0.0; 3]);
    }

    /// Each particle's row of `rows` (one per particle): `term` folded over its edges
    /// (pair index, sign) in edge order from zero, so the sum is deterministic.
    fn sum_over_edges(&self, rows: &mut [V3], term: impl Fn(V3, usize, f64) -> V3 + Sync) {
        rows.par_chunks_mut(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(chunk, rows)| {
                for (o, row) in rows.iter_mut().enumerate() {
                    let k = chunk * PARTICLE_CHUNK + o;
                    *row = self
                        .edges_of(k)
                        .iter()
                        .fold([0.0; 3], |f, &(p, sign)| term(f, p as usize, sign));
                }
            });
    }
}

/// The last word of the turning probe's keys (seed, step, i, j, 5): the shear modes' pair
/// noises use 1–4.
const TURNING_STREAM: u64 = 5;

/// What one pair contributes to the forcing of its two particles, as seen by its i (see
/// [`PairSet::gather`]).
#[derive(Clone, Copy, Debug, Default)]
struct PairLoad {
    normal: f64,
    tangential: V3,
    shared_torque: V3,
    opposite_torque: V3,
}

/// The resistance operator R (see the module doc): squeeze, and with shear modes sliding and
/// pumping, plus the one-body background drag.
#[derive(Clone, Copy)]
pub struct Resistance<'a> {
    pub pairs: &'a PairSet,
    pub drag: &'a BackgroundDrag,
}

impl Resistance<'_> {
    /// y = R x over each row's edges (parallel over rows). Squeeze only: the off-diagonal
    /// blocks in the rank-one form −g gᵀ, g = √α n (measured against an assembled 3×3 BSR
    /// product in `benches/matvec.rs`).
    pub fn apply(&self, x: &[V3], y: &mut [V3]) {
        if self.pairs.rotations {
            return self.apply_with_rotations(x, y);
        }
        y.par_chunks_mut(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(chunk, rows)| self.apply_rows(x, chunk * PARTICLE_CHUNK, rows));
    }

    /// R x with shear modes: each particle's force and torque rows in one pass over its
    /// edges, so every sliding velocity is computed once per half-edge.
    fn apply_with_rotations(&self, x: &[V3], y: &mut [V3]) {
        let ps = self.pairs;
        let n = ps.n_particles();
        let (forces, torques) = y.split_at_mut(n);
        forces
            .par_chunks_mut(PARTICLE_CHUNK)
            .zip(torques.par_chunks_mut(PARTICLE_CHUNK))
            .enumerate()
            .for_each(|(chunk, (f_rows, t_rows))| {
                for (o, (f_row, t_row)) in f_rows.iter_mut().zip(t_rows.iter_mut()).enumerate() {
                    let k = chunk * PARTICLE_CHUNK + o;
                    let mut f = scale(self.drag.translational[k], x[k]);
                    let mut t = scale(self.drag.rotational[k], x[n + k]);
                    let edges = ps.row_start[k]..ps.row_start[k + 1];
                    for (&o, se) in ps.edge_partner[edges.clone()]
                        .iter()
                        .zip(&ps.edge_shear[edges])
                    {
                        let o = o as usize;
                        let (s, dn) = Self::slide(x, n, k, o, se);
                        f = add(f, add(scale(se.alpha_n * dn, se.e), scale(se.alpha_t, s)));
                        let dw = sub(x[n + k], x[n + o]);
                        let q = sub(dw, scale(dot(dw, se.e), se.e));
                        t = add(
                            t,
                            add(
                                scale(se.l_self * se.alpha_t, cross(se.e, s)),
                                scale(se.alpha_p, q),
                            ),
                        );
                    }
                    *f_row = f;
                    *t_row = t;
                }
            });
    }

    /// Has background drag (R positive definite).
    pub fn has_drag(&self) -> bool {
        self.drag.is_on()
    }

    /// Rows `first..first + out.len()` of R x.
    #[inline]
    pub fn apply_rows(&self, x: &[V3], first: usize, out: &mut [V3]) {
        let ps = self.pairs;
        let n = ps.n_particles();
        for (o, row) in out.iter_mut().enumerate() {
            let k = first + o;
            if ps.rotations {
                *row = if k < n {
                    self.force_row(x, k)
                } else {
                    self.torque_row(x, k - n)
                };
                continue;
            }
            let uk = x[k];
            let mut acc = scale(self.drag.translational[k], uk);
            let edges = ps.row_start[k]..ps.row_start[k + 1];
            for (&other, &g) in ps.edge_partner[edges.clone()].iter().zip(&ps.edge_g[edges]) {
                acc = add(acc, scale(dot(sub(uk, x[other as usize]), g), g));
            }
            *row = acc;
        }
    }

    /// Sliding velocity of an edge of k with partner o (e from k to o).
    #[inline]
    fn slide(x: &[V3], n: usize, k: usize, o: usize, se: &ShearEdge) -> (V3, f64) {
        let du = sub(x[k], x[o]);
        let dn = dot(du, se.e);
        let spin = add(scale(se.l_self, x[n + k]), scale(se.l_other, x[n + o]));
        (add(sub(du, scale(dn, se.e)), cross(spin, se.e)), dn)
    }

    fn force_row(&self, x: &[V3], k: usize) -> V3 {
        let ps = self.pairs;
        let n = ps.n_particles();
        let mut acc = scale(self.drag.translational[k], x[k]);
        let edges = ps.row_start[k]..ps.row_start[k + 1];
        for (&o, se) in ps.edge_partner[edges.clone()]
            .iter()
            .zip(&ps.edge_shear[edges])
        {
            let (s, dn) = Self::slide(x, n, k, o as usize, se);
            acc = add(acc, add(scale(se.alpha_n * dn, se.e), scale(se.alpha_t, s)));
        }
        acc
    }

    fn torque_row(&self, x: &[V3], k: usize) -> V3 {
        let ps = self.pairs;
        let n = ps.n_particles();
        let mut acc = scale(self.drag.rotational[k], x[n + k]);
        let edges = ps.row_start[k]..ps.row_start[k + 1];
        for (&o, se) in ps.edge_partner[edges.clone()]
            .iter()
            .zip(&ps.edge_shear[edges])
        {
            let o = o as usize;
            let (s, _) = Self::slide(x, n, k, o, se);
            let dw = sub(x[n + k], x[n + o]);
            let q = sub(dw, scale(dot(dw, se.e), se.e));
            acc = add(
                acc,
                add(
                    scale(se.l_self * se.alpha_t, cross(se.e, s)),
                    scale(se.alpha_p, q),
                ),
            );
        }
        acc
    }

    /// The 3×3 diagonal blocks of every row, stored as [xx, yy, zz, xy, xz, yz]: ζ_k I +
    /// Σ α_n nnᵀ (+ α_t (I − nnᵀ) with shear modes) for the force rows, and ζ_r,k I +
    /// Σ (l_k² α_t + α_p)(I − nnᵀ) for the torque rows. (The u–w coupling within a particle
    /// is left out of the block-Jacobi preconditioner.)
    pub fn diagonal_blocks(&self, out: &mut [[f64; 6]]) {
        let ps = self.pairs;
        let n = ps.n_particles();
        out.par_iter_mut()
            .with_min_len(PARTICLE_CHUNK)
            .enumerate()
            .for_each(|(row, d)| {
                let (k, torque) = if row < n {
                    (row, false)
                } else {
                    (row - n, true)
                };
                let z = if torque {
                    self.drag.rotational[k]
                } else {
                    self.drag.translational[k]
                };
                let mut b = [z, z, z, 0.0, 0.0, 0.0];
                for &(p, sign) in ps.edges_of(k) {
                    let pair = &ps.pairs[p as usize];
                    let n = pair.n;
                    // a nnᵀ + c (I − nnᵀ) = c I + (a − c) nnᵀ
                    let (a, c) = if !ps.rotations {
                        (pair.terms.alpha, 0.0)
                    } else if !torque {
                        (pair.terms.alpha, pair.terms.alpha_t)
                    } else {
                        let l = if sign > 0.0 {
                            pair.lever_i
                        } else {
                            pair.lever_j
                        };
                        let c = l * l * pair.terms.alpha_t + pair.terms.alpha_p;
                        (0.0, c)
                    };
                    if c != 0.0 {
                        b[0] += c;
                        b[1] += c;
                        b[2] += c;
                    }
                    let a = a - c;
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
        ps.update(&list, &b, &pos, &vec![0.5; pos.len()], &law);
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
            drag: &BackgroundDrag::uniform(ps.n_particles(), 0.0),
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
        let (mut ps, _) = triangle();
        let mut f = vec![[0.0; 3]; 3];
        ps.deterministic_forcing(1000.0, &mut f);
        let total = f.iter().fold([0.0; 3], |a, &b| add(a, b));
        assert!(total.iter().all(|c| c.abs() < 1e-9), "{total:?}");
        ps.brownian_forcing_unit(
            3,
            17,
            &BackgroundDrag::uniform(ps.n_particles(), 0.0),
            &mut f,
        );
        let total = f.iter().fold([0.0; 3], |a, &b| add(a, b));
        assert!(total.iter().all(|c| c.abs() < 1e-12), "{total:?}");
        // and the resistance is symmetric: u·R w = w·R u, so action = reaction per pair
        let r = Resistance {
            pairs: &ps,
            drag: &BackgroundDrag::uniform(ps.n_particles(), 0.04),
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
        let (mut ps, _) = pair_system(vec![[5.0, 5.0, 5.0], [6.1, 5.0, 5.0]], [10.0; 3]);
        assert_eq!(ps.pairs.len(), 1);
        assert!((ps.pairs[0].terms.alpha - 3.0).abs() < 1e-12);
        let r = Resistance {
            pairs: &ps,
            drag: &BackgroundDrag::uniform(ps.n_particles(), 0.0),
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
        let (mut ps, _) = pair_system(vec![[5.0, 5.0, 5.0], [5.0 + s, 5.0 + s, 5.0]], [10.0; 3]);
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
