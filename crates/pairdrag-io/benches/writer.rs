//! Throughput and size of the `bonds.parquet` writer.
//!
//! `cargo bench -p pairdrag-io --bench writer` feeds realistic bond rows to [`RunWriters`]
//! (bonds only, default options) and prints rows/s (rows over the wall seconds of all
//! `sample()` calls plus `finish()`, one thread feeding, the file's encoder thread beside it)
//! and bytes per row of the finished file. It then encodes the same rows, cut into row groups
//! as the writer does, with alternative `WriterProperties` so encodings, zstd levels and page
//! settings can be compared.
//!
//! The rows are the bonds of `results/quick/phi=0.54/pe=1000/n=200/rep=0/bonds.parquet` when
//! that file exists (samples repeated with new indices and strains up to [`TARGET_ROWS`]),
//! otherwise synthetic N = 2000-like samples. `PAIRDRAG_BENCH_ROWS` overrides the row count,
//! `PAIRDRAG_BENCH_KEEP=<path>` keeps a copy of the writer's `bonds.parquet`,
//! `PAIRDRAG_BENCH_COLUMNS=1` prints bytes per row by column.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use pairdrag_core::{Bond, BondClass, Observer, Sample, StressParts};
use pairdrag_io::{bonds_schema, read_bond_samples, Compression, RunWriters, WriterOptions};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Encoding, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::schema::types::ColumnPath;

const TARGET_ROWS: usize = 2_000_000;
const ROW_GROUP_ROWS: usize = 65_536;
const REPEATS: usize = 3;

const F64_DATA: [&str; 9] = [
    "gap", "nx", "ny", "nz", "f_lub", "f_spring", "f_total", "sxy", "n1",
];

struct Rows {
    source: String,
    samples: Vec<(u64, f64, Vec<Bond>)>,
    rows: usize,
}

fn real_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../results/quick/phi=0.54/pe=1000/n=200/rep=0/bonds.parquet")
}

/// splitmix64
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// N = 2000-like bonds: ~9000 pairs, i < j sorted, gaps 0–0.25, unit normals, forces with
/// exponential tails.
fn synthetic_bonds(rng: &mut Rng) -> Vec<Bond> {
    let n_particles = 2000u32;
    let mut bonds = Vec::with_capacity(9200);
    for i in 0..n_particles {
        let count = (rng.next() % 10) as u32;
        let mut js: Vec<u32> = (0..count)
            .map(|_| i + 1 + (rng.next() % 400) as u32)
            .filter(|&j| j < n_particles)
            .collect();
        js.sort_unstable();
        js.dedup();
        for j in js {
            let gap = 0.25 * rng.uniform().powi(2);
            let n = [rng.normal(), rng.normal(), rng.normal()];
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let n = n.map(|c| c / norm);
            let in_contact = gap < 0.01;
            let tail = -rng.uniform().max(1e-300).ln();
            let f_lub = (rng.uniform() - 0.5).signum() * 3000.0 * tail;
            let f_spring = if in_contact {
                5000.0 * (0.01 - gap) / 0.01
            } else {
                0.0
            };
            let f = f_lub + f_spring;
            let r = 1.0 + gap;
            bonds.push(Bond {
                i,
                j,
                gap,
                n,
                f_lub,
                f_spring,
                in_contact,
                class: if n[0] * n[1] < 0.0 {
                    BondClass::Compression
                } else {
                    BondClass::Extension
                },
                sxy: -r * f * n[0] * n[1],
                n1: -r * f * (n[0] * n[0] - n[1] * n[1]),
            });
        }
    }
    bonds
}

