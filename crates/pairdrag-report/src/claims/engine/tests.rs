//! One test per criterion kind and per test of an estimate, with exact numbers.

use pairdrag_analysis::structure::SqPoint;

use super::*;
use crate::analysis::{Analysis, PointEntry};
use crate::claims::check::Test;
use crate::claims::points;
use crate::claims::tests::{analysis, point, set_mean};

/// One point per Pe (N = 500) with the scalar `key` = (mean, σ).
fn series(key: &str, rows: &[(f64, f64, f64)]) -> Analysis {
    analysis(
        "c",
        rows.iter()
            .map(|&(pe, m, e)| point(pe, 500, &[(key, m, e)]))
            .collect(),
    )
}

fn check(key: &str, label: Option<&str>, test: Test) -> Check {
    Check {
        key: key.into(),
        label: label.map(String::from),
        test,
    }
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn each_test_of_an_estimate() {
    let a = analysis("c", vec![point(100.0, 500, &[("other", 1.0, 0.0)])]);
    let pts = points(&a);
    let p = &pts[0];
    let e = |mean, err| Est { mean, err };
    assert!(Test::In { min: 0.5, max: 2.0 }.passes(e(2.0, 0.0), 0, p));
    assert!(!Test::In { min: 0.5, max: 2.0 }.passes(e(2.01, 0.0), 0, p));
    assert!(Test::AtLeast { min: 0.9 }.passes(e(0.9, 0.0), 0, p));
    assert!(!Test::AtLeast { min: 0.9 }.passes(e(0.89, 0.0), 0, p));
    // 1.03 − 2·0.01 = 1.01 > 1; 1.01 − 0.02 < 1
    let above = Test::Above {
        value: 1.0,
        sigmas: 2.0,
    };
    assert!(above.passes(e(1.03, 0.01), 0, p));
    assert!(!above.passes(e(1.01, 0.01), 0, p));
    // without sigmas: the mean alone, strictly
    let positive = Test::Above {
        value: 0.0,
        sigmas: 0.0,
    };
    assert!(positive.passes(e(1e-9, 5.0), 0, p));
    assert!(!positive.passes(e(0.0, 5.0), 0, p));
    let below = Test::Below {
        value: 0.0,
        sigmas: 2.0,
    };
    assert!(below.passes(e(-1.0, 0.4), 0, p));
    assert!(!below.passes(e(-1.0, 0.6), 0, p));
    // 0.515 − 0.02 = 0.495 ≤ 0.50; 0.53 − 0.02 = 0.51 > 0.50
    let overlaps = Test::Overlaps {
        min: 0.45,
        max: 0.50,
        sigmas: 2.0,
    };
    assert!(overlaps.passes(e(0.515, 0.01), 0, p));
    assert!(!overlaps.passes(e(0.53, 0.01), 0, p));
    assert!(overlaps.passes(e(0.435, 0.01), 0, p));
    let near = Test::Near {
        value: 3.0,
        tol: 0.5,
    };
    assert!(near.passes(e(2.5, 0.0), 0, p));
    assert!(!near.passes(e(3.51, 0.0), 0, p));
    let each = Test::NearEach {
        values: vec![5.2, 5.7],
        tol: 0.3,
    };
    assert!(each.passes(e(5.4, 0.0), 0, p));
    assert!(each.passes(e(5.5, 0.0), 1, p));
    assert!(!each.passes(e(5.1, 0.0), 1, p));
    assert!(!each.passes(e(6.1, 0.0), 1, p));
    assert!(!each.passes(e(5.7, 0.0), 2, p)); // no value for a third Pe
    let above_key = Test::AboveKey {
        other: "other".into(),
    };
    assert!(above_key.passes(e(1.5, 0.0), 0, p));
    assert!(!above_key.passes(e(1.0, 0.0), 0, p));
    let missing = Test::AboveKey {
        other: "absent".into(),
    };
    assert!(!missing.passes(e(1.5, 0.0), 0, p));
}

#[test]
fn max_over_min_is_the_ratio_of_the_extremes() {
    let a = series(
        "v",
        &[(50.0, 2.0, 0.1), (100.0, 2.2, 0.1), (200.0, 2.8, 0.1)],
    );
    let pts = points(&a);
    let pes = [50.0, 100.0, 200.0];
    assert_eq!(
        max_over_min(&pts, "v", &pes, 1.5),
        Some((
            "50.0: 2.00 ± 0.100; 100: 2.20 ± 0.100; 200: 2.80 ± 0.100 (ratio 1.40)".into(),
            true
        ))
    );
    assert_eq!(max_over_min(&pts, "v", &pes, 1.3).map(|r| r.1), Some(false));
    // a Pe missing: not measured
    assert_eq!(max_over_min(&pts, "v", &[50.0, 500.0], 1.5), None);
    // the smallest not positive
    let a = series("v", &[(50.0, -1.0, 0.1), (100.0, -2.0, 0.1)]);
    assert_eq!(
        max_over_min(&points(&a), "v", &[50.0, 100.0], 1.5).map(|r| r.1),
        Some(false)
    );
}

#[test]
fn largest_drop_is_between_the_named_neighbours_and_beyond_the_errors() {
    let rows = [
        (100.0, 0.5, 0.01),
        (200.0, 0.45, 0.01),
        (500.0, 0.05, 0.01),
        (1000.0, 0.04, 0.01),
    ];
    let a = series("psi", &rows);
    // drops 0.05, 0.40, 0.01; 0.40 > 3·√(0.01² + 0.01²) = 0.042
    assert_eq!(
        largest_drop(&points(&a), "psi", 200.0, 500.0, 3.0),
        Some((
            "100: 0.500 ± 0.010; 200: 0.450 ± 0.010; 500: 0.050 ± 0.010; 1000: 0.040 ± 0.010"
                .into(),
            true
        ))
    );
    // a larger drop elsewhere (100 → 200: 0.55)
    let mut a = a;
    set_mean(&mut a.points[0], "psi", 1.0);
    assert_eq!(
        largest_drop(&points(&a), "psi", 200.0, 500.0, 3.0).map(|r| r.1),
        Some(false)
    );
    // within the errors: 0.40 < 3·√(0.1² + 0.1²) = 0.42
    let wide: Vec<_> = rows.iter().map(|&(pe, m, _)| (pe, m, 0.1)).collect();
    let a = series("psi", &wide);
    assert_eq!(
        largest_drop(&points(&a), "psi", 200.0, 500.0, 3.0).map(|r| r.1),
        Some(false)
    );
    // 200 and 500 not neighbours on the grid: not measured
    let mut with_300 = rows.to_vec();
    with_300.push((300.0, 0.3, 0.01));
    let a = series("psi", &with_300);
    assert_eq!(largest_drop(&points(&a), "psi", 200.0, 500.0, 3.0), None);
}

#[test]
fn rises_strictly_and_beyond_the_combined_error() {
    let pes = [500.0, 1000.0, 3000.0];
    let a = series(
        "v",
        &[(500.0, 8.0, 0.1), (1000.0, 12.0, 0.1), (3000.0, 16.0, 0.1)],
    );
    assert_eq!(rises(&points(&a), "v", &pes, 2.0).map(|r| r.1), Some(true));
    // increasing, but 8.2 − 8 = 0.2 < 2·√0.02 = 0.28
    let a = series(
        "v",
        &[(500.0, 8.0, 0.1), (1000.0, 8.1, 0.1), (3000.0, 8.2, 0.1)],
    );
    assert_eq!(
        rises(&points(&a), "v", &pes, 2.0),
        Some((
            "500: 8.00 ± 0.100; 1000: 8.10 ± 0.100; 3000: 8.20 ± 0.100".into(),
            false
        ))
    );
    // not monotone
    let a = series(
        "v",
        &[(500.0, 8.0, 0.1), (1000.0, 17.0, 0.1), (3000.0, 16.0, 0.1)],
    );
    assert_eq!(rises(&points(&a), "v", &pes, 2.0).map(|r| r.1), Some(false));
}

#[test]
fn slope_falls_compares_the_log_log_slopes() {
    let pes = [500.0, 3000.0, 10000.0];
    let ranges = ["500–3000".to_string(), "3000–10⁴".to_string()];
    // ln 2 / ln 6 = 0.387, ln(17/16) / ln(10/3) = 0.0504
    let a = series(
        "v",
        &[(500.0, 8.0, 0.1), (3000.0, 16.0, 0.1), (1e4, 17.0, 0.1)],
    );
    assert_eq!(
        slope_falls(&points(&a), "v", &pes, &ranges),
        Some(("slopes 0.387 (500–3000), 0.050 (3000–10⁴)".into(), true))
    );
    // ln 2.5 / ln(10/3) = 0.761
    let a = series(
        "v",
        &[(500.0, 8.0, 0.1), (3000.0, 16.0, 0.1), (1e4, 40.0, 0.1)],
    );
    assert_eq!(
        slope_falls(&points(&a), "v", &pes, &ranges),
        Some(("slopes 0.387 (500–3000), 0.761 (3000–10⁴)".into(), false))
    );
}

#[test]
fn crosses_is_below_then_above_the_level_by_the_margin() {
    let rows = [
        (100.0, 0.5, 0.01),
        (500.0, 2.0, 0.01),
        (1000.0, 3.0, 0.01),
        (3000.0, 2.0, 0.01),
    ];
    let (below, above) = ([100.0], [500.0, 1000.0, 3000.0]);
    let a = series("g", &rows);
    assert_eq!(
        crosses(&points(&a), "g", &below, &above, 1.0, 2.0),
        Some((
            "100: 0.500 ± 0.010; 500: 2.00 ± 0.010; 1000: 3.00 ± 0.010; 3000: 2.00 ± 0.010".into(),
            true
        ))
    );
    // 0.99 + 2·0.01 = 1.01 is not below 1
    let mut a = a;
    set_mean(&mut a.points[0], "g", 0.99);
    assert_eq!(
        crosses(&points(&a), "g", &below, &above, 1.0, 2.0).map(|r| r.1),
        Some(false)
    );
    // 1.01 − 0.02 = 0.99 is not above 1
    let mut a = series("g", &rows);
    set_mean(&mut a.points[3], "g", 1.01);
    assert_eq!(
        crosses(&points(&a), "g", &below, &above, 1.0, 2.0).map(|r| r.1),
        Some(false)
    );
}

#[test]
fn at_pe_applies_every_check_at_one_point() {
    let a = analysis(
        "c",
        vec![point(
            100.0,
            500,
            &[("z", 3.0, 0.05), ("perc", 1.0, 0.0), ("small", 0.25, 0.0)],
        )],
    );
    let pts = points(&a);
    let checks = [
        check(
            "z",
            Some("Z_c"),
            Test::Near {
                value: 3.0,
                tol: 0.5,
            },
        ),
        check("perc", Some("percolating"), Test::AtLeast { min: 0.9 }),
    ];
    assert_eq!(
        at_pe(&pts, 100.0, &checks),
        Some(("Z_c 3.00 ± 0.050, percolating 1.00".into(), true))
    );
    // unlabelled: the estimate alone; a relation to another scalar
    let checks = [check(
        "z",
        None,
        Test::AboveKey {
            other: "small".into(),
        },
    )];
    assert_eq!(
        at_pe(&pts, 100.0, &checks),
        Some(("3.00 ± 0.050".into(), true))
    );
    let checks = [check("small", None, Test::In { min: 0.3, max: 0.4 })];
    assert_eq!(at_pe(&pts, 100.0, &checks), Some(("0.250".into(), false)));
    assert_eq!(at_pe(&pts, 200.0, &checks), None);
    assert_eq!(
        at_pe(
            &pts,
            100.0,
            &[check("absent", None, Test::AtLeast { min: 0.0 })]
        ),
        None
    );
}

#[test]
fn each_pe_applies_every_check_at_every_pe() {
    let a = analysis(
        "c",
        vec![
            point(500.0, 500, &[("a", 0.54, 0.001), ("h", 0.59, 0.002)]),
            point(1000.0, 500, &[("a", 0.545, 0.001), ("h", 0.58, 0.002)]),
        ],
    );
    let pts = points(&a);
    let checks = [
        check(
            "a",
            None,
            Test::Near {
                value: 0.54,
                tol: 0.01,
            },
        ),
        check(
            "h",
            None,
            Test::In {
                min: 0.58,
                max: 0.60,
            },
        ),
    ];
    assert_eq!(
        each_pe(&pts, &[500.0, 1000.0], &checks, " / ", Show::Mean),
        Some(("500: 0.540 / 0.590; 1000: 0.545 / 0.580".into(), true))
    );
    assert_eq!(
        each_pe(&pts, &[500.0], &checks, ", ", Show::Text),
        Some(("500: 0.540 ± 0.001, 0.590 ± 0.002".into(), true))
    );
    // the i-th Pe's own value
    let checks = [check(
        "h",
        None,
        Test::NearEach {
            values: vec![0.59, 0.50],
            tol: 0.05,
        },
    )];
    assert_eq!(
        each_pe(&pts, &[500.0, 1000.0], &checks, " / ", Show::Text),
        Some(("500: 0.590 ± 0.002; 1000: 0.580 ± 0.002".into(), false))
    );
    assert_eq!(
        each_pe(&pts, &[500.0, 3000.0], &checks, " / ", Show::Text),
        None
    );
}

#[test]
fn share_above_is_the_ratio_of_the_part_to_the_total() {
    let a = analysis(
        "c",
        vec![
            point(500.0, 500, &[("t", -4.0, 0.5), ("p", -3.0, 0.5)]),
            point(1000.0, 500, &[("t", -6.0, 0.5), ("p", -2.0, 0.5)]),
        ],
    );
    let pts = points(&a);
    assert_eq!(
        share_above(&pts, &[500.0], "p", "t", 0.5, "coat share"),
        Some(("coat share 500: 0.750".into(), true))
    );
    assert_eq!(
        share_above(&pts, &[500.0, 1000.0], "p", "t", 0.5, "coat share"),
        Some(("coat share 500: 0.750; 1000: 0.333".into(), false))
    );
}

#[test]
fn magnitude_rises_compares_absolute_values() {
    let pes = [500.0, 1000.0, 3000.0];
    let a = series(
        "n1",
        &[
            (500.0, -10.0, 1.0),
            (1000.0, -17.0, 1.0),
            (3000.0, -33.0, 1.0),
        ],
    );
    assert_eq!(
        magnitude_rises(&points(&a), "n1", &pes),
        Some((
            "500: -10.0 ± 1.00; 1000: -17.0 ± 1.00; 3000: -33.0 ± 1.00".into(),
            true
        ))
    );
    let a = series(
        "n1",
        &[
            (500.0, -10.0, 1.0),
            (1000.0, 9.0, 1.0),
            (3000.0, -33.0, 1.0),
        ],
    );
    assert_eq!(
        magnitude_rises(&points(&a), "n1", &pes).map(|r| r.1),
        Some(false)
    );
}

/// The two-exponential scalars of one class at a point.
fn fit(class: &str, w: f64, f1: f64, f2: f64, share: f64) -> Vec<(String, f64, f64)> {
    let k = |what: &str| format!("vf.{class}.{what}");
    vec![
        (k("weight1"), w, 0.01),
        (k("f1"), f1, 1.0),
        (k("f2"), f2, 1.0),
        (k("delta_aic"), 500.0, 0.0),
        (k("contact_share_of_high_component"), share, 0.0),
        (k("high_responsibility_contact"), 0.8, 0.0),
        (k("high_responsibility_other"), 0.2, 0.0),
    ]
}

fn fit_point(pe: f64, rows: &[Vec<(String, f64, f64)>]) -> PointEntry {
    let all: Vec<(&str, f64, f64)> = rows
        .iter()
        .flatten()
        .map(|(k, m, e)| (k.as_str(), *m, *e))
        .collect();
    point(pe, 500, &all)
}

#[test]
fn single_exponential_is_a_light_minor_component_or_close_scales() {
    let classes = [
        ClassWeight {
            class: "extension".into(),
            minor_weight: 0.1,
        },
        ClassWeight {
            class: "compression".into(),
            minor_weight: 0.2,
        },
    ];
    // minor weights 0.05 < 0.1 and 0.15 < 0.2
    let a = analysis(
        "c",
        vec![fit_point(
            100.0,
            &[
                fit("extension", 0.95, 100.0, 300.0, 1.0),
                fit("compression", 0.85, 100.0, 300.0, 1.0),
            ],
        )],
    );
    assert_eq!(
        single_exponential(&points(&a), 100.0, "vf", &classes, 2.0),
        Some((
            "extension: minor weight 0.050, f₂/f₁ 3.00; compression: 0.150, 3.00".into(),
            true
        ))
    );
    // extension: minor weight 0.3 ≥ 0.1 and scales 3 ≥ 2: two exponentials
    let a = analysis(
        "c",
        vec![fit_point(
            100.0,
            &[
                fit("extension", 0.7, 100.0, 300.0, 1.0),
                fit("compression", 0.85, 100.0, 300.0, 1.0),
            ],
        )],
    );
    assert_eq!(
        single_exponential(&points(&a), 100.0, "vf", &classes, 2.0).map(|r| r.1),
        Some(false)
    );
    // ... unless the scales are within 4
    assert_eq!(
        single_exponential(&points(&a), 100.0, "vf", &classes, 4.0).map(|r| r.1),
        Some(true)
    );
}

#[test]
fn two_exponentials_need_decisive_fits_whose_high_component_is_the_contacts() {
    let b = TwoExpBounds {
        min_delta_aic: 10.0,
        minor_weight: 0.1,
        scale_ratio: 2.0,
        contact_share: [0.7, 1.4],
    };
    let classes = strings(&["compression", "extension"]);
    let at_500 = |share: f64| {
        analysis(
            "c",
            vec![fit_point(
                500.0,
                &[
                    fit("compression", 0.6, 200.0, 2000.0, 1.0),
                    fit("extension", 0.6, 200.0, 2000.0, share),
                ],
            )],
        )
    };
    let a = at_500(1.0);
    assert_eq!(
        two_exponentials(&points(&a), &[500.0], "vf", &classes, b),
        Some(("500 comp: share 1.00, 500 exte: share 1.00".into(), true))
    );
    // the contacts are 1.5 × the high component's bonds
    let a = at_500(1.5);
    assert_eq!(
        two_exponentials(&points(&a), &[500.0], "vf", &classes, b),
        Some(("500 comp: share 1.00, 500 exte: share 1.50".into(), false))
    );
    // ΔAIC 500 not above 600
    let a = at_500(1.0);
    let strict = TwoExpBounds {
        min_delta_aic: 600.0,
        ..b
    };
    assert_eq!(
        two_exponentials(&points(&a), &[500.0], "vf", &classes, strict).map(|r| r.1),
        Some(false)
    );
}

/// The Table 1 scalars of the paper's two Pe 500 rows, the extension x shifted by `dx`.
fn table1_at_500(dx: f64, extension_visco: f64) -> Analysis {
    let k = |class: &str, what: &str| format!("table1.contact.lub_class.{class}.{what}");
    let rows = [
        (k("compression", "n1_over_pe"), -4.0),
        (k("compression", "visco"), 19.0),
        (k("compression", "fabric_x"), -0.75),
        (k("compression", "fabric_y"), 0.65),
        (k("extension", "n1_over_pe"), -6.0),
        (k("extension", "visco"), extension_visco),
        (k("extension", "fabric_x"), 0.58 + dx),
        (k("extension", "fabric_y"), 0.81),
    ];
    let sc: Vec<(&str, f64, f64)> = rows.iter().map(|(k, m)| (k.as_str(), *m, 0.1)).collect();
    analysis("c", vec![point(500.0, 500, &sc)])
}

#[test]
fn table1_signs_count_the_measured_rows() {
    let a = table1_at_500(0.0, 9.0);
    assert_eq!(
        table1_signs(&points(&a)),
        Some(("4/4 signs agree (2 of 8 rows measured)".into(), true))
    );
    let a = table1_at_500(0.0, -1.0);
    assert_eq!(
        table1_signs(&points(&a)),
        Some(("3/4 signs agree (2 of 8 rows measured)".into(), false))
    );
    // a sign of 0 is neither
    let a = table1_at_500(0.0, 0.0);
    assert_eq!(table1_signs(&points(&a)).map(|r| r.1), Some(false));
    // no row measured: not measured
    assert_eq!(
        table1_signs(&points(&series("v", &[(500.0, 1.0, 0.1)]))),
        None
    );
}

#[test]
fn table1_fabric_is_within_tol_in_both_components() {
    let a = table1_at_500(0.04, 9.0);
    assert_eq!(
        table1_fabric(&points(&a), 0.05),
        Some((
            "2/2 rows within 0.05 (largest deviation 0.040)".into(),
            true
        ))
    );
    let a = table1_at_500(0.06, 9.0);
    assert_eq!(
        table1_fabric(&points(&a), 0.05),
        Some((
            "1/2 rows within 0.05 (largest deviation 0.060)".into(),
            false
        ))
    );
}

#[test]
fn low_q_peak_is_along_the_flow_and_above_the_discs_median() {
    let map = |peak: (f64, f64, f64)| -> Vec<SqPoint> {
        [
            peak,
            (0.0, 2.0, 1.0),
            (-1.0, -1.0, 1.0),
            (3.0, -2.0, 1.2),
            (7.0, 0.0, 5.0),
            (f64::NAN, 0.0, 9.0),
        ]
        .map(|(qx, qy, s)| SqPoint {
            qx,
            qy,
            s,
            count: 1,
        })
        .to_vec()
    };
    let with = |peak| {
        let mut p = point(1000.0, 500, &[]);
        p.results.structure.map = map(peak);
        p.results.structure.high_force_map = map((1.5, 0.0, 2.0));
        analysis("c", vec![p])
    };
    let maps = [
        NamedMap {
            name: "all".into(),
            map: SqMapName::Map,
        },
        NamedMap {
            name: "high-force".into(),
            map: SqMapName::HighForceMap,
        },
    ];
    // the disc |q| ≤ 0.7·2π = 4.4 leaves out (7, 0) (and the NaN); its S are 1, 1, 1.2 and the
    // peak, median 1.2
    let a = with((2.0, 0.5, 3.0));
    assert_eq!(
        low_q_peak(&points(&a), 1000.0, &maps, 0.7, 30.0, 1.5),
        Some((
            "all: max 3.00 at (q_x, q_y) = (2.00, 0.500), median 1.20; high-force: max 2.00 at \
             (q_x, q_y) = (1.50, 0), median 1.20"
                .into(),
            true
        ))
    );
    // 45° off the flow axis
    let a = with((2.0, 2.0, 3.0));
    assert_eq!(
        low_q_peak(&points(&a), 1000.0, &maps, 0.7, 30.0, 1.5).map(|r| r.1),
        Some(false)
    );
    // 1.3 < 1.5 × 1.2
    let a = with((2.0, 0.5, 1.3));
    assert_eq!(
        low_q_peak(&points(&a), 1000.0, &maps, 0.7, 30.0, 1.5).map(|r| r.1),
        Some(false)
    );
}

#[test]
fn across_sizes_judges_the_pe_with_both_sizes_and_lists_the_others() {
    let keys = strings(&["v"]);
    let a = analysis(
        "size",
        vec![
            point(1000.0, 500, &[("v", 12.0, 0.5)]),
            point(1000.0, 2000, &[("v", 13.0, 0.5)]),
            point(3000.0, 50, &[("v", 80.0, 1.0)]),
        ],
    );
    // |12 − 13| = 1 ≤ 3·√0.5 = 2.1
    assert_eq!(
        across_sizes(&points(&a), [500, 2000], &keys, 3.0),
        Some((
            "Pe 1000 v: 12.0 ± 0.500 vs 13.0 ± 0.500; Pe 3000: N = 500 or 2000 not finished".into(),
            true
        ))
    );
    // 1 > 1·√0.5 = 0.71
    assert_eq!(
        across_sizes(&points(&a), [500, 2000], &keys, 1.0).map(|r| r.1),
        Some(false)
    );
    assert_eq!(across_sizes(&points(&a), [500, 4000], &keys, 3.0), None);
}

#[test]
fn across_grid_compares_each_value_of_a_grid_key_with_the_base() {
    let at = |scale: &str, v: f64| {
        let mut p = point(1000.0, 500, &[("v", v, 0.5)]);
        p.grid_point = vec![("run.dt_scale".into(), scale.into())];
        p
    };
    let a = analysis("dt", vec![at("0.5", 12.2), at("1", 12.0), at("2", 11.6)]);
    let (others, keys) = (strings(&["0.5", "2"]), strings(&["v"]));
    assert_eq!(
        across_grid(&points(&a), "run.dt_scale", "1", &others, "×", &keys, 3.0),
        Some((
            "×0.5 v: 12.2 ± 0.500 vs 12.0 ± 0.500; ×2 v: 11.6 ± 0.500 vs 12.0 ± 0.500".into(),
            true
        ))
    );
    // 3 > 3·√0.5 = 2.1
    let a = analysis("dt", vec![at("0.5", 15.0), at("1", 12.0), at("2", 11.6)]);
    assert_eq!(
        across_grid(&points(&a), "run.dt_scale", "1", &others, "×", &keys, 3.0).map(|r| r.1),
        Some(false)
    );
    let a = analysis("dt", vec![at("0.5", 12.2), at("1", 12.0)]);
    assert_eq!(
        across_grid(&points(&a), "run.dt_scale", "1", &others, "×", &keys, 3.0),
        None
    );
}

#[test]
fn weak_thickening_is_a_small_ratio_below_the_main_campaigns() {
    let pes = [100.0, 1e4];
    let hs = series("v", &[(100.0, 2.0, 0.1), (1e4, 2.6, 0.1)]);
    let coated = series("v", &[(100.0, 2.0, 0.1), (1e4, 17.0, 0.1)]);
    assert_eq!(
        weak_thickening(&points(&hs), &points(&coated), "v", &pes, 2.0),
        Some((
            "100: 2.00 ± 0.100; 10000: 2.60 ± 0.100 (ratio 1.30; coated ratio 8.50)".into(),
            true
        ))
    );
    // no coated ratio: the bound alone
    assert_eq!(
        weak_thickening(&points(&hs), &[], "v", &pes, 2.0),
        Some((
            "100: 2.00 ± 0.100; 10000: 2.60 ± 0.100 (ratio 1.30; coated ratio –)".into(),
            true
        ))
    );
    // 1.3 is not below a coated 1.2
    let flat = series("v", &[(100.0, 2.0, 0.1), (1e4, 2.4, 0.1)]);
    assert_eq!(
        weak_thickening(&points(&hs), &points(&flat), "v", &pes, 2.0).map(|r| r.1),
        Some(false)
    );
    assert_eq!(
        weak_thickening(&points(&hs), &[], "v", &pes, 1.2).map(|r| r.1),
        Some(false)
    );
}
