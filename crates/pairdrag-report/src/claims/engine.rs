//! The criterion kinds, one function each (their parameters and the file format are in
//! [`super::criterion`]). Each takes the points of the campaign a claim reads and returns
//! what we measured, in words, and whether it meets the criterion, or `None` when a point or
//! scalar it needs is missing (not measured).

use std::f64::consts::PI;

use super::check::{Check, ClassWeight, NamedMap, Show, SqMapName};
use super::{at, combined, list, num, values, Est, Point};
use crate::report::{table1_subset, PAPER_TABLE1};

/// What we measured, in words, and whether it meets the criterion.
pub type Outcome = Option<(String, bool)>;

/// The scalar `key` at every Pe of `pes`, largest over smallest at most `max` (and the
/// smallest positive): "roughly flat".
pub fn max_over_min(pts: &[Point], key: &str, pes: &[f64], max: f64) -> Outcome {
    let v = values(pts, pes, key)?;
    let hi = v.iter().map(|e| e.mean).fold(f64::MIN, f64::max);
    let lo = v.iter().map(|e| e.mean).fold(f64::MAX, f64::min);
    Some((
        format!("{} (ratio {})", list(pes, &v), num(hi / lo)),
        lo > 0.0 && hi / lo <= max,
    ))
}

/// Over all the campaign's Pe (consecutive pairs), the scalar falls most from Pe `from` to
/// the next Pe, `to`, and by more than `sigmas` combined σ.
pub fn largest_drop(pts: &[Point], key: &str, from: f64, to: f64, sigmas: f64) -> Outcome {
    let mut grid: Vec<f64> = pts.iter().map(|p| p.pe).collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let v = values(pts, &grid, key)?;
    let i = grid.iter().position(|&p| p == from)?;
    let j = grid.iter().position(|&p| p == to)?;
    (j == i + 1).then_some(())?;
    let drops: Vec<f64> = v.windows(2).map(|w| w[0].mean - w[1].mean).collect();
    let biggest = drops.iter().cloned().fold(f64::MIN, f64::max);
    let d = drops[i];
    Some((
        list(&grid, &v),
        d == biggest && d > sigmas * combined(v[i], v[j]),
    ))
}

/// The scalar increases strictly along `pes`, and from the first to the last by more than
/// `sigmas` combined σ.
pub fn rises(pts: &[Point], key: &str, pes: &[f64], sigmas: f64) -> Outcome {
    let v = values(pts, pes, key)?;
    let (first, last) = (*v.first()?, *v.last()?);
    Some((
        list(pes, &v),
        v.windows(2).all(|w| w[0].mean < w[1].mean)
            && last.mean - first.mean > sigmas * combined(first, last),
    ))
}

/// The log–log slope of the scalar over the second Pe range (pes 1 → 2) is below the slope
/// over the first (pes 0 → 1); `ranges` name the two ranges in the text.
pub fn slope_falls(pts: &[Point], key: &str, pes: &[f64; 3], ranges: &[String; 2]) -> Outcome {
    let v = values(pts, pes, key)?;
    let s_low = (v[1].mean / v[0].mean).ln() / (pes[1] / pes[0]).ln();
    let s_high = (v[2].mean / v[1].mean).ln() / (pes[2] / pes[1]).ln();
    Some((
        format!(
            "slopes {} ({}), {} ({})",
            num(s_low),
            ranges[0],
            num(s_high),
            ranges[1]
        ),
        s_high < s_low,
    ))
}

/// The scalar is below `level` at every Pe of `below` and above it at every Pe of `above`,
/// each by `sigmas` σ.
pub fn crosses(
    pts: &[Point],
    key: &str,
    below: &[f64],
    above: &[f64],
    level: f64,
    sigmas: f64,
) -> Outcome {
    let pes: Vec<f64> = below.iter().chain(above).copied().collect();
    let v = values(pts, &pes, key)?;
    let (lo, hi) = v.split_at(below.len());
    Some((
        list(&pes, &v),
        lo.iter().all(|e| e.mean + sigmas * e.err < level)
            && hi.iter().all(|e| e.mean - sigmas * e.err > level),
    ))
}

