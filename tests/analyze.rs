//! End-to-end test of `pairdrag analyze` on a small real campaign: exit codes, the three kinds
//! of output, the report's tables, and that the results do not depend on the thread count.

mod common;
use common::{json, run, text, without_timing};

use std::path::Path;

const SMALL: &str = r#"
name = "small"
replicas = 2
seed = 11
[grid]
pe = [100.0, 1000.0]
n = [64]
[base.run]
strain = 0.6
warmup_strain = 0.1
sample_every = 0.01
frames_every = 0.05
"#;

#[test]
fn analyze_a_campaign_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let results = dir.path().join("results");
    let o = run(&[
        "campaign",
        file.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let camp = results.join("small");

    let out1 = dir.path().join("a1");
    let o = run(&[
        "analyze",
        camp.to_str().unwrap(),
        "--out",
        out1.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("4 runs, 2 grid points"), "{}", text(&o));

    let a = json(&out1.join("analysis.json"));
    assert_eq!(a["runs"].as_array().unwrap().len(), 4);
    let points = a["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    let rows: u64 = a["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["bond_rows"].as_u64().unwrap())
        .sum();
    assert_eq!(a["bond_rows"].as_u64().unwrap(), rows);
    assert!(rows > 0 && a["bond_rows_per_second"].as_f64().unwrap() > 0.0);
    for p in points {
        assert_eq!(p["replicas"], 2);
        let s = &p["results"]["scalars"];
        // The replica mean of the viscosity is the mean of the two runs' summary values.
        let runs: Vec<f64> = a["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| p["runs"].as_array().unwrap().contains(&r["id"]))
            .map(|r| r["scalars"]["viscosity"]["mean"].as_f64().unwrap())
            .collect();
        assert_eq!(runs.len(), 2);
        let mean = s["viscosity"]["mean"].as_f64().unwrap();
        assert!((mean - 0.5 * (runs[0] + runs[1])).abs() < 1e-12 * mean.abs());
        // Every pair-term bond is inside the Voronoi shell at φ = 0.54; ~14 neighbours.
        let z_vor = s["voronoi.coordination"]["mean"].as_f64().unwrap();
        assert!((12.0..17.0).contains(&z_vor), "{z_vor}");
        // Local φ averages to the box φ only as a harmonic mean; the arithmetic mean is close.
        let phi = s["local_phi.mean"]["mean"].as_f64().unwrap();
        assert!((phi - 0.54).abs() < 0.02, "{phi}");
        for k in [
            "contact_fraction",
            "contact_coordination",
            "table1.contact.lub_class.extension.visco",
            "string_order",
        ] {
            assert!(s[k]["mean"].as_f64().is_some(), "missing {k}");
        }
    }
    let report = std::fs::read_to_string(out1.join("report.md")).unwrap();
    // Table 1 takes the force subset below Pe = 300 and the contact network above.
    assert!(
        report.contains("| 0.54 | 64 | 100 | high_force | compression |"),
        "{report}"
    );
    assert!(
        report.contains("| 0.54 | 64 | 1000 | contact | extension |"),
        "{report}"
    );
    for needle in [
        "## Table 1",
        "| φ | N | Pe | subset | class | N1/Pe | paper | visco |",
        "## Force distributions",
        "figures/flow_curve.png",
    ] {
        assert!(report.contains(needle), "report lacks {needle:?}");
    }
    let figures: Vec<String> = std::fs::read_dir(out1.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for prefix in [
        "flow_curve",
        "forces_",
        "sq_",
        "local_phi_",
        "stress_history_",
    ] {
        assert!(
            figures.iter().any(|f| f.starts_with(prefix)),
            "no {prefix} figure in {figures:?}"
        );
    }
    // every figure twice: a PNG and the SVG of the same base name
    for f in &figures {
        let bytes = std::fs::read(out1.join("figures").join(f)).unwrap();
        match f.rsplit_once('.') {
            Some((base, "png")) => {
                assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f} is not a PNG");
                let svg = format!("{base}.svg");
                assert!(figures.contains(&svg), "no {svg} beside {f}");
            }
            Some((base, "svg")) => {
                assert!(bytes.starts_with(b"<svg"), "{f} is not an SVG");
                assert!(figures.contains(&format!("{base}.png")), "{f} has no PNG");
            }
            _ => panic!("{f}: neither PNG nor SVG"),
        }
    }

    // Same numbers on 2 threads.
    let out2 = dir.path().join("a2");
    let o = run(&[
        "analyze",
        camp.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        without_timing(json(&out1.join("analysis.json"))),
        without_timing(json(&out2.join("analysis.json")))
    );

    // The claims side by side: REPORT.md opens with them, claims.json holds them, a note
    // gives the reason, an extra analysis (by campaign name) feeds claim 11a.
    let notes = dir.path().join("notes.toml");
    std::fs::write(&notes, "\"4a\" = \"a test note\"\n").unwrap();
    let size = dir.path().join("size");
    std::fs::create_dir_all(&size).unwrap();
    // a real analysis.json (this campaign's), renamed and cut to two points of sizes 500 and
    // 2000 at Pe 1000 with the given scalars
    let mut extra = json(&out1.join("analysis.json"));
    extra["campaign"] = "size-convergence".into();
    let template = extra["points"][0].clone();
    let point = |n: u64, visc: f64, z: f64| {
        let mut p = template.clone();
        p["pe"] = 1000.0.into();
        p["n"] = n.into();
        p["grid_point"] = serde_json::json!([]);
        p["results"]["scalars"] = serde_json::json!({
            "viscosity": {"mean": visc, "err": 0.5},
            "contact_coordination": {"mean": z, "err": 0.02}});
        p
    };
    extra["points"] = serde_json::json!([point(500, 12.0, 5.9), point(2000, 12.5, 5.91)]);
    std::fs::write(size.join("analysis.json"), extra.to_string()).unwrap();
    let out4 = dir.path().join("a4");
    let args = |extra: &[&str]| {
        let mut v = vec![
            "analyze",
            camp.to_str().unwrap(),
            "--out",
            out4.to_str().unwrap(),
            "--report-name",
            "REPORT.md",
        ];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let o = common::pairdrag()
        .args(args(&[
            "--claims",
            "--notes",
            notes.to_str().unwrap(),
            "--with",
            size.to_str().unwrap(),
        ]))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let report = std::fs::read_to_string(out4.join("REPORT.md")).unwrap();
    let claims_at = report
        .find("## The paper's claims")
        .expect("claims section");
    assert!(claims_at < report.find("## Flow curve").unwrap());
    // the extra campaign's points beside the main campaign's at the same Pe
    assert!(
        report.contains("### Campaign `size-convergence` beside the main campaign"),
        "{report}"
    );
    assert!(
        report.contains("| 1000 | 2000 |  | 12.5 ± 0.500 | "),
        "{report}"
    );
    assert!(report.contains("a test note"));
    let claims = json(&out4.join("claims.json"));
    let claim = |id: &str| {
        claims
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == id)
            .unwrap()
            .clone()
    };
    assert_eq!(claim("11a")["verdict"], "Agree");
    assert_eq!(claim("12")["verdict"], "NotMeasured");
    // a missing --with folder or notes file stops before anything is analysed
    // a JSON file that is not an analysis.json is bad input too
    let not_analysis = dir.path().join("not-analysis");
    std::fs::create_dir_all(&not_analysis).unwrap();
    std::fs::write(
        not_analysis.join("analysis.json"),
        r#"{"campaign": "size-convergence", "points": []}"#,
    )
    .unwrap();
    let o = common::pairdrag()
        .args(args(&[
            "--claims",
            "--with",
            not_analysis.to_str().unwrap(),
        ]))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("not an analysis.json"), "{}", text(&o));
    for bad in [
        vec!["--claims", "--with", "/nonexistent/dir"],
        vec!["--claims", "--notes", "/nonexistent/notes.toml"],
        vec!["--with", size.to_str().unwrap()],
    ] {
        let o = common::pairdrag().args(args(&bad)).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", text(&o));
    }

    // The calibration reads the criterion scalars of the analysis: one stiffness cannot
    // bracket a crossing, which is said (exit 0) with the measured table; no analysis is exit 2.
    let cal = dir.path().join("cal");
    let o = run(&[
        "calibrate",
        out1.to_str().unwrap(),
        "--out",
        cal.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("no calibrated setting"), "{}", text(&o));
    let c = json(&cal.join("calibration.json"));
    assert_eq!(c["points"].as_array().unwrap().len(), 2);
    for p in c["points"].as_array().unwrap() {
        let h = p["contact_gap_median"]["mean"].as_f64().unwrap();
        assert!(
            h > 0.0 && h < 0.02,
            "median contact gap {h} outside the coat range"
        );
        assert!(p["gamma_tau_c"]["mean"].as_f64().unwrap() > 0.0);
    }
    assert!(std::fs::read_to_string(cal.join("REPORT.md"))
        .unwrap()
        .contains("## Step 2: measured compression and criterion"));
    let o = run(&[
        "calibrate",
        dir.path().to_str().unwrap(),
        "--out",
        cal.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));

    // A broken run is reported (exit 1, named) while the others are still analysed.
    let broken = camp.join("phi=0.54/pe=100/n=64/rep=1/bonds.parquet");
    std::fs::write(&broken, b"not a parquet file").unwrap();
    let out3 = dir.path().join("a3");
    let o = run(&[
        "analyze",
        camp.to_str().unwrap(),
        "--out",
        out3.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("pe=100/n=64/rep=1"), "{}", text(&o));
    let a3 = json(&out3.join("analysis.json"));
    assert_eq!(a3["runs"].as_array().unwrap().len(), 3);
    assert_eq!(a3["failed"].as_array().unwrap().len(), 1);
    assert!(out3.join("report.md").exists());

    // One run folder on its own.
    let one = camp.join("phi=0.54/pe=1000/n=64/rep=0");
    let o = run(&["analyze", one.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(one.join("report.md").exists() && one.join("analysis.json").exists());
}

#[test]
fn analyze_refuses_what_is_not_a_run_or_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&["analyze", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("neither a campaign folder"),
        "{}",
        text(&o)
    );
    let missing = dir.path().join("nope");
    let o = run(&["analyze", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("nope"), "{}", text(&o));
    let o = run(&["analyze", dir.path().to_str().unwrap(), "--high-force=-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--high-force"), "{}", text(&o));
}

/// The model extensions end to end: a bidisperse 1:1.4 suspension with shear modes, rate-controlled and
/// stress-controlled, through `campaign` and `analyze`. The radical tessellation of the
/// unequal spheres tiles the box, so Σv_i/ΣV_i is the box φ; the stress-controlled point is
/// labelled by its stress and carries its realised mean rate as Pe.
#[test]
fn bidisperse_shear_mode_and_stress_controlled_campaign_end_to_end() {
    const EXT: &str = r#"
name = "ext"
replicas = 1
seed = 5
[grid]
shear_stress = [300.0]
n = [80]
[base.system]
size_ratio = 1.4
large_fraction = 0.5
[base.model]
shear_modes = true
[base.run]
strain = 0.3
warmup_strain = 0.1
sample_every = 0.01
frames_every = 0.05
"#;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("ext.toml");
    std::fs::write(&file, EXT).unwrap();
    let results = dir.path().join("results");
    let o = run(&[
        "campaign",
        file.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let camp = results.join("ext");
    let folder = camp.join("phi=0.54/shear_stress=300/n=80/rep=0");
    let summary = json(&folder.join("summary.json"));
    assert_eq!(summary["status"], "done");
    assert_eq!(summary["shear_stress"], 300.0);
    let pe = summary["pe"].as_f64().unwrap();
    assert!(
        pe > 0.0 && summary["pe_err"].as_f64().unwrap() > 0.0,
        "{summary}"
    );

    let out = dir.path().join("a");
    let o = run(&[
        "analyze",
        camp.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let a = json(&out.join("analysis.json"));
    let p = &a["points"][0];
    assert_eq!(p["shear_stress"], 300.0);
    // the analysis's Δγ/Δt and summary.json's agree
    let rate = p["pe"].as_f64().unwrap();
    assert!((rate - pe).abs() < 1e-9 * pe, "{rate} vs {pe}");
    let s = &p["results"]["scalars"];
    let phi = s["local_phi.volume_fraction"]["mean"].as_f64().unwrap();
    assert!((phi - 0.54).abs() < 1e-9, "Σv/ΣV = {phi}");
    let visco = s["viscosity"]["mean"].as_f64().unwrap();
    let from_summary = summary["viscosity"].as_f64().unwrap();
    assert!(
        (visco - from_summary).abs() < 1e-9 * visco,
        "{visco} vs {from_summary}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Points with shear modes"), "{report}");
    assert!(report.contains("Stress-controlled points"), "{report}");
}

/// Copies the files of a reduced run folder (run.json, summary.json, DONE, digest.json.gz).
fn copy_reduced(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for f in ["run.json", "summary.json", "DONE", "digest.json.gz"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
}

/// analysis.json without what differs between two copies of one campaign: timing, the
/// source and run folders, and which runs came from digests.
fn comparable(mut v: serde_json::Value) -> serde_json::Value {
    v = without_timing(v);
    for r in v["runs"].as_array_mut().unwrap() {
        let o = r.as_object_mut().unwrap();
        o.remove("folder");
        o.remove("from_digest");
    }
    v
}

/// Run digests: `analyze --digests` writes one per run; a campaign of reduced run folders
/// (no Parquet files), or one mixing reduced and full runs, gives the same analysis.json, bit
/// for bit; a digest written under other options, or a damaged one, is refused by name.
#[test]
fn digests_rebuild_the_analysis_without_the_parquet_files() {
    const TWO: &str = r#"
name = "two"
replicas = 2
seed = 5
[grid]
pe = [1000.0]
n = [64]
[base.run]
strain = 0.4
warmup_strain = 0.1
sample_every = 0.01
frames_every = 0.05
"#;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("two.toml");
    std::fs::write(&file, TWO).unwrap();
    let results = dir.path().join("results");
    let o = run(&[
        "campaign",
        file.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let camp = results.join("two");
    let runs = ["phi=0.54/pe=1000/n=64/rep=0", "phi=0.54/pe=1000/n=64/rep=1"];

    let full = dir.path().join("full");
    let o = run(&[
        "analyze",
        camp.to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
        "--digests",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let want = json(&full.join("analysis.json"));
    for r in runs {
        assert!(camp.join(r).join("digest.json.gz").is_file(), "{r}");
    }
    assert!(want["runs"][0].get("from_digest").is_none());

    // every run reduced
    let reduced = dir.path().join("reduced");
    std::fs::create_dir_all(&reduced).unwrap();
    std::fs::copy(camp.join("manifest.json"), reduced.join("manifest.json")).unwrap();
    for r in runs {
        copy_reduced(&camp.join(r), &reduced.join(r));
    }
    let out = dir.path().join("from-digests");
    let o = run(&[
        "analyze",
        reduced.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let got = json(&out.join("analysis.json"));
    assert_eq!(got["runs"][0]["from_digest"], true);
    assert_eq!(got["bond_rows"], want["bond_rows"]);
    assert_eq!(got["bond_rows_per_second"], 0.0);
    assert_eq!(comparable(got), comparable(want.clone()));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("2 of the 2 runs were merged from their digests"),
        "{report}"
    );

    // replica 1 reduced, replica 0 read from its Parquet files
    std::fs::remove_dir_all(reduced.join(runs[0])).unwrap();
    common::copy_dir(&camp.join(runs[0]), &reduced.join(runs[0]));
    let o = run(&[
        "analyze",
        reduced.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let got = json(&out.join("analysis.json"));
    assert!(got["runs"][0].get("from_digest").is_none());
    assert_eq!(got["runs"][1]["from_digest"], true);
    assert_eq!(comparable(got), comparable(want));

    // other options than the digest's: refused, naming the run's digest
    let o = run(&[
        "analyze",
        reduced.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--high-force",
        "1000",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("other analysis options"), "{}", text(&o));
    assert!(text(&o).contains("rep=1/digest.json.gz"), "{}", text(&o));

    // a damaged digest: refused, naming the file
    std::fs::write(reduced.join(runs[1]).join("digest.json.gz"), b"not gzip").unwrap();
    let o = run(&[
        "analyze",
        reduced.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("not a gzip file"), "{}", text(&o));
    assert!(text(&o).contains("rep=1/digest.json.gz"), "{}", text(&o));
}
