//! The thickening criterion γ̇τ_c > 1 and the coat-spring calibration of docs/model.md §3.3.
//!
//! * Per sample, the typical compression of the coats is the **median gap h\* of the contact
//!   bonds** (coats touching, h < 2δ). The spring force F_c(h) is monotone in h, so h\* is also
//!   the gap of the median contact-bond spring load, F_c(h\*) = median F_c: the procedure's
//!   "median contact-bond load" and "the gap typical contact bonds are compressed to" are one
//!   number.
//! * The criterion of a run is Pe·τ̃_c(h\*) with τ_c = α_c/k (unshifted α, reduced units), the
//!   caller evaluating τ_c with the run's law.
//! * [`upward_crossing`] finds the Pe where a criterion curve first reaches a level, by
//!   linear interpolation of ln(value) against ln(Pe) between the bracketing grid points;
//!   [`interpolate_log_log`] then picks the parameter (k_c) whose crossing lands on the target
//!   Pe, again log–log between the two bracketing parameters.
//!
//! Pure numbers in, numbers out: `pairdrag-campaign` reads the bonds and the law.

/// Median of `values` (mean of the two middle values for an even count); `None` when empty or
/// when a value is NaN. Reorders `values`.
pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let n = values.len();
    let mid = n / 2;
    let (lower, upper_mid, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let upper = *upper_mid;
    if n % 2 == 1 {
        Some(upper)
    } else {
        let below = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(0.5 * (below + upper))
    }
}

/// Median gap of the contact bonds of one sample (`(gap, in_contact)` pairs); `None` without
/// contact bonds.
pub fn median_contact_gap(bonds: impl IntoIterator<Item = (f64, bool)>) -> Option<f64> {
    let mut gaps: Vec<f64> = bonds
        .into_iter()
        .filter(|&(_, contact)| contact)
        .map(|(gap, _)| gap)
        .collect();
    median(&mut gaps)
}

/// How far a lies from a0 towards a1 on a log scale: (ln a − ln a0)/(ln a1 − ln a0).
pub fn log_fraction(a0: f64, a1: f64, a: f64) -> f64 {
    (a.ln() - a0.ln()) / (a1.ln() - a0.ln())
}

/// The value t of the way from b0 to b1 on a log scale: exp(ln b0 + t·(ln b1 − ln b0)).
pub fn log_lerp(b0: f64, b1: f64, t: f64) -> f64 {
    (b0.ln() + t * (b1.ln() - b0.ln())).exp()
}

/// The first window (x0, y0)–(x1, y1) of `points` where `brackets(y0, y1)` holds, with the
/// x where y = `level` (ln y interpolated linearly: t = log_fraction(y0, y1, level), then
/// `x_at(x0, x1, t)`). `None` for a non-positive y or level, or when no window brackets.
fn first_bracket(
    points: &[(f64, f64)],
    level: f64,
    brackets: impl Fn(f64, f64) -> bool,
    x_at: impl Fn(f64, f64, f64) -> f64,
) -> Option<f64> {
    if points.iter().any(|&(_, y)| y.is_nan() || y <= 0.0) || level <= 0.0 {
        return None;
    }
    points.windows(2).find_map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        brackets(y0, y1).then(|| x_at(x0, x1, log_fraction(y0, y1, level)))
    })
}

fn positive_x(points: &[(f64, f64)]) -> bool {
    points.iter().all(|&(x, _)| x > 0.0)
}

/// The first x at which the curve `(x_k, y_k)` (sorted by x, all x and y > 0) reaches `level`
/// from below: between the first pair with y_k < level ≤ y_{k+1},
/// ln x = ln x_k + (ln level − ln y_k)·(ln x_{k+1} − ln x_k)/(ln y_{k+1} − ln y_k).
/// `None` when the curve starts at or above the level (no crossing inside the grid) or never
/// reaches it, or when a value is not positive.
pub fn upward_crossing(points: &[(f64, f64)], level: f64) -> Option<f64> {
    if !positive_x(points) || points.first()?.1 >= level {
        return None;
    }
    first_bracket(points, level, |y0, y1| y0 < level && y1 >= level, log_lerp)
}

/// The first downward crossing: the first x after the curve has been at or above `level` where
/// it falls below it again (same log–log interpolation as [`upward_crossing`]); `None` if it
/// never falls back inside the grid.
pub fn downward_crossing(points: &[(f64, f64)], level: f64) -> Option<f64> {
    if !positive_x(points) {
        return None;
    }
    first_bracket(points, level, |y0, y1| y0 >= level && y1 < level, log_lerp)
}

/// Whether r0 and r1 lie on either side of the target (either direction).
fn straddle(target: f64) -> impl Fn(f64, f64) -> bool {
    move |r0, r1| (r0 - target) * (r1 - target) <= 0.0 && r0 != r1
}

