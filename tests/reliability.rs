//! The reliability table: bad inputs to `run`, `campaign`, `analyze`, `slurm` and `status`,
//! each with the exit code it must give and the key, flag or path its message must name, and
//! that nothing is written for it. The fault scenarios (kills, stops, damaged segments, a
//! failed merge, a damaged Parquet file) are tests of their own:
//! `tests/campaign.rs`, `tests/cli.rs`, `crates/pairdrag-campaign/tests/damaged_segments.rs`
//! and, the long ones (20 random kills, a full disk), `tests/faults.rs` (listed in
//! docs/cli.md, "Reliability").

mod common;
use common::{pairdrag, stderr};

use std::path::Path;

/// What a case runs.
enum Kind {
    /// `pairdrag run run.toml --out OUT` with this run config.
    Run(&'static str),
    /// `pairdrag run run.toml --out OUT <args>` with a valid tiny config.
    RunArgs(&'static [&'static str]),
    /// `pairdrag campaign camp.toml --out OUT` with this campaign file.
    Campaign(&'static str),
    /// `pairdrag campaign camp.toml --out OUT <args>` with a valid campaign file.
    CampaignArgs(&'static [&'static str]),
    /// Any command line; `DIR` stands for the case's folder.
    Args(&'static [&'static str]),
}

struct Case {
    kind: Kind,
    /// Files written into the case's folder first: (name, contents).
    files: &'static [(&'static str, &'static str)],
    code: i32,
    /// A piece of the message: the key, flag or file it must name.
    names: &'static str,
}

const TINY: &str = "[system]\nn = 30\nphi = 0.3\n[flow]\npe = 10.0\n[run]\nstrain = 0.02\nwarmup_strain = 0.0\nsample_every = 0.01\n";

const CAMPAIGN: &str = "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10.0]\n[base.system]\nn = 30\nphi = 0.3\n[base.run]\nstrain = 0.02\nwarmup_strain = 0.0\nsample_every = 0.01\n";

const THREE: &str = "x,y,z\n1,1,1\n3,3,3\n5,5,5\n";

fn r(body: &'static str, names: &'static str) -> Case {
    Case {
        kind: Kind::Run(body),
        files: &[],
        code: 2,
        names,
    }
}

fn c(body: &'static str, names: &'static str) -> Case {
    Case {
        kind: Kind::Campaign(body),
        files: &[],
        code: 2,
        names,
    }
}

