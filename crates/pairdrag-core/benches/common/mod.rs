//! Shared by the solver benches: the squeeze pair set of a fresh random packing of n equal
//! spheres at φ = 0.54 (coated law, list range 1.35 d, packing seed 1).
use pairdrag_core::config::RunConfig;
use pairdrag_core::laws::PairLaw;
use pairdrag_core::neighbours::build_verlet_list;
use pairdrag_core::resistance::PairSet;
use pairdrag_core::LeesEdwardsBox;

#[allow(dead_code)] // not every bench needs the pairs alone
pub fn packing_pairs(n: usize) -> PairSet {
    packing(n).1
}

/// [`packing_pairs`] with the positions.
#[allow(dead_code)] // not every bench needs the positions
pub fn packing(n: usize) -> (Vec<[f64; 3]>, PairSet) {
    let l = pairdrag_core::units::cubic_box_length(n, 0.54);
    let pos = pairdrag_core::init::random_packing(&vec![0.5; n], [l; 3], 0.005, 1).unwrap();
    let b = LeesEdwardsBox::new([l; 3]);
    let law = PairLaw::from_model(&RunConfig::default().model);
    let list = build_verlet_list(&b, &pos, 1.35);
    let mut ps = PairSet::default();
    ps.update(&list, &b, &pos, &vec![0.5; n], &law);
    (pos, ps)
}

/// The shortest of `reps` timings of `f`, in seconds.
#[allow(dead_code)] // not every bench times this way
pub fn best_of(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = std::time::Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}
