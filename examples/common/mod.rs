//! Shared by the solver-study examples: a run folder's config and checkpointed state.
use pairdrag_core::config::RunConfig;
use pairdrag_core::sim::{Simulation, Snapshot};
use std::path::Path;

/// The run's config (from `run.json`) and its checkpointed state (`checkpoint.bin`); the
/// environment variables `PRECONDITIONER` (auto, block_jacobi, factor) and `RUN_PATCH` (a
/// JSON object of `[run]` keys) override the config, for A/B comparisons.
#[allow(dead_code)] // each example uses one of the two functions
pub fn load_run(dir: &Path) -> (RunConfig, Snapshot) {
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).expect("run.json"))
            .expect("run.json is JSON");
    let mut config = run["config"].clone();
    // RUN_PATCH='{"dt_gap_fraction": 0.3}' sets `[run]` keys, for A/B comparisons of Δt rules
    if let Ok(patch) = std::env::var("RUN_PATCH") {
        let patch: serde_json::Value = serde_json::from_str(&patch).expect("RUN_PATCH is JSON");
        for (k, v) in patch.as_object().expect("RUN_PATCH is a JSON object") {
            config["run"][k] = v.clone();
        }
    }
    // records list both laws' keys: read them as records
    let mut cfg: RunConfig = serde_json::from_value::<pairdrag_core::config::Recorded>(config)
        .expect("run.json config")
        .0;
    if let Ok(choice) = std::env::var("PRECONDITIONER") {
        cfg.run.preconditioner =
            serde_json::from_value(serde_json::Value::String(choice)).expect("PRECONDITIONER");
    }
    let bytes = std::fs::read(dir.join("checkpoint.bin")).expect("checkpoint.bin");
    let ck = pairdrag_io::decode_checkpoint(&bytes).expect("a valid checkpoint");
    (cfg, ck.snapshot)
}

/// What a strain window of a restored run cost.
#[allow(dead_code)]
pub struct Window {
    pub strain_start: f64,
    pub steps: u64,
    pub solves: u64,
    pub iterations_per_solve: f64,
    pub wall_seconds: f64,
}

/// Runs `sim` for `window` more strain units, writing nothing, and counts the solver's work.
#[allow(dead_code)]
pub fn run_window(sim: &mut Simulation, window: f64) -> Window {
    let before = sim.stats();
    let start = std::time::Instant::now();
    let strain_start = sim.strain();
    let after = sim.run_until(strain_start + window, &mut ()).expect("run");
    let solves = after.solves - before.solves;
    Window {
        strain_start,
        steps: after.steps - before.steps,
        solves,
        iterations_per_solve: (after.cg_iterations - before.cg_iterations) as f64 / solves as f64,
        wall_seconds: start.elapsed().as_secs_f64(),
    }
}

/// The run's simulation restored from its checkpoint ([`load_run`]).
#[allow(dead_code)]
pub fn restore_run(dir: &Path) -> Simulation {
    let (cfg, snapshot) = load_run(dir);
    Simulation::restore(&cfg, snapshot).expect("restore")
}

/// Where the wall time of `sim` went since it was built or restored (seconds by stage).
#[allow(dead_code)]
pub fn print_stage_times(sim: &Simulation) {
    println!("time split (s): {:?}", sim.stage_times());
}
