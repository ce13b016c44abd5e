//! Measurements of a run that never affect its results: where the wall time went, which
//! time-step limit bound, how many stale factors were built.

use crate::timestep::DtLimitCounts;

/// Wall time spent in each part of the step loop since the simulation was built or restored
/// (seconds). Measurement only: not part of the state, never affects results.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    /// Verlet-list rebuilds (cell list, pair search).
    pub neighbours: f64,
    /// Pair set updates at X₀ and X' (gaps, pair laws, adjacency), deterministic forcing,
    /// drag-graph components, the overlap checks.
    pub pairs: f64,
    /// Unit pair and one-body noise and its 1/√Δt scaling.
    pub brownian: f64,
    /// The time-step limits.
    pub time_step: f64,
    /// PCG solves (both stages, both parts on sampling steps).
    pub solve: f64,
    /// Position updates and the Verlet-coverage check.
    pub integrate: f64,
    /// Building samples: stress, bonds, frames (excluding the observer).
    pub stress: f64,
    /// The observer (writers, summaries) — the output cost.
    pub output: f64,
}

/// Stage by stage: the totals of two spans of a run (a resumed run's earlier processes and
/// this one).
impl std::ops::Add for StageTimes {
    type Output = StageTimes;
    fn add(self, o: StageTimes) -> StageTimes {
        StageTimes {
            neighbours: self.neighbours + o.neighbours,
            pairs: self.pairs + o.pairs,
            brownian: self.brownian + o.brownian,
            time_step: self.time_step + o.time_step,
            solve: self.solve + o.solve,
            integrate: self.integrate + o.integrate,
            stress: self.stress + o.stress,
            output: self.output + o.output,
        }
    }
}

/// Everything a run measures about itself since it was built or restored; kept in the
/// [`crate::workspace::Workspace`] because it is not part of the state a checkpoint holds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Meters {
    /// Where the wall time went.
    pub times: StageTimes,
    /// Which limit set each accepted step's Δt.
    pub dt_limits: DtLimitCounts,
    /// Stale factors built.
    pub factorizations: u64,
}

/// Adds the time since `*t` to `slot` and restarts `*t`.
#[inline]
pub(crate) fn lap(t: &mut std::time::Instant, slot: &mut f64) {
    let now = std::time::Instant::now();
    *slot += (now - *t).as_secs_f64();
    *t = now;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two spans of a run add field by field; the accepted steps leave out `rate_floor`.
    #[test]
    fn measurements_of_two_spans_add_up() {
        let limits = DtLimitCounts {
            gap: 1,
            spring: 2,
            brownian: 3,
            strain: 4,
            boundary: 5,
            halved: 6,
            rate_floor: 7,
            one_body: 8,
        };
        assert_eq!(limits.accepted_steps(), 29);
        let twice = limits + limits;
        assert_eq!((twice.gap, twice.halved, twice.rate_floor), (2, 12, 14));
        assert_eq!(twice.accepted_steps(), 58);
        let times = StageTimes {
            neighbours: 0.5,
            pairs: 1.0,
            brownian: 1.5,
            time_step: 2.0,
            solve: 2.5,
            integrate: 3.0,
            stress: 3.5,
            output: 4.0,
        };
        let sum = times + StageTimes::default() + times;
        assert_eq!((sum.neighbours, sum.solve, sum.output), (1.0, 5.0, 8.0));
        assert_eq!(
            sum,
            StageTimes {
                pairs: 2.0,
                brownian: 3.0,
                time_step: 4.0,
                integrate: 6.0,
                stress: 7.0,
                ..sum
            }
        );
    }
}
