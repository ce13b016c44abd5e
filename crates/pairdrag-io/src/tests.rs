//! Write synthetic samples, finish, and read the files back with the parquet crate.

use std::fs::File;
use std::path::Path;

use arrow_array::{
    Array, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use pairdrag_core::{Bond, BondClass, Frame, Observer, Sample, StressParts, StressTensor};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::*;

const PE: f64 = 50.0;
const N_PARTICLES: usize = 12;
const BONDS_PER_SAMPLE: usize = 7;

fn tensor(seed: f64) -> StressTensor {
    StressTensor {
        xx: seed + 0.1,
        yy: seed - 0.2,
        zz: seed + 0.3,
        xy: 2.0 * seed + 0.5,
        xz: -seed,
        yz: 0.25 * seed,
    }
}

fn parts(index: u64) -> StressParts {
    let s = index as f64;
    StressParts {
        coat_lubrication: tensor(s),
        outer_lubrication: tensor(0.5 * s + 1.0),
        spring: tensor(-0.25 * s),
        brownian: tensor(0.125 * s - 3.0),
    }
}

fn bond(index: u64, k: usize) -> Bond {
    let s = index as f64;
    let kk = k as f64;
    let f_lub = 10.0 * kk - 3.0 * s;
    let f_spring = 0.5 * kk;
    Bond {
        i: k as u32,
        j: (k + 1 + index as usize) as u32,
        gap: 0.001 * (kk + 1.0) + 1e-5 * s,
        n: [0.6, -0.8 * (kk / 10.0), 0.1 * s],
        f_lub,
        f_spring,
        in_contact: k.is_multiple_of(3),
        class: if (k + index as usize).is_multiple_of(2) {
            BondClass::Compression
        } else {
            BondClass::Extension
        },
        sxy: -(f_lub + f_spring) * 0.48,
        n1: (f_lub + f_spring) * 0.11,
    }
}

fn bonds(index: u64, count: usize) -> Vec<Bond> {
    (0..count).map(|k| bond(index, k)).collect()
}

fn frame(index: u64) -> Frame {
    let s = index as f64;
    Frame {
        lees_edwards_offset: 0.75 * s,
        positions: (0..N_PARTICLES)
            .map(|p| [p as f64, s, -(p as f64) * 0.5])
            .collect(),
        velocities: (0..N_PARTICLES)
            .map(|p| [0.01 * p as f64, -s, 1.0])
            .collect(),
        // bidisperse: particles 0..4 large (diameter 1.4), the rest 0.5
        radii: (0..N_PARTICLES)
            .map(|p| if p < 4 { 0.7 } else { 0.5 })
            .collect(),
    }
}

fn sample<'a>(index: u64, bonds: &'a [Bond], frame: Option<&'a Frame>) -> Sample<'a> {
    Sample {
        index,
        strain: 0.01 * index as f64,
        time: 0.01 * index as f64 / PE,
        progress: 0.01 * index as f64,
        dt: 1e-5 * (1.0 + index as f64),
        step: 10 * index,
        pe: PE,
        stress: parts(index),
        solver_iterations: 12.5 + index as f64,
        rejected_steps: index / 3,
        background_drag_power: 0.5,
        bonds,
        frame,
    }
}

fn has_frame(index: u64) -> bool {
    index.is_multiple_of(2)
}

/// Feeds samples `0..n` (bonds every sample, frames on even samples) to `obs`.
fn feed(obs: &mut impl Observer, n: u64) {
    for index in 0..n {
        let b = bonds(index, BONDS_PER_SAMPLE);
        let f = frame(index);
        let s = sample(index, &b, has_frame(index).then_some(&f));
        obs.sample(&s).unwrap();
    }
}

fn options(row_group_rows: usize) -> WriterOptions {
    let config = serde_json::json!({"flow": {"pe": PE}, "system": {"n": N_PARTICLES}});
    WriterOptions {
        stress: true,
        bonds: true,
        frames: true,
        compression: Compression::Zstd,
        row_group_rows,
        metadata: standard_metadata(&config.to_string(), "6pi_eta_a3"),
    }
}

fn read_batches(path: &Path) -> (Vec<RecordBatch>, usize) {
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap()).unwrap();
    let row_groups = builder.metadata().num_row_groups();
    let batches = builder
        .build()
        .unwrap()
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    (batches, row_groups)
}

fn f64s(batches: &[RecordBatch], name: &str) -> Vec<f64> {
    batches
        .iter()
        .flat_map(|b| {
            let col = b
                .column_by_name(name)
                .unwrap_or_else(|| panic!("column {name}"));
            assert_eq!(col.null_count(), 0);
            col.as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .values()
                .to_vec()
        })
        .collect()
}

