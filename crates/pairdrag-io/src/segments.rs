//! Resumable output: a run writes its Parquet tables in segments, one folder per checkpoint
//! interval (`_parts/00000/stress.seg`, …, each a complete Parquet file written with
//! [`RunWriters`] and renamed so that `**/stress.parquet` globs never match it), and merges them into the final `stress.parquet`, `bonds.parquet`,
//! `frames.parquet` when it ends. The merge re-cuts the rows into batches and row groups of a
//! fixed size counted from the first row, so the final files depend only on the rows, never
//! on where checkpoints (or crashes) fell: a resumed run's files are bit-identical to those
//! of an uninterrupted one. (A run parked into legs, whose first segments were digested and
//! removed, ends with the rows of its last leg only: `pairdrag_report::legs`.)

use std::path::{Path, PathBuf};

use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;
use pairdrag_core::{Observer, ObserverError, Sample};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;

use crate::error::IoError;
use crate::file_sums::{first_damaged, sum_files, FileSums};
use crate::json::{publish, read_json, tmp_path, write_json_atomic};
use crate::schema::{
    bonds_schema, frames_schema, stress_schema, BONDS_FILE, FRAMES_FILE, STRESS_FILE,
    STRESS_ROWS_PER_GROUP,
};
use crate::writer::{schema_with_run_metadata, writer_properties, RunWriters, WriterOptions};

/// Folder of the segments inside a run folder.
pub const PARTS_DIR: &str = "_parts";

/// The sums of a closed segment's files (`_parts/NNNNN/sums.json`), written once they are
/// complete: a segment without it, or whose files do not match it, is damaged.
pub const SEGMENT_SUMS: &str = "sums.json";

/// The checkpoint at the end of a segment (`_parts/NNNNN/checkpoint.bin`, a hard link to
/// the run's checkpoint.bin of that moment, or a copy): where a run whose later segment is
/// damaged resumes.
pub fn segment_checkpoint(dir: &Path, index: u32) -> PathBuf {
    segment_dir(dir, index).join(crate::checkpoint::CHECKPOINT_FILE)
}

/// Keeps the run's checkpoint.bin of this moment as the checkpoint at the end of segment
/// `index` ([`segment_checkpoint`]): a hard link (no copy: checkpoint.bin is replaced by
/// rename, never rewritten), or a copy where the file system has none.
pub fn keep_segment_checkpoint(dir: &Path, index: u32) -> Result<(), IoError> {
    let from = dir.join(crate::checkpoint::CHECKPOINT_FILE);
    let to = segment_checkpoint(dir, index);
    if to.exists() {
        std::fs::remove_file(&to).map_err(|e| IoError::io(&to, e))?;
    }
    if std::fs::hard_link(&from, &to).is_err() {
        let bytes = std::fs::read(&from).map_err(|e| IoError::io(&from, e))?;
        crate::json::write_bytes_atomic(&to, &bytes)?;
    }
    Ok(())
}

/// The first damaged segment of a run folder and what is wrong with it.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentDamage {
    pub segment: u32,
    /// The damaged (or missing) file.
    pub path: PathBuf,
    pub why: String,
}

fn segment_dir(dir: &Path, index: u32) -> PathBuf {
    dir.join(PARTS_DIR).join(format!("{index:05}"))
}

/// A closed segment's table: `stress.parquet` → `stress.seg` (a Parquet file).
fn segment_file(segment: &Path, name: &str) -> PathBuf {
    segment.join(name.replace(".parquet", ".seg"))
}

/// Segment numbers present under `dir/_parts`, ascending.
fn segment_indices(dir: &Path) -> Result<Vec<u32>, IoError> {
    let parts = dir.join(PARTS_DIR);
    if !parts.exists() {
        return Ok(vec![]);
    }
    let mut v: Vec<u32> = std::fs::read_dir(&parts)
        .map_err(|e| IoError::io(&parts, e))?
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
        .collect();
    v.sort_unstable();
    Ok(v)
}

/// The Parquet output of one run, written segment by segment.
pub struct SegmentedWriters {
    dir: PathBuf,
    options: WriterOptions,
    /// Index of the segment being (or next to be) written.
    index: u32,
    current: Option<RunWriters>,
}

impl SegmentedWriters {
    /// Opens the output of `dir`, keeping segments `0..first_segment` (those a checkpoint
    /// vouches for) and deleting any later ones, which hold rows written after the last
    /// checkpoint.
    pub fn open(dir: &Path, options: &WriterOptions, first_segment: u32) -> Result<Self, IoError> {
        for k in segment_indices(dir)? {
            if k >= first_segment {
                let d = segment_dir(dir, k);
                std::fs::remove_dir_all(&d).map_err(|e| IoError::io(&d, e))?;
            }
        }
        Ok(SegmentedWriters {
            dir: dir.to_path_buf(),
            options: options.clone(),
            index: first_segment,
            current: None,
        })
    }

