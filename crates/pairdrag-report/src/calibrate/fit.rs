//! The calibration's data, and steps 3–4 on measured points (pure: no files).

use std::collections::BTreeMap;
use std::path::PathBuf;

use pairdrag_analysis::criterion::{
    downward_crossing, interpolate_lin_log, interpolate_log_log, log_fraction, log_lerp,
    upward_crossing,
};
use pairdrag_core::config::{CoatedLaw, ModelConfig, PermeabilityFloor, SpringExponent, Stiffness};
use pairdrag_core::laws::PairLaw;
use serde::Serialize;

/// The allowed stiffness range of step 3 (kT/d²).
pub const SPRING_K_RANGE: (f64, f64) = (3.0e4, 3.0e5);

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Measured {
    pub mean: f64,
    pub err: Option<f64>,
}

/// One grid point of the calibration campaign.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationPoint {
    pub spring_k: f64,
    pub permeability_floor: f64,
    pub spring_p: f64,
    pub pe: f64,
    pub replicas: usize,
    /// Median contact-bond gap h* (d).
    pub contact_gap_median: Measured,
    /// γ̇τ_c = Pe·τ̃_c(h*).
    pub gamma_tau_c: Measured,
    pub viscosity: Option<Measured>,
    pub contact_coordination: Option<Measured>,
    pub contact_fraction: Option<Measured>,
}

/// The criterion curve of one stiffness.
#[derive(Clone, Debug, Serialize)]
pub struct StiffnessCurve {
    pub spring_k: f64,
    /// Pe where γ̇τ_c first reaches 1 (None: not inside the grid).
    pub crossing_pe: Option<f64>,
    /// The curve is already at or above 1 at its lowest Pe: the crossing lies below the grid
    /// (extend the Pe grid downwards to use this stiffness).
    pub starts_above: bool,
    /// Pe where it falls below 1 again (None: not inside the grid).
    pub return_pe: Option<f64>,
    /// Largest γ̇τ_c on the grid, and γ̇τ_c at the highest Pe of the grid.
    pub peak: f64,
    pub at_highest_pe: f64,
    /// max over h of τ̃_c(h): Pe·τ_c cannot reach 1 below Pe = 1/max τ_c.
    pub tau_c_max: f64,
}

/// Steps 3–4 at one setting of the other two parameters, (κ₀, p).
#[derive(Clone, Debug, Serialize)]
pub struct SettingCalibration {
    pub permeability_floor: f64,
    pub spring_p: f64,
    pub curves: Vec<StiffnessCurve>,
    /// Stiffness whose crossing interpolates to the target Pe, before rounding.
    pub interpolated_spring_k: Option<f64>,
    /// That stiffness to two significant digits, inside [`SPRING_K_RANGE`]; or, when no
    /// stiffness of the grid brackets the target and the grid reaches the end of the range
    /// on the side the target lies beyond, that end (`at_range_limit`).
    pub spring_k: Option<f64>,
    pub at_range_limit: bool,
    /// γ̇τ_c at the highest Pe of all the campaigns, interpolated to `spring_k` (None when a
    /// curve of this setting lacks that Pe).
    pub gamma_tau_c_at_highest_pe: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    pub sources: Vec<PathBuf>,
    pub target_pe: f64,
    pub highest_pe: f64,
    /// The runs' common model (checked): the coat geometry and laws, with k_c, κ₀ and p at
    /// the defaults, which are the starting values of step 4's axes.
    pub model: ModelConfig,
    pub points: Vec<CalibrationPoint>,
    /// Points left out (no contact bonds, or an old analysis), with the reason.
    pub skipped: Vec<String>,
    pub settings: Vec<SettingCalibration>,
    pub chosen: Chosen,
}

/// The calibrated parameters (see [`choose`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Chosen {
    pub spring_k: Option<f64>,
    pub permeability_floor: Option<f64>,
    pub spring_p: Option<f64>,
    /// γ̇τ_c at the highest Pe within a factor 2 of 1 at the chosen setting.
    pub returns_near_one: Option<bool>,
    /// How the setting was chosen, in words.
    pub how: String,
}

/// Two significant digits: 83_712 → 84_000.
pub fn round_two_digits(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(x.log10().floor() as i32 - 1);
    (x / scale).round() * scale
}

