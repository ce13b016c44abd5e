use super::*;
use pairdrag_core::config::ModelConfig;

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
