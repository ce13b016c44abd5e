//! The time step: the largest Δt the limits of docs/model.md §6.4 allow, its fit to the next
//! sample boundary, its halving on a rejection (§6.6), and how often each limit bound.

use crate::error::SimError;
use crate::laws::RSTAR_EQUAL;
use crate::params::Params;
use crate::resistance::{ActivePair, PairSet};
use crate::vec3::{dot, sub, V3};
use rayon::prelude::*;

/// Which docs/model.md §6.4 limit set a step's Δt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DtLimit {
    /// c_g h/|ḣ| (pair approach).
    Gap,
    /// c_s α/k (coat spring stiffness).
    Spring,
    /// Brownian diffusion over the gap, c_B A L², of a pair inside the cutoff or about to
    /// enter it (see `brownian_pair_limit`, `approach_limit`).
    Brownian,
    /// Free Brownian diffusion of a particle over the skin: c_1 ζ s²/2 with no pair inside
    /// the cutoff, c_f e s²/2 for every particle, e its resistance in its freest direction
    /// (see `one_body_limit`).
    OneBody,
    /// The largest strain per step.
    Strain,
}

/// Which limit of §6.4 set a time step, and at which pair (i, j, gap).
#[derive(Clone, Copy, Debug)]
pub struct DtChoice {
    /// The largest Δt allowed (× `run.dt_scale`).
    pub dt: f64,
    /// The pair (i, j, gap) that set it; none when the strain limit did.
    pub pair: Option<(u32, u32, f64)>,
    /// The limit that set it.
    pub limit: DtLimit,
}

/// How often each §6.4 limit set Δt, and how often the step was clipped to land on a sample
/// boundary, since the simulation was built or restored. Measurement only, like
/// [`crate::StageTimes`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct DtLimitCounts {
    /// c_g h/|ḣ| (pair approach).
    pub gap: u64,
    /// c_s α/k (coat spring stiffness).
    pub spring: u64,
    /// Brownian diffusion over the gap, c_B A L², of a pair inside the cutoff or about to
    /// enter it (see `brownian_pair_limit`, `approach_limit`).
    pub brownian: u64,
    /// The largest strain per step, `run.dt_max_strain`.
    pub strain: u64,
    /// Shortened to land on (or split evenly before) a sample boundary.
    pub boundary: u64,
    /// Steps halved after a rejection (overlap or list coverage).
    pub halved: u64,
    /// Stress control: steps whose solved rate fell below flow.min_rate and ran at it.
    pub rate_floor: u64,
    /// Free Brownian diffusion of a particle over the skin, with no pair inside the cutoff or
    /// across its pairs (an accepted step, counted with `gap` … `halved`).
    pub one_body: u64,
}

impl DtLimitCounts {
    /// The accepted steps counted: each is in exactly one of `gap` … `halved` (`rate_floor`
    /// counts on top of them).
    pub fn accepted_steps(&self) -> u64 {
        self.gap
            + self.spring
            + self.brownian
            + self.one_body
            + self.strain
            + self.boundary
            + self.halved
    }
}

/// Limit by limit, as for [`crate::StageTimes`].
impl std::ops::Add for DtLimitCounts {
    type Output = DtLimitCounts;
    fn add(self, o: DtLimitCounts) -> DtLimitCounts {
        DtLimitCounts {
            gap: self.gap + o.gap,
            spring: self.spring + o.spring,
            brownian: self.brownian + o.brownian,
            strain: self.strain + o.strain,
            boundary: self.boundary + o.boundary,
            halved: self.halved + o.halved,
            rate_floor: self.rate_floor + o.rate_floor,
            one_body: self.one_body + o.one_body,
        }
    }
}

