//! S(q) in the flow–gradient plane, frame averaged, on a logarithmic colour scale with its
//! colour bar: the bar is drawn from the same axis the cells take their colour from, so its
//! labels are the map's scale by construction.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axis::Axis;
use super::layout::{beside, place, Layout, Rect, Spec};
use super::{
    area, chart, draw_title, file_name, text_width, write, Figure, Picture, AXIS_FONT, FAMILY,
    TICK_FONT, TITLE_STRIP,
};
use crate::{AnalyzeError, PointEntry};
use pairdrag_analysis::structure::SqPoint;

/// The map's panel; the colour bar is added to its right.
const MAP: (u32, u32) = (700, 660);
/// The colour bar's label, also what the tests look for in the SVG.
pub const COLOUR_BAR_LABEL: &str = "S(q) (log scale)";
/// The bar's own width, the space left of it, and the steps it is drawn in.
const BAR: u32 = 26;
const BAR_LEFT: u32 = 18;
const BAR_STEPS: usize = 160;
/// The bar's tick marks and the space between a mark and its label.
const TICK_MARK: i32 = 5;
const TICK_GAP: i32 = 5;

/// Viridis at eight even stops (matplotlib's values): its lightness rises evenly, so the
/// map reads the same in grey print and to colour-blind readers.
const VIRIDIS: [(f64, f64, f64); 8] = [
    (68.0, 1.0, 84.0),
    (70.0, 50.0, 127.0),
    (54.0, 92.0, 141.0),
    (39.0, 127.0, 143.0),
    (31.0, 162.0, 136.0),
    (74.0, 194.0, 110.0),
    (160.0, 219.0, 57.0),
    (254.0, 232.0, 37.0),
];

/// The colour of fraction t ∈ [0, 1] of the scale, interpolated between the stops.
fn colour_of(t: f64) -> RGBColor {
    let u = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (u.floor() as usize).min(VIRIDIS.len() - 2);
    let f = u - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let lerp = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

struct SqMap<'a> {
    title: String,
    map: &'a [SqPoint],
    x: Axis,
    y: Axis,
    /// The colour scale: S on a log axis.
    s: Axis,
    dq: (f64, f64),
    layout: Layout,
    map_rect: Rect,
    bar_rect: Rect,
}

