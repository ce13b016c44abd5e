//! Time per frame of the Voronoi tessellation of a sheared box at φ = 0.54.
//!
//!     cargo bench -p pairdrag-analysis --bench voronoi            (RAYON_NUM_THREADS=1 for one core)
//!
//! Uniform random points stand in for the worst case; a dense liquid is somewhat faster.

use pairdrag_analysis::voronoi::tessellate;
use pairdrag_core::rng::SplitMix64;
use pairdrag_core::LeesEdwardsBox;

fn main() {
    for n in [500usize, 2000, 16000] {
        let l = (n as f64 * std::f64::consts::PI / (6.0 * 0.54)).cbrt();
        let bx = LeesEdwardsBox {
            lengths: [l; 3],
            offset: 0.37 * l,
        };
        let mut rng = SplitMix64::new(1);
        let pos: Vec<[f64; 3]> = (0..n)
            .map(|_| [rng.uniform() * l, rng.uniform() * l, rng.uniform() * l])
            .collect();
        // best of several frames: the machine may be shared
        let mut best = f64::INFINITY;
        let mut volume = 0.0;
        for _ in 0..8 {
            let t0 = std::time::Instant::now();
            volume = tessellate(&bx, &pos, None, 1e-6)
                .expect("tessellation")
                .total_volume();
            best = best.min(t0.elapsed().as_secs_f64());
        }
        println!(
            "N = {n:6}: {:8.2} ms per frame on {} threads, ΣV/V − 1 = {:.1e}",
            best * 1e3,
            rayon::current_num_threads(),
            volume / bx.volume() - 1.0
        );
    }
}
