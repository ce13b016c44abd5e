//! R·u over rank-one edge blocks −g gᵀ (the production kernel, `Resistance::apply`) against an assembled 3×3
//! block-sparse (BSR) R·u on the same pair set, at φ = 0.54, single thread.
//!   cargo bench -p pairdrag-core --bench matvec
//! Prints ns per product and per particle.

mod common;

use pairdrag_core::resistance::{BackgroundDrag, PairSet, Resistance};
use pairdrag_core::vec3::V3;
use std::hint::black_box;
use std::time::Instant;

/// Assembled block-sparse rows: diagonal block plus one −α nnᵀ block per neighbour.
struct Bsr {
    diag: Vec<[f64; 9]>,
    row_start: Vec<usize>,
    col: Vec<u32>,
    block: Vec<[f64; 9]>,
}

fn assemble(ps: &PairSet, n: usize, zeta: f64) -> Bsr {
    let mut diag = vec![[0.0; 9]; n];
    let mut rows: Vec<Vec<(u32, [f64; 9])>> = vec![Vec::new(); n];
    for d in diag.iter_mut() {
        d[0] = zeta;
        d[4] = zeta;
        d[8] = zeta;
    }
    for p in &ps.pairs {
        let mut b = [0.0; 9];
        for r in 0..3 {
            for c in 0..3 {
                b[3 * r + c] = p.terms.alpha * p.n[r] * p.n[c];
            }
        }
        for k in 0..9 {
            diag[p.i as usize][k] += b[k];
            diag[p.j as usize][k] += b[k];
        }
        let neg = b.map(|x| -x);
        rows[p.i as usize].push((p.j, neg));
        rows[p.j as usize].push((p.i, neg));
    }
    let mut row_start = vec![0];
    let (mut col, mut block) = (vec![], vec![]);
    for r in rows {
        for (c, b) in r {
            col.push(c);
            block.push(b);
        }
        row_start.push(col.len());
    }
    Bsr {
        diag,
        row_start,
        col,
        block,
    }
}

fn bsr_apply(m: &Bsr, u: &[V3], y: &mut [V3]) {
    for (k, out) in y.iter_mut().enumerate() {
        let mv = |b: &[f64; 9], v: V3| {
            [
                b[0] * v[0] + b[1] * v[1] + b[2] * v[2],
                b[3] * v[0] + b[4] * v[1] + b[5] * v[2],
                b[6] * v[0] + b[7] * v[1] + b[8] * v[2],
            ]
        };
        let mut acc = mv(&m.diag[k], u[k]);
        for e in m.row_start[k]..m.row_start[k + 1] {
            let t = mv(&m.block[e], u[m.col[e] as usize]);
            acc = [acc[0] + t[0], acc[1] + t[1], acc[2] + t[2]];
        }
        *out = acc;
    }
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| {
        for n in [500usize, 2000] {
            let ps = common::packing_pairs(n);
            let op = Resistance {
            pairs: &ps,
            drag: &BackgroundDrag::uniform(ps.n_particles(), 0.04),
        };
            let u: Vec<V3> = (0..n).map(|k| [k as f64 * 1e-3, 1.0, -0.5]).collect();
            let mut y = vec![[0.0; 3]; n];
            let reps = 2000;
            let t = Instant::now();
            for _ in 0..reps {
                op.apply(black_box(&u), &mut y);
                black_box(&y);
            }
            let free = t.elapsed().as_secs_f64() / reps as f64;
            let t = Instant::now();
            let m = assemble(&ps, n, 0.04);
            let assembly = t.elapsed().as_secs_f64();
            let mut y2 = vec![[0.0; 3]; n];
            let t = Instant::now();
            for _ in 0..reps {
                bsr_apply(black_box(&m), black_box(&u), &mut y2);
                black_box(&y2);
            }
            let bsr = t.elapsed().as_secs_f64() / reps as f64;
            let diff = y
                .iter()
                .zip(&y2)
                .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max))
                .fold(0.0, f64::max);
            println!(
                "N = {n:5}, pairs = {:6}: rank-one edges (production) {:8.1} µs, assembled BSR {:8.1} µs (+ {:.1} µs to assemble), max |Δ| = {diff:.1e}",
                ps.pairs.len(),
                free * 1e6,
                bsr * 1e6,
                assembly * 1e6
            );
        }
    });
}
