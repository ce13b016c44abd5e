//! End-to-end tests of the `pairdrag` binary: a tiny run writes every file of docs/outputs.md,
//! and bad input exits with code 2 and a message naming the key or path, leaving nothing.

mod common;
use common::{run, stderr};

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

/// `pairdrag run CONFIG --out OUT` (+ extra arguments).
fn run_config(cfg: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    run(&args)
}

fn write_config(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("run.toml");
    std::fs::write(&p, body).unwrap();
    p
}

const TINY: &str = r#"
[system]
n = 64
phi = 0.54
seed = 3
[flow]
pe = 1000.0
[run]
strain = 0.06
warmup_strain = 0.02
sample_every = 0.01
frames_every = 0.03
"#;

#[test]
fn tiny_run_writes_all_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), TINY);
    let out = tmp.path().join("out");
    let o = run_config(&cfg, &out, &["--threads", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "run.json",
        "stress.parquet",
        "bonds.parquet",
        "frames.parquet",
        "summary.json",
        "DONE",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    assert!(!out.join("stress.parquet.tmp").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "viscosity",
        "viscosity_err",
        "relative_viscosity",
        "n1_over_pe",
        "n2_over_pe",
        "contact_fraction",
        "contact_coordination",
        "strain",
        "steps",
        "rejected_steps",
        "wall_seconds",
        "status",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["status"], "done");
    // "auto" at N = 64 in squeeze mode with background drag: the stale factor
    assert_eq!(summary["preconditioner"], "factor");
    assert!((summary["strain"].as_f64().unwrap() - 0.06).abs() < 1e-12);
    // 6 samples at strain 0, 0.01, …, 0.05; frames at 0 and 0.03
    let stress = pairdrag_io::read_stress(&out.join("stress.parquet")).unwrap();
    assert_eq!(stress.len(), 6);
    for (k, row) in stress.iter().enumerate() {
        assert!((row.strain - 0.01 * k as f64).abs() < 1e-12);
        assert!((row.viscosity - row.total.xy / 1000.0).abs() < 1e-12);
    }
    assert_eq!(
        pairdrag_io::count_rows(&out.join("frames.parquet")).unwrap(),
        2 * 64
    );
    assert!(pairdrag_io::count_rows(&out.join("bonds.parquet")).unwrap() > 6 * 64);
    let conv =
        pairdrag_io::read_metadata_value(&out.join("bonds.parquet"), "pairdrag.pe_convention")
            .unwrap();
    assert_eq!(conv.as_deref(), Some("6pi_eta_a3"));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["config"]["model"]["coat_thickness"], 0.01);
    assert_eq!(run["seed"], 3);
}

/// An equilibrium run (`flow.pe = 0`) is measured in time: it samples every
/// `run.sample_every` τ_a to `run.time`, the strain stays 0, the σ/Pe fields of summary.json
/// are null and the stress itself is reported instead.
#[test]
fn equilibrium_run_reports_the_stress_in_time() {
    let tmp = tempfile::tempdir().unwrap();
    let body = "[system]\nn = 32\nphi = 0.3\nseed = 3\n[flow]\npe = 0.0\n\
                [run]\ntime = 0.002\nwarmup_time = 0.0005\nsample_every = 0.0005\nframes_every = 0.001\n";
    let cfg = write_config(tmp.path(), body);
    let out = tmp.path().join("out");
    let o = run_config(&cfg, &out, &["--threads", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "done");
    assert_eq!(summary["strain"], 0.0);
    assert!((summary["time"].as_f64().unwrap() - 0.002).abs() < 1e-15);
    assert_eq!(summary["warmup_time"], 0.0005);
    for key in [
        "viscosity",
        "n1_over_pe",
        "brownian_viscosity",
        "steps_per_strain",
    ] {
        assert!(summary[key].is_null(), "{key}: {}", summary[key]);
    }
    for key in ["stress_xy", "stress_n1", "brownian_stress_n2"] {
        assert!(summary[key].as_f64().unwrap().is_finite(), "{key}");
    }
    assert_eq!(
        summary["production_samples"], 3,
        "t = 0.0005, 0.001, 0.0015"
    );
    // samples at t = 0, 0.0005, 0.001, 0.0015; frames at 0 and 0.001
    let stress = pairdrag_io::read_stress(&out.join("stress.parquet")).unwrap();
    assert_eq!(stress.len(), 4);
    for (k, row) in stress.iter().enumerate() {
        assert_eq!(row.strain, 0.0);
        assert!((row.time - 0.0005 * k as f64).abs() < 1e-15);
        assert!(row.viscosity.is_nan() && row.total.xy.is_finite());
    }
    assert_eq!(
        pairdrag_io::count_rows(&out.join("frames.parquet")).unwrap(),
        2 * 32
    );
    // analyze measures sheared runs and says so
    let a = common::run(&["analyze", out.to_str().unwrap()]);
    assert!(!a.status.success());
    assert!(
        common::text(&a).contains("an equilibrium run (flow.pe = 0)"),
        "{}",
        common::text(&a)
    );
}

fn expect_bad_input(body: &str, needle: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), body);
    let out = tmp.path().join("out");
    let o = run_config(&cfg, &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(needle),
        "message lacks {needle}: {}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing may be written for bad input");
}

