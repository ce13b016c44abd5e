//! Coat spring laws F(h) (docs/model.md §3.2) and the hard-sphere short spring (§2.5), one
//! type each, behind the [`SpringLaw`] trait. Forces in kT/d, stiffnesses in kT/d².

use super::RSTAR_EQUAL;
use std::f64::consts::PI;

/// Spring force F(h) (≥ 0, pushes apart) and stiffness k(h) = −dF/dh of a compressed coat.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringTerms {
    pub force: f64,
    pub stiffness: f64,
}

impl SpringTerms {
    /// No spring: at and beyond the range.
    pub const ZERO: SpringTerms = SpringTerms {
        force: 0.0,
        stiffness: 0.0,
    };
}

/// A repulsive pair spring: force F(h) ≥ 0 and stiffness k(h) = −dF/dh, zero at and beyond
/// its range. The stiffness sets the coat relaxation time τ_c = α/k and the spring limit of
/// the time step (docs/model.md §3.3). The caller applies the inner guard h ≥ h_min.
pub trait SpringLaw {
    /// Range of the spring: 2δ for a coat, where the coats touch.
    fn range(&self) -> f64;

    /// F and k of two unit-diameter spheres (R* = 1/4) at gap h.
    fn terms(&self, h: f64) -> SpringTerms;

    /// F and k of a pair with reduced radius R*: the Derjaguin approximation scales a
    /// curved-surface force with R*, so the unit-sphere law is multiplied by R*/R*_equal = 4R*
    /// (1 for equal unit spheres). A law that carries R* itself overrides this.
    #[inline]
    fn terms_pair(&self, h: f64, rstar: f64) -> SpringTerms {
        let s = rstar / RSTAR_EQUAL;
        let t = self.terms(h);
        SpringTerms {
            force: s * t.force,
            stiffness: s * t.stiffness,
        }
    }
}

/// Power-law coat spring (docs/model.md §3.2), for 0 < h < 2δ:
///
///   F = k 2δ [(2δ/h)^p − 1]/p (p > 0),  F = k 2δ ln(2δ/h) (p = 0, the p → 0 limit);
///   k(h) = k (2δ)^(p+1)/h^(p+1).
///
/// ```
/// use pairdrag_core::laws::{PowerSpring, SpringLaw};
/// // 2δ = 0.02, k = 1e5, p = 1, h = δ = 0.01: F = 1e5·0.02·(2 − 1) = 2000, k(h) = 1e5·2² = 4e5.
/// let t = PowerSpring::new(0.02, 1e5, 1.0).terms(0.01);
/// assert!((t.force - 2000.0).abs() < 1e-12 * 2000.0);
/// assert!((t.stiffness - 4e5).abs() < 1e-12 * 4e5);
/// // p = 0: F = 1e5·0.02·ln 2 = 2000·0.6931471805599453 = 1386.2943611198906, k(h) = 1e5·2.
/// let t = PowerSpring::new(0.02, 1e5, 0.0).terms(0.01);
/// assert!((t.force - 1386.294_361_119_890_6).abs() < 1e-12 * 1386.3);
/// assert!((t.stiffness - 2e5).abs() < 1e-12 * 2e5);
/// // Derjaguin: a_i = 0.5, a_j = 0.7 has R* = 7/24, so p = 1 gives 2000·(7/24)/(1/4) = 7000/3.
/// let t = PowerSpring::new(0.02, 1e5, 1.0).terms_pair(0.01, 0.35 / 1.2);
/// assert!((t.force - 2333.333_333_333_333).abs() < 1e-12 * 2333.3);
/// // Nothing at and beyond 2δ.
/// assert_eq!(PowerSpring::new(0.02, 1e5, 1.0).terms(0.02).force, 0.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerSpring {
    /// Range 2δ.
    pub two_delta: f64,
    /// Spring constant k_c.
    pub k: f64,
    /// Exponent p ≥ 0.
    pub p: f64,
}

impl PowerSpring {
    pub fn new(two_delta: f64, k: f64, p: f64) -> Self {
        PowerSpring { two_delta, k, p }
    }
}

impl SpringLaw for PowerSpring {
    #[inline]
    fn range(&self) -> f64 {
        self.two_delta
    }

