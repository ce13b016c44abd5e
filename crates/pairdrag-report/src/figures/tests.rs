//! The figures of a synthetic analysis, drawn for real: both formats of every figure, the
//! colour bar of S(q), the log–log panel of P(f), the legends below the panels and one number
//! format on the axes, read back from the SVG text.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use pairdrag_analysis::fit::{ExpFit, TwoExpFit};
use pairdrag_analysis::particle_stress::{StressExtremes, StressHistory, StressSample};
use pairdrag_analysis::structure::SqPoint;

use super::sq_map::COLOUR_BAR_LABEL;
use super::*;
use crate::results::{ClassFit, Estimate, HistoryResults, Results};
use crate::AnalyzeOptions;

fn estimate(mean: f64, err: f64) -> Estimate {
    Estimate {
        mean,
        err: Some(err),
    }
}

fn two_exponentials(w: f64, f1: f64, f2: f64) -> TwoExpFit {
    TwoExpFit {
        f_min: 0.0,
        bin_width: 10.0,
        weight1: w,
        weight1_err: 0.01,
        f1,
        f1_err: 1.0,
        f2,
        f2_err: 1.0,
        amplitude1: w / f1,
        amplitude2: (1.0 - w) / f2,
        n: 1000,
        log_likelihood: -1.0,
        aic: 8.0,
        single: ExpFit {
            f_cut: 0.0,
            scale: f2,
            scale_err: 1.0,
            n: 1000,
            log_likelihood: -2.0,
            aic: 6.0,
        },
        delta_aic: 20.0,
        converged: true,
    }
}

/// One class's P(|f|) on 10 kT/d bins from 5 to 4995 kT/d: the fit's density, and a tenth of
/// it for the contacts.
fn class(name: &str, fit: Option<TwoExpFit>, scale: f64) -> ClassFit {
    let density: Vec<(f64, f64)> = (0..500)
        .map(|k| 5.0 + 10.0 * k as f64)
        .map(|f| {
            (
                f,
                0.3 / scale * (-f / scale).exp() + 0.7e-3 * (-f / 900.0).exp(),
            )
        })
        .collect();
    ClassFit {
        class: name.into(),
        bonds: 123_456,
        contact_bonds: 7_890,
        contact_density: density.iter().map(|d| (d.0, 0.1 * d.1)).collect(),
        density,
        two_exponentials_error: fit.is_none().then(|| "did not converge".into()),
        two_exponentials: fit,
        ..ClassFit::default()
    }
}

fn point(pe: f64, scale: f64) -> PointEntry {
    let mut r = Results {
        scalars: BTreeMap::from([
            ("viscosity".to_string(), estimate(1.2 * pe.sqrt(), 0.3)),
            ("n1_over_pe".to_string(), estimate(-0.01 * pe, 0.5)),
            ("n2_over_pe".to_string(), estimate(-0.004 * pe, 0.2)),
        ]),
        ..Results::default()
    };
    r.forces.classes = vec![
        class(
            "compression",
            Some(two_exponentials(0.3, scale, 900.0)),
            scale,
        ),
        class("extension", None, scale),
    ];
    // S(q) on a 0.5-spaced grid inside |q| ≤ 9, a ring near 2π
    let mut map = Vec::new();
    for i in -18..=18 {
        for j in -18..=18 {
            let (qx, qy) = (0.5 * i as f64, 0.5 * j as f64);
            let q = qx.hypot(qy);
            if q > 0.0 && q <= 9.0 {
                let s = 0.05 + 2.5 * (-(q - 7.0).powi(2)).exp();
                map.push(SqPoint {
                    qx,
                    qy,
                    s,
                    count: 4,
                });
            }
        }
    }
    r.structure.map = map;
    r.local_phi.particles = 6400;
    r.local_phi.high_force_particles = 320;
    r.local_phi.histogram = (0..50)
        .map(|k| 0.3 + 0.01 * k as f64)
        .map(|p| (p, 8.0 * (-((p - 0.55) / 0.05).powi(2)).exp()))
        .collect();
    r.local_phi.high_force_histogram = r
        .local_phi
        .histogram
        .iter()
        .map(|h| (h.0 + 0.03, 1.1 * h.1))
        .collect();
    let samples = (0..40)
        .map(|k| {
            let x = k as f64;
            StressSample {
                strain: 18.0 + 0.05 * x,
                tracked: (0..3)
                    .map(|p| {
                        let wobble = (x * 0.7 + p as f64).sin();
                        (-2.0e5 * pe * (1.0 + wobble), 1.0e5 * pe * wobble)
                    })
                    .collect(),
                extremes: StressExtremes {
                    most_compressive: -4.0e5 * pe,
                    most_tensile: 1.0e5 * pe,
                    argmin: 0,
                    argmax: 1,
                },
            }
        })
        .collect();
    r.stress_history = Some(HistoryResults {
        start_strain: 18.0,
        correlation_strain: Some(0.1),
        extreme_correlation_strain: None,
        history: StressHistory {
            tracked: vec![12, 7, 40],
            samples,
        },
    });
    PointEntry {
        grid_point: vec![("flow.pe".into(), pe.to_string())],
        phi: 0.54,
        pe,
        shear_stress: None,
        shear_modes: false,
        n: 64,
        replicas: 2,
        runs: vec![],
        results: r,
    }
}

