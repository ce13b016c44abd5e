//! Streaming Parquet writers for one run: `stress.parquet`, `bonds.parquet`, `frames.parquet`.
//!
//! [`RunWriters`] is an [`Observer`]: every [`Sample`] appends rows to in-memory column buffers;
//! when a buffer holds a row group's worth of rows its columns go to the file's encoder thread
//! ([`BackgroundFile`], a bounded crossbeam channel), which writes them as one row group. So
//! Parquet encoding and zstd run beside the solver, not on its thread, and memory is bounded
//! by a few row groups per file and never grows with the run. Files live at `<name>.tmp` until
//! [`RunWriters::finish`] has every row group written, then writes the footers, fsyncs and
//! renames them.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::SchemaRef;
use pairdrag_core::config::{Compression, OutputConfig};
use pairdrag_core::{Observer, ObserverError, Sample, StressTensor};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Encoding, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;

use crate::error::IoError;
use crate::json::{publish, tmp_path};
use crate::schema::{
    bonds_schema, frames_schema, stress_schema, BONDS_FILE, FRAMES_FILE, STRESS_FILE,
    STRESS_ROWS_PER_GROUP,
};

/// Zstd level used for `Compression::Zstd`. Level 1 encodes the bond table about a third
/// faster than level 3 for 0.5% more bytes (`cargo bench -p pairdrag-io --bench writer`).
const ZSTD_LEVEL: i32 = 1;

/// Float columns of `bonds.parquet` written BYTE_STREAM_SPLIT: their values are full-precision
/// and rarely repeat, and zstd compresses the split sign/exponent byte streams far better than
/// interleaved PLAIN doubles. (`sxy` also names a `stress.parquet` column, which then gets
/// the same lossless encoding.)
const BYTE_STREAM_SPLIT_COLUMNS: [&str; 9] = [
    "gap", "nx", "ny", "nz", "f_lub", "f_spring", "f_total", "sxy", "n1",
];

/// Float columns that are usually constant or take a few values, written dictionary-encoded
/// (RLE_DICTIONARY): a constant column costs a few bytes per row group. `radius` of
/// `frames.parquet` takes one value per species; `shear_rate` of `stress.parquet` is the
/// imposed Pe under rate control. Under stress control the rate changes every sample, and
/// [`VARYING_DICTIONARY_BYTES`] makes such a column fall back to PLAIN (as the other stress
/// floats) after its first mini-batch of a row group.
const DICTIONARY_COLUMNS: [&str; 2] = ["radius", "shear_rate"];

/// Dictionary page limit of `shear_rate`: 128 distinct values, far more than a rate-controlled
/// run has (1) and far fewer than a stress-controlled one (one per sample).
const VARYING_DICTIONARY_BYTES: usize = 1024;

/// Integer columns written DELTA_BINARY_PACKED: `i` is sorted within a sample.
const DELTA_COLUMNS: [&str; 1] = ["i"];

/// Upper bound of a data page: large enough that a default row group (65536 rows) is one page
/// per column, which gives zstd longer byte streams. Pages are buffered until their row group
/// closes anyway, so this does not raise the writer's memory bound.
const DATA_PAGE_BYTES: usize = 8 << 20;

/// What [`RunWriters`] writes and how.
#[derive(Clone, Debug, PartialEq)]
pub struct WriterOptions {
    /// Write `stress.parquet`.
    pub stress: bool,
    /// Write `bonds.parquet`.
    pub bonds: bool,
    /// Write `frames.parquet`.
    pub frames: bool,
    pub compression: Compression,
    /// Rows per row group of `bonds.parquet` and `frames.parquet` (at least 1; the run-config
    /// validator asks users for at least 1024). `stress.parquet` uses
    /// [`STRESS_ROWS_PER_GROUP`].
    pub row_group_rows: usize,
    /// Key-value metadata stored in every file, e.g. [`crate::standard_metadata`].
    pub metadata: Vec<(String, String)>,
}

impl WriterOptions {
    /// Options from the run config's `[output]` section plus the file metadata.
    pub fn from_output(output: &OutputConfig, metadata: Vec<(String, String)>) -> WriterOptions {
        WriterOptions {
            stress: output.stress,
            bonds: output.bonds,
            frames: output.frames,
            compression: output.compression,
            row_group_rows: output.row_group_rows,
            metadata,
        }
    }
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions::from_output(&OutputConfig::default(), Vec::new())
    }
}

