//! The claims of Melrose's paper, judged as a whole: synthetic analyses built to the paper's
//! numbers, single changes that flip single claims, and the Markdown.

use std::collections::BTreeMap;
use std::path::PathBuf;

use pairdrag_analysis::structure::SqPoint;

use super::*;
use crate::analysis::{Analysis, PointEntry};
use crate::report::{table1_subset, PAPER_TABLE1};
use crate::results::{Estimate, Results};
use crate::AnalyzeOptions;

/// A grid point at Pe with N particles and these scalars (name, mean, σ).
pub(crate) fn point(pe: f64, n: usize, scalars: &[(&str, f64, f64)]) -> PointEntry {
    let scalars = scalars
        .iter()
        .map(|&(k, mean, err)| {
            (
                k.to_string(),
                Estimate {
                    mean,
                    err: Some(err),
                },
            )
        })
        .collect();
    PointEntry {
        grid_point: vec![("flow.pe".into(), pe.to_string())],
        phi: 0.5,
        pe,
        shear_stress: None,
        shear_modes: false,
        n,
        replicas: 1,
        runs: Vec::new(),
        results: Results {
            scalars,
            ..Results::default()
        },
    }
}

/// An analysis of campaign `campaign` with these points.
pub(crate) fn analysis(campaign: &str, points: Vec<PointEntry>) -> Analysis {
    Analysis {
        source: PathBuf::from("."),
        campaign: Some(campaign.into()),
        options: AnalyzeOptions::default(),
        bond_rows: 0,
        wall_seconds: 0.0,
        bond_rows_per_second: 0.0,
        points,
        runs: Vec::new(),
        skipped: Vec::new(),
        failed: Vec::new(),
    }
}

/// Sets the mean of an existing scalar.
pub(crate) fn set_mean(p: &mut PointEntry, key: &str, mean: f64) {
    p.results.scalars.get_mut(key).unwrap().mean = mean;
}

const THICK: [f64; 3] = [500.0, 1000.0, 3000.0];

fn evaluate(main: &Analysis, extra: &[Analysis]) -> Vec<Claim> {
    ClaimSet::melrose2000().unwrap().evaluate(main, extra)
}

fn by_id<'a>(c: &'a [Claim], id: &str) -> &'a Claim {
    c.iter().find(|c| c.id == id).unwrap()
}

#[test]
fn the_claims_file_parses_into_27_claims_with_distinct_ids() {
    let set = ClaimSet::melrose2000().unwrap();
    assert_eq!(set.claims.len(), 27);
    let ids: std::collections::BTreeSet<&str> = set.claims.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids.len(), 27);
    // 6c's 2/3 is the double 2.0 / 3.0
    let c6 = set.claims.iter().find(|c| c.id == "6c").unwrap();
    let Criterion::EachPe { checks, .. } = &c6.rule else {
        panic!("6c: {:?}", c6.rule)
    };
    assert!(matches!(checks[0].test, Test::Near { value, .. } if value == 2.0 / 3.0));
    // a claim of another campaign names it
    let c12 = set.claims.iter().find(|c| c.id == "12").unwrap();
    assert_eq!(c12.campaign.as_deref(), Some("hard-sphere-control"));
}

#[test]
fn a_malformed_claims_file_is_a_typed_error() {
    let e =
        ClaimSet::parse("paper = \"p\"\n[[claim]]\nid = \"1\"\nkind = \"nonsense\"\n").unwrap_err();
    assert!(e.to_string().starts_with("claims file: "), "{e}");
}

#[test]
fn flow_curve_claims_follow_their_criteria() {
    let mk = |visc: [f64; 6]| {
        let pes = [50.0, 100.0, 200.0, 500.0, 1000.0, 3000.0];
        analysis(
            "melrose2000",
            pes.iter()
                .zip(visc)
                .map(|(&pe, v)| point(pe, 500, &[("viscosity", v, 0.1), ("n1_over_pe", -1.0, 0.1)]))
                .collect::<Vec<_>>(),
        )
    };
    let c = evaluate(&mk([2.0, 2.2, 2.8, 8.0, 12.0, 16.0]), &[]);
    assert_eq!(by_id(&c, "1a").verdict, Verdict::Agree); // 2.8/2 = 1.4
    assert_eq!(by_id(&c, "1c").verdict, Verdict::Agree);
    assert_eq!(by_id(&c, "3a").verdict, Verdict::Agree);
    assert_eq!(by_id(&c, "1d").verdict, Verdict::NotMeasured); // no Pe 1e4
    assert_eq!(by_id(&c, "12").verdict, Verdict::NotMeasured);
    let c = evaluate(&mk([2.0, 2.2, 3.2, 8.0, 12.0, 11.0]), &[]);
    assert_eq!(by_id(&c, "1a").verdict, Verdict::Disagree); // 1.6
    assert_eq!(by_id(&c, "1c").verdict, Verdict::Disagree);
}

