//! Axes and the text of numbers in figures: one rule for every figure, so that no axis mixes
//! "6528.768" with "1.1e6".
//!
//! * A linear axis has ticks at multiples of 1, 2 or 5 × 10ᵏ. Its labels are plain decimals
//!   with the decimals of the step when the largest |tick| lies in [10⁻², 10⁵); otherwise every label
//!   is a × 10ⁿ with one n for the whole axis and the decimals of the step.
//! * A logarithmic axis with three or more powers of ten in its range has ticks at powers of
//!   ten, labelled 10ⁿ (every one up to eight, every second or third beyond). A shorter one has ticks
//!   at 1, 2 and 5 × 10ⁿ (every digit under one decade), so it always has two labels or more,
//!   written plainly when all lie in [10⁻², 10⁵) and all a × 10ⁿ otherwise.
//! * A number in a legend ([`number`]) has three significant digits, plain in [10⁻², 10⁵)
//!   and a × 10ⁿ outside, the thresholds of the axes.
//!
//! [`Axis`] is also the plotters coordinate, so one chart type serves linear and log axes and
//! the ticks drawn are exactly the ticks labelled.

use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};

/// Magnitudes written plainly; outside them a number is written a × 10ⁿ.
const PLAIN: Range<f64> = 1e-2..1e5;

/// How the tick labels of one axis are written.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Format {
    /// Plain decimals with this many digits after the point.
    Plain(usize),
    /// a × 10ⁿ with this n and this many digits of a after the point.
    Scaled(i32, usize),
    /// Powers of ten, 10ⁿ.
    Powers,
    /// 1, 2 and 5 × 10ⁿ of a short log axis: plain (`true`, every tick in [10⁻², 10⁵)) or
    /// every one a × 10ⁿ.
    Multiples(bool),
}

/// One axis: its range, linear or logarithmic, the labelled ticks and the unlabelled minor
/// ones (light grid lines).
#[derive(Clone, Debug)]
pub struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    ticks: Vec<f64>,
    minor: Vec<f64>,
    format: Format,
}

impl Axis {
    /// A linear axis over [lo, hi] with about `target` ticks.
    pub fn linear(lo: f64, hi: f64, target: usize) -> Axis {
        let (lo, hi) = ordered(lo, hi, false);
        let step = nice_step((hi - lo) / target.max(1) as f64);
        let ticks = multiples(lo, hi, step);
        // 2 × 10ᵏ is split in four (0.5 × 10ᵏ), 1 and 5 × 10ᵏ in five
        let mantissa = step / 10f64.powi(step.log10().floor() as i32);
        let parts = if (mantissa - 2.0).abs() < 1e-9 { 4 } else { 5 };
        let minor = multiples(lo, hi, step / parts as f64)
            .into_iter()
            .filter(|m| !ticks.iter().any(|t| (t - m).abs() < 1e-6 * step))
            .collect();
        let largest = ticks.iter().fold(0.0f64, |a, t| a.max(t.abs()));
        let format = if largest == 0.0 || PLAIN.contains(&largest) {
            Format::Plain(decimals(step))
        } else {
            let n = largest.log10().floor() as i32;
            Format::Scaled(n, decimals(step / 10f64.powi(n)))
        };
        Axis {
            lo,
            hi,
            log: false,
            ticks,
            minor,
            format,
        }
    }