fn u64s(batches: &[RecordBatch], name: &str) -> Vec<u64> {
    batches
        .iter()
        .flat_map(|b| {
            let col = b.column_by_name(name).unwrap();
            col.as_any()
                .downcast_ref::<UInt64Array>()
                .unwrap()
                .values()
                .to_vec()
        })
        .collect()
}

fn u32s(batches: &[RecordBatch], name: &str) -> Vec<u32> {
    batches
        .iter()
        .flat_map(|b| {
            let col = b.column_by_name(name).unwrap();
            col.as_any()
                .downcast_ref::<UInt32Array>()
                .unwrap()
                .values()
                .to_vec()
        })
        .collect()
}

fn bools(batches: &[RecordBatch], name: &str) -> Vec<bool> {
    batches
        .iter()
        .flat_map(|b| {
            let col = b.column_by_name(name).unwrap();
            let arr = col.as_any().downcast_ref::<BooleanArray>().unwrap();
            (0..arr.len()).map(|r| arr.value(r)).collect::<Vec<_>>()
        })
        .collect()
}

fn strings(batches: &[RecordBatch], name: &str) -> Vec<String> {
    batches
        .iter()
        .flat_map(|b| {
            let col = b.column_by_name(name).unwrap();
            let arr = col.as_any().downcast_ref::<StringArray>().unwrap();
            (0..arr.len())
                .map(|r| arr.value(r).to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

fn file_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn assert_standard_metadata(path: &Path) {
    let meta = read_metadata(path).unwrap();
    let get = |key: &str| {
        meta.iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("{}: no metadata key {key}", path.display()))
    };
    assert_eq!(get("pairdrag.schema_version"), "2");
    assert_eq!(get("pairdrag.units.length"), "d");
    assert_eq!(get("pairdrag.units.force"), "kT/d");
    assert_eq!(get("pairdrag.units.time"), "6 pi eta a^3 / kT");
    assert_eq!(get("pairdrag.units.stress"), "kT/d^3");
    assert_eq!(get("pairdrag.pe_convention"), "6pi_eta_a3");
    let config: serde_json::Value = serde_json::from_str(&get("pairdrag.run_config")).unwrap();
    assert_eq!(config["flow"]["pe"], PE);
    let mut keys: Vec<&str> = meta.iter().map(|(k, _)| k.as_str()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(
        keys.len(),
        meta.len(),
        "{}: a key written twice",
        path.display()
    );

    // The Arrow schema carries a unit on every field (field metadata lives only in the footer's
    // ARROW:schema entry). Its schema-level metadata shows here either way, since the parquet
    // crate also copies the footer's entries into it; that ARROW:schema itself holds them, as
    // pyarrow needs, is checked by python/tests/test_units.py.
    let file = std::fs::File::open(path).unwrap();
    let arrow = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .schema()
        .clone();
    for (k, v) in meta.iter().filter(|(k, _)| k.starts_with("pairdrag.")) {
        assert_eq!(
            arrow.metadata().get(k),
            Some(v),
            "{}: schema lacks {k}",
            path.display()
        );
    }
    let unit = |name: &str| {
        arrow
            .field_with_name(name)
            .ok()
            .and_then(|f| f.metadata().get(UNIT_KEY).cloned())
    };
    for f in arrow.fields() {
        assert!(
            unit(f.name()).is_some(),
            "{}: `{}` has no unit",
            path.display(),
            f.name()
        );
    }
    // sxy is a stress in stress.parquet, a stress × volume in bonds.parquet
    let sxy = if arrow.field_with_name("gap").is_ok() {
        "kT"
    } else {
        "kT/d^3"
    };
    let expected = [
        ("time", "tau_a"),
        ("sxy", sxy),
        ("viscosity", "kT/d^3"),
        ("shear_rate", "1/tau_a"),
        ("f_total", "kT/d"),
        ("ux", "d/tau_a"),
        ("radius", "d"),
        ("particle", "1"),
    ];
    for (name, u) in expected
        .into_iter()
        .filter(|(n, _)| arrow.field_with_name(n).is_ok())
    {
        assert_eq!(unit(name).as_deref(), Some(u), "{}: {name}", path.display());
    }
}

#[test]
fn writes_three_tables_with_several_row_groups() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("phi=0.5/pe=50/n=12/rep=0");
    let rows_per_group = 16;
    let n_samples = 6u64;
    let mut writers = RunWriters::create(&run, &options(rows_per_group)).unwrap();
    feed(&mut writers, n_samples);

    // Before finish: only temporary names.
    assert_eq!(
        file_names(&run),
        [
            "bonds.parquet.tmp",
            "frames.parquet.tmp",
            "stress.parquet.tmp"
        ]
    );
    writers.finish().unwrap();
    assert_eq!(
        file_names(&run),
        ["bonds.parquet", "frames.parquet", "stress.parquet"]
    );

    // bonds: 6 x 7 = 42 rows in groups of 16, 16, 10.
    let bonds_path = run.join(BONDS_FILE);
    let (b, groups) = read_batches(&bonds_path);
    let n_bonds = n_samples as usize * BONDS_PER_SAMPLE;
    assert_eq!(count_rows(&bonds_path).unwrap(), n_bonds);
    assert_eq!(groups, 3);
    assert_eq!(count_row_groups(&bonds_path).unwrap(), 3);
    let expected: Vec<(u64, Bond)> = (0..n_samples)
        .flat_map(|s| (0..BONDS_PER_SAMPLE).map(move |k| (s, bond(s, k))))
        .collect();
    assert_eq!(
        u64s(&b, "sample"),
        expected.iter().map(|(s, _)| *s).collect::<Vec<_>>()
    );
    let strain: Vec<f64> = expected.iter().map(|(s, _)| 0.01 * *s as f64).collect();
    assert_eq!(f64s(&b, "strain"), strain);
    let col = |f: fn(&Bond) -> f64| expected.iter().map(|(_, b)| f(b)).collect::<Vec<f64>>();
    assert_eq!(
        u32s(&b, "i"),
        expected.iter().map(|(_, b)| b.i).collect::<Vec<_>>()
    );
    assert_eq!(
        u32s(&b, "j"),
        expected.iter().map(|(_, b)| b.j).collect::<Vec<_>>()
    );
    assert_eq!(f64s(&b, "gap"), col(|b| b.gap));
    assert_eq!(f64s(&b, "nx"), col(|b| b.n[0]));
    assert_eq!(f64s(&b, "ny"), col(|b| b.n[1]));
    assert_eq!(f64s(&b, "nz"), col(|b| b.n[2]));
    assert_eq!(f64s(&b, "f_lub"), col(|b| b.f_lub));
    assert_eq!(f64s(&b, "f_spring"), col(|b| b.f_spring));
    assert_eq!(f64s(&b, "f_total"), col(|b| b.f_lub + b.f_spring));
    assert_eq!(f64s(&b, "sxy"), col(|b| b.sxy));
    assert_eq!(f64s(&b, "n1"), col(|b| b.n1));
    assert_eq!(
        bools(&b, "in_contact"),
        expected
            .iter()
            .map(|(_, b)| b.in_contact)
            .collect::<Vec<_>>()
    );
    let class = strings(&b, "class");
    assert_eq!(
        class,
        expected
            .iter()
            .map(|(_, b)| b.class.as_str().to_string())
            .collect::<Vec<_>>()
    );
    assert!(class.iter().any(|c| c == "compression"));
    assert!(class.iter().any(|c| c == "extension"));
    assert!(b[0].schema().fields().iter().all(|f| !f.is_nullable()));

    // frames: samples 0, 2, 4 x 12 particles = 36 rows in groups of 16, 16, 4.
    let frames_path = run.join(FRAMES_FILE);
    let (f, groups) = read_batches(&frames_path);
    assert_eq!(count_rows(&frames_path).unwrap(), 36);
    assert_eq!(groups, 3);
    let frame_samples: Vec<u64> = (0..n_samples).filter(|s| has_frame(*s)).collect();
    let per_row = |g: &dyn Fn(u64, usize) -> f64| {
        frame_samples
            .iter()
            .flat_map(|&s| (0..N_PARTICLES).map(move |p| (s, p)))
            .map(|(s, p)| g(s, p))
            .collect::<Vec<f64>>()
    };
    assert_eq!(
        u64s(&f, "sample"),
        frame_samples
            .iter()
            .flat_map(|&s| std::iter::repeat_n(s, N_PARTICLES))
            .collect::<Vec<_>>()
    );
    assert_eq!(
        u32s(&f, "particle"),
        frame_samples
            .iter()
            .flat_map(|_| 0..N_PARTICLES as u32)
            .collect::<Vec<_>>()
    );
    assert_eq!(f64s(&f, "strain"), per_row(&|s, _| 0.01 * s as f64));
    assert_eq!(
        f64s(&f, "lees_edwards_offset"),
        per_row(&|s, _| frame(s).lees_edwards_offset)
    );
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        assert_eq!(
            f64s(&f, name),
            per_row(&|s, p| frame(s).positions[p][k]),
            "{name}"
        );
    }
    for (k, name) in ["ux", "uy", "uz"].iter().enumerate() {
        assert_eq!(
            f64s(&f, name),
            per_row(&|s, p| frame(s).velocities[p][k]),
            "{name}"
        );
    }
    assert_eq!(f64s(&f, "radius"), per_row(&|s, p| frame(s).radii[p]));

    // stress: one row per sample, exact values.
    let stress_path = run.join(STRESS_FILE);
    let rows = read_stress(&stress_path).unwrap();
    assert_eq!(rows.len(), n_samples as usize);
    for (r, row) in rows.iter().enumerate() {
        let b = bonds(r as u64, BONDS_PER_SAMPLE);
        let s = sample(r as u64, &b, None);
        assert_eq!(row.sample, r as u64);
        assert_eq!(row.strain, s.strain);
        assert_eq!(row.time, s.time);
        assert_eq!(row.dt, s.dt);
        assert_eq!(row.step, s.step);
        assert_eq!(row.total, s.stress.total());
        assert_eq!(row.parts, s.stress);
        assert_eq!(row.viscosity, s.viscosity());
        assert_eq!(row.viscosity, s.stress.total().xy / PE);
        assert_eq!(row.n1_over_pe, s.n1_over_pe());
        assert_eq!(row.n2_over_pe, s.n2_over_pe());
        assert_eq!(row.solver_iterations, s.solver_iterations);
        assert_eq!(row.rejected_steps, s.rejected_steps);
        assert_eq!(row.shear_rate, PE);
    }
    let (st, _) = read_batches(&stress_path);
    assert_eq!(f64s(&st, "shear_rate"), vec![PE; n_samples as usize]);
    assert_eq!(
        f64s(&st, "coat_lub_sxy"),
        (0..n_samples)
            .map(|i| parts(i).coat_lubrication.xy)
            .collect::<Vec<_>>()
    );
    assert_eq!(
        f64s(&st, "brownian_szz"),
        (0..n_samples)
            .map(|i| parts(i).brownian.zz)
            .collect::<Vec<_>>()
    );
    let names: Vec<String> = st[0]
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    assert_eq!(
        names,
        stress_schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect::<Vec<_>>()
    );

    for path in [&stress_path, &bonds_path, &frames_path] {
        assert_standard_metadata(path);
    }
}

#[test]
fn stress_closes_a_row_group_every_4096_rows() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriterOptions {
        bonds: false,
        frames: false,
        compression: Compression::None,
        ..options(1024)
    };
    let mut writers = RunWriters::create(dir.path(), &opts).unwrap();
    let n = 2 * STRESS_ROWS_PER_GROUP as u64 + 100;
    for index in 0..n {
        writers.write_sample(&sample(index, &[], None)).unwrap();
    }
    writers.finish().unwrap();
    assert_eq!(file_names(dir.path()), ["stress.parquet"]);
    let path = dir.path().join(STRESS_FILE);
    assert_eq!(count_rows(&path).unwrap(), n as usize);
    assert_eq!(count_row_groups(&path).unwrap(), 3);
    let rows = read_stress(&path).unwrap();
    assert!(rows
        .iter()
        .enumerate()
        .all(|(r, row)| row.sample == r as u64));
    assert_eq!(rows[4100].total, parts(4100).total());
    assert_standard_metadata(&path);
}

#[test]
fn bond_rows_split_exactly_at_the_row_group_size() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriterOptions {
        stress: false,
        frames: false,
        ..options(10)
    };
    let mut writers = RunWriters::create(dir.path(), &opts).unwrap();
    // One sample with 25 bonds: row groups of 10, 10, 5.
    let b = bonds(0, 25);
    writers.write_sample(&sample(0, &b, None)).unwrap();
    writers.finish().unwrap();
    let path = dir.path().join(BONDS_FILE);
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&path).unwrap()).unwrap();
    let sizes: Vec<i64> = builder
        .metadata()
        .row_groups()
        .iter()
        .map(|g| g.num_rows())
        .collect();
    assert_eq!(sizes, [10, 10, 5]);
}

