//! # pairdrag-analysis
//!
//! Pure functions over pairdrag samples (bonds, frames): the measurements of docs/model.md §7.4
//! and §8, and the thickening criterion γ̇τ_c of §3.3. No file I/O here: `pairdrag-campaign::analyze` reads the Parquet files and feeds these.

pub mod clusters;
pub mod criterion;
pub mod deformation;
pub mod fit;
pub mod network;
pub mod partial;
pub mod particle_stress;
pub mod radii;
pub mod structure;
pub mod tensor;
pub mod voronoi;

pub use tensor::Sym3;
