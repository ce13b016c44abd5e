//! Squeeze (normal) drag laws α(h) of a pair (docs/model.md §2.1–2.2, §2.5), one type each,
//! behind the [`DragLaw`] trait. Reduced units: d = 1, kT = 1, τ_a = 1, so η = 4/(3π) and
//! 6πη = 8; for equal unit spheres R* = 1/4 and α_R = 1/(2h).

use super::reduced_radius;
use crate::units::ETA;
use std::f64::consts::PI;

/// A squeeze (normal) drag law: the unshifted resistance coefficient α(h) of a pair of spheres
/// of radii a_i, a_j at surface gap h, in kT τ_a/d². The caller applies the inner guard
/// h ≥ h_min (docs/model.md §2.5) and the cutoff shift (§2.4); a law is symmetric in i ↔ j.
pub trait DragLaw {
    /// α(h) of spheres a_i, a_j (h ≥ h_min > 0).
    fn alpha(&self, h: f64, ai: f64, aj: f64) -> f64;

    /// The value α(h_c) subtracted below the cutoff h_c (docs/model.md §2.4). Every law here
    /// uses its own α at h_c.
    #[inline]
    fn at_cutoff(&self, cutoff: f64, ai: f64, aj: f64) -> f64 {
        self.alpha(cutoff, ai, aj)
    }
}

/// Reynolds squeeze coefficient α_R(h) = 6πη R*²/h (docs/model.md §2.1; Jeffrey–Onishi X^A
/// leading term). For equal unit spheres α̃_R = 1/(2h).
#[inline]
pub fn reynolds_alpha(h: f64, rstar: f64) -> f64 {
    6.0 * PI * ETA * rstar * rstar / h
}

/// Reynolds squeeze law with the hard-sphere regularisation ε (docs/model.md §2.1, §2.5):
///
///   α(h) = 6πη R*²/(h + ε),  R* = a_i a_j/(a_i + a_j),
///
/// the drag of the hard-sphere control law (ε = `regularisation`). The next-order log term is
/// [`ReynoldsLog`], added on top of whichever drag law is chosen.
///
/// ```
/// use pairdrag_core::laws::{DragLaw, Reynolds};
/// // Equal unit spheres: 6πη = 8, R*² = 1/16, so α = 1/(2(h + ε)).
/// // ε = 5e-4, h = 0.0095: α = 1/(2·0.01) = 50.
/// let hs = Reynolds::new(5e-4);
/// let a = hs.alpha(0.0095, 0.5, 0.5);
/// assert!((a - 50.0).abs() < 1e-12 * 50.0);
/// // ε = 0, a_i = 0.5, a_j = 0.7: R* = 0.35/1.2 = 7/24, α = 8·(49/576)/h = 49/(72h);
/// // h = 0.01: 4900/72 = 68.0555…
/// let a = Reynolds::new(0.0).alpha(0.01, 0.5, 0.7);
/// assert!((a - 68.055_555_555_555_56).abs() < 1e-12 * 68.06);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reynolds {
    /// Regularisation ε (d); 0 gives the plain Reynolds law.
    pub eps: f64,
}

impl Reynolds {
    pub fn new(eps: f64) -> Self {
        Reynolds { eps }
    }
}

impl DragLaw for Reynolds {
    #[inline]
    fn alpha(&self, h: f64, ai: f64, aj: f64) -> f64 {
        reynolds_alpha(h + self.eps, reduced_radius(ai, aj))
    }
}

