//! The stale-factor preconditioner's two costs (ARCHITECTURE.md "Stale Cholesky factor
//! as preconditioner"): building L Lᵀ = R (symbolic + numeric, faer supernodal, AMD) and applying it
//! (two triangular solves), on the resistance of a fresh random packing at φ = 0.54 (coated
//! law, background drag 0.01·6πηa), 1 thread, best of several. Also the stored values of L.
//!   cargo bench -p pairdrag-core --bench factor
//! The build over the application is what the rebuild rule counts as the build's cost
//! (`FACTOR_COST_PER_SOLVE` in factor_policy.rs, in preconditioned iterations per solve of a step).

mod common;

use pairdrag_core::factor::ResistanceFactor;
use pairdrag_core::resistance::{BackgroundDrag, Resistance};

fn main() {
    for n in [500usize, 1000, 2000] {
        let ps = common::packing_pairs(n);
        let drag = BackgroundDrag::new(&vec![0.5; n], 0.01, false);
        let op = Resistance {
            pairs: &ps,
            drag: &drag,
        };
        let build = common::best_of(5, || {
            ResistanceFactor::new(&op).unwrap();
        });
        let mut factor = ResistanceFactor::new(&op).unwrap();
        let mut v: Vec<[f64; 3]> = (0..n).map(|k| [(k as f64).sin(), 1.0, 0.5]).collect();
        let apply = common::best_of(20, || factor.solve_in_place(&mut v));
        println!(
            "N = {n:5}: {} pairs, L {} values ({:.1} MB), build {:7.2} ms, apply {:6.3} ms, build/apply {:5.1}",
            ps.pairs.len(),
            factor.factor_values(),
            factor.factor_values() as f64 * 8e-6,
            build * 1e3,
            apply * 1e3,
            build / apply
        );
    }
}