#[test]
fn coordination_and_size_convergence() {
    let main = analysis(
        "melrose2000",
        vec![
            point(500.0, 500, &[("contact_coordination", 5.4, 0.02)]),
            point(1000.0, 500, &[("contact_coordination", 5.95, 0.02)]),
            point(3000.0, 500, &[("contact_coordination", 6.1, 0.02)]),
        ],
    );
    let size = analysis(
        "size-convergence",
        vec![
            point(
                1000.0,
                500,
                &[
                    ("viscosity", 12.0, 0.5),
                    ("contact_coordination", 5.9, 0.02),
                ],
            ),
            point(
                1000.0,
                2000,
                &[
                    ("viscosity", 13.0, 0.5),
                    ("contact_coordination", 5.93, 0.02),
                ],
            ),
        ],
    );
    let c = evaluate(&main, &[size]);
    // 5.4 − 5.2 = 0.2, 5.95 − 5.7 = 0.25, 6.1 − 5.9 = 0.2: all within 0.3
    assert_eq!(by_id(&c, "5b").verdict, Verdict::Agree);
    // |12 − 13| = 1 ≤ 3·√0.5 = 2.1; |5.9 − 5.93| = 0.03 ≤ 0.085
    assert_eq!(by_id(&c, "11a").verdict, Verdict::Agree);
    let size = analysis(
        "size-convergence",
        vec![
            point(
                1000.0,
                500,
                &[
                    ("viscosity", 12.0, 0.2),
                    ("contact_coordination", 5.9, 0.02),
                ],
            ),
            point(
                1000.0,
                2000,
                &[
                    ("viscosity", 13.0, 0.2),
                    ("contact_coordination", 5.93, 0.02),
                ],
            ),
        ],
    );
    // 1 > 3·√0.08 = 0.85
    assert_eq!(
        by_id(&evaluate(&main, &[size]), "11a").verdict,
        Verdict::Disagree
    );
    // a Pe with only its small boxes finished is listed, not judged; with no Pe
    // having both sizes the claim is not measured
    let small_only = point(
        3000.0,
        50,
        &[
            ("viscosity", 80.0, 1.0),
            ("contact_coordination", 6.0, 0.01),
        ],
    );
    let size = analysis(
        "size-convergence",
        vec![
            point(
                1000.0,
                500,
                &[
                    ("viscosity", 12.0, 0.5),
                    ("contact_coordination", 5.9, 0.02),
                ],
            ),
            point(
                1000.0,
                2000,
                &[
                    ("viscosity", 13.0, 0.5),
                    ("contact_coordination", 5.93, 0.02),
                ],
            ),
            small_only.clone(),
        ],
    );
    let c = evaluate(&main, &[size]);
    assert_eq!(by_id(&c, "11a").verdict, Verdict::Agree);
    assert!(by_id(&c, "11a")
        .ours
        .ends_with("Pe 3000: N = 500 or 2000 not finished"));
    let size = analysis("size-convergence", vec![small_only]);
    assert_eq!(
        by_id(&evaluate(&main, &[size]), "11a").verdict,
        Verdict::NotMeasured
    );
}