/// The largest Δt allowed by docs/model.md §6.4 at the stage-0 `pairs` at shear rate
/// `rate`, with ḣ from the velocities `u`: this step's deterministic ones when they are solved
/// before Δt (Brownian forces, stress control), else the previous step's.
/// Ties between pairs go to the first in pair order, so the choice is deterministic.
///
/// The Brownian limits keep the random displacement of a step small against the length over
/// which the mobility changes (kT = 1); see [`brownian_pair_limit`], [`approach_limit`] and
/// [`one_body_limit`].
pub fn choose_dt(p: &Params, pairs: &PairSet, u: &[V3], rate: f64) -> DtChoice {
    let r = &p.dt;
    let brownian = p.brownian;
    let min_gap = p.law.min_gap;
    let env = if brownian {
        environment(p, pairs)
    } else {
        Vec::new()
    };
    let best = pairs
        .pairs
        .par_iter()
        .with_min_len(1024)
        .map(|q| {
            let h = q.h.max(min_gap);
            let du = sub(u[q.j as usize], u[q.i as usize]);
            let hdot = dot(du, q.n) + rate * q.r * q.n[0] * q.n[1];
            let mut dt = f64::INFINITY;
            let mut limit = DtLimit::Strain;
            if hdot != 0.0 {
                dt = r.gap_fraction * h / hdot.abs();
                limit = DtLimit::Gap;
            }
            let k = q.terms.spring.stiffness;
            if k > 0.0 {
                let d = r.spring_fraction * q.terms.alpha / k;
                if d < dt {
                    (dt, limit) = (d, DtLimit::Spring);
                }
            }
            if brownian {
                let (resistance, a_env) = gap_resistance(q, &env);
                let d = brownian_pair_limit(p, q, resistance, a_env, h);
                if d < dt {
                    (dt, limit) = (d, DtLimit::Brownian);
                }
            }
            (dt, q.i, q.j, q.h, limit)
        })
        // min with ties broken by pair order: deterministic
        .reduce(
            || (f64::INFINITY, u32::MAX, u32::MAX, 0.0, DtLimit::Strain),
            |a, b| {
                if b.0 < a.0 || (b.0 == a.0 && (b.1, b.2) < (a.1, a.2)) {
                    b
                } else {
                    a
                }
            },
        );
    let mut best = (best.0, Some((best.1, best.2, best.3)), best.4);
    if let Some((dt, i, j, h)) = approach_limit(p, pairs, &env) {
        if dt < best.0 {
            best = (dt, Some((i, j, h)), DtLimit::Brownian);
        }
    }
    if let Some((dt, k)) = one_body_limit(p, pairs, &env) {
        if dt < best.0 {
            best = (dt, Some((k, k, f64::INFINITY)), DtLimit::OneBody);
        }
    }
    let strain_limit = r.max_strain / rate;
    // run.dt_scale multiplies every limit at once (the Δt-independence check); × 1 is exact
    if best.0 < strain_limit {
        DtChoice {
            dt: best.0 * r.scale,
            pair: best.1,
            limit: best.2,
        }
    } else {
        DtChoice {
            dt: strain_limit * r.scale,
            pair: None,
            limit: DtLimit::Strain,
        }
    }
}

/// Per particle k: ζ_k and S_k = Σ_pairs α n nᵀ over its pairs (shifted α), the one-body and
/// pair resistance the particle feels, as the upper triangle (xx, xy, xz, yy, yz, zz).
/// Summed in pair order: deterministic.
fn environment(p: &Params, pairs: &PairSet) -> Vec<(f64, [f64; 6])> {
    let n = pairs.n_particles();
    let zeta = &p.drag.translational;
    let mut env: Vec<(f64, [f64; 6])> = (0..n)
        .map(|k| (zeta.get(k).copied().unwrap_or(0.0), [0.0; 6]))
        .collect();
    for q in &pairs.pairs {
        let t = packed_outer(q.terms.alpha, q.n);
        for k in [q.i as usize, q.j as usize] {
            for (s, x) in env[k].1.iter_mut().zip(t) {
                *s += x;
            }
        }
    }
    env
}

/// For pair q: A = α + α_env and α_env (see [`brownian_pair_limit`]).
fn gap_resistance(q: &ActivePair, env: &[(f64, [f64; 6])]) -> (f64, f64) {
    let alpha = q.terms.alpha;
    let side = |k: u32| {
        let (z, s) = &env[k as usize];
        (z + along(s, q.n) - alpha).max(0.0)
    };
    let (ei, ej) = (side(q.i), side(q.j));
    let a_env = if ei + ej > 0.0 {
        ei * ej / (ei + ej)
    } else {
        0.0
    };
    (alpha + a_env, a_env)
}

