//! # pairdrag-io
//!
//! Parquet tables, JSON records and the `DONE` marker of a pairdrag run folder
//! (docs/outputs.md). [`RunWriters`] is an [`pairdrag_core::Observer`] that streams samples into
//! the three tables below; [`write_json_atomic`] and [`write_done`] write the JSON records and
//! the completion marker; [`read_stress`], [`count_rows`] and [`read_metadata`] read files back.
//!
//! ## Units
//!
//! Lengths in d, forces in kT/d, time in τ_a = 6πηa³/kT (a = d/2), stress in kT/d³
//! (docs/model.md §1). `viscosity` = σxy/Pe, N₁ = σxx − σyy, N₂ = σyy − σzz.
//!
//! ## `stress.parquet`: one row per sample
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `sample` | u64 | sample index 0, 1, 2, … |
//! | `strain`, `time`, `dt` | f64 | strain γ̇t and time (τ_a) at the start of the sampled step, its time step |
//! | `step` | u64 | accepted steps so far |
//! | `sxx`, `syy`, `szz`, `sxy`, `sxz`, `syz` | f64 | total particle stress |
//! | `coat_lub_s**`, `outer_lub_s**`, `spring_s**`, `brownian_s**` | f64 | the same six components for each part: coat lubrication, outer lubrication, springs, Brownian (+ kinetic) |
//! | `viscosity`, `n1_over_pe`, `n2_over_pe` | f64 | σxy/Pe, N₁/Pe, N₂/Pe |
//! | `solver_iterations` | f64 | mean CG iterations per solve since the previous sample |
//! | `rejected_steps` | u64 | rejected steps so far |
//! | `shear_rate` | f64 | γ̇τ_a of the sampled step: the imposed Pe under rate control (a constant column, dictionary-encoded), the realised rate under stress control |
//!
//! ## `bonds.parquet`: one row per bond (pair inside the drag cutoff) per sample
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `sample` | u64 | sample index |
//! | `strain` | f64 | strain of the sample |
//! | `i`, `j` | u32 | particle ids |
//! | `gap` | f64 | surface gap h = r − (a_i + a_j) |
//! | `nx`, `ny`, `nz` | f64 | unit vector from i to j (minimum image) |
//! | `f_lub`, `f_spring`, `f_total` | f64 | normal forces, positive = pushes the pair apart |
//! | `in_contact` | bool | coats touch (h < 2δ) |
//! | `class` | utf8 | `"compression"` or `"extension"` (dictionary-encoded in Parquet) |
//! | `sxy`, `n1` | f64 | the bond's contribution to V·σxy and V·(σxx − σyy) |
//!
//! ## `frames.parquet`: one row per particle per frame (samples that carry a frame)
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `sample` | u64 | sample index |
//! | `strain`, `lees_edwards_offset` | f64 | strain and Lees–Edwards image offset |
//! | `particle` | u32 | particle id |
//! | `x`, `y`, `z` | f64 | position wrapped into the box |
//! | `ux`, `uy`, `uz` | f64 | non-affine velocity u = v − γ̇ y e_x |
//! | `radius` | f64 | particle radius a_i in d (0.5 for the monodisperse default; dictionary-encoded, so it costs a few bytes per row group) |
//!
//! All columns are non-nullable. Every file carries key-value metadata (see
//! [`standard_metadata`]): `pairdrag.schema_version`, `pairdrag.units.{length,force,time,stress}`,
//! `pairdrag.pe_convention` and `pairdrag.run_config` (the resolved run config as JSON).
//! `stress.parquet` closes a row group every 4096 rows, the others every `row_group_rows` rows,
//! so writer memory is bounded.
//!
//! Schema version 2 added `shear_rate` and `radius`. The readers accept version-1 files
//! without them: [`read_stress`] then gives the rate of the run config in the file metadata
//! (version-1 runs were all rate-controlled), [`read_frames`] radii of [`DEFAULT_RADIUS`].
//!
//! ## Temporary names
//!
//! Every file is written as `<name>.tmp` in its final folder and renamed to `<name>` only once it
//! is complete (Parquet footer written, fsynced), so a reader never sees a truncated file. A
//! `.tmp` left behind marks a run that crashed or whose writer failed. `DONE` is written last.

pub mod campaign_folder;
mod checkpoint;
mod error;
pub mod file_sums;
mod json;
pub mod legs;
mod reader;
mod schema;
mod segments;
mod start_frame;
mod writer;

#[cfg(test)]
mod tests;

pub use checkpoint::{
    decode_checkpoint, encode_checkpoint, read_checkpoint, write_checkpoint, Checkpoint,
    CHECKPOINT_FILE,
};
pub use error::IoError;
pub use json::{
    format_f64, is_done, read_json, tmp_path, write_bytes_atomic, write_done, write_json_atomic,
};
pub use pairdrag_core::config::Compression;
pub use reader::{
    count_row_groups, count_rows, for_each_f64_columns, read_bond_samples, read_frames,
    read_metadata, read_metadata_value, read_stress, SampleBonds, SampleFrame, SampleStream,
    StressRow, DEFAULT_RADIUS,
};
pub use schema::{
    bonds_schema, frames_schema, standard_metadata, stress_schema, units, BONDS_FILE, DONE_FILE,
    FRAMES_FILE, LATER_COLUMNS, SCHEMA_VERSION, STRESS_FILE, STRESS_ROWS_PER_GROUP, TMP_SUFFIX,
    UNIT_KEY,
};
pub use segments::{
    first_damaged_segment, keep_segment_checkpoint, merge_segment_range, remove_segments,
    remove_segments_below, segment_checkpoint, segments_complete, segments_complete_from,
    SegmentDamage, SegmentedWriters, PARTS_DIR, SEGMENT_SUMS,
};
pub use start_frame::{read_last_frame, LastFrame};
pub use writer::{RunWriters, WriterOptions};
