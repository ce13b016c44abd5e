//! The text of the progress displays: what the binary shows on a terminal (as bar messages)
//! and in plain log lines otherwise. Counting and wording live here, drawing in the binary.

use std::collections::HashMap;

use pairdrag_core::Sample;

use crate::campaign::RunState;
use crate::cost::estimated_cost;
use crate::spec::RunSpec;

/// The progress of one run: `strain/target` (time in τ_a for an equilibrium run: the run's
/// clock, as everywhere in these displays), σxy/Pe, accepted steps and CG iterations.
pub fn run_message(s: &Sample, strain_target: f64) -> String {
    format!(
        "{:.3}/{} visc {:.3} step {} cg {:.0}",
        s.progress,
        strain_target,
        s.viscosity(),
        s.step,
        s.solver_iterations
    )
}

/// The fraction of a run done, in [0, 1].
pub fn run_fraction(s: &Sample, strain_target: f64) -> f64 {
    (s.progress / strain_target).clamp(0.0, 1.0)
}

/// The strain done over a campaign's runs (finished runs count their whole strain, running
/// runs the strain of their last sample) and the time left, weighted by each run's estimated
/// cost ([`estimated_cost`]): one N = 2000 run at Pe 3000 is not one run in fifty.
///
/// ETA = elapsed × (cost left) / (cost done by this process), with cost done = Σ over runs of
/// cost × (strain now − strain at this process's first sample of the run) / strain target:
/// the rate this campaign has shown, so that the work a resumed run did before is not counted
/// as done in this elapsed time.
#[derive(Debug)]
pub struct CampaignTally {
    total_runs: usize,
    total_strain: f64,
    /// Per run: (estimated cost, strain target).
    weights: HashMap<usize, (f64, f64)>,
    /// Per running run: (strain at its first sample here, strain now).
    running: HashMap<usize, (f64, f64)>,
    finished_strain: f64,
    finished: usize,
    /// Cost of the runs ended, and of their part done by this process.
    finished_cost: f64,
    finished_cost_here: f64,
}

impl CampaignTally {
    pub fn new(runs: &[&RunSpec]) -> Self {
        Self::with_costs(runs, estimated_cost)
    }

    /// As [`Self::new`] with another cost for each run (tests).
    pub fn with_costs(runs: &[&RunSpec], cost: impl Fn(&RunSpec) -> f64) -> Self {
        CampaignTally {
            total_runs: runs.len(),
            total_strain: runs.iter().map(|s| s.config.run_length()).sum(),
            weights: runs
                .iter()
                .map(|s| (s.index, (cost(s), s.config.run_length())))
                .collect(),
            running: HashMap::new(),
            finished_strain: 0.0,
            finished: 0,
            finished_cost: 0.0,
            finished_cost_here: 0.0,
        }
    }

    /// Strain done over all runs.
    pub fn strain_done(&self) -> f64 {
        self.finished_strain + self.running.values().map(|&(_, now)| now).sum::<f64>()
    }

    /// A run sampled at `strain`.
    pub fn sample(&mut self, spec: &RunSpec, strain: f64) {
        self.running
            .entry(spec.index)
            .and_modify(|(_, now)| *now = strain)
            .or_insert((strain, strain));
    }

    /// A run ended (finished, failed or stopped): it counts its whole strain. Its cost counts
    /// as done here from its first sample here on; a run that ended unsampled (already done,
    /// held by another process, stopped in its set-up) did none of it here.
    pub fn finish(&mut self, spec: &RunSpec) {
        let target = spec.config.run_length();
        let (cost, _) = self.weight(spec.index);
        self.finished += 1;
        self.finished_strain += target;
        self.finished_cost += cost;
        if let Some((start, _)) = self.running.remove(&spec.index) {
            self.finished_cost_here += cost * (1.0 - (start / target).clamp(0.0, 1.0));
        }
    }

    fn weight(&self, index: usize) -> (f64, f64) {
        self.weights.get(&index).copied().unwrap_or((0.0, 1.0))
    }

    /// (cost done by this process, cost left).
    fn cost_split(&self) -> (f64, f64) {
        let total: f64 = self.weights.values().map(|&(cost, _)| cost).sum();
        let mut done_here = self.finished_cost_here;
        let mut done = self.finished_cost;
        for (index, &(start, now)) in &self.running {
            let (cost, target) = self.weight(*index);
            done_here += cost * ((now - start) / target).clamp(0.0, 1.0);
            done += cost * (now / target).clamp(0.0, 1.0);
        }
        (done_here, (total - done).max(0.0))
    }

    /// Seconds left at the cost-weighted rate so far, `None` until this process has done some.
    pub fn eta_seconds(&self, elapsed: f64) -> Option<f64> {
        let (done_here, left) = self.cost_split();
        (done_here > 0.0 && elapsed > 0.0).then(|| elapsed * left / done_here)
    }

    /// `strain done/total` of the whole campaign.
    /// and the time left by estimated cost, after `elapsed` wall seconds of this process.
    pub fn overall_message(&self, elapsed: f64) -> String {
        format!(
            "strain {:.1}/{:.1}, ETA {}",
            self.strain_done(),
            self.total_strain,
            format_eta(self.eta_seconds(elapsed))
        )
    }

    /// One running run: its id, strain and speed.
    pub fn run_line(spec: &RunSpec, strain: f64, steps_per_second: f64) -> String {
        format!(
            "{}  strain {:.3}/{}  {:.0} steps/s",
            spec.id,
            strain,
            spec.config.run_length(),
            steps_per_second
        )
    }

