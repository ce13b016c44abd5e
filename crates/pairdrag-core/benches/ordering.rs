//! The stale factor's elimination order: faer's AMD (what the simulation uses) against a
//! geometric nested dissection of the particles, on the resistance of a fresh random packing
//! at φ = 0.54 (as the `factor` bench), 1 thread, best of several: stored values of L, the
//! build (symbolic + numeric) and one application (two triangular solves).
//!   cargo bench -p pairdrag-core --bench ordering
//! results/reports/performance/REPORT.md (2026-12-19, commit 3389c7a) has the numbers and why
//! AMD stays.

mod common;

use pairdrag_core::factor::ResistanceFactor;
use pairdrag_core::resistance::{BackgroundDrag, Resistance};

/// Appends `nodes` to `order` in nested-dissection order: split at the median of the
/// coordinate with the largest spread, take as separator the smaller of the two halves'
/// boundaries (particles with a pair across the cut, the periodic wrap included), order each
/// remaining half the same way and the separator last. Sets of at most `leaf` particles keep
/// their order. `side` is scratch (all 0 on entry and on return).
fn dissect(
    nodes: Vec<usize>,
    pos: &[[f64; 3]],
    adj: &[Vec<usize>],
    leaf: usize,
    side: &mut [u8],
    order: &mut Vec<usize>,
) {
    if nodes.len() <= leaf {
        order.extend(nodes);
        return;
    }
    let spread = |d: usize| {
        let lo = nodes
            .iter()
            .map(|&k| pos[k][d])
            .fold(f64::INFINITY, f64::min);
        let hi = nodes
            .iter()
            .map(|&k| pos[k][d])
            .fold(f64::NEG_INFINITY, f64::max);
        hi - lo
    };
    let axis = (0..3)
        .max_by(|&a, &b| spread(a).total_cmp(&spread(b)))
        .unwrap();
    let mut sorted = nodes;
    sorted.sort_by(|&a, &b| pos[a][axis].total_cmp(&pos[b][axis]).then(a.cmp(&b)));
    let (low, high) = sorted.split_at(sorted.len() / 2);
    low.iter().for_each(|&k| side[k] = 1);
    high.iter().for_each(|&k| side[k] = 2);
    let boundary = |half: &[usize], other: u8, side: &[u8]| -> Vec<usize> {
        let crosses = |k: usize| adj[k].iter().any(|&o| side[o] == other);
        half.iter().copied().filter(|&k| crosses(k)).collect()
    };
    let (b_low, b_high) = (boundary(low, 2, side), boundary(high, 1, side));
    let separator = if b_low.len() <= b_high.len() {
        b_low
    } else {
        b_high
    };
    separator.iter().for_each(|&k| side[k] = 0);
    let keep = |half: &[usize], s: u8, side: &[u8]| -> Vec<usize> {
        half.iter().copied().filter(|&k| side[k] == s).collect()
    };
    let (a, b) = (keep(low, 1, side), keep(high, 2, side));
    sorted.iter().for_each(|&k| side[k] = 0);
    dissect(a, pos, adj, leaf, side, order);
    dissect(b, pos, adj, leaf, side, order);
    order.extend(separator);
}

fn main() {
    for n in [500usize, 2000, 4000] {
        let (pos, ps) = common::packing(n);
        let drag = BackgroundDrag::new(&vec![0.5; n], 0.01, false);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        let mut adj = vec![vec![]; n];
        for p in &ps.pairs {
            adj[p.i as usize].push(p.j as usize);
            adj[p.j as usize].push(p.i as usize);
        }
        let mut v: Vec<[f64; 3]> = (0..n).map(|k| [(k as f64).sin(), 1.0, 0.5]).collect();
        let mut report = |name: &str, order: Option<&[usize]>| {
            let build_one = || match order {
                None => ResistanceFactor::new(&op).unwrap(),
                Some(o) => ResistanceFactor::with_particle_order(&op, o).unwrap(),
            };
            let build = common::best_of(3, || {
                build_one();
            });
            let mut factor = build_one();
            let apply = common::best_of(10, || factor.solve_in_place(&mut v));
            println!(
                "N = {n:5} {name:<14}: L {:9} values ({:5.1} MB), build {:7.2} ms, apply {:6.3} ms",
                factor.factor_values(),
                factor.factor_values() as f64 * 8e-6,
                build * 1e3,
                apply * 1e3
            );
        };
        report("AMD", None);
        for leaf in [16usize, 64, 256] {
            let mut order = Vec::with_capacity(n);
            dissect(
                (0..n).collect(),
                &pos,
                &adj,
                leaf,
                &mut vec![0; n],
                &mut order,
            );
            report(&format!("dissection {leaf}"), Some(&order));
        }
    }
}