fn analysis() -> Analysis {
    Analysis {
        source: PathBuf::from("synthetic"),
        campaign: Some("synthetic".into()),
        options: AnalyzeOptions::default(),
        bond_rows: 0,
        wall_seconds: 0.0,
        bond_rows_per_second: 0.0,
        points: vec![point(100.0, 60.0), point(1000.0, 400.0)],
        runs: vec![],
        skipped: vec![],
        failed: vec![],
    }
}

fn drawn() -> (tempfile::TempDir, Vec<Figure>) {
    let dir = tempfile::tempdir().unwrap();
    let figures = draw_all(&analysis(), dir.path()).unwrap();
    (dir, figures)
}

fn svg_of(dir: &Path, png: &str) -> String {
    std::fs::read_to_string(dir.join(Path::new(png).with_extension(SVG))).unwrap()
}

/// The content and the y attribute of every `<text>` element of an SVG written by plotters.
fn texts(svg: &str) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(start) = rest.find("<text") {
        let tag_end = start + rest[start..].find('>').unwrap();
        let tag = &rest[start..tag_end];
        let close = tag_end + rest[tag_end..].find("</text>").unwrap();
        let content = rest[tag_end + 1..close].trim().to_string();
        let y = tag
            .split(" y=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or(f64::NAN);
        out.push((content, y));
        rest = &rest[close..];
    }
    out
}

/// The width and height in the PNG header.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert!(
        b.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is no PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn every_figure_is_written_as_png_and_svg_of_one_size() {
    let (dir, figures) = drawn();
    // the flow curve, then per point forces, stress history, S(q), local φ
    assert_eq!(figures.len(), 1 + 2 * 4);
    let mut on_disk: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    on_disk.sort();
    let mut expected: Vec<String> = figures
        .iter()
        .flat_map(|f| [f.file.clone(), f.file.replace(".png", ".svg")])
        .collect();
    expected.sort();
    assert_eq!(on_disk, expected);
    for f in &figures {
        assert!(f.file.ends_with(".png"), "{}", f.file);
        let (w, h) = png_size(&dir.path().join(&f.file));
        let svg = svg_of(dir.path(), &f.file);
        assert!(
            svg.starts_with(&format!("<svg width=\"{w}\" height=\"{h}\"")),
            "{}: {}",
            f.file,
            &svg[..80.min(svg.len())]
        );
    }
}

#[test]
fn the_sq_map_has_a_labelled_colour_bar() {
    let (dir, figures) = drawn();
    let sq = figures.iter().find(|f| f.file.starts_with("sq_")).unwrap();
    let svg = svg_of(dir.path(), &sq.file);
    let t = texts(&svg);
    assert!(t.iter().any(|(c, _)| c == COLOUR_BAR_LABEL), "{t:?}");
    // S from 0.05 to 2.55: the bar's ticks 0.1, 0.2, 0.5, 1, 2 are all labelled
    for label in ["0.1", "0.2", "0.5", "1", "2"] {
        assert!(
            t.iter().any(|(c, _)| c == label),
            "no bar tick {label}: {t:?}"
        );
    }
    // the bar's gradient: one rectangle per step, on top of the map's cells
    let cells = analysis().points[0].results.structure.map.len();
    assert!(svg.matches("<rect").count() >= cells + 160);
}