fn cases() -> Vec<Case> {
    use Kind::*;
    vec![
        // TOML syntax and types: the key and the line
        r("[system\nn = 3\n", "run.toml: system: line 1"),
        r("[system]\nn = \"30\"\n", "system.n: line 2: invalid type"),
        r("[system]\nn = -5\n", "system.n: line 2"),
        r("[system]\nn = 30\nn = 40\n", "system.n: line 3: duplicate key"),
        r("[system]\nphi = [0.5]\n", "system.phi: line 2"),
        r("[system]\nbox = [3.3, 3.3]\n", "system.box"),
        r("[flow]\npe = \"100\"\n", "flow.pe: line 2"),
        r("[output]\ncompression = \"lz4\"\n", "output.compression: line 2"),
        r("[model]\nlaw = \"foo\"\n", "model.law"),
        r("[model]\nspring_law = \"foo\"\n", "model.spring_law: line 2"),
        r("[run]\npreconditioner = \"foo\"\n", "run.preconditioner: line 2"),
        r("[system]\nphii = 0.5\n", "phii"),
        r("[sytem]\nn = 30\n", "sytem"),
        r("seed = 3\n", "seed"),
        // ranges: the key and the allowed range
        r("[system]\nphi = 0.65\n", "system.phi"),
        r("[system]\nphi = 0.0\n", "system.phi"),
        r("[system]\nn = 1\n", "system.n"),
        r("[system]\nn = 9223372036854775807\n", "system.n"),
        r("[system]\nn = 1000000000\n", "system.n: 1000000000 is above the largest N"),
        r(
            "[system]\nn = 200000\n",
            "system.n = 200000 needs about 65.6 GB (64 MiB + 320 KiB per sphere), more than the \
             machine's 24.0 GB",
        ),
        r("[system]\nsize_ratio = 0.5\n", "system.size_ratio"),
        r("[system]\nlarge_fraction = 1.5\n", "system.large_fraction"),
        r("[system]\ninit_min_gap = -1.0\n", "system.init_min_gap"),
        r("[flow]\npe = -5.0\n", "flow.pe"),
        r("[flow]\npe = 1e300\n", "flow.pe: 1e300 is above the largest Pe"),
        r("[flow]\npe = nan\n", "flow.pe"),
        r("[flow]\nshear_stress = -1.0\n", "flow.shear_stress"),
        r("[flow]\npe = 0.0\n[model]\nbrownian = false\n", "flow.pe"),
        r("[model]\ncoat_thickness = 0.13\n", "model.coat_thickness"),
        r("[model]\ncutoff = -0.1\n", "model.cutoff"),
        r("[model]\nspring_k = -1.0\n", "model.spring_k"),
        r("[model]\npore_size = 0.0\n", "model.pore_size"),
        r("[model]\nbackground_drag = -0.1\n", "model.background_drag"),
        r("[model]\nmin_gap = 1.0\n", "model.min_gap"),
        r("[model]\nshear_modes = true\nbackground_drag = 0.0\n", "model.background_drag"),
        r("[run]\nstrain = -1.0\n", "run.strain"),
        r("[run]\nstrain = 0.01\nwarmup_strain = 1.0\n", "run.warmup_strain"),
        r("[run]\nsample_every = 0.0\n", "run.sample_every"),
        r("[run]\ndt_gap_fraction = 2.0\n", "run.dt_gap_fraction"),
        r("[run]\ndt_brownian_fraction = -1.0\n", "run.dt_brownian_fraction"),
        r("[run]\ndt_scale = 0.0\n", "run.dt_scale"),
        r("[run]\nmax_rejections = 0\n", "run.max_rejections"),
        r("[run]\ncg_tolerance = 0.5\n", "run.cg_tolerance"),
        r("[run]\nneighbour_skin = -0.1\n", "run.neighbour_skin"),
        r("[output]\nrow_group_rows = 10\n", "output.row_group_rows"),
        // init files: the file (and line) or the key
        Case {
            kind: Run("[system]\ninit = \"none.csv\"\nbox = [8.0, 8.0, 8.0]\n"),
            files: &[],
            code: 2,
            names: "none.csv",
        },
        Case {
            kind: Run("[system]\ninit = \"e.csv\"\nbox = [8.0, 8.0, 8.0]\n"),
            files: &[("e.csv", "\n")],
            code: 2,
            names: "e.csv:1: system.init needs at least 2 rows",
        },
        Case {
            kind: Run("[system]\ninit = \"b.csv\"\nbox = [8.0, 8.0, 8.0]\n"),
            files: &[("b.csv", "1,1,1\n3,x,3\n")],
            code: 2,
            names: "b.csv:2",
        },
        Case {
            kind: Run("[system]\ninit = \"o.csv\"\nbox = [8.0, 8.0, 8.0]\n"),
            files: &[("o.csv", "1,1,1\n1.5,1,1\n")],
            code: 2,
            names: "o.csv",
        },
        Case {
            kind: Run("[system]\nn = 30\ninit = \"i.csv\"\nbox = [8.0, 8.0, 8.0]\n"),
            files: &[("i.csv", THREE)],
            code: 2,
            names: "system.n: 30, but system.init holds 3 centres",
        },
        Case {
            kind: Run("[system]\ninit = \"i.csv\"\n"),
            files: &[("i.csv", THREE)],
            code: 2,
            names: "system.box",
        },
        r("[system]\nbox = [8.0, 8.0, 8.0]\n", "system.box"),
        // flags of `run`
        Case {
            kind: RunArgs(&["--threads", "100000"]),
            files: &[],
            code: 2,
            names: "--threads 100000 is more than 4 per core",
        },
        // campaign files: the file and the campaign key
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10.0]\n[base.flow]\npe = 5.0\n",
            "flow.pe is given in [base] too",
        ),
        c(
            "name = \"c\"\nreplicas = 0\nseed = 1\n[grid]\npe = [10.0]\n",
            "camp.toml: replicas: 0 is outside",
        ),
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npee = [10.0]\n",
            "camp.toml: grid.pee",
        ),
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = []\n",
            "grid.pe: empty list",
        ),
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10.0]\nn = [200000]\n",
            "n=200000/rep=0: system.n = 200000 needs about",
        ),
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10.0]\nn = [1000000000]\n",
            "grid.n[0]: = 1000000000: system.n",
        ),
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = [-1.0]\n",
            "grid.pe[0]: = -1.0: flow.pe",
        ),
        c("name = \"c\"\nreplicas = 1\n[grid\n", "line 3"),
        c(
            "name = \"c\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10.0]\n[base.system]\nn = \"30\"\n",
            "base.system.n: invalid type",
        ),
        // flags of `campaign`
        Case {
            kind: CampaignArgs(&["--jobs", "0"]),
            files: &[],
            code: 2,
            names: "--jobs and --threads-per-run must be at least 1",
        },
        Case {
            kind: CampaignArgs(&["--threads-per-run", "0"]),
            files: &[],
            code: 2,
            names: "--jobs and --threads-per-run must be at least 1",
        },
        Case {
            kind: CampaignArgs(&["--jobs", "100000"]),
            files: &[],
            code: 2,
            names: "--jobs 100000",
        },
        Case {
            kind: CampaignArgs(&["--shard", "3/2"]),
            files: &[],
            code: 2,
            names: "--shard",
        },
        Case {
            kind: CampaignArgs(&["--only", "pe=7"]),
            files: &[],
            code: 2,
            names: "pe=7",
        },
        // other commands
        Case {
            kind: Args(&["analyze", "DIR/nothing-here"]),
            files: &[],
            code: 2,
            names: "nothing-here",
        },
        Case {
            kind: Args(&["analyze", "DIR", "--threads", "100000"]),
            files: &[],
            code: 2,
            names: "--threads 100000",
        },
        Case {
            kind: Args(&["status", "DIR/nothing-here"]),
            files: &[],
            code: 2,
            names: "nothing-here",
        },
    ]
}

