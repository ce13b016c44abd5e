//! Pair laws as pure functions of the surface gap h (docs/model.md §2–3). Reduced units:
//! d = 1, kT = 1, τ_a = 1, so η = 4/(3π) and, for equal spheres (a = 1/2, reduced radius
//! R* = a/2 = 1/4), the Reynolds squeeze coefficient is α̃_R = 6πηR*²/h = 1/(2h).
//!
//! Each squeeze drag law is a type of [`drag`] implementing [`DragLaw`], each spring law a
//! type of [`spring`] implementing [`SpringLaw`]. [`PairLaw`] bundles the chosen drag and
//! spring laws with the cutoff shift (§2.4), the inner guard (§2.5) and the shear modes
//! (§2.3); [`PairLaw::eval`] gives everything the resistance, the forcing, the time-step
//! control and the stress need for one pair.

pub mod drag;
pub mod spring;

pub use drag::{
    reynolds_alpha, CoatLubricationTable, DragLaw, MultiplicativeCoat, Reynolds, ReynoldsLog,
};
pub use spring::{
    AlexanderDeGennesSpring, HookeanSpring, PowerSpring, SpringLaw, SpringTerms, WinklerSpring,
};

use crate::config::{CoatLubricationKind, LawConfig, ModelConfig, SpringKind};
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

/// Sliding (tangential) coefficient, docs/model.md §2.3, leading logarithm:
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
/// spheres (docs/model.md §2.3's r/2). Any split with l_i + l_j = r keeps the pair frame invariant.
#[inline]
pub fn lever_fraction(ai: f64, aj: f64) -> f64 {
    ai * (4.0 * ai + aj) / (2.0 * (2.0 * (ai * ai + aj * aj) + ai * aj))
}

/// Pumping (relative rolling) coefficient, docs/model.md §2.3:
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

/// The chosen drag law (static dispatch over the types of [`drag`]).
#[derive(Clone, Debug)]
enum Drag {
    Darcy(CoatLubricationTable),
    Multiplicative(MultiplicativeCoat),
    RegularisedReynolds(Reynolds),
}

impl DragLaw for Drag {
    #[inline]
    fn alpha(&self, h: f64, ai: f64, aj: f64) -> f64 {
        match self {
            Drag::Darcy(law) => law.alpha(h, ai, aj),
            Drag::Multiplicative(law) => law.alpha(h, ai, aj),
            Drag::RegularisedReynolds(law) => law.alpha(h, ai, aj),
        }
    }

    #[inline]
    fn at_cutoff(&self, cutoff: f64, ai: f64, aj: f64) -> f64 {
        match self {
            Drag::Darcy(law) => law.at_cutoff(cutoff, ai, aj),
            Drag::Multiplicative(law) => law.at_cutoff(cutoff, ai, aj),
            Drag::RegularisedReynolds(law) => law.at_cutoff(cutoff, ai, aj),
        }
    }
}

/// The chosen spring law (static dispatch over the types of [`spring`]).
#[derive(Clone, Copy, Debug)]
enum Spring {
    Power(PowerSpring),
    Hookean(HookeanSpring),
    Winkler(WinklerSpring),
    AlexanderDeGennes(AlexanderDeGennesSpring),
}

impl SpringLaw for Spring {
    #[inline]
    fn range(&self) -> f64 {
        match self {
            Spring::Power(law) => law.range(),
            Spring::Hookean(law) => law.range(),
            Spring::Winkler(law) => law.range(),
            Spring::AlexanderDeGennes(law) => law.range(),
        }
    }

    #[inline]
    fn terms(&self, h: f64) -> SpringTerms {
        match self {
            Spring::Power(law) => law.terms(h),
            Spring::Hookean(law) => law.terms(h),
            Spring::Winkler(law) => law.terms(h),
            Spring::AlexanderDeGennes(law) => law.terms(h),
        }
    }

