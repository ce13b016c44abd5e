//! # pairdrag-core
//!
//! One simulation of the Melrose pair-drag model of coated colloids under Lees–Edwards shear:
//! overdamped R·U = F_C + F_E + F_B with squeeze-mode pair lubrication, coat springs and
//! pairwise Brownian forces, integrated with the Ball–Melrose mid-point scheme.
//! See `ARCHITECTURE.md` for where each section of docs/model.md lives.
//!
//! A run is [`Params`] (resolved from the config, immutable), [`State`] (what a checkpoint
//! holds) and [`Workspace`] (the step's buffers); [`schedule::advance`] takes one step of
//! [`integrate::step`] at a time. [`Simulation`] bundles the three for callers.
//!
//! Units (docs/model.md §1): lengths in d, energies in kT, forces in kT/d, time in τ_a = 6πηa³/kT,
//! stress in kT/d³. Vectors are plain `[f64; 3]`.

pub mod config;
pub mod error;
pub mod factor;
pub mod factor_policy;
pub mod init;
pub mod integrate;
pub mod laws;
pub mod lees_edwards;
pub mod measure;
pub mod neighbours;
pub mod observe;
pub mod params;
pub mod resistance;
pub mod rng;
pub mod sample;
pub mod schedule;
pub mod sim;
pub mod solve;
mod stage_solve;
pub mod state;
pub mod stress;
pub mod stress_control;
pub mod summary;
pub mod timestep;
pub mod units;
pub mod vec3;
pub mod workspace;

pub use config::RunConfig;
pub use error::SimError;
pub use integrate::{step, StepPlan};
pub use lees_edwards::LeesEdwardsBox;
pub use measure::StageTimes;
pub use observe::{
    Bond, BondClass, Frame, Observer, ObserverError, Sample, StressParts, StressTensor,
};
pub use params::Params;
pub use schedule::{advance, Advanced};
pub use sim::Simulation;
pub use state::FactorState;
pub use state::{RunStats, Snapshot, StartFrame, State};
pub use timestep::DtLimitCounts;
pub use workspace::Workspace;
