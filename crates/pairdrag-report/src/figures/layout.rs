//! Where the parts of a figure go, in pixels: a title strip, panels side by side, and the
//! legend in a strip of its own below the panels. The legend never shares pixels with a
//! panel, so it cannot hide data whatever the data do; the tests check that with numbers.

/// A pixel rectangle: left, top, width, height.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

impl Rect {
    pub fn right(&self) -> i32 {
        self.x + self.w
    }

    pub fn bottom(&self) -> i32 {
        self.y + self.h
    }

    /// Whether the two share a pixel.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.right() && o.x < self.right() && self.y < o.bottom() && o.y < self.bottom()
    }

    /// Whether `o` lies inside this one.
    pub fn contains(&self, o: &Rect) -> bool {
        o.x >= self.x && o.y >= self.y && o.right() <= self.right() && o.bottom() <= self.bottom()
    }
}

/// Height of one legend row (font 14 px).
pub const LEGEND_ROW: i32 = 22;
/// Width of a legend entry's sample (line or marker) and the gap before its text.
pub const LEGEND_SAMPLE: i32 = 34;
/// Padding inside the legend box and between it and the panels.
const LEGEND_PAD: i32 = 8;
/// Space between legend columns.
const LEGEND_GAP: i32 = 28;

/// What a figure holds, before it is placed.
#[derive(Clone, Debug)]
pub struct Spec {
    /// Height of the title strip above the panels (0: no title).
    pub title: u32,
    /// Size of one panel; the panels sit side by side.
    pub panel: (u32, u32),
    pub panels: usize,
    /// Text widths of the legend entries in pixels (the sample is added here).
    pub entries: Vec<u32>,
    /// At most this many legend columns; the entries fill the columns top to bottom, so a
    /// caller with two groups of three entries and `max_columns = 2` gets one group per column.
    pub max_columns: usize,
}

/// The placed figure.
#[derive(Clone, Debug)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    pub title: Rect,
    pub panels: Vec<Rect>,
    /// The legend box (none without entries).
    pub legend: Option<Rect>,
    /// One cell per entry, inside the legend box: sample then text.
    pub entries: Vec<Rect>,
}

/// Places title, panels and legend: the panels side by side under the title, the legend box
/// centred in a strip below them. The legend has as many columns as fit the width (at most
/// `max_columns`) and as few rows as those columns allow; the canvas grows by its height (and
/// widens if one entry is wider than the panels), so the panels keep their size.
pub fn place(spec: &Spec) -> Layout {
    let (pw, ph) = (spec.panel.0 as i32, spec.panel.1 as i32);
    let title_h = spec.title as i32;
    let n = spec.entries.len();
    let cell_w = spec.entries.iter().copied().max().unwrap_or(0) as i32 + LEGEND_SAMPLE;
    let panels_w = pw * spec.panels.max(1) as i32;
    let width = panels_w.max(cell_w + 4 * LEGEND_PAD);
    let panels = (0..spec.panels.max(1))
        .map(|k| Rect {
            x: k as i32 * pw,
            y: title_h,
            w: pw,
            h: ph,
        })
        .collect();
    let title = Rect {
        x: 0,
        y: 0,
        w: width,
        h: title_h,
    };
    if n == 0 {
        return Layout {
            width: width as u32,
            height: (title_h + ph) as u32,
            title,
            panels,
            legend: None,
            entries: Vec::new(),
        };
    }
    let usable = width - 4 * LEGEND_PAD;
    let fit = ((usable + LEGEND_GAP) / (cell_w + LEGEND_GAP)).max(1) as usize;
    let columns = fit.min(spec.max_columns.max(1)).min(n);
    let rows = n.div_ceil(columns);
    // fewer columns when the rows need not all of them (7 entries in 4 columns of 2 rows)
    let columns = n.div_ceil(rows);
    let block_w = columns as i32 * cell_w + (columns as i32 - 1) * LEGEND_GAP;
    let box_w = block_w + 2 * LEGEND_PAD;
    let box_h = rows as i32 * LEGEND_ROW + 2 * LEGEND_PAD;
    let legend = Rect {
        x: (width - box_w) / 2,
        y: title_h + ph + LEGEND_PAD,
        w: box_w,
        h: box_h,
    };
    let entries = (0..n)
        .map(|k| {
            let (col, row) = ((k / rows) as i32, (k % rows) as i32);
            Rect {
                x: legend.x + LEGEND_PAD + col * (cell_w + LEGEND_GAP),
                y: legend.y + LEGEND_PAD + row * LEGEND_ROW,
                w: cell_w,
                h: LEGEND_ROW,
            }
        })
        .collect();
    Layout {
        width: width as u32,
        height: (legend.bottom() + LEGEND_PAD) as u32,
        title,
        panels,
        legend: Some(legend),
        entries,
    }
}

