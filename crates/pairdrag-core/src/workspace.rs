//! The per-step buffers of a run, sized once, and what is derived from the state and kept
//! between steps without being part of it (the Verlet list, the stale factor, measurements).

use crate::factor::ResistanceFactor;
use crate::measure::Meters;
use crate::neighbours::{build_verlet_list, RebuildTracker, VerletList};
use crate::observe::Bond;
use crate::params::Params;
use crate::resistance::PairSet;
use crate::solve::{CgWorkspace, Components};
use crate::state::State;
use crate::vec3::{add, V3};

/// The pairs, forcing and solved unknowns of one stage of the mid-point step (X₀ for the
/// predictor, X' for the corrector).
#[derive(Debug, Default)]
pub struct StageBuffers {
    /// The pairs within the cutoff at the stage's configuration.
    pub pairs: PairSet,
    /// The deterministic forcing F_C + F_E at the stage's rate.
    pub forcing: Vec<V3>,
    /// The deterministic unknowns when the stage is solved in two parts, else the total.
    pub u: Vec<V3>,
    /// The Brownian unknowns when the stage is solved in two parts.
    pub u_brownian: Vec<V3>,
    /// Drag-graph components, only without background drag (docs/model.md §6.3).
    pub components: Option<Components>,
}

impl StageBuffers {
    fn new(unknowns: usize) -> StageBuffers {
        let zero = vec![[0.0; 3]; unknowns];
        StageBuffers {
            pairs: PairSet::default(),
            forcing: zero.clone(),
            u: zero.clone(),
            u_brownian: zero,
            components: None,
        }
    }

    /// Total unknown k (velocity, or angular velocity for k ≥ N); `split`: solved in two
    /// parts.
    #[inline]
    pub fn total(&self, split: bool, k: usize) -> V3 {
        if split {
            add(self.u[k], self.u_brownian[k])
        } else {
            self.u[k]
        }
    }

    /// Recomputes the drag-graph components of the stage's pairs (none with background
    /// drag, whose R has no null modes).
    pub fn update_components(&mut self, drag_on: bool) {
        self.components = (!drag_on).then(|| {
            Components::from_pairs(
                self.pairs.n_particles(),
                self.pairs.pairs.iter().map(|p| (p.i, p.j)),
            )
        });
    }
}

/// Stress control's stage-0 solutions of R U_C = F_C and R U_E = F_E(γ̇ = 1) and the
/// unit-rate forcing (empty under rate control).
#[derive(Debug, Default)]
pub struct StressControlBuffers {
    /// U_C: driven by the springs alone.
    pub u_springs: Vec<V3>,
    /// U_E: driven by the affine flow at unit rate.
    pub u_unit_rate: Vec<V3>,
    /// F_E(γ̇ = 1).
    pub unit_rate_forcing: Vec<V3>,
}

/// The Verlet list and the rule that says when to rebuild it (docs/model.md §6.5).
#[derive(Debug)]
pub struct Neighbours {
    /// The pairs within the list range at the last build.
    pub list: VerletList,
    /// The displacements and strain since that build.
    pub tracker: RebuildTracker,
}

impl Neighbours {
    /// Rebuilds the list at `pos` in box `b` (at `strain`).
    pub fn rebuild(&mut self, b: &crate::lees_edwards::LeesEdwardsBox, pos: &[V3], strain: f64) {
        self.list = build_verlet_list(b, pos, self.list.range);
        self.tracker.reset(strain);
    }
}

/// CG iterations and solves of the step being taken (all its attempts): the factor's
/// refresh rule reads them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTally {
    /// CG iterations.
    pub iterations: u64,
    /// Solves.
    pub solves: u64,
}

/// What the linear solves of a step share.
#[derive(Debug)]
pub struct SolverWork {
    /// The right-hand side of the solve in progress.
    pub rhs: Vec<V3>,
    /// PCG vectors.
    pub cg: CgWorkspace,
    /// The stale factor, when the run uses one and it has been built.
    pub factor: Option<ResistanceFactor>,
    /// The iterations and solves of the step being taken.
    pub tally: StepTally,
}