fn load_rows() -> Rows {
    let target = std::env::var("PAIRDRAG_BENCH_ROWS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(TARGET_ROWS);
    let path = real_file();
    let (source, base): (String, Vec<Vec<Bond>>) = match read_bond_samples(&path) {
        Ok(stream) => (
            format!("real bonds from {}", path.display()),
            stream.map(|s| s.expect("readable bonds").bonds).collect(),
        ),
        Err(_) => {
            let mut rng = Rng(42);
            (
                "synthetic N=2000-like bonds".to_string(),
                (0..20).map(|_| synthetic_bonds(&mut rng)).collect(),
            )
        }
    };
    let mut samples = Vec::new();
    let mut rows = 0;
    for (index, bonds) in (0u64..).zip(base.iter().cycle()) {
        if rows >= target {
            break;
        }
        rows += bonds.len();
        samples.push((index, 0.01 * index as f64, bonds.clone()));
    }
    Rows {
        source,
        samples,
        rows,
    }
}

fn sample<'a>(index: u64, strain: f64, bonds: &'a [Bond]) -> Sample<'a> {
    Sample {
        index,
        strain,
        time: strain / 1000.0,
        progress: strain,
        dt: 1e-5,
        step: 10 * index,
        pe: 1000.0,
        stress: StressParts::default(),
        solver_iterations: 12.0,
        rejected_steps: 0,
        background_drag_power: 0.0,
        bonds,
        frame: None,
    }
}

fn bonds_only() -> WriterOptions {
    WriterOptions {
        stress: false,
        bonds: true,
        frames: false,
        compression: Compression::Zstd,
        row_group_rows: ROW_GROUP_ROWS,
        metadata: vec![("pairdrag.schema_version".into(), "1".into())],
    }
}

/// Best of [`REPEATS`]: (rows/s, bytes/row) of `RunWriters` end to end. The feeding thread
/// alone is not timed: with nothing else to do it waits on the bounded channel, so it would
/// show the encoder's rate; what a run's solver thread pays is the batch building below.
fn bench_run_writers(rows: &Rows) -> (f64, f64) {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut best = f64::INFINITY;
    let mut bytes = 0;
    for _ in 0..REPEATS {
        let run = dir.path().join("run");
        let _ = std::fs::remove_dir_all(&run);
        let start = Instant::now();
        let mut w = RunWriters::create(&run, &bonds_only()).expect("create writers");
        for (index, strain, bonds) in &rows.samples {
            w.sample(&sample(*index, *strain, bonds)).expect("sample");
        }
        w.finish().expect("finish");
        best = best.min(start.elapsed().as_secs_f64());
        bytes = std::fs::metadata(run.join("bonds.parquet"))
            .expect("bonds.parquet")
            .len();
        if let Some(keep) = std::env::var_os("PAIRDRAG_BENCH_KEEP") {
            std::fs::copy(run.join("bonds.parquet"), keep).expect("copy bonds.parquet");
        }
    }
    (rows.rows as f64 / best, bytes as f64 / rows.rows as f64)
}

/// The rows as record batches of `ROW_GROUP_ROWS` rows (the writer's row groups).
fn record_batches(rows: &Rows) -> Vec<RecordBatch> {
    let flat: Vec<(u64, f64, &Bond)> = rows
        .samples
        .iter()
        .flat_map(|(index, strain, bonds)| bonds.iter().map(move |b| (*index, *strain, b)))
        .collect();
    flat.chunks(ROW_GROUP_ROWS)
        .map(|chunk| {
            let f = |g: fn(&Bond) -> f64| -> ArrayRef {
                Arc::new(Float64Array::from_iter_values(chunk.iter().map(|r| g(r.2))))
            };
            let columns: Vec<ArrayRef> = vec![
                Arc::new(UInt64Array::from_iter_values(chunk.iter().map(|r| r.0))),
                Arc::new(Float64Array::from_iter_values(chunk.iter().map(|r| r.1))),
                Arc::new(UInt32Array::from_iter_values(chunk.iter().map(|r| r.2.i))),
                Arc::new(UInt32Array::from_iter_values(chunk.iter().map(|r| r.2.j))),
                f(|b| b.gap),
                f(|b| b.n[0]),
                f(|b| b.n[1]),
                f(|b| b.n[2]),
                f(|b| b.f_lub),
                f(|b| b.f_spring),
                f(|b| b.f_total()),
                Arc::new(BooleanArray::from_iter(
                    chunk.iter().map(|r| Some(r.2.in_contact)),
                )),
                Arc::new(StringArray::from_iter_values(
                    chunk.iter().map(|r| r.2.class.as_str()),
                )),
                f(|b| b.sxy),
                f(|b| b.n1),
            ];
            RecordBatch::try_new(bonds_schema(), columns).expect("batch")
        })
        .collect()
}