/// Runs one case in `dir`; `Err` says what went wrong.
fn check(case: &Case, dir: &Path) -> Result<(), String> {
    for (name, text) in case.files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let out = dir.join("out");
    let d = |p: &Path| p.to_str().unwrap().to_string();
    let config = |body: &str, file: &str| {
        let p = dir.join(file);
        std::fs::write(&p, body).unwrap();
        d(&p)
    };
    let args: Vec<String> = match &case.kind {
        Kind::Run(body) => vec![
            "run".into(),
            config(body, "run.toml"),
            "--out".into(),
            d(&out),
        ],
        Kind::RunArgs(extra) => {
            let mut a = vec![
                "run".into(),
                config(TINY, "run.toml"),
                "--out".into(),
                d(&out),
            ];
            a.extend(extra.iter().map(|s| s.to_string()));
            a
        }
        Kind::Campaign(body) => vec![
            "campaign".into(),
            config(body, "camp.toml"),
            "--out".into(),
            d(&out),
        ],
        Kind::CampaignArgs(extra) => {
            let mut a = vec![
                "campaign".into(),
                config(CAMPAIGN, "camp.toml"),
                "--out".into(),
                d(&out),
            ];
            a.extend(extra.iter().map(|s| s.to_string()));
            a
        }
        Kind::Args(a) => a.iter().map(|s| s.replace("DIR", &d(dir))).collect(),
    };
    // a 24 GB machine, whatever this one has: the memory cases must be refused everywhere
    let o = pairdrag()
        .args(&args)
        .env("PAIRDRAG_MACHINE_MEMORY", "24000000000")
        .output()
        .expect("binary runs");
    let said = stderr(&o);
    if o.status.code() != Some(case.code) {
        return Err(format!(
            "exit {:?}, want {}: {said}",
            o.status.code(),
            case.code
        ));
    }
    if !said.contains(case.names) {
        return Err(format!("message lacks {:?}: {said}", case.names));
    }
    if said.contains("panicked") {
        return Err(format!("panicked: {said}"));
    }
    if out.exists() {
        return Err("wrote into --out".into());
    }
    Ok(())
}

#[test]
fn every_bad_input_exits_with_its_code_naming_the_key_and_writes_nothing() {
    let cases = cases();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let mut bad = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let tmp = tempfile::tempdir().unwrap();
        if let Err(why) = check(case, tmp.path()) {
            bad.push(format!("case {k} ({}): {why}", case.names));
        }
    }
    println!(
        "{} of {} bad inputs handled",
        cases.len() - bad.len(),
        cases.len()
    );
    assert!(bad.is_empty(), "{bad:#?}");
}
