//! Force distributions and their maximum-likelihood exponential fits (docs/model.md §8.2).
//!
//! Bond-force files are large, so forces are streamed into fixed-width [`Histogram`]s and the
//! histograms are fitted by **binned** maximum likelihood: a multinomial likelihood with the exact
//! bin probabilities of the continuous model. With bin widths much smaller than the decay lengths
//! this is as efficient as the unbinned MLE, and memory stays bounded.
//!
//! Binned exponentials are geometric distributions. With bin width h, fit origin f_min (a bin
//! edge) and bin index j = 0, 1, … counted from f_min, an exponential of scale s puts probability
//! P_j(λ) = (1 − e^(−λ)) e^(−jλ), λ = h/s, into bin j. So the single-exponential MLE has a closed
//! form, and the two-exponential mixture is a mixture of two geometric distributions, for which EM
//! steps are closed form too.
//!
//! Log-likelihoods are reported as ℓ = Σ_j n_j ln(P_j / h), which tends to the unbinned
//! Σ_i ln p(f_i) as h → 0 (the multinomial coefficient, the same for every model, is dropped).
//! AIC = 2k − 2ℓ with k = 1 (single) or 3 (mixture).

use nalgebra::{Matrix3, Vector3};

/// Bad input or data a fit cannot use.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("histogram bin width must be finite and > 0, got {0}")]
    InvalidWidth(f64),
    #[error("histograms have different bin widths ({0} and {1})")]
    WidthMismatch(f64, f64),
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    #[error("no counts in the fitted range")]
    Empty,
    #[error("degenerate data: {0}")]
    Degenerate(String),
}

/// Largest number of bins a histogram grows to (2²⁴ bins = 128 MiB of counts); larger values
/// are counted in `rejected`.
pub const MAX_BINS: usize = 1 << 24;

/// Fixed-width histogram of non-negative values: bin k holds [k w, (k+1) w) and the bins grow on
/// demand. NaN, ±∞, negative values and values beyond [`MAX_BINS`] bins are not binned; they are
/// counted in `rejected` so that a caller can report them (|f| is never negative, so any such
/// value is a bug upstream, not data).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Histogram {
    pub width: f64,
    pub counts: Vec<u64>,
    pub rejected: u64,
}

impl Histogram {
    pub fn new(width: f64) -> Result<Self, FitError> {
        if !(width.is_finite() && width > 0.0) {
            return Err(FitError::InvalidWidth(width));
        }
        Ok(Histogram {
            width,
            counts: Vec::new(),
            rejected: 0,
        })
    }

    /// Adds x to bin ⌊x / w⌋ (the division rounded as f64), or to `rejected` (see the type).
    pub fn add(&mut self, x: f64) {
        let k = x / self.width;
        if !(k >= 0.0 && k < MAX_BINS as f64) {
            self.rejected += 1;
            return;
        }
        let k = k as usize; // truncation = floor for k ≥ 0
        if k >= self.counts.len() {
            self.counts.resize(k + 1, 0);
        }
        self.counts[k] += 1;
    }

    /// Number of binned values (`rejected` excluded).
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Adds the counts of `o`, which must have the same bin width.
    pub fn merge(&mut self, o: &Histogram) -> Result<(), FitError> {
        if o.width != self.width {
            return Err(FitError::WidthMismatch(self.width, o.width));
        }
        if o.counts.len() > self.counts.len() {
            self.counts.resize(o.counts.len(), 0);
        }
        for (a, b) in self.counts.iter_mut().zip(&o.counts) {
            *a += b;
        }
        self.rejected += o.rejected;
        Ok(())
    }

    /// The q-quantile with values spread uniformly inside each bin: with target t = qN and
    /// C_k the count below bin k, the first non-empty bin k with C_k + n_k ≥ t gives
    /// x = k w + w (t − C_k)/n_k. So q = 0 is the left edge of the first non-empty bin and q = 1
    /// the right edge of the last one.
    pub fn quantile(&self, q: f64) -> Result<f64, FitError> {
        if !(0.0..=1.0).contains(&q) {
            return Err(FitError::InvalidArgument(format!(
                "quantile {q} outside [0, 1]"
            )));
        }
        let total = self.total();
        if total == 0 {
            return Err(FitError::Empty);
        }
        let t = q * total as f64;
        let mut below = 0u64;
        for (k, &n) in self.counts.iter().enumerate() {
            if n > 0 && (below + n) as f64 >= t {
                let frac = ((t - below as f64) / n as f64).max(0.0);
                return Ok(self.width * (k as f64 + frac));
            }
            below += n;
        }
        // not reached (t ≤ N is met at the last non-empty bin); keep a defined value anyway
        Ok(self.width * self.counts.len() as f64)
    }

    /// Binned mean Σ_k n_k (k + ½) w / N (each value at its bin centre).
    pub fn mean(&self) -> Result<f64, FitError> {
        let total = self.total();
        if total == 0 {
            return Err(FitError::Empty);
        }
        let s: f64 = self
            .counts
            .iter()
            .enumerate()
            .map(|(k, &n)| n as f64 * (k as f64 + 0.5))
            .sum();
        Ok(self.width * s / total as f64)
    }