#[test]
fn dropped_writers_leave_only_tmp_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut writers = RunWriters::create(dir.path(), &options(16)).unwrap();
    feed(&mut writers, 3);
    drop(writers);
    assert_eq!(
        file_names(dir.path()),
        [
            "bonds.parquet.tmp",
            "frames.parquet.tmp",
            "stress.parquet.tmp"
        ]
    );
}

#[test]
fn writers_dropped_mid_run_can_be_recreated_at_once_in_the_same_folder() {
    // a failed run's writers are dropped, and the retry opens the same temporary files at
    // once: the encoder threads of the first set must be gone by then, or they would write
    // into the retry's files
    let dir = tempfile::tempdir().unwrap();
    for _ in 0..5 {
        let mut first = RunWriters::create(dir.path(), &options(4)).unwrap();
        feed(&mut first, 40);
        drop(first);
        let mut retry = RunWriters::create(dir.path(), &options(4)).unwrap();
        feed(&mut retry, 3);
        retry.finish().unwrap();
        assert_eq!(count_rows(&dir.path().join(STRESS_FILE)).unwrap(), 3);
        assert_eq!(
            count_rows(&dir.path().join(BONDS_FILE)).unwrap(),
            3 * BONDS_PER_SAMPLE
        );
        assert_eq!(
            count_rows(&dir.path().join(FRAMES_FILE)).unwrap(),
            2 * N_PARTICLES
        );
    }
}

