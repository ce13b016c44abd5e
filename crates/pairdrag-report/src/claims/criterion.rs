//! The claims file's criteria: a kind with its parameters ([`Criterion`], `kind = "…"` beside
//! a claim), and the tests of single estimates its checks apply ([`Test`], `test = "…"`).
//! [`Criterion::evaluate`] hands each kind to its function in [`super::engine`].

use serde::Deserialize;

pub use super::check::{Check, ClassWeight, NamedMap, Show, SqMapName, Test};
use super::engine::{self, Outcome, TwoExpBounds};
use super::Point;

/// A criterion kind with its parameters (`kind = "…"` in a claims file).
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Criterion {
    /// `max_over_min`: [`engine::max_over_min`].
    MaxOverMin {
        key: String,
        pes: Vec<f64>,
        max: f64,
    },
    /// `largest_drop`: [`engine::largest_drop`].
    LargestDrop {
        key: String,
        from: f64,
        to: f64,
        sigmas: f64,
    },
    /// `rises`: [`engine::rises`].
    Rises {
        key: String,
        pes: Vec<f64>,
        sigmas: f64,
    },
    /// `slope_falls`: [`engine::slope_falls`].
    SlopeFalls {
        key: String,
        pes: [f64; 3],
        ranges: [String; 2],
    },
    /// `crosses`: [`engine::crosses`].
    Crosses {
        key: String,
        below: Vec<f64>,
        above: Vec<f64>,
        level: f64,
        sigmas: f64,
    },
    /// `at_pe`: [`engine::at_pe`].
    AtPe { pe: f64, checks: Vec<Check> },
    /// `each_pe`: [`engine::each_pe`].
    EachPe {
        pes: Vec<f64>,
        checks: Vec<Check>,
        #[serde(default = "default_join")]
        join: String,
        #[serde(default)]
        show: Show,
    },
    /// `share_above`: [`engine::share_above`].
    ShareAbove {
        pes: Vec<f64>,
        part: String,
        total: String,
        min: f64,
        label: String,
    },
    /// `magnitude_rises`: [`engine::magnitude_rises`].
    MagnitudeRises { key: String, pes: Vec<f64> },
    /// `single_exponential`: [`engine::single_exponential`].
    SingleExponential {
        pe: f64,
        prefix: String,
        classes: Vec<ClassWeight>,
        scale_ratio: f64,
    },
    /// `two_exponentials`: [`engine::two_exponentials`].
    TwoExponentials {
        pes: Vec<f64>,
        prefix: String,
        classes: Vec<String>,
        min_delta_aic: f64,
        minor_weight: f64,
        scale_ratio: f64,
        contact_share: [f64; 2],
    },
    /// `table1_signs`: [`engine::table1_signs`].
    Table1Signs,
    /// `table1_fabric`: [`engine::table1_fabric`].
    Table1Fabric { tol: f64 },
    /// `low_q_peak`: [`engine::low_q_peak`].
    LowQPeak {
        pe: f64,
        maps: Vec<NamedMap>,
        disc: f64,
        max_angle_degrees: f64,
        min_over_median: f64,
    },
    /// `across_sizes`: [`engine::across_sizes`].
    AcrossSizes {
        sizes: [u64; 2],
        keys: Vec<String>,
        sigmas: f64,
    },
    /// `across_grid`: [`engine::across_grid`].
    AcrossGrid {
        grid_key: String,
        base: String,
        others: Vec<String>,
        label_prefix: String,
        keys: Vec<String>,
        sigmas: f64,
    },
    /// `weak_thickening`: [`engine::weak_thickening`].
    WeakThickening {
        key: String,
        pes: [f64; 2],
        max_ratio: f64,
    },
}

fn default_join() -> String {
    " / ".into()
}

impl Criterion {
    /// Judges the criterion on `pts`, the points of the claim's campaign; `main` are those
    /// of the analysis being reported (the same unless the claim reads another campaign).
    pub fn evaluate(&self, pts: &[Point], main: &[Point]) -> Outcome {
        use Criterion::*;
        match self {
            MaxOverMin { key, pes, max } => engine::max_over_min(pts, key, pes, *max),
            LargestDrop {
                key,
                from,
                to,
                sigmas,
            } => engine::largest_drop(pts, key, *from, *to, *sigmas),
            Rises { key, pes, sigmas } => engine::rises(pts, key, pes, *sigmas),
            SlopeFalls { key, pes, ranges } => engine::slope_falls(pts, key, pes, ranges),
            Crosses {
                key,
                below,
                above,
                level,
                sigmas,
            } => engine::crosses(pts, key, below, above, *level, *sigmas),
            AtPe { pe, checks } => engine::at_pe(pts, *pe, checks),
            EachPe {
                pes,
                checks,
                join,
                show,
            } => engine::each_pe(pts, pes, checks, join, *show),
            ShareAbove {
                pes,
                part,
                total,
                min,
                label,
            } => engine::share_above(pts, pes, part, total, *min, label),
            MagnitudeRises { key, pes } => engine::magnitude_rises(pts, key, pes),
            SingleExponential {
                pe,
                prefix,
                classes,
                scale_ratio,
            } => engine::single_exponential(pts, *pe, prefix, classes, *scale_ratio),
            TwoExponentials {
                pes,
                prefix,
                classes,
                min_delta_aic,
                minor_weight,
                scale_ratio,
                contact_share,
            } => engine::two_exponentials(
                pts,
                pes,
                prefix,
                classes,
                TwoExpBounds {
                    min_delta_aic: *min_delta_aic,
                    minor_weight: *minor_weight,
                    scale_ratio: *scale_ratio,
                    contact_share: *contact_share,
                },
            ),
            Table1Signs => engine::table1_signs(pts),
            Table1Fabric { tol } => engine::table1_fabric(pts, *tol),
            LowQPeak {
                pe,
                maps,
                disc,
                max_angle_degrees,
                min_over_median,
            } => engine::low_q_peak(pts, *pe, maps, *disc, *max_angle_degrees, *min_over_median),
            AcrossSizes {
                sizes,
                keys,
                sigmas,
            } => engine::across_sizes(pts, *sizes, keys, *sigmas),
            AcrossGrid {
                grid_key,
                base,
                others,
                label_prefix,
                keys,
                sigmas,
            } => engine::across_grid(pts, grid_key, base, others, label_prefix, keys, *sigmas),
            WeakThickening {
                key,
                pes,
                max_ratio,
            } => engine::weak_thickening(pts, main, key, pes, *max_ratio),
        }
    }
}
