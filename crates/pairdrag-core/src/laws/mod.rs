//! Pair laws as pure functions of the surface gap h (physics.md §2–3). Reduced units: d = 1,
//! kT = 1, τ_a = 1, so η = 4/(3π) and, for equal spheres (a = 1/2, reduced radius R* = a/2 =
//! 1/4), the Reynolds squeeze coefficient is α̃_R = 6πηR*²/h = 1/(2h).
//!
//! [`PairLaw`] bundles the chosen drag and spring laws with the cutoff shift (§2.4) and the
//! inner guard (§2.5); [`PairLaw::eval`] gives everything the resistance, the forcing, the
//! time-step control and the stress need for one pair.

use crate::config::{CoatLubricationKind, LawKind, ModelConfig, SpringKind};
use crate::units::ETA;
use std::f64::consts::PI;

/// Reduced radius R* = a_i a_j/(a_i + a_j) of two unit-diameter spheres.
pub const RSTAR_EQUAL: f64 = 0.25;
/// Sphere radius a in d.
pub const RADIUS: f64 = 0.5;

/// Reduced radius R* = a_i a_j/(a_i + a_j) (= 1/4 for two unit-diameter spheres).
#[inline]
pub fn reduced_radius(ai: f64, aj: f64) -> f64 {
    ai * aj / (ai + aj)
}

/// Jeffrey–Onishi sliding function g2(λ) = 4λ(2 + λ + 2λ²)/(15(1 + λ)³), λ = a_j/a_i
/// (= 1/6 at λ = 1). a_i g2(a_j/a_i) is symmetric under i ↔ j.
#[inline]
pub fn jeffrey_onishi_g2(lambda: f64) -> f64 {
    4.0 * lambda * (2.0 + lambda + 2.0 * lambda * lambda) / (15.0 * (1.0 + lambda).powi(3))
}

/// Sliding (tangential) coefficient, physics.md §2.3, leading logarithm:
///   α_t = 6πη a_i g2(a_j/a_i) ln(ā/h_eff),  ā = (a_i + a_j)/2,  h_eff = max(h, h_t),
/// clipped at 0 where ā/h_eff < 1. Equal spheres: α_t = πηa ln(a/h_eff) = (2/3) ln(1/(2h_eff)).
/// a_i g2(a_j/a_i) is evaluated in its symmetric form 4 a_i a_j (2(a_i² + a_j²) + a_i a_j) /
/// (15 (a_i + a_j)³), so swapping the particles gives the same bits.
#[inline]
pub fn sliding_alpha(h: f64, floor: f64, ai: f64, aj: f64) -> f64 {
    let abar = 0.5 * (ai + aj);
    let log = (abar / h.max(floor)).ln().max(0.0);
    let sum = ai + aj;
    let a_g2 = 4.0 * (ai * aj) * (2.0 * (ai * ai + aj * aj) + ai * aj) / (15.0 * sum * sum * sum);
    6.0 * PI * ETA * a_g2 * log
}

/// Share f_i of the centre distance taken by sphere i's sliding lever arm, l_i = f_i r:
///   f_i = a_i (4a_i + a_j) / (2 (2(a_i² + a_j²) + a_i a_j)),   f_i + f_j = 1,
/// chosen so that l_i α_t reproduces the Jeffrey–Onishi torque–translation coupling
/// 4πη a_i² (1/5) λ(4 + λ)/(1 + λ)² ln (Y^B, λ = a_j/a_i) at contact; f = 1/2 for equal
/// spheres (physics.md §2.3's r/2). Any split with l_i + l_j = r keeps the pair frame invariant.
#[inline]
pub fn lever_fraction(ai: f64, aj: f64) -> f64 {
    ai * (4.0 * ai + aj) / (2.0 * (2.0 * (ai * ai + aj * aj) + ai * aj))
}

/// Pumping (relative rolling) coefficient, physics.md §2.3:
///   α_p = 8πη ā³ (3/40) ln(ā/h_eff),  clipped at 0;
/// equal spheres α_p = (3/5)πηa³ ln(a/h_eff) = 0.1 ln(1/(2h_eff)). With sliding it gives
/// Y^C_11 = (1/5) ln and Y^C_12 = (1/20) ln for equal spheres. For unequal spheres ā³ stands
/// in for a³ [ASSUMED: the pumping term is minor and switchable].
#[inline]
pub fn pumping_alpha(h: f64, floor: f64, ai: f64, aj: f64) -> f64 {
    let abar = 0.5 * (ai + aj);
    let log = (abar / h.max(floor)).ln().max(0.0);
    8.0 * PI * ETA * abar.powi(3) * 0.075 * log
}

/// Reynolds squeeze coefficient α_R(h) = 6πη R*²/h (physics.md §2.1; Jeffrey–Onishi X^A
/// leading term). For equal unit spheres α̃_R = 1/(2h).
#[inline]
pub fn reynolds_alpha(h: f64, rstar: f64) -> f64 {
    6.0 * PI * ETA * rstar * rstar / h
}