    #[inline]
    fn terms(&self, h: f64) -> SpringTerms {
        let (two_delta, k, p) = (self.two_delta, self.k, self.p);
        if h >= two_delta {
            return SpringTerms::ZERO;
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
}

/// Hookean spring F = k(range − h), stiffness k, for h < range: the coat law with a hard core
/// (range 2δ), and the hard-sphere law's short stiff spring (docs/model.md §2.5; range
/// `hs_spring_range`, k = `hs_spring_k`).
///
/// ```
/// use pairdrag_core::laws::{HookeanSpring, SpringLaw};
/// // Coat: range 2δ = 0.02, k = 1e5, h = 0.015: F = 1e5·0.005 = 500, stiffness 1e5.
/// let t = HookeanSpring::new(0.02, 1e5).terms(0.015);
/// assert!((t.force - 500.0).abs() < 1e-12 * 500.0);
/// assert_eq!(t.stiffness, 1e5);
/// // Hard-sphere defaults: range 0.01, k = 1e6, h = 0.005: F = 1e6·0.005 = 5000.
/// let hs = HookeanSpring::new(0.01, 1e6);
/// assert!((hs.terms(0.005).force - 5000.0).abs() < 1e-12 * 5000.0);
/// assert_eq!(hs.terms(0.011).force, 0.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HookeanSpring {
    /// Range (2δ for a coat, the short spring's range for the hard-sphere law).
    pub range: f64,
    /// Stiffness k.
    pub k: f64,
}

impl HookeanSpring {
    pub fn new(range: f64, k: f64) -> Self {
        HookeanSpring { range, k }
    }
}

impl SpringLaw for HookeanSpring {
    #[inline]
    fn range(&self) -> f64 {
        self.range
    }

    #[inline]
    fn terms(&self, h: f64) -> SpringTerms {
        if h >= self.range {
            SpringTerms::ZERO
        } else {
            SpringTerms {
                force: self.k * (self.range - h),
                stiffness: self.k,
            }
        }
    }
}

/// Winkler thin elastic layer, for h < 2δ:
///
///   F = πR*E(2δ − h)²/(2δ),  k(h) = 2πR*E(2δ − h)/(2δ),
///
/// with E the layer modulus (`spring_k`). It carries R* itself rather than the Derjaguin factor.
///
/// ```
/// use pairdrag_core::laws::{SpringLaw, WinklerSpring};
/// // 2δ = 0.02, E = 1e5, h = 0.01, equal unit spheres (R* = 1/4):
/// //   F = π·0.25·1e5·0.01²/0.02 = 125π = 392.69908169872415,
/// //   k = 2π·0.25·1e5·0.01/0.02 = 25000π = 78539.81633974483.
/// let w = WinklerSpring::new(0.02, 1e5);
/// let t = w.terms(0.01);
/// assert!((t.force - 392.699_081_698_724_15).abs() < 1e-12 * 392.7);
/// assert!((t.stiffness - 78_539.816_339_744_83).abs() < 1e-12 * 78_539.8);
/// // R* = 7/24 (a_i = 0.5, a_j = 0.7): F = π·(7/24)·500 = 3500π/24 = 458.1489286485115.
/// let t = w.terms_pair(0.01, 0.35 / 1.2);
/// assert!((t.force - 458.148_928_648_511_5).abs() < 1e-12 * 458.1);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WinklerSpring {
    /// Range 2δ.
    pub two_delta: f64,
    /// Layer modulus E.
    pub modulus: f64,
}

impl WinklerSpring {
    pub fn new(two_delta: f64, modulus: f64) -> Self {
        WinklerSpring { two_delta, modulus }
    }
}

impl SpringLaw for WinklerSpring {
    #[inline]
    fn range(&self) -> f64 {
        self.two_delta
    }

    #[inline]
    fn terms(&self, h: f64) -> SpringTerms {
        self.terms_pair(h, RSTAR_EQUAL)
    }

    #[inline]
    fn terms_pair(&self, h: f64, rstar: f64) -> SpringTerms {
        let (two_delta, modulus) = (self.two_delta, self.modulus);
        if h >= two_delta {
            return SpringTerms::ZERO;
        }
        let c = two_delta - h;
        SpringTerms {
            force: PI * rstar * modulus * c * c / two_delta,
            stiffness: 2.0 * PI * rstar * modulus * c / two_delta,
        }
    }
}

/// Alexander–de Gennes brush pair (Derjaguin form), x = h/2δ < 1:
///
///   F = (k 2δ/C)[7x^(−5/4) + 5x^(7/4) − 12],  k(h) = (35k/(4C))(x^(−9/4) − x^(3/4)),
///
/// with C = [`AlexanderDeGennesSpring::norm`] = 7·2^(5/4) + 5·2^(−7/4) − 12, so that
/// F(δ) = k·2δ as for the power law. F and k vanish at x = 1.
///
/// ```
/// use pairdrag_core::laws::{AlexanderDeGennesSpring, SpringLaw};
/// // C = 14·2^(1/4) + 1.25·2^(1/4) − 12 = 15.25·1.189207115002721 − 12 = 6.135408503791496.
/// assert!((AlexanderDeGennesSpring::norm() - 6.135_408_503_791_496).abs() < 1e-12 * 6.1);
/// // 2δ = 0.02, k = 1e5, h = δ (x = 1/2): the bracket is C, F = k·2δ = 2000;
/// // k(δ) = (35e5/(4C))(2^(9/4) − 2^(−3/4)) = (35e5/(4C))·3.5·2^(1/4) = 593594.8335706124.
/// let t = AlexanderDeGennesSpring::new(0.02, 1e5).terms(0.01);
/// assert!((t.force - 2000.0).abs() < 1e-12 * 2000.0);
/// assert!((t.stiffness - 593_594.833_570_612_4).abs() < 1e-12 * 593_594.8);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlexanderDeGennesSpring {
    /// Range 2δ (the brushes' contact).
    pub two_delta: f64,
    /// Spring constant k (F(δ) = k·2δ).
    pub k: f64,
}