/// A synthetic analysis built to the paper's numbers: every claim agrees; then single
/// changes flip single claims. This checks every key and every criterion at once.
fn paper_like() -> (Analysis, Vec<Analysis>) {
    let mut by_pe: BTreeMap<u64, Vec<(String, f64, f64)>> = BTreeMap::new();
    let mut put = |pe: f64, k: &str, mean: f64, err: f64| {
        by_pe
            .entry(pe.to_bits())
            .or_default()
            .push((k.to_string(), mean, err));
    };
    let pes = [50.0, 100.0, 200.0, 500.0, 1000.0, 3000.0, 1e4];
    let visc = [2.0, 2.1, 2.3, 8.0, 12.0, 16.0, 17.0];
    let psi = [0.5, 0.5, 0.45, 0.05, 0.04, 0.04, 0.04];
    for ((&pe, v), p) in pes.iter().zip(visc).zip(psi) {
        put(pe, "viscosity", v, 0.1);
        put(pe, "string_order", p, 0.01);
    }
    for (pe, g) in [
        (100.0, 0.5),
        (500.0, 2.0),
        (1000.0, 3.0),
        (3000.0, 2.0),
        (1e4, 1.2),
    ] {
        put(pe, "criterion.gamma_tau_c", g, 0.01);
    }
    for (class, w) in [("extension", 0.95), ("compression", 0.85)] {
        put(100.0, &format!("voronoi_force.{class}.weight1"), w, 0.01);
        put(100.0, &format!("voronoi_force.{class}.f1"), 100.0, 1.0);
        put(100.0, &format!("voronoi_force.{class}.f2"), 300.0, 1.0);
        put(
            100.0,
            &format!("voronoi_force.{class}.delta_aic"),
            100.0,
            0.0,
        );
    }
    put(100.0, "contact_coordination", 3.0, 0.05);
    put(100.0, "percolating_fraction", 1.0, 0.0);
    for (i, pe) in THICK.into_iter().enumerate() {
        put(pe, "n1_over_pe", [-4.0, -6.0, -10.0][i], 0.5);
        put(
            pe,
            "stress_parts.coat_lubrication.n1_over_pe",
            [-3.0, -5.0, -8.0][i],
            0.5,
        );
        put(
            pe,
            "table1.contact.lub_class.total.n1_over_pe",
            [-10.0, -17.0, -33.0][i],
            1.0,
        );
        put(
            pe,
            "table1.contact.lub_class.extension_n1_share",
            0.66,
            0.02,
        );
        put(pe, "contact_coordination", [5.2, 5.7, 5.9][i], 0.02);
        put(pe, "voronoi.contact_fraction", 0.47, 0.005);
        put(pe, "percolating_fraction", 1.0, 0.0);
        put(pe, "local_phi.peak", 0.54, 0.0);
        put(pe, "local_phi.high_force_peak", 0.59, 0.0);
        for class in ["compression", "extension"] {
            let k = |what: &str| format!("voronoi_force.{class}.{what}");
            put(pe, &k("weight1"), 0.6, 0.01);
            put(pe, &k("f1"), 200.0, 1.0);
            put(pe, &k("f2"), 2000.0, 10.0);
            put(pe, &k("delta_aic"), 500.0, 0.0);
            put(pe, &k("contact_share_of_high_component"), 1.0, 0.0);
            put(pe, &k("high_responsibility_contact"), 0.8, 0.0);
            put(pe, &k("high_responsibility_other"), 0.2, 0.0);
        }
    }
    for &(pe, class, n1, v, x, y) in PAPER_TABLE1.iter() {
        let k = |what: &str| format!("table1.{}.lub_class.{class}.{what}", table1_subset(pe));
        put(pe, &k("n1_over_pe"), n1, 0.1);
        put(pe, &k("visco"), v, 0.1);
        put(pe, &k("fabric_x"), x, 0.01);
        put(pe, &k("fabric_y"), y, 0.01);
    }
    for pe in [1000.0, 3000.0] {
        put(pe, "gyration.force_above_q0.99.nu1", 1.05, 0.05);
        put(pe, "gyration.force_above_q0.99.nu2", 0.5, 0.05);
        put(pe, "gyration.force_above_q0.99.nu3", 0.45, 0.05);
    }
    put(
        3000.0,
        "deformation.force.min_affine_ratio_large",
        0.25,
        0.0,
    );
    put(3000.0, "deformation.force.affine_ratio_large", 0.8, 0.1);
    put(3000.0, "stress_history.correlation_strain", 0.1, 0.01);
    put(1000.0, "sq.peak.qx", 2.0, 0.1);
    put(1000.0, "sq.peak.qy", 0.5, 0.1);
    put(1000.0, "sq.high_force_peak.qx", 1.5, 0.1);
    put(1000.0, "sq.high_force_peak.qy", 0.0, 0.1);
    let mut main = analysis(
        "melrose2000",
        by_pe
            .iter()
            .map(|(pe, sc)| {
                let sc: Vec<(&str, f64, f64)> =
                    sc.iter().map(|(k, m, e)| (k.as_str(), *m, *e)).collect();
                point(f64::from_bits(*pe), 500, &sc)
            })
            .collect::<Vec<_>>(),
    );
    // S(q) maps at Pe 1000: a peak S = 3 at (2, 0.5) (within 30° of x) on a flat S = 1
    // low-q disc, the first ring at |q| = 7 outside the disc
    let map: Vec<SqPoint> = [
        (2.0, 0.5, 3.0),
        (0.0, 2.0, 1.0),
        (-1.0, -1.0, 1.0),
        (3.0, -2.0, 1.2),
        (7.0, 0.0, 5.0),
    ]
    .map(|(qx, qy, s)| SqPoint {
        qx,
        qy,
        s,
        count: 1,
    })
    .to_vec();
    for p in &mut main.points {
        if p.pe == 1000.0 {
            p.results.structure.map = map.clone();
            p.results.structure.high_force_map = map.clone();
        }
    }
    let vze = |v: f64, z: f64| [("viscosity", v, 0.5), ("contact_coordination", z, 0.02)];
    let size = analysis(
        "size-convergence",
        vec![
            point(1000.0, 500, &vze(12.0, 5.7)),
            point(1000.0, 2000, &vze(12.4, 5.71)),
        ],
    );
    let dt = |scale: &str, v: f64| {
        let mut p = point(
            1000.0,
            500,
            &[
                ("viscosity", v, 0.5),
                ("n1_over_pe", -6.0, 0.5),
                ("contact_coordination", 5.7, 0.02),
            ],
        );
        p.grid_point = vec![
            ("flow.pe".into(), "1000".into()),
            ("run.dt_scale".into(), scale.into()),
        ];
        p
    };
    let dt = analysis(
        "dt-check",
        vec![dt("0.5", 12.2), dt("1", 12.0), dt("2", 11.6)],
    );
    let hs = analysis(
        "hard-sphere-control",
        vec![
            point(100.0, 500, &[("viscosity", 2.0, 0.1)]),
            point(1e4, 500, &[("viscosity", 2.6, 0.1)]),
        ],
    );
    (main, vec![size, dt, hs])
}