    /// Probability density estimate (bin centre, n_k / (N w)) for the non-empty bins; it
    /// integrates to 1 over the binned values.
    pub fn density(&self) -> Vec<(f64, f64)> {
        let norm = self.total() as f64 * self.width;
        self.counts
            .iter()
            .enumerate()
            .filter(|(_, &n)| n > 0)
            .map(|(k, &n)| ((k as f64 + 0.5) * self.width, n as f64 / norm))
            .collect()
    }
}

/// Single-exponential fit p(f) = e^(−(f − f_cut)/s)/s on f ≥ f_cut.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ExpFit {
    /// The requested cut rounded to the nearest bin edge (the fit uses whole bins).
    pub f_cut: f64,
    pub scale: f64,
    pub scale_err: f64,
    /// Number of values at or above `f_cut`.
    pub n: u64,
    /// ℓ = Σ_j n_j ln(P_j/h) (see the module doc).
    pub log_likelihood: f64,
    /// 2·1 − 2ℓ.
    pub aic: f64,
}

/// Two-exponential fit of the force density on [f_min, ∞) (docs/model.md §8.2):
/// p(f) = w/f₁ e^(−(f−f_min)/f₁) + (1−w)/f₂ e^(−(f−f_min)/f₂), f₂ ≥ f₁,
/// equivalently P(f) = A₁ e^(−f/f₁) + A₂ e^(−f/f₂) with A₁ = (w/f₁) e^(f_min/f₁) and
/// A₂ = ((1−w)/f₂) e^(f_min/f₂) (these overflow to ∞ for f_min/f₁ ≳ 700; the w, f form is
/// the primary result). The density is normalised on [f_min, ∞): multiply by the fraction of
/// bonds above f_min for the density over all bonds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TwoExpFit {
    /// The requested f_min rounded to the nearest bin edge.
    pub f_min: f64,
    pub bin_width: f64,
    /// w, the weight of the low-force (f₁) component.
    pub weight1: f64,
    pub weight1_err: f64,
    pub f1: f64,
    pub f1_err: f64,
    pub f2: f64,
    pub f2_err: f64,
    pub amplitude1: f64,
    pub amplitude2: f64,
    pub n: u64,
    pub log_likelihood: f64,
    /// 2·3 − 2ℓ.
    pub aic: f64,
    /// The single exponential on the same range.
    pub single: ExpFit,
    /// aic_single − aic_two: > 0 favours two exponentials (≳ 10 decisively).
    pub delta_aic: f64,
    /// The Newton polish reached a stationary point (see [`fit_two_exponentials`]).
    pub converged: bool,
}

/// Non-empty bins at or above the fit origin, with bin index j counted from it.
struct Binned {
    j: Vec<f64>,
    n: Vec<f64>,
    total: u64,
    f_min: f64,
    h: f64,
}

fn binned(h: &Histogram, f_min: f64) -> Result<Binned, FitError> {
    if !(f_min.is_finite() && f_min >= 0.0) {
        return Err(FitError::InvalidArgument(format!(
            "fit origin {f_min} must be finite and ≥ 0"
        )));
    }
    let k0 = (f_min / h.width).round();
    let mut b = Binned {
        j: Vec::new(),
        n: Vec::new(),
        total: 0,
        f_min: k0 * h.width,
        h: h.width,
    };
    if k0 < h.counts.len() as f64 {
        for (k, &n) in h.counts.iter().enumerate().skip(k0 as usize) {
            if n > 0 {
                b.j.push(k as f64 - k0);
                b.n.push(n as f64);
                b.total += n;
            }
        }
    }
    if b.total == 0 {
        return Err(FitError::Empty);
    }
    Ok(b)
}

/// ln(1 − e^(−λ)), the log of the first-bin probability of a geometric with rate λ.
fn ln_first_bin(lambda: f64) -> f64 {
    (-(-lambda).exp_m1()).ln()
}

/// Single exponential on f ≥ f_cut (the tail fit of docs/model.md §8.2), by binned MLE.
///
/// f_cut is rounded to the nearest bin edge. With mean bin index m̄ = Σ n_j j / N above the cut,
/// the geometric MLE is e^(−λ) = m̄/(1 + m̄), so λ = ln(1 + 1/m̄) and s = h/λ. The Fisher
/// information of ρ = e^(−λ) is N/(ρ(1−ρ)²), so σ_λ = (1−ρ)/√(Nρ) and σ_s = s σ_λ/λ
/// (→ s/√N as h/s → 0).
/// Errors: `Empty` without counts at or above the cut, `Degenerate` when they all lie in one bin.
pub fn fit_exponential(h: &Histogram, f_cut: f64) -> Result<ExpFit, FitError> {
    let b = binned(h, f_cut)?;
    exp_fit(&b)
}

