//! Continues a run from its checkpoint for a short strain window, writing nothing, and prints
//! the solver's counters and which time-step limit bound: for A/B comparisons of solver changes on real sheared states
//! (results/reports/performance/REPORT.md).
//!   cargo run --release --example continue_run -- RUN_DIR STRAIN_WINDOW
//! RUN_DIR holds `run.json` and `checkpoint.bin` (copy it first if its campaign is running).
//! `PRECONDITIONER=block_jacobi` (or `factor`) overrides the run's `run.preconditioner`.
mod common;

fn main() {
    let mut args = std::env::args().skip(1);
    let usage = "usage: continue_run RUN_DIR STRAIN_WINDOW";
    let dir = std::path::PathBuf::from(args.next().expect(usage));
    let window: f64 = args.next().expect(usage).parse().expect(usage);
    let mut sim = common::restore_run(&dir);
    let w = common::run_window(&mut sim, window);
    println!(
        "{}: strain {:.4} + {window}: {} steps, {} solves, {:.1} CG iterations per solve, {:.2} s wall ({} threads)",
        dir.display(),
        w.strain_start,
        w.steps,
        w.solves,
        w.iterations_per_solve,
        w.wall_seconds,
        rayon::current_num_threads()
    );
    // counted since the restore, so these are the window's own
    println!("time-step limits: {:?}", sim.dt_limit_counts());
    println!("stale factors built: {}", sim.factorizations());
    common::print_stage_times(&sim);
}
