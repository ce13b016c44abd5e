//! Readers for the run's Parquet files (tests, `pairdrag analyze`, status checks).

use std::borrow::Cow;
use std::collections::VecDeque;
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow_array::{
    Array, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::Schema;
use pairdrag_core::config::Recorded;
use pairdrag_core::{Bond, BondClass, Frame, StressParts, StressTensor};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};

use crate::error::IoError;
use crate::schema::{
    bonds_schema, frames_schema, stress_schema, LATER_COLUMNS, STRESS_PART_PREFIXES,
    TENSOR_COMPONENTS,
};

/// Radius (d) of every particle in a frames.parquet file without a `radius` column.
pub const DEFAULT_RADIUS: f64 = 0.5;

/// One row of `stress.parquet`.
#[derive(Clone, Debug, PartialEq)]
pub struct StressRow {
    pub sample: u64,
    pub strain: f64,
    pub time: f64,
    pub dt: f64,
    pub step: u64,
    /// Columns `sxx` … `syz`.
    pub total: StressTensor,
    /// Columns `coat_lub_*`, `outer_lub_*`, `spring_*`, `brownian_*`.
    pub parts: StressParts,
    pub viscosity: f64,
    pub n1_over_pe: f64,
    pub n2_over_pe: f64,
    pub solver_iterations: f64,
    pub rejected_steps: u64,
    /// Column `shear_rate`: γ̇τ_a of the sampled step (the imposed Pe under rate control, the
    /// realised rate under stress control). Files written before the column existed (all
    /// rate-controlled) get the rate of the run config in their metadata.
    pub shear_rate: f64,
}

fn open(path: &Path) -> Result<ParquetRecordBatchReaderBuilder<File>, IoError> {
    let file = File::open(path).map_err(|e| IoError::io(path, e))?;
    ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| IoError::parquet(path, e))
}

fn column<'a, A: Array + 'static>(
    batch: &'a RecordBatch,
    name: &str,
    path: &Path,
) -> Result<&'a A, IoError> {
    let col = batch
        .column_by_name(name)
        .ok_or_else(|| IoError::invalid(path, format!("no column `{name}`")))?;
    if col.null_count() > 0 {
        return Err(IoError::invalid(
            path,
            format!("column `{name}` holds nulls"),
        ));
    }
    col.as_any().downcast_ref::<A>().ok_or_else(|| {
        IoError::invalid(
            path,
            format!(
                "column `{name}` has type {}, not the expected one",
                col.data_type()
            ),
        )
    })
}

fn f64_col<'a>(batch: &'a RecordBatch, name: &str, path: &Path) -> Result<&'a [f64], IoError> {
    Ok(column::<Float64Array>(batch, name, path)?.values())
}

fn u64_col<'a>(batch: &'a RecordBatch, name: &str, path: &Path) -> Result<&'a [u64], IoError> {
    Ok(column::<UInt64Array>(batch, name, path)?.values())
}

/// The six columns `<prefix>sxx` … `<prefix>syz`.
fn tensor_cols<'a>(
    batch: &'a RecordBatch,
    prefix: &str,
    path: &Path,
) -> Result<[&'a [f64]; 6], IoError> {
    let mut cols: [&[f64]; 6] = [&[]; 6];
    for (slot, c) in cols.iter_mut().zip(TENSOR_COMPONENTS) {
        *slot = f64_col(batch, &format!("{prefix}s{c}"), path)?;
    }
    Ok(cols)
}

fn tensor_at(cols: &[&[f64]; 6], r: usize) -> StressTensor {
    StressTensor {
        xx: cols[0][r],
        yy: cols[1][r],
        zz: cols[2][r],
        xy: cols[3][r],
        xz: cols[4][r],
        yz: cols[5][r],
    }
}

/// Checks that the file has every column of `expected` with the same type (extra columns are
/// allowed, so later schema versions that add columns stay readable; the [`LATER_COLUMNS`]
/// may be missing, as in files written before they existed).
fn check_schema(found: &Schema, expected: &Schema, path: &Path) -> Result<(), IoError> {
    for field in expected.fields() {
        match found.field_with_name(field.name()) {
            Ok(f) if f.data_type() == field.data_type() => {}
            Err(_) if LATER_COLUMNS.contains(&field.name().as_str()) => {}
            Ok(f) => {
                return Err(IoError::invalid(
                    path,
                    format!(
                        "column `{}` has type {}, expected {}",
                        field.name(),
                        f.data_type(),
                        field.data_type()
                    ),
                ))
            }
            Err(_) => {
                return Err(IoError::invalid(
                    path,
                    format!("no column `{}`", field.name()),
                ))
            }
        }
    }
    Ok(())
}