    /// Closes the current segment (if it holds anything) and returns the number of complete
    /// segments: the value a checkpoint records.
    pub fn close_segment(&mut self) -> Result<u32, IoError> {
        if let Some(w) = self.current.take() {
            w.finish()?;
            // rename the finished tables so that readers globbing `**/bonds.parquet` never
            // pick a segment up
            let d = segment_dir(&self.dir, self.index);
            let mut names = Vec::new();
            for name in [STRESS_FILE, BONDS_FILE, FRAMES_FILE] {
                let p = d.join(name);
                if p.exists() {
                    let seg = segment_file(&d, name);
                    publish(&p, &seg)?;
                    names.push(seg.file_name().unwrap().to_string_lossy().into_owned());
                }
            }
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            write_json_atomic(&d.join(SEGMENT_SUMS), &sum_files(&d, &names)?)?;
            self.index += 1;
        }
        Ok(self.index)
    }

    /// Closes the last segment and merges all segments into the final files (also after a
    /// failed run, so that what was written stays readable). The segments stay until
    /// [`remove_segments`]: a run killed after the merge but before it is marked done can
    /// still be resumed from its checkpoint.
    pub fn finish(mut self) -> Result<(), IoError> {
        self.close_segment()?;
        let segments = segment_indices(&self.dir)?;
        merge_tables(&self.dir, &segments, &self.dir, &self.options)
    }
}

/// Merges the tables of `segments` of the run folder `dir` into `out/stress.parquet`, … (the
/// tables `options` turns on).
fn merge_tables(
    dir: &Path,
    segments: &[u32],
    out: &Path,
    options: &WriterOptions,
) -> Result<(), IoError> {
    let o = options;
    let tables: [(bool, &str, SchemaRef, usize); 3] = [
        (
            o.stress,
            STRESS_FILE,
            stress_schema(),
            STRESS_ROWS_PER_GROUP,
        ),
        (o.bonds, BONDS_FILE, bonds_schema(), o.row_group_rows),
        (o.frames, FRAMES_FILE, frames_schema(), o.row_group_rows),
    ];
    for (on, name, schema, rows) in tables {
        if on {
            let parts: Vec<PathBuf> = segments
                .iter()
                .map(|&k| segment_file(&segment_dir(dir, k), name))
                .filter(|p| p.exists())
                .collect();
            merge(&parts, &out.join(name), schema, rows, o)?;
        }
    }
    Ok(())
}

/// Merges the closed segments `from..to` of the (unfinished) run folder `dir` into the final
/// tables in `out`, as [`SegmentedWriters::finish`] would for those rows alone: what a run's
/// analysis reads, for the part of a run written so far (a leg, docs/outputs.md
/// "Digests and legs"). Every segment of the range must be there.
pub fn merge_segment_range(
    dir: &Path,
    from: u32,
    to: u32,
    out: &Path,
    options: &WriterOptions,
) -> Result<(), IoError> {
    if let Some(d) = first_damaged_segment(dir, from, to)? {
        return Err(IoError::Invalid {
            path: d.path,
            message: format!("segment {} is damaged: {}", d.segment, d.why),
        });
    }
    let segments: Vec<u32> = (from..to).collect();
    merge_tables(dir, &segments, out, options)
}

/// Removes the segments of a finished run.
pub fn remove_segments(dir: &Path) -> Result<(), IoError> {
    let parts = dir.join(PARTS_DIR);
    if parts.exists() {
        std::fs::remove_dir_all(&parts).map_err(|e| IoError::io(&parts, e))?;
    }
    Ok(())
}

/// Removes every segment below `k` (those a run's legs already hold: the rows must not be
/// merged a second time).
pub fn remove_segments_below(dir: &Path, k: u32) -> Result<(), IoError> {
    for i in segment_indices(dir)? {
        if i < k {
            let d = segment_dir(dir, i);
            std::fs::remove_dir_all(&d).map_err(|e| IoError::io(&d, e))?;
        }
    }
    Ok(())
}

