//! Local volume fraction histograms from the Voronoi cells: all particles and the high-force
//! ones.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::{padded_range, Axis};
use super::layout::{place, Layout, Spec};
use super::legend::{self, Entry, Look};
use super::{
    area, chart, draw_title, file_name, inside, write, Figure, Picture, PALETTE, TITLE_STRIP,
};
use crate::{AnalyzeError, PointEntry};

const PANEL: (u32, u32) = (900, 540);

struct LocalPhi<'a> {
    title: String,
    series: Vec<(&'a [(f64, f64)], RGBAColor)>,
    x: Axis,
    y: Axis,
    entries: Vec<Entry>,
    layout: Layout,
}

impl Picture for LocalPhi<'_> {
    fn size(&self) -> (u32, u32) {
        (self.layout.width, self.layout.height)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        draw_title(root, &self.layout, &self.title)?;
        let panel = area(root, self.layout.panels[0]);
        let (x, y) = (&self.x, &self.y);
        let mut c = chart(
            &panel,
            None,
            (x, "φ_i = (π/6) / V_i"),
            (y, "probability density"),
            true,
        )?;
        for (data, color) in &self.series {
            c.draw_series(LineSeries::new(
                inside(x, y, data.iter().copied()),
                color.stroke_width(2),
            ))?;
        }
        legend::draw(root, &self.layout, &self.entries)
    }
}

/// Writes `local_phi_<point>.png` and `.svg` (none without a histogram).
pub(super) fn draw(p: &PointEntry, k: usize, path: &Path) -> Result<Option<Figure>, AnalyzeError> {
    let phi = &p.results.local_phi;
    if phi.histogram.is_empty() {
        return Ok(None);
    }
    let both = || phi.histogram.iter().chain(&phi.high_force_histogram);
    let x = Axis::over(both().map(|h| h.0), false);
    let (_, y_hi) = padded_range(both().map(|h| h.1), false);
    let y = Axis::linear(0.0, y_hi.max(1e-12), 6);
    let series = vec![
        (&phi.histogram[..], PALETTE[0].to_rgba()),
        (&phi.high_force_histogram[..], PALETTE[1].to_rgba()),
    ];
    let entries = vec![
        Entry::new(
            Look::line(series[0].1, 2),
            format!("all particles ({})", phi.particles),
        ),
        Entry::new(
            Look::line(series[1].1, 2),
            format!("high-force particles ({})", phi.high_force_particles),
        ),
    ];
    let layout = place(&Spec {
        title: TITLE_STRIP,
        panel: PANEL,
        panels: 1,
        entries: legend::widths(&entries)?,
        max_columns: usize::MAX,
    });
    let picture = LocalPhi {
        title: format!(
            "Local volume fraction, Pe = {}, N = {}",
            crate::labels::pe_label(p),
            p.n
        ),
        series,
        x,
        y,
        entries,
        layout,
    };
    write(path, &picture)?;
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