/// a v vᵀ packed as the upper triangle (xx, xy, xz, yy, yz, zz).
fn packed_outer(a: f64, v: V3) -> [f64; 6] {
    [
        a * v[0] * v[0],
        a * v[0] * v[1],
        a * v[0] * v[2],
        a * v[1] * v[1],
        a * v[1] * v[2],
        a * v[2] * v[2],
    ]
}

/// nᵀ S n of the packed symmetric S.
fn along(s: &[f64; 6], n: V3) -> f64 {
    s[0] * n[0] * n[0]
        + s[3] * n[1] * n[1]
        + s[5] * n[2] * n[2]
        + 2.0 * (s[1] * n[0] * n[1] + s[2] * n[0] * n[2] + s[4] * n[1] * n[2])
}

/// The Brownian limit of pair q at (guarded) gap h: Δt ≤ c_B A L², which keeps the gap's
/// random change √(2Δt/A) below √(2c_B) L (kT = 1), where
/// * A = α + α_env is the resistance to the gap's change: the pair's shifted α plus its
///   surroundings', α_env = e_i e_j/(e_i + e_j) in series, e_i = ζ_i + nᵀS_i n − α the
///   one-body drag and the other pairs of i along n (exact for an isolated pair, where
///   α_env = ζ_iζ_j/(ζ_i + ζ_j); an estimate in a network, which moves collectively);
/// * L = min(max(h, h_floor), A/|α'|) is the length over which the gap's mobility 1/A
///   changes (h_floor = `run.dt_brownian_gap_floor`, below which a step may cross h = 0 and
///   is rejected instead of Δt vanishing with h): h, or less
///   where α changes quickly against A, as near the cutoff, where α vanishes with a finite
///   slope while A is only the surroundings' drag. α' is the law's slope at h (from the
///   unit-sphere law: α' / α does not depend on the radii).
///
/// Without background drag and without other pairs A can vanish; then the unshifted α
/// stands in for A and L = h, as for a pair far from the cutoff.
fn brownian_pair_limit(p: &Params, q: &ActivePair, resistance: f64, a_env: f64, h: f64) -> f64 {
    let c = p.dt.brownian_fraction;
    let near = h.max(p.dt.brownian_gap_floor);
    if a_env == 0.0 {
        return c * q.terms.alpha_unshifted * near * near;
    }
    let eps = 1e-3;
    let law = &p.law;
    let (lo, hi) = (
        law.alpha_unshifted(h * (1.0 - eps)),
        law.alpha_unshifted(h * (1.0 + eps)),
    );
    let unit = law.alpha_unshifted(h);
    let rel_slope = if unit > 0.0 {
        ((lo - hi) / (2.0 * eps * h) / unit).abs()
    } else {
        0.0
    };
    let slope = rel_slope * q.terms.alpha_unshifted;
    let length = if slope > 0.0 {
        near.min(resistance / slope)
    } else {
        near
    };
    c * resistance * length * length
}

/// The Brownian limit of the list pairs beyond the cutoff, which a step can bring into the
/// drag: Δt ≤ c_B A L² (see [`brownian_pair_limit`]) with
/// * A = e_i e_j/(e_i + e_j), e_i = ζ_i + nᵀS_i n, the pair limit's α_env (no α of its own yet);
/// * L = (h − h_c) + A/|α'(h_c)|: the distance to the cutoff plus the length over which the
///   gap's mobility changes just inside it (α' of the pair's radii, α ∝ R*²), so that the
///   limit meets the pair limit at h_c and a step that crosses into the drag is no longer
///   than one that starts inside.
///
/// Returns the smallest (Δt, i, j, h), ties to the first in list order; `None` without
/// noise, when no pair is beyond the cutoff or when the drag has no slope there.
fn approach_limit(
    p: &Params,
    pairs: &PairSet,
    env: &[(f64, [f64; 6])],
) -> Option<(f64, u32, u32, f64)> {
    if !p.brownian || pairs.beyond.is_empty() {
        return None;
    }
    let law = &p.law;
    let (hc, eps) = (law.cutoff, 1e-3);
    let unit_slope =
        (law.alpha_unshifted(hc * (1.0 - eps)) - law.alpha_unshifted(hc * (1.0 + eps))).abs()
            / (2.0 * eps * hc);
    if !(unit_slope > 0.0) {
        return None;
    }
    let c = p.dt.brownian_fraction;
    pairs
        .beyond
        .iter()
        .filter_map(|q| {
            let side = |k: u32| {
                let (z, s) = &env[k as usize];
                z + along(s, q.n)
            };
            let (ei, ej) = (side(q.i), side(q.j));
            if !(ei + ej > 0.0) {
                return None;
            }
            let a = ei * ej / (ei + ej);
            let slope = unit_slope * (q.rstar / RSTAR_EQUAL).powi(2);
            let length = (q.h - hc).max(0.0) + a / slope;
            Some((c * a * length * length, q.i, q.j, q.h))
        })
        .reduce(|a, b| if b.0 < a.0 { b } else { a })
}

