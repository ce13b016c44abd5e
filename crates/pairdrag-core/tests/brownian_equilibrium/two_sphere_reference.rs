//! A second, independent implementation of the Brownian step of docs/model.md for exactly two
//! equal spheres at Pe = 0 with the squeeze mode alone: the mid-point scheme with the pair's
//! noise turned with its axis (§5.2; for two spheres the turning correction is zero), the Δt
//! limits (§6.4), the rejection rules and the noise keys (§6.6, §6.7), written from the
//! documentation with the two-body resistance solved in closed form. It shares only the pair
//! law (`PairLaw`, tested on its own) and the deviate function with the code.
//!
//! Two uses: the code's steps are compared with it one by one (the code does what the
//! documentation says), and it runs ~10× faster than the code, so its long runs measure the
//! stationary distribution that the documented rules produce with the statistics the coat
//! needs.
//!
//! The two-body resistance: each sphere has the one-body drag ζ, the pair the squeeze
//! coefficient α (shifted) along n, the unit vector from sphere 0 to sphere 1. With the
//! centre-of-mass velocity c and the relative velocity w = u₁ − u₀, the balance
//! ζu₀ − α n n·w = F₀, ζu₁ + α n n·w = F₁ gives
//!   c = (F₀ + F₁)/(2ζ),   w = (I − nn)(F₁ − F₀)/ζ + n n·(F₁ − F₀)/(ζ + 2α),
//! and u₀ = c − w/2, u₁ = c + w/2.

use pairdrag_core::config::RunConfig;
use pairdrag_core::laws::PairLaw;
use pairdrag_core::rng::normal_for;
use pairdrag_core::vec3::{add, dot, norm, scale, sub, V3};

/// The documented rules and parameters of a two-sphere equilibrium run.
pub struct Reference {
    law: PairLaw,
    box_length: f64,
    zeta: f64,
    seed: u64,
    skin: f64,
    gap_fraction: f64,
    spring_fraction: f64,
    brownian_fraction: f64,
    one_body_fraction: f64,
    free_fraction: f64,
    gap_floor: f64,
    scale: f64,
    max_rejections: u32,
}

/// One accepted step.
pub struct Step {
    pub dt: f64,
    pub x1: [V3; 2],
    /// Rejected attempts before the accepted one.
    pub rejected: u32,
}

/// Which Δt limit the reference applied (for the comparison's failure messages).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    Gap,
    Spring,
    Brownian,
    Approach,
    OneBody,
    Free,
    Boundary,
}

/// Pair quantities at one configuration.
struct Pair {
    h: f64,
    n: V3,
    inside: bool,
    alpha: f64,
    alpha_unshifted: f64,
    spring: f64,
    stiffness: f64,
}

impl Reference {
    /// The rules of a run config (equal unit spheres, cubic box of side `box_length`).
    pub fn new(c: &RunConfig, box_length: f64) -> Reference {
        let r = &c.run;
        // ζ = f·6πηa with 6πηa = 4 for a unit sphere (docs/model.md §1.1, §4)
        let zeta = c.model.background_drag.get() * 4.0;
        Reference {
            law: PairLaw::from_model(&c.model),
            box_length,
            zeta,
            seed: c.system.seed,
            skin: r.neighbour_skin,
            gap_fraction: r.dt_gap_fraction,
            spring_fraction: r.dt_spring_fraction,
            brownian_fraction: r.dt_brownian_fraction,
            one_body_fraction: r.dt_one_body_fraction,
            free_fraction: r.dt_free_fraction,
            gap_floor: r.dt_brownian_gap_floor,
            scale: r.dt_scale,
            max_rejections: r.max_rejections,
        }
    }

    fn minimum_image(&self, mut d: V3) -> V3 {
        for x in d.iter_mut() {
            *x -= self.box_length * (*x / self.box_length).round();
        }
        d
    }

    fn pair(&self, x: &[V3; 2]) -> Pair {
        let d = self.minimum_image(sub(x[1], x[0]));
        let r = norm(d);
        let h = r - 1.0;
        let t = self.law.eval_pair(h, 0.5, 0.5);
        Pair {
            h,
            n: scale(1.0 / r, d),
            inside: h < self.law.cutoff,
            alpha: t.alpha,
            alpha_unshifted: t.alpha_unshifted,
            spring: t.spring.force,
            stiffness: t.spring.stiffness,
        }
    }

    /// u₀, u₁ for forces F₀, F₁ (closed form of the module doc).
    fn velocities(&self, q: &Pair, f: [V3; 2]) -> [V3; 2] {
        let c = scale(0.5 / self.zeta, add(f[0], f[1]));
        let df = sub(f[1], f[0]);
        let along = dot(df, q.n);
        let across = sub(df, scale(along, q.n));
        let w = add(
            scale(1.0 / self.zeta, across),
            scale(along / (self.zeta + 2.0 * q.alpha), q.n),
        );
        [sub(c, scale(0.5, w)), add(c, scale(0.5, w))]
    }

    /// Spring forces: −F_c n on sphere 0, +F_c n on sphere 1.
    fn spring_forces(q: &Pair) -> [V3; 2] {
        [scale(-q.spring, q.n), scale(q.spring, q.n)]
    }

    /// |dα/dh| of the unshifted law at h, by a central difference.
    fn slope(&self, h: f64) -> f64 {
        let e = 1e-3;
        ((self.law.alpha_unshifted(h * (1.0 - e)) - self.law.alpha_unshifted(h * (1.0 + e)))
            / (2.0 * e * h))
            .abs()
    }