/// A stand-in for a simulation that fails after `fail_at` samples.
fn failing_run(obs: &mut impl Observer, fail_at: u64) -> Result<(), String> {
    for index in 0..100 {
        if index == fail_at {
            return Err(format!("step rejected too often at sample {index}"));
        }
        let b = bonds(index, BONDS_PER_SAMPLE);
        let f = frame(index);
        obs.sample(&sample(index, &b, has_frame(index).then_some(&f)))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[test]
fn finish_after_a_failed_run_keeps_the_rows_so_far() {
    let dir = tempfile::tempdir().unwrap();
    let mut writers = RunWriters::create(dir.path(), &options(16)).unwrap();
    assert!(failing_run(&mut writers, 5).is_err());
    writers.finish().unwrap();
    assert_eq!(count_rows(&dir.path().join(STRESS_FILE)).unwrap(), 5);
    assert_eq!(
        count_rows(&dir.path().join(BONDS_FILE)).unwrap(),
        5 * BONDS_PER_SAMPLE
    );
    assert_eq!(
        count_rows(&dir.path().join(FRAMES_FILE)).unwrap(),
        3 * N_PARTICLES
    );
}

#[test]
fn empty_run_gives_empty_readable_files() {
    let dir = tempfile::tempdir().unwrap();
    RunWriters::create(dir.path(), &options(16))
        .unwrap()
        .finish()
        .unwrap();
    for name in [STRESS_FILE, BONDS_FILE, FRAMES_FILE] {
        let path = dir.path().join(name);
        assert_eq!(count_rows(&path).unwrap(), 0);
        assert_standard_metadata(&path);
    }
    assert!(read_stress(&dir.path().join(STRESS_FILE))
        .unwrap()
        .is_empty());
}

#[test]
fn disabled_tables_write_no_files() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriterOptions {
        stress: false,
        bonds: false,
        frames: false,
        ..options(16)
    };
    let mut writers = RunWriters::create(dir.path(), &opts).unwrap();
    feed(&mut writers, 4);
    writers.finish().unwrap();
    assert!(file_names(dir.path()).is_empty());
}

#[test]
fn bad_input_errors_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let e = RunWriters::create(dir.path(), &options(0)).err().unwrap();
    assert_eq!(e.path(), dir.path());

    let mut writers = RunWriters::create(dir.path(), &options(16)).unwrap();
    let mut f = frame(0);
    f.velocities.pop();
    let e = writers.write_sample(&sample(0, &[], Some(&f))).unwrap_err();
    assert_eq!(e.path(), dir.path().join(FRAMES_FILE));
    assert!(e.to_string().contains("frames.parquet"), "{e}");
    writers.finish().unwrap();

    let missing = dir.path().join("nope.parquet");
    let e = read_stress(&missing).unwrap_err();
    assert!(e.to_string().contains("nope.parquet"), "{e}");
    // A bonds file is not a stress file.
    let e = read_stress(&dir.path().join(BONDS_FILE)).unwrap_err();
    assert!(matches!(e, IoError::Invalid { .. }), "{e}");
}

