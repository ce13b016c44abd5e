//! The typed errors of a simulation: what stopped a run, at which step and strain.

use crate::init::InitError;
use crate::observe::ObserverError;
use crate::solve::SolveError;

/// Why a simulation could not be built, or why a step failed. Every step error names the
/// step and the strain it started at, so that a failed run can be found in its output.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The config failed validation (the key is named).
    #[error("invalid configuration: {0}")]
    Config(#[from] crate::config::ConfigError),
    /// The initial positions could not be generated or read.
    #[error("initial configuration: {0}")]
    Init(#[from] InitError),
    /// A pair came within h_min and halving Δt did not cure it (docs/model.md §6.6).
    #[error("step {step} (strain {strain:.6}): core overlap of pair ({i}, {j}), gap {gap:.3e} d, not cured by {halvings} halvings of the time step (last dt {dt:.3e})")]
    Overlap {
        step: u64,
        strain: f64,
        i: u32,
        j: u32,
        gap: f64,
        halvings: u32,
        dt: f64,
    },
    /// Δt fell below `run.dt_min` (docs/model.md §6.4); the pair that limited it is named.
    #[error("step {step} (strain {strain:.6}): time step {dt:.3e} fell below run.dt_min (limited by pair ({i}, {j}) at gap {gap:.3e} d)")]
    TimeStepCollapsed {
        step: u64,
        strain: f64,
        dt: f64,
        i: u32,
        j: u32,
        gap: f64,
    },
    /// A linear solve (or the build of its preconditioner) failed at the named stage.
    #[error("step {step} (strain {strain:.6}), {stage} solve: {source}")]
    Solver {
        step: u64,
        strain: f64,
        stage: &'static str,
        source: SolveError,
    },
    /// A velocity or stress came out NaN or infinite (or a snapshot does not fit the config).
    #[error("step {step} (strain {strain:.6}): non-finite {what}")]
    NonFinite {
        step: u64,
        strain: f64,
        what: &'static str,
    },
    /// Stress control found no rate dependence of σxy to solve for.
    #[error("step {step} (strain {strain:.6}): stress control: the rate-independent stress leaves no shear rate for the target (∂σxy/∂γ̇ = {slope:.3e}); no pair carries shear stress")]
    StressControl { step: u64, strain: f64, slope: f64 },
    /// The observer (writers, summaries) returned an error.
    #[error("step {step}: observer failed: {source}")]
    Observer { step: u64, source: ObserverError },
}

/// The predictor stage of a step, as named in solver errors.
pub(crate) const STAGE0: &str = "predictor";
/// The corrector stage of a step, as named in solver errors.
pub(crate) const STAGE1: &str = "corrector";
