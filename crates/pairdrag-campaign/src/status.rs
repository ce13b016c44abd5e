//! What a campaign costs and what it has left, as the text tables of `pairdrag campaign
//! --dry-run` and `pairdrag status`.
//!
//! Hours left for an open run (pending, running, interrupted): its remaining strain times its
//! recent wall seconds per strain unit when the manifest has that rate ([`ManifestEntry::
//! seconds_per_strain`], from progress.json), otherwise the dry-run estimate
//! ([`estimated_cost`]) scaled by the fraction of the strain still to run, marked `*`.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::campaign::{
    campaign_status, config_for_folder, scheduled_wall_seconds, Manifest, RunState, CAMPAIGN_COPY,
};
use crate::cost::estimated_cost;
use crate::run::RunError;
use crate::select::RunSelection;
use crate::spec::{Campaign, RunSpec, Shard};

/// The `--dry-run` listing: every selected run with its estimated core-hours, then the total
/// and the wall time with `jobs` runs at once.
pub fn dry_run_table(
    campaign: &Campaign,
    runs: &[&RunSpec],
    only: &RunSelection,
    shard: Shard,
    jobs: usize,
    threads_per_run: usize,
) -> String {
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{:>5}  {:<48} {:>6} {:>8} {:>12}",
        "index", "run", "N", "strain", "core-hours"
    );
    for s in runs {
        let _ = writeln!(
            table,
            "{:>5}  {:<48} {:>6} {:>8} {:>12.3}",
            s.index,
            s.id,
            s.particles,
            s.config.run_length(),
            estimated_cost(s) / 3600.0
        );
    }
    let total: f64 = runs.iter().map(|s| estimated_cost(s)).sum();
    let longest = runs.iter().map(|s| estimated_cost(s)).fold(0.0, f64::max);
    let wall = scheduled_wall_seconds(runs, jobs);
    let selected = if only.is_all() {
        String::new()
    } else {
        format!(", --only {only}")
    };
    let _ = writeln!(
        table,
        "{} runs (shard {shard}{selected} of {} in all), estimated {:.2} core-hours (measured rates by law, Pe and N, good to about 2x), about {:.2} h wall with {jobs} jobs × {threads_per_run} threads (the longest run {:.2} h)",
        runs.len(),
        campaign.len(),
        total / 3600.0,
        wall / 3600.0,
        longest / 3600.0
    );
    table
}

/// The `pairdrag status` table of a campaign folder.
pub struct StatusTable {
    pub text: String,
    /// Some run failed (the command exits 1).
    pub any_failed: bool,
}