#[test]
fn options_follow_the_output_config() {
    let out = pairdrag_core::config::OutputConfig {
        frames: false,
        compression: Compression::None,
        ..Default::default()
    };
    let o = WriterOptions::from_output(&out, standard_metadata("{}", "x"));
    assert!(o.stress && o.bonds && !o.frames);
    assert_eq!(o.compression, Compression::None);
    assert_eq!(o.row_group_rows, 65536);
    assert_eq!(o.metadata.len(), 7);
}

/// Feeds samples `range` (as `feed` does) to `obs`.
fn feed_range(obs: &mut impl Observer, range: std::ops::Range<u64>) {
    for index in range {
        let b = bonds(index, BONDS_PER_SAMPLE);
        let f = frame(index);
        let s = sample(index, &b, has_frame(index).then_some(&f));
        obs.sample(&s).unwrap();
    }
}

/// Segments closed at arbitrary samples, and a crash that loses the rows after the last
/// checkpoint, merge into files byte-identical to an uninterrupted single segment.
#[test]
fn segmented_output_is_independent_of_checkpoints_and_crashes() {
    let opts = options(16);
    let once = tempfile::tempdir().unwrap();
    let mut w = SegmentedWriters::open(once.path(), &opts, 0).unwrap();
    feed_range(&mut w, 0..40);
    w.finish().unwrap();

    let cut = tempfile::tempdir().unwrap();
    let mut w = SegmentedWriters::open(cut.path(), &opts, 0).unwrap();
    feed_range(&mut w, 0..5);
    assert_eq!(w.close_segment().unwrap(), 1);
    feed_range(&mut w, 5..23);
    assert_eq!(w.close_segment().unwrap(), 2);
    // rows 23..30 go into segment 2, then the process "dies" before the next checkpoint
    feed_range(&mut w, 23..30);
    drop(w);
    // resume from the checkpoint that recorded 2 segments: samples 23.. are written again
    let mut w = SegmentedWriters::open(cut.path(), &opts, 2).unwrap();
    feed_range(&mut w, 23..40);
    w.finish().unwrap();

    for name in [STRESS_FILE, BONDS_FILE, FRAMES_FILE] {
        let a = std::fs::read(once.path().join(name)).unwrap();
        let b = std::fs::read(cut.path().join(name)).unwrap();
        assert!(a == b, "{name} differs");
    }
    assert!(segments_complete(cut.path(), 3).unwrap());
    remove_segments(cut.path()).unwrap();
    assert!(!cut.path().join(PARTS_DIR).exists());
    let (_, groups) = read_batches(&cut.path().join(BONDS_FILE));
    assert_eq!(groups, (40 * BONDS_PER_SAMPLE).div_ceil(16));
    assert_eq!(
        count_rows(&cut.path().join(BONDS_FILE)).unwrap(),
        40 * BONDS_PER_SAMPLE
    );
}