/// The first of segments `from..count` of `dir` that is missing, has no sums or does not
/// match them (`None`: all intact), read through before anything uses them.
pub fn first_damaged_segment(
    dir: &Path,
    from: u32,
    count: u32,
) -> Result<Option<SegmentDamage>, IoError> {
    for k in from..count {
        let d = segment_dir(dir, k);
        let damaged = |path: PathBuf, why: &str| {
            Ok(Some(SegmentDamage {
                segment: k,
                path,
                why: why.to_string(),
            }))
        };
        // a folder or file this process cannot look at is an error, not damage
        let exists = |p: &Path| p.try_exists().map_err(|e| IoError::io(p, e));
        if !exists(&d)? || !d.is_dir() {
            return damaged(d, "missing");
        }
        let sums_path = d.join(SEGMENT_SUMS);
        if !exists(&sums_path)? {
            if segment_checkpoint(dir, k).exists() {
                return damaged(sums_path, "missing");
            }
            // written before segments had sums and checkpoints (2026-12-24): each table
            // must at least be a readable Parquet file
            for name in [STRESS_FILE, BONDS_FILE, FRAMES_FILE] {
                let p = segment_file(&d, name);
                if p.exists() && !readable_parquet(&p) {
                    return damaged(p, "not a readable Parquet file");
                }
            }
            continue;
        }
        let Ok(sums) = read_json::<FileSums>(&sums_path) else {
            return damaged(sums_path, "unreadable");
        };
        if let Some((name, why)) = first_damaged(&d, &sums)? {
            return damaged(d.join(name), &why);
        }
    }
    Ok(None)
}

fn readable_parquet(path: &Path) -> bool {
    std::fs::File::open(path)
        .ok()
        .and_then(|f| ParquetRecordBatchReaderBuilder::try_new(f).ok())
        .is_some()
}

/// Whether segments `0..count` are all present (what a checkpoint relies on).
pub fn segments_complete(dir: &Path, count: u32) -> Result<bool, IoError> {
    segments_complete_from(dir, 0, count)
}

/// Whether segments `from..count` are all present (a checkpoint of a run whose segments
/// before `from` were digested and removed relies on these).
pub fn segments_complete_from(dir: &Path, from: u32, count: u32) -> Result<bool, IoError> {
    let have = segment_indices(dir)?;
    Ok((from..count).all(|k| have.binary_search(&k).is_ok()))
}

impl Observer for SegmentedWriters {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        if self.current.is_none() {
            self.current = Some(RunWriters::create(
                &segment_dir(&self.dir, self.index),
                &self.options,
            )?);
        }
        self.current.as_mut().expect("opened above").sample(s)
    }
}

/// Concatenates `parts` into `out` (temporary name, then rename) in batches and row groups
/// of exactly `group` rows counted from the first row.
fn merge(
    parts: &[PathBuf],
    out: &Path,
    schema: SchemaRef,
    group: usize,
    options: &WriterOptions,
) -> Result<(), IoError> {
    let tmp = tmp_path(out);
    let schema = schema_with_run_metadata(schema, options);
    let file = std::fs::File::create(&tmp).map_err(|e| IoError::io(&tmp, e))?;
    let mut writer = ArrowWriter::try_new(
        file,
        schema.clone(),
        Some(writer_properties(options, group)),
    )
    .map_err(|e| IoError::parquet(&tmp, e))?;
    let mut pending: Vec<RecordBatch> = Vec::new();
    let mut pending_rows = 0usize;
    let emit = |batches: &[RecordBatch], writer: &mut ArrowWriter<std::fs::File>| {
        let joined = arrow_select::concat::concat_batches(&schema, batches)
            .map_err(|e| IoError::arrow(out, e))?;
        writer
            .write(&joined)
            .map_err(|e| IoError::parquet(&tmp, e))?;
        writer.flush().map_err(|e| IoError::parquet(&tmp, e))
    };
    for part in parts {
        let f = std::fs::File::open(part).map_err(|e| IoError::io(part, e))?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(f)
            .map_err(|e| IoError::parquet(part, e))?
            .with_batch_size(group.min(65536))
            .build()
            .map_err(|e| IoError::parquet(part, e))?;
        for batch in reader {
            let batch = batch.map_err(|e| IoError::arrow(part, e))?;
            // re-attach the canonical schema (the reader's may differ in metadata only)
            let batch = RecordBatch::try_new(schema.clone(), batch.columns().to_vec())
                .map_err(|e| IoError::arrow(part, e))?;
            let mut rest = batch;
            while pending_rows + rest.num_rows() >= group {
                let take = group - pending_rows;
                pending.push(rest.slice(0, take));
                emit(&pending, &mut writer)?;
                pending.clear();
                pending_rows = 0;
                rest = rest.slice(take, rest.num_rows() - take);
            }
            if rest.num_rows() > 0 {
                pending_rows += rest.num_rows();
                pending.push(rest);
            }
        }
    }
    if pending_rows > 0 {
        emit(&pending, &mut writer)?;
    }
    let file = writer.into_inner().map_err(|e| IoError::parquet(&tmp, e))?;
    file.sync_all().map_err(|e| IoError::io(&tmp, e))?;
    drop(file);
    publish(&tmp, out)
}
