//! The long fault scenarios of the reliability suite (docs/cli.md, "Reliability"), ignored in
//! the default suite:
//! `cargo test --release --test faults -- --ignored --nocapture`.
//!
//! * SIGKILL at 20 moments drawn at random over a run's whole life (set-up, stepping,
//!   checkpoints, the final merge), each followed by `--resume`: every result byte-identical
//!   to the uninterrupted run.
//! * A disk that fills mid-run (a 3 MiB tmpfs mounted in a private mount namespace with
//!   `unshare -rm`, so it needs unprivileged user namespaces or root): exit 1, the first
//!   error in summary.json, nothing already written lost, and the copied folder resumes to
//!   byte-identical files once there is space.

mod common;
use common::{pairdrag, stderr};

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// 64 spheres for 2 strain units: about 2.5 s on one core, with a checkpoint at every bond
/// row group (about every 0.2 strain units) and 40 frames.
const RUN: &str = "[system]\nn = 64\nphi = 0.54\nseed = 3\n[flow]\npe = 1000.0\n\
    [run]\nstrain = 2.0\nwarmup_strain = 0.1\nsample_every = 0.01\nframes_every = 0.05\n\
    [output]\nrow_group_rows = 4096\n";

fn run_to(cfg: &Path, out: &Path, resume: bool) -> Output {
    let mut cmd = pairdrag();
    cmd.args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--threads", "1"]);
    if resume {
        cmd.arg("--resume");
    }
    cmd.output().unwrap()
}

/// The run's Parquet files are byte-identical to the reference's, and so is what its
/// summary.json says of the physics.
fn assert_same_results(reference: &Path, dir: &Path, what: &str) {
    let (a, b) = (
        common::files(reference, "parquet"),
        common::files(dir, "parquet"),
    );
    assert_eq!(a.len(), 3, "stress, bonds and frames");
    assert!(a == b, "{what}: the Parquet files differ");
    let (sa, sb) = (
        common::json(&reference.join("summary.json")),
        common::json(&dir.join("summary.json")),
    );
    for key in [
        "status",
        "viscosity",
        "n1_over_pe",
        "contact_coordination",
        "steps",
        "dt_limits",
    ] {
        assert_eq!(sa[key], sb[key], "{what}: {key}");
    }
    assert!(!dir.join("checkpoint.bin").exists() && !dir.join("_parts").exists());
}

/// SplitMix64: the kill moments, the same on every machine.
fn uniform(k: u64) -> f64 {
    let mut z = (k + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
#[ignore = "about 2 minutes: cargo test --release --test faults -- --ignored"]
fn sigkill_at_twenty_random_moments_then_resume_is_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("run.toml");
    std::fs::write(&cfg, RUN).unwrap();
    let reference = tmp.path().join("reference");
    let t0 = Instant::now();
    let o = run_to(&cfg, &reference, false);
    let life = t0.elapsed();
    assert!(o.status.success(), "{}", stderr(&o));

    let (mut mid_run, mut before, mut after) = (0, 0, 0);
    for k in 0..20u64 {
        let dir = tmp.path().join(format!("killed-{k}"));
        // from the process start to 10 % past the reference's end
        let moment = life.mul_f64(1.1 * uniform(k));
        let mut child = pairdrag()
            .args(["run", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()])
            .args(["--threads", "1"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(moment);
        let finished = child.try_wait().unwrap().is_some();
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        if finished || dir.join("DONE").exists() {
            after += 1;
        } else if dir.join("run.json").exists() {
            mid_run += 1;
        } else {
            before += 1;
        }
        let o = run_to(&cfg, &dir, true);
        assert!(o.status.success(), "kill {k} at {moment:?}: {}", stderr(&o));
        assert_same_results(&reference, &dir, &format!("kill {k} at {moment:?}"));
    }
    println!(
        "20 kills over {life:?}: {before} before the folder was made, {mid_run} mid-run, \
         {after} after the end; every resume byte-identical"
    );
    assert!(mid_run >= 10, "only {mid_run} of 20 kills landed mid-run");
}

#[test]
#[ignore = "needs `unshare -rm` (user namespaces) or root: cargo test --release --test faults -- --ignored"]
fn a_full_disk_keeps_the_first_error_and_what_was_written() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("run.toml");
    std::fs::write(&cfg, RUN).unwrap();
    let reference = tmp.path().join("reference");
    let o = run_to(&cfg, &reference, false);
    assert!(o.status.success(), "{}", stderr(&o));
    let size: u64 = ["bonds.parquet", "stress.parquet", "frames.parquet"]
        .iter()
        .map(|f| std::fs::metadata(reference.join(f)).unwrap().len())
        .sum();
    // 1 MiB of the 3 MiB is the run's reserve for summary.json; the rest fills before the
    // end, since the results alone take more
    assert!(
        size > 3 << 20,
        "the results ({size} bytes) must outgrow the disk"
    );

    // the run on the small disk; its folder is copied out before the namespace (and the
    // tmpfs with it) goes away
    let disk = tmp.path().join("disk");
    let copy = tmp.path().join("copy");
    std::fs::create_dir_all(&disk).unwrap();
    let script = format!(
        "mount -t tmpfs -o size=3m tmpfs {disk} && \
         {exe} run {cfg} --out {disk}/run --threads 1; code=$?; \
         cp -a {disk}/run {copy}; exit $code",
        disk = disk.display(),
        exe = env!("CARGO_BIN_EXE_pairdrag"),
        cfg = cfg.display(),
        copy = copy.display(),
    );
    let started = Instant::now();
    let o = Command::new("unshare")
        .args(["-rm", "sh", "-c", &script])
        .output()
        .expect("unshare");
    assert!(started.elapsed() < Duration::from_secs(120));
    let said = String::from_utf8_lossy(&o.stdout).into_owned() + &stderr(&o);
    assert!(copy.exists(), "unshare -rm did not run the script: {said}");
    assert_eq!(o.status.code(), Some(1), "{said}");
    assert!(said.contains("No space left on device"), "{said}");

    // the first error is in summary.json, and the run is left to resume
    let summary = common::json(&copy.join("summary.json"));
    let error = summary["error"].as_str().unwrap_or_default();
    assert!(error.contains("No space left on device"), "{summary}");
    assert_eq!(summary["status"], "interrupted", "{summary}");
    assert!(copy.join("checkpoint.bin").exists());

    // with space, the same folder resumes to the uninterrupted run's files
    let o = run_to(&cfg, &copy, true);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same_results(&reference, &copy, "after the full disk");
    println!("full disk: {error}");
}