#[test]
fn the_force_figure_has_a_log_log_panel_beside_the_semi_log_one() {
    let (dir, figures) = drawn();
    let forces = figures
        .iter()
        .find(|f| f.file.starts_with("forces_"))
        .unwrap();
    let (w, _) = png_size(&dir.path().join(&forces.file));
    assert!(w >= 2 * 700, "{w}");
    let t = texts(&svg_of(dir.path(), &forces.file));
    for title in ["semi-log", "log–log"] {
        assert!(t.iter().any(|(c, _)| c == title), "no {title} panel: {t:?}");
    }
    // |f| from 5 to 4995 kT/d on the log axis: its powers of ten are labelled
    for label in ["10¹", "10²", "10³"] {
        assert!(t.iter().any(|(c, _)| c == label), "no {label}: {t:?}");
    }
    // the class without a fit says so in the legend
    assert!(t
        .iter()
        .any(|(c, _)| c == "extension: no two-exponential fit"));
    assert!(t
        .iter()
        .any(|(c, _)| c.starts_with("fit: w = 0.300, f₁ = 60.0, f₂ = 900")));
}

#[test]
fn legends_are_drawn_below_the_panels() {
    let (dir, figures) = drawn();
    // (figure, a legend text, the panels' bottom edge in pixels)
    let cases = [
        ("flow_curve", "φ = 0.54, N = 64", 440.0),
        (
            "forces_",
            "compression bonds (123456)",
            (TITLE_STRIP + 520) as f64,
        ),
        ("stress_history_", "particle 12", (TITLE_STRIP + 540) as f64),
        (
            "local_phi_",
            "all particles (6400)",
            (TITLE_STRIP + 540) as f64,
        ),
    ];
    for (prefix, legend, bottom) in cases {
        let f = figures.iter().find(|f| f.file.starts_with(prefix)).unwrap();
        let t = texts(&svg_of(dir.path(), &f.file));
        let (_, y) = t
            .iter()
            .find(|(c, _)| c == legend)
            .unwrap_or_else(|| panic!("{legend:?} not in {}: {t:?}", f.file));
        assert!(
            *y > bottom,
            "{}: legend at y = {y}, panels end at {bottom}",
            f.file
        );
    }
}

#[test]
fn no_label_is_written_in_computer_exponent_notation() {
    let (dir, figures) = drawn();
    for f in &figures {
        for (c, _) in texts(&svg_of(dir.path(), &f.file)) {
            let b = c.as_bytes();
            let computer = (1..b.len().saturating_sub(1)).any(|i| {
                b[i] == b'e'
                    && b[i - 1].is_ascii_digit()
                    && (b[i + 1].is_ascii_digit() || b[i + 1] == b'-' || b[i + 1] == b'+')
            });
            assert!(!computer, "{}: {c:?}", f.file);
        }
    }
}

#[test]
fn curve_panels_share_one_legend_and_write_both_formats() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("curves.png");
    let curve = |k: f64| (1..=5).map(|i| (10f64.powi(i), k * i as f64)).collect();
    let panels: Vec<Panel> = ["left", "right"]
        .into_iter()
        .map(|title| Panel {
            title: title.into(),
            y_desc: "y".into(),
            y_log: title == "left",
            reference: Some(1.0),
            curves: (1..=8)
                .map(|k| (format!("setting {k}"), curve(k as f64)))
                .collect(),
        })
        .collect();
    curves_figure(&path, "Pe", &panels).unwrap();
    let (_, h) = png_size(&path);
    let t = texts(&svg_of(dir.path(), "curves.png"));
    for k in 1..=8 {
        let name = format!("setting {k}");
        let ys: Vec<f64> = t.iter().filter(|(c, _)| *c == name).map(|c| c.1).collect();
        assert_eq!(ys.len(), 1, "{name} in the legend once: {ys:?}");
        assert!(ys[0] > 500.0 && ys[0] < h as f64, "{name} at {ys:?}");
    }
}
