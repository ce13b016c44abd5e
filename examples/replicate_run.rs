//! Tiles a run's checkpointed state NX × NZ times along the flow (x) and vorticity (z) axes
//! and continues the tiled system for a short strain window, writing nothing: a sheared,
//! thickened state of NX·NZ·N particles for solver comparisons at sizes whose own runs do not
//! exist yet (results/reports/performance/REPORT.md). Tiling along x and z needs no
//! Lees–Edwards shift: the images across y are those of the original box, repeated.
//!   cargo run --release --example replicate_run -- RUN_DIR NX NZ STRAIN_WINDOW
//! `PRECONDITIONER=block_jacobi` (or `factor`) overrides the run's `run.preconditioner`.
//! The tiled state starts exactly periodic on the small box; the Brownian forces break that
//! symmetry from the first step, but the contact network stays that of the small run.
mod common;

use pairdrag_core::sim::{FactorState, Simulation, Snapshot};

fn tile<T: Copy>(values: &[T], copies: usize) -> Vec<T> {
    (0..copies).flat_map(|_| values.iter().copied()).collect()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let usage = "usage: replicate_run RUN_DIR NX NZ STRAIN_WINDOW";
    let dir = std::path::PathBuf::from(args.next().expect(usage));
    let nx: usize = args.next().expect(usage).parse().expect(usage);
    let nz: usize = args.next().expect(usage).parse().expect(usage);
    let window: f64 = args.next().expect(usage).parse().expect(usage);
    let (mut cfg, small) = common::load_run(&dir);
    let n = small.positions.len();
    let [lx, ly, lz] = small.lengths;
    let mut positions = Vec::with_capacity(n * nx * nz);
    for kx in 0..nx {
        for kz in 0..nz {
            let shift = [kx as f64 * lx, 0.0, kz as f64 * lz];
            positions.extend(
                small
                    .positions
                    .iter()
                    .map(|p| [p[0] + shift[0], p[1], p[2] + shift[2]]),
            );
        }
    }
    assert_eq!(
        small.u_prev.len(),
        n,
        "squeeze-mode runs under rate control only"
    );
    let copies = nx * nz;
    cfg.system.n = n * copies;
    let snapshot = Snapshot {
        lengths: [nx as f64 * lx, ly, nz as f64 * lz],
        positions,
        radii: tile(&small.radii, copies),
        u_prev: tile(&small.u_prev, copies),
        factor: FactorState::default(),
        ..small
    };
    let mut sim = Simulation::restore(&cfg, snapshot).expect("restore the tiled state");
    let w = common::run_window(&mut sim, window);
    println!(
        "{} tiled {nx}x1x{nz} (N = {}): strain {:.4} + {window}: {} steps, {} solves, {:.1} CG iterations per solve, {:.2} s wall ({} threads), {} stale factors built",
        dir.display(),
        n * copies,
        w.strain_start,
        w.steps,
        w.solves,
        w.iterations_per_solve,
        w.wall_seconds,
        rayon::current_num_threads(),
        sim.factorizations()
    );
    common::print_stage_times(&sim);
}