/// The smaller of two one-body Brownian limits, and the particle that sets it (ties to the
/// first):
/// * c_1 ζ_k s²/2 over the particles k with no pair inside the cutoff (see [`choose_dt`]);
/// * c_f e_k s²/2 over every particle (c_f = `run.dt_free_fraction`), e_k = ζ_k + λ_min(S_k)
///   the resistance of k in its freest direction, its one-body drag plus the smallest
///   eigenvalue of S_k = Σ_pairs α n nᵀ: a pair resists only the motion along its axis, so a
///   particle whose pairs lie along one axis or in one plane moves across them as freely as
///   one without pairs. Its rms step per axis √(2Δt/e_k) ≤ √c_f s = 0.0056 d keeps an attempt
///   that moves it by a quarter skin (halved, §6.5) a 4.5σ event. (e_k is a local estimate: a
///   particle whose neighbours move with it is freer; its mobility is at most 1/ζ_k.)
///
/// `env` holds (ζ_k, S_k) ([`environment`]). `None` without noise or without background drag
/// (the zero-mode projection then gives free motion no velocity).
fn one_body_limit(p: &Params, pairs: &PairSet, env: &[(f64, [f64; 6])]) -> Option<(f64, u32)> {
    let zeta = &p.drag.translational;
    if !p.brownian || zeta.is_empty() {
        return None;
    }
    let skin = p.neighbour_skin;
    // ties to the first particle: deterministic
    let free = env
        .iter()
        .enumerate()
        .map(|(k, (z, s))| (z + smallest_eigenvalue(s).max(0.0), k as u32))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(e, k)| (p.dt.free_fraction * e * skin * skin / 2.0, k))?;
    let mut paired = vec![false; zeta.len()];
    for q in &pairs.pairs {
        paired[q.i as usize] = true;
        paired[q.j as usize] = true;
    }
    let pairless = zeta
        .iter()
        .enumerate()
        .filter(|(k, _)| !paired[*k])
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, z)| (p.dt.one_body_fraction * z * skin * skin / 2.0, k as u32));
    Some(match pairless {
        Some(b) if b.0 <= free.0 => b,
        _ => free,
    })
}

/// The smallest eigenvalue of the symmetric 3×3 matrix packed as (xx, xy, xz, yy, yz, zz), by
/// the trigonometric solution of its characteristic cubic (Smith 1961).
fn smallest_eigenvalue(s: &[f64; 6]) -> f64 {
    let [xx, xy, xz, yy, yz, zz] = *s;
    let off = xy * xy + xz * xz + yz * yz;
    if off == 0.0 {
        return xx.min(yy).min(zz);
    }
    let q = (xx + yy + zz) / 3.0;
    let p2 = (xx - q).powi(2) + (yy - q).powi(2) + (zz - q).powi(2) + 2.0 * off;
    let p = (p2 / 6.0).sqrt();
    let (a, d, f) = ((xx - q) / p, (yy - q) / p, (zz - q) / p);
    let (b, c, e) = (xy / p, xz / p, yz / p);
    let det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
}

