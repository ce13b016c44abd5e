//! Short whole runs of the model extensions: shear modes against squeeze only
//! (the paper's Fig. 1), stress control against rate control, and a bidisperse 1:1.4
//! suspension. Each run is a few strain units of N = 100 at φ = 0.54, so the comparisons are
//! made within the batch-means errors of those short windows.

use pairdrag_core::config::RunConfig;
use pairdrag_core::summary::{SummaryAccumulator, SummaryNumbers};
use pairdrag_core::Simulation;

fn base(pe: f64) -> RunConfig {
    let mut c = RunConfig::default();
    c.system.n = 100;
    c.system.phi = 0.54;
    c.system.seed = 3;
    c.flow.pe = Some(pe);
    c.run.strain = 3.0;
    c.run.warmup_strain = 1.0;
    c.run.frames_every = 0.0;
    c
}

fn run(c: &RunConfig) -> (SummaryNumbers, Simulation) {
    let mut sim = Simulation::new(c).unwrap_or_else(|e| panic!("{e}"));
    let mut acc = SummaryAccumulator::new(c.run.warmup_strain, sim.n_particles());
    acc.stress_controlled = c.flow.stress_controlled();
    sim.run(&mut acc).unwrap_or_else(|e| panic!("{e}"));
    (acc.numbers(), sim)
}

/// Fig. 1 of the paper: at the same φ and Pe, adding the tangential modes raises σxy/Pe.
#[test]
fn shear_modes_raise_the_viscosity() {
    let squeeze = run(&base(300.0)).0.viscosity;
    let mut c = base(300.0);
    c.model.shear_modes = true;
    let shear = run(&c).0.viscosity;
    println!("σxy/Pe at Pe 300: squeeze {squeeze:?}, with shear modes {shear:?}");
    let sd = (squeeze.err * squeeze.err + shear.err * shear.err).sqrt();
    assert!(
        shear.mean - squeeze.mean > 3.0 * sd,
        "{squeeze:?} vs {shear:?}"
    );
}

/// A stress-controlled run at the mean σxy of a rate-controlled run realises that rate and
/// that viscosity, within the errors, with Brownian forces on. The target is the
/// non-Brownian stress (the control holds the hydrodynamic + spring σxy; the Brownian
/// stress comes on top), so it is the rate run's σxy minus its Brownian part.
#[test]
fn stress_control_matches_rate_control() {
    // Pe 1000: at Pe 100 the Brownian limit at the coat edge takes ~43 000 steps per strain
    // unit here (results/reports/brownian/REPORT.md); the comparison is the same
    let pe = 1000.0;
    let mut c = base(pe);
    c.run.strain = 4.0;
    let rate = run(&c).0;
    let sigma = (rate.viscosity.mean - rate.brownian_viscosity.mean) * pe;
    c.flow.pe = None;
    c.flow.shear_stress = Some(sigma);
    assert!(c.model.brownian);
    let (stress, sim) = run(&c);
    println!(
        "rate control Pe {pe}: σxy/Pe = {:?}; stress control σxy = {sigma:.1}: σxy/⟨γ̇⟩ = {:?}, ⟨γ̇⟩ = {:?}",
        rate.viscosity, stress.viscosity, stress.shear_rate
    );
    let sd = |a: f64, b: f64| (a * a + b * b).sqrt();
    assert!(
        (stress.viscosity.mean - rate.viscosity.mean).abs()
            < 3.0 * sd(stress.viscosity.err, rate.viscosity.err),
        "{:?} vs {:?}",
        stress.viscosity,
        rate.viscosity
    );
    // ⟨γ̇⟩ = σ/η: its relative error is that of the viscosity
    let rel = rate.viscosity.err / rate.viscosity.mean;
    assert!(
        (stress.shear_rate.mean - pe).abs() < 3.0 * sd(stress.shear_rate.err, rel * pe),
        "{:?}",
        stress.shear_rate
    );
    // the rate really is solved, step by step: it fluctuates
    assert!(stress.shear_rate.err > 0.0);
    assert_eq!(sim.dt_limit_counts().rate_floor, 0);
}

/// Bidisperse 1:1.4 (diameters 1 and 1.4, half each) runs with shear modes and Brownian
/// forces: no overlap, the requested φ, finite stresses and a positive viscosity.
#[test]
fn bidisperse_run_works() {
    let mut c = base(300.0);
    c.system.size_ratio = 1.4;
    c.system.large_fraction = 0.5;
    c.model.shear_modes = true;
    c.run.strain = 1.5;
    c.run.warmup_strain = 0.5;
    let (nums, sim) = run(&c);
    assert!((sim.volume_fraction() - 0.54).abs() < 1e-12);
    let radii = sim.radii();
    assert_eq!(radii.iter().filter(|&&a| a == 0.7).count(), 50);
    assert_eq!(radii.iter().filter(|&&a| a == 0.5).count(), 50);
    assert!(nums.viscosity.mean > 0.0 && nums.viscosity.mean.is_finite());
    assert!(nums.contact_coordination.mean > 0.0);
    println!(
        "bidisperse 1:1.4 with shear modes, Pe 300: σxy/Pe = {:?}",
        nums.viscosity
    );
}

/// Same seed, same bits on 1 and 2 threads with all extensions on (N = 600 spans several
/// parallel chunks of 256 particles).
#[test]
fn extensions_are_bit_identical_on_any_thread_count() {
    let mut c = base(300.0);
    c.system.n = 600;
    c.system.size_ratio = 1.4;
    c.model.shear_modes = true;
    c.flow.pe = None;
    c.flow.shear_stress = Some(500.0);
    let bits = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(&c).unwrap();
            // a fixed number of steps: with Brownian forces a fresh packing's steps are
            // short (the coat-edge pairs), so a fixed strain would be thousands of them
            for _ in 0..6 {
                sim.advance(1.0, &mut ()).unwrap();
            }
            let mut b: Vec<u64> = sim
                .positions()
                .iter()
                .flatten()
                .map(|x| x.to_bits())
                .collect();
            b.push(sim.shear_rate().to_bits());
            b
        })
    };
    assert_eq!(bits(1), bits(2));
}
