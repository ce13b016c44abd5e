//! Coat calibration (docs/model.md §3.3): from analysed calibration campaigns (grids over Pe,
//! `model.spring_k` and one of `model.permeability_floor` / `model.spring_p`, see
//! `campaigns/calibration*.toml`) to the stiffness k_c whose thickening criterion γ̇τ_c first
//! reaches 1 at the target Pe (200), and the κ₀ or p that brings it back to 1 at the top of
//! the Pe grid (10⁴). At most these three parameters are calibrated.
//!
//! Procedure (the four steps of §3.3):
//! 1. Tabulate F_c(h) and τ_c(h) = α_c(h)/k(h) for every (κ₀, p, k_c) of the grids.
//! 2. Per run, per production sample, the median contact-bond gap h\* and the criterion
//!    Pe·τ̃_c(h\*) (`criterion.contact_gap_median`, `criterion.gamma_tau_c` of analysis.json;
//!    F_c is monotone so h\* is also the gap of the median contact-bond spring load).
//! 3. Per (κ₀, p) setting and stiffness, the Pe where the replica-mean criterion first
//!    reaches 1 ([`upward_crossing`], log–log); then the stiffness whose crossing is the
//!    target Pe ([`interpolate_log_log`] in k_c), rounded to two significant digits. If no
//!    stiffness of the grid brackets the target and the grid reaches an end of the allowed
//!    range 3×10⁴ … 3×10⁵ kT/d² on the side the target lies beyond, that end.
//! 4. The criterion at the highest Pe, interpolated log–log in k_c to each setting's
//!    stiffness; then [`choose`] the setting along the κ₀ axis or the p axis where it is 1.
//!
//! Reads `DIR/analysis.json` (written by `pairdrag analyze DIR`) and each point's run.json for
//! its law; writes `REPORT.md` and `calibration.json` into the output folder.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use pairdrag_analysis::criterion::{
    downward_crossing, interpolate_lin_log, interpolate_log_log, log_fraction, log_lerp,
    upward_crossing,
};
use pairdrag_core::config::{CoatedLaw, ModelConfig, PermeabilityFloor, SpringExponent, Stiffness};
use pairdrag_core::laws::PairLaw;
use serde::Serialize;

use crate::analysis::Analysis;
use crate::results::Estimate;
use crate::run::read_meta;
use crate::AnalyzeError;

/// The allowed stiffness range of step 3 (kT/d²).
pub const SPRING_K_RANGE: (f64, f64) = (3.0e4, 3.0e5);
/// Gaps (d) of the step-1 table: those of docs/model.md §3.3.
const TABLE_GAPS: [f64; 9] = [0.018, 0.015, 0.010, 0.008, 0.005, 0.002, 0.001, 2e-4, 1e-4];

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

/// The scalar `key`, when it has a mean (a NaN mean, written as null, has none).
fn estimate(scalars: &BTreeMap<String, Estimate>, key: &str) -> Option<Measured> {
    let v = scalars.get(key)?;
    (!v.mean.is_nan()).then_some(Measured {
        mean: v.mean,
        err: v.err,
    })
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

/// The grid points of one analysed campaign folder (`dir/analysis.json`), each with the k_c
/// and κ₀ of its runs' recorded config; and the model of its first run.
fn read_points(
    dir: &Path,
    skipped: &mut Vec<String>,
) -> Result<(Vec<CalibrationPoint>, Vec<ModelConfig>), AnalyzeError> {
    let path = dir.join(crate::ANALYSIS_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        AnalyzeError::input(
            &path,
            format!("{e} (run `pairdrag analyze {}` first)", dir.display()),
        )
    })?;
    let analysis: Analysis = serde_json::from_str(&text)
        .map_err(|e| AnalyzeError::input(&path, format!("not an analysis.json: {e}")))?;
    let bad = |m: &str| AnalyzeError::input(&path, m.to_string());
    let mut points = Vec::new();
    let mut models = Vec::new();
    for p in &analysis.points {
        let pe = p.pe;
        // the run folder is the run id under the campaign folder (wherever it now lives)
        let id = p
            .runs
            .first()
            .ok_or_else(|| bad(&format!("point Pe = {pe}: no analysed run")))?;
        let folder = run_folder(dir, &analysis, id)?;
        let model = read_meta(&folder)?.config.model;
        let Some(c) = model.law.coated() else {
            return Err(bad(&format!(
                "{id}: the calibration is of the coated law; this run has law = \"hard_sphere\""
            )));
        };
        let scalars = &p.results.scalars;
        let (Some(gap), Some(gtc)) = (
            estimate(scalars, "criterion.contact_gap_median"),
            estimate(scalars, "criterion.gamma_tau_c"),
        ) else {
            // no contact bonds (or an analysis older than the criterion): said in the report
            skipped.push(format!(
                "{}: {id} has no criterion.* scalars (no contact bonds, or an analysis from \
                 before the criterion: rerun analyze)",
                dir.display()
            ));
            continue;
        };
        points.push(CalibrationPoint {
            spring_k: c.spring_k.get(),
            permeability_floor: c.permeability_floor.get(),
            spring_p: c.spring_p.get(),
            pe,
            replicas: p.replicas,
            contact_gap_median: gap,
            gamma_tau_c: gtc,
            viscosity: estimate(scalars, "viscosity"),
            contact_coordination: estimate(scalars, "contact_coordination"),
            contact_fraction: estimate(scalars, "contact_fraction"),
        });
        models.push(model);
    }
    Ok((points, models))
}