/// Next-order squeeze term 6πηa·(9/40)·ln(a/h), clipped at zero (LAMMPS `pair lubricate`);
/// = 0.9 ln(0.5/h) for equal unit spheres.
#[inline]
pub fn reynolds_log_alpha(h: f64, a: f64) -> f64 {
    (6.0 * PI * ETA * a * 0.225 * (a / h).ln()).max(0.0)
}

/// The same term for unequal spheres: 6πη a_i·λ(1 + 7λ + λ²)/(5(1 + λ)³)·ln(ā/h), λ = a_j/a_i,
/// ā = (a_i + a_j)/2 (Jeffrey–Onishi X^A log coefficient; 9/40 at λ = 1, symmetric in i ↔ j).
#[inline]
pub fn reynolds_log_alpha_pair(h: f64, ai: f64, aj: f64) -> f64 {
    if ai == aj {
        return reynolds_log_alpha(h, ai);
    }
    let l = aj / ai;
    let abar = 0.5 * (ai + aj);
    let g = l * (1.0 + 7.0 * l + l * l) / (5.0 * (1.0 + l).powi(3));
    (6.0 * PI * ETA * ai * g * (abar / h).ln()).max(0.0)
}

/// Coat-modified squeeze lubrication (physics.md §2.2): Reynolds–Darcy thin-gap integral
///
///   α_c(h) = π R*² { 12η [1/(2δ) − h/(2(2δ)²)] + (η/d_p²) ∫_h^{2δ} (1 − h/H)/[(H/2δ)^m + κ₀] dH }
///
/// for h < 2δ, and α_R(h) for h ≥ 2δ. It is C¹ at 2δ. The bracket g(h) = α_c/(πηR*²) is
/// tabulated once on log-spaced gaps in [h_min, 2δ] with its exact slope
/// dg/dh = −6/(2δ)² − (1/d_p²)∫_h^{2δ} dH/(H[(H/2δ)^m + κ₀]), and interpolated by cubic
/// Hermite polynomials in (ln h, ln g).
#[derive(Clone, Debug)]
pub struct CoatLubricationTable {
    two_delta: f64,
    ln_h0: f64,
    dln_h: f64,
    ln_g: Vec<f64>,
    /// d ln g / d ln h at the nodes, for cubic Hermite interpolation.
    slope: Vec<f64>,
}

impl CoatLubricationTable {
    /// Default table size (physics.md §2.2: about 2000 points).
    pub const POINTS: usize = 2000;

    /// `two_delta` = 2δ, `pore` = d_p, `m` the compression exponent, `kappa0` the floor,
    /// `h_min` the smallest tabulated gap.
    pub fn new(two_delta: f64, pore: f64, m: f64, kappa0: f64, h_min: f64, points: usize) -> Self {
        let w = |hh: f64| (hh / two_delta).powf(m) + kappa0;
        let ln_h0 = h_min.ln();
        let dln_h = (two_delta.ln() - ln_h0) / (points - 1) as f64;
        let hs: Vec<f64> = (0..points)
            .map(|k| {
                if k == points - 1 {
                    two_delta
                } else {
                    (ln_h0 + k as f64 * dln_h).exp()
                }
            })
            .collect();
        // Cumulative A(h) = ∫_h^{2δ} dH/w and B(h) = ∫_h^{2δ} dH/(H w) from the top, by
        // 5-point Gauss–Legendre on each interval in s = ln H (dH = H ds).
        const GX: [f64; 5] = [
            -0.906_179_845_938_664,
            -0.538_469_310_105_683,
            0.0,
            0.538_469_310_105_683,
            0.906_179_845_938_664,
        ];
        const GW: [f64; 5] = [
            0.236_926_885_056_189,
            0.478_628_670_499_366,
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
        ];
        let mut a = vec![0.0; points];
        let mut b = vec![0.0; points];
        for k in (0..points - 1).rev() {
            let (s0, s1) = (hs[k].ln(), hs[k + 1].ln());
            let (mid, half) = (0.5 * (s0 + s1), 0.5 * (s1 - s0));
            let (mut da, mut db) = (0.0, 0.0);
            for (x, wt) in GX.iter().zip(GW) {
                let hh = (mid + half * x).exp();
                da += wt * hh / w(hh);
                db += wt / w(hh);
            }
            a[k] = a[k + 1] + half * da;
            b[k] = b[k + 1] + half * db;
        }
        // g = 12[1/(2δ) − h/(2(2δ)²)] + (A − hB)/d_p²,  dg/dh = −6/(2δ)² − B/d_p²
        let mut ln_g = Vec::with_capacity(points);
        let mut slope = Vec::with_capacity(points);
        for (k, &h) in hs.iter().enumerate() {
            let g = 12.0 * (1.0 / two_delta - h / (2.0 * two_delta * two_delta))
                + (a[k] - h * b[k]) / (pore * pore);
            let dg = -6.0 / (two_delta * two_delta) - b[k] / (pore * pore);
            ln_g.push(g.ln());
            slope.push(h * dg / g);
        }
        CoatLubricationTable {
            two_delta,
            ln_h0,
            dln_h,
            ln_g,
            slope,
        }
    }