/// The shear rate of a file without a `shear_rate` column: the rate-control Pe of the run
/// config stored in its `pairdrag.run_config` metadata (every such file is rate-controlled).
fn rate_from_metadata(
    builder: &ParquetRecordBatchReaderBuilder<File>,
    path: &Path,
) -> Result<f64, IoError> {
    let config = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .find(|kv| kv.key == "pairdrag.run_config")
        .and_then(|kv| kv.value.as_deref())
        .and_then(|json| serde_json::from_str::<Recorded>(json).ok())
        .map(|r| r.0);
    config.and_then(|c| c.shear_rate()).ok_or_else(|| {
        IoError::invalid(
            path,
            "no column `shear_rate`, and no rate-controlled run config in the file metadata",
        )
    })
}

/// Reads every row of a `stress.parquet` file, in file order.
pub fn read_stress(path: &Path) -> Result<Vec<StressRow>, IoError> {
    let builder = open(path)?;
    check_schema(builder.schema(), &stress_schema(), path)?;
    let fallback_rate = match builder.schema().field_with_name("shear_rate") {
        Ok(_) => None,
        Err(_) => Some(rate_from_metadata(&builder, path)?),
    };
    let reader = builder.build().map_err(|e| IoError::parquet(path, e))?;
    let mut rows = Vec::new();
    for batch in reader {
        let batch = batch.map_err(|e| IoError::arrow(path, e))?;
        let sample = u64_col(&batch, "sample", path)?;
        let strain = f64_col(&batch, "strain", path)?;
        let time = f64_col(&batch, "time", path)?;
        let dt = f64_col(&batch, "dt", path)?;
        let step = u64_col(&batch, "step", path)?;
        let total = tensor_cols(&batch, "", path)?;
        let [coat_prefix, outer_prefix, spring_prefix, brownian_prefix] = STRESS_PART_PREFIXES;
        let coat = tensor_cols(&batch, coat_prefix, path)?;
        let outer = tensor_cols(&batch, outer_prefix, path)?;
        let spring = tensor_cols(&batch, spring_prefix, path)?;
        let brownian = tensor_cols(&batch, brownian_prefix, path)?;
        let viscosity = f64_col(&batch, "viscosity", path)?;
        let n1_over_pe = f64_col(&batch, "n1_over_pe", path)?;
        let n2_over_pe = f64_col(&batch, "n2_over_pe", path)?;
        let solver_iterations = f64_col(&batch, "solver_iterations", path)?;
        let rejected_steps = u64_col(&batch, "rejected_steps", path)?;
        let shear_rate: Cow<[f64]> = match fallback_rate {
            Some(rate) => Cow::Owned(vec![rate; batch.num_rows()]),
            None => Cow::Borrowed(f64_col(&batch, "shear_rate", path)?),
        };
        rows.extend((0..batch.num_rows()).map(|r| StressRow {
            sample: sample[r],
            strain: strain[r],
            time: time[r],
            dt: dt[r],
            step: step[r],
            total: tensor_at(&total, r),
            parts: StressParts {
                coat_lubrication: tensor_at(&coat, r),
                outer_lubrication: tensor_at(&outer, r),
                spring: tensor_at(&spring, r),
                brownian: tensor_at(&brownian, r),
            },
            viscosity: viscosity[r],
            n1_over_pe: n1_over_pe[r],
            n2_over_pe: n2_over_pe[r],
            solver_iterations: solver_iterations[r],
            rejected_steps: rejected_steps[r],
            shear_rate: shear_rate[r],
        }));
    }
    Ok(rows)
}

/// Number of rows of any Parquet file, from its footer (no data is read).
pub fn count_rows(path: &Path) -> Result<usize, IoError> {
    let rows = open(path)?.metadata().file_metadata().num_rows();
    usize::try_from(rows).map_err(|_| IoError::invalid(path, format!("negative row count {rows}")))
}

/// Number of row groups of any Parquet file.
pub fn count_row_groups(path: &Path) -> Result<usize, IoError> {
    Ok(open(path)?.metadata().num_row_groups())
}

/// The file's key-value metadata in stored order, including the `ARROW:schema` entry the
/// Arrow writer adds. Keys without a value map to an empty string.
pub fn read_metadata(path: &Path) -> Result<Vec<(String, String)>, IoError> {
    let builder = open(path)?;
    let kv = builder.metadata().file_metadata().key_value_metadata();
    Ok(kv
        .into_iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect())
}

