//! End-to-end tests of `pairdrag campaign` / `status` / `slurm`: resume after SIGKILL or a
//! SIGTERM stop gives bit-identical files, shards add up to the whole, bad campaign files are
//! refused, a failed run does not stop the others.

mod common;
use common::{pairdrag, run, text};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const TINY: &str = r#"
name = "tiny"
replicas = 2
seed = 5
[grid]
pe = [300.0, 1000.0]
n = [64]
[base.run]
strain = 0.5
warmup_strain = 0.1
sample_every = 0.01
frames_every = 0.1
[base.output]
row_group_rows = 1024
"#;

/// TINY with a very short strain and no warm-up, both replicas (tests about folders, not
/// physics).
fn tiny_brief() -> String {
    TINY.replace("strain = 0.5", "strain = 0.05")
        .replace("warmup_strain = 0.1", "warmup_strain = 0.0")
}

/// [`tiny_brief`] cut down to one replica.
fn tiny_short() -> String {
    tiny_brief().replace("replicas = 2", "replicas = 1")
}

/// `pairdrag campaign FILE --out OUT`.
fn campaign(file: &Path, out: &Path) -> Output {
    campaign_with(file, out, &[])
}

/// `pairdrag campaign FILE --out OUT` + `extra` arguments.
fn campaign_with(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "campaign",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

fn physics(summary: &Path) -> Vec<String> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
    [
        "viscosity",
        "n1_over_pe",
        "n2_over_pe",
        "contact_coordination",
        "steps",
        "rejected_steps",
        "strain",
    ]
    .iter()
    .map(|k| v[k].to_string())
    .collect()
}