impl Picture for SqMap<'_> {
    fn size(&self) -> (u32, u32) {
        (self.layout.width, self.layout.height)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        draw_title(root, &self.layout, &self.title)?;
        let panel = area(root, self.map_rect);
        let mut c = chart(
            &panel,
            None,
            (&self.x, "q_x d (flow)"),
            (&self.y, "q_y d (gradient)"),
            false,
        )?;
        let (dqx, dqy) = self.dq;
        c.draw_series(self.map.iter().filter(|pt| pt.s > 0.0).map(|pt| {
            Rectangle::new(
                [
                    (pt.qx - 0.5 * dqx, pt.qy - 0.5 * dqy),
                    (pt.qx + 0.5 * dqx, pt.qy + 0.5 * dqy),
                ],
                colour_of(self.s.fraction(pt.s)).filled(),
            )
        }))?;
        // The first neighbour ring |q| = 2π/d, white with a dark edge to show on any colour.
        let ring: Vec<(f64, f64)> = (0..=180)
            .map(|i| {
                let a = i as f64 * std::f64::consts::PI / 90.0;
                let r = 2.0 * std::f64::consts::PI;
                (r * a.cos(), r * a.sin())
            })
            .collect();
        c.draw_series(LineSeries::new(
            ring.clone(),
            BLACK.mix(0.45).stroke_width(3),
        ))?;
        c.draw_series(LineSeries::new(ring, WHITE.stroke_width(1)))?;

        let bar_area = area(root, self.bar_rect);
        let s = &self.s;
        // The bar's plotting area lines up with the map's: same top margin, same bottom space.
        let mut bar = ChartBuilder::on(&bar_area)
            .margin_top(8)
            .margin_bottom(4)
            .margin_left(BAR_LEFT)
            .margin_right((self.bar_rect.w as u32).saturating_sub(BAR_LEFT + BAR))
            .x_label_area_size(48)
            .build_cartesian_2d(Axis::linear(0.0, 1.0, 1), s.clone())?;
        bar.draw_series((0..BAR_STEPS).map(|i| {
            let (t0, t1) = (
                i as f64 / BAR_STEPS as f64,
                (i + 1) as f64 / BAR_STEPS as f64,
            );
            Rectangle::new(
                [(0.0, s.at(t0)), (1.0, s.at(t1))],
                colour_of(0.5 * (t0 + t1)).filled(),
            )
        }))?;
        bar.draw_series([Rectangle::new(
            [(0.0, s.lo()), (1.0, s.hi())],
            BLACK.mix(0.6).stroke_width(1),
        )])?;
        // Ticks and labels drawn here rather than by the mesh, which would set a label's
        // tick mark so close to it that 10⁻¹ reads as −10⁻¹.
        let tick = TextStyle::from((FAMILY, TICK_FONT)).pos(Pos::new(HPos::Left, VPos::Center));
        for t in s.ticks() {
            let (px, py) = bar.backend_coord(&(1.0, *t));
            root.draw(&PathElement::new(
                vec![(px, py), (px + TICK_MARK, py)],
                BLACK.stroke_width(1),
            ))?;
            root.draw_text(&s.label(*t), &tick, (px + TICK_MARK + TICK_GAP, py))?;
        }
        // The label along the bar, right of its tick labels.
        let label = TextStyle::from((FAMILY, AXIS_FONT))
            .transform(FontTransform::Rotate90)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let (_, bar_bottom) = bar.backend_coord(&(0.0, s.lo()));
        let (_, bar_top) = bar.backend_coord(&(0.0, s.hi()));
        root.draw_text(
            COLOUR_BAR_LABEL,
            &label,
            (
                self.bar_rect.right() - 6 - AXIS_FONT as i32 / 2,
                (bar_top + bar_bottom) / 2,
            ),
        )?;
        Ok(())
    }
}

/// The smallest non-zero |q| component: the grid spacing of the map (1 when there is none).
fn spacing(values: impl Iterator<Item = f64>) -> f64 {
    values
        .map(f64::abs)
        .filter(|x| *x > 0.0 && x.is_finite())
        .min_by(f64::total_cmp)
        .unwrap_or(1.0)
}

/// Writes `sq_<point>.png` and `.svg` (none without a map).
pub(super) fn draw(p: &PointEntry, k: usize, path: &Path) -> Result<Option<Figure>, AnalyzeError> {
    let map = &p.results.structure.map;
    if map.is_empty() {
        return Ok(None);
    }
    let q = map
        .iter()
        .map(|pt| pt.qx.abs().max(pt.qy.abs()))
        .fold(0.0, f64::max);
    let dqx = spacing(map.iter().map(|pt| pt.qx));
    let dqy = spacing(map.iter().map(|pt| pt.qy));
    let s = Axis::over(map.iter().map(|pt| pt.s), true);
    let mut widest = 0;
    for t in s.ticks() {
        widest = widest.max(text_width(&s.label(*t), TICK_FONT)?);
    }
    let bar_w = BAR_LEFT + BAR + (TICK_MARK + TICK_GAP) as u32 + widest + 14 + AXIS_FONT + 10;
    let layout = place(&Spec {
        title: TITLE_STRIP,
        panel: (MAP.0 + bar_w, MAP.1),
        panels: 1,
        entries: Vec::new(),
        max_columns: 1,
    });
    let (map_rect, bar_rect) = beside(layout.panels[0], bar_w);
    let picture = SqMap {
        title: format!(
            "S(q_x, q_y), Pe = {}, N = {}",
            crate::labels::pe_label(p),
            p.n
        ),
        map,
        x: Axis::linear(-q - dqx, q + dqx, 6),
        y: Axis::linear(-q - dqy, q + dqy, 6),
        s,
        dq: (dqx, dqy),
        layout,
        map_rect,
        bar_rect,
    };
    write(path, &picture)?;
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
