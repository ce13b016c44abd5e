//! The force distributions (the paper's Fig. 2): P(|f|) of compression and extension bonds
//! with their two-exponential fits, semi-log (where an exponential is a straight line) beside
//! log–log (where a power law would be, and where the low forces are resolved).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::{number, Axis};
use super::layout::{place, Layout, Spec};
use super::legend::{self, Entry, Look, Marker};
use super::{
    area, chart, draw_title, file_name, inside, write, Figure, Picture, PALETTE, TITLE_STRIP,
};
use crate::results::ClassFit;
use crate::{AnalyzeError, PointEntry};

/// Panel size: two side by side make 1400 px.
const PANEL: (u32, u32) = (700, 520);
/// Points of each fitted curve.
const CURVE_POINTS: usize = 240;

struct Forces<'a> {
    title: String,
    classes: &'a [ClassFit],
    colors: Vec<RGBAColor>,
    /// Semi-log: linear |f| from 0; log–log: log |f| over the positive bins.
    x_lin: Axis,
    x_log: Axis,
    y: Axis,
    entries: Vec<Entry>,
    layout: Layout,
}

impl<'a> Forces<'a> {
    fn new(p: &'a PointEntry) -> Result<Forces<'a>, AnalyzeError> {
        let classes = &p.results.forces.classes[..];
        let colors: Vec<RGBAColor> = (0..classes.len())
            .map(|k| {
                [PALETTE[1], PALETTE[0]]
                    .get(k)
                    .copied()
                    .unwrap_or(PALETTE[k % 6])
            })
            .map(|c| c.to_rgba())
            .collect();
        let all = || {
            classes
                .iter()
                .flat_map(|c| c.density.iter().chain(&c.contact_density))
                .filter(|d| d.1 > 0.0)
        };
        let (_, f_hi) = super::axis::padded_range(all().map(|d| d.0), false);
        let x_lin = Axis::linear(0.0, f_hi.max(1e-12), 6);
        let x_log = Axis::over(all().map(|d| d.0), true);
        let y = Axis::over(all().map(|d| d.1), true);
        let mut entries = Vec::new();
        for (c, &color) in classes.iter().zip(&colors) {
            entries.push(Entry::new(
                Look::marker(color, Marker::Circle),
                format!("{} bonds ({})", c.class, c.bonds),
            ));
            entries.push(Entry::new(
                Look::marker(color.mix(0.5), Marker::Triangle),
                format!("{}, coats in contact ({})", c.class, c.contact_bonds),
            ));
            entries.push(match &c.two_exponentials {
                Some(f) => Entry::new(
                    Look::line(color, 2),
                    format!(
                        "fit: w = {}, f₁ = {}, f₂ = {} kT/d",
                        number(f.weight1),
                        number(f.f1),
                        number(f.f2)
                    ),
                ),
                None => Entry::text(format!("{}: no two-exponential fit", c.class)),
            });
        }
        let layout = place(&Spec {
            title: TITLE_STRIP,
            panel: PANEL,
            panels: 2,
            entries: legend::widths(&entries)?,
            max_columns: classes.len().max(1),
        });
        Ok(Forces {
            title: format!("P(|f|), Pe = {}, N = {}", crate::labels::pe_label(p), p.n),
            classes,
            colors,
            x_lin,
            x_log,
            y,
            entries,
            layout,
        })
    }
}

impl Picture for Forces<'_> {
    fn size(&self) -> (u32, u32) {
        (self.layout.width, self.layout.height)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        draw_title(root, &self.layout, &self.title)?;
        let panels = [("semi-log", &self.x_lin), ("log–log", &self.x_log)];
        for (rect, (name, x)) in self.layout.panels.iter().zip(panels) {
            let panel = area(root, *rect);
            let y = &self.y;
            let mut c = chart(
                &panel,
                Some(name),
                (x, "|f_lub| (kT/d)"),
                (y, "P(|f|) (d/kT)"),
                true,
            )?;
            for (class, &color) in self.classes.iter().zip(&self.colors) {
                let pts = inside(x, y, class.density.iter().copied());
                c.draw_series(pts.iter().map(|&d| Circle::new(d, 3, color.filled())))?;
                let contact = inside(x, y, class.contact_density.iter().copied());
                let faint = color.mix(0.5);
                c.draw_series(
                    contact
                        .iter()
                        .map(|&d| TriangleMarker::new(d, 5, faint.filled())),
                )?;
                if let Some(f) = &class.two_exponentials {
                    let curve = inside(
                        x,
                        y,
                        x.samples(CURVE_POINTS)
                            .into_iter()
                            .map(|v| (v, f.density(v))),
                    );
                    c.draw_series(LineSeries::new(curve, color.stroke_width(2)))?;
                }
            }
        }
        legend::draw(root, &self.layout, &self.entries)
    }
}

/// Writes `forces_<point>.png` and `.svg`.
pub(super) fn draw(p: &PointEntry, k: usize, path: &Path) -> Result<Figure, AnalyzeError> {
    write(path, &Forces::new(p)?)?;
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
