//! The time step: the largest Δt the limits of docs/model.md §6.4 allow, its fit to the next
//! sample boundary, its halving on a rejection (§6.6), and how often each limit bound.

use crate::error::SimError;
use crate::params::Params;
use crate::resistance::PairSet;
use crate::vec3::{dot, sub, V3};
use rayon::prelude::*;

/// Which docs/model.md §6.4 limit set a step's Δt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DtLimit {
    /// 0.1 h/|ḣ| (pair approach).
    Gap,
    /// 0.1 α/k (coat spring stiffness).
    Spring,
    /// Brownian diffusion over the gap, (α + ζ_ij) h².
    Brownian,
    /// Free Brownian diffusion of a particle with no pair inside the cutoff, over the skin.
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
    /// 0.1 h/|ḣ| (pair approach).
    pub gap: u64,
    /// 0.1 α/k (coat spring stiffness).
    pub spring: u64,
    /// Brownian diffusion over the gap, (α + ζ_ij) h².
    pub brownian: u64,
    /// Free Brownian diffusion of a particle with no pair inside the cutoff, over the skin.
    pub one_body: u64,
    /// The largest strain per step, `run.dt_max_strain`.
    pub strain: u64,
    /// Shortened to land on (or split evenly before) a sample boundary.
    pub boundary: u64,
    /// Steps halved after a rejection (overlap or list coverage).
    pub halved: u64,
    /// Stress control: steps whose solved rate fell below flow.min_rate and ran at it.
    pub rate_floor: u64,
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
            one_body: self.one_body + o.one_body,
            strain: self.strain + o.strain,
            boundary: self.boundary + o.boundary,
            halved: self.halved + o.halved,
            rate_floor: self.rate_floor + o.rate_floor,
        }
    }
}

/// The largest Δt allowed by docs/model.md §6.4 at the stage-0 `pairs` at shear rate
/// `rate`, with ḣ from the velocities `u` (the previous step's; under stress control this
/// step's deterministic U_C + γ̇U_E, since the rate can change a lot from step to step).
/// Ties between pairs go to the first in pair order, so the choice is deterministic.
///
/// The Brownian limits bound the random displacement of the step (kT = 1):
/// * pair (i, j): the gap's variance 2Δt bᵀR⁻¹b is at most 2Δt/(α + ζ_ij), with
///   ζ_ij = ζ_iζ_j/(ζ_i + ζ_j) the two one-body drags in series (R ⪰ α bbᵀ + diag ζ and
///   Sherman–Morrison), so Δt ≤ c_B (α + ζ_ij) h² keeps its rms below √(2c_B) h. α is the
///   shifted drag of R: near the cutoff it vanishes and the one-body drag bounds the motion.
///   Without background drag ζ_ij = 0 and the unshifted α stands in for it;
/// * one body: a particle with no pair inside the cutoff diffuses freely, variance 2Δt/ζ_k
///   per axis, so Δt ≤ c_1 ζ_k s²/2 keeps its rms below √c_1 times the skin s.
pub fn choose_dt(p: &Params, pairs: &PairSet, u: &[V3], rate: f64) -> DtChoice {
    let r = &p.dt;
    let brownian = p.brownian;
    let min_gap = p.law.min_gap;
    let zeta = &p.drag.translational;
    let best = pairs
        .pairs
        .par_iter()
        .with_min_len(1024)
        .map(|p| {
            let h = p.h.max(min_gap);
            let du = sub(u[p.j as usize], u[p.i as usize]);
            let hdot = dot(du, p.n) + rate * p.r * p.n[0] * p.n[1];
            let mut dt = f64::INFINITY;
            let mut limit = DtLimit::Strain;
            if hdot != 0.0 {
                dt = r.gap_fraction * h / hdot.abs();
                limit = DtLimit::Gap;
            }
            let k = p.terms.spring.stiffness;
            if k > 0.0 {
                let d = r.spring_fraction * p.terms.alpha / k;
                if d < dt {
                    (dt, limit) = (d, DtLimit::Spring);
                }
            }
            if brownian {
                let resistance = match zeta.is_empty() {
                    true => p.terms.alpha_unshifted,
                    false => {
                        let (zi, zj) = (zeta[p.i as usize], zeta[p.j as usize]);
                        p.terms.alpha + zi * zj / (zi + zj)
                    }
                };
                let d = r.brownian_fraction * resistance * h * h;
                if d < dt {
                    (dt, limit) = (d, DtLimit::Brownian);
                }
            }
            (dt, p.i, p.j, p.h, limit)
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
    if let Some((dt, k)) = one_body_limit(p, pairs) {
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

/// The one-body Brownian limit c_1 ζ_k s²/2 (see [`choose_dt`]) over the particles k with no
/// pair inside the cutoff, and the first such k with the smallest ζ_k; `None` without noise,
/// without background drag (the zero-mode projection then has no free particles to bound) or
/// when every particle has a pair.
fn one_body_limit(p: &Params, pairs: &PairSet) -> Option<(f64, u32)> {
    let zeta = &p.drag.translational;
    if !p.brownian || zeta.is_empty() {
        return None;
    }
    let mut paired = vec![false; zeta.len()];
    for q in &pairs.pairs {
        paired[q.i as usize] = true;
        paired[q.j as usize] = true;
    }
    let (k, z) = zeta
        .iter()
        .enumerate()
        .filter(|(k, _)| !paired[*k])
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let skin = p.neighbour_skin;
    Some((p.dt.one_body_fraction * z * skin * skin / 2.0, k as u32))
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