/// Best of [`REPEATS`]: (rows/s, bytes/row) of encoding prebuilt batches with `props`
/// (one row group per batch, as the writer does).
fn bench_encode(batches: &[RecordBatch], props: &WriterProperties) -> (f64, f64) {
    let rows: usize = batches.iter().map(RecordBatch::num_rows).sum();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bonds.parquet");
    let mut best = f64::INFINITY;
    let mut columns = Vec::new();
    for _ in 0..REPEATS {
        let start = Instant::now();
        let file = std::fs::File::create(&path).expect("create");
        let mut w = ArrowWriter::try_new(file, bonds_schema(), Some(props.clone())).expect("w");
        for b in batches {
            w.write(b).expect("write");
            w.flush().expect("flush");
        }
        let meta = w.finish().expect("footer");
        w.inner().sync_all().expect("sync");
        best = best.min(start.elapsed().as_secs_f64());
        columns = column_bytes(&meta);
    }
    if std::env::var_os("PAIRDRAG_BENCH_COLUMNS").is_some() {
        let per_row: Vec<String> = columns
            .iter()
            .map(|(name, b)| format!("{name} {:.2}", *b as f64 / rows as f64))
            .collect();
        println!("    bytes/row by column: {}", per_row.join(", "));
    }
    let bytes = std::fs::metadata(&path).expect("file").len();
    (rows as f64 / best, bytes as f64 / rows as f64)
}

/// Compressed bytes of every column over all row groups.
fn column_bytes(meta: &parquet::file::metadata::ParquetMetaData) -> Vec<(String, i64)> {
    let mut out: Vec<(String, i64)> = Vec::new();
    for rg in meta.row_groups() {
        for (k, c) in rg.columns().iter().enumerate() {
            if out.len() <= k {
                out.push((c.column_path().string(), 0));
            }
            out[k].1 += c.compressed_size();
        }
    }
    out
}

fn zstd(level: i32) -> parquet::basic::Compression {
    parquet::basic::Compression::ZSTD(ZstdLevel::try_new(level).expect("zstd level"))
}

fn col(name: &str) -> ColumnPath {
    ColumnPath::from(name)
}

/// The properties of the original writer: zstd 3, PLAIN everywhere, dictionary for `class`.
fn baseline(level: i32) -> parquet::file::properties::WriterPropertiesBuilder {
    WriterProperties::builder()
        .set_compression(zstd(level))
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
        .set_dictionary_enabled(false)
        .set_column_dictionary_enabled(col("class"), true)
}

fn with_bss(
    mut b: parquet::file::properties::WriterPropertiesBuilder,
) -> parquet::file::properties::WriterPropertiesBuilder {
    for name in F64_DATA {
        b = b.set_column_encoding(col(name), Encoding::BYTE_STREAM_SPLIT);
    }
    b
}

/// BYTE_STREAM_SPLIT floats, delta-packed ids, dictionary for the per-sample constants and
/// `class`, RLE booleans.
fn tuned(level: i32) -> parquet::file::properties::WriterPropertiesBuilder {
    with_bss(baseline(level))
        .set_column_encoding(col("sample"), Encoding::DELTA_BINARY_PACKED)
        .set_column_encoding(col("i"), Encoding::DELTA_BINARY_PACKED)
        .set_column_encoding(col("j"), Encoding::DELTA_BINARY_PACKED)
        .set_column_dictionary_enabled(col("strain"), true)
        .set_column_encoding(col("in_contact"), Encoding::RLE)
}