#[test]
fn bad_input_exits_2_naming_the_key() {
    expect_bad_input("[system]\nphii = 0.5\n", "phii");
    expect_bad_input("[system]\nphi = 0.65\n", "system.phi");
    expect_bad_input("[flow]\npe = -5.0\n", "flow.pe");
    expect_bad_input("[system]\nn = 1\n", "system.n");
    expect_bad_input("[model]\ncoat_thickness = 0.13\n", "model.coat_thickness");
    expect_bad_input("[model\n", "run.toml");
}

#[test]
fn unwritable_output_exits_2_naming_the_path() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), TINY);
    let blocker = tmp.path().join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out");
    let o = run_config(&cfg, &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(out.to_str().unwrap()), "{}", stderr(&o));
}

/// Spheres without a repulsive spring and with a soft regularisation run into each other;
/// the time step collapses and the run must stop with exit 1, naming step and pair, with the
/// Parquet files written so far readable and no DONE.
#[test]
fn unrecoverable_overlap_exits_1_and_keeps_what_was_written() {
    let tmp = tempfile::tempdir().unwrap();
    let body = r#"
[system]
n = 64
seed = 5
[flow]
pe = 1000.0
[model]
law = "hard_sphere"
hs_spring_k = 0.0
regularisation = 0.1
brownian = false
[run]
strain = 5.0
warmup_strain = 0.0
sample_every = 0.001
dt_min = 1e-7
"#;
    let cfg = write_config(tmp.path(), body);
    let out = tmp.path().join("out");
    let o = run_config(&cfg, &out, &["--threads", "1"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let msg = stderr(&o);
    assert!(msg.contains("step") && msg.contains("pair ("), "{msg}");
    assert!(!out.join("DONE").exists());
    let rows = pairdrag_io::read_stress(&out.join("stress.parquet")).unwrap();
    assert!(!rows.is_empty());
    assert!(pairdrag_io::count_rows(&out.join("bonds.parquet")).unwrap() > 0);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
}

#[test]
fn refuses_a_non_empty_output_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), TINY);
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    let o = run_config(&cfg, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("keep.txt")).unwrap(),
        "mine"
    );
    // --resume does not take over a folder that is not a run of this config
    let o = run_config(&cfg, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no run.json"), "{}", stderr(&o));
}

/// SIGTERM stops `pairdrag run` with a checkpoint at its next sample (exit 128 + 15);
/// `--resume` finishes it with Parquet files byte-identical to an uninterrupted run, and
/// resuming the finished folder again does nothing.
/// With stdout gone (`pairdrag run … | tee log`, the tee killed by the same Ctrl-C) a stopped
/// run still checkpoints and exits 128 + 15, where its "stopped by signal" message panicked.
#[test]
fn a_run_stopped_with_its_stdout_reader_gone_exits_by_the_signal() {
    let body = TINY.replace("strain = 0.06", "strain = 1.0");
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), &body);
    let out = tmp.path().join("run");
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let child = common::pairdrag()
        .args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdout(writer)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = common::sigterm_once_stepping(child, &out);
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    assert!(out.join("checkpoint.bin").exists());
}

/// SIGTERM during set-up: the random packing of 30 000 spheres (half a minute on one core)
/// ends at its next iteration, the run exits 143, and no folder is made.
#[test]
fn sigterm_during_the_packing_stops_at_once_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(
        tmp.path(),
        "[system]\nn = 30000\nphi = 0.62\n[flow]\npe = 100.0\n\
         [run]\nstrain = 0.01\nwarmup_strain = 0.0\n",
    );
    let out = tmp.path().join("out");
    let child = common::pairdrag()
        .args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--threads", "1"])
        // the estimate for 30 000 spheres may exceed a small CI machine; the packing needs
        // far less
        .env("PAIRDRAG_MACHINE_MEMORY", (1u64 << 40).to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let signalled = std::time::Instant::now();
    let o = child.wait_with_output().unwrap();
    let waited = signalled.elapsed().as_secs_f64();
    let said = String::from_utf8_lossy(&o.stdout).into_owned() + &stderr(&o);
    assert_eq!(o.status.code(), Some(143), "{said}");
    assert!(
        said.contains("stopped by signal 15 during set-up"),
        "{said}"
    );
    assert!(!out.exists(), "a run stopped in set-up writes nothing");
    // the packing's next iteration, not its end (30 s and more)
    assert!(waited < 10.0, "exited {waited:.1} s after the signal");
}