#[test]
fn a_paper_like_analysis_agrees_with_every_claim_and_single_changes_flip_single_claims() {
    let (main, extra) = paper_like();
    let c = evaluate(&main, &extra);
    assert_eq!(c.len(), 27);
    let not_agree: Vec<_> = c.iter().filter(|c| c.verdict != Verdict::Agree).collect();
    assert!(not_agree.is_empty(), "{not_agree:#?}");
    let ids: std::collections::BTreeSet<&str> = c.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids.len(), c.len());

    let flipped = |path: &[&str], key: &str, mean: f64| {
        let mut m = main.clone();
        let pe: f64 = path[0].parse().unwrap();
        let p = m.points.iter_mut().find(|p| p.pe == pe).unwrap();
        set_mean(p, key, mean);
        let changed: Vec<String> = evaluate(&m, &extra)
            .into_iter()
            .filter(|c| c.verdict != Verdict::Agree)
            .map(|c| c.id)
            .collect();
        changed
    };
    assert_eq!(flipped(&["1000"], "contact_coordination", 6.1), ["5b"]);
    assert_eq!(
        flipped(
            &["500"],
            "table1.contact.lub_class.compression.fabric_x",
            -0.69
        ),
        ["6b"]
    );
    assert_eq!(
        flipped(&["500"], "table1.contact.lub_class.extension.visco", -1.0),
        ["6a", "6d"]
    );
    assert_eq!(flipped(&["10000"], "criterion.gamma_tau_c", 40.0), ["2b"]);
    assert_eq!(
        flipped(&["3000"], "local_phi.high_force_peak", 0.56),
        ["10"]
    );
    assert_eq!(flipped(&["1000"], "voronoi.contact_fraction", 0.60), ["5a"]);
    assert_eq!(flipped(&["200"], "string_order", 0.1), ["1b"]);
    assert_eq!(
        flipped(&["100"], "voronoi_force.extension.weight1", 0.7),
        ["4a"]
    );
    assert_eq!(
        flipped(&["1000"], "voronoi_force.compression.f2", 300.0),
        ["4b"]
    );
    assert_eq!(
        flipped(
            &["3000"],
            "table1.contact.lub_class.extension_n1_share",
            0.5
        ),
        ["6c"]
    );
    assert_eq!(
        flipped(&["1000"], "gyration.force_above_q0.99.nu2", 0.9),
        ["7"]
    );
    assert_eq!(
        flipped(&["3000"], "deformation.force.min_affine_ratio_large", 0.9),
        ["8a"]
    );
    assert_eq!(flipped(&["500"], "criterion.gamma_tau_c", 0.9), ["2a"]);
    assert_eq!(
        flipped(&["1000"], "stress_parts.coat_lubrication.n1_over_pe", -2.0),
        ["3b"]
    );
    assert_eq!(
        flipped(&["3000"], "stress_history.correlation_strain", 0.5),
        ["8b"]
    );
    // a peak off the flow axis, or no peak above the disc's median, fails claim 9
    for (qy, s) in [(2.0, 3.0), (0.5, 1.1)] {
        let mut m = main.clone();
        for p in &mut m.points {
            if p.pe == 1000.0 {
                p.results.structure.map[0] = SqPoint {
                    qx: 2.0,
                    qy,
                    s,
                    count: 1,
                };
            }
        }
        let c = evaluate(&m, &extra);
        assert_eq!(by_id(&c, "9").verdict, Verdict::Disagree, "{qy} {s}");
    }
    // Δt and hard-sphere control
    let mut e = extra.clone(); // 3 above 12 > 3·√(0.25 + 0.25) = 2.1
    set_mean(&mut e[1].points[0], "viscosity", 15.0);
    assert_eq!(
        by_id(&evaluate(&main, &e), "11b").verdict,
        Verdict::Disagree
    );
    let mut e = extra.clone();
    set_mean(&mut e[2].points[1], "viscosity", 5.0);
    assert_eq!(by_id(&evaluate(&main, &e), "12").verdict, Verdict::Disagree);
    // without the extra campaigns their claims are not measured
    let c = evaluate(&main, &[]);
    let missing: Vec<&str> = c
        .iter()
        .filter(|c| c.verdict == Verdict::NotMeasured)
        .map(|c| c.id.as_str())
        .collect();
    assert_eq!(missing, ["11a", "11b", "12"]);
}

