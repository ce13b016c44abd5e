//! # pairdrag-core
//!
//! One simulation of the Melrose pair-drag model of coated colloids under Lees–Edwards shear:
//! overdamped R·U = F_C + F_E + F_B with squeeze-mode pair lubrication, coat springs and
//! pairwise Brownian forces, integrated with the Ball–Melrose mid-point scheme.
//! See `ARCHITECTURE.md` for where each section of docs/model.md lives.
//!
//! Units (docs/model.md §1): lengths in d, energies in kT, forces in kT/d, time in τ_a = 6πηa³/kT,
//! stress in kT/d³. Vectors are plain `[f64; 3]`.

pub mod config;
pub mod factor;
pub mod init;
pub mod laws;
pub mod lees_edwards;
pub mod neighbours;
pub mod observe;
pub mod resistance;
pub mod rng;
pub mod sim;
pub mod solve;
pub mod stress;
pub mod summary;
pub mod units;
pub mod vec3;

pub use config::RunConfig;
pub use lees_edwards::LeesEdwardsBox;
pub use observe::{
    Bond, BondClass, Frame, Observer, ObserverError, Sample, StressParts, StressTensor,
};
pub use sim::{DtLimitCounts, FactorState, RunStats, SimError, Simulation, Snapshot, StageTimes};
