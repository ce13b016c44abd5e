//! Regression check of the paper reproduction, ignored by default (about 20 minutes on 2
//! cores, release build; 18 min measured on 2026-12-15):
//!
//! ```text
//! cargo test --release --test reproduce -- --ignored --nocapture
//! ```
//!
//! Reruns a reduced melrose2000 campaign (N = 500, Pe 100 and 1000, 3 replicas, 20 strain
//! units with the full campaign's 10 of warm-up; `campaigns/melrose-reduced.toml`, which says
//! why not shorter) and checks its headline numbers against the committed full campaign
//! (`results/reports/melrose2000/analysis.json`): σxy/Pe, N₁/Pe and the contact coordination
//! within 3 combined standard errors, and the signs that the paper's claims rest on (N₁ < 0
//! and thickening between the two Pe).
//!
//! Each side's standard error is the larger of two estimates of the error of its replica mean
//! (see [`standard_error`]): the replicas' spread, which three runs can make far too small
//! (on 2026-12-15 three Pe 1000 replicas agreed to ±0.30 while each run's own batch-means error
//! was 1–2), and the runs' mean batch-means error over √n, which short windows make too small.
//! Decided before the check's next run.

mod common;

use common::{json, pairdrag};
use std::path::Path;

fn estimate(point: &serde_json::Value, key: &str) -> (f64, f64) {
    let s = &point["results"]["scalars"][key];
    (
        s["mean"].as_f64().unwrap_or_else(|| panic!("no {key}")),
        s["err"].as_f64().unwrap_or(0.0),
    )
}

/// The standard error of a grid point's replica mean of `key`:
/// max(SE_spread, mean_i(SE_i)/√n), where SE_spread is the point's own error (the spread of
/// its n replicas; for n = 1 the run's batch-means error) and SE_i the batch-means error of
/// run i, read from the analysis' `runs` list.
fn standard_error(analysis: &serde_json::Value, point: &serde_json::Value, key: &str) -> f64 {
    let spread = estimate(point, key).1;
    let ids: Vec<&str> = point["runs"]
        .as_array()
        .expect("a point lists its runs")
        .iter()
        .map(|id| id.as_str().expect("run id"))
        .collect();
    let per_run: Vec<f64> = analysis["runs"]
        .as_array()
        .expect("the analysis lists its runs")
        .iter()
        .filter(|r| ids.contains(&r["id"].as_str().unwrap_or("")))
        .map(|r| {
            r["scalars"][key]["err"]
                .as_f64()
                .unwrap_or_else(|| panic!("{key}: run {} has no batch-means error", r["id"]))
        })
        .collect();
    assert_eq!(
        per_run.len(),
        ids.len(),
        "{key}: a run of {ids:?} is missing"
    );
    let n = per_run.len() as f64;
    let batch_means = per_run.iter().sum::<f64>() / n / n.sqrt();
    spread.max(batch_means)
}

fn point_at(analysis: &serde_json::Value, pe: f64) -> Option<serde_json::Value> {
    analysis["points"]
        .as_array()?
        .iter()
        .find(|p| p["pe"].as_f64() == Some(pe) && p["n"].as_u64() == Some(500))
        .cloned()
}

#[test]
#[ignore = "25 minutes: cargo test --release --test reproduce -- --ignored"]
fn reduced_campaign_stays_within_the_full_campaigns_error_bars() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let reference = json(&root.join("results/reports/melrose2000/analysis.json"));
    let dir = tempfile::tempdir().unwrap();
    let o = pairdrag()
        .args(["campaign", "--out"])
        .arg(dir.path())
        .arg(root.join("campaigns/melrose-reduced.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let camp = dir.path().join("melrose-reduced");
    let o = pairdrag().arg("analyze").arg(&camp).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ours = json(&camp.join("analysis.json"));

    let mut viscosity = Vec::new();
    for pe in [100.0, 1000.0] {
        let full = point_at(&reference, pe).unwrap_or_else(|| {
            panic!(
                "the committed melrose2000 analysis has no Pe {pe} point yet: run \
                 scripts/reproduce-melrose.sh"
            )
        });
        let reduced = point_at(&ours, pe).expect("reduced point");
        for key in ["viscosity", "n1_over_pe", "contact_coordination"] {
            let (a, ea) = (
                estimate(&reduced, key).0,
                standard_error(&ours, &reduced, key),
            );
            let (b, eb) = (
                estimate(&full, key).0,
                standard_error(&reference, &full, key),
            );
            let sigma = (ea * ea + eb * eb).sqrt();
            println!("Pe {pe} {key}: reduced {a:.4} ± {ea:.4}, full {b:.4} ± {eb:.4}");
            assert!(
                (a - b).abs() <= 3.0 * sigma,
                "Pe {pe} {key}: reduced {a} ± {ea} vs full {b} ± {eb} (> 3 combined σ)"
            );
        }
        viscosity.push(estimate(&reduced, "viscosity").0);
    }
    let at_1000 = point_at(&ours, 1000.0).unwrap();
    let (n1, n1_err) = (
        estimate(&at_1000, "n1_over_pe").0,
        standard_error(&ours, &at_1000, "n1_over_pe"),
    );
    assert!(
        n1 + 2.0 * n1_err < 0.0,
        "N1/Pe at Pe 1000 = {n1} ± {n1_err}"
    );
    assert!(
        viscosity[1] > 2.0 * viscosity[0],
        "no thickening: {viscosity:?}"
    );
}

/// max(spread, mean batch-means error / √n) on a hand-made analysis: spread 0.3 and run
/// errors 2, 1, 0 give 1/√3; a point whose spread is larger keeps it; a run without an error
/// is refused rather than counted as 0.
#[test]
fn standard_error_is_the_larger_of_the_spread_and_the_runs_errors() {
    let analysis = serde_json::json!({
        "points": [],
        "runs": [
            {"id": "a", "scalars": {"v": {"mean": 1.0, "err": 2.0}}},
            {"id": "b", "scalars": {"v": {"mean": 1.0, "err": 1.0}}},
            {"id": "c", "scalars": {"v": {"mean": 1.0, "err": 0.0}}},
            {"id": "d", "scalars": {"v": {"mean": 1.0, "err": null}}},
        ],
    });
    let point = |spread: f64, runs: &[&str]| serde_json::json!({"runs": runs, "results": {"scalars": {"v": {"mean": 1.0, "err": spread}}}});
    let se = standard_error(&analysis, &point(0.3, &["a", "b", "c"]), "v");
    assert!((se - 1.0 / 3f64.sqrt()).abs() < 1e-15, "{se}");
    assert_eq!(
        standard_error(&analysis, &point(0.9, &["a", "b", "c"]), "v"),
        0.9
    );
    let missing =
        std::panic::catch_unwind(|| standard_error(&analysis, &point(0.3, &["a", "d"]), "v"));
    assert!(
        missing.is_err(),
        "a run without an error must not count as 0"
    );
}