/// Next-order squeeze term of Reynolds (Jeffrey–Onishi X^A log coefficient; LAMMPS
/// `pair lubricate`), clipped at zero:
///
///   α_log(h) = 6πη a_i·λ(1 + 7λ + λ²)/(5(1 + λ)³)·ln(ā/h),  λ = a_j/a_i,  ā = (a_i + a_j)/2,
///
/// symmetric in i ↔ j; at λ = 1 the coefficient is 9/40, α_log = 6πηa·(9/40)·ln(a/h) =
/// 0.9 ln(0.5/h) for equal unit spheres. Switched on by `reynolds_log_term` for every drag law,
/// evaluated at the guarded gap (not at h + ε).
///
/// ```
/// use pairdrag_core::laws::{DragLaw, ReynoldsLog};
/// // Equal unit spheres, h = 0.005: 0.9 ln(0.5/0.005) = 0.9 ln 100 = 0.9·4.605170185988091.
/// let a = ReynoldsLog.alpha(0.005, 0.5, 0.5);
/// assert!((a - 4.144_653_167_389_282).abs() < 1e-12 * 4.14);
/// // Clipped where ā/h < 1.
/// assert_eq!(ReynoldsLog.alpha(0.6, 0.5, 0.5), 0.0);
/// // a_i = 0.5, a_j = 0.7: λ = 1.4, coefficient 1.4·12.76/(5·2.4³) = 17.864/69.12; ā = 0.6;
/// // h = 0.006: 8·0.5·(17.864/69.12)·ln 100 = 1.033796296…·4.605170186 = 4.760807882088615.
/// let a = ReynoldsLog.alpha(0.006, 0.5, 0.7);
/// assert!((a - 4.760_807_882_088_615).abs() < 1e-12 * 4.76);
/// assert!((ReynoldsLog.alpha(0.006, 0.7, 0.5) - a).abs() < 1e-14 * a);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReynoldsLog;

impl ReynoldsLog {
    /// The equal-sphere form 6πηa·(9/40)·ln(a/h), clipped at zero.
    #[inline]
    fn equal(h: f64, a: f64) -> f64 {
        (6.0 * PI * ETA * a * 0.225 * (a / h).ln()).max(0.0)
    }
}

impl DragLaw for ReynoldsLog {
    #[inline]
    fn alpha(&self, h: f64, ai: f64, aj: f64) -> f64 {
        if ai == aj {
            return Self::equal(h, ai);
        }
        let l = aj / ai;
        let abar = 0.5 * (ai + aj);
        let g = l * (1.0 + 7.0 * l + l * l) / (5.0 * (1.0 + l).powi(3));
        (6.0 * PI * ETA * ai * g * (abar / h).ln()).max(0.0)
    }
}

/// Coat-modified squeeze lubrication (docs/model.md §2.2): Reynolds–Darcy (Brinkman) thin-gap
/// integral
///
///   α_c(h) = π R*² { 12η [1/(2δ) − h/(2(2δ)²)] + (η/d_p²) ∫_h^{2δ} (1 − h/H)/[(H/2δ)^m + κ₀] dH }
///
/// for h < 2δ, and α_R(h) = 6πηR*²/h for h ≥ 2δ. It is C¹ at 2δ. The bracket g(h) = α_c/(πηR*²)
/// is tabulated once on log-spaced gaps in [h_min, 2δ] with its exact slope
/// dg/dh = −6/(2δ)² − (1/d_p²)∫_h^{2δ} dH/(H[(H/2δ)^m + κ₀]), and interpolated by cubic
/// Hermite polynomials in (ln h, ln g).
///
/// ```
/// use pairdrag_core::laws::{CoatLubricationTable, DragLaw};
/// // m = 0, κ₀ = 0 has a closed form: the integral is 2δ − h − h ln(2δ/h), so
/// //   g = 12[1/(2δ) − h/(2(2δ)²)] + (2δ − h − h ln(2δ/h))/d_p².
/// // 2δ = 0.02, d_p = 5e-4, h = 0.01 (a node of this two-point table):
/// //   12(50 − 12.5) = 450,  0.01(1 − ln 2)/2.5e-7 = 40000(1 − ln 2) = 12274.11277760219,
/// //   g = 12724.11277760219; equal spheres πηR*² = (4/3)/16 = 1/12: α = g/12.
/// let t = CoatLubricationTable::new(0.02, 5e-4, 0.0, 0.0, 0.01, 2);
/// let a = t.alpha(0.01, 0.5, 0.5);
/// assert!((a - 1060.342_731_466_849).abs() < 1e-12 * 1060.3);
/// // At and above 2δ the law is Reynolds: 1/(2·0.02) = 25.
/// assert!((t.alpha(0.02, 0.5, 0.5) - 25.0).abs() < 1e-12 * 25.0);
/// ```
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
    /// Default table size (docs/model.md §2.2: about 2000 points).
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
    pub fn alpha_reduced(&self, h: f64, rstar: f64) -> f64 {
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

impl DragLaw for CoatLubricationTable {
    #[inline]
    fn alpha(&self, h: f64, ai: f64, aj: f64) -> f64 {
        self.alpha_reduced(h, reduced_radius(ai, aj))
    }
}

/// Multiplicative coat form (docs/model.md §2.2, the selectable alternative):
///
///   α(h) = α_R(h)[1 + A((2δ − h)/h)^q] for h < 2δ,  α_R(h) for h ≥ 2δ,  A = c(δ/d_p)²,
///
/// with α_R = 6πηR*²/h.
///
/// ```
/// use pairdrag_core::laws::{DragLaw, MultiplicativeCoat};
/// // δ = 0.01, d_p = 5e-4, c = 0.01, q = 2: A = 0.01·20² = 4. At h = δ, (2δ − h)/h = 1, so
/// // for equal unit spheres α = α_R(0.01)(1 + 4) = 50·5 = 250.
/// let law = MultiplicativeCoat::new(0.01, 5e-4, 0.01, 2.0);
/// assert!((law.alpha(0.01, 0.5, 0.5) - 250.0).abs() < 1e-12 * 250.0);
/// // Outside the coats it is Reynolds: 1/(2·0.03) = 16.666…
/// assert!((law.alpha(0.03, 0.5, 0.5) - 16.666_666_666_666_668).abs() < 1e-12 * 16.7);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultiplicativeCoat {
    /// Coat contact gap 2δ.
    pub two_delta: f64,
    /// A = c(δ/d_p)².
    pub big_a: f64,
    /// Exponent q.
    pub q: f64,
}

