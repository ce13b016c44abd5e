//! When to build and refresh the stale Cholesky factor that preconditions the solves
//! (`run.preconditioner`, docs/model.md §6.3): built at a step's start configuration, kept
//! while it pays, rebuilt at the minimum mean cost per step ([`refresh_rule`]).

use crate::error::{SimError, STAGE0};
use crate::factor::ResistanceFactor;
use crate::measure::Meters;
use crate::neighbours::build_verlet_list;
use crate::params::Params;
use crate::resistance::{PairSet, Resistance};
use crate::solve::SolveError;
use crate::state::{FactorState, State};
use crate::workspace::{StepTally, Workspace};

/// The cost of building the stale factor in units of one CG iteration preconditioned by it
/// (two triangular solves and a product R·p) in each of a plain step's two solves, i.e. the
/// build's cost over twice an iteration's. At N = 500 the build over one application of the
/// factor measured 25–39 on melrose2000 states with the other core busy (9.5–15 ms against
/// 0.38 ms) and 58 on a fresh packing (`cargo bench -p pairdrag-core --bench factor`:
/// 10.6 ms against 0.18 ms; an iteration also does R·p, so somewhat less per iteration),
/// i.e. 12–29 here. The mean cost per step is flat near the optimum of the rule: twice this
/// value ran the same Pe 10⁴ window in 2.25–3.06 s against 2.47–2.91 s (27 builds against 43).
pub const FACTOR_COST_PER_SOLVE: f64 = 15.0;

/// After an accepted step whose solves took w CG iterations each on average, s steps and
/// W = Σ w (this one included) since the factor was built: rebuild when w·s > C + W, i.e.
/// when this step cost more than the average step since the build, the build's cost C
/// included. While the iterations grow with the factor's age, that average is smallest
/// there (the rule of replacement at the minimum mean cost). Per solve, so that sampling
/// steps (four solves instead of two) and halved attempts do not look staler.
/// C = [`FACTOR_COST_PER_SOLVE`].
pub fn refresh_rule(state: &mut FactorState, w: f64) {
    state.steps += 1;
    state.iterations_per_solve += w;
    state.due = w * state.steps as f64 > FACTOR_COST_PER_SOLVE + state.iterations_per_solve;
}

/// The factor of R at `pairs` (with the run's background drag), counted in `meters`; a
/// failure is a predictor solve error of step `step` at `strain`.
fn build_factor(
    p: &Params,
    pairs: &PairSet,
    meters: &mut Meters,
    step: u64,
    strain: f64,
) -> Result<ResistanceFactor, SimError> {
    meters.factorizations += 1;
    let op = Resistance {
        pairs,
        drag: &p.drag,
    };
    ResistanceFactor::new(&op).map_err(|e| SimError::Solver {
        step,
        strain,
        stage: STAGE0,
        source: SolveError::Factor(e.to_string()),
    })
}

/// Before a step's solves: builds the factor at this step's configuration (the stage-0
/// pairs, already updated) if the run uses one and there is none or the rule asked for it.
pub fn refresh_before_step(p: &Params, s: &mut State, ws: &mut Workspace) -> Result<(), SimError> {
    if !p.use_factor || (ws.solver.factor.is_some() && !s.factor.due) {
        return Ok(());
    }
    let built = build_factor(p, &ws.stage0.pairs, &mut ws.meters, s.step, s.strain)?;
    ws.solver.factor = Some(built);
    s.factor = FactorState {
        positions: s.pos.clone(),
        strain: s.strain,
        steps: 0,
        iterations_per_solve: 0.0,
        due: false,
    };
    Ok(())
}

/// After an accepted step: feeds its CG iterations per solve to [`refresh_rule`] (when a
/// factor preconditioned it).
pub fn after_step(state: &mut FactorState, has_factor: bool, tally: &StepTally) {
    if has_factor && tally.solves > 0 {
        let per_solve = tally.iterations as f64 / tally.solves as f64;
        refresh_rule(state, per_solve);
    }
}

/// On restore: rebuilds the factor the interrupted run was using from the snapshot's
/// `saved` state (a factor due for a rebuild is built at the first step instead, and the
/// state then starts afresh).
pub fn restore_factor(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    saved: FactorState,
) -> Result<(), SimError> {
    if p.use_factor && saved.positions.len() == s.pos.len() && !saved.due {
        // the pairs within the cutoff, in (i, j) order, do not depend on which complete
        // list found them: this is the factor the interrupted run was using
        let origin = &saved.positions;
        let b = s.le_box(saved.strain);
        let list = build_verlet_list(&b, origin, ws.neighbours.list.range);
        let mut pairs = PairSet::default();
        pairs.update(&list, &b, origin, &s.radii, &p.law);
        ws.solver.factor = Some(build_factor(p, &pairs, &mut ws.meters, s.step, s.strain)?);
        s.factor = saved;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RunConfig;
    use crate::params::uses_factor;

    /// Rebuild when a step costs more than the mean step since the build, the build (15
    /// iterations per solve) included: steps of 1.5, 1.5, 2.5, 2.5, 7.5 iterations per solve
    /// give means (15 + W)/s of 16.5, 9, 6.83, 5.75, 6.1 after each; only the fifth
    /// (7.5·5 = 37.5 > 15 + 15.5) asks for it.
    #[test]
    fn the_factor_is_rebuilt_at_the_minimum_mean_cost() {
        assert_eq!(FACTOR_COST_PER_SOLVE, 15.0);
        let mut state = FactorState::default();
        let mut due = Vec::new();
        for w in [1.5, 1.5, 2.5, 2.5, 7.5] {
            refresh_rule(&mut state, w);
            due.push(state.due);
        }
        assert_eq!(due, [false, false, false, false, true]);
        assert_eq!((state.steps, state.iterations_per_solve), (5, 15.5));
        // a step exactly at the mean does not
        let mut at_mean = FactorState {
            steps: 2,
            iterations_per_solve: 5.0,
            ..Default::default()
        };
        refresh_rule(&mut at_mean, 10.0); // 10·3 = 30 = 15 + 15
        assert!(!at_mean.due);
    }

    /// "auto" is the factor for squeeze mode with background drag up to
    /// FACTOR_AUTO_MAX_PARTICLES, block Jacobi otherwise; "factor" with shear modes is a
    /// config error naming the key.
    #[test]
    fn auto_picks_the_factor_for_squeeze_mode_up_to_500_particles() {
        use crate::config::{PreconditionerChoice, FACTOR_AUTO_MAX_PARTICLES};
        let mut c = RunConfig::default();
        assert_eq!(c.run.preconditioner, PreconditionerChoice::Auto);
        assert!(uses_factor(&c, 500));
        assert!(uses_factor(&c, FACTOR_AUTO_MAX_PARTICLES));
        assert!(!uses_factor(&c, FACTOR_AUTO_MAX_PARTICLES + 1));
        c.run.preconditioner = PreconditionerChoice::Factor;
        assert!(uses_factor(&c, 100_000));
        c.run.preconditioner = PreconditionerChoice::BlockJacobi;
        assert!(!uses_factor(&c, 500));
        c.run.preconditioner = PreconditionerChoice::Auto;
        c.model.background_drag = crate::config::DragFraction::new(0.0).unwrap();
        assert!(!uses_factor(&c, 500));
        c.model.background_drag = crate::config::DragFraction::new(0.01).unwrap();
        c.model.shear_modes = true;
        assert!(!uses_factor(&c, 500));
        c.run.preconditioner = PreconditionerChoice::Factor;
        assert_eq!(c.validate().unwrap_err().key, "run.preconditioner");
    }
}
