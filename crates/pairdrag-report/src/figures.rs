//! PNG figures drawn with plotters. The font (DejaVu Sans, its licence beside it in
//! `assets/`) is compiled into the binary, so labels render on machines without system fonts.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::CoordTranslate;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::{Analysis, AnalyzeError, PointEntry};

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// One written figure: its file name inside `figures/` and a caption for the report.
#[derive(Clone, Debug)]
pub struct Figure {
    pub file: String,
    pub caption: String,
    /// The grid point it belongs to (`None`: campaign-wide).
    pub point: Option<usize>,
}

fn ensure_font() -> Result<(), AnalyzeError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(AnalyzeError::analysis(
            "the embedded font could not be loaded",
        ))
    }
}

fn plot_err<E: std::fmt::Display>(file: &Path) -> impl Fn(E) -> AnalyzeError + '_ {
    move |e| AnalyzeError::analysis(format!("figure {}: {e}", file.display()))
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Axis tick labels: short, with an exponent only for very large or small values.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-2..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// File-name tag of a grid point, e.g. `phi0.54_pe1000_n200`, or `phi0.54_stress10_n200`
/// under stress control (the imposed σxy, not the realised Pe).
pub fn point_tag(p: &PointEntry) -> String {
    let f = pairdrag_io::format_f64;
    match p.shear_stress {
        None => format!("phi{}_pe{}_n{}", f(p.phi), f(p.pe), p.n),
        Some(s) => format!("phi{}_stress{}_n{}", f(p.phi), f(s), p.n),
    }
}

fn range_of(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        (lo / 1.5, hi * 1.5)
    } else {
        let pad = 0.08 * (hi - lo).max(1e-9 * hi.abs().max(1.0));
        (lo - pad, hi + pad)
    }
}

/// The legend box every figure uses.
fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
}

/// Axes with short tick labels and their descriptions (`grid`: draw the mesh lines).
fn draw_mesh<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    x_desc: &str,
    y_desc: &str,
    grid: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    DB::ErrorType: 'static,
{
    let mut mesh = chart.configure_mesh();
    if !grid {
        mesh.disable_mesh();
    }
    mesh.x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_labels(6)
        .y_labels(8)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FAMILY, 14))
        .draw()
}