    /// α_c(h) for the reduced radius `rstar`; h is clamped into the tabulated range below 2δ
    /// and the Reynolds value is returned at and above 2δ.
    pub fn alpha(&self, h: f64, rstar: f64) -> f64 {
        if h >= self.two_delta {
            return reynolds_alpha(h, rstar);
        }
        let x = ((h.ln() - self.ln_h0) / self.dln_h).max(0.0);
        let k = (x as usize).min(self.ln_g.len() - 2);
        let t = (x - k as f64).min(1.0);
        // cubic Hermite in (ln h, ln g) with the exact node slopes
        let (t2, t3) = (t * t, t * t * t);
        let ln_g = (2.0 * t3 - 3.0 * t2 + 1.0) * self.ln_g[k]
            + (t3 - 2.0 * t2 + t) * self.dln_h * self.slope[k]
            + (-2.0 * t3 + 3.0 * t2) * self.ln_g[k + 1]
            + (t3 - t2) * self.dln_h * self.slope[k + 1];
        PI * ETA * rstar * rstar * ln_g.exp()
    }
}

/// Multiplicative coat form α = α_R(h)[1 + A((2δ − h)/h)^q] for h < 2δ (physics.md §2.2,
/// the selectable alternative), A = c(δ/d_p)².
#[inline]
pub fn multiplicative_coat_alpha(h: f64, rstar: f64, two_delta: f64, big_a: f64, q: f64) -> f64 {
    let base = reynolds_alpha(h, rstar);
    if h >= two_delta {
        base
    } else {
        base * (1.0 + big_a * ((two_delta - h) / h).powf(q))
    }
}

/// Spring force F(h) (≥ 0, pushes apart) and stiffness k(h) = −dF/dh of a compressed coat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringTerms {
    pub force: f64,
    pub stiffness: f64,
}

/// Power-law coat spring (physics.md §3.2), for 0 < h < 2δ:
///   F = k 2δ [(2δ/h)^p − 1]/p (p > 0),  F = k 2δ ln(2δ/h) (p = 0);
///   k(h) = k (2δ)^(p+1)/h^(p+1).
#[inline]
pub fn power_spring(h: f64, two_delta: f64, k: f64, p: f64) -> SpringTerms {
    if h >= two_delta {
        return SpringTerms {
            force: 0.0,
            stiffness: 0.0,
        };
    }
    let ratio = two_delta / h;
    let force = if p == 0.0 {
        k * two_delta * ratio.ln()
    } else {
        k * two_delta * (ratio.powf(p) - 1.0) / p
    };
    SpringTerms {
        force,
        stiffness: k * ratio.powf(p + 1.0),
    }
}

/// Hookean spring F = k(range − h), stiffness k, for h < range.
#[inline]
pub fn hookean_spring(h: f64, range: f64, k: f64) -> SpringTerms {
    if h >= range {
        SpringTerms {
            force: 0.0,
            stiffness: 0.0,
        }
    } else {
        SpringTerms {
            force: k * (range - h),
            stiffness: k,
        }
    }
}

/// Winkler thin elastic layer F = πR*E(2δ − h)²/(2δ), k(h) = 2πR*E(2δ − h)/(2δ).
#[inline]
pub fn winkler_spring(h: f64, two_delta: f64, modulus: f64, rstar: f64) -> SpringTerms {
    if h >= two_delta {
        return SpringTerms {
            force: 0.0,
            stiffness: 0.0,
        };
    }
    let c = two_delta - h;
    SpringTerms {
        force: PI * rstar * modulus * c * c / two_delta,
        stiffness: 2.0 * PI * rstar * modulus * c / two_delta,
    }
}

/// Normalisation of the Alexander–de Gennes bracket so that F(δ) = k·2δ:
/// 7·2^(5/4) + 5·2^(−7/4) − 12.
pub fn alexander_de_gennes_norm() -> f64 {
    7.0 * 2f64.powf(1.25) + 5.0 * 2f64.powf(-1.75) - 12.0
}

/// Alexander–de Gennes brush pair (Derjaguin form), x = h/2δ < 1:
///   F = (k 2δ/C)[7x^(−5/4) + 5x^(7/4) − 12],  k(h) = (35k/(4C))(x^(−9/4) − x^(3/4)),
/// with C = [`alexander_de_gennes_norm`]. F and k vanish at x = 1.
#[inline]
pub fn alexander_de_gennes_spring(h: f64, two_delta: f64, k: f64) -> SpringTerms {
    if h >= two_delta {
        return SpringTerms {
            force: 0.0,
            stiffness: 0.0,
        };
    }
    let c = alexander_de_gennes_norm();
    let x = h / two_delta;
    SpringTerms {
        force: k * two_delta / c * (7.0 * x.powf(-1.25) + 5.0 * x.powf(1.75) - 12.0),
        stiffness: 35.0 * k / (4.0 * c) * (x.powf(-2.25) - x.powf(0.75)),
    }
}