/// Reads the campaign folder's runs ([`campaign_status`]) and renders [`status_text`]. The
/// dry-run estimates come from the folder's copy of the campaign file, with the solver choice
/// a started run keeps ([`config_for_folder`]); without the copy, runs with no measured rate
/// get no estimate.
pub fn status_table(dir: &Path) -> Result<StatusTable, RunError> {
    let manifest = campaign_status(dir)?;
    let estimates: HashMap<usize, f64> = Campaign::load(&dir.join(CAMPAIGN_COPY))
        .map(|c| {
            c.runs()
                .iter()
                .map(|s| {
                    let mut s = s.clone();
                    s.config = config_for_folder(&s.config, &dir.join(&s.folder));
                    (s.index, estimated_cost(&s))
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(status_text(&manifest, &estimates))
}

/// One line per run (status, strain done/target, recent s/strain, hours left, id, error), a
/// count by status, and the core-hours left. `estimates`: the dry-run core-seconds of whole
/// runs by index.
pub fn status_text(m: &Manifest, estimates: &HashMap<usize, f64>) -> StatusTable {
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{:<12} {:>14} {:>9} {:>8}  run",
        "status", "strain", "s/strain", "h left"
    );
    let mut counts: HashMap<&str, usize> = HashMap::new();
    let (mut measured, mut estimated) = ((0usize, 0.0f64), (0usize, 0.0f64));
    for e in &m.runs {
        *counts.entry(e.status.as_str()).or_default() += 1;
        let open = matches!(
            e.status,
            RunState::Running | RunState::Interrupted | RunState::Pending
        );
        let left = (e.strain_target - e.strain).max(0.0);
        let hours = match (open, e.seconds_per_strain, estimates.get(&e.index)) {
            (true, Some(rate), _) => {
                let h = left * rate / 3600.0;
                measured = (measured.0 + 1, measured.1 + h);
                format!("{h:.2}")
            }
            (true, None, Some(cost)) => {
                let h = cost * left / e.strain_target.max(f64::MIN_POSITIVE) / 3600.0;
                estimated = (estimated.0 + 1, estimated.1 + h);
                format!("{h:.2}*")
            }
            _ => String::new(),
        };
        let rate = e
            .seconds_per_strain
            .filter(|_| open)
            .map_or_else(String::new, |r| format!("{r:.1}"));
        let _ = writeln!(
            table,
            "{:<12} {:>6.2}/{:<7} {rate:>9} {hours:>8}  {}{}",
            e.status.as_str(),
            e.strain,
            e.strain_target,
            e.id,
            e.error
                .as_deref()
                .map(|m| format!("  ({m})"))
                .unwrap_or_default()
        );
    }
    let order = ["done", "running", "interrupted", "failed", "pending"];
    let summary: Vec<String> = order
        .iter()
        .map(|k| format!("{} {k}", counts.get(k).copied().unwrap_or(0)))
        .collect();
    let _ = writeln!(
        table,
        "{}: {} runs: {}",
        m.campaign,
        m.runs.len(),
        summary.join(", ")
    );
    if measured.0 + estimated.0 > 0 {
        let _ = writeln!(
            table,
            "about {:.1} core-hours left: {} runs at their recent rate (s/strain, the \
             last ~10 min of the process that ran them), {} by the dry-run estimate (*)",
            measured.1 + estimated.1,
            measured.0,
            estimated.0
        );
    }
    StatusTable {
        text: table,
        any_failed: counts.contains_key("failed"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::ManifestEntry;
    use std::path::PathBuf;

    fn entry(index: usize, status: RunState, strain: f64, rate: Option<f64>) -> ManifestEntry {
        ManifestEntry {
            index,
            id: format!("run{index}"),
            folder: PathBuf::from(format!("run{index}")),
            grid_point: Vec::new(),
            replica: 0,
            seed: 1,
            strain_target: 10.0,
            status,
            strain,
            error: (status == RunState::Failed).then(|| "boom".to_string()),
            seconds_per_strain: rate,
        }
    }

    #[test]
    fn hours_left_use_the_recent_rate_else_the_estimate() {
        let m = Manifest {
            campaign: "c".into(),
            runs: vec![
                entry(0, RunState::Done, 10.0, None),
                // 6 strain units left at 1800 s each: 3 h
                entry(1, RunState::Interrupted, 4.0, Some(1800.0)),
                // no rate: the whole-run estimate 7200 s × 10/10 left = 2 h, marked *
                entry(2, RunState::Pending, 0.0, None),
                entry(3, RunState::Failed, 1.0, None),
            ],
        };
        let estimates = HashMap::from([(2, 7200.0), (3, 7200.0)]);
        let t = status_text(&m, &estimates);
        let lines: Vec<&str> = t.text.lines().collect();
        assert_eq!(lines.len(), 7, "{}", t.text);
        assert!(lines[2].starts_with("interrupted"), "{}", lines[2]);
        assert!(lines[2].contains(" 1800.0 ") && lines[2].contains(" 3.00 "));
        assert!(lines[3].contains(" 2.00* ") && lines[3].ends_with("run2"));
        // a failed run is not open: no hours, its error shown
        assert!(lines[4].ends_with("run3  (boom)") && !lines[4].contains('*'));
        assert_eq!(
            lines[5],
            "c: 4 runs: 1 done, 0 running, 1 interrupted, 1 failed, 1 pending"
        );
        assert!(lines[6].starts_with("about 5.0 core-hours left: 1 runs at their recent"));
        assert!(t.any_failed);
    }

    #[test]
    fn a_finished_campaign_has_no_hours_left_line() {
        let m = Manifest {
            campaign: "c".into(),
            runs: vec![entry(0, RunState::Done, 10.0, Some(5.0))],
        };
        let t = status_text(&m, &HashMap::new());
        assert_eq!(t.text.lines().count(), 3);
        assert!(!t.text.contains("core-hours left") && !t.any_failed);
    }
}