/// A run's folder: the run id under the analysed folder `dir` (the analysis was written into
/// the campaign folder), else under the analysis's `source` (it was written elsewhere with
/// `--out`).
fn run_folder(dir: &Path, analysis: &Analysis, id: &str) -> Result<PathBuf, AnalyzeError> {
    let tried = [dir.join(id), analysis.source.join(id)];
    tried
        .iter()
        .find(|f| f.join("run.json").exists())
        .cloned()
        .ok_or_else(|| {
            AnalyzeError::input(
                &tried[0],
                format!(
                    "run {id} not found (tried {})",
                    tried
                        .iter()
                        .map(|t| t.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
}

/// Reads the analysed campaign folders `dirs` and calibrates (steps 2–4). Every folder must
/// share the coat geometry and laws; k_c and κ₀ may vary (grid keys or base values).
pub fn calibrate(dirs: &[PathBuf], target_pe: f64) -> Result<Calibration, AnalyzeError> {
    let mut points = Vec::new();
    let mut models = Vec::new();
    let mut skipped = Vec::new();
    for dir in dirs {
        let (pts, m) = read_points(dir, &mut skipped)?;
        points.extend(pts);
        models.extend(m.into_iter().map(|m| (dir.clone(), m)));
    }
    // Only k_c, κ₀ and p may differ between the runs; the starting values of κ₀ and p (the
    // axes of step 4) are those of the defaults.
    let start = CoatedLaw::default();
    let common = |m: &ModelConfig| {
        with_coat(
            m,
            start.spring_k.get(),
            start.permeability_floor.get(),
            start.spring_p.get(),
        )
    };
    let (_, first) = models.first().ok_or_else(|| {
        AnalyzeError::input(
            dirs.first().map_or(Path::new("."), |d| d.as_path()),
            "no grid point with criterion scalars".to_string(),
        )
    })?;
    let model = common(first);
    if let Some((dir, _)) = models.iter().find(|(_, m)| common(m) != model) {
        return Err(AnalyzeError::input(
            dir,
            "its runs' [model] differs from the other campaigns' in more than spring_k, \
             permeability_floor and spring_p: they cannot be calibrated together"
                .to_string(),
        ));
    }
    points.sort_by(|a, b| {
        a.permeability_floor
            .total_cmp(&b.permeability_floor)
            .then(a.spring_p.total_cmp(&b.spring_p))
            .then(a.spring_k.total_cmp(&b.spring_k))
            .then(a.pe.total_cmp(&b.pe))
    });
    let highest_pe = points
        .iter()
        .map(|p| p.pe)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut by_setting: BTreeMap<(u64, u64), Vec<CalibrationPoint>> = BTreeMap::new();
    for p in &points {
        by_setting
            .entry((p.permeability_floor.to_bits(), p.spring_p.to_bits()))
            .or_default()
            .push(p.clone());
    }
    let settings: Vec<SettingCalibration> = by_setting
        .into_iter()
        .map(|((floor, p), pts)| {
            let k = coat(&model).spring_k.get();
            let m = with_coat(&model, k, f64::from_bits(floor), f64::from_bits(p));
            fit_calibration(&pts, &m, target_pe, highest_pe)
        })
        .collect();
    let chosen = choose(
        &settings,
        coat(&model).permeability_floor.get(),
        coat(&model).spring_p.get(),
    );
    Ok(Calibration {
        sources: dirs.to_vec(),
        target_pe,
        highest_pe,
        model,
        points,
        skipped,
        settings,
        chosen,
    })
}

fn fmt_est(v: Option<Measured>) -> String {
    match v {
        Some(Measured { mean, err: Some(e) }) => format!("{} ± {}", sig(mean), sig(e)),
        Some(Measured { mean, err: None }) => sig(mean),
        None => "–".into(),
    }
}

fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-2..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("not in the grid".into(), sig)
}

/// The coated law of a calibration model: [`read_points`] admits no other, and every model
/// here derives from one it read.
fn coat(m: &ModelConfig) -> &CoatedLaw {
    m.law.coated().expect("calibration models are coated")
}

/// `m` with the calibration's three axes k_c, κ₀ and p set; the values come from recorded
/// (so range-checked) configs.
fn with_coat(m: &ModelConfig, k: f64, floor: f64, p: f64) -> ModelConfig {
    let mut m = m.clone();
    if let Some(c) = m.law.coated_mut() {
        c.spring_k = Stiffness::new(k).expect("a recorded k_c");
        c.permeability_floor = PermeabilityFloor::new(floor).expect("a recorded κ₀");
        c.spring_p = SpringExponent::new(p).expect("a recorded p");
    }
    m
}

fn law_with(m: &ModelConfig, k: f64, floor: f64, p: f64) -> PairLaw {
    PairLaw::from_model(&with_coat(m, k, floor, p))
}

/// The calibration report (Markdown).
pub fn render(c: &Calibration) -> String {
    let mut s = String::new();
    let m = &c.model;
    let mc = coat(m);
    let sources: Vec<String> = c.sources.iter().map(|d| d.display().to_string()).collect();
    let _ = writeln!(s, "# Coat calibration (docs/model.md §3.3)\n");
    let _ = writeln!(
        s,
        "Generated by `pairdrag calibrate {}` from the analysed campaigns; \
         `scripts/calibrate.sh` runs the campaigns, `pairdrag analyze` and this in one go.\n",
        sources.join(" ")
    );
    let _ = writeln!(
        s,
        "Fixed: coated law, coat thickness δ = {} d, pore size d_p = {} d, permeability exponent \
         m = {}, spring law {:?}; φ, N, Brownian forces as in the campaigns. Varied (at most \
         three parameters): the spring stiffness k_c (`model.spring_k`), the permeability floor \
         κ₀ (`model.permeability_floor`, from {}) and the spring exponent p (`model.spring_p`, \
         from {}). Target: γ̇τ_c first reaches 1 at Pe = {} (step 3), and is back near 1 at \
         the top of the grid, Pe = {} (step 4).\n",
        mc.coat_thickness.get(),
        mc.pore_size.get(),
        mc.permeability_m.get(),
        mc.spring_law,
        mc.permeability_floor.get(),
        mc.spring_p.get(),
        sig(c.target_pe),
        sig(c.highest_pe)
    );
    let _ = writeln!(
        s,
        "Procedure: (1) tabulate F_c(h) and τ_c(h) = α_c/k for every setting; (2) per run and per \
         production sample, the median gap h* of the contact bonds (h < 2δ; F_c is monotone, so \
         this is also the median contact-bond spring load) and γ̇τ_c = Pe·τ_c(h*), averaged over \
         the samples; (3) per (κ₀, p) setting, the k_c whose γ̇τ_c first reaches 1 at Pe = {} \
         (log–log in Pe, then in k_c; two digits; inside 3e4–3e5, a grid that ends at a limit \
         and still crosses beyond the target takes the limit); (4) γ̇τ_c at Pe = {} at that k_c, \
         interpolated to 1 along κ₀ (p fixed) or else p (κ₀ fixed) among the settings that meet \
         step 3; if neither axis brackets 1, κ₀ and p keep their starting values.\n",
        sig(c.target_pe),
        sig(c.highest_pe)
    );
    let _ = writeln!(s, "## Result\n");
    let ch = &c.chosen;
    match (ch.spring_k, ch.permeability_floor, ch.spring_p) {
        (Some(k), Some(f), Some(p)) => {
            let _ = writeln!(
                s,
                "* **spring_k = {} kT/d², permeability_floor = {}, spring_p = {}** ({}); γ̇τ_c \
                 back within a factor 2 of 1 at Pe = {}: {}.",
                sig(k),
                sig(f),
                p,
                ch.how,
                sig(c.highest_pe),
                match ch.returns_near_one {
                    Some(true) => "yes",
                    Some(false) => "**no**",
                    None => "not measured",
                }
            );
        }
        _ => {
            let _ = writeln!(
                s,
                "* **No calibrated setting**: {}; widen the grid.",
                ch.how
            );
        }
    }
    let _ = writeln!(
        s,
        "\n| κ₀ | p | k_c (γ̇τ_c = 1 at Pe {}) | γ̇τ_c at Pe {} at that k_c |",
        sig(c.target_pe),
        sig(c.highest_pe)
    );
    let _ = writeln!(s, "|---|---|---|---|");
    for f in &c.settings {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            sig(f.permeability_floor),
            f.spring_p,
            match (f.spring_k, f.interpolated_spring_k) {
                (Some(k), Some(i)) => format!("{} (interpolated {})", sig(k), sig(i)),
                (Some(k), None) => format!(
                    "{} (the end of the allowed range; it crosses at Pe {})",
                    sig(k),
                    opt(f
                        .curves
                        .iter()
                        .find(|c| c.spring_k == k)
                        .and_then(|c| c.crossing_pe))
                ),
                _ => "not bracketed by the grid".into(),
            },
            opt(f.gamma_tau_c_at_highest_pe)
        );
    }
    let _ = writeln!(
        s,
        "\n![γ̇τ_c and h* against Pe for every setting]({FIGURE_FILE})\n\n\
         *Left: the criterion per setting, with γ̇τ_c = 1 marked. Right: the median contact gap, \
         with contact (2δ) marked.*"
    );
    let _ = writeln!(s, "\n## Step 1: the pair laws\n");
    let gaps = TABLE_GAPS
        .iter()
        .map(|h| format!("τ_c({h})"))
        .collect::<Vec<_>>()
        .join(" | ");
    let _ = writeln!(s, "| κ₀ | p | k_c | max τ_c | {gaps} |");
    let _ = writeln!(s, "|---|---|---|---|{}", "---|".repeat(TABLE_GAPS.len()));
    for f in &c.settings {
        for cv in &f.curves {
            let law = law_with(m, cv.spring_k, f.permeability_floor, f.spring_p);
            let taus = TABLE_GAPS
                .iter()
                .map(|&h| sig(law.relaxation_time(h)))
                .collect::<Vec<_>>()
                .join(" | ");
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {taus} |",
                sig(f.permeability_floor),
                f.spring_p,
                sig(cv.spring_k),
                sig(cv.tau_c_max)
            );
        }
    }
    let forces = TABLE_GAPS
        .iter()
        .map(|h| format!("F_c({h})"))
        .collect::<Vec<_>>()
        .join(" | ");
    let _ = writeln!(s, "\n| p | k_c | {forces} |");
    let _ = writeln!(s, "|---|---|{}", "---|".repeat(TABLE_GAPS.len()));
    let mut kp: Vec<(f64, f64)> = c.points.iter().map(|p| (p.spring_p, p.spring_k)).collect();
    kp.sort_by(|a, b| a.partial_cmp(b).unwrap());
    kp.dedup();
    for (p, k) in kp {
        let law = law_with(m, k, mc.permeability_floor.get(), p);
        let f = TABLE_GAPS
            .iter()
            .map(|&h| sig(law.spring(h).force))
            .collect::<Vec<_>>()
            .join(" | ");
        let _ = writeln!(s, "| {p} | {} | {f} |", sig(k));
    }
    let _ = writeln!(
        s,
        "\nτ_c = α_c/k in τ_a (unshifted α, equal spheres), F_c in kT/d, gaps h in d. Pe·τ_c cannot \
         reach 1 below Pe = 1/max τ_c.\n"
    );
    let _ = writeln!(s, "## Step 2: measured compression and criterion\n");
    let _ = writeln!(
        s,
        "| κ₀ | p | k_c | Pe | replicas | median contact gap h* (d) | γ̇τ_c | σxy/Pe | Z_c | contact fraction |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for p in &c.points {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            sig(p.permeability_floor),
            p.spring_p,
            sig(p.spring_k),
            sig(p.pe),
            p.replicas,
            fmt_est(Some(p.contact_gap_median)),
            fmt_est(Some(p.gamma_tau_c)),
            fmt_est(p.viscosity),
            fmt_est(p.contact_coordination),
            fmt_est(p.contact_fraction)
        );
    }
    let _ = writeln!(
        s,
        "\nErrors are standard errors (batch means over the production window with one replica, \
         the replica spread otherwise). Z_c and the contact fraction count pair-term bonds \
         (h < h_c), not Voronoi neighbours.\n"
    );
    for sk in &c.skipped {
        let _ = writeln!(s, "Skipped: {sk}.\n");
    }
    // How far the coats are compressed at the top of the grid, over every setting: the
    // number that decides whether step 4 can be met at all (τ_c(h*) must fall as Pe rises).
    let top: Vec<f64> = c
        .points
        .iter()
        .filter(|p| p.pe == c.highest_pe)
        .map(|p| p.contact_gap_median.mean)
        .collect();
    if !top.is_empty() {
        let lo = top.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = top.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let _ = writeln!(
            s,
            "At Pe = {} the median contact gap h* lies between {} and {} d over all {} settings \
             measured there.\n",
            sig(c.highest_pe),
            sig(lo),
            sig(hi),
            top.len()
        );
    }
    let _ = writeln!(s, "## Steps 3–4: crossings\n");
    let _ = writeln!(
        s,
        "| κ₀ | p | k_c | γ̇τ_c reaches 1 at Pe | falls below 1 again at Pe | peak γ̇τ_c | γ̇τ_c at Pe = {} |",
        sig(c.highest_pe)
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for f in &c.settings {
        for cv in &f.curves {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                sig(f.permeability_floor),
                f.spring_p,
                sig(cv.spring_k),
                if cv.starts_above {
                    format!(
                        "below {} (starts above 1)",
                        sig(c
                            .points
                            .iter()
                            .filter(|p| p.spring_k == cv.spring_k
                                && p.permeability_floor == f.permeability_floor
                                && p.spring_p == f.spring_p)
                            .map(|p| p.pe)
                            .fold(f64::INFINITY, f64::min))
                    )
                } else {
                    opt(cv.crossing_pe)
                },
                opt(cv.return_pe),
                sig(cv.peak),
                if cv.at_highest_pe.is_finite() {
                    sig(cv.at_highest_pe)
                } else {
                    "not measured".into()
                }
            );
        }
    }
    let _ = writeln!(
        s,
        "\nCrossings: log–log interpolation of γ̇τ_c against Pe between grid points; k_c of one \
         setting: log–log interpolation of the crossing Pe against k_c. \"not in the grid\": the \
         curve does not cross inside the measured Pe range (it may start above 1)."
    );
    s
}

/// The calibration figure, beside REPORT.md.
pub const FIGURE_FILE: &str = "calibration.png";

/// γ̇τ_c and h* against Pe, one curve per (κ₀, p, k_c).
fn figure(c: &Calibration, path: &Path) -> Result<(), AnalyzeError> {
    use crate::figures::{curves_figure, Panel};
    let mut gtc = Vec::new();
    let mut gap = Vec::new();
    for f in &c.settings {
        for cv in &f.curves {
            let name = format!(
                "κ₀ {}, p {}, k_c {}",
                sig(f.permeability_floor),
                f.spring_p,
                sig(cv.spring_k)
            );
            let pts = c.points.iter().filter(|p| {
                p.permeability_floor == f.permeability_floor
                    && p.spring_p == f.spring_p
                    && p.spring_k == cv.spring_k
            });
            gtc.push((
                name.clone(),
                pts.clone().map(|p| (p.pe, p.gamma_tau_c.mean)).collect(),
            ));
            gap.push((
                name,
                pts.map(|p| (p.pe, p.contact_gap_median.mean)).collect(),
            ));
        }
    }
    curves_figure(
        path,
        "Pe",
        &[
            Panel {
                title: "criterion γ̇τ_c(h*)".into(),
                y_desc: "γ̇τ_c".into(),
                y_log: true,
                reference: Some(1.0),
                curves: gtc,
            },
            Panel {
                title: "median contact gap h*".into(),
                y_desc: "h* (d)".into(),
                y_log: false,
                reference: Some(2.0 * coat(&c.model).coat_thickness.get()),
                curves: gap,
            },
        ],
    )
}

/// Calibrates `dirs` and writes `REPORT.md` and its figure (with `notes`, a person's reading of the numbers,
/// appended as its last section) and `calibration.json` into `out`.
pub fn calibrate_and_write(
    dirs: &[PathBuf],
    out: &Path,
    target_pe: f64,
    notes: Option<&str>,
) -> Result<Calibration, AnalyzeError> {
    let c = calibrate(dirs, target_pe)?;
    std::fs::create_dir_all(out)
        .map_err(|e| AnalyzeError::input(out, format!("cannot create the output folder: {e}")))?;
    pairdrag_io::write_json_atomic(&out.join("calibration.json"), &c)
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    figure(&c, &out.join(FIGURE_FILE))?;
    let mut text = render(&c);
    if let Some(n) = notes {
        text.push_str("\n## Reading\n\n");
        text.push_str(n);
    }
    pairdrag_io::write_bytes_atomic(&out.join("REPORT.md"), text.as_bytes())
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(k: f64, pe: f64, gtc: f64) -> CalibrationPoint {
        let v = |m| Measured { mean: m, err: None };
        CalibrationPoint {
            spring_k: k,
            permeability_floor: 1e-3,
            spring_p: 1.0,
            pe,
            replicas: 1,
            contact_gap_median: v(0.01),
            gamma_tau_c: v(gtc),
            viscosity: None,
            contact_coordination: None,
            contact_fraction: None,
        }
    }

    fn setting(floor: f64, p: f64, k: f64, g: f64) -> SettingCalibration {
        SettingCalibration {
            permeability_floor: floor,
            spring_p: p,
            curves: Vec::new(),
            interpolated_spring_k: Some(k),
            spring_k: Some(k),
            at_range_limit: false,
            gamma_tau_c_at_highest_pe: Some(g),
        }
    }

    #[test]
    fn two_digit_rounding() {
        assert_eq!(round_two_digits(83_712.0), 84_000.0);
        assert_eq!(round_two_digits(1.049e5), 100_000.0);
        assert_eq!(round_two_digits(0.01234), 0.012);
    }

    #[test]
    fn stiffness_whose_crossing_is_the_target_pe() {
        // softer springs cross earlier: k = 3e4 at Pe 100, 1e5 at Pe 400 (γ̇τ_c linear in Pe
        // through the crossings), 3e5 never inside the grid
        let model = ModelConfig::default();
        let mut pts = Vec::new();
        for pe in [50.0, 200.0, 800.0, 1e4] {
            pts.push(point(3e4, pe, pe / 100.0));
            pts.push(point(1e5, pe, pe / 400.0));
            pts.push(point(3e5, pe, pe / 2e4));
        }
        let f = fit_calibration(&pts, &model, 200.0, 1e4);
        assert_eq!(f.curves.len(), 3);
        assert!((f.curves[0].crossing_pe.unwrap() - 100.0).abs() < 1e-9);
        assert!((f.curves[1].crossing_pe.unwrap() - 400.0).abs() < 1e-9);
        assert_eq!(f.curves[2].crossing_pe, None);
        // target 200 is half-way in ln between the crossings 100 and 400
        let expected = (3e4f64.ln() + 0.5 * (1e5f64.ln() - 3e4f64.ln())).exp();
        assert!((f.interpolated_spring_k.unwrap() - expected).abs() < 1e-6 * expected);
        assert_eq!(f.spring_k, Some(55_000.0));
        // at Pe 1e4: 100 at 3e4 and 25 at 1e5, log–log to 5.5e4
        let t = (55_000f64.ln() - 3e4f64.ln()) / (1e5f64.ln() - 3e4f64.ln());
        let g = (100f64.ln() + t * (25f64.ln() - 100f64.ln())).exp();
        assert!((f.gamma_tau_c_at_highest_pe.unwrap() - g).abs() < 1e-9 * g);
        // a grid whose top Pe this setting lacks has no top value
        let f = fit_calibration(&pts, &model, 200.0, 3e4);
        assert_eq!(f.gamma_tau_c_at_highest_pe, None);
    }

    #[test]
    fn no_stiffness_when_no_crossing_brackets_the_target() {
        let model = ModelConfig::default();
        let pts = [
            point(3e4, 100.0, 0.5),
            point(3e4, 1000.0, 2.0),
            point(1e5, 100.0, 0.1),
            point(1e5, 1000.0, 0.5),
            point(1e5, 1e4, 2.0),
        ];
        // 3e4 crosses at 316, 1e5 at 3162: target 200 needs k < 3e4 → no bracket
        let f = fit_calibration(&pts, &model, 200.0, 1e4);
        assert_eq!(f.interpolated_spring_k, None);
        // ... but 3e4 is the soft end of the allowed range: the closest it allows
        assert_eq!(f.spring_k, Some(3e4));
        assert!(f.at_range_limit);
        // a grid that stops short of the range end gives nothing
        let shifted: Vec<CalibrationPoint> = pts
            .iter()
            .map(|p| CalibrationPoint {
                spring_k: p.spring_k * 2.0,
                ..p.clone()
            })
            .collect();
        let f = fit_calibration(&shifted, &model, 200.0, 1e4);
        assert_eq!((f.spring_k, f.at_range_limit), (None, false));
        let c = choose(&[f], 1e-3, 1.0);
        assert_eq!((c.spring_k, c.permeability_floor), (None, Some(1e-3)));
    }

    #[test]
    fn the_setting_where_the_top_pe_criterion_is_one_and_its_stiffness() {
        // κ₀ axis (p = 1): γ̇τ_c(top) = 40, 4, 0.4 at κ₀ = 1e-3, 1e-2, 1e-1, g ∝ 1/κ₀: 1 at 0.04
        let floors = [
            setting(1e-3, 1.0, 6e4, 40.0),
            setting(1e-2, 1.0, 5e4, 4.0),
            setting(1e-1, 1.0, 4e4, 0.4),
        ];
        let c = choose(&floors, 1e-3, 1.0);
        assert!(
            (c.permeability_floor.unwrap() - 0.04).abs() < 1e-15,
            "{c:?}"
        );
        assert_eq!(c.spring_p, Some(1.0));
        let t = (0.04f64.ln() - 1e-2f64.ln()) / (1e-1f64.ln() - 1e-2f64.ln());
        let expected = (5e4f64.ln() + t * (4e4f64.ln() - 5e4f64.ln())).exp();
        assert_eq!(c.spring_k, Some(round_two_digits(expected)));
        assert_eq!(c.returns_near_one, Some(true));
        // the κ₀ axis does not bracket 1, the p axis (κ₀ = 1e-3) does: ln g linear in p,
        // 40 at p = 1 and 0.4 at p = 5 → 1 at p = 1 + 4·ln 40/ln 100 = 4.2 (to one decimal)
        let mixed = [
            setting(1e-3, 1.0, 6e4, 40.0),
            setting(1e-2, 1.0, 5e4, 4.0),
            setting(1e-3, 5.0, 2e4, 0.4),
        ];
        let c = choose(&mixed, 1e-3, 1.0);
        assert_eq!(c.spring_p, Some(4.2));
        assert_eq!(c.permeability_floor, Some(1e-3));
        let k = (6e4f64.ln() + (3.2 / 4.0) * (2e4f64.ln() - 6e4f64.ln())).exp();
        assert_eq!(c.spring_k, Some(round_two_digits(k)));
        // nothing brackets 1: the starting setting, flagged by its own value
        let c = choose(&floors[..2], 1e-3, 1.0);
        assert_eq!(
            (
                c.spring_k,
                c.permeability_floor,
                c.spring_p,
                c.returns_near_one
            ),
            (Some(6e4), Some(1e-3), Some(1.0), Some(false))
        );
        // a setting whose k_c sits at the range limit (step 3 not met) takes no part
        let mut limited = mixed.clone();
        limited[2].at_range_limit = true;
        let c = choose(&limited, 1e-3, 1.0);
        assert_eq!((c.spring_p, c.returns_near_one), (Some(1.0), Some(false)));
    }
}