/// One Parquet file being written at its temporary name.
struct TableFile {
    tmp: PathBuf,
    path: PathBuf,
    schema: SchemaRef,
    writer: ArrowWriter<File>,
}

impl TableFile {
    fn create(
        path: PathBuf,
        schema: SchemaRef,
        props: WriterProperties,
    ) -> Result<TableFile, IoError> {
        let tmp = tmp_path(&path);
        let file = File::create(&tmp).map_err(|e| IoError::io(&tmp, e))?;
        let writer = ArrowWriter::try_new(file, schema.clone(), Some(props))
            .map_err(|e| IoError::parquet(&tmp, e))?;
        Ok(TableFile {
            tmp,
            path,
            schema,
            writer,
        })
    }

    /// Writes the columns as one batch and closes the row group.
    fn write_row_group(&mut self, columns: Vec<ArrayRef>) -> Result<(), IoError> {
        let batch = RecordBatch::try_new(self.schema.clone(), columns)
            .map_err(|e| IoError::arrow(&self.tmp, e))?;
        self.writer
            .write(&batch)
            .map_err(|e| IoError::parquet(&self.tmp, e))?;
        self.writer
            .flush()
            .map_err(|e| IoError::parquet(&self.tmp, e))
    }

    /// Writes the footer, fsyncs and renames onto the final name.
    fn finish(self) -> Result<(), IoError> {
        let file = self
            .writer
            .into_inner()
            .map_err(|e| IoError::parquet(&self.tmp, e))?;
        file.sync_all().map_err(|e| IoError::io(&self.tmp, e))?;
        drop(file);
        publish(&self.tmp, &self.path)
    }
}

/// Column buffers of one table; `take_columns` empties them in schema order.
trait RowBuffer: Default {
    fn len(&self) -> usize;
    fn take_columns(&mut self) -> Vec<ArrayRef>;
    /// Reserves room for `rows` more rows (avoids regrowing the buffers of every row group).
    fn reserve(&mut self, _rows: usize) {}
}

/// Most rows a buffer reserves at once; bigger row groups grow past it as needed.
const RESERVE_ROWS: usize = 1 << 16;

/// What the solver's thread sends to a file's encoder thread.
enum ToEncoder {
    RowGroup(Vec<ArrayRef>),
    /// Write the footer, fsync and rename. A channel closed without it (writers dropped after
    /// a failed run) leaves the file at its temporary name, as a crash would.
    Finish,
}

/// Row groups a file's channel holds before the solver's thread waits for its encoder: with
/// the group being filled and the one being encoded, at most four row groups of a table are in
/// memory at once.
const ENCODER_QUEUE: usize = 2;

/// A [`TableFile`] owned by its own encoder thread: Arrow → Parquet encoding and compression of
/// each row group run off the solver's thread, which only fills column buffers. Row groups
/// arrive over a bounded crossbeam channel in the order they were sent, so the file's bytes do
/// not depend on the threading. An encoder failure stops the thread; the next call on this
/// file returns that error (it names the file), and the file keeps its temporary name.
struct BackgroundFile {
    tmp: PathBuf,
    sender: Option<crossbeam_channel::Sender<ToEncoder>>,
    worker: Option<std::thread::JoinHandle<Result<(), IoError>>>,
}

impl BackgroundFile {
    fn spawn(mut file: TableFile) -> Result<BackgroundFile, IoError> {
        let tmp = file.tmp.clone();
        let (sender, receiver) = crossbeam_channel::bounded::<ToEncoder>(ENCODER_QUEUE);
        let name = tmp
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let worker = std::thread::Builder::new()
            .name(format!("encode {name}"))
            .spawn(move || {
                for message in receiver {
                    match message {
                        ToEncoder::RowGroup(columns) => file.write_row_group(columns)?,
                        ToEncoder::Finish => return file.finish(),
                    }
                }
                Ok(())
            })
            .map_err(|e| IoError::io(&tmp, e))?;
        Ok(BackgroundFile {
            tmp,
            sender: Some(sender),
            worker: Some(worker),
        })
    }

    /// The encoder's error if it has stopped early (it only stops early on an error).
    fn check(&mut self) -> Result<(), IoError> {
        if self.worker.as_ref().is_some_and(|w| w.is_finished()) || self.worker.is_none() {
            return Err(self.join());
        }
        Ok(())
    }

    fn write_row_group(&mut self, columns: Vec<ArrayRef>) -> Result<(), IoError> {
        self.check()?;
        let sent = self
            .sender
            .as_ref()
            .map(|s| s.send(ToEncoder::RowGroup(columns)));
        match sent {
            Some(Ok(())) => Ok(()),
            _ => Err(self.join()),
        }
    }