/// The Δt of a step's current attempt and how it came about.
#[derive(Clone, Copy, Debug)]
pub struct Attempt {
    /// The time step of this attempt.
    pub dt: f64,
    /// Lands exactly on the boundary (its strain is the boundary's, not γ₀ + γ̇Δt).
    pub lands: bool,
    /// Shortened to fit the boundary.
    pub clipped: bool,
    /// Rejected attempts so far.
    pub halvings: u32,
    /// The pair behind the latest rejection, else the one that set Δt (named on collapse).
    pub culprit: Option<(u32, u32, f64)>,
    /// The limit that set the first attempt's Δt.
    pub limit: DtLimit,
}

impl Attempt {
    /// The first attempt: the choice of §6.4 fitted to the `remaining` time to the next
    /// boundary — taken to land on it when it reaches (nearly) that far, halved to split
    /// what is left evenly rather than leave a sliver step when it reaches more than half.
    pub fn first(choice: &DtChoice, remaining: f64) -> Attempt {
        let mut dt = choice.dt;
        let mut lands = false;
        let mut clipped = false;
        if dt >= remaining * (1.0 - 1e-9) {
            clipped = dt > remaining;
            dt = remaining;
            lands = true;
        } else if dt > 0.5 * remaining {
            // split what is left evenly rather than leave a sliver step
            dt = 0.5 * remaining;
            clipped = true;
        }
        Attempt {
            dt,
            lands,
            clipped,
            halvings: 0,
            culprit: choice.pair,
            limit: choice.limit,
        }
    }

    /// Fails when Δt fell below `run.dt_min` — except for a step clipped short to land on
    /// a sample boundary, which is not a collapse.
    pub fn check_collapse(&self, p: &Params, step: u64, strain: f64) -> Result<(), SimError> {
        if self.dt < p.dt.min && !(self.lands && self.halvings == 0) {
            let (i, j, gap) = self.culprit.unwrap_or((0, 0, f64::NAN));
            return Err(SimError::TimeStepCollapsed {
                step,
                strain,
                dt: self.dt,
                i,
                j,
                gap,
            });
        }
        Ok(())
    }

    /// The next attempt after a rejection: half the step, which no longer lands.
    pub fn halve(&mut self) {
        self.dt *= 0.5;
        self.lands = false;
    }