#[test]
fn sigterm_stops_a_run_and_resume_finishes_it_bit_identical() {
    // no row-group checkpoints (and the wall-time ones are 300 s apart), so a checkpoint in
    // the stopped folder can only be the stop's
    let body =
        TINY.replace("strain = 0.06", "strain = 1.0") + "[output]\nrow_group_rows = 10000000\n";
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), &body);
    let reference = tmp.path().join("ref");
    let o = run_config(&cfg, &reference, &[]);
    assert!(o.status.success(), "{}", stderr(&o));

    let stopped = tmp.path().join("stopped");
    let args = [
        "run",
        cfg.to_str().unwrap(),
        "--out",
        stopped.to_str().unwrap(),
    ];
    let o = common::run_stopped_once_stepping(&args, &stopped);
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(o.status.code(), Some(143), "{said}{}", stderr(&o));
    assert!(said.contains("stopped by signal 15 at strain"), "{said}");
    assert!(said.contains("--resume"), "{said}");
    let strain = pairdrag_io::read_checkpoint(&stopped)
        .unwrap()
        .expect("the stop wrote a checkpoint")
        .snapshot
        .strain;
    assert!(strain > 0.0 && strain < 1.0, "mid-run checkpoint: {strain}");
    assert!(!stopped.join("summary.json").exists() && !stopped.join("DONE").exists());

    // without --resume the stopped folder is refused and left as it is
    let o = run(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stopped.join("checkpoint.bin").exists());

    // while another process holds the folder, --resume is refused and touches nothing
    let mut resume = args.to_vec();
    resume.push("--resume");
    let checkpoint = std::fs::read(stopped.join("checkpoint.bin")).unwrap();
    let holder = std::fs::File::open(&stopped).unwrap();
    holder.try_lock().unwrap();
    let o = run(&resume);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("another process"), "{}", stderr(&o));
    assert!(std::fs::read(stopped.join("checkpoint.bin")).unwrap() == checkpoint);
    drop(holder);

    // mark the checkpoint's measurement block (which never affects results) with 1000 s of
    // output time: only a run that continues from it can report them
    let mut marked = pairdrag_io::read_checkpoint(&stopped).unwrap().unwrap();
    assert_eq!(
        marked.dt_limits.accepted_steps(),
        marked.snapshot.stats.steps,
        "{:?}",
        marked.dt_limits
    );
    marked.stage_times.output += 1000.0;
    pairdrag_io::write_checkpoint(&stopped, &marked).unwrap();

    let o = run(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    let (fa, fb) = (
        common::files(&reference, "parquet"),
        common::files(&stopped, "parquet"),
    );
    assert_eq!(fa.len(), 3, "stress, bonds and frames");
    assert!(fa == fb, "the resumed run's Parquet files differ");
    let summary = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let (sa, sb) = (summary(&reference), summary(&stopped));
    for key in ["viscosity", "n1_over_pe", "contact_coordination", "steps"] {
        assert_eq!(sa[key], sb[key], "{key}");
    }
    // it continued from the checkpoint rather than starting over (the marked 1000 s), and
    // its dt_limits count both processes' steps, once each, as the uninterrupted run's do
    assert!(
        sb["time_split"]["output"].as_f64().unwrap() >= 1000.0,
        "{sb}"
    );
    assert!(
        sa["time_split"]["output"].as_f64().unwrap() < 1000.0,
        "{sa}"
    );
    let counted = |v: &serde_json::Value| -> u64 {
        let limits = v["dt_limits"].as_object().unwrap();
        limits.values().map(|c| c.as_u64().unwrap()).sum()
    };
    assert_eq!(counted(&sa), sa["steps"].as_u64().unwrap());
    assert_eq!(sa["dt_limits"], sb["dt_limits"], "{sb}");

    let o = run(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("already done"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(common::files(&stopped, "parquet") == fb);
}

#[test]
fn starts_from_a_csv_configuration() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("pair.csv"),
        "x,y,z\n2.0,5.0,5.0\n3.05,5.0,5.0\n",
    )
    .unwrap();
    let body = r#"
[system]
init = "pair.csv"
box = [10.0, 10.0, 10.0]
[model]
brownian = false
[run]
strain = 0.01
warmup_strain = 0.0
sample_every = 0.005
"#;
    let cfg = write_config(tmp.path(), body);
    let out = tmp.path().join("out");
    let o = run_config(&cfg, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["n"], 2);
    // one pair along x at gap 0.05: two samples with one bond each
    assert_eq!(
        pairdrag_io::count_rows(&out.join("bonds.parquet")).unwrap(),
        2
    );
}

