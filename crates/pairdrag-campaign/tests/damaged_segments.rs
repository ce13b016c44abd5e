//! A run stopped mid-way whose segments were then damaged (truncated, emptied, bit-flipped,
//! deleted, their sums lost) resumes from the end of the last intact segment and ends with
//! Parquet files byte-identical to an uninterrupted run's, naming the damaged file in
//! summary.json `recovered` (docs/outputs.md, "Sums").

use pairdrag_campaign::run::{run_point, RunOptions, RunOutcome, StopFlag};
use pairdrag_core::config::RunConfig;
use pairdrag_core::{Observer, ObserverError, Sample};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// 40 samples of N = 64; a bond row group (1024 rows) fills every few samples, and each one
/// closes a segment at a checkpoint.
const CONFIG: &str = r#"
[system]
n = 64
phi = 0.54
seed = 3
[flow]
pe = 1000.0
[run]
strain = 0.4
warmup_strain = 0.05
sample_every = 0.01
frames_every = 0.05
[output]
row_group_rows = 1024
"#;

/// Sets the stop flag after `after` samples.
struct StopAfter {
    seen: usize,
    after: usize,
    stop: StopFlag,
}

impl Observer for StopAfter {
    fn sample(&mut self, _s: &Sample) -> Result<(), ObserverError> {
        self.seen += 1;
        if self.seen == self.after {
            self.stop.store(true, Ordering::SeqCst);
        }
        Ok(())
    }
}

/// One thread (results do not depend on it), resuming or not.
fn options(resume: bool) -> RunOptions {
    RunOptions {
        threads: 1,
        resume,
        ..RunOptions::default()
    }
}

fn config() -> RunConfig {
    RunConfig::from_toml(CONFIG).unwrap()
}

fn parquet_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["stress.parquet", "bonds.parquet", "frames.parquet"]
        .iter()
        .map(|n| (n.to_string(), std::fs::read(dir.join(n)).unwrap()))
        .collect()
}

/// A run stopped after 25 of its 40 samples, with its segments.
fn stopped_run(dir: &Path) -> u32 {
    let stop: StopFlag = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        threads: 1,
        stop: Some(stop.clone()),
        ..RunOptions::default()
    };
    let mut observer = StopAfter {
        seen: 0,
        after: 25,
        stop,
    };
    match run_point(&config(), dir, &opts, &mut observer).unwrap() {
        RunOutcome::Stopped { .. } => {}
        _ => panic!("the run was to stop"),
    }
    let segments = pairdrag_io::read_checkpoint(dir).unwrap().unwrap().segments;
    assert!(segments >= 4, "{segments} segments");
    segments
}

fn resume(dir: &Path) -> Option<String> {
    let opts = options(true);
    match run_point(&config(), dir, &opts, &mut ()).unwrap() {
        RunOutcome::Finished(s) => s.recovered,
        _ => panic!("the resumed run was to finish"),
    }
}

fn segment(dir: &Path, k: u32) -> PathBuf {
    dir.join("_parts").join(format!("{k:05}"))
}

#[test]
fn a_damaged_segment_is_found_and_the_run_resumes_before_it_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    let opts = options(false);
    let done = run_point(&config(), &reference, &opts, &mut ()).unwrap();
    let RunOutcome::Finished(summary) = done else {
        panic!("reference run")
    };
    assert!(summary.recovered.is_none());
    assert_eq!(summary.files.len(), 3);
    let want = parquet_bytes(&reference);

    type Damage = fn(&Path);
    let truncate: Damage = |p| {
        let b = std::fs::read(p).unwrap();
        std::fs::write(p, &b[..b.len() / 2]).unwrap();
    };
    let empty: Damage = |p| std::fs::write(p, b"").unwrap();
    let flip: Damage = |p| {
        let mut b = std::fs::read(p).unwrap();
        let k = b.len() / 2;
        b[k] ^= 0x04;
        std::fs::write(p, &b).unwrap();
    };
    let delete: Damage = |p| {
        if p.is_dir() {
            std::fs::remove_dir_all(p).unwrap()
        } else {
            std::fs::remove_file(p).unwrap()
        }
    };
    // (what, segment from the end, file of the segment ("" = the folder), damage, where the
    // resumed run starts: "end of segment k" or "started over")
    let cases: [(&str, u32, &str, Damage); 7] = [
        ("truncated bonds", 2, "bonds.seg", truncate),
        ("emptied stress", 2, "stress.seg", empty),
        ("flipped bit in bonds", 1, "bonds.seg", flip),
        ("deleted stress", 3, "stress.seg", delete),
        ("deleted segment", 2, "", delete),
        ("deleted sums", 1, "sums.json", delete),
        ("first segment damaged", u32::MAX, "bonds.seg", flip),
    ];
    for (what, from_end, file, damage) in cases {
        let dir = tmp.path().join(what.replace(' ', "-"));
        let segments = stopped_run(&dir);
        let k = if from_end == u32::MAX {
            0
        } else {
            segments - from_end
        };
        let target = if file.is_empty() {
            segment(&dir, k)
        } else {
            segment(&dir, k).join(file)
        };
        damage(&target);
        let note = resume(&dir).unwrap_or_else(|| panic!("{what}: nothing recovered"));
        assert!(
            note.contains(&format!("segment {k} is damaged")),
            "{what}: {note}"
        );
        if k == 0 {
            assert!(note.contains("started over"), "{what}: {note}");
        } else {
            assert!(
                note.contains(&format!("resumed from the end of segment {}", k - 1)),
                "{what}: {note}"
            );
        }
        assert!(
            parquet_bytes(&dir) == want,
            "{what}: the resumed run's Parquet files differ from the uninterrupted run's"
        );
        assert!(!dir.join("_parts").exists() && !dir.join("checkpoint.bin").exists());
    }
}

/// A run whose segments are intact resumes from its checkpoint, recovering nothing.
#[test]
fn intact_segments_resume_from_the_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    stopped_run(&dir);
    assert_eq!(resume(&dir), None);
}

/// A merge that fails at the end (here: a folder where bonds.parquet.tmp must go; a full disk
/// in practice) loses nothing: summary.json says "interrupted" with the error, the checkpoint
/// and the segments stay, and once the cause is gone the resumed run merges them into the
/// files of an uninterrupted run.
#[test]
fn a_failed_merge_keeps_the_segments_for_a_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("reference");
    let opts = options(true);
    run_point(&config(), &reference, &opts, &mut ()).unwrap();
    let dir = tmp.path().join("run");
    let blocker = dir.join("bonds.parquet.tmp");
    std::fs::create_dir_all(&blocker).unwrap();
    let e = run_point(&config(), &dir, &opts, &mut ()).unwrap_err();
    assert!(e.to_string().contains("merging the segments failed"), "{e}");
    let summary: serde_json::Value = pairdrag_io::read_json(&dir.join("summary.json")).unwrap();
    assert_eq!(summary["status"], "interrupted", "{summary}");
    assert!(summary["error"]
        .as_str()
        .unwrap()
        .contains("bonds.parquet.tmp"));
    assert!(dir.join("checkpoint.bin").exists() && dir.join("_parts").exists());
    assert!(!dir.join("DONE").exists());
    std::fs::remove_dir(&blocker).unwrap();
    match run_point(&config(), &dir, &opts, &mut ()).unwrap() {
        RunOutcome::Finished(s) => assert_eq!(s.status, "done"),
        _ => panic!("the resumed run was to finish"),
    }
    assert!(parquet_bytes(&dir) == parquet_bytes(&reference));
}
