//! `system.start_from` end to end: a run starts from another run's last frame (its folder or a
//! frames file), records where it came from, resumes bit-identically, and bad sources exit 2
//! naming the key, with nothing written.

mod common;
use common::{json, run, stderr};

use pairdrag_io::{read_frames, SampleFrame};
use std::path::{Path, PathBuf};
use std::process::Output;

fn run_config(dir: &Path, name: &str, body: &str, out: &Path, extra: &[&str]) -> Output {
    let cfg = dir.join(name);
    std::fs::write(&cfg, body).unwrap();
    let mut args = vec!["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    run(&args)
}

fn frames(file: &Path) -> Vec<SampleFrame> {
    read_frames(file).unwrap().map(|f| f.unwrap()).collect()
}

/// A bidisperse source sheared to strain 0.25 at Pe 1000: frames at 0, 0.11 and 0.22.
const SOURCE: &str = r#"
[system]
n = 64
phi = 0.54
seed = 3
size_ratio = 1.3
[flow]
pe = 1000.0
[run]
strain = 0.25
warmup_strain = 0.0
sample_every = 0.01
frames_every = 0.11
"#;

/// `from`'s run at Pe 3000 with another seed, for `strain`.
fn restart(from: &str, strain: f64) -> String {
    format!(
        "[system]\nstart_from = \"{from}\"\nseed = 11\n[flow]\npe = 3000.0\n[run]\n\
         strain = {strain}\nwarmup_strain = 0.0\nsample_every = 0.01\nframes_every = 0.01\n\
         [output]\nrow_group_rows = 10000000\n"
    )
}

fn source_run(dir: &Path) -> PathBuf {
    let src = dir.join("source");
    let o = run_config(dir, "source.toml", SOURCE, &src, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    src
}

#[test]
fn a_run_starts_from_the_last_frame_of_another() {
    let tmp = tempfile::tempdir().unwrap();
    let src = source_run(tmp.path());
    let last = frames(&src.join("frames.parquet")).pop().unwrap();
    assert_eq!((last.sample, last.strain), (22, 0.22));
    assert!(last.frame.lees_edwards_offset > 0.5);

    // from the folder, by a path relative to the config file
    let out = tmp.path().join("restarted");
    let o = run_config(tmp.path(), "r.toml", &restart("source", 0.02), &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = frames(&out.join("frames.parquet")).remove(0);
    assert_eq!(first.strain, 0.0);
    assert_eq!(
        first.frame.lees_edwards_offset.to_bits(),
        last.frame.lees_edwards_offset.to_bits()
    );
    assert_eq!(first.frame.positions, last.frame.positions);
    assert_eq!(first.frame.radii, last.frame.radii);
    assert!(
        first.frame.radii.contains(&0.65),
        "the large spheres came along"
    );

    let source_record = json(&src.join("run.json"));
    let record = json(&out.join("run.json"));
    assert_eq!(record["n"], 64);
    assert_eq!(record["box_lengths"], source_record["box_lengths"]);
    assert_eq!(
        record["config"]["system"]["box"],
        source_record["box_lengths"]
    );
    assert_eq!(record["phi"], source_record["phi"]);
    let start = &record["start"];
    let file = std::fs::canonicalize(src.join("frames.parquet")).unwrap();
    assert_eq!(start["file"], file.to_str().unwrap());
    assert_eq!(start["sample"], 22);
    assert_eq!(start["strain"], 0.22);
    assert_eq!(
        start["lees_edwards_offset"].as_f64().unwrap().to_bits(),
        last.frame.lees_edwards_offset.to_bits()
    );
    assert!(source_record.get("start").is_none(), "only restarts say it");

    // from that run's frames file in turn: its box is the recorded one
    let again = tmp.path().join("again");
    let from = out.join("frames.parquet");
    let o = run_config(
        tmp.path(),
        "a.toml",
        &restart(from.to_str().unwrap(), 0.01),
        &again,
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let second = frames(&out.join("frames.parquet")).pop().unwrap();
    let third = frames(&again.join("frames.parquet")).remove(0);
    assert_eq!(third.frame.positions, second.frame.positions);
    assert_eq!(
        third.frame.lees_edwards_offset.to_bits(),
        second.frame.lees_edwards_offset.to_bits()
    );
    assert_eq!(
        json(&again.join("run.json"))["box_lengths"],
        source_record["box_lengths"]
    );
}

/// The offset at strain 0 is part of the checkpoint: a restarted run stopped by SIGTERM and
/// resumed writes the Parquet files of an uninterrupted one byte for byte.
#[test]
fn a_restarted_run_resumes_bit_identically() {
    let tmp = tempfile::tempdir().unwrap();
    source_run(tmp.path());
    let body = restart("source", 0.6);
    let reference = tmp.path().join("ref");
    let o = run_config(tmp.path(), "r.toml", &body, &reference, &[]);
    assert!(o.status.success(), "{}", stderr(&o));

    let stopped = tmp.path().join("stopped");
    let cfg = tmp.path().join("r.toml");
    let args = [
        "run",
        cfg.to_str().unwrap(),
        "--out",
        stopped.to_str().unwrap(),
    ];
    let o = common::run_stopped_once_stepping(&args, &stopped);
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    let ckpt = pairdrag_io::read_checkpoint(&stopped).unwrap().unwrap();
    assert!(ckpt.snapshot.strain > 0.0 && ckpt.snapshot.strain < 0.6);
    assert!(ckpt.snapshot.initial_offset > 0.5);
    let mut resume = args.to_vec();
    resume.push("--resume");
    let o = run(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(common::files(&reference, "parquet") == common::files(&stopped, "parquet"));
}

fn expect_refused(dir: &Path, body: &str, needle: &str) {
    let out = dir.join("refused");
    let o = run_config(dir, "bad.toml", body, &out, &[]);
    assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
    assert!(stderr(&o).contains(needle), "{needle}: {}", stderr(&o));
    assert!(!out.exists(), "{needle}: nothing is written");
}

#[test]
fn bad_sources_exit_2_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let src = source_run(tmp.path());
    let dir = tmp.path();
    expect_refused(dir, &restart("nowhere", 0.01), "system.start_from");
    expect_refused(
        dir,
        &restart("nowhere", 0.01),
        "no such run folder or frames file",
    );
    std::fs::create_dir(dir.join("empty")).unwrap();
    expect_refused(dir, &restart("empty", 0.01), "no frames.parquet");
    let stress = src.join("stress.parquet");
    expect_refused(
        dir,
        &restart(stress.to_str().unwrap(), 0.01),
        "system.start_from",
    );
    let with = |extra: &str| restart("source", 0.01).replace("seed = 11\n", extra);
    expect_refused(dir, &with("n = 100\n"), "system.n");
    expect_refused(dir, &with("box = [5.0, 5.0, 5.0]\n"), "system.box");
    expect_refused(dir, &with("size_ratio = 1.3\n"), "system.size_ratio");
    std::fs::write(dir.join("c.csv"), "x,y,z\n1,1,1\n").unwrap();
    expect_refused(dir, &with("init = \"c.csv\"\n"), "not both");
    // the box as recorded is accepted
    let b = json(&src.join("run.json"))["box_lengths"].to_string();
    let out = dir.join("boxed");
    let o = run_config(dir, "b.toml", &with(&format!("box = {b}\n")), &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// In a campaign the source decides N and φ (the folder names), and a grid on n is refused.
#[test]
fn a_campaign_starts_every_run_from_the_source() {
    let tmp = tempfile::tempdir().unwrap();
    let src = source_run(tmp.path());
    let phi = json(&src.join("run.json"))["phi"].as_f64().unwrap();
    let campaign = |grid: &str| {
        format!(
            "name = \"from-source\"\nreplicas = 2\nseed = 5\n[grid]\n{grid}\n\
             [base.system]\nstart_from = \"source\"\n[base.run]\nstrain = 0.01\n\
             warmup_strain = 0.0\nsample_every = 0.005\n"
        )
    };
    let file = tmp.path().join("c.toml");
    std::fs::write(&file, campaign("pe = [100.0, 3000.0]")).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "campaign",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let folder = format!("phi={}", pairdrag_io::format_f64((phi * 1e6).round() / 1e6));
    for pe in ["100", "3000"] {
        for rep in 0..2 {
            let run_dir = out
                .join("from-source")
                .join(&folder)
                .join(format!("pe={pe}"))
                .join("n=64")
                .join(format!("rep={rep}"));
            assert!(run_dir.join("DONE").exists(), "{}", run_dir.display());
            assert_eq!(json(&run_dir.join("run.json"))["start"]["sample"], 22);
        }
    }
    std::fs::write(&file, campaign("pe = [100.0]\nn = [64, 128]")).unwrap();
    let o = run(&[
        "campaign",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dry-run",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("ignored when system.start_from is given"),
        "{}",
        stderr(&o)
    );
}

/// The committed thickened fixtures (tests/fixtures/thickened/README.md) are states a run can
/// start from: the frame at strain 20 from rest of an N-particle run at φ = 0.54 (the Pe 10⁴
/// one at strain 8.75 of a run continued from strain 11.25, the N = 2000 one at strain 1.75 of
/// a run from a tiled N = 250 state), inside its box, and the production
/// model at the fixture's Pe takes its first steps from it without an overlap.
#[test]
fn the_thickened_fixtures_start_runs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/thickened");
    let fixtures = [
        ("n500-pe1000", 500, 1000.0, 20.0),
        ("n500-pe3000", 500, 3000.0, 20.0),
        ("n500-pe10000", 500, 1e4, 8.75),
        ("n2000-pe3000", 2000, 3000.0, 1.75),
    ];
    for (name, n, pe, strain) in fixtures {
        let file = dir.join(format!("{name}.parquet"));
        let last = pairdrag_io::read_last_frame(&file).unwrap();
        assert_eq!(last.start.positions.len(), n, "{name}");
        assert!(
            (last.strain - strain).abs() < 1e-9,
            "{name}: strain {}",
            last.strain
        );
        let phi = pairdrag_core::init::volume_fraction(&last.start.radii, last.start.lengths);
        assert!((phi - 0.54).abs() < 1e-9, "{name}: phi {phi}");
        let l = last.start.lengths;
        assert!(last
            .start
            .positions
            .iter()
            .all(|p| (0..3).all(|k| p[k] >= 0.0 && p[k] < l[k])));
        let mut cfg = pairdrag_core::RunConfig::default();
        cfg.system.start_from = Some(file.to_string_lossy().into_owned());
        cfg.system.n = n;
        cfg.system.box_lengths = Some(l);
        cfg.flow.pe = Some(pe);
        let mut sim = pairdrag_core::Simulation::from_frame(&cfg, last.start).unwrap();
        for _ in 0..3 {
            sim.advance(1.0, &mut ()).unwrap();
        }
        assert!(sim.stats().steps == 3 && sim.strain() > 0.0, "{name}");
    }
}