/// Every check at the point at Pe `pe`; shown as `label estimate, …`.
pub fn at_pe(pts: &[Point], pe: f64, checks: &[Check]) -> Outcome {
    let p = at(pts, pe)?;
    let v: Vec<Est> = checks
        .iter()
        .map(|c| p.get(&c.key))
        .collect::<Option<_>>()?;
    let text = checks
        .iter()
        .zip(&v)
        .map(|(c, e)| match &c.label {
            Some(l) => format!("{l} {}", e.text()),
            None => e.text(),
        })
        .collect::<Vec<_>>()
        .join(", ");
    let ok = checks.iter().zip(&v).all(|(c, e)| c.test.passes(*e, 0, p));
    Some((text, ok))
}

/// Every check at every Pe of `pes`; shown as `Pe: estimate{join}estimate; …`.
pub fn each_pe(pts: &[Point], pes: &[f64], checks: &[Check], join: &str, show: Show) -> Outcome {
    let rows: Vec<(&Point, Vec<Est>)> = pes
        .iter()
        .map(|&pe| {
            let p = at(pts, pe)?;
            let v = checks
                .iter()
                .map(|c| p.get(&c.key))
                .collect::<Option<Vec<_>>>()?;
            Some((p, v))
        })
        .collect::<Option<_>>()?;
    let shown = |e: &Est| match show {
        Show::Text => e.text(),
        Show::Mean => num(e.mean),
    };
    let text = pes
        .iter()
        .zip(&rows)
        .map(|(pe, (_, v))| {
            let v: Vec<String> = v.iter().map(shown).collect();
            format!("{}: {}", num(*pe), v.join(join))
        })
        .collect::<Vec<_>>()
        .join("; ");
    let ok = rows
        .iter()
        .enumerate()
        .all(|(i, (p, v))| checks.iter().zip(v).all(|(c, e)| c.test.passes(*e, i, p)));
    Some((text, ok))
}

/// The part `part` of the scalar `total` is more than `min` of it at every Pe (the ratio of
/// the means).
pub fn share_above(
    pts: &[Point],
    pes: &[f64],
    part: &str,
    total: &str,
    min: f64,
    label: &str,
) -> Outcome {
    let tot = values(pts, pes, total)?;
    let parts = values(pts, pes, part)?;
    let shares: Vec<f64> = parts
        .iter()
        .zip(&tot)
        .map(|(c, t)| c.mean / t.mean)
        .collect();
    let text = pes
        .iter()
        .zip(&shares)
        .map(|(p, s)| format!("{}: {}", num(*p), num(*s)))
        .collect::<Vec<_>>()
        .join("; ");
    Some((format!("{label} {text}"), shares.iter().all(|&s| s > min)))
}

/// |scalar| increases strictly along `pes`.
pub fn magnitude_rises(pts: &[Point], key: &str, pes: &[f64]) -> Outcome {
    let v = values(pts, pes, key)?;
    Some((
        list(pes, &v),
        v.windows(2).all(|w| w[0].mean.abs() < w[1].mean.abs()),
    ))
}

/// (minor weight, f₂/f₁, ΔAIC) of a class's two-exponential fit, from the scalars
/// `{prefix}.{class}.weight1`, `.f1`, `.f2`, `.delta_aic`.
fn two_exp(p: &Point, prefix: &str, class: &str) -> Option<(f64, f64, f64)> {
    let k = |what: &str| p.get(&format!("{prefix}.{class}.{what}")).map(|e| e.mean);
    let w = k("weight1")?;
    let (f1, f2) = (k("f1")?, k("f2")?);
    Some((w.min(1.0 - w), f2.max(f1) / f2.min(f1), k("delta_aic")?))
}