/// Everything one pair at gap h contributes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairTerms {
    /// Shifted squeeze coefficient α(h) − α(h_c) ≥ 0 (kT τ_a/d²).
    pub alpha: f64,
    /// Unshifted coefficient, used for time-step estimates.
    pub alpha_unshifted: f64,
    pub spring: SpringTerms,
    /// Coats touch (h < 2δ), or the hard-sphere spring is compressed.
    pub contact: bool,
    /// Shifted sliding coefficient α_t(h) − α_t(h_c) ≥ 0 (0 without shear modes).
    pub alpha_t: f64,
    /// Shifted pumping coefficient α_p(h) − α_p(h_c) ≥ 0 (0 without shear modes or pumping).
    pub alpha_p: f64,
}

#[derive(Clone, Debug)]
enum Drag {
    Darcy(CoatLubricationTable),
    Multiplicative { big_a: f64, q: f64 },
    RegularisedReynolds { eps: f64 },
}

#[derive(Clone, Copy, Debug)]
enum Spring {
    Power { k: f64, p: f64 },
    Hookean { k: f64 },
    Winkler { modulus: f64 },
    AlexanderDeGennes { k: f64 },
}

/// The resolved pair law of a run: drag law, spring law, cutoff shift and inner guard.
#[derive(Clone, Debug)]
pub struct PairLaw {
    drag: Drag,
    spring: Spring,
    log_term: bool,
    /// Spring / contact range: 2δ (coated) or the hard-sphere spring range.
    pub contact_range: f64,
    /// Drag cutoff h_c.
    pub cutoff: f64,
    /// α(h_c) subtracted below the cutoff (§2.4); 0 with `cutoff_shift = false`.
    pub shift: f64,
    /// Inner guard h_min (§2.5): gaps are evaluated at max(h, h_min).
    pub min_gap: f64,
    /// Tangential modes (§2.3) on.
    pub shear_modes: bool,
    /// Pumping mode on (with shear modes).
    pub pumping: bool,
    /// h_t of the shear-mode logarithm ln(ā/max(h, h_t)): the pore size d_p (coated) or the
    /// Reynolds regularisation ε (hard-sphere law).
    pub shear_log_floor: f64,
    cutoff_shift: bool,
}

impl PairLaw {
    pub fn from_model(m: &ModelConfig) -> PairLaw {
        let two_delta = 2.0 * m.coat_thickness;
        let (drag, spring, contact_range) = match m.law {
            LawKind::Coated => {
                let drag = match m.coat_lubrication {
                    CoatLubricationKind::Darcy => Drag::Darcy(CoatLubricationTable::new(
                        two_delta,
                        m.pore_size,
                        m.permeability_m,
                        m.permeability_floor,
                        m.min_gap,
                        CoatLubricationTable::POINTS,
                    )),
                    CoatLubricationKind::Multiplicative => Drag::Multiplicative {
                        big_a: m.multiplicative_a * (m.coat_thickness / m.pore_size).powi(2),
                        q: m.multiplicative_q,
                    },
                };
                let spring = match m.spring_law {
                    SpringKind::Power => Spring::Power {
                        k: m.spring_k,
                        p: m.spring_p,
                    },
                    SpringKind::Hookean => Spring::Hookean { k: m.spring_k },
                    SpringKind::Winkler => Spring::Winkler {
                        modulus: m.spring_k,
                    },
                    SpringKind::AlexanderDeGennes => Spring::AlexanderDeGennes { k: m.spring_k },
                };
                (drag, spring, two_delta)
            }
            LawKind::HardSphere => (
                Drag::RegularisedReynolds {
                    eps: m.regularisation,
                },
                Spring::Hookean { k: m.hs_spring_k },
                m.hs_spring_range,
            ),
        };
        let shear_log_floor = match m.law {
            LawKind::Coated => m.pore_size,
            LawKind::HardSphere => m.regularisation,
        };
        let mut law = PairLaw {
            drag,
            spring,
            log_term: m.reynolds_log_term,
            contact_range,
            cutoff: m.cutoff,
            shift: 0.0,
            min_gap: m.min_gap,
            shear_modes: m.shear_modes,
            pumping: m.shear_modes && m.pumping_mode,
            shear_log_floor,
            cutoff_shift: m.cutoff_shift,
        };
        if m.cutoff_shift {
            law.shift = law.alpha_unshifted(m.cutoff);
        }
        law
    }

    /// The drag law of two unit-diameter spheres without the cutoff shift, at h ≥ h_min.
    pub fn alpha_unshifted(&self, h: f64) -> f64 {
        self.squeeze_unshifted(h, RADIUS, RADIUS)
    }