/// Everything a step writes besides the [`State`]: buffers sized once for the run, the
/// neighbour list, the stale factor, the shear rate of the current step and the
/// measurements. Rebuilt from the state on restore.
#[derive(Debug)]
pub struct Workspace {
    /// The shear rate of the current (or last) step: imposed, or solved under stress control.
    pub rate: f64,
    /// The predictor stage at X₀.
    pub stage0: StageBuffers,
    /// The corrector stage at X'.
    pub stage1: StageBuffers,
    /// Stress control's stage-0 parts.
    pub stress_control: StressControlBuffers,
    /// The unit Brownian forcing (Δt = 1) of the step.
    pub noise_unit: Vec<V3>,
    /// F_B of the current attempt: `noise_unit` / √Δt.
    pub noise: Vec<V3>,
    /// The corrector's F_B: each pair's squeeze noise along its axis at X', minus twice the
    /// turning correction K (docs/model.md §5.2; [`Turning`]).
    pub noise_turned: Vec<V3>,
    /// The turning correction's buffers.
    pub turning: Turning,
    /// Predictor positions X' (unwrapped).
    pub x_pred: Vec<V3>,
    /// Corrector positions X₁ (unwrapped).
    pub x_new: Vec<V3>,
    /// The attempt's non-affine displacement X₁ − X₀ − γ̇ y₀ Δt e_x (for the list tracker).
    pub disp: Vec<V3>,
    /// The bonds of the sample being built.
    pub bonds: Vec<Bond>,
    /// The solver's buffers, its preconditioner and the step's tally.
    pub solver: SolverWork,
    /// The Verlet list and its rebuild rule.
    pub neighbours: Neighbours,
    /// Measurements (wall times, Δt limits, factor builds).
    pub meters: Meters,
}

/// Buffers of the turning correction of the corrector's noise (docs/model.md §5.2).
#[derive(Debug, Default)]
pub struct Turning {
    /// Each stage-0 pair's squeeze noise √(2α) ξ (× √Δt), in pair order.
    pub normals: Vec<f64>,
    /// Each stage-0 pair's probe amplitude √(2α) η, in pair order.
    pub probe_amplitudes: Vec<f64>,
    /// Per pair: a vector as seen by its i (the turned noise's change, then K's load).
    pub per_pair: Vec<V3>,
    /// The probe force G = Σ √(2α) η b.
    pub probe: Vec<V3>,
    /// d = R(X₀)⁻¹ G.
    pub response: Vec<V3>,
    /// K.
    pub correction: Vec<V3>,
}

impl Workspace {
    /// Buffers for a run with parameters `p`, and the Verlet list at state `s`.
    pub fn new(p: &Params, s: &State) -> Workspace {
        let n = s.pos.len();
        let zero = vec![[0.0; 3]; p.unknowns];
        let parts = if p.stress_controlled() {
            zero.clone()
        } else {
            Vec::new()
        };
        let list = build_verlet_list(&s.le_box(s.strain), &s.pos, p.list_range);
        let mut stage0 = StageBuffers::new(p.unknowns);
        // the Brownian limit of pairs about to enter the cutoff (timestep.rs)
        stage0.pairs.track_beyond = p.brownian;
        Workspace {
            rate: p.initial_rate(),
            stage0,
            stage1: StageBuffers::new(p.unknowns),
            stress_control: StressControlBuffers {
                u_springs: parts.clone(),
                u_unit_rate: parts.clone(),
                unit_rate_forcing: parts,
            },
            noise_unit: zero.clone(),
            noise: zero.clone(),
            noise_turned: zero.clone(),
            turning: Turning::default(),
            solver: SolverWork {
                rhs: zero,
                cg: CgWorkspace::default(),
                factor: None,
                tally: StepTally::default(),
            },
            x_pred: vec![[0.0; 3]; n],
            x_new: vec![[0.0; 3]; n],
            disp: vec![[0.0; 3]; n],
            bonds: Vec::new(),
            neighbours: Neighbours {
                list,
                tracker: RebuildTracker::new(n, p.neighbour_skin, p.list_range, s.strain),
            },
            meters: Meters::default(),
        }
    }
}
