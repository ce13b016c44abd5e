//! The parameter types that the criterion kinds share: a check of one scalar and its test,
//! how an estimate is shown, a class weight and a named S(q) map. Both the claims file's
//! `Criterion` (`criterion.rs`) and the kinds' functions (`engine.rs`) use them.

use serde::Deserialize;

use super::{Est, Point};

/// A test of one estimate (`test = "…"` in a check).
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "test", rename_all = "snake_case")]
pub enum Test {
    /// min ≤ mean ≤ max.
    In { min: f64, max: f64 },
    /// mean ≥ min.
    AtLeast { min: f64 },
    /// mean − sigmas·σ > value.
    Above {
        value: f64,
        #[serde(default)]
        sigmas: f64,
    },
    /// mean + sigmas·σ < value.
    Below {
        value: f64,
        #[serde(default)]
        sigmas: f64,
    },
    /// [mean − sigmas·σ, mean + sigmas·σ] reaches into [min, max].
    Overlaps { min: f64, max: f64, sigmas: f64 },
    /// |mean − value| ≤ tol.
    Near { value: f64, tol: f64 },
    /// |mean − values\[i\]| ≤ tol at the i-th Pe of the claim.
    NearEach { values: Vec<f64>, tol: f64 },
    /// mean > the mean of the scalar `other` at the same point (false when it is missing).
    AboveKey { other: String },
}

impl Test {
    /// Applies the test to `e`, the estimate at the `i`-th Pe of the claim, point `p`.
    pub fn passes(&self, e: Est, i: usize, p: &Point) -> bool {
        match self {
            Test::In { min, max } => (*min..=*max).contains(&e.mean),
            Test::AtLeast { min } => e.mean >= *min,
            Test::Above { value, sigmas } => e.mean - sigmas * e.err > *value,
            Test::Below { value, sigmas } => e.mean + sigmas * e.err < *value,
            Test::Overlaps { min, max, sigmas } => {
                e.mean + sigmas * e.err >= *min && e.mean - sigmas * e.err <= *max
            }
            Test::Near { value, tol } => (e.mean - value).abs() <= *tol,
            Test::NearEach { values, tol } => {
                values.get(i).is_some_and(|v| (e.mean - v).abs() <= *tol)
            }
            Test::AboveKey { other } => p.get(other).is_some_and(|o| e.mean > o.mean),
        }
    }
}

/// One scalar of a point and its test.
#[derive(Clone, Debug, Deserialize)]
pub struct Check {
    pub key: String,
    /// Shown before the estimate (`Z_c 5.7 ± 0.02`).
    #[serde(default)]
    pub label: Option<String>,
    #[serde(flatten)]
    pub test: Test,
}

/// How [`super::engine::each_pe`] shows an estimate.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Show {
    /// mean ± σ.
    #[default]
    Text,
    /// The mean alone.
    Mean,
}

/// A class and the largest weight of the minor exponential that still counts as one.
#[derive(Clone, Debug, Deserialize)]
pub struct ClassWeight {
    pub class: String,
    pub minor_weight: f64,
}

/// Which S(q) map of a point's `structure` ([`crate::results::SqResults`]).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SqMapName {
    Map,
    HighForceMap,
}

/// An S(q) map and its name in the text.
#[derive(Clone, Debug, Deserialize)]
pub struct NamedMap {
    pub name: String,
    pub map: SqMapName,
}