impl MultiplicativeCoat {
    /// From the coat thickness δ, the pore size d_p, the prefactor c and the exponent q.
    pub fn new(coat_thickness: f64, pore: f64, c: f64, q: f64) -> Self {
        MultiplicativeCoat {
            two_delta: 2.0 * coat_thickness,
            big_a: c * (coat_thickness / pore).powi(2),
            q,
        }
    }
}

impl DragLaw for MultiplicativeCoat {
    #[inline]
    fn alpha(&self, h: f64, ai: f64, aj: f64) -> f64 {
        let base = reynolds_alpha(h, reduced_radius(ai, aj));
        if h >= self.two_delta {
            base
        } else {
            base * (1.0 + self.big_a * ((self.two_delta - h) / h).powf(self.q))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{RADIUS, RSTAR_EQUAL};

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn reynolds_reduced_form_is_one_over_2h() {
        for h in [1e-4, 0.003, 0.02, 0.25] {
            assert!(rel(reynolds_alpha(h, RSTAR_EQUAL), 1.0 / (2.0 * h)) < 1e-14);
            assert!(rel(Reynolds::new(0.0).alpha(h, RADIUS, RADIUS), 1.0 / (2.0 * h)) < 1e-14);
        }
        // log term: 0.9 ln(0.5/h); clipped beyond h = a
        assert!(rel(ReynoldsLog.alpha(0.005, RADIUS, RADIUS), 0.9 * 100f64.ln()) < 1e-13);
        assert_eq!(ReynoldsLog.alpha(0.6, RADIUS, RADIUS), 0.0);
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
            assert!(
                rel(t.alpha_reduced(h, RSTAR_EQUAL), exact) < 1e-6,
                "h = {h}"
            );
            assert_eq!(t.alpha(h, RADIUS, RADIUS), t.alpha_reduced(h, RSTAR_EQUAL));
        }
    }

    /// Next-order log term: λ = 1 gives 9/40; symmetric in i ↔ j.
    #[test]
    fn reynolds_log_term_for_unequal_radii() {
        assert_eq!(
            ReynoldsLog.alpha(0.01, 0.5, 0.5),
            ReynoldsLog::equal(0.01, 0.5)
        );
        assert!(
            rel(
                ReynoldsLog.alpha(0.01, 0.5, 0.7),
                ReynoldsLog.alpha(0.01, 0.7, 0.5)
            ) < 1e-14
        );
    }
}