/// Writes every figure; returns what was written, in report order.
pub fn draw_all(a: &Analysis, dir: &Path) -> Result<Vec<Figure>, AnalyzeError> {
    ensure_font()?;
    let mut out = Vec::new();
    out.push(flow_curve(a, dir)?);
    for (k, p) in a.points.iter().enumerate() {
        let tag = point_tag(p);
        out.push(forces(p, k, &dir.join(format!("forces_{tag}.png")))?);
        if let Some(f) = stress_history(p, k, &dir.join(format!("stress_history_{tag}.png")))? {
            out.push(f);
        }
        if let Some(f) = sq_map(p, k, &dir.join(format!("sq_{tag}.png")))? {
            out.push(f);
        }
        if let Some(f) = local_phi(p, k, &dir.join(format!("local_phi_{tag}.png")))? {
            out.push(f);
        }
    }
    Ok(out)
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Fig. 1 analogue: σxy/Pe, N1/Pe and N2/Pe against Pe, one curve per (φ, N).
fn flow_curve(a: &Analysis, dir: &Path) -> Result<Figure, AnalyzeError> {
    let path = dir.join("flow_curve.png");
    let e = plot_err(&path);
    let root = BitMapBackend::new(&path, (1500, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let panels = root.split_evenly((1, 3));
    let mut curves: Vec<(String, Vec<&PointEntry>)> = Vec::new();
    for p in &a.points {
        let label = format!("φ = {}, N = {}", pairdrag_io::format_f64(p.phi), p.n);
        match curves.iter_mut().find(|c| c.0 == label) {
            Some(c) => c.1.push(p),
            None => curves.push((label, vec![p])),
        }
    }
    for c in &mut curves {
        c.1.sort_by(|x, y| x.pe.total_cmp(&y.pe));
    }
    let (pe_lo, pe_hi) = range_of(a.points.iter().map(|p| p.pe), true);
    let quantities = [
        ("viscosity", "σxy/Pe (kT/d³ per unit Pe)", true),
        ("n1_over_pe", "N1/Pe", false),
        ("n2_over_pe", "N2/Pe", false),
    ];
    for (panel, (key, label, log)) in panels.iter().zip(quantities) {
        let value = |p: &PointEntry| p.results.scalars.get(key).copied();
        let bars: Vec<(f64, f64, f64)> = a
            .points
            .iter()
            .filter_map(|p| value(p).map(|v| (p.pe, v.mean, v.err.unwrap_or(0.0))))
            .collect();
        let (y_lo, y_hi) = range_of(bars.iter().flat_map(|b| [b.1 - b.2, b.1 + b.2, b.1]), log);
        let mut builder = ChartBuilder::on(panel);
        builder
            .caption(label, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                draw_mesh(&mut chart, "Pe", label, true).map_err(&e)?;
                for (k, (name, pts)) in curves.iter().enumerate() {
                    let color = PALETTE[k % PALETTE.len()];
                    let line: Vec<(f64, f64)> = pts
                        .iter()
                        .filter_map(|p| value(p).map(|v| (p.pe, v.mean)))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                        .map_err(&e)?
                        .label(name.clone())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                    chart
                        .draw_series(line.iter().map(|&pt| Circle::new(pt, 4, color.filled())))
                        .map_err(&e)?;
                    for p in pts {
                        if let Some(v) = value(p) {
                            let err = v.err.unwrap_or(0.0);
                            let lo = if log {
                                (v.mean - err).max(v.mean * 0.01)
                            } else {
                                v.mean - err
                            };
                            chart
                                .draw_series(std::iter::once(PathElement::new(
                                    vec![(p.pe, lo), (p.pe, v.mean + err)],
                                    color.stroke_width(1),
                                )))
                                .map_err(&e)?;
                        }
                    }
                }
                draw_legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(&e)?;
            }};
        }
        if log {
            draw!(builder
                .build_cartesian_2d((pe_lo..pe_hi).log_scale(), (y_lo..y_hi).log_scale())
                .map_err(&e)?);
        } else {
            draw!(builder
                .build_cartesian_2d((pe_lo..pe_hi).log_scale(), y_lo..y_hi)
                .map_err(&e)?);
        }
    }
    root.present().map_err(&e)?;
    Ok(Figure {
        file: file_name(&path),
        caption: "Flow curve (Fig. 1 analogue): σxy/Pe, N1/Pe, N2/Pe against Pe; error bars are standard errors over replicas.".into(),
        point: None,
    })
}

/// Fig. 2 analogue: semi-log P(|f|) of compression and extension bonds with the two-exponential
/// fits, and the contact bonds' share.
fn forces(p: &PointEntry, k: usize, path: &Path) -> Result<Figure, AnalyzeError> {
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let classes = &p.results.forces.classes;
    let (x_lo, x_hi) = range_of(
        classes.iter().flat_map(|c| c.density.iter().map(|d| d.0)),
        false,
    );
    let (y_lo, y_hi) = range_of(
        classes.iter().flat_map(|c| c.density.iter().map(|d| d.1)),
        true,
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("P(|f|), Pe = {}, N = {}", crate::labels::pe_label(p), p.n),
            (FAMILY, 22),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(0.0f64.max(x_lo)..x_hi, (y_lo..y_hi).log_scale())
        .map_err(&e)?;
    draw_mesh(&mut chart, "|f_lub| (kT/d)", "P(|f|) (d/kT)", true).map_err(&e)?;
    for (c, color) in classes.iter().zip([PALETTE[1], PALETTE[0]]) {
        chart
            .draw_series(
                c.density
                    .iter()
                    .filter(|d| d.1 > 0.0)
                    .map(|&d| Circle::new(d, 3, color.filled())),
            )
            .map_err(&e)?
            .label(format!("{} bonds ({})", c.class, c.bonds))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
        chart
            .draw_series(
                c.contact_density
                    .iter()
                    .filter(|d| d.1 > 0.0)
                    .map(|&d| TriangleMarker::new(d, 4, color.mix(0.5))),
            )
            .map_err(&e)?
            .label(format!("{} with coats in contact", c.class))
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 4, color.mix(0.5)));
        if let Some(f) = &c.two_exponentials {
            let steps = 200;
            let curve: Vec<(f64, f64)> = (0..=steps)
                .map(|s| x_lo.max(0.0) + (x_hi - x_lo.max(0.0)) * s as f64 / steps as f64)
                .map(|x| (x, f.density(x)))
                .filter(|pt| pt.1 >= y_lo && pt.1.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(curve, color.stroke_width(2)))
                .map_err(&e)?
                .label(format!(
                    "fit: w = {}, f1 = {}, f2 = {} kT/d",
                    tick(&f.weight1),
                    tick(&f.f1),
                    tick(&f.f2)
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(Figure {
        file: file_name(path),
        caption: format!(
            "Force distributions (Fig. 2 analogue), Pe = {}, N = {}: points are data (circles all bonds, triangles coats in contact), lines the two-exponential fits.",
            crate::labels::pe_label(p),
            p.n
        ),
        point: Some(k),
    })
}

/// Fig. 3 analogue: extreme eigenvalues of the per-particle stress of the tracked particles.
fn stress_history(p: &PointEntry, k: usize, path: &Path) -> Result<Option<Figure>, AnalyzeError> {
    let Some(h) = &p.results.stress_history else {
        return Ok(None);
    };
    let hist = &h.history;
    if hist.samples.len() < 2 {
        return Ok(None);
    }
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (x_lo, x_hi) = range_of(hist.samples.iter().map(|s| s.strain), false);
    let (y_lo, y_hi) = range_of(
        hist.samples
            .iter()
            .flat_map(|s| s.tracked.iter().flat_map(|t| [t.0, t.1])),
        false,
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Per-particle stress eigenvalues, Pe = {}, N = {}",
                crate::labels::pe_label(p),
                p.n
            ),
            (FAMILY, 22),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
        .map_err(&e)?;
    draw_mesh(&mut chart, "strain", "eigenvalue of S_i (kT)", true).map_err(&e)?;
    for (slot, particle) in hist.tracked.iter().enumerate() {
        let color = PALETTE[slot % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                hist.min_series(slot),
                color.stroke_width(2),
            ))
            .map_err(&e)?
            .label(format!("particle {particle}: λmin (solid), λmax (light)"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(LineSeries::new(hist.max_series(slot), color.mix(0.45)))
            .map_err(&e)?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(Some(Figure {
        file: file_name(path),
        caption: format!(
            "Stress history (Fig. 3 analogue), Pe = {}, N = {}: the most compressed particles at the window start.",
            crate::labels::pe_label(p),
            p.n
        ),
        point: Some(k),
    }))
}

/// A dark-blue → yellow ramp for t ∈ [0, 1].
fn ramp(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(20.0, 250.0), lerp(20.0, 220.0), lerp(90.0, 30.0))
}

/// S(q) in the flow–gradient plane, frame averaged, on a log colour scale.
fn sq_map(p: &PointEntry, k: usize, path: &Path) -> Result<Option<Figure>, AnalyzeError> {
    let map = &p.results.structure.map;
    if map.is_empty() {
        return Ok(None);
    }
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (760, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let q = map
        .iter()
        .map(|pt| pt.qx.abs().max(pt.qy.abs()))
        .fold(0.0, f64::max);
    let lengths_dq = |a: &[f64]| {
        let mut v: Vec<f64> = a.iter().map(|x| x.abs()).filter(|x| *x > 0.0).collect();
        v.sort_by(f64::total_cmp);
        v.first().copied().unwrap_or(1.0)
    };
    let dqx = lengths_dq(&map.iter().map(|pt| pt.qx).collect::<Vec<_>>());
    let dqy = lengths_dq(&map.iter().map(|pt| pt.qy).collect::<Vec<_>>());
    let (s_lo, s_hi) = range_of(map.iter().map(|pt| pt.s), true);
    let (l_lo, l_hi) = (s_lo.ln(), s_hi.ln());
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "S(q_x, q_y), Pe = {}, N = {} (log colour)",
                crate::labels::pe_label(p),
                p.n
            ),
            (FAMILY, 20),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-q - dqx..q + dqx, -q - dqy..q + dqy)
        .map_err(&e)?;
    draw_mesh(&mut chart, "q_x d (flow)", "q_y d (gradient)", false).map_err(&e)?;
    chart
        .draw_series(map.iter().filter(|pt| pt.s > 0.0).map(|pt| {
            let t = (pt.s.ln() - l_lo) / (l_hi - l_lo).max(1e-12);
            Rectangle::new(
                [
                    (pt.qx - 0.5 * dqx, pt.qy - 0.5 * dqy),
                    (pt.qx + 0.5 * dqx, pt.qy + 0.5 * dqy),
                ],
                ramp(t).filled(),
            )
        }))
        .map_err(&e)?;
    // The first neighbour ring |q| = 2π/d.
    let ring: Vec<(f64, f64)> = (0..=180)
        .map(|i| {
            let a = i as f64 * std::f64::consts::PI / 90.0;
            let r = 2.0 * std::f64::consts::PI;
            (r * a.cos(), r * a.sin())
        })
        .collect();
    chart
        .draw_series(LineSeries::new(ring, WHITE.stroke_width(1)))
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(Some(Figure {
        file: file_name(path),
        caption: format!(
            "S(q) in the flow–gradient plane, Pe = {}, N = {} (white circle: |q| d = 2π).",
            crate::labels::pe_label(p),
            p.n
        ),
        point: Some(k),
    }))
}

/// Local volume fraction histograms, all particles and high-force particles.
fn local_phi(p: &PointEntry, k: usize, path: &Path) -> Result<Option<Figure>, AnalyzeError> {
    let phi = &p.results.local_phi;
    if phi.histogram.is_empty() {
        return Ok(None);
    }
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (x_lo, x_hi) = range_of(
        phi.histogram
            .iter()
            .chain(&phi.high_force_histogram)
            .map(|h| h.0),
        false,
    );
    let (_, y_hi) = range_of(
        phi.histogram
            .iter()
            .chain(&phi.high_force_histogram)
            .map(|h| h.1),
        false,
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Local volume fraction, Pe = {}, N = {}",
                crate::labels::pe_label(p),
                p.n
            ),
            (FAMILY, 22),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x_lo..x_hi, 0.0..y_hi)
        .map_err(&e)?;
    draw_mesh(&mut chart, "φ_i = (π/6) / V_i", "probability density", true).map_err(&e)?;
    for (data, color, label) in [
        (
            &phi.histogram,
            PALETTE[0],
            format!("all particles ({})", phi.particles),
        ),
        (
            &phi.high_force_histogram,
            PALETTE[1],
            format!("high-force particles ({})", phi.high_force_particles),
        ),
    ] {
        chart
            .draw_series(LineSeries::new(data.clone(), color.stroke_width(2)))
            .map_err(&e)?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(Some(Figure {
        file: file_name(path),
        caption: format!(
            "Local volume fraction from the Voronoi cells, Pe = {}, N = {}.",
            crate::labels::pe_label(p),
            p.n
        ),
        point: Some(k),
    }))
}

/// One panel of [`curves_figure`]: a title, the y-axis label, log or linear y, an optional
/// horizontal reference line, and named curves of (x, y) points (x on a log axis).
pub struct Panel {
    pub title: String,
    pub y_desc: String,
    pub y_log: bool,
    pub reference: Option<f64>,
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

/// Side-by-side panels of curves against a logarithmic x (Pe), e.g. the calibration's γ̇τ_c
/// and h* against Pe for every setting.
pub fn curves_figure(path: &Path, x_desc: &str, panels: &[Panel]) -> Result<(), AnalyzeError> {
    ensure_font()?;
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (620 * panels.len() as u32, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, panel) in areas.iter().zip(panels) {
        let xs = panel.curves.iter().flat_map(|c| c.1.iter().map(|p| p.0));
        let (x_lo, x_hi) = range_of(xs, true);
        let ys = panel
            .curves
            .iter()
            .flat_map(|c| c.1.iter().map(|p| p.1))
            .chain(panel.reference);
        let (y_lo, y_hi) = range_of(ys, panel.y_log);
        let mut builder = ChartBuilder::on(area);
        builder
            .caption(&panel.title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                draw_mesh(&mut chart, x_desc, &panel.y_desc, true).map_err(&e)?;
                if let Some(r) = panel.reference {
                    chart
                        .draw_series(LineSeries::new(
                            vec![(x_lo, r), (x_hi, r)],
                            BLACK.mix(0.5).stroke_width(1),
                        ))
                        .map_err(&e)?;
                }
                for (k, (name, pts)) in panel.curves.iter().enumerate() {
                    let color = PALETTE[k % PALETTE.len()];
                    let dashed = k >= PALETTE.len();
                    let style = if dashed {
                        color.mix(0.6).stroke_width(2)
                    } else {
                        color.stroke_width(2)
                    };
                    chart
                        .draw_series(LineSeries::new(pts.clone(), style))
                        .map_err(&e)?
                        .label(name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                        .map_err(&e)?;
                }
                draw_legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(&e)?;
            }};
        }
        if panel.y_log {
            draw!(builder
                .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())
                .map_err(&e)?);
        } else {
            draw!(builder
                .build_cartesian_2d((x_lo..x_hi).log_scale(), y_lo..y_hi)
                .map_err(&e)?);
        }
    }
    root.present().map_err(&e)?;
    Ok(())
}
