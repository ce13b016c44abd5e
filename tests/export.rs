//! `pairdrag export`: the trajectory files hold exactly the stored frames, the Lees–Edwards
//! offset as the reduced triclinic tilt, and each particle's contacts and stress; bad requests
//! exit 2 naming what is wrong and leave no file. (python/tests reads the same files back with
//! ASE, an independent reader.)

mod common;
use common::{run, stderr};

use std::path::Path;

const RUN: &str = r#"
[system]
n = 40
phi = 0.5
seed = 5
[flow]
pe = 100.0
[run]
strain = 0.75
warmup_strain = 0.1
sample_every = 0.05
frames_every = 0.15
"#;

fn tiny_run(dir: &Path, body: &str) -> std::path::PathBuf {
    let cfg = dir.join("run.toml");
    std::fs::write(&cfg, body).unwrap();
    let out = dir.join("out");
    let o = run(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .skip_while(|w| w.parse::<f64>().is_err())
        .map(|w| w.parse().unwrap())
        .collect()
}

fn reduced(offset: f64, lx: f64) -> f64 {
    let t = offset.rem_euclid(lx);
    if t >= 0.5 * lx {
        t - lx
    } else {
        t
    }
}

#[test]
fn both_formats_hold_the_stored_frames_box_and_bonds() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tiny_run(tmp.path(), RUN);
    let frames: Vec<_> = pairdrag_io::read_frames(&dir.join("frames.parquet"))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let bonds: Vec<_> = pairdrag_io::read_bond_samples(&dir.join("bonds.parquet"))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let run_json = common::json(&dir.join("run.json"));
    let lx = run_json["box_lengths"][0].as_f64().unwrap();
    // frames at strain 0, 0.15, …, 0.6 (the end is not sampled): the last offset passes
    // L_x/2 and must fold back
    assert_eq!(frames.len(), 5);
    assert!(frames.last().unwrap().frame.lees_edwards_offset > 0.5 * lx);

    let o = run(&["export", dir.to_str().unwrap(), "--format", "xyz"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let xyz = std::fs::read_to_string(dir.join("trajectory.xyz")).unwrap();
    let lines: Vec<&str> = xyz.lines().collect();
    assert_eq!(lines.len(), frames.len() * (2 + 40));
    for (k, f) in frames.iter().enumerate() {
        let block = &lines[k * 42..(k + 1) * 42];
        assert_eq!(block[0], "40");
        let lattice = block[1]
            .split('"')
            .nth(1)
            .unwrap()
            .split(' ')
            .map(|w| w.parse::<f64>().unwrap())
            .collect::<Vec<_>>();
        let tilt = reduced(f.frame.lees_edwards_offset, lx);
        assert!(
            (lattice[3] - tilt).abs() < 1e-12,
            "{} vs {tilt}",
            lattice[3]
        );
        assert_eq!([lattice[0], lattice[4], lattice[8]], [lx, lx, lx]);
        assert!(block[1].contains(&format!("Sample={}", f.sample)));
        let at = bonds.iter().find(|b| b.sample == f.sample).unwrap();
        let mut sxy_sum = 0.0;
        for (p, line) in block[2..].iter().enumerate() {
            let v = numbers(line);
            // x y z type radius ux uy uz contacts sxx syy szz sxy sxz syz
            assert_eq!(
                &v[..3],
                &f.frame.positions[p],
                "sample {} particle {p}",
                f.sample
            );
            assert_eq!(v[4], f.frame.radii[p]);
            assert_eq!(&v[5..8], &f.frame.velocities[p]);
            let contacts = at
                .bonds
                .iter()
                .filter(|b| b.in_contact && (b.i as usize == p || b.j as usize == p))
                .count();
            assert_eq!(v[8], contacts as f64);
            sxy_sum += v[12];
        }
        // squeeze forces only: Σ_i S_i,xy = 2 Σ_bonds V σxy contribution
        let expected: f64 = 2.0 * at.bonds.iter().map(|b| b.sxy).sum::<f64>();
        assert!(
            (sxy_sum - expected).abs() <= 1e-9 * expected.abs().max(1.0),
            "{sxy_sum} vs {expected}"
        );
    }

    let out = tmp.path().join("every2.lammpstrj");
    let o = run(&[
        "export",
        dir.to_str().unwrap(),
        "--format",
        "lammps",
        "--every",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dump = std::fs::read_to_string(&out).unwrap();
    let blocks: Vec<&str> = dump.split("ITEM: TIMESTEP\n").skip(1).collect();
    assert_eq!(blocks.len(), 3);
    for (block, f) in blocks.iter().zip(frames.iter().step_by(2)) {
        let lines: Vec<&str> = block.lines().collect();
        assert_eq!(lines[0], f.sample.to_string());
        let xb = numbers(lines[4]);
        let tilt = reduced(f.frame.lees_edwards_offset, lx);
        assert!((xb[2] - tilt).abs() < 1e-12);
        assert_eq!(xb[0], tilt.min(0.0));
        assert_eq!(xb[1], lx + tilt.max(0.0));
        for (p, line) in lines[8..].iter().enumerate() {
            let v = numbers(line);
            assert_eq!(v[0], (p + 1) as f64);
            assert_eq!(&v[2..5], &f.frame.positions[p]);
        }
    }

    let unwritable = tmp.path().join("no-such-folder").join("t.xyz");
    let o = run(&[
        "export",
        dir.to_str().unwrap(),
        "--format",
        "xyz",
        "--out",
        unwritable.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no-such-folder"), "{}", stderr(&o));
}

#[test]
fn a_run_without_frames_or_a_bad_request_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tiny_run(
        tmp.path(),
        &RUN.replace("strain = 0.75", "strain = 0.2")
            .replace("frames_every = 0.15", "frames_every = 0.0"),
    );
    let o = run(&["export", dir.to_str().unwrap(), "--format", "xyz"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("frames.parquet"), "{}", stderr(&o));
    assert!(!dir.join("trajectory.xyz").exists());

    let o = run(&[
        "export",
        dir.to_str().unwrap(),
        "--format",
        "xyz",
        "--every",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--every"), "{}", stderr(&o));

    let missing = tmp.path().join("nowhere");
    let o = run(&["export", missing.to_str().unwrap(), "--format", "lammps"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("run.json"), "{}", stderr(&o));
}
