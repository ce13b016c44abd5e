//! Time to build the initial random packing (FIRE on a soft overlap energy, physics.md §9.1).
//!
//!     cargo bench -p pairdrag-core --bench packing

use pairdrag_core::init::random_packing;
use pairdrag_core::units::cubic_box_length;

fn main() {
    for (n, phi) in [(2000usize, 0.54), (500, 0.60), (2000, 0.60), (16000, 0.54)] {
        let l = cubic_box_length(n, phi);
        let t = std::time::Instant::now();
        let pos = random_packing(n, [l; 3], 0.005, 1).expect("packing");
        assert_eq!(pos.len(), n);
        println!(
            "random_packing N = {n:5}, phi = {phi}: {:.3} s ({} threads)",
            t.elapsed().as_secs_f64(),
            rayon::current_num_threads()
        );
    }
}
