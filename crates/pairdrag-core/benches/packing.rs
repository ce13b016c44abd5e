//! Time to build the initial random packing (FIRE on a soft overlap energy, docs/model.md §9.1),
//! for equal spheres and for the 1:1.4 (diameter) half-and-half bidisperse mixture.
//!
//!     cargo bench -p pairdrag-core --bench packing

use pairdrag_core::config::species_radii;
use pairdrag_core::init::{cubic_box_length_for, random_packing};

fn main() {
    let cases = [
        (2000usize, 0.54, 1.0),
        (500, 0.60, 1.0),
        (2000, 0.60, 1.0),
        (16000, 0.54, 1.0),
        (2000, 0.54, 1.4),
        (2000, 0.60, 1.4),
    ];
    for (n, phi, size_ratio) in cases {
        let radii = species_radii(n, size_ratio, 0.5);
        let l = cubic_box_length_for(&radii, phi);
        let t = std::time::Instant::now();
        let pos = random_packing(&radii, [l; 3], 0.005, 1).expect("packing");
        assert_eq!(pos.len(), n);
        println!(
            "random_packing N = {n:5}, phi = {phi}, size ratio {size_ratio}: {:.3} s ({} threads)",
            t.elapsed().as_secs_f64(),
            rayon::current_num_threads()
        );
    }
}
