//! The linear solve alone: PCG on the resistance of a fresh random packing at φ = 0.54
//! (coated law, background drag 0.01·6πηa), right-hand side F_E + F_C at Pe = 1000, cold start,
//! tolerance 1e-6, on 1 and 2 threads. Prints ms per solve, iterations and µs per iteration.
//!   cargo bench -p pairdrag-core --bench cg
//! The fresh packing has fewer contacts than a sheared state, so the iteration counts are
//! lower than in runs; the cost per iteration is what this measures.

mod common;

use pairdrag_core::resistance::{BackgroundDrag, Resistance};
use pairdrag_core::solve::{solve, CgWorkspace};
use std::time::Instant;

fn main() {
    for n in [2000usize, 8000, 16000] {
        let mut ps = common::packing_pairs(n);
        let mut rhs = vec![[0.0; 3]; n];
        ps.deterministic_forcing(1000.0, &mut rhs);
        let drag = BackgroundDrag::new(&vec![0.5; n], 0.01, false);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut ws = CgWorkspace::default();
                let reps = if n <= 2000 { 20 } else { 6 };
                let (mut iterations, mut best) = (0, f64::INFINITY);
                for _ in 0..reps {
                    let mut x = vec![[0.0; 3]; n];
                    let t = Instant::now();
                    let st = solve(&op, None, &rhs, &mut x, 1e-6, 100_000, &mut ws).unwrap();
                    best = best.min(t.elapsed().as_secs_f64());
                    iterations = st.iterations;
                }
                println!(
                    "N = {n:5}, threads {threads}: {:8.2} ms per solve (best of {reps}), {iterations} iterations, {:6.1} µs per iteration",
                    best * 1e3,
                    best * 1e6 / iterations as f64
                );
            });
        }
    }
}