/// Splits `r` into what lies left of a strip `strip` pixels wide at its right edge and that
/// strip (a colour bar beside a map): the two share no pixel.
pub fn beside(r: Rect, strip: u32) -> (Rect, Rect) {
    let strip = (strip as i32).min(r.w);
    (
        Rect {
            w: r.w - strip,
            ..r
        },
        Rect {
            x: r.right() - strip,
            w: strip,
            ..r
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canvas(l: &Layout) -> Rect {
        Rect {
            x: 0,
            y: 0,
            w: l.width as i32,
            h: l.height as i32,
        }
    }

    /// Everything inside the canvas, the legend box clear of every panel and the title, each
    /// entry inside the box and clear of the others.
    fn check(l: &Layout) {
        let c = canvas(l);
        let legend = l.legend.expect("a legend");
        assert!(c.contains(&legend), "{legend:?} outside {c:?}");
        for p in &l.panels {
            assert!(c.contains(p), "{p:?} outside {c:?}");
            assert!(!legend.overlaps(p), "legend {legend:?} over panel {p:?}");
            assert!(legend.y >= p.bottom(), "legend {legend:?} not below {p:?}");
        }
        assert!(!legend.overlaps(&l.title));
        for (i, e) in l.entries.iter().enumerate() {
            assert!(legend.contains(e), "entry {e:?} outside {legend:?}");
            for f in &l.entries[i + 1..] {
                assert!(!e.overlaps(f), "{e:?} and {f:?}");
            }
        }
    }

    #[test]
    fn the_flow_curve_legend_sits_below_three_panels() {
        let l = place(&Spec {
            title: 0,
            panel: (500, 440),
            panels: 3,
            entries: vec![120, 120],
            max_columns: usize::MAX,
        });
        check(&l);
        assert_eq!((l.width, l.panels.len()), (1500, 3));
        assert_eq!(
            l.panels[2],
            Rect {
                x: 1000,
                y: 0,
                w: 500,
                h: 440
            }
        );
        // two entries side by side in one row: 8 + 16 + 22 + 8 = 454 px high
        let legend = l.legend.unwrap();
        assert_eq!((legend.y, legend.h), (448, 38));
        assert_eq!(l.height, 494);
        assert_eq!(l.entries[0].y, l.entries[1].y);
        // centred: box 2 × 154 + 28 + 16 = 352 px wide
        assert_eq!((legend.x, legend.w), (574, 352));
    }

    #[test]
    fn grouped_entries_fill_columns_top_to_bottom() {
        // the force figure: two classes of three entries, one class per column
        let l = place(&Spec {
            title: 36,
            panel: (720, 540),
            panels: 2,
            entries: vec![250, 260, 430, 240, 250, 420],
            max_columns: 2,
        });
        check(&l);
        let e = &l.entries;
        assert!(e[0].x == e[1].x && e[1].x == e[2].x);
        assert!(e[3].x == e[4].x && e[4].x == e[5].x && e[3].x > e[0].x);
        assert_eq!(e[3].y, e[0].y);
        assert_eq!(l.legend.unwrap().y, 36 + 540 + 8);
    }

    #[test]
    fn a_narrow_canvas_wraps_the_legend_into_more_rows() {
        let l = place(&Spec {
            title: 30,
            panel: (600, 500),
            panels: 2,
            entries: vec![230; 11],
            max_columns: usize::MAX,
        });
        check(&l);
        // 1200 − 32 px: four columns of 264 px with 28 px gaps fit, so three rows
        let cols: std::collections::BTreeSet<i32> = l.entries.iter().map(|e| e.x).collect();
        assert_eq!(cols.len(), 4);
        assert_eq!(l.legend.unwrap().h, 3 * LEGEND_ROW + 16);
    }

    #[test]
    fn an_entry_wider_than_the_panels_widens_the_canvas() {
        let l = place(&Spec {
            title: 0,
            panel: (300, 300),
            panels: 1,
            entries: vec![700],
            max_columns: usize::MAX,
        });
        check(&l);
        assert!(l.width >= 700 + LEGEND_SAMPLE as u32);
    }

    #[test]
    fn the_colour_bar_sits_beside_the_map() {
        let panel = Rect {
            x: 0,
            y: 36,
            w: 820,
            h: 660,
        };
        let (map, bar) = beside(panel, 120);
        assert_eq!(
            map,
            Rect {
                x: 0,
                y: 36,
                w: 700,
                h: 660
            }
        );
        assert_eq!(
            bar,
            Rect {
                x: 700,
                y: 36,
                w: 120,
                h: 660
            }
        );
        assert!(!map.overlaps(&bar) && panel.contains(&map) && panel.contains(&bar));
    }

    #[test]
    fn no_entries_no_legend() {
        let l = place(&Spec {
            title: 30,
            panel: (700, 640),
            panels: 1,
            entries: vec![],
            max_columns: usize::MAX,
        });
        assert!(l.legend.is_none() && l.entries.is_empty());
        assert_eq!((l.width, l.height), (700, 670));
    }
}
