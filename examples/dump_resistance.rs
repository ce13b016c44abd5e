//! Writes the squeeze resistance of a real sheared state to a text file, for solver studies
//! (`scripts/solver-study.py`, results in results/reports/performance/REPORT.md):
//!   cargo run --release --example dump_resistance -- RUN_DIR OUT.txt [ADVANCE_STRAIN]
//! RUN_DIR is a run folder with `run.json` and `checkpoint.bin` (an unfinished run; copy it
//! first if its campaign is still running). With ADVANCE_STRAIN the state is first advanced
//! that far (to study how fast the matrix changes).
//! Format: a header `N n_pairs Lx Ly Lz strain`, one line per pair `i j alpha nx ny nz h`
//! (R's off-diagonal block is −alpha·n nᵀ), then one line per particle: wrapped position,
//! the deterministic right-hand side F_E + F_C, and the solver's warm start.
mod common;
use pairdrag_core::neighbours::build_verlet_list;
use pairdrag_core::resistance::PairSet;
use pairdrag_core::sim::list_range;
use pairdrag_core::LeesEdwardsBox;
use std::io::Write;

fn main() {
    let mut args = std::env::args().skip(1);
    let usage = "usage: dump_resistance RUN_DIR OUT.txt [ADVANCE_STRAIN]";
    let dir = std::path::PathBuf::from(args.next().expect(usage));
    let out = args.next().expect(usage);
    let advance: f64 = args.next().map_or(0.0, |a| a.parse().expect(usage));
    let mut sim = common::restore_run(&dir);
    if advance > 0.0 {
        let until = sim.strain() + advance;
        sim.run_until(until, &mut ()).expect("advance");
    }
    let snap = sim.snapshot();
    let (pos, radii) = (sim.positions(), sim.radii());
    let b = LeesEdwardsBox::new(snap.lengths).with_strain(snap.strain);
    let list = build_verlet_list(&b, pos, list_range(sim.config(), radii));
    let mut ps = PairSet::default();
    ps.update(&list, &b, pos, radii, sim.law());
    let mut rhs = vec![[0.0; 3]; pos.len()];
    ps.deterministic_forcing(sim.shear_rate(), &mut rhs);
    let mut f = std::io::BufWriter::new(std::fs::File::create(&out).expect("OUT.txt"));
    let [lx, ly, lz] = snap.lengths;
    writeln!(
        f,
        "{} {} {lx} {ly} {lz} {}",
        pos.len(),
        ps.pairs.len(),
        snap.strain
    )
    .unwrap();
    for p in &ps.pairs {
        let [nx, ny, nz] = p.n;
        writeln!(
            f,
            "{} {} {:e} {nx:e} {ny:e} {nz:e} {:e}",
            p.i, p.j, p.terms.alpha, p.h
        )
        .unwrap();
    }
    for (k, &x) in pos.iter().enumerate() {
        let w = b.wrap(x);
        let (r, u) = (rhs[k], snap.u_prev[k]);
        writeln!(
            f,
            "{:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
            w[0], w[1], w[2], r[0], r[1], r[2], u[0], u[1], u[2]
        )
        .unwrap();
    }
    eprintln!(
        "{out}: N = {}, {} pairs, strain {:.4}, background drag fraction {}",
        pos.len(),
        ps.pairs.len(),
        snap.strain,
        sim.config().model.background_drag
    );
}
