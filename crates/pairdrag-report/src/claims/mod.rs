//! The paper's claims (docs/model.md §9.2, items 1–12) side by side with ours: the paper's
//! value, ours with its standard error, and a verdict by a criterion fixed before the
//! production numbers were seen (ARCHITECTURE.md "Claims"). The reasons for a disagreement
//! are a scientist's reading of the numbers, so they come from a notes file (`--notes`),
//! keyed by the claim id; a disagreement without a note says so.
//!
//! The claims are data: `claims/melrose2000.toml` beside this crate's sources (compiled in)
//! lists each claim's id, text, the paper's value, the campaign it reads and its criterion, a
//! kind with parameters ([`criterion`]). [`engine`] holds the kinds, one small function each;
//! a new claim or a second paper is a new entry or a new file.
//!
//! Inputs are analyses: the main campaign (the paper's grid, `campaigns/melrose2000.toml`)
//! and, by campaign name, `size-convergence`, `dt-check`, `hard-sphere-control` and
//! `shear-modes` (`--with DIR`).
//!
//! A point is picked by its Pe (and N or a grid key where it matters); every estimate is the
//! point's replica mean ± standard error. "Combined σ" of a difference is √(σ₁² + σ₂²).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::analysis::{Analysis, PointEntry};
use crate::AnalyzeError;

mod check;
pub mod criterion;
pub mod engine;
mod render;

pub use criterion::{Criterion, Test};
pub use render::{render, render_campaigns, Notes};

/// The claims of Melrose's paper (`claims/melrose2000.toml`).
pub const MELROSE2000: &str = include_str!("../../claims/melrose2000.toml");

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Verdict {
    Agree,
    Disagree,
    /// The points it needs are not (yet) in the analyses.
    NotMeasured,
}

/// One claim judged: what claims.json holds and the report's table shows.
#[derive(Clone, Debug, Serialize)]
pub struct Claim {
    /// Stable id: the §9.2 item and a letter (`5b`).
    pub id: String,
    pub claim: String,
    pub paper: String,
    pub ours: String,
    /// The test applied, in words.
    pub criterion: String,
    pub verdict: Verdict,
}

/// One claim of a claims file, before it is judged.
#[derive(Clone, Debug, Deserialize)]
pub struct ClaimSpec {
    pub id: String,
    /// The paper's statement.
    pub claim: String,
    /// The paper's value.
    pub paper: String,
    /// The test applied, in words.
    pub criterion: String,
    /// The analysis it reads, by campaign name; `None`: the analysis being reported.
    #[serde(default)]
    pub campaign: Option<String>,
    /// The criterion kind and its parameters.
    #[serde(flatten)]
    pub rule: Criterion,
}

/// A claims file: one paper's claims in order.
#[derive(Clone, Debug, Deserialize)]
pub struct ClaimSet {
    /// The paper, in words.
    pub paper: String,
    #[serde(rename = "claim")]
    pub claims: Vec<ClaimSpec>,
}

impl ClaimSet {
    /// Reads a claims file (TOML).
    pub fn parse(text: &str) -> Result<ClaimSet, AnalyzeError> {
        toml::from_str(text).map_err(|e| AnalyzeError::analysis(format!("claims file: {e}")))
    }

    /// The claims of Melrose's paper.
    pub fn melrose2000() -> Result<ClaimSet, AnalyzeError> {
        ClaimSet::parse(MELROSE2000)
    }

    /// Judges every claim on the main analysis and the extra ones (matched by campaign name;
    /// a claim whose campaign is not among them is not measured).
    pub fn evaluate(&self, main: &Analysis, extra: &[Analysis]) -> Vec<Claim> {
        let main_pts = points(main);
        self.claims
            .iter()
            .map(|spec| {
                let result = match &spec.campaign {
                    None => spec.rule.evaluate(&main_pts, &main_pts),
                    Some(name) => extra
                        .iter()
                        .find(|a| a.campaign.as_deref() == Some(name.as_str()))
                        .and_then(|a| spec.rule.evaluate(&points(a), &main_pts)),
                };
                let (ours, verdict) = match result {
                    Some((ours, true)) => (ours, Verdict::Agree),
                    Some((ours, false)) => (ours, Verdict::Disagree),
                    None => ("–".into(), Verdict::NotMeasured),
                };
                Claim {
                    id: spec.id.clone(),
                    claim: spec.claim.clone(),
                    paper: spec.paper.clone(),
                    ours,
                    criterion: spec.criterion.clone(),
                    verdict,
                }
            })
            .collect()
    }
}

/// An estimate as the claims read it: a finite mean, and its standard error (0 when there is
/// none or it is not finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Est {
    pub mean: f64,
    pub err: f64,
}

impl Est {
    /// `mean ± err`, or the mean alone without a (positive, finite) error.
    pub fn text(&self) -> String {
        if self.err > 0.0 && self.err.is_finite() {
            format!("{} ± {}", num(self.mean), num(self.err))
        } else {
            num(self.mean)
        }
    }
}

/// A number to about three significant digits (scientific outside 10⁻³ … 10⁵).
pub fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}")
    } else if a >= 100.0 {
        format!("{x:.0}")
    } else if a >= 10.0 {
        format!("{x:.1}")
    } else if a >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

/// One grid point of an analysis: its Pe, N, grid keys and results.
pub struct Point<'a> {
    pub pe: f64,
    pub n: u64,
    pub grid: BTreeMap<String, String>,
    pub entry: &'a PointEntry,
}

impl Point<'_> {
    /// The scalar `key` (a key of `results.scalars`), when its mean is finite.
    pub fn get(&self, key: &str) -> Option<Est> {
        let e = self.entry.results.scalars.get(key)?;
        let err = e.err.filter(|x| x.is_finite()).unwrap_or(0.0);
        e.mean.is_finite().then_some(Est { mean: e.mean, err })
    }
}

/// The points of an analysis, sorted by (N, Pe).
pub fn points(analysis: &Analysis) -> Vec<Point<'_>> {
    let mut v: Vec<Point> = analysis
        .points
        .iter()
        .map(|p| Point {
            pe: p.pe,
            n: p.n as u64,
            grid: p.grid_point.iter().cloned().collect(),
            entry: p,
        })
        .collect();
    v.sort_by(|a, b| a.n.cmp(&b.n).then(a.pe.total_cmp(&b.pe)));
    v
}

/// The point at Pe (relative 1e-9) among `pts`; with several N, the largest.
pub fn at<'a, 'b>(pts: &'b [Point<'a>], pe: f64) -> Option<&'b Point<'a>> {
    pts.iter()
        .filter(|p| (p.pe - pe).abs() <= 1e-9 * pe)
        .max_by_key(|p| p.n)
}

/// The scalar `key` at each Pe of `pes`; `None` when one is missing.
pub fn values(pts: &[Point], pes: &[f64], key: &str) -> Option<Vec<Est>> {
    pes.iter().map(|&pe| at(pts, pe)?.get(key)).collect()
}

/// `Pe: estimate; …`.
pub fn list(pes: &[f64], vals: &[Est]) -> String {
    pes.iter()
        .zip(vals)
        .map(|(pe, v)| format!("{}: {}", num(*pe), v.text()))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The combined σ of a difference, √(σ₁² + σ₂²).
pub fn combined(a: Est, b: Est) -> f64 {
    (a.err * a.err + b.err * b.err).sqrt()
}

#[cfg(test)]
mod tests;