fn exp_fit(b: &Binned) -> Result<ExpFit, FitError> {
    let nf = b.total as f64;
    let sum_j: f64 = b.j.iter().zip(&b.n).map(|(j, n)| j * n).sum();
    let mbar = sum_j / nf;
    if mbar <= 0.0 {
        return Err(FitError::Degenerate(
            "all counts in one bin: the scale is below the bin width".into(),
        ));
    }
    let lambda = (1.0 / mbar).ln_1p();
    let scale = b.h / lambda;
    let rho = (-lambda).exp();
    let sigma_lambda = -(-lambda).exp_m1() / (nf * rho).sqrt();
    let log_likelihood = nf * ln_first_bin(lambda) - lambda * sum_j - nf * b.h.ln();
    Ok(ExpFit {
        f_cut: b.f_min,
        scale,
        scale_err: scale * sigma_lambda / lambda,
        n: b.total,
        log_likelihood,
        aic: 2.0 - 2.0 * log_likelihood,
    })
}

/// ln(1 + e^x) without overflow.
fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// Log-likelihood (without the −N ln h term), gradient and Hessian of the geometric mixture in
/// the unconstrained parameters θ = (u, a₁, a₂): w = 1/(1 + e^(−u)), λ_k = e^(a_k).
///
/// Per bin, ln π_j = logsumexp(x₁, x₂) with x₁ = ln w + ln(1−e^(−λ₁)) − jλ₁ and
/// x₂ = ln(1−w) + ln(1−e^(−λ₂)) − jλ₂; r_k = e^(x_k)/π_j are the responsibilities. With
/// D_k = ∂x_k/∂a_k = λ_k/(e^(λ_k) − 1) − jλ_k and
/// E_k = ∂²x_k/∂a_k² = D_k − λ_k²/((e^(λ_k) − 1)(1 − e^(−λ_k))):
/// ∇ ln π_j = (r₁ − w, r₁D₁, r₂D₂) and
/// ∇² ln π_j = diag(−w(1−w), r₁E₁, r₂E₂) + r₁r₂ v vᵀ, v = (1, D₁, −D₂)
/// (the Hessian of a logsumexp: mean Hessian plus the covariance of the ∇x_k under r).
fn mixture_eval(
    b: &Binned,
    theta: &Vector3<f64>,
    want_hessian: bool,
) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let (u, l1, l2) = (theta[0], theta[1].exp(), theta[2].exp());
    let ln_w = -softplus(-u);
    let ln_1mw = -softplus(u);
    let w = ln_w.exp();
    let c1 = ln_w + ln_first_bin(l1);
    let c2 = ln_1mw + ln_first_bin(l2);
    let (e1, e2) = (l1.exp_m1(), l2.exp_m1());
    let (g1, g2) = (l1 / e1, l2 / e2);
    let (k1, k2) = (
        l1 * l1 / (e1 * -(-l1).exp_m1()),
        l2 * l2 / (e2 * -(-l2).exp_m1()),
    );
    let mut ll = 0.0;
    let mut grad = Vector3::zeros();
    let mut hess = Matrix3::zeros();
    for (&j, &n) in b.j.iter().zip(&b.n) {
        let x1 = c1 - j * l1;
        let x2 = c2 - j * l2;
        let d = x2 - x1;
        ll += n * (x1.max(x2) + (-d.abs()).exp().ln_1p());
        let r1 = 1.0 / (1.0 + d.exp());
        let r2 = 1.0 / (1.0 + (-d).exp());
        let dd1 = g1 - j * l1;
        let dd2 = g2 - j * l2;
        grad += n * Vector3::new(r1 - w, r1 * dd1, r2 * dd2);
        if want_hessian {
            let v = Vector3::new(1.0, dd1, -dd2);
            hess += (n * r1 * r2) * v * v.transpose();
            hess[(1, 1)] += n * r1 * (dd1 - k1);
            hess[(2, 2)] += n * r2 * (dd2 - k2);
        }
    }
    if want_hessian {
        hess[(0, 0)] -= b.total as f64 * w * (1.0 - w);
    }
    (ll, grad, hess)
}

/// EM for the geometric mixture: responsibilities, then w = Σn r₁/N and, per component, the
/// closed-form geometric M-step λ_k = ln(1 + 1/m̄_k), m̄_k = Σ n r_k j / Σ n r_k.
fn em_steps(b: &Binned, mut w: f64, mut l: [f64; 2], iterations: usize) -> Vector3<f64> {
    const W_EDGE: f64 = 1e-10;
    const MBAR_MIN: f64 = 1e-9;
    for _ in 0..iterations {
        let c1 = w.ln() + ln_first_bin(l[0]);
        let c2 = (1.0 - w).ln() + ln_first_bin(l[1]);
        let (mut s1, mut s2, mut sj1, mut sj2) = (0.0, 0.0, 0.0, 0.0);
        for (&j, &n) in b.j.iter().zip(&b.n) {
            let d = (c2 - j * l[1]) - (c1 - j * l[0]);
            let r1 = 1.0 / (1.0 + d.exp());
            let r2 = 1.0 - r1;
            s1 += n * r1;
            s2 += n * r2;
            sj1 += n * r1 * j;
            sj2 += n * r2 * j;
        }
        w = (s1 / b.total as f64).clamp(W_EDGE, 1.0 - W_EDGE);
        l[0] = (1.0 / (sj1 / s1.max(f64::MIN_POSITIVE)).max(MBAR_MIN)).ln_1p();
        l[1] = (1.0 / (sj2 / s2.max(f64::MIN_POSITIVE)).max(MBAR_MIN)).ln_1p();
    }
    Vector3::new((w / (1.0 - w)).ln(), l[0].ln(), l[1].ln())
}

