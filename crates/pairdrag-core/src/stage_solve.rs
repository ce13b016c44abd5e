//! The linear solves of a step: R U = F at one stage's pairs by PCG, with the warm start,
//! preconditioner and counting rules the integrator relies on (docs/model.md §6.3).

use crate::error::SimError;
use crate::params::Params;
use crate::resistance::{PairSet, Resistance};
use crate::solve::{pcg, Components, Preconditioner};
use crate::state::{RunStats, SampleSchedule};
use crate::vec3::{add, V3};
use crate::workspace::{SolverWork, StageBuffers};

/// One vector, or the element-by-element sum of two: a solve's right-hand side (one
/// forcing, or F_C + F_E plus F_B) or its warm start (one solution, or the deterministic plus
/// the Brownian unknowns).
#[derive(Clone, Copy)]
pub(crate) enum Terms<'a> {
    /// One vector as it is.
    One(&'a [V3]),
    /// The sum of two (the first plus the second).
    Sum(&'a [V3], &'a [V3]),
}

impl Terms<'_> {
    /// Writes the vector (or the sum) into `out`.
    fn write_into(self, out: &mut [V3]) {
        match self {
            Terms::One(f) => out.copy_from_slice(f),
            Terms::Sum(f, g) => {
                for (k, r) in out.iter_mut().enumerate() {
                    *r = add(f[k], g[k]);
                }
            }
        }
    }
}

/// The warm starts of a stage: of its deterministic (or total) unknowns, and of its Brownian
/// unknowns when there is one (else the Brownian part starts cold).
#[derive(Clone, Copy)]
pub(crate) struct StageWarm<'a> {
    /// The deterministic unknowns' warm start (with `brownian`, the total's is their sum).
    pub deterministic: &'a [V3],
    /// The Brownian unknowns' warm start.
    pub brownian: Option<&'a [V3]>,
}

/// How a stage's unknowns are solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StageSolve {
    /// The deterministic and Brownian forcing together, in one solve.
    Total,
    /// Apart (the bonds and the stress split need the parts): the deterministic part when
    /// `deterministic` (stress control has already solved stage 0's), the Brownian part when
    /// the run is Brownian.
    Parts { deterministic: bool },
}

impl StageSolve {
    /// `split`: the stage's parts are needed apart; `sampling`: a sampling step (its
    /// deterministic velocities give the bonds even without noise); `deterministic_known`:
    /// stress control solved stage 0's deterministic part already.
    pub(crate) fn choose(split: bool, sampling: bool, deterministic_known: bool) -> StageSolve {
        if split || sampling || deterministic_known {
            StageSolve::Parts {
                deterministic: !deterministic_known,
            }
        } else {
            StageSolve::Total
        }
    }
}

/// The [`Solver`] of params `$p`, workspace `$ws` and state `$s`. A macro rather than a
/// function: it borrows only `$ws.solver`, `$s.stats` and `$s.schedule`, so the caller can
/// still read the rest of the state (positions, warm starts) while the solver lives.
macro_rules! solver_of {
    ($p:expr, $ws:expr, $s:expr) => {
        $crate::stage_solve::Solver {
            p: $p,
            work: &mut $ws.solver,
            stats: &mut $s.stats,
            schedule: &mut $s.schedule,
            step: $s.step,
            strain: $s.strain,
        }
    };
}
pub(crate) use solver_of;

/// The solves of one step at one moment: the run's parameters, the shared solver buffers
/// and the counters every solve adds to (the run's totals, the sample's, the step's).
pub(crate) struct Solver<'a> {
    /// The run's drag and stopping rule.
    pub p: &'a Params,
    /// Right-hand side, PCG vectors, the factor and the step's tally.
    pub work: &'a mut SolverWork,
    /// The run's solve and iteration totals.
    pub stats: &'a mut RunStats,
    /// The solves and iterations since the last sample.
    pub schedule: &'a mut SampleSchedule,
    /// Step and strain named in errors.
    pub step: u64,
    pub strain: f64,
}