/// The fit is one exponential: its minor component weighs less than `weight`, or its two
/// scales are within a factor `ratio`.
fn one_exponential((minor, r, _): (f64, f64, f64), weight: f64, ratio: f64) -> bool {
    minor < weight || r < ratio
}

/// At Pe `pe`, each class's force distribution is one exponential: the two-exponential fit's
/// minor component weighs less than the class's `minor_weight`, or its scales f₂/f₁ are
/// within `scale_ratio`. (ΔAIC grows with the number of bonds, so it cannot say "one".)
pub fn single_exponential(
    pts: &[Point],
    pe: f64,
    prefix: &str,
    classes: &[ClassWeight],
    scale_ratio: f64,
) -> Outcome {
    let p = at(pts, pe)?;
    let fits: Vec<(f64, f64, f64)> = classes
        .iter()
        .map(|c| two_exp(p, prefix, &c.class))
        .collect::<Option<_>>()?;
    let text = classes
        .iter()
        .zip(&fits)
        .enumerate()
        .map(|(i, (c, f))| {
            let what = if i == 0 { "minor weight " } else { "" };
            let ratio = if i == 0 { "f₂/f₁ " } else { "" };
            format!("{}: {what}{}, {ratio}{}", c.class, num(f.0), num(f.1))
        })
        .collect::<Vec<_>>()
        .join("; ");
    let ok = classes
        .iter()
        .zip(&fits)
        .all(|(c, f)| one_exponential(*f, c.minor_weight, scale_ratio));
    Some((text, ok))
}

/// The bounds of [`two_exponentials`].
#[derive(Clone, Copy, Debug)]
pub struct TwoExpBounds {
    pub min_delta_aic: f64,
    pub minor_weight: f64,
    pub scale_ratio: f64,
    pub contact_share: [f64; 2],
}

/// At every Pe and for every class, two exponentials: ΔAIC above `min_delta_aic`, not one
/// exponential (see [`single_exponential`]), the contact bonds over the high-force
/// component's bonds (`contact_share_of_high_component`) within `contact_share`, and the
/// high component's mean responsibility larger for contacts than for the other bonds.
pub fn two_exponentials(
    pts: &[Point],
    pes: &[f64],
    prefix: &str,
    classes: &[String],
    b: TwoExpBounds,
) -> Outcome {
    let r = pes
        .iter()
        .map(|&pe| {
            let p = at(pts, pe)?;
            let mut ok = true;
            let mut parts = Vec::new();
            for class in classes {
                let fit = two_exp(p, prefix, class)?;
                let k = |what: &str| p.get(&format!("{prefix}.{class}.{what}")).map(|e| e.mean);
                let share = k("contact_share_of_high_component");
                let rc = k("high_responsibility_contact");
                let ro = k("high_responsibility_other");
                let [lo, hi] = b.contact_share;
                ok &= fit.2 > b.min_delta_aic
                    && !one_exponential(fit, b.minor_weight, b.scale_ratio)
                    && share.is_some_and(|s| (lo..=hi).contains(&s))
                    && matches!((rc, ro), (Some(c), Some(o)) if c > o);
                let short: String = class.chars().take(4).collect();
                parts.push(format!(
                    "{} {short}: share {}",
                    num(pe),
                    share.map_or("–".into(), num)
                ));
            }
            Some((parts.join(", "), ok))
        })
        .collect::<Option<Vec<_>>>()?;
    Some((
        r.iter().map(|x| x.0.clone()).collect::<Vec<_>>().join("; "),
        r.iter().all(|x| x.1),
    ))
}

