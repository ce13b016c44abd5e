//! Readers for the run's Parquet files (tests, `pairdrag analyze`, status checks).

use std::fs::File;
use std::path::Path;

use arrow_array::{Array, Float64Array, RecordBatch, UInt64Array};
use arrow_schema::Schema;
use pairdrag_core::{StressParts, StressTensor};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::error::IoError;
use crate::schema::{stress_schema, STRESS_PART_PREFIXES, TENSOR_COMPONENTS};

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
/// allowed, so later schema versions that add columns stay readable).
fn check_schema(found: &Schema, expected: &Schema, path: &Path) -> Result<(), IoError> {
    for field in expected.fields() {
        match found.field_with_name(field.name()) {
            Ok(f) if f.data_type() == field.data_type() => {}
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

/// Reads every row of a `stress.parquet` file, in file order.
pub fn read_stress(path: &Path) -> Result<Vec<StressRow>, IoError> {
    let builder = open(path)?;
    check_schema(builder.schema(), &stress_schema(), path)?;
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
