//! Reading back the measurement types of `pairdrag-analysis` that analysis.json holds (force
//! fits, gyration scaling, S(q) points): that crate writes them but does not read them, so
//! their shapes are mirrored here (serde's remote derive). A field that JSON writes as null
//! for NaN or ±∞ (an error of a fit that did not converge, an overflowing amplitude) reads
//! back as NaN, which writes as null again.

use pairdrag_analysis::clusters::{GyrationBin, GyrationScaling, PowerLaw};
use pairdrag_analysis::fit::{ExpFit, TwoExpFit};
use pairdrag_analysis::structure::SqPoint;
use serde::{Deserialize, Deserializer};

/// A JSON number, or null (what serde_json writes for NaN and ±∞) as NaN.
pub(crate) fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[derive(Deserialize)]
#[serde(remote = "ExpFit")]
pub struct ExpFitDef {
    #[serde(deserialize_with = "null_as_nan")]
    pub f_cut: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub scale: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub scale_err: f64,
    pub n: u64,
    #[serde(deserialize_with = "null_as_nan")]
    pub log_likelihood: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub aic: f64,
}

#[derive(Deserialize)]
#[serde(remote = "TwoExpFit")]
pub struct TwoExpFitDef {
    #[serde(deserialize_with = "null_as_nan")]
    pub f_min: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub bin_width: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub weight1: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub weight1_err: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub f1: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub f1_err: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub f2: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub f2_err: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub amplitude1: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub amplitude2: f64,
    pub n: u64,
    #[serde(deserialize_with = "null_as_nan")]
    pub log_likelihood: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub aic: f64,
    #[serde(with = "ExpFitDef")]
    pub single: ExpFit,
    #[serde(deserialize_with = "null_as_nan")]
    pub delta_aic: f64,
    pub converged: bool,
}

#[derive(Deserialize)]
#[serde(remote = "PowerLaw")]
pub struct PowerLawDef {
    #[serde(deserialize_with = "null_as_nan")]
    pub exponent: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub exponent_err: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub prefactor: f64,
    pub points: usize,
}

#[derive(Deserialize)]
#[serde(remote = "GyrationBin")]
pub struct GyrationBinDef {
    #[serde(deserialize_with = "null_as_nan")]
    pub m_mean: f64,
    pub clusters: u64,
    pub lambda: [f64; 3],
    pub radius: [f64; 3],
}

#[derive(Deserialize)]
#[serde(remote = "GyrationScaling")]
pub struct GyrationScalingDef {
    #[serde(deserialize_with = "vec_gyration_bin")]
    pub bins: Vec<GyrationBin>,
    #[serde(deserialize_with = "power_law_fits")]
    pub fits: [Option<PowerLaw>; 3],
}

#[derive(Deserialize)]
#[serde(remote = "SqPoint")]
pub struct SqPointDef {
    #[serde(deserialize_with = "null_as_nan")]
    pub qx: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub qy: f64,
    #[serde(deserialize_with = "null_as_nan")]
    pub s: f64,
    pub count: u64,
}

// One-field wrappers, to read `Option`s, `Vec`s and arrays of the mirrored types.
#[derive(Deserialize)]
struct ExpFitDe(#[serde(with = "ExpFitDef")] ExpFit);
#[derive(Deserialize)]
struct TwoExpFitDe(#[serde(with = "TwoExpFitDef")] TwoExpFit);
#[derive(Deserialize)]
struct PowerLawDe(#[serde(with = "PowerLawDef")] PowerLaw);
#[derive(Deserialize)]
struct GyrationBinDe(#[serde(with = "GyrationBinDef")] GyrationBin);
#[derive(Deserialize)]
struct SqPointDe(#[serde(with = "SqPointDef")] SqPoint);

pub fn option_exp_fit<'de, D: Deserializer<'de>>(d: D) -> Result<Option<ExpFit>, D::Error> {
    Ok(Option::<ExpFitDe>::deserialize(d)?.map(|w| w.0))
}

pub fn option_two_exp_fit<'de, D: Deserializer<'de>>(d: D) -> Result<Option<TwoExpFit>, D::Error> {
    Ok(Option::<TwoExpFitDe>::deserialize(d)?.map(|w| w.0))
}

pub fn option_sq_point<'de, D: Deserializer<'de>>(d: D) -> Result<Option<SqPoint>, D::Error> {
    Ok(Option::<SqPointDe>::deserialize(d)?.map(|w| w.0))
}

pub fn vec_sq_point<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<SqPoint>, D::Error> {
    let v = Vec::<SqPointDe>::deserialize(d)?;
    Ok(v.into_iter().map(|w| w.0).collect())
}

fn vec_gyration_bin<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<GyrationBin>, D::Error> {
    let v = Vec::<GyrationBinDe>::deserialize(d)?;
    Ok(v.into_iter().map(|w| w.0).collect())
}

fn power_law_fits<'de, D: Deserializer<'de>>(d: D) -> Result<[Option<PowerLaw>; 3], D::Error> {
    let [a, b, c] = <[Option<PowerLawDe>; 3]>::deserialize(d)?;
    Ok([a.map(|w| w.0), b.map(|w| w.0), c.map(|w| w.0)])
}