    /// The Δt of §6.4 (before the boundary) and the limit that sets it.
    fn limits(&self, q: &Pair, u_det: &[V3; 2]) -> (f64, Limit) {
        let s = self.skin;
        // every particle: c_f (ζ + λ_min(α n nᵀ)) s²/2, and λ_min of a rank-one matrix is 0
        let mut best = (self.free_fraction * self.zeta * s * s / 2.0, Limit::Free);
        let mut take = |dt: f64, l: Limit| {
            if dt < best.0 {
                best = (dt, l);
            }
        };
        if q.inside {
            let h = q.h.max(self.law.min_gap);
            let hdot = dot(sub(u_det[1], u_det[0]), q.n);
            if hdot != 0.0 {
                take(self.gap_fraction * h / hdot.abs(), Limit::Gap);
            }
            if q.stiffness > 0.0 {
                take(self.spring_fraction * q.alpha / q.stiffness, Limit::Spring);
            }
            // A = α + ζζ/(ζ + ζ): each sphere's resistance besides this pair is its ζ
            let a = q.alpha + self.zeta / 2.0;
            let slope = self.slope(h) / self.law.alpha_unshifted(h) * q.alpha_unshifted;
            let near = h.max(self.gap_floor);
            let length = if slope > 0.0 {
                near.min(a / slope)
            } else {
                near
            };
            take(
                self.brownian_fraction * a * length * length,
                Limit::Brownian,
            );
        } else {
            take(
                self.one_body_fraction * self.zeta * s * s / 2.0,
                Limit::OneBody,
            );
            // a pair beyond the cutoff (the only one the Verlet list can hold here)
            let a = self.zeta / 2.0;
            let hc = self.law.cutoff;
            let length = (q.h - hc) + a / self.slope(hc);
            take(
                self.brownian_fraction * a * length * length,
                Limit::Approach,
            );
        }
        (best.0 * self.scale, best.1)
    }

    /// One accepted step from the wrapped positions `x0`, the `step`-th of the run, with
    /// `remaining` τ_a to the next sample boundary.
    pub fn step(&self, x0: [V3; 2], step: u64, remaining: f64) -> (Step, Limit) {
        let q0 = self.pair(&x0);
        let fc0 = Self::spring_forces(&q0);
        let u_det = self.velocities(&q0, fc0);
        let (mut dt, mut limit) = self.limits(&q0, &u_det);
        // land on the boundary (a step that reached it within 10⁻⁹ keeps its limit), or
        // split what is left evenly rather than leave a sliver
        if dt >= remaining * (1.0 - 1e-9) {
            if dt > remaining {
                limit = Limit::Boundary;
            }
            dt = remaining;
        } else if dt > 0.5 * remaining {
            (dt, limit) = (0.5 * remaining, Limit::Boundary);
        }
        let n_particles = 2u64;
        for attempt in 0..=self.max_rejections {
            // fresh deviates per attempt, keyed by (seed, step ⊕ attempt·2⁴⁸, …)
            let key = step ^ (u64::from(attempt) << 48);
            let pair_noise = if q0.inside {
                (2.0 * q0.alpha).sqrt() * normal_for(&[self.seed, key, 0, 1])
            } else {
                0.0
            };
            let one_body = (2.0 * self.zeta).sqrt();
            // the pair's noise along its axis n: at X₀ in the predictor, at X′ in the
            // corrector (the same deviate and amplitude); the one-body noise is the same at
            // both stages, and for two spheres the turning correction K vanishes
            let noise_along = |n: V3| -> [V3; 2] {
                std::array::from_fn(|k| {
                    let own: V3 = std::array::from_fn(|c| {
                        one_body * normal_for(&[self.seed, key, k as u64, n_particles + c as u64])
                    });
                    let sign = if k == 0 { 1.0 } else { -1.0 };
                    scale(1.0 / dt.sqrt(), add(own, scale(sign * pair_noise, n)))
                })
            };
            let noise = noise_along(q0.n);
            let ub = self.velocities(&q0, noise);
            let u0 = [add(u_det[0], ub[0]), add(u_det[1], ub[1])];
            let xp = [add(x0[0], scale(dt, u0[0])), add(x0[1], scale(dt, u0[1]))];
            let q1 = self.pair(&xp);
            let fc1 = Self::spring_forces(&q1);
            // a pair that entered the cutoff gets drag, no noise
            let noise1 = noise_along(q1.n);
            let u1 = self.velocities(&q1, [add(fc1[0], noise1[0]), add(fc1[1], noise1[1])]);
            let x1: [V3; 2] =
                std::array::from_fn(|k| add(x0[k], scale(0.5 * dt, add(u0[k], u1[k]))));
            let h1 = self.pair(&x1).h;
            let longest = (0..2)
                .map(|k| norm(sub(xp[k], x0[k])).max(norm(sub(x1[k], x0[k]))))
                .fold(0.0, f64::max);
            let overlap = q1.h <= self.law.min_gap || h1 <= self.law.min_gap;
            if !overlap && longest < self.skin / 4.0 {
                let rejected = attempt;
                return (Step { dt, x1, rejected }, limit);
            }
            dt *= 0.5;
        }
        panic!("step {step}: more than {} rejections", self.max_rejections);
    }
}