#[test]
fn bond_and_frame_streams_give_back_each_sample_whole() {
    // Row groups of 5 rows split samples of 7 bonds across groups; the stream must regroup them.
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let n_samples = 9u64;
    let mut writers = RunWriters::create(&run, &options(5)).unwrap();
    feed(&mut writers, n_samples);
    writers.finish().unwrap();

    let got: Vec<SampleBonds> = read_bond_samples(&run.join(BONDS_FILE))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(got.len(), n_samples as usize);
    for (index, s) in (0..n_samples).zip(&got) {
        assert_eq!(s.sample, index);
        assert_eq!(s.strain, 0.01 * index as f64);
        assert_eq!(s.bonds, bonds(index, BONDS_PER_SAMPLE));
    }

    let frames: Vec<SampleFrame> = read_frames(&run.join(FRAMES_FILE))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let expected: Vec<u64> = (0..n_samples).filter(|&i| has_frame(i)).collect();
    assert_eq!(
        frames.iter().map(|f| f.sample).collect::<Vec<_>>(),
        expected
    );
    for f in &frames {
        assert_eq!(f.frame, frame(f.sample));
    }
}

#[test]
fn streams_refuse_a_file_of_the_wrong_table() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut writers = RunWriters::create(&run, &options(5)).unwrap();
    feed(&mut writers, 2);
    writers.finish().unwrap();
    let err = read_bond_samples(&run.join(FRAMES_FILE))
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("frames.parquet") && err.contains("column"),
        "{err}"
    );
}

#[test]
fn column_stream_reads_only_the_asked_columns_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut writers = RunWriters::create(&run, &options(5)).unwrap();
    feed(&mut writers, 4);
    writers.finish().unwrap();
    let mut got: Vec<(f64, f64)> = Vec::new();
    for_each_f64_columns::<IoError>(&run.join(BONDS_FILE), &["f_lub", "strain"], |c| {
        got.extend(c[0].iter().zip(c[1]).map(|(a, b)| (*a, *b)));
        Ok(())
    })
    .unwrap();
    let expected: Vec<(f64, f64)> = (0..4u64)
        .flat_map(|s| {
            bonds(s, BONDS_PER_SAMPLE)
                .into_iter()
                .map(move |b| (b.f_lub, 0.01 * s as f64))
        })
        .collect();
    assert_eq!(got, expected);
    let err = for_each_f64_columns::<IoError>(&run.join(BONDS_FILE), &["nope"], |_| Ok(()))
        .unwrap_err()
        .to_string();
    assert!(err.contains("no column `nope`"), "{err}");
}