/// The value of one metadata key, if present.
pub fn read_metadata_value(path: &Path, key: &str) -> Result<Option<String>, IoError> {
    Ok(read_metadata(path)?
        .into_iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v))
}

/// Rows per record batch when streaming the large tables: bounds reader memory.
const STREAM_BATCH_ROWS: usize = 65_536;

/// All bonds of one sample of `bonds.parquet`.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleBonds {
    pub sample: u64,
    pub strain: f64,
    pub bonds: Vec<Bond>,
}

/// One frame of `frames.parquet`: positions (wrapped), non-affine velocities and radii, by
/// particle id (radii [`DEFAULT_RADIUS`] in files without a `radius` column).
#[derive(Clone, Debug, PartialEq)]
pub struct SampleFrame {
    pub sample: u64,
    pub strain: f64,
    pub frame: Frame,
}

/// Parses one record batch: rows of the current sample go into `current`; each sample that a
/// new sample index closes moves to `ready`.
type ParseBatch<T> =
    fn(&RecordBatch, &Path, &mut Option<T>, &mut VecDeque<T>) -> Result<(), IoError>;

/// Streams a table sample by sample (rows are stored in sample order), holding one record batch
/// and the samples it completes: memory is bounded by the batch size plus one sample.
pub struct SampleStream<T> {
    path: PathBuf,
    batches: ParquetRecordBatchReader,
    ready: VecDeque<T>,
    current: Option<T>,
    done: bool,
    parse: ParseBatch<T>,
}

impl<T> Iterator for SampleStream<T> {
    type Item = Result<T, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(t) = self.ready.pop_front() {
                return Some(Ok(t));
            }
            if self.done {
                return self.current.take().map(Ok);
            }
            match self.batches.next() {
                None => self.done = true,
                Some(Err(e)) => {
                    self.done = true;
                    self.current = None;
                    return Some(Err(IoError::arrow(&self.path, e)));
                }
                Some(Ok(batch)) => {
                    if let Err(e) =
                        (self.parse)(&batch, &self.path, &mut self.current, &mut self.ready)
                    {
                        self.done = true;
                        self.current = None;
                        self.ready.clear();
                        return Some(Err(e));
                    }
                }
            }
        }
    }
}

fn stream<T>(
    path: &Path,
    expected: &Schema,
    parse: ParseBatch<T>,
) -> Result<SampleStream<T>, IoError> {
    let builder = open(path)?;
    check_schema(builder.schema(), expected, path)?;
    let batches = builder
        .with_batch_size(STREAM_BATCH_ROWS)
        .build()
        .map_err(|e| IoError::parquet(path, e))?;
    Ok(SampleStream {
        path: path.to_path_buf(),
        batches,
        ready: VecDeque::new(),
        current: None,
        done: false,
        parse,
    })
}

/// Streams `bonds.parquet` one sample at a time.
pub fn read_bond_samples(path: &Path) -> Result<SampleStream<SampleBonds>, IoError> {
    stream(path, &bonds_schema(), parse_bonds)
}

/// Streams `frames.parquet` one frame at a time.
pub fn read_frames(path: &Path) -> Result<SampleStream<SampleFrame>, IoError> {
    stream(path, &frames_schema(), parse_frames)
}

fn out_of_order(path: &Path, previous: u64, found: u64) -> IoError {
    IoError::invalid(
        path,
        format!("rows are not in sample order: sample {found} after {previous}"),
    )
}

