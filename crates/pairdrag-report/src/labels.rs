//! Text of numbers and grid-point labels shared by the report and the figures.

use crate::PointEntry;

/// The Pe cell of a grid point: the imposed Pe under rate control; under stress control the
/// mean realised Pe and the imposed stress, e.g. `1234 (σxy = 10)`.
pub fn pe_label(p: &PointEntry) -> String {
    match p.shear_stress {
        None => pairdrag_io::format_f64(p.pe),
        Some(s) => format!("{} (σxy = {})", num(p.pe), pairdrag_io::format_f64(s)),
    }
}

/// A number for a table cell: one decimal from 100, three from 1, four below it; scientific
/// notation outside [1e-3, 1e5).
pub fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else if a >= 100.0 {
        format!("{x:.1}")
    } else if a >= 1.0 {
        format!("{x:.3}")
    } else {
        format!("{x:.4}")
    }
}