fn assert_same_results(a: &Path, b: &Path) {
    let (fa, fb) = (common::files(a, "parquet"), common::files(b, "parquet"));
    assert_eq!(fa.len(), 4 * 3, "3 Parquet files per run");
    assert_eq!(fa.len(), fb.len());
    for ((pa, ba), (pb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(pa, pb);
        assert!(ba == bb, "{} differs", pa.display());
    }
    for (p, _) in common::files(a, "json")
        .iter()
        .filter(|(p, _)| p.ends_with("summary.json"))
    {
        assert_eq!(physics(&a.join(p)), physics(&b.join(p)), "{}", p.display());
    }
}

/// Whether a checkpoint.bin exists under `root`; tolerant of folders vanishing meanwhile
/// (the campaign is running).
fn any_checkpoint(root: &Path) -> bool {
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.file_name().is_some_and(|n| n == "checkpoint.bin") {
                return true;
            }
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    false
}

#[test]
fn killed_campaign_resumes_bit_identical_and_shards_add_up() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", TINY);
    let f = file.to_str().unwrap();
    let reference = tmp.path().join("ref");
    let o = run(&[
        "campaign",
        f,
        "--out",
        reference.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));

    // kill with SIGKILL at several moments, each time resuming with the same command
    let killed = tmp.path().join("killed");
    let k = killed.to_str().unwrap();
    let mut interrupted = 0;
    for extra_ms in [0u64, 30, 150, 400] {
        let mut child = pairdrag()
            .args([
                "campaign",
                f,
                "--out",
                k,
                "--jobs",
                "2",
                "--checkpoint-every",
                "0.05",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while !any_checkpoint(&killed) && t0.elapsed() < Duration::from_secs(20) {
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(extra_ms));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let o = run(&["status", killed.join("tiny").to_str().unwrap()]);
        interrupted += usize::from(text(&o).contains("interrupted"));
    }
    assert!(interrupted > 0, "no kill landed inside a run");
    let o = run(&["campaign", f, "--out", k, "--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_results(&reference.join("tiny"), &killed.join("tiny"));
    // nothing of the resume machinery is left behind
    assert!(!any_checkpoint(&killed));

    // two shards running at the same time in one folder equal the unsharded campaign
    let sharded = tmp.path().join("sharded");
    let s = sharded.to_str().unwrap();
    let children: Vec<_> = ["0/2", "1/2"]
        .iter()
        .map(|sh| {
            pairdrag()
                .args(["campaign", f, "--out", s, "--jobs", "1", "--shard", sh])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    assert_same_results(&reference.join("tiny"), &sharded.join("tiny"));
    let o = run(&["status", sharded.join("tiny").to_str().unwrap()]);
    assert!(text(&o).contains("4 done"), "{}", text(&o));

    // a finished campaign run again does nothing and succeeds, and sweeps what a kill
    // between DONE and the clean-up would have left
    let leftover = reference.join("tiny/phi=0.54/pe=300/n=64/rep=0");
    std::fs::write(leftover.join("checkpoint.bin"), "x").unwrap();
    std::fs::create_dir_all(leftover.join("_parts/00000")).unwrap();
    let o = run(&["campaign", f, "--out", reference.to_str().unwrap()]);
    assert!(
        o.status.success() && text(&o).contains("4 already done"),
        "{}",
        text(&o)
    );
    assert!(!leftover.join("checkpoint.bin").exists() && !leftover.join("_parts").exists());
}

/// SIGTERM (a Slurm time limit, `kill`) stops a campaign gracefully: the running run
/// checkpoints at its next sample, no other run starts, the exit code is 128 + 15, and the
/// same command then finishes the campaign bit-identical to an uninterrupted one.
#[test]
fn sigterm_checkpoints_the_running_run_starts_no_other_and_resumes_bit_identical() {
    // one replica, two runs, one job; no row-group or wall-time checkpoints, so a checkpoint
    // in the stopped folder can only be the stop's
    let body = TINY
        .replace("replicas = 2", "replicas = 1")
        .replace("strain = 0.5", "strain = 1.5")
        .replace("row_group_rows = 1024", "row_group_rows = 10000000");
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &body);
    let reference = tmp.path().join("ref");
    let o = campaign(&file, &reference);
    assert!(o.status.success(), "{}", text(&o));

    let stopped = tmp.path().join("stopped");
    let args = [
        "campaign",
        file.to_str().unwrap(),
        "--out",
        stopped.to_str().unwrap(),
        "--jobs",
        "1",
        "--checkpoint-every",
        "100000",
    ];
    let child = pairdrag()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // the first run to start is Pe 300 (largest cost first: below Pe ~1000 the Brownian
    // limit at the coat edge makes a strain unit dearer the lower the rate); stop it once it
    // has stepped
    let first = stopped.join("tiny/phi=0.54/pe=300/n=64/rep=0");
    let o = common::sigterm_once_stepping(child, &first);
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    assert!(
        text(&o).contains("stopped by signal 15: 1 runs checkpointed"),
        "{}",
        text(&o)
    );
    let strain = checkpoint_strain(&first);
    assert!(
        strain > 0.0 && strain < 1.5,
        "the stop's checkpoint is mid-run: {strain}"
    );
    assert!(!first.join("summary.json").exists() && !first.join("DONE").exists());
    assert!(
        !stopped.join("tiny/phi=0.54/pe=1000").exists(),
        "no run starts after the stop"
    );
    let o = run(&["status", stopped.join("tiny").to_str().unwrap()]);
    assert!(
        text(&o).contains("0 done, 0 running, 1 interrupted, 0 failed, 1 pending"),
        "{}",
        text(&o)
    );

    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    let (fa, fb) = (
        common::files(&reference.join("tiny"), "parquet"),
        common::files(&stopped.join("tiny"), "parquet"),
    );
    assert_eq!(fa.len(), 2 * 3, "3 Parquet files per run");
    assert!(fa == fb, "the resumed campaign's Parquet files differ");
    for run in ["pe=300", "pe=1000"] {
        let summary = format!("tiny/phi=0.54/{run}/n=64/rep=0/summary.json");
        assert_eq!(
            physics(&reference.join(&summary)),
            physics(&stopped.join(&summary))
        );
    }
    // the resumed run's Δt-limit counts cover both processes (the checkpoint carries the
    // first one's): each accepted step counted once, as in the run that never stopped
    let summary = |root: &Path| -> serde_json::Value {
        let f = root.join("tiny/phi=0.54/pe=300/n=64/rep=0/summary.json");
        serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap()
    };
    let (a, b) = (summary(&reference), summary(&stopped));
    assert_eq!(a["dt_limits"], b["dt_limits"]);
    let limits = b["dt_limits"].as_object().unwrap();
    let counted: u64 = [
        "gap", "spring", "brownian", "one_body", "strain", "boundary", "halved",
    ]
    .iter()
    .map(|k| limits[*k].as_u64().unwrap())
    .sum();
    assert_eq!(counted, b["steps"].as_u64().unwrap(), "{b}");
    assert_eq!(b["time_split_from_strain"], 0.0);
    assert!(b["time_split"]["solve"].as_f64().unwrap() > 0.0);
}

/// A campaign file that changes only the solver choice (`run.preconditioner`) takes over
/// its folder: the run stopped mid-way finishes on the preconditioner it began with (files
/// bit-identical to a run that never stopped on it), the run not yet started takes the new
/// one, and any other change of `[base]` is still refused.
#[test]
fn a_solver_only_change_applies_to_runs_not_yet_started() {
    let body = TINY
        .replace("replicas = 2", "replicas = 1")
        .replace("strain = 0.5", "strain = 1.5")
        .replace("row_group_rows = 1024", "row_group_rows = 10000000")
        .replace(
            "frames_every = 0.1",
            "frames_every = 0.1\npreconditioner = \"block_jacobi\"",
        );
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &body);
    let reference = tmp.path().join("ref");
    let o = campaign_with(&file, &reference, &["--only", "pe=300"]);
    assert!(o.status.success(), "{}", text(&o));

    let out = tmp.path().join("out");
    let args = |f: &Path| {
        [
            "campaign".to_string(),
            f.display().to_string(),
            "--out".into(),
            out.display().to_string(),
            "--jobs".into(),
            "1".into(),
            "--checkpoint-every".into(),
            "100000".into(),
        ]
    };
    let child = pairdrag()
        .args(args(&file))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Pe 300 starts first (largest cost); Pe 1000 is not started when the stop comes
    let started = out.join("tiny/phi=0.54/pe=300/n=64/rep=0");
    let o = common::sigterm_once_stepping(child, &started);
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    assert!(!out.join("tiny/phi=0.54/pe=1000").exists());

    let factor_body = body.replace("\"block_jacobi\"", "\"factor\"");
    let changed = write(tmp.path(), "tiny-factor.toml", &factor_body);
    let o = run(&args(&changed).each_ref().map(|a| a.as_str()));
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("2 runs finished, 0 already done"),
        "{}",
        text(&o)
    );
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let not_started = out.join("tiny/phi=0.54/pe=1000/n=64/rep=0");
    for (dir, choice) in [(&started, "block_jacobi"), (&not_started, "factor")] {
        assert_eq!(json(&dir.join("summary.json"))["preconditioner"], choice);
        assert_eq!(
            json(&dir.join("run.json"))["config"]["run"]["preconditioner"],
            choice
        );
    }
    let run_files = |root: &Path| common::files(&root.join("tiny/phi=0.54/pe=300"), "parquet");
    assert!(
        run_files(&reference) == run_files(&out),
        "the stopped run did not finish on its own preconditioner"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("tiny/campaign.toml")).unwrap(),
        factor_body
    );
    // a change of what is simulated is still another campaign
    let other = write(
        tmp.path(),
        "tiny-warmup.toml",
        &factor_body.replace("warmup_strain = 0.1", "warmup_strain = 0.2"),
    );
    let o = run(&args(&other).each_ref().map(|a| a.as_str()));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("different campaign"), "{}", text(&o));
}

#[test]
fn adding_grid_values_extends_a_campaign_in_place() {
    let tmp = tempfile::tempdir().unwrap();
    let small = tiny_short().replace("pe = [300.0, 1000.0]", "pe = [300.0]");
    let file = write(tmp.path(), "tiny.toml", &small);
    let out = tmp.path().join("out");
    let o = campaign(&file, &out);
    assert!(o.status.success(), "{}", text(&o));
    let before = common::files(&out.join("tiny/phi=0.54/pe=300"), "parquet");
    let bigger = write(
        tmp.path(),
        "tiny2.toml",
        &small.replace("pe = [300.0]", "pe = [300.0, 1000.0]"),
    );
    let o = run(&[
        "campaign",
        bigger.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("1 runs finished, 1 already done"),
        "{}",
        text(&o)
    );
    assert!(before == common::files(&out.join("tiny/phi=0.54/pe=300"), "parquet"));
}

/// A run folder written before later config keys existed (run.json without them) still
/// counts as the same run: resuming the campaign reports it done and leaves it alone.
#[test]
fn a_run_recorded_before_new_config_keys_is_still_done() {
    let tmp = tempfile::tempdir().unwrap();
    let small = tiny_short().replace("pe = [300.0, 1000.0]", "pe = [300.0]");
    let file = write(tmp.path(), "tiny.toml", &small);
    let out = tmp.path().join("out");
    let o = campaign(&file, &out);
    assert!(o.status.success(), "{}", text(&o));
    let run_json = out.join("tiny/phi=0.54/pe=300/n=64/rep=0/run.json");
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&run_json).unwrap()).unwrap();
    for (section, key) in [
        ("system", "size_ratio"),
        ("system", "large_fraction"),
        ("flow", "min_rate"),
        ("model", "pumping_mode"),
    ] {
        let table = v["config"][section].as_object_mut().unwrap();
        assert!(table.remove(key).is_some(), "{key}");
    }
    std::fs::write(&run_json, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    let before = common::files(&out.join("tiny"), "parquet");
    let o = campaign(&file, &out);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("0 runs finished, 1 already done"),
        "{}",
        text(&o)
    );
    assert!(before == common::files(&out.join("tiny"), "parquet"));
    // a real difference is still refused
    v["config"]["model"]["spring_k"] = serde_json::json!(1.0);
    std::fs::write(&run_json, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    let o = campaign(&file, &out);
    assert!(!o.status.success());
    assert!(text(&o).contains("different configuration"), "{}", text(&o));
}

#[test]
fn a_run_held_by_another_process_is_skipped_and_shown_running() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &tiny_short());
    let out = tmp.path().join("out");
    // run 0 (pe = 300) is "being run" by this test process
    std::fs::create_dir_all(out.join("tiny/_locks")).unwrap();
    let lock = std::fs::File::create(out.join("tiny/_locks/0.lock")).unwrap();
    lock.lock().unwrap();
    let o = run(&[
        "campaign",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("running in another process"),
        "{}",
        text(&o)
    );
    let o = run(&["status", out.join("tiny").to_str().unwrap()]);
    assert!(text(&o).contains("1 done, 1 running"), "{}", text(&o));
    drop(lock);
    let o = run(&["status", out.join("tiny").to_str().unwrap()]);
    assert!(
        text(&o).contains("1 done, 0 running, 0 interrupted, 0 failed, 1 pending"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_campaign_files_are_refused_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let cases = [
        (TINY.replace("seed = 5", "seed = 5\ncolour = 1"), "colour"),
        (TINY.replace("pe = [300.0, 1000.0]", "pe = []"), "grid.pe"),
        (TINY.replace("n = [64]", "n = [64]\nfoo = [1]"), "grid.foo"),
        (
            TINY.replace("pe = [300.0, 1000.0]", "pe = [300.0, -1.0]"),
            "grid.pe",
        ),
        (TINY.replace("replicas = 2", "replicas = 0"), "replicas"),
        (
            TINY.replace("strain = 0.5", "strain = 0.5\ncutof = 1"),
            "cutof",
        ),
    ];
    for (body, key) in cases {
        let file = write(tmp.path(), "bad.toml", &body);
        let o = run(&[
            "campaign",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", text(&o));
        assert!(text(&o).contains(key), "message lacks {key}: {}", text(&o));
        assert!(!out.exists(), "{key}: nothing may be written");
    }
}

#[test]
fn a_different_campaign_never_overwrites_results() {
    let tmp = tempfile::tempdir().unwrap();
    let body = tiny_short();
    let file = write(tmp.path(), "a.toml", &body);
    let out = tmp.path().join("out");
    let o = campaign(&file, &out);
    assert!(o.status.success(), "{}", text(&o));
    let before = common::files(&out, "parquet");
    let other = write(tmp.path(), "b.toml", &body.replace("seed = 5", "seed = 6"));
    let o = run(&[
        "campaign",
        other.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("different campaign"), "{}", text(&o));
    assert!(before == common::files(&out, "parquet"));
}

#[test]
fn a_failed_run_is_isolated_and_reported() {
    let tmp = tempfile::tempdir().unwrap();
    // without a spring, soft-regularised hard spheres run into each other: the run without
    // one fails (time step collapse), the one with the default spring finishes
    let body = r#"
name = "mixed"
replicas = 1
seed = 1
[grid]
n = [64]
"model.hs_spring_k" = [1e6, 0.0]
[base.model]
law = "hard_sphere"
regularisation = 0.1
brownian = false
[base.run]
strain = 0.3
warmup_strain = 0.0
sample_every = 0.01
"#;
    let file = write(tmp.path(), "mixed.toml", body);
    let out = tmp.path().join("out");
    let o = campaign_with(&file, &out, &["--jobs", "2"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = run(&["status", out.join("mixed").to_str().unwrap()]);
    let t = text(&o);
    assert!(t.contains("1 done") && t.contains("1 failed"), "{t}");
    assert!(t.contains("time step"), "the failure names its cause: {t}");
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("mixed").join("manifest.json")).unwrap(),
    )
    .unwrap();
    let failed: Vec<_> = manifest["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["status"] == "failed")
        .collect();
    assert_eq!(failed.len(), 1);
    assert!(failed[0]["error"].as_str().unwrap().contains("step"));
}

#[test]
fn slurm_script_runs_one_shard_per_array_task() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", TINY);
    let results = tmp.path().join("r");
    let o = run(&[
        "slurm",
        file.to_str().unwrap(),
        "--tasks",
        "3",
        "--results",
        results.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.starts_with("#!/bin/bash"));
    assert!(s.contains("#SBATCH --array=0-2"), "{s}");
    assert!(s.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\""), "{s}");
    assert!(s.contains(&format!("--out {}", results.display())), "{s}");
    assert!(!s.contains("--only"), "no selection, no --only: {s}");
    // Slurm opens the log file before the script runs: its folder must exist already
    assert!(results.join("tiny").join("slurm").is_dir());
    // TINY has 4 runs: a fifth array element would have none
    let o = run(&["slurm", file.to_str().unwrap(), "--tasks", "5"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("--tasks 5 is more than the 4 runs"),
        "{}",
        text(&o)
    );
}

/// `slurm --only`: the tasks split the selected runs between them by position and pass the
/// terms on. Replica 1 of TINY is runs 1 and 3 (both odd), so by index element 1 of 2 would get
/// both and element 0 none; by position each element gets one. The script's elements 1 and 0 are run
/// here with bash (its binary is this pairdrag). More tasks than selected runs are refused
/// before anything is written.
#[test]
fn slurm_only_splits_the_selected_runs_between_the_tasks() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &tiny_brief());
    let results = tmp.path().join("r");
    let slurm = |tasks: &str| {
        run(&[
            "slurm",
            file.to_str().unwrap(),
            "--tasks",
            tasks,
            "--results",
            results.to_str().unwrap(),
            "--only",
            "rep=1",
        ])
    };
    let o = slurm("3");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("--tasks 3 is more than the 2 runs"),
        "{}",
        text(&o)
    );
    assert!(!results.exists(), "refused before anything is written");

    let o = slurm("2");
    assert!(o.status.success(), "{}", text(&o));
    let script = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(script.contains("#SBATCH --array=0-1"), "{script}");
    assert!(script.contains(" --only 'rep=1'\n"), "{script}");
    assert!(script.contains("2 of its 4 runs"), "{script}");
    let path = write(tmp.path(), "array.sh", &script);
    let o = Command::new("bash")
        .arg(&path)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let tiny = results.join("tiny/phi=0.54");
    assert!(
        tiny.join("pe=1000/n=64/rep=1/DONE").exists(),
        "{}",
        text(&o)
    );
    for other in [
        "pe=300/n=64/rep=1",
        "pe=300/n=64/rep=0",
        "pe=1000/n=64/rep=0",
    ] {
        assert!(!tiny.join(other).exists(), "{other} is not element 1's");
    }
    // element 0 takes the other selected run: together the elements cover the selection once
    let o = Command::new("bash")
        .arg(&path)
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(tiny.join("pe=300/n=64/rep=1/DONE").exists(), "{}", text(&o));
    for other in ["pe=300/n=64/rep=0", "pe=1000/n=64/rep=0"] {
        assert!(!tiny.join(other).exists(), "{other} is not selected");
    }
}

/// `--only KEY=VALUE` runs just the runs it selects (the others stay pending, and a later
/// campaign without it runs them); a term that selects nothing exits 2, naming the values
/// there are, before anything is written.
#[test]
fn only_runs_the_selected_runs_and_refuses_a_term_matching_none() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &tiny_short());
    let out = tmp.path().join("out");
    let o = campaign_with(&file, &out, &["--only", "pe=3e2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("tiny/phi=0.54/pe=300/n=64/rep=0/DONE").exists());
    assert!(!out.join("tiny/phi=0.54/pe=1000").exists());
    let o = run(&["status", out.join("tiny").to_str().unwrap()]);
    assert!(
        text(&o).contains("1 done, 0 running, 0 interrupted, 0 failed, 1 pending"),
        "{}",
        text(&o)
    );

    let fresh = tmp.path().join("fresh");
    let o = campaign_with(&file, &fresh, &["--only", "pe=500"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("pe=500"), "{}", text(&o));
    assert!(
        text(&o).contains("its values are 300, 1000"),
        "{}",
        text(&o)
    );
    let o = campaign_with(&file, &fresh, &["--only", "rep"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // each term matches a run, together (with the shard) none
    let o = campaign_with(&file, &fresh, &["--only", "pe=300", "--shard", "1/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("selects no run of shard 1/2"),
        "{}",
        text(&o)
    );
    assert!(!fresh.exists(), "refused before anything is written");

    let o = campaign(&file, &out);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("tiny/phi=0.54/pe=1000/n=64/rep=0/DONE").exists());
}

/// The number just before `label` in `--dry-run`'s summary line, e.g. "estimated 1.23
/// core-hours".
fn number_before(text: &str, label: &str) -> f64 {
    let head = &text[..text
        .find(label)
        .unwrap_or_else(|| panic!("{label} in {text}"))];
    head.split_whitespace().last().unwrap().parse().unwrap()
}

/// `--dry-run` prices runs by Pe from the measured table (`crates/pairdrag-campaign/data/cost-model.toml`), and the wall
/// time is at least the longest run's, however many jobs there are.
#[test]
fn dry_run_prices_runs_by_pe_and_bounds_the_wall_time_by_the_longest_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "c.toml",
        "name = \"cost\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100.0, 10000.0]\nn = [500]\n\
         [base.run]\nstrain = 60.0\nwarmup_strain = 10.0\n",
    );
    let out = dir.path().join("out");
    let o = campaign_with(&file, &out, &["--jobs", "2", "--dry-run"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    // 500 particles × 60 strain units × (0.88 / 1.07 + 2.9 / 3.8) core-s, in hours: the
    // block-Jacobi table over the stale factor's speed-up (N = 500 uses it)
    let total = number_before(&t, "core-hours (measured");
    let expected = 500.0 * 60.0 * (0.88 / 1.07 + 2.9 / 3.8) / 3600.0;
    assert!((total - expected).abs() < 0.006, "{t}");
    // the Pe 100 run alone (6.85 h) is longer than half the total (6.61 h)
    let wall = number_before(&t, "h wall");
    assert!(
        (wall - 500.0 * 60.0 * 0.88 / 1.07 / 3600.0).abs() < 0.006,
        "{t}"
    );
    assert!(!out.exists(), "a dry run writes nothing");
}

/// `status` shows an unfinished run's recent s/strain (progress.json) and the hours it has
/// left at that rate, prices runs without a rate by the dry-run estimate (marked *), and
/// sums both.
#[test]
fn status_shows_hours_left_from_the_recorded_rate() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &tiny_short());
    let out = tmp.path().join("out");
    assert!(campaign(&file, &out).status.success());
    let camp = out.join("tiny");
    // run 0 (pe = 300) as a process killed at strain 0.01 would leave it
    let run0 = camp.join("phi=0.54/pe=300/n=64/rep=0");
    std::fs::remove_file(run0.join("DONE")).unwrap();
    std::fs::write(
        run0.join("progress.json"),
        r#"{"strain": 0.01, "step": 40, "seconds_per_strain": 36000.0}"#,
    )
    .unwrap();
    // run 1 (pe = 1000) as if never started
    std::fs::remove_dir_all(camp.join("phi=0.54/pe=1000/n=64/rep=0")).unwrap();
    let o = run(&["status", camp.to_str().unwrap()]);
    let t = text(&o);
    // 0.04 strain units left × 36 000 s = 0.40 h
    let line = t.lines().find(|l| l.contains("pe=300")).unwrap();
    assert!(line.starts_with("interrupted"), "{t}");
    assert!(line.contains("36000.0") && line.contains(" 0.40 "), "{t}");
    // the pending run: 64 × 0.05 × 0.045 × (64/500)^0.64 core-s, far below 0.01 h
    let line = t.lines().find(|l| l.contains("pe=1000")).unwrap();
    assert!(line.starts_with("pending") && line.contains("0.00*"), "{t}");
    assert!(
        t.contains("about 0.4 core-hours left: 1 runs at their recent rate"),
        "{t}"
    );
    assert!(t.contains(", 1 by the dry-run estimate (*)"), "{t}");
}

/// `status`, `campaign --dry-run` and `slurm` write to a pipe whose reader has gone
/// (`pairdrag status DIR | head`) without a panic and with their usual exit code.
#[test]
fn listings_to_a_closed_pipe_exit_quietly() {
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "tiny.toml", &tiny_short());
    let out = tmp.path().join("out");
    assert!(campaign(&file, &out).status.success());
    let camp = out.join("tiny");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    for args in [
        vec!["status", camp.to_str().unwrap()],
        vec!["campaign", f, "--out", o, "--dry-run"],
        vec!["slurm", f, "--tasks", "2"],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader); // every write to the pipe now fails with EPIPE
        let done = pairdrag()
            .args(&args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&done.stderr);
        assert_eq!(done.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

/// The run folder of the one run of a `tiny_legs` campaign under `root`.
const LEG_RUN: &str = "tiny/phi=0.54/pe=1000/n=64/rep=0";

/// The strain of the run's checkpoint (0 without one, or while it is being replaced).
fn checkpoint_strain(run: &Path) -> f64 {
    pairdrag_io::read_checkpoint(run)
        .ok()
        .flatten()
        .map_or(0.0, |c| c.snapshot.strain)
}

/// Runs the campaign in `root` and SIGKILLs it once the run has a checkpoint past `strain`;
/// false if the run finished first.
fn kill_past(file: &Path, root: &Path, strain: f64) -> bool {
    let mut child = pairdrag()
        .args([
            "campaign",
            file.to_str().unwrap(),
            "--out",
            root.to_str().unwrap(),
            "--checkpoint-every",
            "0.02",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let run = root.join(LEG_RUN);
    let t0 = Instant::now();
    while checkpoint_strain(&run) < strain
        && !run.join("DONE").exists()
        && t0.elapsed() < Duration::from_secs(60)
    {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    !run.join("DONE").exists()
}

/// What of a parked run goes to the next machine: run.json, checkpoint.bin, legs/ (and, as
/// scripts/reproduce-melrose.sh does, the campaign's manifest.json).
fn carry(from: &Path, to: &Path) {
    let (a, b) = (from.join(LEG_RUN), to.join(LEG_RUN));
    std::fs::create_dir_all(b.join("legs")).unwrap();
    let manifest = "tiny/manifest.json";
    std::fs::copy(from.join(manifest), to.join(manifest)).unwrap();
    for f in ["run.json", "checkpoint.bin"] {
        std::fs::copy(a.join(f), b.join(f)).unwrap();
    }
    for e in std::fs::read_dir(a.join("legs")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), b.join("legs").join(e.file_name())).unwrap();
    }
}

fn analysis(dir: &Path, out: &Path) -> serde_json::Value {
    let o = run(&[
        "analyze",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_str(&std::fs::read_to_string(out.join("analysis.json")).unwrap()).unwrap()
}

/// Legs: a run killed three times, each time parked (`pairdrag park`) and carried to a fresh
/// folder with only run.json, checkpoint.bin and legs/, finishes bit-identical in its
/// physics, and its analysis (legs joined to the last leg's Parquet files) counts every row,
/// sample and frame once and gives the uninterrupted run's sample means.
#[test]
fn a_run_parked_and_carried_three_times_finishes_with_the_same_analysis() {
    let tmp = tempfile::tempdir().unwrap();
    let body = TINY
        .replace("replicas = 2", "replicas = 1")
        .replace("pe = [300.0, 1000.0]", "pe = [1000.0]");
    let file = write(tmp.path(), "tiny.toml", &body);
    let reference = tmp.path().join("ref");
    let o = campaign(&file, &reference);
    assert!(o.status.success(), "{}", text(&o));
    let want = analysis(&reference.join("tiny"), &tmp.path().join("ref-a"));

    // leg 1 (most likely) inside the warm-up (strain < 0.1), legs 2 and 3 past it; retried if
    // the run outruns the first kill
    let mut root = tmp.path().join("m0");
    let mut parked_legs = 0;
    for (k, strain) in [0.05, 0.2, 0.35].into_iter().enumerate() {
        let mut tries = 0;
        while !kill_past(&file, &root, strain) {
            assert!(k == 0, "the carried run finished before the kill");
            tries += 1;
            assert!(tries < 5, "the run finished before every kill");
            std::fs::remove_dir_all(&root).unwrap();
        }
        let o = run(&["park", root.join("tiny").to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("parked: 1 runs"), "{}", text(&o));
        parked_legs += 1;
        // parking again finds nothing new
        let o = run(&["park", root.join("tiny").to_str().unwrap()]);
        assert!(text(&o).contains("parked: 0 runs"), "{}", text(&o));
        let next = tmp.path().join(format!("m{}", k + 1));
        carry(&root, &next);
        // status reads a carried run's strain from its checkpoint (it has no progress.json)
        let ckpt = checkpoint_strain(&next.join(LEG_RUN));
        let o = run(&["status", next.join("tiny").to_str().unwrap()]);
        let line = text(&o);
        assert!(line.contains(&format!("{ckpt:.2}/0.5")), "{ckpt}: {line}");
        if k == 0 {
            // legs without their checkpoint are refused by name, never silently restarted
            let lost = tmp.path().join("lost");
            carry(&root, &lost);
            std::fs::remove_file(lost.join(LEG_RUN).join("checkpoint.bin")).unwrap();
            let o = campaign(&file, &lost);
            assert!(!o.status.success(), "{}", text(&o));
            assert!(text(&o).contains("has legs"), "{}", text(&o));
            assert!(lost.join(LEG_RUN).join("legs").read_dir().unwrap().count() == 1);
        }
        root = next;
    }
    let o = campaign(&file, &root);
    assert!(o.status.success(), "{}", text(&o));
    let run_dir = root.join(LEG_RUN);
    assert_eq!(
        std::fs::read_dir(run_dir.join("legs")).unwrap().count(),
        parked_legs
    );
    // the simulation went on from the checkpoints: same physics as the uninterrupted run
    assert_eq!(
        physics(&run_dir.join("summary.json")),
        physics(&reference.join(LEG_RUN).join("summary.json"))
    );
    // its bonds.parquet holds the last leg only (it resumed, it did not start over)
    let size = |p: &Path| std::fs::metadata(p.join("bonds.parquet")).unwrap().len();
    assert!(size(&run_dir) < size(&reference.join(LEG_RUN)));

    let got = analysis(&root.join("tiny"), &tmp.path().join("moved-a"));
    let (g, w) = (&got["runs"][0], &want["runs"][0]);
    for k in ["bond_rows", "samples", "frames"] {
        assert_eq!(g[k], w[k], "{k}");
    }
    for c in 0..2 {
        let bonds = |v: &serde_json::Value| v["results"]["forces"]["classes"][c]["bonds"].clone();
        assert_eq!(bonds(g), bonds(w), "class {c} bonds");
    }
    let mean = |v: &serde_json::Value, k: &str| v["scalars"][k]["mean"].as_f64().unwrap();
    for k in [
        "contact_fraction",
        "contact_coordination",
        "percolating_fraction",
        "voronoi.coordination",
        "string_order",
        "table1.contact.lub_class.compression.visco",
        // Table 1 from the legs' per-sample sums: fabric axes and the N₁ split are the whole
        // run's (they cannot be averaged over legs)
        "table1.contact.lub_class.extension.fabric_x",
        "table1.contact.lub_class.extension.fabric_angle_deg",
        "table1.contact.lub_class.extension_n1_share",
    ] {
        let (a, b) = (mean(g, k), mean(w, k));
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{k}: {a} vs {b}");
    }
    // summary.json's values are the whole run's; Table 1's batch-means errors too
    assert_eq!(g["scalars"]["viscosity"], w["scalars"]["viscosity"]);
    let err =
        |v: &serde_json::Value| v["scalars"]["table1.contact.lub_class.total.visco"]["err"].clone();
    assert_eq!(err(g), err(w));

    // a run parked at its last checkpoint ends with no rows of its own (here: its Parquet
    // files removed): its legs carry the analysis, summary.json the whole run's means
    let bare = tmp.path().join("bare");
    common::copy_dir(&root.join("tiny"), &bare.join("tiny"));
    for f in ["stress.parquet", "bonds.parquet", "frames.parquet"] {
        std::fs::remove_file(bare.join(LEG_RUN).join(f)).unwrap();
    }
    let got = analysis(&bare.join("tiny"), &tmp.path().join("bare-a"));
    let b = &got["runs"][0];
    let legs_only = b["samples"].as_u64().unwrap();
    assert!(
        legs_only > 0 && legs_only < w["samples"].as_u64().unwrap(),
        "{legs_only}"
    );
    assert_eq!(b["scalars"]["viscosity"], w["scalars"]["viscosity"]);
}