/// A measured row of Table 1: the paper's (Pe, class, N₁/Pe, visco, x, y) and ours (N₁/Pe,
/// visco, x, y).
type Table1Row = ((f64, &'static str, f64, f64, f64, f64), [Est; 4]);

/// The rows of the paper's Table 1 whose four values were measured (the Pe 100 high-force
/// subset can be empty); `None` when none was.
fn table1_rows(pts: &[Point]) -> Option<Vec<Table1Row>> {
    let t1 = |pe: f64, class: &str, what: &str| {
        at(pts, pe)?.get(&format!(
            "table1.{}.lub_class.{class}.{what}",
            table1_subset(pe)
        ))
    };
    let rows: Vec<Table1Row> = PAPER_TABLE1
        .iter()
        .filter_map(|&row| {
            let (pe, class, ..) = row;
            let v = ["n1_over_pe", "visco", "fabric_x", "fabric_y"].map(|w| t1(pe, class, w));
            Some((row, [v[0]?, v[1]?, v[2]?, v[3]?]))
        })
        .collect();
    (!rows.is_empty()).then_some(rows)
}

/// Table 1: in every measured row, N₁/Pe and visco have the paper's signs (a 0 has neither).
pub fn table1_signs(pts: &[Point]) -> Outcome {
    let rows = table1_rows(pts)?;
    let same_sign = |a: f64, b: f64| a * b > 0.0;
    let same = rows
        .iter()
        .map(|((_, _, n1, v, _, _), [on1, ov, _, _])| {
            same_sign(*n1, on1.mean) as usize + same_sign(*v, ov.mean) as usize
        })
        .sum::<usize>();
    let total = 2 * rows.len();
    Some((
        format!(
            "{same}/{total} signs agree ({} of {} rows measured)",
            rows.len(),
            PAPER_TABLE1.len()
        ),
        same == total,
    ))
}

/// Table 1: in every measured row, both components (x, y) of the fabric's principal
/// eigenvector within `tol` of the paper's.
pub fn table1_fabric(pts: &[Point], tol: f64) -> Outcome {
    let rows = table1_rows(pts)?;
    let within = rows
        .iter()
        .filter(|((_, _, _, _, x, y), [_, _, ox, oy])| {
            (ox.mean - x).abs() <= tol && (oy.mean - y).abs() <= tol
        })
        .count();
    let worst = rows
        .iter()
        .map(|((_, _, _, _, x, y), [_, _, ox, oy])| (ox.mean - x).abs().max((oy.mean - y).abs()))
        .fold(0.0, f64::max);
    Some((
        format!(
            "{within}/{} rows within {tol} (largest deviation {})",
            rows.len(),
            num(worst)
        ),
        within == rows.len(),
    ))
}

/// The largest (q_x, q_y, S) of a map on the low-q disc 0 < |q| ≤ disc·2π/d, and the median
/// S over the disc (points with a non-finite value left out).
fn low_q(
    map: &[pairdrag_analysis::structure::SqPoint],
    disc: f64,
) -> Option<((f64, f64, f64), f64)> {
    let mut on_disc: Vec<(f64, f64, f64)> = map
        .iter()
        .map(|m| (m.qx, m.qy, m.s))
        .filter(|&(qx, qy, s)| qx.is_finite() && qy.is_finite() && s.is_finite())
        .filter(|&(qx, qy, _)| {
            let q = qx.hypot(qy);
            q > 0.0 && q <= disc * 2.0 * PI
        })
        .collect();
    let best = *on_disc.iter().max_by(|a, b| a.2.total_cmp(&b.2))?;
    on_disc.sort_by(|a, b| a.2.total_cmp(&b.2));
    Some((best, on_disc[on_disc.len() / 2].2))
}

/// At Pe `pe`, in each map, the largest S on the low-q disc 0 < |q| ≤ disc·2π/d lies within
/// `max_angle_degrees` of the flow axis (x) and is at least `min_over_median` × the median S
/// over the disc.
pub fn low_q_peak(
    pts: &[Point],
    pe: f64,
    maps: &[NamedMap],
    disc: f64,
    max_angle_degrees: f64,
    min_over_median: f64,
) -> Outcome {
    let p = at(pts, pe)?;
    let structure = &p.entry.results.structure;
    let mut ok = true;
    let mut parts = Vec::new();
    for m in maps {
        let map = match m.map {
            SqMapName::Map => &structure.map,
            SqMapName::HighForceMap => &structure.high_force_map,
        };
        let ((qx, qy, s_max), median) = low_q(map, disc)?;
        let along_x = qy.abs() <= max_angle_degrees.to_radians().tan() * qx.abs();
        ok &= along_x && s_max >= min_over_median * median;
        parts.push(format!(
            "{}: max {} at (q_x, q_y) = ({}, {}), median {}",
            m.name,
            num(s_max),
            num(qx),
            num(qy),
            num(median)
        ));
    }
    Some((parts.join("; "), ok))
}

/// At every Pe where both sizes N = `sizes` have a point, each scalar of `keys` agrees
/// between them within `sigmas` combined σ. A Pe with only one size finished is listed, not
/// judged; with no Pe having both, not measured.
pub fn across_sizes(pts: &[Point], sizes: [u64; 2], keys: &[String], sigmas: f64) -> Outcome {
    let mut pes: Vec<f64> = pts.iter().map(|p| p.pe).collect();
    pes.sort_by(f64::total_cmp);
    pes.dedup();
    let mut parts = Vec::new();
    let mut unfinished = Vec::new();
    let mut ok = true;
    for pe in pes {
        let find = |n| pts.iter().find(|p| p.pe == pe && p.n == n);
        let (Some(small), Some(big)) = (find(sizes[0]), find(sizes[1])) else {
            unfinished.push(num(pe));
            continue;
        };
        for key in keys {
            let (s, l) = (small.get(key)?, big.get(key)?);
            ok &= (s.mean - l.mean).abs() <= sigmas * combined(s, l);
            parts.push(format!(
                "Pe {} {key}: {} vs {}",
                num(pe),
                s.text(),
                l.text()
            ));
        }
    }
    if parts.is_empty() {
        return None;
    }
    if !unfinished.is_empty() {
        parts.push(format!(
            "Pe {}: N = {} or {} not finished",
            unfinished.join(", "),
            sizes[0],
            sizes[1]
        ));
    }
    Some((parts.join("; "), ok))
}

/// The points whose grid key `grid_key` is each of `others` agree with the one where it is
/// `base`, in each scalar of `keys`, within `sigmas` combined σ; shown as
/// `{label_prefix}{value} {key}: ours vs base`.
pub fn across_grid(
    pts: &[Point],
    grid_key: &str,
    base: &str,
    others: &[String],
    label_prefix: &str,
    keys: &[String],
    sigmas: f64,
) -> Outcome {
    let by = |s: &str| {
        pts.iter()
            .find(|p| p.grid.get(grid_key).map(String::as_str) == Some(s))
    };
    let reference = by(base)?;
    let mut parts = Vec::new();
    let mut ok = true;
    for s in others {
        let p = by(s)?;
        for key in keys {
            let (x, y) = (p.get(key)?, reference.get(key)?);
            ok &= (x.mean - y.mean).abs() <= sigmas * combined(x, y);
            parts.push(format!(
                "{label_prefix}{s} {key}: {} vs {}",
                x.text(),
                y.text()
            ));
        }
    }
    Some((parts.join("; "), ok))
}

/// The scalar's ratio between the two Pe of `pes` (last over first) is below `max_ratio`,
/// and below the same ratio of the main analysis where it has both.
pub fn weak_thickening(
    pts: &[Point],
    main: &[Point],
    key: &str,
    pes: &[f64; 2],
    max_ratio: f64,
) -> Outcome {
    let v = values(pts, pes, key)?;
    let ratio = v[1].mean / v[0].mean;
    let reference = values(main, pes, key).map(|c| c[1].mean / c[0].mean);
    Some((
        format!(
            "{} (ratio {}; coated ratio {})",
            list(pes, &v),
            num(ratio),
            reference.map_or("–".into(), num)
        ),
        ratio < max_ratio && reference.is_none_or(|c| ratio < c),
    ))
}

#[cfg(test)]
mod tests;