    /// Counts the accepted step under the limit that shaped it.
    pub fn count(&self, counts: &mut DtLimitCounts) {
        match (self.halvings > 0, self.clipped, self.limit) {
            (true, _, _) => counts.halved += 1,
            (false, true, _) => counts.boundary += 1,
            (false, false, DtLimit::Gap) => counts.gap += 1,
            (false, false, DtLimit::Spring) => counts.spring += 1,
            (false, false, DtLimit::Brownian) => counts.brownian += 1,
            (false, false, DtLimit::OneBody) => counts.one_body += 1,
            (false, false, DtLimit::Strain) => counts.strain += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RunConfig;
    use crate::Simulation;

    /// run.dt_scale multiplies the chosen step whichever limit binds, and leaves the choice of
    /// the binding limit alone; 1 is the plain controller.
    #[test]
    fn dt_scale_multiplies_every_limit() {
        let mut cfg = RunConfig::default();
        cfg.system.n = 80;
        cfg.flow.pe = Some(1000.0);
        let mut sim = Simulation::new(&cfg).unwrap();
        sim.run_until(0.05, &mut ()).unwrap();
        let (_, s, ws) = sim.parts_mut();
        let mut p = Params::new(&cfg, &s.radii).unwrap();
        let rate = ws.rate;
        let choose = |p: &Params| choose_dt(p, &ws.stage0.pairs, &s.warm.unknowns, rate);
        let plain = choose(&p);
        for scale in [0.5, 2.0] {
            p.dt.scale = scale;
            let scaled = choose(&p);
            assert_eq!(scaled.dt, plain.dt * scale);
            assert_eq!(scaled.limit, plain.limit);
            assert_eq!(scaled.pair, plain.pair);
        }
        // a strain-limited choice is scaled too
        p.dt.max_strain = 1e-9;
        p.dt.scale = 1.0;
        let strain = choose(&p);
        assert_eq!(strain.limit, DtLimit::Strain);
        p.dt.scale = 0.5;
        assert_eq!(choose(&p).dt, 0.5 * strain.dt);
    }

    /// Two hard spheres along x at rest (ḣ = 0, so no gap limit), hard-sphere law
    /// α = 1/(2(h + ε)) − 1/(2(h_c + ε)) (reduced units, unit spheres), background drag
    /// fraction 0.01 (ζ = 0.04 each, so α_env = ζ/2 = 0.02 for the isolated pair):
    /// * at h = 0.24, near the cutoff: A = α + 0.02 = 0.102994, |α'| = 1/(2(h + ε)²) = 8.64450,
    ///   L = A/|α'| = 0.0119144 < h, Δt = c_B A L² = 1.82754e-8 (c_B = 0.00125);
    /// * at h = 0.3, beyond the cutoff (a list pair about to enter it): the approach limit,
    ///   A = 0.02, |α'(h_c)| = 1/(2(h_c + ε)²) = 7.96809, L = (h − h_c) + A/|α'| = 0.0525100,
    ///   Δt = c_B A L² = 6.89325e-8;
    /// * at h = 0.1 the pair limit (≈ 1.4e-5) is longer than the free limit of every
    ///   particle, c_f ζ s²/2 = 6.2e-7 (c_f = 0.0031, ζ = 0.04, s = 0.1), which binds;
    /// * at h = 0.34: L = 0.0925100, so the one-body limit c_1 ζ s²/2 = 1.25e-7 binds
    ///   (c_1 = 0.000625);
    /// * at h = 2·10⁻⁵, below the gap floor 10⁻⁴: A = 959.562, A/|α'| = 5.189·10⁻⁴, so
    ///   L = max(h, 10⁻⁴) = 10⁻⁴ and Δt = c_B A 10⁻⁸ = 1.19945e-8 (with L = h it would be 25
    ///   times shorter and would vanish as h → 0).
    #[test]
    fn brownian_limits_of_an_isolated_pair_have_the_documented_values() {
        use crate::config::{LawConfig, ModelConfig};
        let dt_of = |h: f64| {
            let mut cfg = RunConfig::default();
            cfg.model = ModelConfig::hard_sphere();
            assert!(matches!(cfg.model.law, LawConfig::HardSphere(_)));
            cfg.flow.pe = Some(1e-4);
            cfg.run.strain = 1e-4;
            cfg.run.warmup_strain = 0.0;
            cfg.run.sample_every = 1e-4;
            let pos = vec![[2.0, 2.0, 2.0], [3.0 + h, 2.0, 2.0]];
            let mut sim = Simulation::from_positions(&cfg, [5.0; 3], pos).unwrap();
            sim.run_until(0.0, &mut ()).unwrap();
            let (p, s, ws) = sim.parts_mut();
            let b = s.le_box(s.strain);
            ws.stage0
                .pairs
                .update(&ws.neighbours.list, &b, &s.pos, &s.radii, &p.law);
            choose_dt(p, &ws.stage0.pairs, &vec![[0.0; 3]; 2], 1e-4)
        };
        let (h, eps, hc) = (0.24f64, 5e-4, 0.25);
        let alpha = 0.5 / (h + eps) - 0.5 / (hc + eps);
        let a = alpha + 0.02;
        let length = a / (0.5 / ((h + eps) * (h + eps)));
        let want = 0.00125 * a * length * length;
        assert!((want - 1.82754e-8).abs() < 1e-13, "{want}");
        let near = dt_of(h);
        assert_eq!(near.limit, DtLimit::Brownian);
        assert!(
            ((near.dt - want) / want).abs() < 1e-5,
            "{} vs {want}",
            near.dt
        );
        let h = 2e-5;
        let a = 0.5 / (h + eps) - 0.5 / (hc + eps) + 0.02;
        assert!((a - 959.562).abs() < 1e-3 && a / (0.5 / ((h + eps) * (h + eps))) > 1e-4);
        let floor = 0.00125 * a * 1e-8;
        assert!((floor - 1.19945e-8).abs() < 1e-13, "{floor}");
        let contact = dt_of(h);
        assert_eq!(contact.limit, DtLimit::Brownian);
        assert!(
            ((contact.dt - floor) / floor).abs() < 1e-5,
            "{}",
            contact.dt
        );
        // beyond the cutoff: the approach limit, A = ζ/2 = 0.02, L = (h − h_c) + A/|α'(h_c)|
        let slope = 0.5 / ((hc + eps) * (hc + eps));
        let length = (0.3 - hc) + 0.02 / slope;
        let approach = 0.00125 * 0.02 * length * length;
        assert!((approach - 6.89325e-8).abs() < 1e-13, "{approach}");
        let entering = dt_of(0.3);
        assert_eq!(entering.limit, DtLimit::Brownian);
        assert_eq!(entering.pair.map(|(i, j, _)| (i, j)), Some((0, 1)));
        assert!(
            ((entering.dt - approach) / approach).abs() < 1e-5,
            "{} vs {approach}",
            entering.dt
        );
        // half way to the cutoff the pair limit, 0.00125 · 2.99886 · 0.0606² ≈ 1.4·10⁻⁵, is
        // longer than the free limit of every particle, c_f ζ s²/2 = 0.0031 · 0.04 · 0.01 / 2
        let middle = dt_of(0.1);
        assert_eq!(middle.limit, DtLimit::OneBody);
        assert_eq!(middle.pair, Some((0, 0, f64::INFINITY)));
        assert!(
            ((middle.dt - 6.2e-7) / 6.2e-7).abs() < 1e-12,
            "{}",
            middle.dt
        );
        // further out (still in the list) the one-body limit c_1 ζ s²/2 is the smaller:
        // the approach limit is 0.00125 · 0.02 · 0.0925² = 2.14·10⁻⁷ there
        let apart = dt_of(0.34);
        assert_eq!(apart.limit, DtLimit::OneBody);
        assert!(
            ((apart.dt - 1.25e-7) / 1.25e-7).abs() < 1e-12,
            "{}",
            apart.dt
        );
    }

    /// The smallest eigenvalue of packed symmetric 3×3 matrices with known spectra: a diagonal
    /// one, a rank-one α n nᵀ (0: free across n), [[2, 1, 0], [1, 2, 0], [0, 0, 5]] (1, 3, 5)
    /// and [[4, 1, 1], [1, 4, 1], [1, 1, 4]] (3, 3, 6).
    #[test]
    fn the_smallest_eigenvalue_of_known_matrices() {
        assert_eq!(smallest_eigenvalue(&[3.0, 0.0, 0.0, 1.0, 0.0, 2.0]), 1.0);
        let rank_one = packed_outer(7.0, [0.6, 0.0, 0.8]);
        assert!(smallest_eigenvalue(&rank_one).abs() < 1e-12);
        let got = smallest_eigenvalue(&[2.0, 1.0, 0.0, 2.0, 0.0, 5.0]);
        assert!((got - 1.0).abs() < 1e-12, "{got}");
        let got = smallest_eigenvalue(&[4.0, 1.0, 1.0, 4.0, 1.0, 4.0]);
        assert!((got - 3.0).abs() < 1e-12, "{got}");
    }

    /// A step that reaches the boundary lands on it (clipped only when it reached beyond);
    /// one that reaches more than half way goes half way; a short one is left alone.
    #[test]
    fn the_step_is_fitted_to_the_boundary() {
        let choice = |dt| DtChoice {
            dt,
            pair: None,
            limit: DtLimit::Strain,
        };
        let a = Attempt::first(&choice(2.0), 1.0);
        assert_eq!((a.dt, a.lands, a.clipped), (1.0, true, true));
        let a = Attempt::first(&choice(1.0), 1.0);
        assert_eq!((a.dt, a.lands, a.clipped), (1.0, true, false));
        let a = Attempt::first(&choice(0.75), 1.0);
        assert_eq!((a.dt, a.lands, a.clipped), (0.5, false, true));
        let mut a = Attempt::first(&choice(0.25), 1.0);
        assert_eq!((a.dt, a.lands, a.clipped), (0.25, false, false));
        let mut counts = DtLimitCounts::default();
        a.count(&mut counts);
        a.halvings = 1;
        a.halve();
        assert_eq!((a.dt, a.lands), (0.125, false));
        a.count(&mut counts);
        assert_eq!(
            (counts.strain, counts.halved, counts.accepted_steps()),
            (1, 1, 2)
        );
    }
}
