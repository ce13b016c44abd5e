//! Shared by the solver-study examples: a run folder's config and checkpointed state.
use pairdrag_core::config::RunConfig;
use pairdrag_core::sim::Simulation;
use std::path::Path;

/// The run's simulation restored from `checkpoint.bin` with the config of `run.json`; the
/// environment variable `PRECONDITIONER` (auto, block_jacobi, factor) overrides
/// `run.preconditioner`, for A/B comparisons.
pub fn restore_run(dir: &Path) -> Simulation {
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).expect("run.json"))
            .expect("run.json is JSON");
    let mut cfg: RunConfig =
        serde_json::from_value(run["config"].clone()).expect("run.json config");
    if let Ok(choice) = std::env::var("PRECONDITIONER") {
        cfg.run.preconditioner =
            serde_json::from_value(serde_json::Value::String(choice)).expect("PRECONDITIONER");
    }
    let bytes = std::fs::read(dir.join("checkpoint.bin")).expect("checkpoint.bin");
    let ck = pairdrag_io::decode_checkpoint(&bytes).expect("a valid checkpoint");
    Simulation::restore(&cfg, ck.snapshot).expect("restore")
}