#[test]
fn rendering_counts_verdicts_and_flags_unexplained_disagreements() {
    let c = vec![
        Claim {
            id: "1a".into(),
            claim: "c".into(),
            paper: "p".into(),
            ours: "o".into(),
            criterion: "k".into(),
            verdict: Verdict::Disagree,
        },
        Claim {
            id: "2b".into(),
            claim: "c".into(),
            paper: "p".into(),
            ours: "o".into(),
            criterion: "k".into(),
            verdict: Verdict::Disagree,
        },
    ];
    let notes: Notes = [("2b".to_string(), "the floor".to_string())].into();
    let text = render(&c, &notes);
    assert!(text.contains("0 agree, 2 disagree, 0 not measured"));
    assert!(text.contains("| **disagree** | (no note yet) |"));
    assert!(text.contains("| **disagree** | the floor |"));
    let c = vec![Claim {
        claim: "|N₁| grows".into(),
        ..c[0].clone()
    }];
    assert!(render(&c, &notes).contains("| 1a | \\|N₁\\| grows |"));
}

#[test]
fn side_tables_put_each_campaign_beside_the_main_point_at_its_pe_with_its_note() {
    let main = analysis(
        "melrose2000",
        vec![
            point(
                100.0,
                500,
                &[
                    ("viscosity", 1.63, 0.013),
                    ("contact_coordination", 2.67, 0.016),
                ],
            ),
            point(1000.0, 500, &[("viscosity", 57.6, 1.65)]),
        ],
    );
    let modes = analysis(
        "shear-modes",
        vec![
            point(100.0, 500, &[("viscosity", 4.81, 0.273)]),
            point(200.0, 500, &[("viscosity", 12.7, 0.173)]),
        ],
    );
    let empty = analysis("dt-check", vec![]);
    let notes: Notes = [("shear-modes".to_string(), "Thicker at low Pe.".to_string())].into();
    let text = render_campaigns(&main, &[modes, empty], &notes);
    assert!(text.contains("### Campaign `shear-modes` beside the main campaign"));
    // Pe 100 has a main point, Pe 200 none; N₁/Pe is missing on both sides
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| 1") || l.starts_with("| 2"))
        .collect();
    assert_eq!(rows.len(), 2, "{text}");
    assert!(rows[0].starts_with("| 100 | 500 |"), "{}", rows[0]);
    assert!(
        rows[0].contains("| 4.81 ± 0.273 | – | – | 1.63 ± 0.013 | – | 2.67 ± 0.016 |"),
        "{}",
        rows[0]
    );
    assert!(
        rows[1].ends_with("| 12.7 ± 0.173 | – | – | – | – | – |"),
        "{}",
        rows[1]
    );
    assert!(text.contains("\nThicker at low Pe.\n"));
    // a campaign with no points gets no table, and a campaign with no note no text
    assert!(!text.contains("dt-check"));
    let bare = render_campaigns(
        &main,
        &[analysis(
            "shear-modes",
            vec![point(100.0, 500, &[("viscosity", 4.81, 0.273)])],
        )],
        &Notes::new(),
    );
    assert!(!bare.contains("Thicker"));
}