/// Levenberg–Marquardt-damped Newton ascent in θ. Returns (θ, ℓ, converged), where converged
/// means the gradient fell below 10⁻⁵√N in every θ component (θ within ~10⁻⁵ standard errors of
/// a stationary point along well-determined directions).
fn newton_polish(b: &Binned, mut theta: Vector3<f64>) -> (Vector3<f64>, f64, bool) {
    let tol = 1e-5 * (b.total as f64).sqrt();
    let (mut ll, mut grad, mut hess) = mixture_eval(b, &theta, true);
    for _ in 0..200 {
        if grad.amax() <= tol {
            return (theta, ll, true);
        }
        let scale = hess.diagonal().amax().max(1.0);
        let mut mu = 0.0;
        let mut improved = false;
        for _ in 0..40 {
            let a = -hess + Matrix3::identity() * mu;
            if let Some(ch) = a.cholesky() {
                let step = ch.solve(&grad);
                let trial = theta + step;
                let (ll_t, _, _) = mixture_eval(b, &trial, false);
                // accept ascent up to round-off in ℓ (≈ 10⁻¹⁶ N per bin sum), far below
                // any statistical meaning; the iteration count bounds any drift
                if ll_t.is_finite()
                    && ll_t >= ll - 1e-12 * ll.abs()
                    && trial.iter().all(|t| t.is_finite())
                {
                    theta = trial;
                    improved = true;
                    break;
                }
            }
            mu = if mu == 0.0 { 1e-8 * scale } else { mu * 10.0 };
        }
        if !improved {
            break;
        }
        (ll, grad, hess) = mixture_eval(b, &theta, true);
    }
    let converged = grad.amax() <= tol;
    (theta, ll, converged)
}

/// Two-exponential maximum-likelihood fit on f ≥ f_min (f_min rounded to the nearest bin edge),
/// see [`TwoExpFit`] for the model. Bins below f_min are excluded.
///
/// Method: EM on the binned data (a mixture of two geometric distributions, module doc) from
/// three starts around the single-exponential scale s, (w, f₁, f₂) = (0.5, s/2, 2s),
/// (0.9, s/3, 5s), (0.99, 0.8s, 10s); then a damped Newton polish of ℓ in θ = (logit w, ln λ₁,
/// ln λ₂), λ_k = h/f_k, with analytic gradient and Hessian; the best ℓ wins. Components are
/// ordered so that f₂ ≥ f₁. Errors come from the inverse observed Fisher information −∇²ℓ in θ
/// by the delta method: σ_w = w(1−w)σ_u, σ_f = f σ_(ln λ). When −∇²ℓ is not positive definite
/// (data that are one exponential: w → 0 or 1, or f₁ ≈ f₂) the errors are +∞ and `delta_aic`
/// is near its lower bound −4.
/// Errors: `Empty` without counts from f_min, `Degenerate` with fewer than 4 non-empty bins.
pub fn fit_two_exponentials(h: &Histogram, f_min: f64) -> Result<TwoExpFit, FitError> {
    let b = binned(h, f_min)?;
    let single = exp_fit(&b)?;
    if b.j.len() < 4 {
        return Err(FitError::Degenerate(format!(
            "{} non-empty bins for a 3-parameter fit",
            b.j.len()
        )));
    }
    let ls = b.h / single.scale;
    let starts = [(0.5, 2.0, 0.5), (0.9, 3.0, 0.2), (0.99, 1.25, 0.1)];
    let fit_from =
        |(w, r1, r2): (f64, f64, f64)| newton_polish(&b, em_steps(&b, w, [ls * r1, ls * r2], 40));
    let mut best = fit_from(starts[0]);
    for &start in &starts[1..] {
        let cand = fit_from(start);
        if cand.1 > best.1 {
            best = cand;
        }
    }
    let (mut theta, _, converged) = best;
    if theta[1] < theta[2] {
        // λ₁ < λ₂ means f₁ > f₂: relabel the components
        theta = Vector3::new(-theta[0], theta[2], theta[1]);
    }
    let (ll0, _, hess) = mixture_eval(&b, &theta, true);
    let log_likelihood = ll0 - b.total as f64 * b.h.ln();
    let var = match (-hess).cholesky() {
        Some(ch) => ch.inverse().diagonal(),
        None => Vector3::repeat(f64::INFINITY),
    };
    let w = 1.0 / (1.0 + (-theta[0]).exp());
    let f1 = b.h / theta[1].exp();
    let f2 = b.h / theta[2].exp();
    let aic = 6.0 - 2.0 * log_likelihood;
    Ok(TwoExpFit {
        f_min: b.f_min,
        bin_width: b.h,
        weight1: w,
        weight1_err: w * (1.0 - w) * var[0].sqrt(),
        f1,
        f1_err: f1 * var[1].sqrt(),
        f2,
        f2_err: f2 * var[2].sqrt(),
        amplitude1: w / f1 * (b.f_min / f1).exp(),
        amplitude2: (1.0 - w) / f2 * (b.f_min / f2).exp(),
        n: b.total,
        log_likelihood,
        aic,
        delta_aic: single.aic - aic,
        single,
        converged,
    })
}

