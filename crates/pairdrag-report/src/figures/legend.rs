//! Legend entries and their drawing into the cells [`super::layout::place`] gives them.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::layout::{Layout, LEGEND_SAMPLE};
use super::{text_width, Fail, FAMILY, LEGEND_FONT};

/// A point marker.
#[derive(Clone, Copy, Debug)]
pub enum Marker {
    Circle,
    Triangle,
}

/// How a series looks: its colour, line width (none: markers only) and marker.
#[derive(Clone, Copy, Debug)]
pub struct Look {
    pub color: RGBAColor,
    pub line: Option<u32>,
    pub marker: Option<Marker>,
}

impl Look {
    pub fn line(color: RGBAColor, width: u32) -> Look {
        Look {
            color,
            line: Some(width),
            marker: None,
        }
    }

    pub fn marker(color: RGBAColor, marker: Marker) -> Look {
        Look {
            color,
            line: None,
            marker: Some(marker),
        }
    }

    pub fn line_and_marker(color: RGBAColor, width: u32, marker: Marker) -> Look {
        Look {
            color,
            line: Some(width),
            marker: Some(marker),
        }
    }
}

/// One legend line: a sample of the series' look (none: text only) and its text.
#[derive(Clone, Debug)]
pub struct Entry {
    pub look: Option<Look>,
    pub text: String,
}

impl Entry {
    pub fn new(look: Look, text: impl Into<String>) -> Entry {
        Entry {
            look: Some(look),
            text: text.into(),
        }
    }

    pub fn text(text: impl Into<String>) -> Entry {
        Entry {
            look: None,
            text: text.into(),
        }
    }
}

/// The text widths of the entries, for the layout.
pub fn widths(entries: &[Entry]) -> Result<Vec<u32>, Fail> {
    entries
        .iter()
        .map(|e| text_width(&e.text, LEGEND_FONT))
        .collect()
}

/// A marker at (x, y) in pixels of `area`.
pub fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    marker: Marker,
    at: (i32, i32),
    color: RGBAColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match marker {
        Marker::Circle => area.draw(&Circle::new(at, 4, color.filled())),
        Marker::Triangle => area.draw(&TriangleMarker::new(at, 5, color.filled())),
    }
}

/// Draws the legend box of `layout` and its entries onto the whole canvas `root`.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    entries: &[Entry],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let Some(b) = layout.legend else {
        return Ok(());
    };
    root.draw(&Rectangle::new(
        [(b.x, b.y), (b.right() - 1, b.bottom() - 1)],
        BLACK.mix(0.4).stroke_width(1),
    ))?;
    let font = TextStyle::from((FAMILY, LEGEND_FONT)).pos(Pos::new(HPos::Left, VPos::Center));
    for (cell, e) in layout.entries.iter().zip(entries) {
        let y = cell.y + cell.h / 2;
        let text_x = match e.look {
            Some(look) => {
                let (x0, x1) = (cell.x + 2, cell.x + LEGEND_SAMPLE - 8);
                if let Some(w) = look.line {
                    root.draw(&PathElement::new(
                        vec![(x0, y), (x1, y)],
                        look.color.stroke_width(w),
                    ))?;
                }
                if let Some(m) = look.marker {
                    draw_marker(root, m, ((x0 + x1) / 2, y), look.color)?;
                }
                cell.x + LEGEND_SAMPLE
            }
            None => cell.x + 2,
        };
        root.draw_text(&e.text, &font, (text_x, y))?;
    }
    Ok(())
}