    /// The plain log line of a sample: elapsed wall seconds, the run and the campaign's strain.
    pub fn sample_log_line(
        &self,
        elapsed: f64,
        spec: &RunSpec,
        strain: f64,
        steps_per_second: f64,
    ) -> String {
        format!(
            "[{elapsed:>7.1} s] {} strain {:.3}/{} ({:.0} steps/s); campaign strain {:.1}/{:.1}, ETA {}",
            spec.id,
            strain,
            spec.config.run_length(),
            steps_per_second,
            self.strain_done(),
            self.total_strain,
            format_eta(self.eta_seconds(elapsed))
        )
    }

    /// The line of a run that ended, with the count of ended runs (after [`Self::finish`]).
    pub fn finished_line(
        &self,
        elapsed: f64,
        spec: &RunSpec,
        state: RunState,
        message: Option<&str>,
    ) -> String {
        format!(
            "[{elapsed:>7.1} s] {} {} ({}/{} runs){}",
            state.as_str(),
            spec.id,
            self.finished,
            self.total_runs,
            message.map(|m| format!(": {m}")).unwrap_or_default()
        )
    }
}

/// "42 s", "12 min", "3 h 05 min", "2.5 d"; "?" before there is a rate.
pub fn format_eta(seconds: Option<f64>) -> String {
    match seconds {
        None => "?".to_string(),
        Some(s) if s < 60.0 => format!("{s:.0} s"),
        Some(s) if s < 3600.0 => format!("{:.0} min", s / 60.0),
        Some(s) if s < 2.0 * 86_400.0 => {
            let minutes = (s / 60.0).round() as u64;
            format!("{} h {:02} min", minutes / 60, minutes % 60)
        }
        Some(s) => format!("{:.1} d", s / 86_400.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Campaign;

    #[test]
    fn the_tally_counts_whole_runs_once_they_end() {
        let c = Campaign::from_toml(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nphi = [0.5]\npe = [10.0, 20.0]\nn = [20]\n[base.run]\nstrain = 2.0\n",
            "t.toml",
        )
        .unwrap();
        let runs: Vec<&RunSpec> = c.runs().iter().collect();
        let mut t = CampaignTally::with_costs(&runs, |_| 1.0);
        assert_eq!(t.total_strain, 4.0);
        t.sample(runs[0], 0.5);
        t.sample(runs[1], 0.375);
        t.sample(runs[0], 1.5);
        assert_eq!(t.strain_done(), 1.875);
        t.finish(runs[0]);
        assert_eq!(t.strain_done(), 2.375);
        // done here: 1 × (2 − 0.5)/2 of the first run; left 2 − 1 − 0.375/2: 10 s × 0.8125/0.75
        assert_eq!(t.overall_message(10.0), "strain 2.4/4.0, ETA 11 s");
        let line = t.finished_line(3.21, runs[0], RunState::Done, None);
        assert_eq!(line, format!("[    3.2 s] done {} (1/2 runs)", runs[0].id));
        let line = t.finished_line(4.0, runs[1], RunState::Failed, Some("why"));
        assert!(line.ends_with("(1/2 runs): why"), "{line}");
        assert_eq!(
            CampaignTally::run_line(runs[1], 0.375, 99.6),
            format!("{}  strain 0.375/2  100 steps/s", runs[1].id)
        );
    }

    #[test]
    fn the_eta_weighs_runs_by_their_cost_and_counts_only_work_done_here() {
        let c = Campaign::from_toml(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nphi = [0.5]\npe = [10.0, 20.0]\nn = [20]\n[base.run]\nstrain = 2.0\n",
            "t.toml",
        )
        .unwrap();
        let runs: Vec<&RunSpec> = c.runs().iter().collect();
        // the second run costs three times the first
        let cost = |s: &RunSpec| if s.index == runs[0].index { 1.0 } else { 3.0 };
        let mut t = CampaignTally::with_costs(&runs, cost);
        assert_eq!(t.eta_seconds(5.0), None);
        t.sample(runs[0], 0.0);
        t.sample(runs[0], 1.0);
        // half of cost 1 in 10 s: 3.5 left at 0.05 per second
        assert_eq!(t.eta_seconds(10.0), Some(70.0));
        t.finish(runs[0]);
        // the second run resumes at strain 1 of 2: its first half is not this process's work
        t.sample(runs[1], 1.0);
        assert_eq!(t.eta_seconds(20.0), Some(20.0 * 1.5 / 1.0));
        t.sample(runs[1], 1.5);
        // done here 1 + 0.75, left 0.75
        assert_eq!(t.eta_seconds(30.0), Some(30.0 * 0.75 / 1.75));
        // a run found already done counts as done but not as work of this process
        let mut t = CampaignTally::with_costs(&runs, cost);
        t.finish(runs[1]);
        assert_eq!(t.eta_seconds(1.0), None);
        t.sample(runs[0], 0.0);
        t.sample(runs[0], 0.5);
        // a quarter of cost 1 done here in 10 s, cost 0.75 left
        assert_eq!(t.eta_seconds(10.0), Some(30.0));
        assert_eq!(format_eta(Some(59.4)), "59 s");
        assert_eq!(format_eta(Some(780.0)), "13 min");
        assert_eq!(format_eta(Some(3.0 * 3600.0 + 300.0)), "3 h 05 min");
        assert_eq!(format_eta(Some(3.0 * 86_400.0)), "3.0 d");
        assert_eq!(format_eta(None), "?");
    }
}