    #[inline]
    fn terms_pair(&self, h: f64, rstar: f64) -> SpringTerms {
        match self {
            Spring::Power(law) => law.terms_pair(h, rstar),
            Spring::Hookean(law) => law.terms_pair(h, rstar),
            Spring::Winkler(law) => law.terms_pair(h, rstar),
            Spring::AlexanderDeGennes(law) => law.terms_pair(h, rstar),
        }
    }
}

/// The resolved pair law of a run: drag law, spring law, cutoff shift and inner guard.
#[derive(Clone, Debug)]
pub struct PairLaw {
    drag: Drag,
    spring: Spring,
    /// The next-order Reynolds term, added to the drag law when `reynolds_log_term` is on.
    log_term: Option<ReynoldsLog>,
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
        let min_gap = m.min_gap.get();
        let (drag, spring, shear_log_floor) = match &m.law {
            LawConfig::Coated(c) => {
                let (delta, pore) = (c.coat_thickness.get(), c.pore_size.get());
                let two_delta = 2.0 * delta;
                let drag = match c.coat_lubrication {
                    CoatLubricationKind::Darcy => Drag::Darcy(CoatLubricationTable::new(
                        two_delta,
                        pore,
                        c.permeability_m.get(),
                        c.permeability_floor.get(),
                        min_gap,
                        CoatLubricationTable::POINTS,
                    )),
                    CoatLubricationKind::Multiplicative => {
                        Drag::Multiplicative(MultiplicativeCoat::new(
                            delta,
                            pore,
                            c.multiplicative_a.get(),
                            c.multiplicative_q.get(),
                        ))
                    }
                };
                let k = c.spring_k.get();
                let spring = match c.spring_law {
                    SpringKind::Power => {
                        Spring::Power(PowerSpring::new(two_delta, k, c.spring_p.get()))
                    }
                    SpringKind::Hookean => Spring::Hookean(HookeanSpring::new(two_delta, k)),
                    SpringKind::Winkler => Spring::Winkler(WinklerSpring::new(two_delta, k)),
                    SpringKind::AlexanderDeGennes => {
                        Spring::AlexanderDeGennes(AlexanderDeGennesSpring::new(two_delta, k))
                    }
                };
                (drag, spring, pore)
            }
            LawConfig::HardSphere(h) => {
                let eps = h.regularisation.get();
                (
                    Drag::RegularisedReynolds(Reynolds::new(eps)),
                    Spring::Hookean(HookeanSpring::new(h.spring_range.get(), h.spring_k.get())),
                    eps,
                )
            }
        };
        let contact_range = spring.range();
        let mut law = PairLaw {
            drag,
            spring,
            log_term: m.reynolds_log_term.then_some(ReynoldsLog),
            contact_range,
            cutoff: m.cutoff.get(),
            shift: 0.0,
            min_gap,
            shear_modes: m.shear_modes,
            pumping: m.shear_modes && m.pumping_mode,
            shear_log_floor,
            cutoff_shift: m.cutoff_shift,
        };
        if m.cutoff_shift {
            law.shift = law.squeeze_at_cutoff(RADIUS, RADIUS);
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
        let main = self.drag.alpha(h, ai, aj);
        match &self.log_term {
            Some(log) => main + log.alpha(h, ai, aj),
            None => main,
        }
    }