/// The bond table's float columns are BYTE_STREAM_SPLIT, `i` is delta-packed, `class` is
/// dictionary-encoded, a row group is one data page per column, and every value reads back
/// bit-exactly (including awkward floats).
#[test]
fn bond_columns_use_the_size_tuned_encodings_and_round_trip_exactly() {
    use parquet::basic::Encoding;
    use parquet::file::reader::{FileReader, SerializedFileReader};

    let dir = tempfile::tempdir().unwrap();
    let mut odd = bonds(3, BONDS_PER_SAMPLE);
    odd[0].gap = f64::MIN_POSITIVE;
    odd[1].f_lub = -0.0;
    odd[2].sxy = f64::MAX;
    odd[3].n1 = 1e-310;
    let mut w = RunWriters::create(dir.path(), &options(2048)).unwrap();
    let mut written = Vec::new();
    for index in 0..600u64 {
        let b = if index == 3 {
            odd.clone()
        } else {
            bonds(index, BONDS_PER_SAMPLE)
        };
        w.sample(&sample(index, &b, None)).unwrap();
        written.push(b);
    }
    w.finish().unwrap();
    let path = dir.path().join(BONDS_FILE);

    let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
    let meta = reader.metadata();
    assert_eq!(meta.num_row_groups(), 600 * BONDS_PER_SAMPLE / 2048 + 1);
    for (k, rg) in meta.row_groups().iter().enumerate() {
        for c in rg.columns() {
            let name = c.column_path().string();
            let encodings: Vec<Encoding> = c.encodings().collect();
            match name.as_str() {
                "gap" | "nx" | "ny" | "nz" | "f_lub" | "f_spring" | "f_total" | "sxy" | "n1" => {
                    assert!(encodings.contains(&Encoding::BYTE_STREAM_SPLIT), "{name}")
                }
                "i" => assert!(encodings.contains(&Encoding::DELTA_BINARY_PACKED)),
                "class" => assert!(encodings.contains(&Encoding::RLE_DICTIONARY)),
                _ => assert!(encodings.contains(&Encoding::PLAIN), "{name}"),
            }
        }
        let pages = reader
            .get_row_group(k)
            .unwrap()
            .get_column_page_reader(4)
            .unwrap()
            .count();
        assert_eq!(pages, 1, "one data page per column per row group");
    }

    let back: Vec<Vec<Bond>> = read_bond_samples(&path)
        .unwrap()
        .map(|s| s.unwrap().bonds)
        .collect();
    assert_eq!(back.len(), written.len());
    for (a, b) in back.iter().zip(&written) {
        for (x, y) in a.iter().zip(b) {
            let bits = |b: &Bond| {
                [
                    b.gap, b.n[0], b.n[1], b.n[2], b.f_lub, b.f_spring, b.sxy, b.n1,
                ]
                .map(f64::to_bits)
            };
            assert_eq!(bits(x), bits(y));
            assert_eq!(
                (x.i, x.j, x.in_contact, x.class),
                (y.i, y.j, y.in_contact, y.class)
            );
        }
    }
}

/// Rewrites `path` without column `drop` (as a version-1 writer would have written it),
/// keeping `metadata` as the file's key-value metadata.
fn rewrite_without(path: &Path, out: &Path, drop: &str, metadata: Vec<(String, String)>) {
    use parquet::file::metadata::KeyValue;
    use parquet::file::properties::WriterProperties;
    let (batches, _) = read_batches(path);
    let schema = batches[0].schema();
    let keep: Vec<usize> = (0..schema.fields().len())
        .filter(|&k| schema.field(k).name() != drop)
        .collect();
    assert_eq!(
        keep.len() + 1,
        schema.fields().len(),
        "{drop} not in the file"
    );
    let projected = schema.project(&keep).unwrap();
    let props = WriterProperties::builder()
        .set_key_value_metadata(Some(
            metadata
                .into_iter()
                .map(|(k, v)| KeyValue::new(k, v))
                .collect(),
        ))
        .build();
    let mut w = parquet::arrow::ArrowWriter::try_new(
        File::create(out).unwrap(),
        std::sync::Arc::new(projected),
        Some(props),
    )
    .unwrap();
    for b in &batches {
        w.write(&b.project(&keep).unwrap()).unwrap();
    }
    w.close().unwrap();
}

/// Under stress control the rate changes every sample: `shear_rate` holds it bit-exactly and
/// `viscosity` is σxy over that sample's rate.
#[test]
fn stress_controlled_rates_round_trip_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriterOptions {
        bonds: false,
        frames: false,
        ..options(1024)
    };
    let mut writers = RunWriters::create(dir.path(), &opts).unwrap();
    let rate = |k: u64| match k {
        3 => f64::MIN_POSITIVE,
        4 => 1e-310,
        _ => 40.0 + 20.0 * (0.37 * k as f64).sin() + 1e-9 * k as f64,
    };
    let n = STRESS_ROWS_PER_GROUP as u64 + 500;
    for k in 0..n {
        let mut s = sample(k, &[], None);
        s.pe = rate(k);
        writers.write_sample(&s).unwrap();
    }
    writers.finish().unwrap();
    let rows = read_stress(&dir.path().join(STRESS_FILE)).unwrap();
    assert_eq!(rows.len(), n as usize);
    for (k, row) in (0..n).zip(&rows) {
        assert_eq!(row.shear_rate.to_bits(), rate(k).to_bits(), "sample {k}");
        assert_eq!(row.viscosity, parts(k).total().xy / rate(k));
        assert_eq!(row.n1_over_pe, parts(k).total().n1() / rate(k));
    }
}

/// Compressed bytes and encodings of column `name` in every row group of `path`.
fn column_chunks(path: &Path, name: &str) -> Vec<(i64, Vec<parquet::basic::Encoding>)> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let reader = SerializedFileReader::new(File::open(path).unwrap()).unwrap();
    reader
        .metadata()
        .row_groups()
        .iter()
        .map(|rg| {
            let c = rg
                .columns()
                .iter()
                .find(|c| c.column_path().string() == name)
                .unwrap_or_else(|| panic!("no column {name}"));
            (c.compressed_size(), c.encodings().collect())
        })
        .collect()
}

