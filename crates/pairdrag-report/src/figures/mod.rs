//! Figures drawn with plotters, each written twice with the same drawing code: a PNG for the
//! report and an SVG of the same name beside it for print. The font (DejaVu Sans, its
//! licence beside it in `assets/`) is compiled into the binary, so labels render and are
//! measured alike on machines without system fonts.
//!
//! Every figure follows the same rules: tick labels by [`axis`] (one format per axis, powers
//! of ten on log axes), legends in a strip below the panels by [`layout`] (never over data),
//! and colour maps with a colour bar that says what the colour means.

pub mod axis;
mod curves;
mod flow_curve;
mod forces;
pub mod layout;
mod legend;
mod local_phi;
mod sq_map;
mod stress_history;

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use crate::{Analysis, AnalyzeError, PointEntry};

pub use curves::{curves_figure, Panel};

use axis::Axis;
use layout::{Layout, Rect};

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
/// Font sizes in pixels: tick labels, axis descriptions, legend, panel and figure titles.
const TICK_FONT: u32 = 14;
const AXIS_FONT: u32 = 16;
const LEGEND_FONT: u32 = 14;
const PANEL_FONT: u32 = 18;
const TITLE_FONT: u32 = 20;
/// Height of a figure's title strip.
const TITLE_STRIP: u32 = 36;

type Fail = AnalyzeError;

/// One written figure: its PNG's file name inside `figures/` (the SVG has the same base
/// name) and a caption for the report.
#[derive(Clone, Debug)]
pub struct Figure {
    pub file: String,
    pub caption: String,
    /// The grid point it belongs to (`None`: campaign-wide).
    pub point: Option<usize>,
}

/// The extension of the vector copy written beside every PNG.
pub const SVG: &str = "svg";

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

/// The width in pixels of `text` in the embedded font at `size`, as the layout needs it
/// before anything is drawn.
fn text_width(text: &str, size: u32) -> Result<u32, AnalyzeError> {
    ensure_font()?;
    FontDesc::new(FontFamily::Name(FAMILY), size as f64, FontStyle::Normal)
        .box_size(text)
        .map(|(w, _)| w)
        .map_err(|e| AnalyzeError::analysis(format!("cannot measure {text:?}: {e}")))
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

/// Colour k of the palette, lighter from its second round on so curves stay told apart.
fn colour(k: usize) -> RGBAColor {
    let c = PALETTE[k % PALETTE.len()];
    if k < PALETTE.len() {
        c.to_rgba()
    } else {
        c.mix(0.55)
    }
}

/// A figure's drawing, run once per backend so the PNG and the SVG are the same picture.
trait Picture {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Writes `picture` as the PNG `png` and the SVG of the same base name beside it.
fn write(png: &Path, picture: &impl Picture) -> Result<(), AnalyzeError> {
    let size = picture.size();
    {
        let e = plot_err(png);
        let root = BitMapBackend::new(png, size).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        picture.draw(&root).map_err(&e)?;
        root.present().map_err(&e)?;
    }
    let svg = png.with_extension(SVG);
    let e = plot_err(&svg);
    let root = SVGBackend::new(&svg, size).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    picture.draw(&root).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The part of `root` a layout rectangle covers.
fn area<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, r: Rect) -> DrawingArea<DB, Shift> {
    root.clone()
        .shrink((r.x, r.y), (r.w.max(1) as u32, r.h.max(1) as u32))
}

/// The figure title, centred in the layout's title strip.
fn draw_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    title: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if layout.title.h == 0 {
        return Ok(());
    }
    let style = TextStyle::from((FAMILY, TITLE_FONT)).pos(Pos::new(HPos::Center, VPos::Center));
    root.draw_text(
        title,
        &style,
        (layout.title.x + layout.title.w / 2, layout.title.h / 2 + 2),
    )
}

/// A chart whose two axes are [`Axis`], linear or logarithmic alike.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Axis, Axis>>;

/// A chart on `area` with the two axes, their tick labels by [`Axis::label`] and their
/// descriptions; the y label area is as wide as its widest label needs.
fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: Option<&str>,
    (x, x_desc): (&Axis, &str),
    (y, y_desc): (&Axis, &str),
    grid: bool,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    let tick_style = TextStyle::from((FAMILY, TICK_FONT));
    let mut widest = 0;
    for t in y.ticks() {
        widest = widest.max(area.estimate_text_size(&y.label(*t), &tick_style)?.0);
    }
    let mut builder = ChartBuilder::on(area);
    if let Some(t) = title {
        builder.caption(t, (FAMILY, PANEL_FONT));
    }
    let mut chart = builder
        .margin_top(8)
        .margin_bottom(4)
        .margin_left(6)
        .margin_right(22)
        .x_label_area_size(48)
        .y_label_area_size(widest + 42)
        .build_cartesian_2d(x.clone(), y.clone())?;
    let x_label = |v: &f64| x.label(*v);
    let y_label = |v: &f64| y.label(*v);
    let mut mesh = chart.configure_mesh();
    if !grid {
        mesh.disable_mesh();
    }
    mesh.x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FAMILY, TICK_FONT))
        .axis_desc_style((FAMILY, AXIS_FONT))
        .bold_line_style(BLACK.mix(0.22))
        .light_line_style(BLACK.mix(0.07))
        .draw()?;
    Ok(chart)
}

/// The points of `pts` inside the chart's axes, so nothing is drawn over the frame.
fn inside(x: &Axis, y: &Axis, pts: impl IntoIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let ok =
        |a: &Axis, v: f64| v.is_finite() && (!a.is_log() || v > 0.0) && v >= a.lo() && v <= a.hi();
    pts.into_iter()
        .filter(|p| ok(x, p.0) && ok(y, p.1))
        .collect()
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

/// Writes every figure, each as PNG and SVG; returns what was written, in report order.
pub fn draw_all(a: &Analysis, dir: &Path) -> Result<Vec<Figure>, AnalyzeError> {
    ensure_font()?;
    let mut out = Vec::new();
    out.push(flow_curve::draw(a, dir)?);
    for (k, p) in a.points.iter().enumerate() {
        let tag = point_tag(p);
        out.push(forces::draw(p, k, &dir.join(format!("forces_{tag}.png")))?);
        if let Some(f) = stress_history::draw(p, k, &dir.join(format!("stress_history_{tag}.png")))?
        {
            out.push(f);
        }
        if let Some(f) = sq_map::draw(p, k, &dir.join(format!("sq_{tag}.png")))? {
            out.push(f);
        }
        if let Some(f) = local_phi::draw(p, k, &dir.join(format!("local_phi_{tag}.png")))? {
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

#[cfg(test)]
mod tests;