    /// The unshifted squeeze coefficient at the cutoff, α(h_c), that the shift subtracts
    /// (§2.4): [`DragLaw::at_cutoff`] of the drag law (and of the log term), at the guarded
    /// cutoff.
    fn squeeze_at_cutoff(&self, ai: f64, aj: f64) -> f64 {
        let hc = self.cutoff.max(self.min_gap);
        let main = self.drag.at_cutoff(hc, ai, aj);
        match &self.log_term {
            Some(log) => main + log.at_cutoff(hc, ai, aj),
            None => main,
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
        self.spring.terms_pair(h.max(self.min_gap), rstar)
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
                spring: SpringTerms::ZERO,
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
            self.squeeze_at_cutoff(ai, aj)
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

    /// Coat relaxation time τ_c(h) = α_c(h)/k(h) (docs/model.md §3.3, unshifted α), ∞ without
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
    use crate::config::{PermeabilityExponent, PermeabilityFloor, SpringExponent, Stiffness};

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    /// The coated law with docs/model.md's reference parameters (m = 2, κ₀ = 1e-3, p = 1,
    /// k_c = 1e5: the values its §2.2 and §3.3 tables are computed for), pinned so that the
    /// tables are checked whatever the calibrated defaults are.
    fn coated() -> PairLaw {
        let mut m = ModelConfig::default();
        let c = m.law.coated_mut().unwrap();
        c.permeability_m = PermeabilityExponent::new(2.0).unwrap();
        c.permeability_floor = PermeabilityFloor::new(1e-3).unwrap();
        c.spring_p = SpringExponent::new(1.0).unwrap();
        c.spring_k = Stiffness::new(1e5).unwrap();
        PairLaw::from_model(&m)
    }

    /// docs/model.md §2.2 table (m = 2, κ₀ = 1e-3, unshifted), quoted to three figures there.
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

    /// docs/model.md §3.3 table (p = 1, k_c = 1e5).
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
        let s = PowerSpring::new(0.02, 1e5, 1.0).terms(0.01);
        assert!(rel(s.force, 2000.0) < 1e-14 && rel(s.stiffness, 4e5) < 1e-14);
        assert_eq!(law.spring(0.02).force, 0.0);
        // τ_c(0.01) = 4.3e-3, τ_c(0.008) = 4.9e-3 (the table's maximum)
        assert!(rel(law.relaxation_time(0.010), 4.3e-3) < 0.02);
        assert!(rel(law.relaxation_time(0.008), 4.9e-3) < 0.02);
    }

    #[test]
    fn hard_sphere_law_is_regularised_reynolds_plus_short_spring() {
        let law = PairLaw::from_model(&ModelConfig::hard_sphere());
        let eps = 5e-4;
        let shift = 1.0 / (2.0 * (0.25 + eps));
        for h in [1e-6, 1e-3, 0.05] {
            assert!(rel(law.eval(h).alpha, 1.0 / (2.0 * (h + eps)) - shift) < 1e-12);
        }
        assert_eq!(law.eval(0.005).spring.force, 1e6 * 0.005);
        assert_eq!(law.eval(0.011).spring.force, 0.0);
        assert!(law.eval(0.005).contact && !law.eval(0.011).contact);
    }

    /// The next-order log term is added to the chosen drag law at the guarded gap, and the
    /// shift includes it.
    #[test]
    fn reynolds_log_term_adds_to_the_drag_law() {
        let law = PairLaw::from_model(&ModelConfig {
            reynolds_log_term: true,
            ..ModelConfig::hard_sphere()
        });
        let eps = 5e-4;
        // 1/(2(h + ε)) + 0.9 ln(0.5/h) at h = 0.005
        let want = 1.0 / (2.0 * (0.005 + eps)) + 0.9 * 100f64.ln();
        assert!(rel(law.alpha_unshifted(0.005), want) < 1e-13);
        let hc = 0.25;
        assert!(rel(law.shift, 1.0 / (2.0 * (hc + eps)) + 0.9 * 2f64.ln()) < 1e-13);
        assert_eq!(law.shift, law.alpha_unshifted(hc));
    }

    #[test]
    fn multiplicative_form() {
        // A = 0.01·(0.01/0.0005)² = 4, q = 2: at h = δ, α = α_R(δ)(1 + 4) = 50·5
        let mut m = ModelConfig::default();
        m.law.coated_mut().unwrap().coat_lubrication = CoatLubricationKind::Multiplicative;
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
    }
}