fn main() {
    let rows = load_rows();
    println!(
        "bonds writer bench: {} rows in {} samples ({}), row groups of {ROW_GROUP_ROWS}",
        rows.rows,
        rows.samples.len(),
        rows.source
    );
    println!("{:<58} {:>12} {:>10}", "setting", "M rows/s", "bytes/row");
    let report = |name: &str, (rate, size): (f64, f64)| {
        println!("{name:<58} {:>12.2} {size:>10.2}", rate / 1e6);
    };
    report(
        "RunWriters end to end (sample()+finish(), writer.rs)",
        bench_run_writers(&rows),
    );

    let start = Instant::now();
    let batches = record_batches(&rows);
    let build = start.elapsed().as_secs_f64();
    println!(
        "(building the Arrow batches alone, what a run's solver thread does: {:.2} M rows/s)",
        rows.rows as f64 / build / 1e6
    );
    let variants: Vec<(&str, WriterProperties)> = vec![
        ("encode: original (PLAIN, zstd 3)", baseline(3).build()),
        ("encode: original, zstd 1", baseline(1).build()),
        ("encode: uncompressed PLAIN", {
            baseline(3)
                .set_compression(parquet::basic::Compression::UNCOMPRESSED)
                .build()
        }),
        ("encode: BSS floats, zstd 3", with_bss(baseline(3)).build()),
        ("encode: BSS floats, zstd 1", with_bss(baseline(1)).build()),
        (
            "encode: tuned (BSS, delta ids, dict strain, RLE bool), zstd 3",
            tuned(3).build(),
        ),
        ("encode: tuned, zstd 1", tuned(1).build()),
        ("encode: tuned, zstd 1, chunk statistics only", {
            tuned(1)
                .set_statistics_enabled(EnabledStatistics::Chunk)
                .build()
        }),
        ("encode: tuned, zstd 1, no statistics", {
            tuned(1)
                .set_statistics_enabled(EnabledStatistics::None)
                .build()
        }),
        ("encode: tuned, zstd 1, 8 MiB pages", {
            tuned(1)
                .set_data_page_size_limit(8 << 20)
                .set_data_page_row_count_limit(ROW_GROUP_ROWS)
                .build()
        }),
        ("encode: tuned, zstd 1, 64 KiB pages", {
            tuned(1).set_data_page_size_limit(64 << 10).build()
        }),
        ("encode: tuned, zstd 1, writer version 2.0 pages", {
            tuned(1)
                .set_writer_version(WriterVersion::PARQUET_2_0)
                .build()
        }),
        ("encode: tuned, zstd 3, 2.0 pages, chunk statistics", {
            tuned(3)
                .set_writer_version(WriterVersion::PARQUET_2_0)
                .set_statistics_enabled(EnabledStatistics::Chunk)
                .build()
        }),
        ("encode: tuned, zstd 6", tuned(6).build()),
        ("encode: BSS floats, PLAIN ints, zstd 1, 8 MiB pages", {
            with_bss(baseline(1))
                .set_data_page_size_limit(8 << 20)
                .set_data_page_row_count_limit(ROW_GROUP_ROWS)
                .build()
        }),
        ("encode: tuned, zstd 3, 8 MiB pages", {
            tuned(3)
                .set_data_page_size_limit(8 << 20)
                .set_data_page_row_count_limit(ROW_GROUP_ROWS)
                .build()
        }),
        ("encode: tuned, zstd 1, 8 MiB pages, chunk statistics", {
            tuned(1)
                .set_data_page_size_limit(8 << 20)
                .set_data_page_row_count_limit(ROW_GROUP_ROWS)
                .set_statistics_enabled(EnabledStatistics::Chunk)
                .build()
        }),
    ];
    for (name, props) in &variants {
        report(name, bench_encode(&batches, props));
    }
}