    /// Squeeze coefficient of spheres of radii a_i, a_j without the cutoff shift: every law
    /// scales with the reduced radius R* = a_i a_j/(a_i + a_j) (α ∝ R*², §2.1–2.2).
    pub fn squeeze_unshifted(&self, h: f64, ai: f64, aj: f64) -> f64 {
        let h = h.max(self.min_gap);
        let rstar = reduced_radius(ai, aj);
        let main = match &self.drag {
            Drag::Darcy(table) => table.alpha(h, rstar),
            Drag::Multiplicative { big_a, q } => {
                multiplicative_coat_alpha(h, rstar, self.contact_range, *big_a, *q)
            }
            Drag::RegularisedReynolds { eps } => reynolds_alpha(h + eps, rstar),
        };
        if self.log_term {
            main + reynolds_log_alpha_pair(h, ai, aj)
        } else {
            main
        }
    }

    /// Spring of two unit-diameter spheres.
    pub fn spring(&self, h: f64) -> SpringTerms {
        self.spring_pair(h, RSTAR_EQUAL)
    }

    /// Spring of a pair with reduced radius R*: the Derjaguin approximation scales a
    /// curved-surface force with R*, so every law is multiplied by R*/R*_equal = 4R*
    /// (1 for equal unit spheres; the Winkler law carries R* itself).
    pub fn spring_pair(&self, h: f64, rstar: f64) -> SpringTerms {
        let h = h.max(self.min_gap);
        let r = self.contact_range;
        let s = rstar / RSTAR_EQUAL;
        let scaled = |t: SpringTerms| SpringTerms {
            force: s * t.force,
            stiffness: s * t.stiffness,
        };
        match self.spring {
            Spring::Power { k, p } => scaled(power_spring(h, r, k, p)),
            Spring::Hookean { k } => scaled(hookean_spring(h, r, k)),
            Spring::Winkler { modulus } => winkler_spring(h, r, modulus, rstar),
            Spring::AlexanderDeGennes { k } => scaled(alexander_de_gennes_spring(h, r, k)),
        }
    }

    /// All terms of a pair of unit-diameter spheres at gap h.
    pub fn eval(&self, h: f64) -> PairTerms {
        self.eval_pair(h, RADIUS, RADIUS)
    }

    /// All terms of a pair of radii a_i, a_j at surface gap h = r − a_i − a_j (0 drag at
    /// and beyond the cutoff). Symmetric in i ↔ j.
    pub fn eval_pair(&self, h: f64, ai: f64, aj: f64) -> PairTerms {
        if h >= self.cutoff {
            return PairTerms {
                alpha: 0.0,
                alpha_unshifted: 0.0,
                spring: SpringTerms {
                    force: 0.0,
                    stiffness: 0.0,
                },
                contact: false,
                alpha_t: 0.0,
                alpha_p: 0.0,
            };
        }
        let equal = ai == RADIUS && aj == RADIUS;
        let alpha_unshifted = self.squeeze_unshifted(h, ai, aj);
        let shift = if equal || !self.cutoff_shift {
            self.shift
        } else {
            self.squeeze_unshifted(self.cutoff, ai, aj)
        };
        let (mut alpha_t, mut alpha_p) = (0.0, 0.0);
        if self.shear_modes {
            let (floor, hc) = (self.shear_log_floor, self.cutoff);
            let h = h.max(self.min_gap);
            let shift_t = if self.cutoff_shift {
                sliding_alpha(hc, floor, ai, aj)
            } else {
                0.0
            };
            alpha_t = (sliding_alpha(h, floor, ai, aj) - shift_t).max(0.0);
            if self.pumping {
                let shift_p = if self.cutoff_shift {
                    pumping_alpha(hc, floor, ai, aj)
                } else {
                    0.0
                };
                alpha_p = (pumping_alpha(h, floor, ai, aj) - shift_p).max(0.0);
            }
        }
        PairTerms {
            alpha: (alpha_unshifted - shift).max(0.0),
            alpha_unshifted,
            spring: self.spring_pair(h, reduced_radius(ai, aj)),
            contact: h < self.contact_range,
            alpha_t,
            alpha_p,
        }
    }