/// Steps 3 and 4 on the measured points of one (κ₀, p) setting (pure: no files; points in
/// any order). `model` gives the law (with the setting's κ₀ and p); `highest_pe` is the top
/// of the whole grid.
pub fn fit_calibration(
    points: &[CalibrationPoint],
    model: &ModelConfig,
    target_pe: f64,
    highest_pe: f64,
) -> SettingCalibration {
    let mut by_k: BTreeMap<u64, Vec<&CalibrationPoint>> = BTreeMap::new();
    for p in points {
        by_k.entry(p.spring_k.to_bits()).or_default().push(p);
    }
    let mut curves = Vec::new();
    for (k_bits, mut pts) in by_k {
        let k = f64::from_bits(k_bits);
        pts.sort_by(|a, b| a.pe.total_cmp(&b.pe));
        let curve: Vec<(f64, f64)> = pts.iter().map(|p| (p.pe, p.gamma_tau_c.mean)).collect();
        let c = coat(model);
        let law = law_with(model, k, c.permeability_floor.get(), c.spring_p.get());
        let top = curve.last().filter(|c| c.0 == highest_pe).map(|c| c.1);
        curves.push(StiffnessCurve {
            spring_k: k,
            crossing_pe: upward_crossing(&curve, 1.0),
            starts_above: curve.first().is_some_and(|c| c.1 >= 1.0),
            return_pe: downward_crossing(&curve, 1.0),
            peak: curve.iter().map(|c| c.1).fold(f64::NEG_INFINITY, f64::max),
            at_highest_pe: top.unwrap_or(f64::NAN),
            tau_c_max: tau_c_max(&law, 2.0 * coat(model).coat_thickness.get()),
        });
    }
    curves.sort_by(|a, b| a.spring_k.total_cmp(&b.spring_k));
    let crossings: Vec<(f64, f64)> = curves
        .iter()
        .filter_map(|c| c.crossing_pe.map(|x| (c.spring_k, x)))
        .collect();
    let interpolated = interpolate_log_log(&crossings, target_pe);
    // Without a bracket, a grid that reaches an end of the allowed range and still crosses on
    // the wrong side of the target takes that end: the closest the range allows.
    let range_limit = match (crossings.first(), crossings.last()) {
        _ if interpolated.is_some() => None,
        (Some(&(k, x)), _) if k == SPRING_K_RANGE.0 && x > target_pe => Some(k),
        (_, Some(&(k, x))) if k == SPRING_K_RANGE.1 && x < target_pe => Some(k),
        _ => None,
    };
    let chosen = interpolated
        .map(|k| round_two_digits(k).clamp(SPRING_K_RANGE.0, SPRING_K_RANGE.1))
        .or(range_limit);
    let high: Vec<(f64, f64)> = curves
        .iter()
        .map(|c| (c.spring_k, c.at_highest_pe))
        .collect();
    SettingCalibration {
        at_range_limit: range_limit.is_some(),
        permeability_floor: coat(model).permeability_floor.get(),
        spring_p: coat(model).spring_p.get(),
        curves,
        interpolated_spring_k: interpolated,
        spring_k: chosen,
        gamma_tau_c_at_highest_pe: chosen
            .and_then(|k| value_at(&high, k))
            .filter(|g| g.is_finite()),
    }
}