impl TwoExpFit {
    /// ln of the two component densities at f: ln(w/f₁) − (f−f_min)/f₁ and
    /// ln((1−w)/f₂) − (f−f_min)/f₂.
    fn ln_components(&self, f: f64) -> (f64, f64) {
        let x = f - self.f_min;
        (
            (self.weight1 / self.f1).ln() - x / self.f1,
            ((1.0 - self.weight1) / self.f2).ln() - x / self.f2,
        )
    }

    /// Posterior probability that a force f belongs to the high-force (f₂) component:
    /// p₂(f)/(p₁(f) + p₂(f)) with the component densities of [`TwoExpFit`] (the formula is used
    /// for any f, also below f_min).
    pub fn high_force_responsibility(&self, f: f64) -> f64 {
        let (l1, l2) = self.ln_components(f);
        1.0 / (1.0 + (l1 - l2).exp())
    }

    /// The force where the two components are equal, A₁e^(−f/f₁) = A₂e^(−f/f₂):
    /// f× = f_min + ln(w f₂/((1−w) f₁)) / (1/f₁ − 1/f₂). None when f₁ = f₂ or w ∉ (0, 1).
    /// f× may lie below f_min (the f₂ component then dominates the whole fitted range).
    pub fn crossover(&self) -> Option<f64> {
        let w = self.weight1;
        let dk = 1.0 / self.f1 - 1.0 / self.f2;
        if !(w > 0.0 && w < 1.0 && dk > 0.0) {
            return None;
        }
        let x = (w * self.f2 / ((1.0 - w) * self.f1)).ln() / dk;
        x.is_finite().then_some(self.f_min + x)
    }