/// A finished run records the size and sum of each Parquet file in summary.json; `analyze`
/// checks them first, so a flipped bit is named (exit 2) before anything is written.
#[test]
fn analyze_names_a_damaged_parquet_file_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), TINY);
    let out = tmp.path().join("out");
    let o = run_config(&cfg, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for name in ["stress.parquet", "bonds.parquet", "frames.parquet"] {
        let bytes = std::fs::read(out.join(name)).unwrap().len() as u64;
        assert_eq!(summary["files"][name]["bytes"], bytes, "{name}");
    }
    assert!(!out.join("summary.reserve").exists());
    let p = out.join("bonds.parquet");
    let mut b = std::fs::read(&p).unwrap();
    let k = b.len() / 3;
    b[k] ^= 0x01;
    std::fs::write(&p, &b).unwrap();
    let o = run(&["analyze", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("bonds.parquet: damaged"),
        "{}",
        stderr(&o)
    );
    assert!(!out.join("figures").exists() && !out.join("analysis.json").exists());
}

#[test]
fn quiet_silences_stderr_and_verbose_shows_the_log() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), TINY);
    let quiet = run_config(&cfg, &tmp.path().join("quiet"), &["--quiet"]);
    assert!(quiet.status.success(), "{}", stderr(&quiet));
    assert_eq!(stderr(&quiet), "");
    assert!(
        common::text(&quiet).contains("viscosity"),
        "results still on stdout"
    );

    let out = tmp.path().join("verbose");
    let verbose = run_config(&cfg, &out, &["-vv"]);
    assert!(verbose.status.success(), "{}", stderr(&verbose));
    let log = stderr(&verbose);
    assert!(
        log.contains(&format!(
            "[INFO  pairdrag_campaign::run::point] {}: starting, 64 particles",
            out.display()
        )),
        "{log}"
    );
    assert!(
        log.contains("[DEBUG pairdrag_core::init] random packing: n = 64"),
        "{log}"
    );

    let both = run_config(&cfg, &tmp.path().join("both"), &["-v", "--quiet"]);
    assert_eq!(both.status.code(), Some(2));
}

/// A Brownian run checkpointed while the deviates were Box–Muller's (`PDCKPT06`) resumes, goes
/// on with the ziggurat's and says so in summary.json `recovered`.
#[test]
fn a_brownian_run_resumed_from_a_box_muller_checkpoint_says_so() {
    let body = TINY
        .replace("strain = 0.06", "strain = 1.0")
        .replace("pe = 1000.0", "pe = 100.0")
        + "[model]\nbrownian = true\n";
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), &body);
    let out = tmp.path().join("run");
    let args = ["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let o = common::run_stopped_once_stepping(&args, &out);
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    // the bytes of the older layout (no offset at strain 0, the last f64 before the
    // checksum) under the older magic, resealed with the checksum
    let path = out.join("checkpoint.bin");
    let mut bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"PDCKPT08");
    bytes[..8].copy_from_slice(b"PDCKPT06");
    let offset_at = bytes.len() - 16;
    assert_eq!(
        bytes[offset_at..offset_at + 8],
        0f64.to_bits().to_le_bytes()
    );
    bytes.drain(offset_at..offset_at + 8);
    let body_len = bytes.len() - 8;
    let sum = pairdrag_io::file_sums::fnv1a64(&bytes[..body_len]);
    bytes[body_len..].copy_from_slice(&sum.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();

    // stopped again after the resume: the next checkpoint still marks the run's first part
    let resume = [args.as_slice(), &["--resume"]].concat();
    let o = common::run_stopped_once_stepping(&resume, &out);
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    assert_eq!(&std::fs::read(&path).unwrap()[..8], b"PDCKPT06");

    let o = run_config(&cfg, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = common::json(&out.join("summary.json"));
    assert_eq!(summary["status"], "done");
    assert!(
        (summary["strain"].as_f64().unwrap() - 1.0).abs() < 1e-9,
        "{summary}"
    );
    let note = summary["recovered"].as_str().unwrap_or_default();
    assert!(note.contains("Box–Muller"), "recovered: {note}");
}
