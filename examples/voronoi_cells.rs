//! Voronoi (or radical) cells of a point set in a Lees–Edwards box, as JSON: for checking
//! `pairdrag_analysis::voronoi::tessellate` against another implementation (the freud test in
//! `python/tests/test_voronoi.py`, docs/python.md).
//!   cargo run --example voronoi_cells -- INPUT.json > CELLS.json
//! INPUT.json: {"box": [Lx, Ly, Lz], "offset": Δx, "positions": [[x, y, z], ...],
//! "radii": [...] (needed with "radical": true), "radical": bool, "min_face_area": a (optional)}.
//! The images of particle j are r_j + n₁a₁ + n₂a₂ + n₃a₃ with a₁ = (Lx,0,0), a₂ = (Δx,Ly,0),
//! a₃ = (0,0,Lz): the triclinic box of tilt xy = Δx/Ly. Output: {"min_face_area", "positions"
//! (as wrapped by the tessellation, which the face shifts refer to), "cells": [{"volume",
//! "faces": [{"neighbour", "shift", "area"}]}]}; faces of area ≤ min_face_area (default that of
//! `pairdrag analyze`, 10⁻⁶ d²) are left out, as the analysis leaves them out of the neighbours.
use pairdrag_analysis::voronoi::tessellate;
use pairdrag_core::lees_edwards::LeesEdwardsBox;
use serde_json::{json, Value};

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: voronoi_cells INPUT.json");
    let fail = |what: String| -> ! {
        eprintln!("{path}: {what}");
        std::process::exit(2)
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| fail(e.to_string()));
    let input: Value = serde_json::from_str(&text).unwrap_or_else(|e| fail(e.to_string()));
    let floats = |v: &Value, key: &str| -> Vec<f64> {
        v.as_array()
            .unwrap_or_else(|| fail(format!("{key}: expected an array of numbers")))
            .iter()
            .map(|x| {
                x.as_f64()
                    .unwrap_or_else(|| fail(format!("{key}: {x} is not a number")))
            })
            .collect()
    };
    let lengths: [f64; 3] = floats(&input["box"], "box")
        .try_into()
        .unwrap_or_else(|_| fail("box: expected [Lx, Ly, Lz]".into()));
    let offset = input["offset"]
        .as_f64()
        .unwrap_or_else(|| fail("offset: expected a number".into()));
    let positions: Vec<[f64; 3]> = input["positions"]
        .as_array()
        .unwrap_or_else(|| fail("positions: expected an array of [x, y, z]".into()))
        .iter()
        .map(|p| {
            floats(p, "positions")
                .try_into()
                .unwrap_or_else(|_| fail("positions: expected [x, y, z]".into()))
        })
        .collect();
    let radical = input["radical"].as_bool().unwrap_or(false);
    let radii = radical.then(|| floats(&input["radii"], "radii"));
    let min_face_area = match &input["min_face_area"] {
        Value::Null => pairdrag_report::AnalyzeOptions::default().min_face_area,
        v => v
            .as_f64()
            .unwrap_or_else(|| fail("min_face_area: expected a number".into())),
    };

    let bx = LeesEdwardsBox { lengths, offset };
    let tess = tessellate(&bx, &positions, radii.as_deref(), min_face_area)
        .unwrap_or_else(|e| fail(e.to_string()));
    let wrapped: Vec<[f64; 3]> = positions.iter().map(|p| bx.wrap(*p)).collect();
    let out = json!({
        "min_face_area": min_face_area,
        "positions": wrapped,
        "cells": tess.cells,
    });
    println!("{out}");
}
