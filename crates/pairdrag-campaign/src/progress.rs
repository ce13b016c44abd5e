//! The text of the progress displays: what the binary shows on a terminal (as bar messages)
//! and in plain log lines otherwise. Counting and wording live here, drawing in the binary.

use std::collections::HashMap;

use pairdrag_core::Sample;

use crate::campaign::RunState;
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

/// The strain done over a campaign's runs: finished runs count their whole strain, running
/// runs the strain of their last sample.
#[derive(Debug)]
pub struct CampaignTally {
    total_runs: usize,
    total_strain: f64,
    running: HashMap<usize, f64>,
    finished_strain: f64,
    finished: usize,
}

impl CampaignTally {
    pub fn new(runs: &[&RunSpec]) -> Self {
        CampaignTally {
            total_runs: runs.len(),
            total_strain: runs.iter().map(|s| s.config.run_length()).sum(),
            running: HashMap::new(),
            finished_strain: 0.0,
            finished: 0,
        }
    }

    /// Strain done over all runs.
    pub fn strain_done(&self) -> f64 {
        self.finished_strain + self.running.values().sum::<f64>()
    }

    /// A run sampled at `strain`.
    pub fn sample(&mut self, spec: &RunSpec, strain: f64) {
        self.running.insert(spec.index, strain);
    }

    /// A run ended (finished, failed or stopped): it counts its whole strain.
    pub fn finish(&mut self, spec: &RunSpec) {
        self.running.remove(&spec.index);
        self.finished += 1;
        self.finished_strain += spec.config.run_length();
    }

    /// `strain done/total` of the whole campaign.
    pub fn overall_message(&self) -> String {
        format!("strain {:.1}/{:.1}", self.strain_done(), self.total_strain)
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
            "[{elapsed:>7.1} s] {} strain {:.3}/{} ({:.0} steps/s); campaign strain {:.1}/{:.1}",
            spec.id,
            strain,
            spec.config.run_length(),
            steps_per_second,
            self.strain_done(),
            self.total_strain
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
        let mut t = CampaignTally::new(&runs);
        assert_eq!(t.total_strain, 4.0);
        t.sample(runs[0], 0.5);
        t.sample(runs[1], 0.375);
        t.sample(runs[0], 1.5);
        assert_eq!(t.strain_done(), 1.875);
        t.finish(runs[0]);
        assert_eq!(t.strain_done(), 2.375);
        assert_eq!(t.overall_message(), "strain 2.4/4.0");
        let line = t.finished_line(3.21, runs[0], RunState::Done, None);
        assert_eq!(line, format!("[    3.2 s] done {} (1/2 runs)", runs[0].id));
        let line = t.finished_line(4.0, runs[1], RunState::Failed, Some("why"));
        assert!(line.ends_with("(1/2 runs): why"), "{line}");
        assert_eq!(
            CampaignTally::run_line(runs[1], 0.375, 99.6),
            format!("{}  strain 0.375/2  100 steps/s", runs[1].id)
        );
    }
}