    /// The fitted density p(f) (normalised on [f_min, ∞); 0 below f_min).
    pub fn density(&self, f: f64) -> f64 {
        if f < self.f_min {
            return 0.0;
        }
        let (l1, l2) = self.ln_components(f);
        l1.exp() + l2.exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::rng::SplitMix64;

    /// Inverse-CDF samples of the mixture w Exp(f1) + (1 − w) Exp(f2), binned with width h.
    fn mixture_histogram(seed: u64, n: usize, w: f64, f1: f64, f2: f64, h: f64) -> Histogram {
        let mut rng = SplitMix64::new(seed);
        let mut hist = Histogram::new(h).unwrap();
        for _ in 0..n {
            let s = if rng.uniform() < w { f1 } else { f2 };
            hist.add(-s * (1.0 - rng.uniform()).ln());
        }
        hist
    }

    /// Cramér–Rao standard errors of (w, f1, f2) for n samples binned with width h from f = 0:
    /// the expected Fisher information N Σ_j ∇π_j ∇π_jᵀ / π_j of the exact bin probabilities,
    /// with ∇ by central differences (independent of the analytic derivatives in the fit).
    fn cramer_rao(n: usize, w: f64, f1: f64, f2: f64, h: f64) -> [f64; 3] {
        let pi = |p: [f64; 3], j: f64| {
            let e = |s: f64| (-j * h / s).exp() - (-(j + 1.0) * h / s).exp();
            p[0] * e(p[1]) + (1.0 - p[0]) * e(p[2])
        };
        let p0 = [w, f1, f2];
        let mut info = Matrix3::<f64>::zeros();
        let jmax = (40.0 * f2 / h) as usize;
        for j in 0..jmax {
            let j = j as f64;
            let p = pi(p0, j);
            let mut g = Vector3::zeros();
            for a in 0..3 {
                let eps = 1e-6 * p0[a];
                let (mut up, mut dn) = (p0, p0);
                up[a] += eps;
                dn[a] -= eps;
                g[a] = (pi(up, j) - pi(dn, j)) / (2.0 * eps);
            }
            info += g * g.transpose() / p;
        }
        let cov = (info * n as f64).try_inverse().unwrap();
        [cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt()]
    }

    #[test]
    fn histogram_bins_quantiles_and_mean_on_hand_made_counts() {
        let mut h = Histogram::new(2.0).unwrap();
        for x in [0.5, 4.0, 5.9, 4.1, f64::NAN, -1.0, f64::INFINITY] {
            h.add(x);
        }
        assert_eq!(h.counts, vec![1, 0, 3]);
        assert_eq!(h.rejected, 3);
        assert_eq!(h.total(), 4);
        // bin centres 1 and 5: (1·1 + 3·5)/4
        assert_eq!(h.mean().unwrap(), 4.0);
        assert_eq!(h.quantile(0.0).unwrap(), 0.0);
        assert_eq!(h.quantile(0.25).unwrap(), 2.0);
        // t = 2: one count below bin 2, which holds 3 → 4 + 2·(1/3)
        assert!((h.quantile(0.5).unwrap() - (4.0 + 2.0 / 3.0)).abs() < 1e-15);
        assert_eq!(h.quantile(1.0).unwrap(), 6.0);
        assert_eq!(h.density(), vec![(1.0, 1.0 / 8.0), (5.0, 3.0 / 8.0)]);
        let mut g = Histogram::new(2.0).unwrap();
        g.add(7.0);
        g.add(f64::NAN);
        h.merge(&g).unwrap();
        assert_eq!(h.counts, vec![1, 0, 3, 1]);
        assert_eq!(h.rejected, 4);
    }

    #[test]
    fn histogram_rejects_bad_input() {
        assert_eq!(Histogram::new(0.0), Err(FitError::InvalidWidth(0.0)));
        assert!(Histogram::new(f64::NAN).is_err());
        let mut h = Histogram::new(1.0).unwrap();
        assert_eq!(h.mean(), Err(FitError::Empty));
        assert_eq!(h.quantile(0.5), Err(FitError::Empty));
        assert!(h.density().is_empty());
        h.add(1e300); // beyond MAX_BINS: rejected, no allocation
        assert_eq!((h.counts.len(), h.rejected), (0, 1));
        h.add(0.5);
        assert!(matches!(h.quantile(1.5), Err(FitError::InvalidArgument(_))));
        assert_eq!(
            h.merge(&Histogram::new(0.5).unwrap()),
            Err(FitError::WidthMismatch(1.0, 0.5))
        );
    }

    #[test]
    fn exponential_fit_is_the_closed_form_geometric_mle() {
        let h = Histogram {
            width: 0.5,
            counts: vec![7, 3, 2, 1],
            rejected: 0,
        };
        // cut 0.6 rounds to the edge 0.5: bins j = 0, 1, 2 with 3, 2, 1 → m̄ = 4/6
        let fit = fit_exponential(&h, 0.6).unwrap();
        assert_eq!(fit.f_cut, 0.5);
        assert_eq!(fit.n, 6);
        let lambda = 2.5f64.ln();
        assert!((fit.scale - 0.5 / lambda).abs() < 1e-15);
        // ℓ = Σ n_j ln(P_j/h), P_j = (1 − ρ) ρ^j, ρ = 0.4
        let rho: f64 = 0.4;
        let ll: f64 = [(0, 3.0), (1, 2.0), (2, 1.0)]
            .iter()
            .map(|&(j, n)| n * ((1.0 - rho) * rho.powi(j) / 0.5).ln())
            .sum();
        assert!(
            (fit.log_likelihood - ll).abs() < 1e-12,
            "{} {ll}",
            fit.log_likelihood
        );
        // σ_s = s σ_λ/λ, σ_λ = (1−ρ)/√(Nρ)
        let err = fit.scale * (0.6 / (6.0f64 * 0.4).sqrt()) / lambda;
        assert!((fit.scale_err - err).abs() < 1e-15);
    }

    #[test]
    fn exponential_fit_recovers_pure_exponential_scale_with_calibrated_errors() {
        // 200 data sets of 20 000 samples, scale 50, bins of 1; fits from 0 and from a cut at
        // 100 (memoryless: same scale above the cut)
        let mut pulls = Vec::new();
        let mut errs = Vec::new();
        let mut fits = Vec::new();
        for seed in 0..200 {
            let h = mixture_histogram(1000 + seed, 20_000, 1.0, 50.0, 50.0, 1.0);
            let f0 = fit_exponential(&h, 0.0).unwrap();
            let fc = fit_exponential(&h, 100.0).unwrap();
            assert_eq!(fc.f_cut, 100.0);
            assert!((fc.scale - 50.0).abs() < 4.0 * fc.scale_err);
            pulls.push((f0.scale - 50.0) / f0.scale_err);
            errs.push(f0.scale_err);
            fits.push(f0.scale);
        }
        // the error is s/√N to O(h/s)
        let mean_err = errs.iter().sum::<f64>() / 200.0;
        assert!((mean_err / (50.0 / 20_000f64.sqrt()) - 1.0).abs() < 0.01);
        // empirical spread vs reported error: SE of a 200-sample SD is 5 %, allow 3 SE
        let mean = fits.iter().sum::<f64>() / 200.0;
        let sd = (fits.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / 199.0).sqrt();
        assert!((sd / mean_err - 1.0).abs() < 0.15, "sd {sd} err {mean_err}");
        // unbiased: mean within 3 SE of the truth
        assert!((mean - 50.0).abs() < 3.0 * mean_err / 200f64.sqrt());
        // 1σ coverage 68.3 %, binomial SE 3.3 %: allow ±2.5 SE
        let inside = pulls.iter().filter(|p| p.abs() < 1.0).count() as f64 / 200.0;
        assert!((inside - 0.683).abs() < 0.083, "coverage {inside}");
    }

    #[test]
    fn tail_fit_recovers_f2_on_mixture_data() {
        // above f = 2000 the f1 = 100 component is e^-18 times weaker than the f2 one
        let h = mixture_histogram(7, 200_000, 0.7, 100.0, 1000.0, 1.0);
        let fit = fit_exponential(&h, 2000.0).unwrap();
        assert!(fit.n > 7000, "{}", fit.n);
        assert!(
            (fit.scale - 1000.0).abs() < 3.0 * fit.scale_err,
            "{} ± {}",
            fit.scale,
            fit.scale_err
        );
        // a cut inside the f1 region is biased low far beyond its error: the test can fail
        let low = fit_exponential(&h, 0.0).unwrap();
        assert!((low.scale - 1000.0).abs() > 10.0 * low.scale_err);
    }

    #[test]
    fn two_exponential_fit_recovers_the_mixture() {
        let (w, f1, f2) = (0.7, 100.0, 1000.0);
        let h = mixture_histogram(42, 200_000, w, f1, f2, 1.0);
        let fit = fit_two_exponentials(&h, 0.0).unwrap();
        assert!(fit.converged);
        assert_eq!(fit.n, 200_000);
        for (v, e, t) in [
            (fit.weight1, fit.weight1_err, w),
            (fit.f1, fit.f1_err, f1),
            (fit.f2, fit.f2_err, f2),
        ] {
            assert!((v - t).abs() < 3.0 * e, "{v} ± {e} vs {t}");
        }
        // observed information at the MLE vs expected information at the truth: they differ by
        // O(N^-1/2) relative; 10 % is generous for N = 2·10^5
        let cr = cramer_rao(200_000, w, f1, f2, 1.0);
        for (e, c) in [fit.weight1_err, fit.f1_err, fit.f2_err].iter().zip(cr) {
            assert!((e / c - 1.0).abs() < 0.1, "error {e} vs Cramér–Rao {c}");
        }
        // the amplitude form equals the density
        for f in [0.0, 50.0, 700.0, 5000.0] {
            let p = fit.amplitude1 * (-f / fit.f1).exp() + fit.amplitude2 * (-f / fit.f2).exp();
            assert!((p / fit.density(f) - 1.0).abs() < 1e-12);
        }
        assert!(fit.delta_aic > 1000.0, "{}", fit.delta_aic);
    }

    #[test]
    fn two_exponential_errors_are_calibrated_over_seeds() {
        let (w, f1, f2) = (0.7, 100.0, 1000.0);
        let truth = [w, f1, f2];
        let m = 30;
        let mut vals = vec![[0.0; 3]; m];
        let mut errs = vec![[0.0; 3]; m];
        for (s, (v, e)) in vals.iter_mut().zip(errs.iter_mut()).enumerate() {
            let h = mixture_histogram(500 + s as u64, 200_000, w, f1, f2, 1.0);
            let fit = fit_two_exponentials(&h, 0.0).unwrap();
            assert!(fit.converged);
            *v = [fit.weight1, fit.f1, fit.f2];
            *e = [fit.weight1_err, fit.f1_err, fit.f2_err];
        }
        for a in 0..3 {
            let mean = vals.iter().map(|v| v[a]).sum::<f64>() / m as f64;
            let sd =
                (vals.iter().map(|v| (v[a] - mean).powi(2)).sum::<f64>() / (m - 1) as f64).sqrt();
            let err = errs.iter().map(|e| e[a]).sum::<f64>() / m as f64;
            // SE of a 30-sample SD is 13 %: 30 % is 2.3 SE
            assert!((sd / err - 1.0).abs() < 0.3, "param {a}: sd {sd} err {err}");
            let inside = (0..m)
                .filter(|&s| (vals[s][a] - truth[a]).abs() < 2.0 * errs[s][a])
                .count();
            assert!(inside as f64 >= 0.85 * m as f64, "param {a}: {inside}/{m}");
        }
    }

    #[test]
    fn delta_aic_small_for_one_exponential_and_large_for_two() {
        let h = mixture_histogram(3, 200_000, 1.0, 300.0, 300.0, 1.0);
        let fit = fit_two_exponentials(&h, 0.0).unwrap();
        // ℓ₂ ≥ ℓ₁ bounds delta_aic below by −4; 2Δℓ is χ²-like with ≤ 2 dof here
        assert!(
            fit.delta_aic > -4.0 - 1e-6 && fit.delta_aic < 5.0,
            "{fit:?}"
        );
        // no significant second component: its weight is within 3σ of 0, or the two scales
        // are within 3σ of each other
        let ws = fit.weight1.min(1.0 - fit.weight1);
        let separated = fit.f2 - fit.f1 > 3.0 * fit.f1_err.hypot(fit.f2_err);
        assert!(ws < 3.0 * fit.weight1_err || !separated, "{fit:?}");
        let mix = mixture_histogram(3, 200_000, 0.7, 100.0, 1000.0, 1.0);
        assert!(fit_two_exponentials(&mix, 0.0).unwrap().delta_aic > 1000.0);
    }

    #[test]
    fn two_exponential_fit_from_a_cut() {
        // memoryless components: the fit above f_min = 150 sees w' = w e^{-1.5}/(…) and the same
        // scales
        let (w, f1, f2) = (0.7, 100.0, 1000.0);
        let h = mixture_histogram(11, 200_000, w, f1, f2, 1.0);
        let fit = fit_two_exponentials(&h, 149.7).unwrap();
        assert_eq!(fit.f_min, 150.0);
        let a = w * (-150.0 / f1).exp();
        let b = (1.0 - w) * (-150.0 / f2).exp();
        let w_cut = a / (a + b);
        for (v, e, t) in [
            (fit.weight1, fit.weight1_err, w_cut),
            (fit.f1, fit.f1_err, f1),
            (fit.f2, fit.f2_err, f2),
        ] {
            assert!((v - t).abs() < 3.0 * e, "{v} ± {e} vs {t}");
        }
        assert_eq!(fit.n, h.counts[150..].iter().sum::<u64>());
        assert_eq!(fit.single.f_cut, 150.0);
    }

    #[test]
    fn fits_reject_empty_and_degenerate_histograms() {
        let empty = Histogram::new(1.0).unwrap();
        assert_eq!(fit_exponential(&empty, 0.0), Err(FitError::Empty));
        assert_eq!(fit_two_exponentials(&empty, 0.0), Err(FitError::Empty));
        let zeros = Histogram {
            width: 1.0,
            counts: vec![0; 10],
            rejected: 0,
        };
        assert_eq!(fit_exponential(&zeros, 0.0), Err(FitError::Empty));
        assert_eq!(fit_two_exponentials(&zeros, 0.0), Err(FitError::Empty));
        let h = Histogram {
            width: 1.0,
            counts: vec![5, 4, 3, 2, 1],
            rejected: 0,
        };
        assert_eq!(fit_exponential(&h, 10.0), Err(FitError::Empty));
        assert!(matches!(
            fit_exponential(&h, f64::NAN),
            Err(FitError::InvalidArgument(_))
        ));
        assert!(matches!(
            fit_two_exponentials(&h, -1.0),
            Err(FitError::InvalidArgument(_))
        ));
        assert!(matches!(
            fit_exponential(&h, 4.0),
            Err(FitError::Degenerate(_))
        ));
        assert!(matches!(
            fit_two_exponentials(&h, 2.0),
            Err(FitError::Degenerate(_))
        ));
    }

    fn hand_fit(w: f64, f1: f64, f2: f64, f_min: f64) -> TwoExpFit {
        let single = ExpFit {
            f_cut: f_min,
            scale: 1.0,
            scale_err: 0.0,
            n: 0,
            log_likelihood: 0.0,
            aic: 0.0,
        };
        TwoExpFit {
            f_min,
            bin_width: 1.0,
            weight1: w,
            weight1_err: 0.0,
            f1,
            f1_err: 0.0,
            f2,
            f2_err: 0.0,
            amplitude1: 0.0,
            amplitude2: 0.0,
            n: 0,
            log_likelihood: 0.0,
            aic: 0.0,
            single,
            delta_aic: 0.0,
            converged: true,
        }
    }

    #[test]
    fn responsibility_crossover_and_density_of_a_hand_made_fit() {
        // w = 1/2, f1 = 1, f2 = 2, f_min = 3: components ½e^{-x} and ¼e^{-x/2}, equal at
        // x = 2 ln 2
        let fit = hand_fit(0.5, 1.0, 2.0, 3.0);
        let fx = fit.crossover().unwrap();
        assert!((fx - (3.0 + 2.0 * 2f64.ln())).abs() < 1e-14);
        assert!((fit.high_force_responsibility(fx) - 0.5).abs() < 1e-14);
        // at x = 0: ½ vs ¼ → responsibility 1/3
        assert!((fit.high_force_responsibility(3.0) - 1.0 / 3.0).abs() < 1e-15);
        assert!((fit.density(3.0) - 0.75).abs() < 1e-15);
        assert!((fit.density(4.0) - (0.5 * (-1f64).exp() + 0.25 * (-0.5f64).exp())).abs() < 1e-15);
        assert_eq!(fit.density(2.9), 0.0);
        // normalised on [f_min, ∞): midpoint rule
        let dx = 1e-3;
        let total: f64 = (0..60_000)
            .map(|k| fit.density(3.0 + (k as f64 + 0.5) * dx) * dx)
            .sum();
        assert!((total - 1.0).abs() < 1e-6, "{total}");
        assert_eq!(hand_fit(1.0, 1.0, 2.0, 0.0).crossover(), None);
        assert_eq!(hand_fit(0.5, 2.0, 2.0, 0.0).crossover(), None);
    }
}