    /// Coat relaxation time τ_c(h) = α_c(h)/k(h) (physics.md §3.3, unshifted α), ∞ without
    /// a spring.
    pub fn relaxation_time(&self, h: f64) -> f64 {
        let k = self.spring(h).stiffness;
        if k > 0.0 {
            self.alpha_unshifted(h) / k
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// The coated law with physics.md's reference parameters (m = 2, κ₀ = 1e-3, p = 1,
    /// k_c = 1e5: the values its §2.2 and §3.3 tables are computed for), pinned so that the
    /// tables are checked whatever the calibrated defaults are.
    fn coated() -> PairLaw {
        PairLaw::from_model(&ModelConfig {
            permeability_m: 2.0,
            permeability_floor: 1e-3,
            spring_p: 1.0,
            spring_k: 1e5,
            ..ModelConfig::default()
        })
    }

    #[test]
    fn reynolds_reduced_form_is_one_over_2h() {
        for h in [1e-4, 0.003, 0.02, 0.25] {
            assert!(rel(reynolds_alpha(h, RSTAR_EQUAL), 1.0 / (2.0 * h)) < 1e-14);
        }
        // log term: 0.9 ln(0.5/h); clipped beyond h = a
        assert!(rel(reynolds_log_alpha(0.005, RADIUS), 0.9 * 100f64.ln()) < 1e-13);
        assert_eq!(reynolds_log_alpha(0.6, RADIUS), 0.0);
    }

    /// physics.md §2.2 table (m = 2, κ₀ = 1e-3, unshifted), quoted to three figures there.
    #[test]
    fn coat_lubrication_matches_the_specification_table() {
        let law = coated();
        let table = [
            (0.018, 64.5),
            (0.015, 309.0),
            (0.012, 923.0),
            (0.010, 1.70e3),
            (0.008, 3.03e3),
            (0.005, 7.51e3),
            (0.002, 2.65e4),
            (0.001, 5.64e4),
            (5e-4, 1.04e5),
            (1e-4, 2.30e5),
        ];
        for (h, want) in table {
            let got = law.alpha_unshifted(h);
            assert!(rel(got, want) < 6e-3, "h = {h}: {got} vs {want}");
        }
        assert!(rel(law.alpha_unshifted(0.02), 25.0) < 1e-12);
    }

    #[test]
    fn coat_lubrication_is_c1_at_contact() {
        let law = coated();
        let td = 0.02;
        let e = 1e-7;
        // value: inside the coat the law meets Reynolds to second order in the distance
        let below = law.alpha_unshifted(td - e);
        assert!(rel(below, 1.0 / (2.0 * (td - e))) < 1e-7, "{below}");
        let slope_in =
            (law.alpha_unshifted(td - e) - law.alpha_unshifted(td - 3.0 * e)) / (2.0 * e);
        let slope_out = -1.0 / (2.0 * td * td); // d/dh of 1/(2h)
        assert!(rel(slope_in, slope_out) < 2e-2, "{slope_in} vs {slope_out}");
    }

    #[test]
    fn coat_closed_form_m0_kappa0() {
        // m = 0, κ₀ = 0: α = πηR*²[12/(2δ) − 6h/(2δ)² + (2δ − h − h ln(2δ/h))/d_p²]
        let (td, dp) = (0.02, 5e-4);
        let t = CoatLubricationTable::new(td, dp, 0.0, 0.0, 1e-7, 2000);
        for h in [0.015, 0.005, 1e-3] {
            let exact = PI
                * ETA
                * RSTAR_EQUAL.powi(2)
                * (12.0 / td - 6.0 * h / (td * td) + (td - h - h * (td / h).ln()) / (dp * dp));
            assert!(rel(t.alpha(h, RSTAR_EQUAL), exact) < 1e-6, "h = {h}");
        }
    }

    #[test]
    fn cutoff_shift_makes_alpha_vanish_continuously() {
        let law = coated();
        assert!(rel(law.shift, 2.0) < 1e-12); // 1/(2·0.25)
        assert!(law.eval(0.25 - 1e-9).alpha < 1e-6);
        assert_eq!(law.eval(0.25).alpha, 0.0);
        assert!(rel(law.eval(0.1).alpha, 5.0 - 2.0) < 1e-12);
    }

    #[test]
    fn cutoff_shift_can_be_switched_off() {
        let law = PairLaw::from_model(&ModelConfig {
            cutoff_shift: false,
            ..ModelConfig::default()
        });
        assert_eq!(law.shift, 0.0);
        assert!(rel(law.eval(0.1).alpha, 5.0) < 1e-12);
        assert_eq!(law.eval(0.25).alpha, 0.0); // a jump at the cutoff
    }

    #[test]
    fn inner_guard_clamps_the_gap() {
        let law = coated();
        assert_eq!(law.eval(1e-9).alpha, law.eval(1e-7).alpha);
        assert!(law.eval(1e-9).spring.force.is_finite());
    }

    /// physics.md §3.3 table (p = 1, k_c = 1e5).
    #[test]
    fn power_spring_matches_the_specification_table() {
        let law = coated();
        for (h, f, k) in [
            (0.018, 222.0, 1.23e5),
            (0.010, 2.0e3, 4.0e5),
            (0.002, 1.8e4, 1.0e7),
            (1e-4, 3.98e5, 4.0e9), // exact F = 2000·199 (the table rounds to 4.0e5)
        ] {
            let s = law.spring(h);
            assert!(rel(s.force, f) < 3e-3, "F({h}) = {}", s.force);
            assert!(rel(s.stiffness, k) < 5e-3, "k({h}) = {}", s.stiffness);
        }
        // exact: F(δ) = k·2δ = 2000, k(δ) = 4k = 4e5
        let s = power_spring(0.01, 0.02, 1e5, 1.0);
        assert!(rel(s.force, 2000.0) < 1e-14 && rel(s.stiffness, 4e5) < 1e-14);
        assert_eq!(law.spring(0.02).force, 0.0);
        // τ_c(0.01) = 4.3e-3, τ_c(0.008) = 4.9e-3 (the table's maximum)
        assert!(rel(law.relaxation_time(0.010), 4.3e-3) < 0.02);
        assert!(rel(law.relaxation_time(0.008), 4.9e-3) < 0.02);
    }

    #[test]
    fn springs_stiffness_is_minus_the_derivative() {
        let td = 0.02;
        let laws: Vec<Box<dyn Fn(f64) -> SpringTerms>> = vec![
            Box::new(|h| power_spring(h, td, 1e5, 1.0)),
            Box::new(|h| power_spring(h, td, 1e5, 2.5)),
            Box::new(|h| power_spring(h, td, 1e5, 0.0)),
            Box::new(|h| hookean_spring(h, td, 1e5)),
            Box::new(|h| winkler_spring(h, td, 1e5, RSTAR_EQUAL)),
            Box::new(|h| alexander_de_gennes_spring(h, td, 1e5)),
        ];
        for f in &laws {
            for h in [0.003, 0.01, 0.017] {
                let e = 1e-7;
                let num = -(f(h + e).force - f(h - e).force) / (2.0 * e);
                assert!(rel(f(h).stiffness, num) < 1e-5, "h = {h}");
            }
        }
        // p → 0 limit and the hookean value near contact
        assert!(rel(power_spring(0.01, td, 1e5, 0.0).force, 1e5 * td * 2f64.ln()) < 1e-14);
        assert!(rel(hookean_spring(0.015, td, 1e5).force, 500.0) < 1e-12);
        // Winkler: π·0.25·1e5·(0.01)²/0.02 = 392.699…
        assert!(
            rel(
                winkler_spring(0.01, td, 1e5, 0.25).force,
                PI * 0.25 * 1e5 * 1e-4 / 0.02
            ) < 1e-14
        );
        // Alexander–de Gennes: F(δ) = k·2δ by construction, F(2δ) = 0
        assert!(rel(alexander_de_gennes_spring(0.01, td, 1e5).force, 2000.0) < 1e-12);
        assert!(
            alexander_de_gennes_spring(td * (1.0 - 1e-9), td, 1e5)
                .force
                .abs()
                < 1e-6
        );
    }

    #[test]
    fn hard_sphere_law_is_regularised_reynolds_plus_short_spring() {
        let m = ModelConfig {
            law: LawKind::HardSphere,
            ..ModelConfig::default()
        };
        let law = PairLaw::from_model(&m);
        let eps = 5e-4;
        let shift = 1.0 / (2.0 * (0.25 + eps));
        for h in [1e-6, 1e-3, 0.05] {
            assert!(rel(law.eval(h).alpha, 1.0 / (2.0 * (h + eps)) - shift) < 1e-12);
        }
        assert_eq!(law.eval(0.005).spring.force, 1e6 * 0.005);
        assert_eq!(law.eval(0.011).spring.force, 0.0);
        assert!(law.eval(0.005).contact && !law.eval(0.011).contact);
    }

    #[test]
    fn multiplicative_form() {
        // A = 0.01·(0.01/0.0005)² = 4, q = 2: at h = δ, α = α_R(δ)(1 + 4) = 50·5
        let m = ModelConfig {
            coat_lubrication: CoatLubricationKind::Multiplicative,
            ..ModelConfig::default()
        };
        let law = PairLaw::from_model(&m);
        assert!(rel(law.alpha_unshifted(0.01), 250.0) < 1e-12);
        assert!(rel(law.alpha_unshifted(0.03), 1.0 / 0.06) < 1e-12);
    }

    #[test]
    fn shear_mode_coefficients_exact_numbers() {
        assert!(rel(jeffrey_onishi_g2(1.0), 1.0 / 6.0) < 1e-15);
        // a_i g2(a_j/a_i) is symmetric in i ↔ j
        let (ai, aj) = (0.5, 0.7);
        assert!(
            rel(
                ai * jeffrey_onishi_g2(aj / ai),
                aj * jeffrey_onishi_g2(ai / aj)
            ) < 1e-14
        );
        // equal spheres: α_t = (2/3) ln(1/(2h)), α_p = 0.1 ln(1/(2h)) (reduced units)
        let dp = 5e-4;
        assert!(rel(sliding_alpha(0.01, dp, 0.5, 0.5), 2.0 / 3.0 * 50f64.ln()) < 1e-14);
        assert!(rel(pumping_alpha(0.01, dp, 0.5, 0.5), 0.1 * 50f64.ln()) < 1e-14);
        // inside the coat's Brinkman length the log stops at h_t = d_p: ln(0.5/5e-4) = ln 1000
        assert!(rel(sliding_alpha(1e-5, dp, 0.5, 0.5), 2.0 / 3.0 * 1000f64.ln()) < 1e-14);
        // and it is switched off where ā/h < 1
        assert_eq!(sliding_alpha(0.6, dp, 0.5, 0.5), 0.0);
        assert_eq!(pumping_alpha(0.6, dp, 0.5, 0.5), 0.0);
        // unequal: ā = 0.6, 6πη = 8 in reduced units
        let want = 8.0 * 0.5 * jeffrey_onishi_g2(1.4) * (0.6f64 / 0.01).ln();
        assert!(rel(sliding_alpha(0.01, dp, 0.5, 0.7), want) < 1e-14);
        // 8πη = 32/3 reduced; ā³ = 0.216
        let want = 32.0 / 3.0 * 0.216 * 0.075 * 60f64.ln();
        assert!(rel(pumping_alpha(0.01, dp, 0.5, 0.7), want) < 1e-13);
    }

    #[test]
    fn lever_fractions_split_the_distance() {
        assert_eq!(lever_fraction(0.5, 0.5), 0.5);
        assert!(rel(lever_fraction(0.5, 0.7), 1.35 / 3.66) < 1e-15);
        assert!((lever_fraction(0.5, 0.7) + lever_fraction(0.7, 0.5) - 1.0).abs() < 1e-15);
        // l_i α_t = Jeffrey–Onishi Y^B at contact (r = a_i + a_j): 4πη a_i² (1/5) λ(4+λ)/(1+λ)²
        let (ai, aj) = (0.5, 0.7);
        let l = 1.4f64;
        let lhs = (ai + aj) * lever_fraction(ai, aj) * 6.0 * PI * ETA * ai * jeffrey_onishi_g2(l);
        let rhs = 4.0 * PI * ETA * ai * ai * 0.2 * l * (4.0 + l) / ((1.0 + l) * (1.0 + l));
        assert!(rel(lhs, rhs) < 1e-14, "{lhs} vs {rhs}");
    }

    #[test]
    fn shear_modes_are_shifted_to_vanish_at_the_cutoff() {
        let law = PairLaw::from_model(&ModelConfig {
            shear_modes: true,
            ..ModelConfig::default()
        });
        let t = law.eval(0.01);
        assert!(rel(t.alpha_t, 2.0 / 3.0 * (50f64.ln() - 2f64.ln())) < 1e-14);
        assert!(rel(t.alpha_p, 0.1 * (50f64.ln() - 2f64.ln())) < 1e-14);
        assert!(law.eval(0.25 - 1e-9).alpha_t < 1e-8);
        // off by default
        assert_eq!(coated().eval(0.01).alpha_t, 0.0);
        let no_pump = PairLaw::from_model(&ModelConfig {
            shear_modes: true,
            pumping_mode: false,
            ..ModelConfig::default()
        });
        assert_eq!(no_pump.eval(0.01).alpha_p, 0.0);
        assert!(no_pump.eval(0.01).alpha_t > 0.0);
    }

    /// Unequal radii: α ∝ R*² (α_R = 6πηR*²/h = 8R*²/h reduced, shifted at h_c with the same
    /// R*), springs ∝ R*/R*_equal (Derjaguin), everything symmetric in i ↔ j.
    #[test]
    fn unequal_radii_use_the_reduced_radius() {
        let law = coated();
        let rstar = reduced_radius(0.5, 0.7);
        assert!(rel(rstar, 0.35 / 1.2) < 1e-15);
        let t = law.eval_pair(0.1, 0.5, 0.7);
        assert!(rel(t.alpha, 8.0 * rstar * rstar * (1.0 / 0.1 - 1.0 / 0.25)) < 1e-13);
        let c = law.eval_pair(0.01, 0.5, 0.7);
        assert!(rel(c.spring.force, 4.0 * rstar * 2000.0) < 1e-13); // F(δ) = k·2δ·4R*
        assert!(
            rel(
                c.alpha_unshifted,
                law.alpha_unshifted(0.01) * rstar * rstar / 0.0625
            ) < 1e-12
        );
        let s = law.eval_pair(0.01, 0.7, 0.5);
        assert_eq!((c.alpha, c.spring.force), (s.alpha, s.spring.force));
        // equal radii reproduce the unit-sphere law exactly
        assert_eq!(law.eval_pair(0.01, 0.5, 0.5), law.eval(0.01));
        // next-order log term: λ = 1 gives 9/40; symmetric
        assert_eq!(
            reynolds_log_alpha_pair(0.01, 0.5, 0.5),
            reynolds_log_alpha(0.01, 0.5)
        );
        assert!(
            rel(
                reynolds_log_alpha_pair(0.01, 0.5, 0.7),
                reynolds_log_alpha_pair(0.01, 0.7, 0.5)
            ) < 1e-14
        );
    }
}
