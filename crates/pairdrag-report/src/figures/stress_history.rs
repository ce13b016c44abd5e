//! The stress history (the paper's Fig. 3): the extreme eigenvalues of the per-particle
//! stress of the particles most compressed at the start of the window.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::Axis;
use super::layout::{place, Layout, Spec};
use super::legend::{self, Entry, Look};
use super::{
    area, chart, colour, draw_title, file_name, inside, write, Figure, Picture, TITLE_STRIP,
};
use crate::{AnalyzeError, PointEntry};

const PANEL: (u32, u32) = (900, 540);
/// λmax is drawn in the particle's colour at this opacity, λmin opaque.
const LIGHT: f64 = 0.4;

struct History<'a> {
    title: String,
    history: &'a pairdrag_analysis::particle_stress::StressHistory,
    x: Axis,
    y: Axis,
    entries: Vec<Entry>,
    layout: Layout,
}

impl Picture for History<'_> {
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
            (x, "strain"),
            (y, "eigenvalue of S_i (kT)"),
            true,
        )?;
        for slot in 0..self.history.tracked.len() {
            let color = colour(slot);
            c.draw_series(LineSeries::new(
                inside(x, y, self.history.max_series(slot)),
                color.mix(LIGHT).stroke_width(1),
            ))?;
        }
        for slot in 0..self.history.tracked.len() {
            c.draw_series(LineSeries::new(
                inside(x, y, self.history.min_series(slot)),
                colour(slot).stroke_width(2),
            ))?;
        }
        legend::draw(root, &self.layout, &self.entries)
    }
}

/// Writes `stress_history_<point>.png` and `.svg` (none without a history of two samples).
pub(super) fn draw(p: &PointEntry, k: usize, path: &Path) -> Result<Option<Figure>, AnalyzeError> {
    let Some(h) = &p.results.stress_history else {
        return Ok(None);
    };
    let hist = &h.history;
    if hist.samples.len() < 2 {
        return Ok(None);
    }
    let x = Axis::over(hist.samples.iter().map(|s| s.strain), false);
    let y = Axis::over(
        hist.samples
            .iter()
            .flat_map(|s| s.tracked.iter().flat_map(|t| [t.0, t.1])),
        false,
    );
    let mut entries: Vec<Entry> = hist
        .tracked
        .iter()
        .enumerate()
        .map(|(slot, particle)| {
            Entry::new(Look::line(colour(slot), 2), format!("particle {particle}"))
        })
        .collect();
    let grey = BLACK.mix(0.7);
    entries.push(Entry::new(Look::line(grey, 2), "λmin (opaque)"));
    entries.push(Entry::new(Look::line(grey.mix(LIGHT), 1), "λmax (light)"));
    let layout = place(&Spec {
        title: TITLE_STRIP,
        panel: PANEL,
        panels: 1,
        entries: legend::widths(&entries)?,
        max_columns: usize::MAX,
    });
    let picture = History {
        title: format!(
            "Per-particle stress eigenvalues, Pe = {}, N = {}",
            crate::labels::pe_label(p),
            p.n
        ),
        history: hist,
        x,
        y,
        entries,
        layout,
    };
    write(path, &picture)?;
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