impl AlexanderDeGennesSpring {
    pub fn new(two_delta: f64, k: f64) -> Self {
        AlexanderDeGennesSpring { two_delta, k }
    }

    /// Normalisation of the bracket so that F(δ) = k·2δ: 7·2^(5/4) + 5·2^(−7/4) − 12.
    pub fn norm() -> f64 {
        7.0 * 2f64.powf(1.25) + 5.0 * 2f64.powf(-1.75) - 12.0
    }
}

impl SpringLaw for AlexanderDeGennesSpring {
    #[inline]
    fn range(&self) -> f64 {
        self.two_delta
    }

    #[inline]
    fn terms(&self, h: f64) -> SpringTerms {
        let (two_delta, k) = (self.two_delta, self.k);
        if h >= two_delta {
            return SpringTerms::ZERO;
        }
        let c = Self::norm();
        let x = h / two_delta;
        SpringTerms {
            force: k * two_delta / c * (7.0 * x.powf(-1.25) + 5.0 * x.powf(1.75) - 12.0),
            stiffness: 35.0 * k / (4.0 * c) * (x.powf(-2.25) - x.powf(0.75)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn springs_stiffness_is_minus_the_derivative() {
        let td = 0.02;
        let laws: Vec<Box<dyn SpringLaw>> = vec![
            Box::new(PowerSpring::new(td, 1e5, 1.0)),
            Box::new(PowerSpring::new(td, 1e5, 2.5)),
            Box::new(PowerSpring::new(td, 1e5, 0.0)),
            Box::new(HookeanSpring::new(td, 1e5)),
            Box::new(WinklerSpring::new(td, 1e5)),
            Box::new(AlexanderDeGennesSpring::new(td, 1e5)),
        ];
        for law in &laws {
            let f = |h| law.terms(h);
            for h in [0.003, 0.01, 0.017] {
                let e = 1e-7;
                let num = -(f(h + e).force - f(h - e).force) / (2.0 * e);
                assert!(rel(f(h).stiffness, num) < 1e-5, "h = {h}");
            }
        }
        // p → 0 limit and the hookean value near contact
        assert!(
            rel(
                PowerSpring::new(td, 1e5, 0.0).terms(0.01).force,
                1e5 * td * 2f64.ln()
            ) < 1e-14
        );
        assert!(rel(HookeanSpring::new(td, 1e5).terms(0.015).force, 500.0) < 1e-12);
        // Winkler: π·0.25·1e5·(0.01)²/0.02 = 392.699…
        assert!(
            rel(
                WinklerSpring::new(td, 1e5).terms_pair(0.01, 0.25).force,
                PI * 0.25 * 1e5 * 1e-4 / 0.02
            ) < 1e-14
        );
        // Alexander–de Gennes: F(δ) = k·2δ by construction, F(2δ) = 0
        let adg = AlexanderDeGennesSpring::new(td, 1e5);
        assert!(rel(adg.terms(0.01).force, 2000.0) < 1e-12);
        assert!(adg.terms(td * (1.0 - 1e-9)).force.abs() < 1e-6);
    }

    /// Every spring is zero at and beyond its range, which is the range it reports.
    #[test]
    fn springs_vanish_at_their_range() {
        let laws: Vec<Box<dyn SpringLaw>> = vec![
            Box::new(PowerSpring::new(0.02, 1e5, 1.0)),
            Box::new(PowerSpring::new(0.02, 1e5, 0.0)),
            Box::new(HookeanSpring::new(0.01, 1e6)),
            Box::new(WinklerSpring::new(0.02, 1e5)),
            Box::new(AlexanderDeGennesSpring::new(0.02, 1e5)),
        ];
        for law in &laws {
            let r = law.range();
            assert_eq!(law.terms(r), SpringTerms::ZERO);
            assert_eq!(law.terms_pair(1.5 * r, 0.3), SpringTerms::ZERO);
            assert!(law.terms(0.5 * r).force > 0.0);
        }
    }
}
