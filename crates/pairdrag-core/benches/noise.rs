//! Cost of one keyed normal deviate (hash of (seed, step, i, j) plus the sampler): the
//! ziggurat of `rand_distr` that the Brownian forces use against the Box–Muller transform
//! used before 2026-12-24. The Brownian stage draws several deviates per pair and particle
//! per step, and took 28 % of the wall time of an N = 500, Pe 200 run (summary.json
//! `time_split`), so the sampler's cost shows in runs.
//!
//!     cargo bench -p pairdrag-core --bench noise

use pairdrag_core::rng::{box_muller_for, hash_words, normal_for};
use std::hint::black_box;
use std::time::Instant;

fn time_per_deviate(name: &str, n: u64, f: impl Fn(&[u64]) -> f64) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let mut s = 0.0;
        for k in 0..n {
            s += f(black_box(&[1999, k >> 10, k & 1023, 7]));
        }
        black_box(s);
        best = best.min(t.elapsed().as_secs_f64() / n as f64);
    }
    println!(
        "{name:<24} {:6.2} ns per deviate (best of 5, {n} keys)",
        best * 1e9
    );
    best
}

fn main() {
    let n = 10_000_000;
    let hash = time_per_deviate("hash of the key only", n, |w| hash_words(w) as f64);
    let zig = time_per_deviate("ziggurat (rand_distr)", n, normal_for);
    let bm = time_per_deviate("Box–Muller", n, box_muller_for);
    println!(
        "sampler alone: ziggurat {:.2} ns, Box–Muller {:.2} ns; keyed deviate {:.2}x faster",
        (zig - hash) * 1e9,
        (bm - hash) * 1e9,
        bm / zig
    );
}