/// The calibrated (k_c, κ₀, p) from the per-setting results. Step 3 comes first: only
/// settings whose k_c puts the crossing at the target (interpolated, not at a range limit)
/// take part in step 4.
///
/// * One setting: its k_c.
/// * Otherwise the two one-parameter axes through the starting values (`base_floor`,
///   `base_p`): κ₀ at p = base_p, then p at κ₀ = base_floor. On the first axis whose settings
///   bracket γ̇τ_c(highest Pe) = 1 (each at its own calibrated k_c), the parameter is
///   interpolated to 1 (log–log in κ₀, ln γ̇τ_c linear in p) and k_c along the same axis; κ₀
///   and k_c are rounded to two digits, p to one decimal.
/// * If no axis brackets 1, κ₀ and p keep their starting values (moving them without reaching
///   the target would only add a tuned number) with that setting's k_c, and step 4 is
///   reported as not met.
pub fn choose(settings: &[SettingCalibration], base_floor: f64, base_p: f64) -> Chosen {
    let near_one = |g: f64| (0.5..=2.0).contains(&g);
    let usable: Vec<&SettingCalibration> = settings
        .iter()
        .filter(|s| {
            s.spring_k.is_some() && !s.at_range_limit && s.gamma_tau_c_at_highest_pe.is_some()
        })
        .collect();
    if let [only] = settings {
        return Chosen {
            spring_k: only.spring_k,
            permeability_floor: Some(only.permeability_floor),
            spring_p: Some(only.spring_p),
            returns_near_one: only.gamma_tau_c_at_highest_pe.map(near_one),
            how: "the only setting measured".into(),
        };
    }
    type Axis<'a> = (
        &'a str,
        Box<dyn Fn(&SettingCalibration) -> Option<f64> + 'a>,
    );
    let axes: [Axis; 2] = [
        (
            "κ₀",
            Box::new(|s: &SettingCalibration| {
                (s.spring_p == base_p).then_some(s.permeability_floor)
            }),
        ),
        (
            "p",
            Box::new(|s: &SettingCalibration| {
                (s.permeability_floor == base_floor).then_some(s.spring_p)
            }),
        ),
    ];
    for (name, param) in &axes {
        let mut on_axis: Vec<(f64, f64, f64)> = usable
            .iter()
            .filter_map(|s| Some((param(s)?, s.gamma_tau_c_at_highest_pe?, s.spring_k?)))
            .collect();
        on_axis.sort_by(|a, b| a.0.total_cmp(&b.0));
        let g: Vec<(f64, f64)> = on_axis.iter().map(|x| (x.0, x.1)).collect();
        let k: Vec<(f64, f64)> = on_axis.iter().map(|x| (x.0, x.2)).collect();
        let is_floor = *name == "κ₀";
        let found = if is_floor {
            interpolate_log_log(&g, 1.0).map(round_two_digits)
        } else {
            interpolate_lin_log(&g, 1.0).map(|p| (p * 10.0).round() / 10.0)
        };
        let Some(x) = found else { continue };
        let spring_k = if is_floor {
            value_at(&k, x)
        } else {
            // k_c linear in ln along p
            k.windows(2).find_map(|w| {
                let ((p0, k0), (p1, k1)) = (w[0], w[1]);
                (p0 <= x && x <= p1).then(|| log_lerp(k0, k1, (x - p0) / (p1 - p0)))
            })
        }
        .map(round_two_digits);
        return Chosen {
            spring_k,
            permeability_floor: Some(if is_floor { x } else { base_floor }),
            spring_p: Some(if is_floor { base_p } else { x }),
            returns_near_one: Some(true),
            how: format!("{name} interpolated to γ̇τ_c(highest Pe) = 1 along the {name} axis"),
        };
    }
    match settings
        .iter()
        .find(|s| s.permeability_floor == base_floor && s.spring_p == base_p)
    {
        Some(s) => Chosen {
            spring_k: s.spring_k,
            permeability_floor: Some(base_floor),
            spring_p: Some(base_p),
            returns_near_one: s.gamma_tau_c_at_highest_pe.map(near_one),
            how: "no setting that meets step 3 brackets γ̇τ_c(highest Pe) = 1 on either axis: \
                  κ₀ and p keep their starting values"
                .into(),
        },
        None => Chosen {
            spring_k: None,
            permeability_floor: None,
            spring_p: None,
            returns_near_one: None,
            how: "no setting at the starting κ₀ and p was measured".into(),
        },
    }
}

/// r(k) from points (k_i, r_i) sorted by k, log–log between the bracketing pair (exact at a
/// grid value).
fn value_at(points: &[(f64, f64)], k: f64) -> Option<f64> {
    if let Some(&(_, r)) = points.iter().find(|p| p.0 == k) {
        return Some(r);
    }
    points.windows(2).find_map(|w| {
        let ((k0, r0), (k1, r1)) = (w[0], w[1]);
        (k0 < k && k < k1 && r0 > 0.0 && r1 > 0.0)
            .then(|| log_lerp(r0, r1, log_fraction(k0, k1, k)))
    })
}

/// max over log-spaced h in (10⁻⁵, 2δ) of τ_c(h).
fn tau_c_max(law: &PairLaw, two_delta: f64) -> f64 {
    (0..=2000)
        .map(|i| two_delta * 10f64.powf(-3.3 * i as f64 / 2000.0))
        .map(|h| law.relaxation_time(h))
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max)
}

/// The coated law of a calibration model: reading the points admits no other, and every
/// model here derives from one read there.
pub(super) fn coat(m: &ModelConfig) -> &CoatedLaw {
    m.law.coated().expect("calibration models are coated")
}

/// `m` with the calibration's three axes k_c, κ₀ and p set; the values come from recorded
/// (so range-checked) configs.
pub(super) fn with_coat(m: &ModelConfig, k: f64, floor: f64, p: f64) -> ModelConfig {
    let mut m = m.clone();
    if let Some(c) = m.law.coated_mut() {
        c.spring_k = Stiffness::new(k).expect("a recorded k_c");
        c.permeability_floor = PermeabilityFloor::new(floor).expect("a recorded κ₀");
        c.spring_p = SpringExponent::new(p).expect("a recorded p");
    }
    m
}

/// The pair law of `m` with k_c, κ₀ and p set.
pub(super) fn law_with(m: &ModelConfig, k: f64, floor: f64, p: f64) -> PairLaw {
    PairLaw::from_model(&with_coat(m, k, floor, p))
}