    /// A logarithmic axis over [lo, hi] (both > 0).
    pub fn log(lo: f64, hi: f64) -> Axis {
        let (lo, hi) = ordered(lo, hi, true);
        let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let within = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
        let candidates = |digits: &[f64]| -> Vec<f64> {
            (first..=last)
                .flat_map(|n| digits.iter().map(move |d| d * 10f64.powi(n)))
                .filter(within)
                .collect()
        };
        let mut ticks = candidates(&[1.0]);
        let powers = ticks.len() >= 3;
        if !powers {
            ticks = candidates(&[1.0, 2.0, 5.0]);
        }
        if ticks.len() < 2 {
            ticks = candidates(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        }
        let format = if powers {
            Format::Powers
        } else {
            Format::Multiples(ticks.iter().all(|t| PLAIN.contains(t)))
        };
        // at most eight labelled decades: every second, third … power beyond that
        let stride = ticks.len().div_ceil(8);
        let kept: Vec<f64> = ticks.iter().step_by(stride).copied().collect();
        let skipped: Vec<f64> = ticks.into_iter().filter(|t| !kept.contains(t)).collect();
        let ticks = kept;
        // every digit between labelled ticks, or only the skipped powers on a wide axis
        let minor = candidates(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
            .into_iter()
            .filter(|m| !ticks.iter().any(|t| (t / m - 1.0).abs() < 1e-9))
            .filter(|m| stride == 1 || skipped.iter().any(|s| (s / m - 1.0).abs() < 1e-9))
            .collect();
        Axis {
            lo,
            hi,
            log: true,
            ticks,
            minor,
            format,
        }
    }

    /// A linear or logarithmic axis over the finite values (positive ones on a log axis),
    /// padded so no point sits on the frame.
    pub fn over(values: impl Iterator<Item = f64>, log: bool) -> Axis {
        let (lo, hi) = padded_range(values, log);
        if log {
            Axis::log(lo, hi)
        } else {
            Axis::linear(lo, hi, 6)
        }
    }

    pub fn is_log(&self) -> bool {
        self.log
    }

    pub fn lo(&self) -> f64 {
        self.lo
    }

    pub fn hi(&self) -> f64 {
        self.hi
    }

    /// The labelled tick values.
    pub fn ticks(&self) -> &[f64] {
        &self.ticks
    }

    /// `n + 1` points from lo to hi, evenly spaced on this axis (log-spaced on a log axis),
    /// for drawing a curve.
    pub fn samples(&self, n: usize) -> Vec<f64> {
        (0..=n)
            .map(|k| self.at(k as f64 / n.max(1) as f64))
            .collect()
    }

    /// The value at fraction t ∈ [0, 1] of the axis.
    pub fn at(&self, t: f64) -> f64 {
        if self.log {
            (self.lo.ln() + t * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + t * (self.hi - self.lo)
        }
    }

    /// The fraction of the axis at v (0 at lo, 1 at hi); values ≤ 0 on a log axis at 0.
    pub fn fraction(&self, v: f64) -> f64 {
        let t = if self.log {
            if v > 0.0 {
                (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
            } else {
                0.0
            }
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        if t.is_finite() {
            t
        } else {
            0.0
        }
    }

    /// The label of tick v.
    pub fn label(&self, v: f64) -> String {
        match self.format {
            Format::Plain(d) => plain(v, d),
            Format::Scaled(n, d) => {
                if v.abs() < 1e-12 * 10f64.powi(n) {
                    "0".into()
                } else {
                    format!("{}{}", plain(v / 10f64.powi(n), d), times_ten(n))
                }
            }
            Format::Powers => format!("10{}", superscript(v.log10().round() as i32)),
            Format::Multiples(true) => plain(v, (-(v.log10() + 1e-9).floor()).max(0.0) as usize),
            Format::Multiples(false) => {
                let n = (v.log10() + 1e-9).floor() as i32;
                format!("{}{}", plain(v / 10f64.powi(n), 0), times_ten(n))
            }
        }
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*v).clamp(-10.0, 10.0);
        limit.0 + (t * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// lo < hi, both finite (and > 0 on a log axis), from any pair.
fn ordered(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    let ok = |v: f64| v.is_finite() && (!log || v > 0.0);
    let (lo, hi) = match (ok(lo), ok(hi)) {
        (true, true) => (lo.min(hi), lo.max(hi)),
        (true, false) => (lo, if log { lo * 10.0 } else { lo + 1.0 }),
        (false, true) => (if log { hi / 10.0 } else { hi - 1.0 }, hi),
        (false, false) => {
            if log {
                (0.1, 10.0)
            } else {
                (-1.0, 1.0)
            }
        }
    };
    if hi > lo {
        (lo, hi)
    } else if log {
        (lo / 2.0, hi * 2.0)
    } else {
        let pad = 0.5 * lo.abs().max(1e-12);
        (lo - pad, hi + pad)
    }
}

/// The range of the finite values (positive ones on a log axis), padded by 8 % of the span
/// on a linear axis and a factor 1.5 on a log axis.
pub fn padded_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else {
        let pad = 0.08 * (hi - lo).max(1e-9 * hi.abs().max(1.0));
        (lo - pad, hi + pad)
    }
}

/// 1, 2 or 5 × 10ᵏ, the nearest to `raw` on a log scale.
fn nice_step(raw: f64) -> f64 {
    let raw = if raw.is_finite() && raw > 0.0 {
        raw
    } else {
        1.0
    };
    let scale = 10f64.powf(raw.log10().floor());
    let m = raw / scale;
    let distance = |c: f64| (c / m).ln().abs();
    let nice = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .min_by(|a, b| distance(*a).total_cmp(&distance(*b)))
        .unwrap_or(1.0);
    nice * scale
}

/// The multiples of `step` in [lo, hi], computed from integers so they are exact decimals.
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    if last < first || last - first > 1000 {
        return Vec::new();
    }
    let exponent = step.log10().floor() as i32;
    let unit = 10f64.powi(exponent);
    let m = (step / unit).round();
    (first..=last)
        .map(|k| (k as f64 * m) * unit)
        .map(|v| if v == 0.0 { 0.0 } else { v })
        .collect()
}

/// Digits after the point that show a step exactly (1, 2 and 5 × 10ᵏ need −k).
fn decimals(step: f64) -> usize {
    (-(step.log10() + 1e-9).floor()).max(0.0) as usize
}

/// v with `d` decimals, "0" for zero, a true minus sign.
fn plain(v: f64, d: usize) -> String {
    let s = format!("{v:.d$}");
    let zero = s
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.');
    if zero {
        return "0".into();
    }
    s.replacen('-', "−", 1)
}

/// " × 10ⁿ" without spaces: "×10ⁿ" reads as one unit with the mantissa before it.
fn times_ten(n: i32) -> String {
    format!("×10{}", superscript(n))
}

/// n in superscript digits, e.g. −3 → "⁻³".
pub fn superscript(n: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).unwrap_or(0) as usize]);
    }
    s
}

/// A number in figure text: three significant digits, plain in [10⁻², 10⁵), a×10ⁿ outside.
pub fn number(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    // round to three significant digits first, then choose the form by the rounded value:
    // 9.996 → 10.0, 99.96 → 100, 0.009996 → 0.0100, 99999 → 1.00×10⁵
    let k = v.abs().log10().floor() as i32;
    let unit = 10f64.powi(k - 2);
    let rounded = (v / unit).round() * unit;
    let n = rounded.abs().log10().floor() as i32;
    if PLAIN.contains(&rounded.abs()) {
        return plain(rounded, (2 - n).max(0) as usize);
    }
    format!("{}{}", plain(rounded / 10f64.powi(n), 2), times_ten(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(a: &Axis) -> Vec<String> {
        a.ticks().iter().map(|t| a.label(*t)).collect()
    }

    #[test]
    fn moderate_linear_axes_are_plain_with_the_decimals_of_the_step() {
        assert_eq!(
            labels(&Axis::linear(0.15, 0.78, 6)),
            ["0.2", "0.3", "0.4", "0.5", "0.6", "0.7"]
        );
        assert_eq!(
            labels(&Axis::linear(-23.1, 1.2, 6)),
            ["−20", "−15", "−10", "−5", "0"]
        );
        assert_eq!(
            labels(&Axis::linear(0.0055, 0.0205, 6)),
            ["0.006", "0.008", "0.010", "0.012", "0.014", "0.016", "0.018", "0.020"]
        );
    }

    #[test]
    fn whole_numbers_below_a_hundred_thousand_stay_plain() {
        assert_eq!(
            labels(&Axis::linear(0.0, 12_500.0, 6)),
            ["0", "2000", "4000", "6000", "8000", "10000", "12000"]
        );
    }

    #[test]
    fn large_linear_axes_share_one_power_of_ten() {
        assert_eq!(
            labels(&Axis::linear(-4.5e6, 3.4e6, 6)),
            [
                "−4×10⁶",
                "−3×10⁶",
                "−2×10⁶",
                "−1×10⁶",
                "0",
                "1×10⁶",
                "2×10⁶",
                "3×10⁶"
            ]
        );
        assert_eq!(
            labels(&Axis::linear(0.0, 5.2e6, 6)),
            ["0", "1×10⁶", "2×10⁶", "3×10⁶", "4×10⁶", "5×10⁶"]
        );
        // a step of 0.5 × 10⁶ gives every label one decimal
        assert_eq!(
            labels(&Axis::linear(0.0, 2.6e6, 6)),
            ["0", "0.5×10⁶", "1.0×10⁶", "1.5×10⁶", "2.0×10⁶", "2.5×10⁶"]
        );
        // the "6528.768 next to 1.1e6" case: both written in the axis's one power
        let a = Axis::linear(0.0, 1.2e6, 6);
        assert!(
            labels(&a).iter().skip(1).all(|l| l.ends_with("×10⁶")),
            "{:?}",
            labels(&a)
        );
    }

    #[test]
    fn log_axes_label_powers_of_ten() {
        assert_eq!(labels(&Axis::log(33.0, 15000.0)), ["10²", "10³", "10⁴"]);
        assert_eq!(
            labels(&Axis::log(2e-12, 3e-5)),
            ["10⁻¹¹", "10⁻¹⁰", "10⁻⁹", "10⁻⁸", "10⁻⁷", "10⁻⁶", "10⁻⁵"]
        );
        // under three powers of ten: 1, 2 and 5 × 10ⁿ, plain or all a × 10ⁿ
        assert_eq!(labels(&Axis::log(0.3, 8.0)), ["0.5", "1", "2", "5"]);
        assert_eq!(
            labels(&Axis::log(1.5e-3, 2.2e-2)),
            ["2×10⁻³", "5×10⁻³", "1×10⁻²", "2×10⁻²"]
        );
        // more than eight decades: every second one labelled, the others minor lines
        let wide = Axis::log(1e-13, 1e4);
        assert!(wide.ticks().len() <= 9, "{:?}", labels(&wide));
        assert!(wide.minor.iter().any(|m| (m / 1e-12 - 1.0).abs() < 1e-9));
    }

    #[test]
    fn minor_ticks_never_repeat_a_labelled_one() {
        for a in [
            Axis::linear(0.0, 1.0, 6),
            Axis::linear(-3.0, 17.0, 6),
            Axis::log(1.0, 1e4),
            Axis::log(0.3, 8.0),
        ] {
            for m in &a.minor {
                assert!(!a.ticks().iter().any(|t| (t - m).abs() <= 1e-9 * t.abs()));
            }
            assert!(!a.minor.is_empty());
        }
    }

    #[test]
    fn legend_numbers_have_three_significant_digits_and_the_axis_thresholds() {
        assert_eq!(number(1939.097), "1940");
        assert_eq!(number(22_741.0), "22700");
        assert_eq!(number(0.2771), "0.277");
        assert_eq!(number(12.345), "12.3");
        assert_eq!(number(219_876.0), "2.20×10⁵");
        assert_eq!(number(99_999.0), "1.00×10⁵");
        assert_eq!(number(-0.00123), "−1.23×10⁻³");
        assert_eq!(number(9_999_000.0), "1.00×10⁷");
        assert_eq!(number(0.0), "0");
        // rounding that crosses a decade keeps three digits
        assert_eq!(number(9.996), "10.0");
        assert_eq!(number(99.96), "100");
        assert_eq!(number(0.009996), "0.0100");
    }

    #[test]
    fn the_coordinate_maps_both_scales() {
        let lin = Axis::linear(0.0, 10.0, 5);
        assert_eq!(lin.map(&5.0, (0, 100)), 50);
        let log = Axis::log(1.0, 100.0);
        assert_eq!(log.map(&10.0, (0, 100)), 50);
        assert_eq!(log.map(&-1.0, (0, 100)), 0);
        assert!((log.samples(4)[2] - 10.0).abs() < 1e-9);
    }
}
