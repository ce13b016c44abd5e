//! Side-by-side panels of named curves against a logarithmic x, with one legend for all
//! panels: a curve keeps its colour from panel to panel (the calibration's γ̇τ_c and h*
//! against Pe for every setting).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::Axis;
use super::layout::{place, Layout, Spec};
use super::legend::{self, Entry, Look, Marker};
use super::{area, chart, colour, ensure_font, inside, write, Picture};
use crate::AnalyzeError;

const PANEL: (u32, u32) = (620, 500);

/// One panel of [`curves_figure`]: a title, the y-axis label, log or linear y, an optional
/// horizontal reference line, and named curves of (x, y) points (x on a log axis).
pub struct Panel {
    pub title: String,
    pub y_desc: String,
    pub y_log: bool,
    pub reference: Option<f64>,
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

struct Curves<'a> {
    x_desc: &'a str,
    panels: &'a [Panel],
    axes: Vec<(Axis, Axis)>,
    /// Every curve name once, in order of first appearance: its index is its colour.
    names: Vec<&'a str>,
    entries: Vec<Entry>,
    layout: Layout,
}

impl Curves<'_> {
    fn colour_of(&self, name: &str) -> RGBAColor {
        colour(self.names.iter().position(|n| *n == name).unwrap_or(0))
    }
}

impl Picture for Curves<'_> {
    fn size(&self) -> (u32, u32) {
        (self.layout.width, self.layout.height)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        for ((rect, panel), (x, y)) in self.layout.panels.iter().zip(self.panels).zip(&self.axes) {
            let a = area(root, *rect);
            let mut c = chart(
                &a,
                Some(&panel.title),
                (x, self.x_desc),
                (y, &panel.y_desc),
                true,
            )?;
            if let Some(r) = panel.reference {
                c.draw_series(LineSeries::new(
                    inside(x, y, [(x.lo(), r), (x.hi(), r)]),
                    BLACK.mix(0.5).stroke_width(1),
                ))?;
            }
            for (name, pts) in &panel.curves {
                let color = self.colour_of(name);
                let pts = inside(x, y, pts.iter().copied());
                c.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?;
                c.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
            }
        }
        legend::draw(root, &self.layout, &self.entries)
    }
}

/// Writes the panels side by side as the PNG `path` and the SVG beside it.
pub fn curves_figure(path: &Path, x_desc: &str, panels: &[Panel]) -> Result<(), AnalyzeError> {
    ensure_font()?;
    let axes = panels
        .iter()
        .map(|panel| {
            let xs = panel.curves.iter().flat_map(|c| c.1.iter().map(|p| p.0));
            let ys = panel
                .curves
                .iter()
                .flat_map(|c| c.1.iter().map(|p| p.1))
                .chain(panel.reference);
            (Axis::over(xs, true), Axis::over(ys, panel.y_log))
        })
        .collect();
    let mut names: Vec<&str> = Vec::new();
    for c in panels.iter().flat_map(|p| &p.curves) {
        if !names.contains(&c.0.as_str()) {
            names.push(&c.0);
        }
    }
    let entries: Vec<Entry> = names
        .iter()
        .enumerate()
        .map(|(k, n)| Entry::new(Look::line_and_marker(colour(k), 2, Marker::Circle), *n))
        .collect();
    let layout = place(&Spec {
        title: 0,
        panel: PANEL,
        panels: panels.len().max(1),
        entries: legend::widths(&entries)?,
        max_columns: usize::MAX,
    });
    write(
        path,
        &Curves {
            x_desc,
            panels,
            axes,
            names,
            entries,
            layout,
        },
    )
}