impl Solver<'_> {
    /// Solves R x = rhs at `pairs` (`components`: the zero-mode projection without
    /// background drag). Warm start from `warm` with background drag; otherwise, or without
    /// `warm`, cold, so that null modes (rattlers, floppy modes, rotations of finite
    /// clusters) carry no velocity (the ζ → 0⁺ limit). The stale factor preconditions when
    /// there is one (it needs background drag, so no projection); else block Jacobi.
    pub(crate) fn solve(
        &mut self,
        stage: &'static str,
        pairs: &PairSet,
        components: Option<&Components>,
        rhs: Terms,
        x: &mut [V3],
        warm: Option<Terms>,
    ) -> Result<(), SimError> {
        let w = &mut *self.work;
        rhs.write_into(&mut w.rhs);
        match warm {
            Some(src) if self.p.drag.is_on() => src.write_into(x),
            _ => x.iter_mut().for_each(|v| *v = [0.0; 3]),
        }
        let op = Resistance {
            pairs,
            drag: &self.p.drag,
        };
        let m = match (w.factor.as_mut(), components) {
            (Some(f), None) => Preconditioner::Factor(f),
            _ => Preconditioner::BlockJacobi { deflate: true },
        };
        let st = pcg(
            &op,
            components,
            &w.rhs,
            x,
            self.p.solver.tolerance,
            self.p.solver.max_iterations,
            &mut w.cg,
            m,
        )
        .map_err(|source| SimError::Solver {
            step: self.step,
            strain: self.strain,
            stage,
            source,
        })?;
        let iterations = st.iterations as u64;
        self.stats.solves += 1;
        self.stats.cg_iterations += iterations;
        w.tally.iterations += iterations;
        w.tally.solves += 1;
        self.schedule.solves_since_sample += 1;
        self.schedule.iterations_since_sample += iterations;
        Ok(())
    }

    /// Solves stage `st` (named `stage` in errors) as `how` says, with the Brownian forcing
    /// `noise`, each part warm from its `warm` start (the total from their sum).
    pub(crate) fn solve_stage(
        &mut self,
        stage: &'static str,
        st: &mut StageBuffers,
        noise: &[V3],
        warm: StageWarm,
        how: StageSolve,
    ) -> Result<(), SimError> {
        let comps = st.components.as_ref();
        let deterministic_warm = Terms::One(warm.deterministic);
        match how {
            StageSolve::Parts { deterministic } => {
                if deterministic {
                    let rhs = Terms::One(&st.forcing);
                    let x = &mut st.u;
                    self.solve(stage, &st.pairs, comps, rhs, x, Some(deterministic_warm))?;
                }
                if self.p.brownian {
                    let rhs = Terms::One(noise);
                    let brownian_warm = warm.brownian.map(Terms::One);
                    let x = &mut st.u_brownian;
                    self.solve(stage, &st.pairs, comps, rhs, x, brownian_warm)?;
                }
                Ok(())
            }
            StageSolve::Total => {
                let rhs = Terms::Sum(&st.forcing, noise);
                let total_warm = match warm.brownian {
                    Some(b) => Terms::Sum(warm.deterministic, b),
                    None => deterministic_warm,
                };
                self.solve(stage, &st.pairs, comps, rhs, &mut st.u, Some(total_warm))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parts are solved apart whenever they are needed apart, on sampling steps and
    /// when stress control already knows the deterministic part; otherwise together.
    #[test]
    fn a_stage_is_split_when_its_parts_are_needed() {
        use StageSolve::*;
        assert_eq!(StageSolve::choose(false, false, false), Total);
        let both = Parts {
            deterministic: true,
        };
        assert_eq!(StageSolve::choose(true, false, false), both);
        assert_eq!(StageSolve::choose(false, true, false), both);
        let brownian_only = Parts {
            deterministic: false,
        };
        assert_eq!(StageSolve::choose(false, false, true), brownian_only);
        assert_eq!(StageSolve::choose(true, true, true), brownian_only);
    }
}