/// The parameter p at which a measured response r(p) takes the value `target`, from points
/// `(p_k, r_k)` sorted by p: log–log interpolation between the first bracketing pair (r_k and
/// r_{k+1} on either side of the target, in either direction). `None` when no pair brackets it.
pub fn interpolate_log_log(points: &[(f64, f64)], target: f64) -> Option<f64> {
    if !positive_x(points) {
        return None;
    }
    first_bracket(points, target, straddle(target), log_lerp)
}

/// As [`interpolate_log_log`] with the parameter on a linear axis (an exponent such as the
/// spring's p): ln r is interpolated linearly in p.
pub fn interpolate_lin_log(points: &[(f64, f64)], target: f64) -> Option<f64> {
    first_bracket(points, target, straddle(target), |p0, p1, t| {
        p0 + t * (p1 - p0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&mut [7.0]), Some(7.0));
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [1.0, f64::NAN]), None);
    }

    #[test]
    fn median_contact_gap_ignores_bonds_out_of_contact() {
        let bonds = [
            (0.001, true),
            (0.05, false),
            (0.003, true),
            (0.2, false),
            (0.01, true),
        ];
        assert_eq!(median_contact_gap(bonds), Some(0.003));
        assert_eq!(median_contact_gap([(0.05, false)]), None);
    }

    #[test]
    fn upward_crossing_is_log_log_between_the_bracketing_points() {
        // y = (x/200)^2 sampled at 100 and 400 crosses 1 at exactly 200.
        let pts = [(50.0, 0.0625), (100.0, 0.25), (400.0, 4.0), (1000.0, 25.0)];
        let x = upward_crossing(&pts, 1.0).unwrap();
        assert!((x - 200.0).abs() < 1e-9, "{x}");
        // geometric mean when the level is the geometric mean of the values
        let x = upward_crossing(&[(100.0, 0.5), (1000.0, 2.0)], 1.0).unwrap();
        assert!((x - (100.0f64 * 1000.0).sqrt()).abs() < 1e-9, "{x}");
        // starts above, never reaches, non-positive values
        assert_eq!(upward_crossing(&[(100.0, 1.5), (1000.0, 2.0)], 1.0), None);
        assert_eq!(upward_crossing(&[(100.0, 0.1), (1000.0, 0.9)], 1.0), None);
        assert_eq!(upward_crossing(&[(100.0, 0.0), (1000.0, 2.0)], 1.0), None);
    }

    #[test]
    fn downward_crossing_finds_the_return_below_the_level() {
        let pts = [(100.0, 0.5), (1000.0, 4.0), (1e4, 0.25)];
        // from 4 at 1e3 to 0.25 at 1e4: ln y falls by ln 16 per decade, reaches 1 halfway
        let x = downward_crossing(&pts, 1.0).unwrap();
        assert!((x - 1e3 * 10f64.sqrt()).abs() < 1e-6, "{x}");
        assert_eq!(downward_crossing(&[(100.0, 0.5), (1000.0, 4.0)], 1.0), None);
    }

    #[test]
    fn parameter_for_a_target_response_in_either_direction() {
        // crossing Pe grows with k as k^(1/2): 100 at k = 1e4, 1000 at k = 1e6
        let pts = [(1e4, 100.0), (1e6, 1000.0)];
        let k = interpolate_log_log(&pts, 200.0).unwrap();
        let expected = 1e4 * 100f64.powf(2f64.ln() / 10f64.ln());
        assert!((k - expected).abs() < 1e-6 * expected, "{k} vs {expected}");
        // decreasing response
        let pts = [(3e4, 400.0), (1e5, 250.0), (3e5, 150.0)];
        let k = interpolate_log_log(&pts, 200.0).unwrap();
        let t = (200f64.ln() - 250f64.ln()) / (150f64.ln() - 250f64.ln());
        let expected = (1e5f64.ln() + t * (3e5f64.ln() - 1e5f64.ln())).exp();
        assert!((k - expected).abs() < 1e-9 * expected);
        assert_eq!(interpolate_log_log(&pts, 1000.0), None);
    }

    #[test]
    fn parameter_on_a_linear_axis() {
        // r = 100·e^(−p ln 10) = 100, 1, 0.01 at p = 0, 2, 4: r = 1 at p = 2, r = 0.1 at p = 3
        let pts = [(0.0, 100.0), (2.0, 1.0), (4.0, 0.01)];
        assert!((interpolate_lin_log(&pts, 1.0).unwrap() - 2.0).abs() < 1e-12);
        assert!((interpolate_lin_log(&pts, 0.1).unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(interpolate_lin_log(&pts, 1000.0), None);
    }
}
