//! Accumulators → results: scalars with errors, force fits, local φ, S(q), cluster scaling,
//! deformation and stress history, per run and merged over the replicas of a grid point.

mod merge;
mod scalars;
mod types;

pub use merge::{results_of, Mergeable};
pub use scalars::{
    aggregate, fit_scalars, fit_scalars_pooled, partial_scalars, run_scalars, subset_key,
    summary_scalars,
};
pub use types::{
    ClassFit, DeformationResults, Estimate, ForceResults, GraphResults, HistoryResults, PhiResults,
    Results, SqResults,
};