    /// Waits for every row group to be written, then the footer and the rename.
    fn finish(mut self) -> Result<(), IoError> {
        self.check()?;
        let sent = self.sender.take().map(|s| s.send(ToEncoder::Finish));
        if !matches!(sent, Some(Ok(()))) {
            return Err(self.join());
        }
        match self.worker.take().map(|w| w.join()) {
            Some(Ok(result)) => result,
            _ => Err(self.panicked()),
        }
    }

    /// The stopped encoder's error (a later call gets [`IoError::Poisoned`]).
    fn join(&mut self) -> IoError {
        self.sender = None;
        match self.worker.take().map(|w| w.join()) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => self.panicked(),
            // already joined; (an encoder that returned Ok before Finish cannot happen: it
            // only stops early on an error or when the channel closes, i.e. after drop)
            _ => IoError::Poisoned {
                path: self.tmp.clone(),
            },
        }
    }

    fn panicked(&self) -> IoError {
        IoError::invalid(&self.tmp, "the Parquet encoder thread panicked")
    }
}

impl Drop for BackgroundFile {
    /// Closing the channel without [`ToEncoder::Finish`] makes the encoder write what it has
    /// been sent and stop at the temporary name; waiting for it means no thread still holds
    /// the file when a retried run creates it again.
    fn drop(&mut self) {
        self.sender = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// A file plus the rows not yet sent to it.
struct Table<B: RowBuffer> {
    file: BackgroundFile,
    rows: B,
    rows_per_group: usize,
}

impl<B: RowBuffer> Table<B> {
    fn new(file: TableFile, rows_per_group: usize) -> Result<Table<B>, IoError> {
        let mut rows = B::default();
        rows.reserve(rows_per_group.min(RESERVE_ROWS));
        Ok(Table {
            file: BackgroundFile::spawn(file)?,
            rows,
            rows_per_group,
        })
    }

    fn check(&mut self) -> Result<(), IoError> {
        self.file.check()
    }

    /// Sends a row group once the buffer is full.
    fn flush_if_full(&mut self) -> Result<(), IoError> {
        if self.rows.len() >= self.rows_per_group {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), IoError> {
        if self.rows.len() == 0 {
            return Ok(());
        }
        let columns = self.rows.take_columns();
        self.rows.reserve(self.rows_per_group.min(RESERVE_ROWS));
        self.file.write_row_group(columns)
    }

    fn finish(mut self) -> Result<(), IoError> {
        self.flush()?;
        self.file.finish()
    }
}

fn f64s(v: &mut Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(std::mem::take(v)))
}
fn u64s(v: &mut Vec<u64>) -> ArrayRef {
    Arc::new(UInt64Array::from(std::mem::take(v)))
}
fn u32s(v: &mut Vec<u32>) -> ArrayRef {
    Arc::new(UInt32Array::from(std::mem::take(v)))
}

/// Six f64 columns of a stress tensor, in `TENSOR_COMPONENTS` order.
#[derive(Default)]
struct TensorColumns([Vec<f64>; 6]);

impl TensorColumns {
    fn push(&mut self, t: &StressTensor) {
        for (col, value) in self.0.iter_mut().zip(t.components()) {
            col.push(value);
        }
    }
    fn take_into(&mut self, out: &mut Vec<ArrayRef>) {
        out.extend(self.0.iter_mut().map(f64s));
    }
}

#[derive(Default)]
struct StressRows {
    sample: Vec<u64>,
    strain: Vec<f64>,
    time: Vec<f64>,
    dt: Vec<f64>,
    step: Vec<u64>,
    total: TensorColumns,
    coat_lub: TensorColumns,
    outer_lub: TensorColumns,
    spring: TensorColumns,
    brownian: TensorColumns,
    viscosity: Vec<f64>,
    n1_over_pe: Vec<f64>,
    n2_over_pe: Vec<f64>,
    solver_iterations: Vec<f64>,
    rejected_steps: Vec<u64>,
    shear_rate: Vec<f64>,
}

impl StressRows {
    fn push(&mut self, s: &Sample) {
        self.sample.push(s.index);
        self.strain.push(s.strain);
        self.time.push(s.time);
        self.dt.push(s.dt);
        self.step.push(s.step);
        self.total.push(&s.stress.total());
        self.coat_lub.push(&s.stress.coat_lubrication);
        self.outer_lub.push(&s.stress.outer_lubrication);
        self.spring.push(&s.stress.spring);
        self.brownian.push(&s.stress.brownian);
        self.viscosity.push(s.viscosity());
        self.n1_over_pe.push(s.n1_over_pe());
        self.n2_over_pe.push(s.n2_over_pe());
        self.solver_iterations.push(s.solver_iterations);
        self.rejected_steps.push(s.rejected_steps);
        self.shear_rate.push(s.pe);
    }
}

impl RowBuffer for StressRows {
    fn len(&self) -> usize {
        self.sample.len()
    }
    fn take_columns(&mut self) -> Vec<ArrayRef> {
        let mut out = vec![
            u64s(&mut self.sample),
            f64s(&mut self.strain),
            f64s(&mut self.time),
            f64s(&mut self.dt),
            u64s(&mut self.step),
        ];
        self.total.take_into(&mut out);
        self.coat_lub.take_into(&mut out);
        self.outer_lub.take_into(&mut out);
        self.spring.take_into(&mut out);
        self.brownian.take_into(&mut out);
        out.extend([
            f64s(&mut self.viscosity),
            f64s(&mut self.n1_over_pe),
            f64s(&mut self.n2_over_pe),
            f64s(&mut self.solver_iterations),
            u64s(&mut self.rejected_steps),
            f64s(&mut self.shear_rate),
        ]);
        out
    }
}

#[derive(Default)]
struct BondRows {
    sample: Vec<u64>,
    strain: Vec<f64>,
    i: Vec<u32>,
    j: Vec<u32>,
    gap: Vec<f64>,
    nx: Vec<f64>,
    ny: Vec<f64>,
    nz: Vec<f64>,
    f_lub: Vec<f64>,
    f_spring: Vec<f64>,
    f_total: Vec<f64>,
    in_contact: Vec<bool>,
    class: Vec<&'static str>,
    sxy: Vec<f64>,
    n1: Vec<f64>,
}

impl BondRows {
    fn push(&mut self, s: &Sample, b: &pairdrag_core::Bond) {
        self.sample.push(s.index);
        self.strain.push(s.strain);
        self.i.push(b.i);
        self.j.push(b.j);
        self.gap.push(b.gap);
        self.nx.push(b.n[0]);
        self.ny.push(b.n[1]);
        self.nz.push(b.n[2]);
        self.f_lub.push(b.f_lub);
        self.f_spring.push(b.f_spring);
        self.f_total.push(b.f_total());
        self.in_contact.push(b.in_contact);
        self.class.push(b.class.as_str());
        self.sxy.push(b.sxy);
        self.n1.push(b.n1);
    }
}

impl RowBuffer for BondRows {
    fn len(&self) -> usize {
        self.sample.len()
    }
    fn take_columns(&mut self) -> Vec<ArrayRef> {
        let in_contact: ArrayRef =
            Arc::new(BooleanArray::from(std::mem::take(&mut self.in_contact)));
        let class: ArrayRef = Arc::new(StringArray::from(std::mem::take(&mut self.class)));
        vec![
            u64s(&mut self.sample),
            f64s(&mut self.strain),
            u32s(&mut self.i),
            u32s(&mut self.j),
            f64s(&mut self.gap),
            f64s(&mut self.nx),
            f64s(&mut self.ny),
            f64s(&mut self.nz),
            f64s(&mut self.f_lub),
            f64s(&mut self.f_spring),
            f64s(&mut self.f_total),
            in_contact,
            class,
            f64s(&mut self.sxy),
            f64s(&mut self.n1),
        ]
    }
    fn reserve(&mut self, rows: usize) {
        self.sample.reserve(rows);
        self.strain.reserve(rows);
        self.i.reserve(rows);
        self.j.reserve(rows);
        for v in [
            &mut self.gap,
            &mut self.nx,
            &mut self.ny,
            &mut self.nz,
            &mut self.f_lub,
            &mut self.f_spring,
            &mut self.f_total,
            &mut self.sxy,
            &mut self.n1,
        ] {
            v.reserve(rows);
        }
        self.in_contact.reserve(rows);
        self.class.reserve(rows);
    }
}

#[derive(Default)]
struct FrameRows {
    sample: Vec<u64>,
    strain: Vec<f64>,
    offset: Vec<f64>,
    particle: Vec<u32>,
    pos: [Vec<f64>; 3],
    vel: [Vec<f64>; 3],
    radius: Vec<f64>,
}

impl FrameRows {
    fn push(
        &mut self,
        s: &Sample,
        offset: f64,
        particle: u32,
        x: [f64; 3],
        u: [f64; 3],
        radius: f64,
    ) {
        self.sample.push(s.index);
        self.strain.push(s.strain);
        self.offset.push(offset);
        self.particle.push(particle);
        for k in 0..3 {
            self.pos[k].push(x[k]);
            self.vel[k].push(u[k]);
        }
        self.radius.push(radius);
    }
}

impl RowBuffer for FrameRows {
    fn len(&self) -> usize {
        self.sample.len()
    }
    fn take_columns(&mut self) -> Vec<ArrayRef> {
        let mut out = vec![
            u64s(&mut self.sample),
            f64s(&mut self.strain),
            f64s(&mut self.offset),
            u32s(&mut self.particle),
        ];
        out.extend(self.pos.iter_mut().map(f64s));
        out.extend(self.vel.iter_mut().map(f64s));
        out.push(f64s(&mut self.radius));
        out
    }
}

/// The Parquet files of one run folder. Feed it samples through [`Observer::sample`], then call
/// [`RunWriters::finish`] (also after the simulation failed: everything sampled so far becomes
/// a complete, readable file). Dropping it without `finish` leaves the `.tmp` files, as a crash
/// would.
pub struct RunWriters {
    dir: PathBuf,
    stress: Option<Table<StressRows>>,
    bonds: Option<Table<BondRows>>,
    frames: Option<Table<FrameRows>>,
}

/// The table's schema carrying the run's metadata (`options.metadata`) as Arrow schema
/// metadata too, so that Arrow readers show it on the schema (`pyarrow.parquet.read_table(f)
/// .schema.metadata`), not only in the Parquet footer's key-value list.
pub(crate) fn schema_with_run_metadata(schema: SchemaRef, options: &WriterOptions) -> SchemaRef {
    let metadata: std::collections::HashMap<String, String> =
        options.metadata.iter().cloned().collect();
    std::sync::Arc::new(schema.as_ref().clone().with_metadata(metadata))
}

pub(crate) fn writer_properties(options: &WriterOptions, max_rows: usize) -> WriterProperties {
    let compression = match options.compression {
        Compression::Zstd => parquet::basic::Compression::ZSTD(
            ZstdLevel::try_new(ZSTD_LEVEL).expect("zstd level 1 is valid"),
        ),
        Compression::None => parquet::basic::Compression::UNCOMPRESSED,
    };
    let metadata = options
        .metadata
        .iter()
        .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
        .collect();
    let mut builder = WriterProperties::builder()
        .set_created_by(format!("pairdrag-io {}", env!("CARGO_PKG_VERSION")))
        .set_compression(compression)
        .set_max_row_group_row_count(Some(max_rows))
        .set_key_value_metadata(Some(metadata))
        .set_data_page_size_limit(DATA_PAGE_BYTES)
        .set_data_page_row_count_limit(max_rows)
        // Floats rarely repeat: dictionary pages only help the `class` string column and the
        // near-constant DICTIONARY_COLUMNS.
        .set_dictionary_enabled(false)
        .set_column_dictionary_enabled(ColumnPath::from("class"), true);
    for name in DICTIONARY_COLUMNS {
        builder = builder.set_column_dictionary_enabled(ColumnPath::from(name), true);
    }
    builder = builder.set_column_dictionary_page_size_limit(
        ColumnPath::from("shear_rate"),
        VARYING_DICTIONARY_BYTES,
    );
    for name in BYTE_STREAM_SPLIT_COLUMNS {
        builder = builder.set_column_encoding(ColumnPath::from(name), Encoding::BYTE_STREAM_SPLIT);
    }
    for name in DELTA_COLUMNS {
        builder =
            builder.set_column_encoding(ColumnPath::from(name), Encoding::DELTA_BINARY_PACKED);
    }
    builder.build()
}

impl RunWriters {
    /// Creates `dir` if needed and opens the selected files at their temporary names.
    pub fn create(dir: &Path, options: &WriterOptions) -> Result<RunWriters, IoError> {
        if options.row_group_rows == 0 {
            return Err(IoError::invalid(dir, "row_group_rows must be at least 1"));
        }
        std::fs::create_dir_all(dir).map_err(|e| IoError::io(dir, e))?;
        let open = |name: &str, schema: SchemaRef, rows: usize| {
            TableFile::create(
                dir.join(name),
                schema_with_run_metadata(schema, options),
                writer_properties(options, rows),
            )
        };
        let rows = options.row_group_rows;
        let stress = match options.stress {
            true => Some(Table::new(
                open(STRESS_FILE, stress_schema(), STRESS_ROWS_PER_GROUP)?,
                STRESS_ROWS_PER_GROUP,
            )?),
            false => None,
        };
        let bonds = match options.bonds {
            true => Some(Table::new(open(BONDS_FILE, bonds_schema(), rows)?, rows)?),
            false => None,
        };
        let frames = match options.frames {
            true => Some(Table::new(open(FRAMES_FILE, frames_schema(), rows)?, rows)?),
            false => None,
        };
        Ok(RunWriters {
            dir: dir.to_path_buf(),
            stress,
            bonds,
            frames,
        })
    }

    /// The run folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Appends one sample's rows; writes a row group whenever a buffer is full.
    pub fn write_sample(&mut self, s: &Sample) -> Result<(), IoError> {
        if let (Some(frame), Some(_)) = (s.frame, &self.frames) {
            if frame.positions.len() != frame.velocities.len()
                || frame.positions.len() != frame.radii.len()
            {
                return Err(IoError::invalid(
                    self.dir.join(FRAMES_FILE),
                    format!(
                        "sample {}: frame has {} positions, {} velocities and {} radii",
                        s.index,
                        frame.positions.len(),
                        frame.velocities.len(),
                        frame.radii.len()
                    ),
                ));
            }
            if u32::try_from(frame.positions.len()).is_err() {
                return Err(IoError::invalid(
                    self.dir.join(FRAMES_FILE),
                    format!("sample {}: too many particles for u32 ids", s.index),
                ));
            }
        }
        if let Some(t) = &mut self.stress {
            t.check()?;
            t.rows.push(s);
            t.flush_if_full()?;
        }
        if let Some(t) = &mut self.bonds {
            t.check()?;
            for b in s.bonds {
                t.rows.push(s, b);
                t.flush_if_full()?;
            }
        }
        if let (Some(t), Some(frame)) = (&mut self.frames, s.frame) {
            t.check()?;
            let particles = frame
                .positions
                .iter()
                .zip(&frame.velocities)
                .zip(&frame.radii);
            for (p, ((x, u), a)) in (0u32..).zip(particles) {
                t.rows.push(s, frame.lees_edwards_offset, p, *x, *u, *a);
                t.flush_if_full()?;
            }
        }
        Ok(())
    }

    /// Writes the remaining rows and the footers, fsyncs, and renames every file from
    /// `<name>.tmp` to `<name>`. All files are attempted; the first error is returned, and a
    /// file that failed keeps its temporary name.
    pub fn finish(self) -> Result<(), IoError> {
        let results = [
            self.stress.map(Table::finish),
            self.bonds.map(Table::finish),
            self.frames.map(Table::finish),
        ];
        results.into_iter().flatten().collect()
    }
}

impl Observer for RunWriters {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        self.write_sample(s).map_err(Into::into)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bonds_file(dir: &Path) -> TableFile {
        TableFile::create(
            dir.join(BONDS_FILE),
            bonds_schema(),
            writer_properties(&WriterOptions::default(), 16),
        )
        .unwrap()
    }

    #[test]
    fn an_encoder_failure_reaches_the_caller_and_keeps_the_temporary_name() {
        let dir = tempfile::tempdir().unwrap();
        let mut file = BackgroundFile::spawn(bonds_file(dir.path())).unwrap();
        // no columns at all: the encoder thread cannot build a batch of the bonds schema
        let _ = file.write_row_group(Vec::new());
        let e = file.finish().unwrap_err();
        assert!(matches!(e, IoError::Arrow { .. }), "{e}");
        assert_eq!(e.path(), dir.path().join("bonds.parquet.tmp"));
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, ["bonds.parquet.tmp"]);
    }

    #[test]
    fn later_calls_after_an_encoder_failure_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mut file = BackgroundFile::spawn(bonds_file(dir.path())).unwrap();
        let _ = file.write_row_group(Vec::new());
        // the first call that sees the stopped encoder returns its error, later ones Poisoned
        let first = loop {
            if let Err(e) = file.write_row_group(Vec::new()) {
                break e;
            }
        };
        assert!(matches!(first, IoError::Arrow { .. }), "{first}");
        let again = file.write_row_group(Vec::new()).unwrap_err();
        assert!(matches!(again, IoError::Poisoned { .. }), "{again}");
        assert!(matches!(file.finish(), Err(IoError::Poisoned { .. })));
    }
}
