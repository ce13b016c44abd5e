//! The flow curve (the paper's Fig. 1): σxy/Pe, N₁/Pe and N₂/Pe against Pe, one curve per
//! (φ, N), with one legend for the three panels.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axis::Axis;
use super::layout::{place, Layout, Spec};
use super::legend::{self, Entry, Look, Marker};
use super::{area, chart, colour, file_name, inside, write, Figure, Picture};
use crate::{Analysis, AnalyzeError, PointEntry};

/// Panel size: three side by side make 1500 px.
const PANEL: (u32, u32) = (500, 440);

struct Quantity {
    key: &'static str,
    title: &'static str,
    y_desc: &'static str,
    y: Axis,
}

struct FlowCurve<'a> {
    curves: Vec<(String, Vec<&'a PointEntry>)>,
    x: Axis,
    quantities: Vec<Quantity>,
    entries: Vec<Entry>,
    layout: Layout,
}

fn value(p: &PointEntry, key: &str) -> Option<(f64, f64)> {
    p.results
        .scalars
        .get(key)
        .map(|v| (v.mean, v.err.unwrap_or(0.0)))
}

impl<'a> FlowCurve<'a> {
    fn new(a: &'a Analysis) -> Result<FlowCurve<'a>, AnalyzeError> {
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
        let x = Axis::over(a.points.iter().map(|p| p.pe), true);
        let quantities = [
            ("viscosity", "σxy/Pe", "σxy/Pe (kT/d³)", true),
            ("n1_over_pe", "N₁/Pe", "N₁/Pe (kT/d³)", false),
            ("n2_over_pe", "N₂/Pe", "N₂/Pe (kT/d³)", false),
        ]
        .into_iter()
        .map(|(key, title, y_desc, log)| {
            let ends = a
                .points
                .iter()
                .filter_map(|p| value(p, key))
                .flat_map(|(m, e)| [m - e, m, m + e]);
            Quantity {
                key,
                title,
                y_desc,
                y: Axis::over(ends, log),
            }
        })
        .collect();
        let entries: Vec<Entry> = curves
            .iter()
            .enumerate()
            .map(|(k, c)| Entry::new(Look::line_and_marker(colour(k), 2, Marker::Circle), &c.0))
            .collect();
        let layout = place(&Spec {
            title: 0,
            panel: PANEL,
            panels: 3,
            entries: legend::widths(&entries)?,
            max_columns: usize::MAX,
        });
        Ok(FlowCurve {
            curves,
            x,
            quantities,
            entries,
            layout,
        })
    }
}

impl Picture for FlowCurve<'_> {
    fn size(&self) -> (u32, u32) {
        (self.layout.width, self.layout.height)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        for (rect, q) in self.layout.panels.iter().zip(&self.quantities) {
            let panel = area(root, *rect);
            let mut c = chart(
                &panel,
                Some(q.title),
                (&self.x, "Pe"),
                (&q.y, q.y_desc),
                true,
            )?;
            let (x, y) = (&self.x, &q.y);
            if !y.is_log() && y.lo() < 0.0 && y.hi() > 0.0 {
                c.draw_series(LineSeries::new(
                    vec![(x.lo(), 0.0), (x.hi(), 0.0)],
                    BLACK.mix(0.6).stroke_width(1),
                ))?;
            }
            for (k, (_, pts)) in self.curves.iter().enumerate() {
                let color = colour(k);
                let line = inside(
                    x,
                    y,
                    pts.iter()
                        .filter_map(|p| value(p, q.key).map(|v| (p.pe, v.0))),
                );
                for p in pts {
                    let Some((m, e)) = value(p, q.key) else {
                        continue;
                    };
                    if e <= 0.0 || !e.is_finite() {
                        continue;
                    }
                    let lo = (m - e).max(y.lo());
                    let hi = (m + e).min(y.hi());
                    if inside(x, y, [(p.pe, m)]).is_empty() || hi <= lo {
                        continue;
                    }
                    let style = color.stroke_width(1);
                    c.draw_series([PathElement::new(vec![(p.pe, lo), (p.pe, hi)], style)])?;
                    c.draw_series([lo, hi].map(|end| {
                        EmptyElement::at((p.pe, end))
                            + PathElement::new(vec![(-4, 0), (4, 0)], style)
                    }))?;
                }
                c.draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))?;
                c.draw_series(line.iter().map(|&pt| Circle::new(pt, 4, color.filled())))?;
            }
        }
        legend::draw(root, &self.layout, &self.entries)
    }
}

/// Writes `flow_curve.png` and `.svg` into `dir`.
pub(super) fn draw(a: &Analysis, dir: &Path) -> Result<Figure, AnalyzeError> {
    let path = dir.join("flow_curve.png");
    write(&path, &FlowCurve::new(a)?)?;
    Ok(Figure {
        file: file_name(&path),
        caption: "Flow curve (Fig. 1 analogue): σxy/Pe, N1/Pe, N2/Pe against Pe; error bars are standard errors over replicas.".into(),
        point: None,
    })
}
