//! Long physics validations, `#[ignore]`d in CI. Run with
//!   cargo test --release -p pairdrag-core --test validation -- --ignored --nocapture
//! (about 6 minutes on 2 cores).

use pairdrag_core::config::RunConfig;
use pairdrag_core::summary::{SummaryAccumulator, SummaryNumbers};
use pairdrag_core::Simulation;

fn steady_run(pe: f64) -> SummaryNumbers {
    let mut c = RunConfig::default();
    c.system.n = 200;
    c.system.phi = 0.54;
    c.flow.pe = Some(pe);
    c.run.strain = 12.0;
    c.run.warmup_strain = 3.0;
    c.run.sample_every = 0.02;
    let mut sim = Simulation::new(&c).unwrap();
    let mut acc = SummaryAccumulator::new(c.run.warmup_strain, c.system.n);
    sim.run(&mut acc).unwrap();
    let s = acc.numbers();
    eprintln!(
        "Pe = {pe}: viscosity {:.3} ± {:.3}, N1/Pe {:.3} ± {:.3}, N2/Pe {:.3} ± {:.3}, Z_c {:.2}, contact fraction {:.2}",
        s.viscosity.mean,
        s.viscosity.err,
        s.n1_over_pe.mean,
        s.n1_over_pe.err,
        s.n2_over_pe.mean,
        s.n2_over_pe.err,
        s.contact_coordination.mean,
        s.contact_fraction.mean
    );
    s
}

/// docs/model.md §9.2 items 1 and 3: at φ = 0.54 the coated model thickens between Pe = 100
/// and Pe = 1000, and N₁ < 0 in the thickened state.
#[test]
#[ignore]
fn coated_model_thickens_with_negative_n1() {
    let (low, high) = std::thread::scope(|s| {
        let a = s.spawn(|| steady_run(100.0));
        let b = s.spawn(|| steady_run(1000.0));
        (a.join().unwrap(), b.join().unwrap())
    });
    let gap = high.viscosity.mean - low.viscosity.mean;
    let err = (high.viscosity.err.powi(2) + low.viscosity.err.powi(2)).sqrt();
    assert!(
        gap > 3.0 * err && high.viscosity.mean > 2.0 * low.viscosity.mean,
        "no thickening"
    );
    assert!(
        high.n1_over_pe.mean + 2.0 * high.n1_over_pe.err < 0.0,
        "N1 not negative"
    );
}