fn parse_bonds(
    batch: &RecordBatch,
    path: &Path,
    current: &mut Option<SampleBonds>,
    ready: &mut VecDeque<SampleBonds>,
) -> Result<(), IoError> {
    let sample = u64_col(batch, "sample", path)?;
    let strain = f64_col(batch, "strain", path)?;
    let i = column::<UInt32Array>(batch, "i", path)?.values();
    let j = column::<UInt32Array>(batch, "j", path)?.values();
    let gap = f64_col(batch, "gap", path)?;
    let n = [
        f64_col(batch, "nx", path)?,
        f64_col(batch, "ny", path)?,
        f64_col(batch, "nz", path)?,
    ];
    let f_lub = f64_col(batch, "f_lub", path)?;
    let f_spring = f64_col(batch, "f_spring", path)?;
    let in_contact = column::<BooleanArray>(batch, "in_contact", path)?;
    let class = column::<StringArray>(batch, "class", path)?;
    let sxy = f64_col(batch, "sxy", path)?;
    let n1 = f64_col(batch, "n1", path)?;
    for r in 0..batch.num_rows() {
        let class = match class.value(r) {
            "compression" => BondClass::Compression,
            "extension" => BondClass::Extension,
            other => {
                return Err(IoError::invalid(
                    path,
                    format!("column `class` holds {other:?}, expected compression or extension"),
                ))
            }
        };
        let bond = Bond {
            i: i[r],
            j: j[r],
            gap: gap[r],
            n: [n[0][r], n[1][r], n[2][r]],
            f_lub: f_lub[r],
            f_spring: f_spring[r],
            in_contact: in_contact.value(r),
            class,
            sxy: sxy[r],
            n1: n1[r],
        };
        match current {
            Some(c) if c.sample == sample[r] => c.bonds.push(bond),
            _ => {
                if let Some(c) = current.take() {
                    if sample[r] < c.sample {
                        return Err(out_of_order(path, c.sample, sample[r]));
                    }
                    ready.push_back(c);
                }
                *current = Some(SampleBonds {
                    sample: sample[r],
                    strain: strain[r],
                    bonds: vec![bond],
                });
            }
        }
    }
    Ok(())
}

fn parse_frames(
    batch: &RecordBatch,
    path: &Path,
    current: &mut Option<SampleFrame>,
    ready: &mut VecDeque<SampleFrame>,
) -> Result<(), IoError> {
    let sample = u64_col(batch, "sample", path)?;
    let strain = f64_col(batch, "strain", path)?;
    let offset = f64_col(batch, "lees_edwards_offset", path)?;
    let particle = column::<UInt32Array>(batch, "particle", path)?.values();
    let cols = ["x", "y", "z", "ux", "uy", "uz"];
    let mut c: [&[f64]; 6] = [&[]; 6];
    for (slot, name) in c.iter_mut().zip(cols) {
        *slot = f64_col(batch, name, path)?;
    }
    let radius = match batch.schema().field_with_name("radius") {
        Ok(_) => Some(f64_col(batch, "radius", path)?),
        Err(_) => None,
    };
    for r in 0..batch.num_rows() {
        if !matches!(current, Some(f) if f.sample == sample[r]) {
            if let Some(f) = current.take() {
                if sample[r] < f.sample {
                    return Err(out_of_order(path, f.sample, sample[r]));
                }
                ready.push_back(f);
            }
            *current = Some(SampleFrame {
                sample: sample[r],
                strain: strain[r],
                frame: Frame {
                    lees_edwards_offset: offset[r],
                    positions: Vec::new(),
                    velocities: Vec::new(),
                    radii: Vec::new(),
                },
            });
        }
        let f = current.as_mut().expect("set above");
        if particle[r] as usize != f.frame.positions.len() {
            return Err(IoError::invalid(
                path,
                format!(
                    "frame of sample {}: particle {} where {} was expected",
                    f.sample,
                    particle[r],
                    f.frame.positions.len()
                ),
            ));
        }
        f.frame.positions.push([c[0][r], c[1][r], c[2][r]]);
        f.frame.velocities.push([c[3][r], c[4][r], c[5][r]]);
        f.frame.radii.push(radius.map_or(DEFAULT_RADIUS, |a| a[r]));
    }
    Ok(())
}

/// Streams some f64 columns of any table, one record batch at a time (only those columns are
/// decoded): `visit` gets the columns in the order asked for.
pub fn for_each_f64_columns<E: From<IoError>>(
    path: &Path,
    columns: &[&str],
    mut visit: impl FnMut(&[&[f64]]) -> Result<(), E>,
) -> Result<(), E> {
    let builder = open(path)?;
    let schema = builder.parquet_schema();
    let mut leaves = Vec::new();
    for name in columns {
        let leaf = (0..schema.num_columns())
            .find(|&k| schema.column(k).name() == *name)
            .ok_or_else(|| IoError::invalid(path, format!("no column `{name}`")))?;
        leaves.push(leaf);
    }
    let mask = parquet::arrow::ProjectionMask::leaves(schema, leaves);
    let reader = builder
        .with_projection(mask)
        .with_batch_size(STREAM_BATCH_ROWS)
        .build()
        .map_err(|e| IoError::parquet(path, e))?;
    for batch in reader {
        let batch = batch.map_err(|e| IoError::arrow(path, e))?;
        let cols = columns
            .iter()
            .map(|c| f64_col(&batch, c, path))
            .collect::<Result<Vec<_>, _>>()?;
        visit(&cols)?;
    }
    Ok(())
}