/// `radius` and a rate-controlled `shear_rate` are constant (or two-valued) columns:
/// dictionary-encoded, they cost a few bytes per row group even uncompressed. A
/// stress-controlled `shear_rate` falls back to PLAIN and costs about 8 bytes per row, as the
/// other stress columns.
#[test]
fn constant_columns_cost_almost_nothing() {
    use parquet::basic::Encoding;
    let write = |dir: &Path, varying: bool| {
        let opts = WriterOptions {
            compression: Compression::None,
            ..options(4096)
        };
        let mut writers = RunWriters::create(dir, &opts).unwrap();
        for k in 0..STRESS_ROWS_PER_GROUP as u64 {
            let f = frame(k);
            let mut s = sample(k, &[], Some(&f));
            if varying {
                s.pe = PE + 1e-3 * k as f64;
            }
            writers.write_sample(&s).unwrap();
        }
        writers.finish().unwrap();
    };
    let constant = tempfile::tempdir().unwrap();
    write(constant.path(), false);
    let rows = STRESS_ROWS_PER_GROUP as i64;
    for (size, encodings) in column_chunks(&constant.path().join(STRESS_FILE), "shear_rate") {
        assert!(
            encodings.contains(&Encoding::RLE_DICTIONARY),
            "{encodings:?}"
        );
        assert!(
            size < 200,
            "constant shear_rate: {size} bytes for {rows} rows"
        );
    }
    // 4096 frames × 12 particles, two radii (0.7 for particles 0..4, 0.5 for the rest)
    let frames = column_chunks(&constant.path().join(FRAMES_FILE), "radius");
    assert_eq!(frames.len(), (rows as usize * N_PARTICLES).div_ceil(4096));
    for (size, encodings) in &frames {
        assert!(
            encodings.contains(&Encoding::RLE_DICTIONARY),
            "{encodings:?}"
        );
        // 4096 rows alternating in runs of 4 and 8: bit-packed dictionary indices, about two
        // bits per row (≈ 900 bytes), against 8 bytes per row for PLAIN doubles
        assert!(*size < 1024, "radius: {size} bytes for 4096 rows");
    }
    let x = column_chunks(&constant.path().join(FRAMES_FILE), "x");
    assert!(x.iter().all(|(size, _)| *size >= 8 * 4096));

    let varying = tempfile::tempdir().unwrap();
    write(varying.path(), true);
    for (size, encodings) in column_chunks(&varying.path().join(STRESS_FILE), "shear_rate") {
        assert!(encodings.contains(&Encoding::PLAIN), "{encodings:?}");
        // the first mini-batch (1024 rows) is dictionary-encoded before the fallback: at most
        // 8 bytes per row plus its 8 KB dictionary and the index bits (measured 32.9 KB)
        assert!(
            size < 8 * rows + 10 * 1024,
            "varying shear_rate: {size} bytes for {rows} rows"
        );
    }
    let back = read_stress(&varying.path().join(STRESS_FILE)).unwrap();
    assert!(back
        .iter()
        .enumerate()
        .all(|(k, r)| r.shear_rate == PE + 1e-3 * k as f64));
}

/// Files written before `radius` and `shear_rate` existed still read: radii 0.5, and the rate
/// of the run config in the metadata.
#[test]
fn files_without_the_new_columns_still_read() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut writers = RunWriters::create(&run, &options(5)).unwrap();
    feed(&mut writers, 6);
    writers.finish().unwrap();
    let meta = options(5).metadata;

    let old_frames = dir.path().join("old_frames.parquet");
    rewrite_without(&run.join(FRAMES_FILE), &old_frames, "radius", meta.clone());
    let frames: Vec<SampleFrame> = read_frames(&old_frames)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(frames.len(), 3);
    for f in &frames {
        let mut want = frame(f.sample);
        want.radii = vec![DEFAULT_RADIUS; N_PARTICLES];
        assert_eq!(f.frame, want);
    }

    let old_stress = dir.path().join("old_stress.parquet");
    rewrite_without(&run.join(STRESS_FILE), &old_stress, "shear_rate", meta);
    let old = read_stress(&old_stress).unwrap();
    let new = read_stress(&run.join(STRESS_FILE)).unwrap();
    assert_eq!(old, new);
    assert!(old.iter().all(|r| r.shear_rate == PE));

    // without the column and without a run config there is no rate to give
    let bare = dir.path().join("bare_stress.parquet");
    rewrite_without(&run.join(STRESS_FILE), &bare, "shear_rate", vec![]);
    let e = read_stress(&bare).unwrap_err().to_string();
    assert!(e.contains("shear_rate") && e.contains("bare_stress"), "{e}");
}
