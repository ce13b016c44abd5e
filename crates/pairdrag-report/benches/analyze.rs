//! Throughput of `pairdrag analyze` against only reading the same files.
//!
//!     cargo bench -p pairdrag-campaign --bench analyze -- [DIR]        (default results/quick)
//!
//! DIR is a finished campaign folder (run the README's main job first). Prints, for the whole
//! campaign: the time to decode every bonds.parquet row into `Bond`s and every frame (the floor
//! any analysis pays), and the time of the full analysis into a temporary folder, as bond rows
//! per second, on 1 thread and on all threads.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pairdrag_report::{analyze, AnalyzeOptions};

fn run_folders(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        if d.join("run.json").exists() {
            out.push(d);
            continue;
        }
        for e in std::fs::read_dir(&d).expect("readable folder").flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            }
        }
    }
    out.sort();
    out
}

/// Decodes every bond and frame of the campaign; returns (bond rows, seconds).
fn read_only(runs: &[PathBuf]) -> (u64, f64) {
    let start = Instant::now();
    let mut rows = 0u64;
    let mut checksum = 0.0;
    for r in runs {
        for s in pairdrag_io::read_bond_samples(&r.join("bonds.parquet")).expect("bonds") {
            let s = s.expect("bond sample");
            rows += s.bonds.len() as u64;
            checksum += s.bonds.iter().map(|b| b.f_lub).sum::<f64>();
        }
        let frames = r.join("frames.parquet");
        if frames.exists() {
            for f in pairdrag_io::read_frames(&frames).expect("frames") {
                checksum += f.expect("frame").frame.positions[0][0];
            }
        }
    }
    assert!(checksum.is_finite());
    (rows, start.elapsed().as_secs_f64())
}

fn main() {
    let dir = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("results/quick"));
    // cargo bench runs in the crate folder; resolve the default against the workspace root.
    let dir = if dir.exists() {
        dir
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(&dir)
    };
    let runs = run_folders(&dir);
    assert!(!runs.is_empty(), "no run folders under {}", dir.display());
    let out = tempfile::tempdir().expect("temp dir");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("{}: {} runs", dir.display(), runs.len());
    for threads in [1, cores] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let (rows, read_s) = read_only(&runs);
        let a = pool
            .install(|| analyze(&dir, Some(out.path()), &AnalyzeOptions::default()))
            .expect("analysis");
        assert_eq!(a.bond_rows, rows);
        println!(
            "threads {threads}: read only {rows} rows in {read_s:.2} s ({:.2e} rows/s); \
             analyze {:.2} s ({:.2e} rows/s); analyze / read = {:.1}",
            rows as f64 / read_s,
            a.wall_seconds,
            a.bond_rows_per_second,
            a.wall_seconds / read_s
        );
    }
}
