//! One simulation: state, the Ball–Melrose mid-point step (physics.md §5.2), adaptive time
//! step (§6.4), step rejection (§6.6) and sampling (§7, §8.2).
//!
//! One step from X₀ at strain γ₀ (positions wrapped at the start of the step):
//! 1. pairs, forcing F_C + F_E and the Brownian forcing F_B (noise keyed by seed, step, i, j)
//!    at X₀; Δt from the limits of §6.4, clipped to land on the next sample boundary;
//! 2. solve R(X₀) U₀ = F_C + F_E + F_B; predictor X' = X₀ + Δt (U₀ + γ̇ y₀ e_x), unwrapped;
//! 3. at X' with the Lees–Edwards offset of γ₀ + γ̇Δt: solve R(X') U' = F_C(X') + F_E(X') + F_B
//!    with the same F_B (pairs that entered the cutoff get drag, no noise);
//! 4. X₁ = X₀ + (Δt/2)(U₀ + U' + γ̇ (y₀ + y') e_x), then wrap.
//!    A gap ≤ h_min at X' or X₁ rejects the step: Δt is halved and the same deviates are
//!    rescaled by the new 1/√Δt (they are a pure function of the step counter).
//!
//! On sampling steps the deterministic and Brownian parts are solved separately at both
//! stages (by linearity): the reported bond forces use deterministic velocities, the
//! deterministic stress is the trapezoid average of the two stages, and the Brownian stress
//! is the half-difference ½[σ(X', U'_B) − σ(X₀, U_B,0)] (§7.2), plus −n kT I.
//!
//! With shear modes the unknowns U are (u, w): 2N vectors, w = ω − Ω∞ (only u moves the
//! particles). Under stress control step 1 also solves R U_C = F_C and R U_E = F_E(γ̇ = 1) at
//! X₀ and takes the rate that gives the target deterministic σxy ([`Simulation`]'s
//! `solve_stress_control`); the whole step then runs at that rate.

use crate::config::RunConfig;
use crate::factor::ResistanceFactor;
use crate::init::{cubic_box_length_for, random_packing, InitError};
use crate::laws::PairLaw;
use crate::lees_edwards::LeesEdwardsBox;
use crate::neighbours::{build_verlet_list, RebuildTracker, VerletList};
use crate::observe::{Bond, BondClass, Frame, Observer, ObserverError, Sample, StressParts};
use crate::resistance::{BackgroundDrag, PairSet, Resistance};
use crate::solve::{pcg, CgWorkspace, Components, Preconditioner, SolveError};
use crate::stress::{lubrication_stress, spring_stress};
use crate::vec3::{add, dot, norm, scale, sub, V3};
use rayon::prelude::*;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("invalid configuration: {0}")]
    Config(#[from] crate::config::ConfigError),
    #[error("initial configuration: {0}")]
    Init(#[from] InitError),
    #[error("step {step} (strain {strain:.6}): core overlap of pair ({i}, {j}), gap {gap:.3e} d, not cured by {halvings} halvings of the time step (last dt {dt:.3e})")]
    Overlap {
        step: u64,
        strain: f64,
        i: u32,
        j: u32,
        gap: f64,
        halvings: u32,
        dt: f64,
    },
    #[error("step {step} (strain {strain:.6}): time step {dt:.3e} fell below run.dt_min (limited by pair ({i}, {j}) at gap {gap:.3e} d)")]
    TimeStepCollapsed {
        step: u64,
        strain: f64,
        dt: f64,
        i: u32,
        j: u32,
        gap: f64,
    },
    #[error("step {step} (strain {strain:.6}), {stage} solve: {source}")]
    Solver {
        step: u64,
        strain: f64,
        stage: &'static str,
        source: SolveError,
    },
    #[error("step {step} (strain {strain:.6}): non-finite {what}")]
    NonFinite {
        step: u64,
        strain: f64,
        what: &'static str,
    },
    #[error("step {step} (strain {strain:.6}): stress control: the rate-independent stress leaves no shear rate for the target (∂σxy/∂γ̇ = {slope:.3e}); no pair carries shear stress")]
    StressControl { step: u64, strain: f64, slope: f64 },
    #[error("step {step}: observer failed: {source}")]
    Observer { step: u64, source: ObserverError },
}

/// Counters of a finished (or interrupted) run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    pub steps: u64,
    pub rejected_steps: u64,
    pub solves: u64,
    pub cg_iterations: u64,
    pub strain: f64,
    pub samples: u64,
}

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

/// Adds the time since `*t` to `slot` and restarts `*t`.
#[inline]
fn lap(t: &mut std::time::Instant, slot: &mut f64) {
    let now = std::time::Instant::now();
    *slot += (now - *t).as_secs_f64();
    *t = now;
}

/// Everything needed to continue a run bit-identically (design.md §5 `checkpoint.bin`):
/// positions, the warm start of the solver, counters and the sampling schedule. The Verlet
/// list is rebuilt on restore; results do not depend on when it was built.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub lengths: [f64; 3],
    pub positions: Vec<V3>,
    /// Particle radii in d (empty = all 1/2, as in checkpoints before polydispersity).
    pub radii: Vec<f64>,
    /// Solver warm starts: the previous step's unknowns (N or, with shear modes, 2N
    /// entries), followed under stress control by the spring-driven and the unit-rate parts.
    pub u_prev: Vec<V3>,
    pub strain: f64,
    pub time: f64,
    pub step: u64,
    pub stats: RunStats,
    pub next_sample: f64,
    pub next_frame: f64,
    pub iterations_since_sample: u64,
    pub solves_since_sample: u64,
    /// The stale-factor preconditioner (`run.preconditioner`): where its factor was built
    /// (the positions and strain of that step; empty when there is none) and its refresh
    /// state, so that a restored run rebuilds the same factor.
    pub factor: FactorState,
}

/// Where the stale Cholesky factor was built and how it has done since
/// ([`Simulation::refresh_rule`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FactorState {
    /// Positions at the step the factor was built (empty: no factor yet).
    pub positions: Vec<V3>,
    pub strain: f64,
    /// Accepted steps since, and the sum over them of each step's CG iterations per solve.
    pub steps: u64,
    pub iterations_per_solve: f64,
    /// Rebuild before the next step's solves.
    pub due: bool,
}

/// Which limit of §6.4 set a time step, and at which pair.
#[derive(Clone, Copy, Debug)]
struct DtChoice {
    dt: f64,
    pair: Option<(u32, u32, f64)>,
    limit: DtLimit,
}

/// Which physics.md §6.4 limit set a step's Δt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DtLimit {
    Gap,
    Spring,
    Brownian,
    Strain,
}

/// How often each §6.4 limit set Δt, and how often the step was clipped to land on a sample
/// boundary, since the simulation was built or restored. Measurement only, like
/// [`StageTimes`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct DtLimitCounts {
    /// 0.1 h/|ḣ| (pair approach).
    pub gap: u64,
    /// 0.1 α/k (coat spring stiffness).
    pub spring: u64,
    /// Brownian diffusion over the gap, α h².
    pub brownian: u64,
    /// The largest strain per step, `run.dt_max_strain`.
    pub strain: u64,
    /// Shortened to land on (or split evenly before) a sample boundary.
    pub boundary: u64,
    /// Steps halved after a rejection (overlap or list coverage).
    pub halved: u64,
    /// Stress control: steps whose solved rate fell below flow.min_rate and ran at it.
    pub rate_floor: u64,
}

impl DtLimitCounts {
    /// The accepted steps counted: each is in exactly one of `gap` … `halved` (`rate_floor`
    /// counts on top of them).
    pub fn accepted_steps(&self) -> u64 {
        self.gap + self.spring + self.brownian + self.strain + self.boundary + self.halved
    }
}

/// Limit by limit, as for [`StageTimes`].
impl std::ops::Add for DtLimitCounts {
    type Output = DtLimitCounts;
    fn add(self, o: DtLimitCounts) -> DtLimitCounts {
        DtLimitCounts {
            gap: self.gap + o.gap,
            spring: self.spring + o.spring,
            brownian: self.brownian + o.brownian,
            strain: self.strain + o.strain,
            boundary: self.boundary + o.boundary,
            halved: self.halved + o.halved,
            rate_floor: self.rate_floor + o.rate_floor,
        }
    }
}

pub struct Simulation {
    cfg: RunConfig,
    law: PairLaw,
    /// The shear rate of the current (or last) step: imposed, or solved under stress control.
    rate: f64,
    /// Stress control: the target σxy (kT/d³).
    stress_target: Option<f64>,
    drag: BackgroundDrag,
    lengths: [f64; 3],
    pos: Vec<V3>,
    radii: Vec<f64>,
    strain: f64,
    time: f64,
    step: u64,
    stats: RunStats,
    u_prev: Vec<V3>,
    /// Stress control: warm starts and stage-0 solutions of R U_C = F_C and R U_E = F_E(γ̇ = 1).
    u_prev_c: Vec<V3>,
    u_prev_e: Vec<V3>,
    u0_c: Vec<V3>,
    u0_e: Vec<V3>,
    fe0: Vec<V3>,
    list: VerletList,
    tracker: RebuildTracker,
    next_sample: f64,
    next_frame: f64,
    // per-step work buffers (sized once)
    st0: PairSet,
    st1: PairSet,
    fc0: Vec<V3>,
    fc1: Vec<V3>,
    fb_unit: Vec<V3>,
    fb: Vec<V3>,
    rhs: Vec<V3>,
    u0: Vec<V3>,
    u1: Vec<V3>,
    u0_b: Vec<V3>,
    u1_b: Vec<V3>,
    x_pred: Vec<V3>,
    x_new: Vec<V3>,
    disp: Vec<V3>,
    bonds: Vec<Bond>,
    /// Drag-graph components of each stage, only without background drag (§6.3).
    comps0: Option<Components>,
    comps1: Option<Components>,
    cg: CgWorkspace,
    iterations_since_sample: u64,
    solves_since_sample: u64,
    /// `run.preconditioner` resolved: use the stale factor.
    use_factor: bool,
    factor: Option<ResistanceFactor>,
    factor_state: FactorState,
    /// CG iterations and solves of the step being taken (all its attempts).
    step_iterations: u64,
    step_solves: u64,
    /// Factors built since the simulation was built or restored (measurement only).
    factorizations: u64,
    times: StageTimes,
    dt_limits: DtLimitCounts,
}

/// Stages of a step, named in solver errors.
const STAGE0: &str = "predictor";
const STAGE1: &str = "corrector";

impl Simulation {
    /// Validates the config and builds the initial state (random packing, or the CSV file of
    /// `system.init`, read as given: resolve relative paths before calling).
    pub fn new(cfg: &RunConfig) -> Result<Simulation, SimError> {
        cfg.validate()?;
        let (lengths, pos, radii) = match (&cfg.system.init, cfg.system.box_lengths) {
            (Some(path), Some(lengths)) => {
                let (pos, radii) =
                    crate::init::read_positions_csv(std::path::Path::new(path), lengths)?;
                if radii.is_some() && cfg.system.size_ratio != 1.0 {
                    return Err(crate::config::ConfigError {
                        key: "system.size_ratio".into(),
                        message: format!(
                            "{path} gives every particle's radius; leave size_ratio at 1 \
                             (it only assigns species to files without a radius column)"
                        ),
                    }
                    .into());
                }
                // a file without a radius column takes the species of [system]
                let radii = radii.unwrap_or_else(|| {
                    crate::config::species_radii(
                        pos.len(),
                        cfg.system.size_ratio,
                        cfg.system.large_fraction,
                    )
                });
                (lengths, pos, radii)
            }
            _ => {
                let radii = cfg.system.radii();
                let l = cubic_box_length_for(&radii, cfg.system.phi);
                check_box(cfg, [l; 3], &radii)?;
                let seed = crate::rng::hash_words(&[cfg.system.seed, 0x1417]);
                let pos = random_packing(&radii, [l; 3], cfg.system.init_min_gap, seed)?;
                ([l; 3], pos, radii)
            }
        };
        Self::from_parts(cfg, lengths, pos, radii)
    }

    /// Starts from given positions of unit-diameter spheres in a box of the given lengths.
    pub fn from_positions(
        cfg: &RunConfig,
        lengths: [f64; 3],
        pos: Vec<V3>,
    ) -> Result<Simulation, SimError> {
        let radii = vec![crate::laws::RADIUS; pos.len()];
        Self::from_parts(cfg, lengths, pos, radii)
    }

    /// Starts from given positions and radii (in d) in a box of the given lengths.
    pub fn from_parts(
        cfg: &RunConfig,
        lengths: [f64; 3],
        pos: Vec<V3>,
        radii: Vec<f64>,
    ) -> Result<Simulation, SimError> {
        cfg.validate()?;
        if radii.len() != pos.len() || radii.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
            return Err(crate::config::ConfigError {
                key: "system".into(),
                message: format!(
                    "{} radii for {} particles: every particle needs a positive radius",
                    radii.len(),
                    pos.len()
                ),
            }
            .into());
        }
        check_box(cfg, lengths, &radii)?;
        let n = pos.len();
        let law = PairLaw::from_model(&cfg.model_for_pairs());
        let b = LeesEdwardsBox::new(lengths);
        let pos: Vec<V3> = pos.into_iter().map(|p| b.wrap(p)).collect();
        let range = list_range(cfg, &radii);
        let list = build_verlet_list(&b, &pos, range);
        let unknowns = if cfg.model.shear_modes { 2 * n } else { n };
        let zero = vec![[0.0; 3]; unknowns];
        let stress_target = cfg.flow.shear_stress;
        let parts = if stress_target.is_some() {
            zero.clone()
        } else {
            Vec::new()
        };
        Ok(Simulation {
            rate: cfg.shear_rate().unwrap_or(0.0),
            stress_target,
            drag: BackgroundDrag::new(&radii, cfg.model.background_drag, cfg.model.shear_modes),
            law,
            lengths,
            pos,
            radii,
            strain: 0.0,
            time: 0.0,
            step: 0,
            stats: RunStats::default(),
            times: StageTimes::default(),
            dt_limits: DtLimitCounts::default(),
            u_prev: zero.clone(),
            u_prev_c: parts.clone(),
            u_prev_e: parts.clone(),
            u0_c: parts.clone(),
            u0_e: parts.clone(),
            fe0: parts,
            tracker: RebuildTracker::new(n, cfg.run.neighbour_skin, range, 0.0),
            list,
            next_sample: 0.0,
            next_frame: 0.0,
            st0: PairSet::default(),
            st1: PairSet::default(),
            fc0: zero.clone(),
            fc1: zero.clone(),
            fb_unit: zero.clone(),
            fb: zero.clone(),
            rhs: zero.clone(),
            u0: zero.clone(),
            u1: zero.clone(),
            u0_b: zero.clone(),
            u1_b: zero.clone(),
            x_pred: vec![[0.0; 3]; n],
            x_new: vec![[0.0; 3]; n],
            disp: vec![[0.0; 3]; n],
            bonds: Vec::new(),
            comps0: None,
            comps1: None,
            cg: CgWorkspace::default(),
            iterations_since_sample: 0,
            solves_since_sample: 0,
            use_factor: uses_factor(cfg, n),
            factor: None,
            factor_state: FactorState::default(),
            step_iterations: 0,
            step_solves: 0,
            factorizations: 0,
            cfg: cfg.clone(),
        })
    }

    /// The state at the current step boundary.
    pub fn snapshot(&self) -> Snapshot {
        let mut u_prev = self.u_prev.clone();
        u_prev.extend_from_slice(&self.u_prev_c);
        u_prev.extend_from_slice(&self.u_prev_e);
        Snapshot {
            lengths: self.lengths,
            positions: self.pos.clone(),
            radii: self.radii.clone(),
            u_prev,
            strain: self.strain,
            time: self.time,
            step: self.step,
            stats: self.stats,
            next_sample: self.next_sample,
            next_frame: self.next_frame,
            iterations_since_sample: self.iterations_since_sample,
            solves_since_sample: self.solves_since_sample,
            factor: self.factor_state.clone(),
        }
    }

    /// Continues from a snapshot taken with the same config.
    pub fn restore(cfg: &RunConfig, snap: Snapshot) -> Result<Simulation, SimError> {
        let radii = if snap.radii.is_empty() {
            vec![crate::laws::RADIUS; snap.positions.len()]
        } else {
            snap.radii
        };
        let mut sim = Self::from_parts(cfg, snap.lengths, snap.positions, radii)?;
        let (m, parts) = (sim.u_prev.len(), sim.u_prev_c.len());
        if snap.u_prev.len() != m + 2 * parts {
            return Err(SimError::NonFinite {
                step: snap.step,
                strain: snap.strain,
                what: "snapshot (warm-start length differs from the number of unknowns)",
            });
        }
        sim.u_prev.copy_from_slice(&snap.u_prev[..m]);
        sim.u_prev_c.copy_from_slice(&snap.u_prev[m..m + parts]);
        sim.u_prev_e.copy_from_slice(&snap.u_prev[m + parts..]);
        sim.strain = snap.strain;
        sim.time = snap.time;
        sim.step = snap.step;
        sim.stats = snap.stats;
        sim.next_sample = snap.next_sample;
        sim.next_frame = snap.next_frame;
        sim.iterations_since_sample = snap.iterations_since_sample;
        sim.solves_since_sample = snap.solves_since_sample;
        // the list must see the images at the snapshot's Lees–Edwards offset
        sim.list = build_verlet_list(&sim.le_box(sim.strain), &sim.pos, sim.list.range);
        sim.tracker.reset(sim.strain);
        // (a factor due for a rebuild is built at the first step instead)
        if sim.use_factor && snap.factor.positions.len() == sim.pos.len() && !snap.factor.due {
            // the pairs within the cutoff, in (i, j) order, do not depend on which complete
            // list found them: this is the factor the interrupted run was using
            let origin = &snap.factor.positions;
            let b = sim.le_box(snap.factor.strain);
            let list = build_verlet_list(&b, origin, sim.list.range);
            let mut pairs = PairSet::default();
            pairs.update(&list, &b, origin, &sim.radii, &sim.law);
            sim.factor = Some(sim.build_factor(&pairs)?);
            sim.factor_state = snap.factor;
        }
        Ok(sim)
    }

    /// The factor of R at `pairs` (with this run's background drag).
    fn build_factor(&mut self, pairs: &PairSet) -> Result<ResistanceFactor, SimError> {
        self.factorizations += 1;
        let op = Resistance {
            pairs,
            drag: &self.drag,
        };
        ResistanceFactor::new(&op).map_err(|e| SimError::Solver {
            step: self.step,
            strain: self.strain,
            stage: STAGE0,
            source: SolveError::Factor(e.to_string()),
        })
    }

    /// Builds the factor at this step's configuration (stage-0 pairs) if there is none or
    /// the refresh rule asked for it.
    fn refresh_factor(&mut self) -> Result<(), SimError> {
        if !self.use_factor || (self.factor.is_some() && !self.factor_state.due) {
            return Ok(());
        }
        let pairs = std::mem::take(&mut self.st0);
        let built = self.build_factor(&pairs);
        self.st0 = pairs;
        self.factor = Some(built?);
        self.factor_state = FactorState {
            positions: self.pos.clone(),
            strain: self.strain,
            steps: 0,
            iterations_per_solve: 0.0,
            due: false,
        };
        Ok(())
    }

    /// After an accepted step whose solves took w CG iterations each on average, s steps and
    /// W = Σ w (this one included) since the factor was built: rebuild when w·s > C + W, i.e.
    /// when this step cost more than the average step since the build, the build's cost C
    /// included. While the iterations grow with the factor's age, that average is smallest
    /// there (the rule of replacement at the minimum mean cost). Per solve, so that sampling
    /// steps (four solves instead of two) and halved attempts do not look staler.
    /// C = [`FACTOR_COST_PER_SOLVE`].
    fn refresh_rule(state: &mut FactorState, w: f64) {
        state.steps += 1;
        state.iterations_per_solve += w;
        state.due = w * state.steps as f64 > FACTOR_COST_PER_SOLVE + state.iterations_per_solve;
    }

    pub fn config(&self) -> &RunConfig {
        &self.cfg
    }
    pub fn law(&self) -> &PairLaw {
        &self.law
    }
    pub fn positions(&self) -> &[V3] {
        &self.pos
    }
    /// Particle radii in d.
    pub fn radii(&self) -> &[f64] {
        &self.radii
    }
    pub fn box_lengths(&self) -> [f64; 3] {
        self.lengths
    }
    pub fn strain(&self) -> f64 {
        self.strain
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Which limit set the time steps (see [`DtLimitCounts`]).
    pub fn dt_limit_counts(&self) -> DtLimitCounts {
        self.dt_limits
    }

    /// Stale factors built since the simulation was built or restored (measurement only).
    pub fn factorizations(&self) -> u64 {
        self.factorizations
    }

    /// Where the wall time went (see [`StageTimes`]).
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    pub fn stats(&self) -> RunStats {
        self.stats
    }
    /// γ̇ τ_a of the last step (the imposed rate, or the solved one under stress control).
    pub fn shear_rate(&self) -> f64 {
        self.rate
    }
    pub fn n_particles(&self) -> usize {
        self.pos.len()
    }
    /// φ = Σ (4/3)π a_k³ / V.
    pub fn volume_fraction(&self) -> f64 {
        crate::init::volume_fraction(&self.radii, self.lengths)
    }

    fn le_box(&self, strain: f64) -> LeesEdwardsBox {
        LeesEdwardsBox::new(self.lengths).with_strain(strain)
    }

    /// Runs to `run.strain`, handing a sample to `observer` every `run.sample_every`.
    pub fn run(&mut self, observer: &mut dyn Observer) -> Result<RunStats, SimError> {
        let end = self.cfg.run.strain;
        self.run_until(end, observer)
    }

    /// Advances to strain `until` (≤ run.strain), sampling on the way.
    pub fn run_until(
        &mut self,
        until: f64,
        observer: &mut dyn Observer,
    ) -> Result<RunStats, SimError> {
        while self.advance(until, observer)?.is_some() {}
        Ok(self.stats)
    }

    /// Takes one step towards strain `until`: `Ok(None)` once there, otherwise whether the
    /// step emitted a sample. The state between two calls is a valid checkpoint.
    pub fn advance(
        &mut self,
        until: f64,
        observer: &mut dyn Observer,
    ) -> Result<Option<bool>, SimError> {
        let every = self.cfg.run.sample_every;
        let tiny = 1e-9 * every;
        if self.strain >= until - tiny {
            self.stats.strain = self.strain;
            return Ok(None);
        }
        let sampling = self.strain >= self.next_sample - tiny;
        let frame =
            sampling && self.cfg.run.frames_every > 0.0 && self.strain >= self.next_frame - tiny;
        let boundary = if sampling {
            self.next_sample + every
        } else {
            self.next_sample
        }
        .min(until);
        self.step(sampling, frame, boundary, observer)?;
        if sampling {
            self.stats.samples += 1;
            self.next_sample = self.stats.samples as f64 * every;
        }
        if frame {
            self.next_frame += self.cfg.run.frames_every;
        }
        self.stats.strain = self.strain;
        Ok(Some(sampling))
    }

    /// The largest Δt allowed by physics.md §6.4 at the stage-0 pairs, with ḣ from the
    /// previous step's velocities.
    fn choose_dt(&self) -> DtChoice {
        let r = &self.cfg.run;
        let rate = self.rate;
        let brownian = self.cfg.model.brownian;
        // ḣ from the previous step's velocities; under stress control from this step's
        // deterministic U_C + γ̇U_E, since the rate can change a lot from step to step
        let u = if self.stress_target.is_some() {
            &self.u0
        } else {
            &self.u_prev
        };
        let min_gap = self.law.min_gap;
        let best = self
            .st0
            .pairs
            .par_iter()
            .with_min_len(1024)
            .map(|p| {
                let h = p.h.max(min_gap);
                let du = sub(u[p.j as usize], u[p.i as usize]);
                let hdot = dot(du, p.n) + rate * p.r * p.n[0] * p.n[1];
                let mut dt = f64::INFINITY;
                let mut limit = DtLimit::Strain;
                if hdot != 0.0 {
                    dt = r.dt_gap_fraction * h / hdot.abs();
                    limit = DtLimit::Gap;
                }
                let k = p.terms.spring.stiffness;
                if k > 0.0 {
                    let d = r.dt_spring_fraction * p.terms.alpha / k;
                    if d < dt {
                        (dt, limit) = (d, DtLimit::Spring);
                    }
                }
                if brownian {
                    let d = r.dt_brownian_fraction * p.terms.alpha_unshifted * h * h;
                    if d < dt {
                        (dt, limit) = (d, DtLimit::Brownian);
                    }
                }
                (dt, p.i, p.j, p.h, limit)
            })
            // min with ties broken by pair order: deterministic
            .reduce(
                || (f64::INFINITY, u32::MAX, u32::MAX, 0.0, DtLimit::Strain),
                |a, b| {
                    if b.0 < a.0 || (b.0 == a.0 && (b.1, b.2) < (a.1, a.2)) {
                        b
                    } else {
                        a
                    }
                },
            );
        let strain_limit = r.dt_max_strain / rate;
        // run.dt_scale multiplies every limit at once (the Δt-independence check); × 1 is exact
        if best.0 < strain_limit {
            DtChoice {
                dt: best.0 * r.dt_scale,
                pair: Some((best.1, best.2, best.3)),
                limit: best.4,
            }
        } else {
            DtChoice {
                dt: strain_limit * r.dt_scale,
                pair: None,
                limit: DtLimit::Strain,
            }
        }
    }

    fn solve_into(
        &mut self,
        stage: &'static str,
        which: Stage,
        rhs_kind: Rhs,
        out: Out,
        warm: bool,
    ) -> Result<(), SimError> {
        let fc = match which {
            Stage::Zero => &self.fc0,
            Stage::One => &self.fc1,
        };
        for (k, r) in self.rhs.iter_mut().enumerate() {
            *r = match rhs_kind {
                Rhs::Deterministic => fc[k],
                Rhs::Brownian => self.fb[k],
                Rhs::Total => add(fc[k], self.fb[k]),
                Rhs::UnitRate => self.fe0[k],
            };
        }
        // warm start: the predictor from the previous step's velocities, the corrector from
        // the predictor's; without background drag cold, so that null modes (rattlers,
        // floppy modes, rotations of finite clusters) carry no velocity (the ζ → 0⁺ limit)
        let mut x = std::mem::take(self.velocity_mut(out));
        if warm && self.drag.is_on() {
            let src = match (which, out) {
                (_, Out::U0C) => &self.u_prev_c,
                (_, Out::U0E) => &self.u_prev_e,
                (Stage::Zero, _) => &self.u_prev,
                (Stage::One, Out::U1) => &self.u0,
                (Stage::One, _) => &self.u0_b,
            };
            x.copy_from_slice(src);
        } else {
            x.iter_mut().for_each(|v| *v = [0.0; 3]);
        }
        let comps = match which {
            Stage::Zero => self.comps0.as_ref(),
            Stage::One => self.comps1.as_ref(),
        };
        let op = Resistance {
            pairs: match which {
                Stage::Zero => &self.st0,
                Stage::One => &self.st1,
            },
            drag: &self.drag,
        };
        let m = match (self.factor.as_mut(), comps) {
            (Some(f), None) => Preconditioner::Factor(f),
            _ => Preconditioner::BlockJacobi { deflate: true },
        };
        let result = pcg(
            &op,
            comps,
            &self.rhs,
            &mut x,
            self.cfg.run.cg_tolerance,
            self.cfg.run.cg_max_iterations,
            &mut self.cg,
            m,
        );
        *self.velocity_mut(out) = x;
        let st = result.map_err(|source| SimError::Solver {
            step: self.step,
            strain: self.strain,
            stage,
            source,
        })?;
        self.stats.solves += 1;
        self.stats.cg_iterations += st.iterations as u64;
        self.step_iterations += st.iterations as u64;
        self.step_solves += 1;
        self.solves_since_sample += 1;
        self.iterations_since_sample += st.iterations as u64;
        Ok(())
    }

    fn velocity_mut(&mut self, out: Out) -> &mut Vec<V3> {
        match out {
            Out::U0 => &mut self.u0,
            Out::U1 => &mut self.u1,
            Out::U0B => &mut self.u0_b,
            Out::U1B => &mut self.u1_b,
            Out::U0C => &mut self.u0_c,
            Out::U0E => &mut self.u0_e,
        }
    }

    fn components_of(&self, which: Stage) -> Option<Components> {
        let pairs = match which {
            Stage::Zero => &self.st0,
            Stage::One => &self.st1,
        };
        (!self.drag.is_on()).then(|| {
            Components::from_pairs(pairs.n_particles(), pairs.pairs.iter().map(|p| (p.i, p.j)))
        })
    }

    fn rebuild_list(&mut self, b: &LeesEdwardsBox) {
        self.list = build_verlet_list(b, &self.pos, self.list.range);
        self.tracker.reset(self.strain);
    }

    /// Stress control (physics at fixed configuration is linear in γ̇): solves
    /// R U_C = F_C (springs) and R U_E = F_E(γ̇ = 1) at X₀, so that the deterministic
    /// velocity is U_C + γ̇ U_E and the deterministic stress σxy(γ̇) = A + γ̇ B with
    /// A = σxy^spring + σxy^lub(U_C, 0) and B = σxy^lub(U_E, 1) > 0 (dissipation). The step's
    /// rate is γ̇ = (σ* − A)/B, floored at flow.min_rate; the Brownian stress is not part of
    /// the target (its stage-0 estimate has zero mean; it is reported separately).
    /// Leaves F_C + γ̇F_E in fc0 and U_C + γ̇U_E in u0.
    fn solve_stress_control(&mut self, target: f64) -> Result<f64, SimError> {
        self.st0.forcing(0.0, true, &mut self.fc0);
        self.st0.forcing(1.0, false, &mut self.fe0);
        self.solve_into(STAGE0, Stage::Zero, Rhs::Deterministic, Out::U0C, true)?;
        self.solve_into(STAGE0, Stage::Zero, Rhs::UnitRate, Out::U0E, true)?;
        let volume = self.lengths.iter().product::<f64>();
        let (n, contact) = (self.pos.len(), self.law.contact_range);
        let pairs = &self.st0.pairs;
        let (c, o) = lubrication_stress(pairs, &self.u0_c, n, 0.0, volume, contact);
        let a = c.xy + o.xy + spring_stress(pairs, volume).xy;
        let (c, o) = lubrication_stress(pairs, &self.u0_e, n, 1.0, volume, contact);
        let slope = c.xy + o.xy;
        if !(slope > 0.0 && slope.is_finite()) {
            return Err(SimError::StressControl {
                step: self.step,
                strain: self.strain,
                slope,
            });
        }
        let mut rate = (target - a) / slope;
        if rate < self.cfg.flow.min_rate {
            rate = self.cfg.flow.min_rate;
            self.dt_limits.rate_floor += 1;
        }
        for k in 0..self.u0.len() {
            self.u0[k] = add(self.u0_c[k], scale(rate, self.u0_e[k]));
            self.fc0[k] = add(self.fc0[k], scale(rate, self.fe0[k]));
        }
        Ok(rate)
    }

    /// Solves a stage: with `split` the deterministic and the Brownian parts apart (the bonds
    /// and the stress split need them; under stress control stage 0's deterministic part is
    /// already solved), otherwise their sum in one solve.
    fn solve_stage(&mut self, which: Stage, split: bool, sampling: bool) -> Result<(), SimError> {
        let (name, out, out_b) = match which {
            Stage::Zero => (STAGE0, Out::U0, Out::U0B),
            Stage::One => (STAGE1, Out::U1, Out::U1B),
        };
        let det_known = matches!(which, Stage::Zero) && self.stress_target.is_some();
        if split || sampling || det_known {
            if !det_known {
                self.solve_into(name, which, Rhs::Deterministic, out, true)?;
            }
            if self.cfg.model.brownian {
                self.solve_into(name, which, Rhs::Brownian, out_b, false)?;
            }
            Ok(())
        } else {
            self.solve_into(name, which, Rhs::Total, out, true)
        }
    }

    /// Total unknown k (velocity, or angular velocity for k ≥ N) at a stage (`split`: solved
    /// in two parts).
    #[inline]
    fn total_velocity(&self, which: Stage, split: bool, k: usize) -> V3 {
        let (u, u_b) = match which {
            Stage::Zero => (&self.u0, &self.u0_b),
            Stage::One => (&self.u1, &self.u1_b),
        };
        if split {
            add(u[k], u_b[k])
        } else {
            u[k]
        }
    }

    /// One accepted step (with as many rejected attempts as needed).
    fn step(
        &mut self,
        sampling: bool,
        frame: bool,
        boundary: f64,
        observer: &mut dyn Observer,
    ) -> Result<(), SimError> {
        let n = self.pos.len();
        let m = self.u0.len();
        let b0 = self.le_box(self.strain);
        let mut t = std::time::Instant::now();
        if self.tracker.needs_rebuild(self.strain) {
            self.rebuild_list(&b0);
        }
        lap(&mut t, &mut self.times.neighbours);
        self.st0
            .update(&self.list, &b0, &self.pos, &self.radii, &self.law);
        if let Some(c) = self.st0.closest.filter(|c| c.gap <= self.law.min_gap) {
            return Err(SimError::Overlap {
                step: self.step,
                strain: self.strain,
                i: c.i,
                j: c.j,
                gap: c.gap,
                halvings: 0,
                dt: 0.0,
            });
        }
        self.comps0 = self.components_of(Stage::Zero);
        lap(&mut t, &mut self.times.pairs);
        self.refresh_factor()?;
        lap(&mut t, &mut self.times.solve);
        if let Some(target) = self.stress_target {
            lap(&mut t, &mut self.times.pairs);
            self.rate = self.solve_stress_control(target)?;
            lap(&mut t, &mut self.times.solve);
        } else {
            self.st0.deterministic_forcing(self.rate, &mut self.fc0);
            lap(&mut t, &mut self.times.pairs);
        }
        let rate = self.rate;
        let brownian = self.cfg.model.brownian;
        if brownian {
            self.st0.brownian_forcing_unit(
                self.cfg.system.seed,
                self.step,
                &self.drag,
                &mut self.fb_unit,
            );
        }
        lap(&mut t, &mut self.times.brownian);
        let choice = self.choose_dt();
        lap(&mut t, &mut self.times.time_step);
        let mut dt = choice.dt;
        let remaining = (boundary - self.strain) / rate;
        let mut lands = false;
        let mut clipped = false;
        if dt >= remaining * (1.0 - 1e-9) {
            clipped = dt > remaining;
            dt = remaining;
            lands = true;
        } else if dt > 0.5 * remaining {
            // split what is left evenly rather than leave a sliver step
            dt = 0.5 * remaining;
            clipped = true;
        }
        let mut list_fresh = false;
        let mut halvings = 0u32;
        // the pair behind the latest rejection, else the one that set Δt
        let mut culprit = choice.pair;
        // deterministic and Brownian parts solved apart: always on sampling steps, and at
        // stage 0 under stress control (its deterministic part is solved for the rate)
        let split0 = brownian && (sampling || self.stress_target.is_some());
        let split1 = brownian && sampling;
        loop {
            // a step clipped short to land on a sample boundary is not a collapse
            if dt < self.cfg.run.dt_min && !(lands && halvings == 0) {
                let (i, j, gap) = culprit.unwrap_or((0, 0, f64::NAN));
                return Err(SimError::TimeStepCollapsed {
                    step: self.step,
                    strain: self.strain,
                    dt,
                    i,
                    j,
                    gap,
                });
            }
            let inv_sqrt_dt = 1.0 / dt.sqrt();
            for (f, fu) in self.fb.iter_mut().zip(&self.fb_unit) {
                *f = if brownian {
                    scale(inv_sqrt_dt, *fu)
                } else {
                    [0.0; 3]
                };
            }
            lap(&mut t, &mut self.times.brownian);
            self.solve_stage(Stage::Zero, split0, sampling)?;
            lap(&mut t, &mut self.times.solve);
            for k in 0..n {
                let p = self.pos[k];
                let v = add(
                    self.total_velocity(Stage::Zero, split0, k),
                    [rate * p[1], 0.0, 0.0],
                );
                self.x_pred[k] = add(p, scale(dt, v));
            }
            let strain1 = if lands {
                boundary
            } else {
                self.strain + rate * dt
            };
            let b1 = self.le_box(strain1);
            lap(&mut t, &mut self.times.integrate);
            self.st1
                .update(&self.list, &b1, &self.x_pred, &self.radii, &self.law);
            let mut overlap = self.st1.closest.filter(|c| c.gap <= self.law.min_gap);
            if overlap.is_none() {
                self.comps1 = self.components_of(Stage::One);
                self.st1.deterministic_forcing(rate, &mut self.fc1);
                lap(&mut t, &mut self.times.pairs);
                self.solve_stage(Stage::One, split1, sampling)?;
                lap(&mut t, &mut self.times.solve);
                for k in 0..n {
                    let u_mean = scale(
                        0.5,
                        add(
                            self.total_velocity(Stage::Zero, split0, k),
                            self.total_velocity(Stage::One, split1, k),
                        ),
                    );
                    let y_mean = 0.5 * (self.pos[k][1] + self.x_pred[k][1]);
                    let d = scale(dt, add(u_mean, [rate * y_mean, 0.0, 0.0]));
                    self.x_new[k] = add(self.pos[k], d);
                    // non-affine displacement (relative to γ̇ y₀ dt) for the list tracker
                    self.disp[k] = sub(d, [rate * dt * self.pos[k][1], 0.0, 0.0]);
                }
                overlap = closest_gap(&self.list, &b1, &self.x_new, &self.radii)
                    .filter(|c| c.gap <= self.law.min_gap);
                // the Verlet list must still hold every pair that can be in range at X' and X1
                let step_max = (0..n)
                    .map(|k| {
                        let pred = sub(
                            sub(self.x_pred[k], self.pos[k]),
                            [rate * dt * self.pos[k][1], 0.0, 0.0],
                        );
                        norm(pred).max(norm(self.disp[k]))
                    })
                    .fold(0.0, f64::max);
                lap(&mut t, &mut self.times.integrate);
                if overlap.is_none() && !self.tracker.covers_step(strain1, step_max) {
                    if !list_fresh && 2.0 * step_max < 0.5 * self.tracker.skin() {
                        // rebuild at X0 and redo the attempt with the same Δt (the pairs at
                        // X0, and so the forcing and stage-0 solutions, are unchanged)
                        self.rebuild_list(&b0);
                        list_fresh = true;
                        lap(&mut t, &mut self.times.neighbours);
                        self.st0
                            .update(&self.list, &b0, &self.pos, &self.radii, &self.law);
                        lap(&mut t, &mut self.times.pairs);
                        continue;
                    }
                    // one step moves particles by more than the skin allows: shorten it
                    halvings += 1;
                    self.stats.rejected_steps += 1;
                    dt *= 0.5;
                    lands = false;
                    continue;
                }
            }
            if let Some(c) = overlap {
                culprit = Some((c.i, c.j, c.gap));
                halvings += 1;
                self.stats.rejected_steps += 1;
                if halvings > self.cfg.run.max_rejections {
                    return Err(SimError::Overlap {
                        step: self.step,
                        strain: self.strain,
                        i: c.i,
                        j: c.j,
                        gap: c.gap,
                        halvings: halvings - 1,
                        dt,
                    });
                }
                dt *= 0.5;
                lands = false;
                continue;
            }
            // accepted
            if sampling {
                self.emit_sample(dt, frame, observer)?;
            }
            t = std::time::Instant::now();
            for k in 0..m {
                self.u_prev[k] = self.total_velocity(Stage::One, split1, k);
            }
            if self.u_prev.iter().flatten().any(|c| !c.is_finite()) {
                return Err(SimError::NonFinite {
                    step: self.step,
                    strain: self.strain,
                    what: "velocity",
                });
            }
            if self.stress_target.is_some() {
                self.u_prev_c.copy_from_slice(&self.u0_c);
                self.u_prev_e.copy_from_slice(&self.u0_e);
            }
            self.tracker.add(&self.disp);
            for k in 0..n {
                self.pos[k] = b1.wrap(self.x_new[k]);
            }
            self.strain = strain1;
            self.time += dt;
            self.step += 1;
            self.stats.steps = self.step;
            if self.factor.is_some() && self.step_solves > 0 {
                let per_solve = self.step_iterations as f64 / self.step_solves as f64;
                Self::refresh_rule(&mut self.factor_state, per_solve);
            }
            (self.step_iterations, self.step_solves) = (0, 0);
            let counts = &mut self.dt_limits;
            match (halvings > 0, clipped, choice.limit) {
                (true, _, _) => counts.halved += 1,
                (false, true, _) => counts.boundary += 1,
                (false, false, DtLimit::Gap) => counts.gap += 1,
                (false, false, DtLimit::Spring) => counts.spring += 1,
                (false, false, DtLimit::Brownian) => counts.brownian += 1,
                (false, false, DtLimit::Strain) => counts.strain += 1,
            }
            lap(&mut t, &mut self.times.integrate);
            return Ok(());
        }
    }

    /// Builds the sample of the step just accepted and hands it to the observer.
    fn emit_sample(
        &mut self,
        dt: f64,
        frame: bool,
        observer: &mut dyn Observer,
    ) -> Result<(), SimError> {
        let start = std::time::Instant::now();
        let volume = self.lengths.iter().product::<f64>();
        let contact = self.law.contact_range;
        let rate = self.rate;
        let n = self.pos.len();
        let (c0, o0) = lubrication_stress(&self.st0.pairs, &self.u0, n, rate, volume, contact);
        let (c1, o1) = lubrication_stress(&self.st1.pairs, &self.u1, n, rate, volume, contact);
        let spring = spring_stress(&self.st0.pairs, volume)
            .plus(&spring_stress(&self.st1.pairs, volume))
            .scaled(0.5);
        let mut brownian = crate::observe::StressTensor::default();
        if self.cfg.model.brownian {
            let (bc0, bo0) =
                lubrication_stress(&self.st0.pairs, &self.u0_b, n, 0.0, volume, contact);
            let (bc1, bo1) =
                lubrication_stress(&self.st1.pairs, &self.u1_b, n, 0.0, volume, contact);
            brownian = bc1
                .plus(&bo1)
                .plus(&bc0.plus(&bo0).scaled(-1.0))
                .scaled(0.5);
            let kinetic = n as f64 / volume;
            brownian.xx -= kinetic;
            brownian.yy -= kinetic;
            brownian.zz -= kinetic;
        }
        let stress = StressParts {
            coat_lubrication: c0.plus(&c1).scaled(0.5),
            outer_lubrication: o0.plus(&o1).scaled(0.5),
            spring,
            brownian,
        };
        if !stress.total().is_finite() {
            return Err(SimError::NonFinite {
                step: self.step,
                strain: self.strain,
                what: "stress",
            });
        }
        self.bonds.clear();
        let u0 = &self.u0;
        self.bonds.extend(self.st0.pairs.iter().map(|p| {
            let f_lub = p.lubrication_force(u0, rate);
            let f_spring = p.terms.spring.force;
            let f = f_lub + f_spring;
            let mut sxy = -p.r * f * p.n[0] * p.n[1];
            let mut n1 = -p.r * f * (p.n[0] * p.n[0] - p.n[1] * p.n[1]);
            let ft = p.tangential_force(u0, n, rate);
            if ft != [0.0; 3] {
                // r sym(n ⊗ f_t): the tangential force on i is f_t
                sxy += 0.5 * p.r * (p.n[0] * ft[1] + p.n[1] * ft[0]);
                n1 += p.r * (p.n[0] * ft[0] - p.n[1] * ft[1]);
            }
            Bond {
                i: p.i,
                j: p.j,
                gap: p.h,
                n: p.n,
                f_lub,
                f_spring,
                in_contact: p.terms.contact,
                class: if f_lub > 0.0 {
                    BondClass::Compression
                } else {
                    BondClass::Extension
                },
                sxy,
                n1,
            }
        }));
        let frame_data = frame.then(|| Frame {
            lees_edwards_offset: self.le_box(self.strain).offset,
            positions: self.pos.clone(),
            velocities: self.u0[..n].to_vec(),
            radii: self.radii.clone(),
        });
        let solver_iterations = if self.solves_since_sample > 0 {
            self.iterations_since_sample as f64 / self.solves_since_sample as f64
        } else {
            0.0
        };
        // Σ ζ_k|u_k|² (+ Σ ζ_r,k|w_k|²); with one ζ for all, ζ Σ|u_k|² as it always was
        let zeta = &self.drag.translational;
        let mut drag_power = if zeta.iter().all(|&z| z == zeta[0]) {
            zeta[0] * self.u0[..n].iter().map(|u| dot(*u, *u)).sum::<f64>()
        } else {
            (0..n)
                .map(|k| zeta[k] * dot(self.u0[k], self.u0[k]))
                .sum::<f64>()
        };
        if !self.drag.rotational.is_empty() {
            drag_power += (0..n)
                .map(|k| self.drag.rotational[k] * dot(self.u0[n + k], self.u0[n + k]))
                .sum::<f64>();
        }
        let sample = Sample {
            index: self.stats.samples,
            strain: self.strain,
            time: self.time,
            dt,
            step: self.step,
            pe: rate,
            stress,
            solver_iterations,
            rejected_steps: self.stats.rejected_steps,
            background_drag_power: drag_power / volume,
            bonds: &self.bonds,
            frame: frame_data.as_ref(),
        };
        let built = std::time::Instant::now();
        let result = observer.sample(&sample);
        self.times.stress += (built - start).as_secs_f64();
        self.times.output += built.elapsed().as_secs_f64();
        result.map_err(|source| SimError::Observer {
            step: self.step,
            source,
        })?;
        self.iterations_since_sample = 0;
        self.solves_since_sample = 0;
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Stage {
    Zero,
    One,
}
#[derive(Clone, Copy)]
enum Rhs {
    Deterministic,
    Brownian,
    Total,
    /// Stress control: F_E at unit rate, stage 0.
    UnitRate,
}
#[derive(Clone, Copy)]
enum Out {
    U0,
    U1,
    U0B,
    U1B,
    U0C,
    U0E,
}

/// The cost of building the stale factor in units of one CG iteration preconditioned by it
/// (two triangular solves and a product R·p) in each of a plain step's two solves, i.e. the
/// build's cost over twice an iteration's. At N = 500 the build over one application of the
/// factor measured 25–39 on melrose2000 states with the other core busy (9.5–15 ms against
/// 0.38 ms) and 58 on a fresh packing (`cargo bench -p pairdrag-core --bench factor`:
/// 10.6 ms against 0.18 ms; an iteration also does R·p, so somewhat less per iteration),
/// i.e. 12–29 here. The mean cost per step is flat near the optimum of the rule: twice this
/// value ran the same Pe 10⁴ window in 2.25–3.06 s against 2.47–2.91 s (27 builds against 43).
const FACTOR_COST_PER_SOLVE: f64 = 15.0;

/// Whether `run.preconditioner` means the stale factor for a run of `n` particles.
pub fn uses_factor(cfg: &RunConfig, n: usize) -> bool {
    use crate::config::{PreconditionerChoice, FACTOR_AUTO_MAX_PARTICLES};
    let applies = !cfg.model.shear_modes && cfg.model.background_drag > 0.0;
    match cfg.run.preconditioner {
        PreconditionerChoice::BlockJacobi => false,
        PreconditionerChoice::Factor => applies,
        PreconditionerChoice::Auto => applies && n <= FACTOR_AUTO_MAX_PARTICLES,
    }
}

/// Verlet-list range: the largest contact distance 2a_max plus cutoff and skin.
pub fn list_range(cfg: &RunConfig, radii: &[f64]) -> f64 {
    let a_max = radii.iter().copied().fold(crate::laws::RADIUS, f64::max);
    2.0 * a_max + cfg.model.cutoff + cfg.run.neighbour_skin
}

/// The box must exceed twice the list range so the minimum image is unique; the error names
/// `system.box` (init file) or `system.n` (generator).
pub fn check_box(
    cfg: &RunConfig,
    lengths: [f64; 3],
    radii: &[f64],
) -> Result<(), crate::config::ConfigError> {
    let need = 2.0 * list_range(cfg, radii);
    let lmin = lengths.iter().copied().fold(f64::INFINITY, f64::min);
    if lmin <= need {
        let key = if cfg.system.init.is_some() {
            "system.box"
        } else {
            "system.n"
        };
        return Err(crate::config::ConfigError {
            key: key.into(),
            message: format!(
                "the box ({lmin:.3} d) must exceed 2(2 a_max + model.cutoff + run.neighbour_skin) = {need:.3} d \
                 so the minimum image is unique; use more particles or a shorter cutoff"
            ),
        });
    }
    Ok(())
}

/// The closest list pair at positions `pos` (ties broken by list order).
fn closest_gap(
    list: &VerletList,
    b: &LeesEdwardsBox,
    pos: &[V3],
    radii: &[f64],
) -> Option<crate::resistance::ClosestPair> {
    (0..list.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|k| {
            let (i, j) = (list.owner[k], list.partners[k]);
            let contact = radii[i as usize] + radii[j as usize];
            let gap = norm(b.minimum_image(sub(pos[j as usize], pos[i as usize]))) - contact;
            (gap, k)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(gap, k)| crate::resistance::ClosestPair {
            i: list.owner[k],
            j: list.partners[k],
            gap,
        })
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
        };
        assert_eq!(limits.accepted_steps(), 21);
        let twice = limits + limits;
        assert_eq!((twice.gap, twice.halved, twice.rate_floor), (2, 12, 14));
        assert_eq!(twice.accepted_steps(), 42);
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

    /// At a fixed configuration the solved rate gives the target deterministic σxy (spring +
    /// lubrication at stage 0) to solver tolerance, and a plain rate-controlled solve at that
    /// rate gives the same stress (linearity in γ̇).
    #[test]
    fn stress_control_reproduces_the_target_at_fixed_configuration() {
        for shear_modes in [false, true] {
            let mut cfg = RunConfig::default();
            cfg.system.n = 80;
            cfg.flow.pe = None;
            cfg.flow.shear_stress = Some(3000.0);
            cfg.model.shear_modes = shear_modes;
            cfg.run.cg_tolerance = 1e-11;
            let mut sim = Simulation::new(&cfg).unwrap();
            // let some structure develop first
            sim.run_until(0.05, &mut ()).unwrap();
            let b0 = sim.le_box(sim.strain);
            sim.st0
                .update(&sim.list, &b0, &sim.pos, &sim.radii, &sim.law);
            sim.comps0 = sim.components_of(Stage::Zero);
            let rate = sim.solve_stress_control(3000.0).unwrap();
            assert!(rate > 1.0, "{rate}");
            let (n, v, c) = (sim.pos.len(), b0.lengths.iter().product::<f64>(), 0.02);
            let sigma = |pairs: &[crate::resistance::ActivePair], u: &[V3]| {
                let (a, b) = lubrication_stress(pairs, u, n, rate, v, c);
                a.xy + b.xy + spring_stress(pairs, v).xy
            };
            let got = sigma(&sim.st0.pairs, &sim.u0);
            assert!((got - 3000.0).abs() < 1e-7 * 3000.0, "σxy = {got}");
            // the same rate imposed directly
            sim.st0.deterministic_forcing(rate, &mut sim.fc0);
            sim.solve_into(STAGE0, Stage::Zero, Rhs::Deterministic, Out::U0, false)
                .unwrap();
            let direct = sigma(&sim.st0.pairs, &sim.u0);
            assert!(
                (direct - 3000.0).abs() < 1e-7 * 3000.0,
                "direct σxy = {direct}"
            );
        }
    }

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
            Simulation::refresh_rule(&mut state, w);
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
        Simulation::refresh_rule(&mut at_mean, 10.0); // 10·3 = 30 = 15 + 15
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
        c.model.background_drag = 0.0;
        assert!(!uses_factor(&c, 500));
        c.model.background_drag = 0.01;
        c.model.shear_modes = true;
        assert!(!uses_factor(&c, 500));
        c.run.preconditioner = PreconditionerChoice::Factor;
        assert_eq!(c.validate().unwrap_err().key, "run.preconditioner");
    }

    /// The default is not written out, so configs (and checkpoints) from before the key
    /// compare equal; a chosen value is.
    #[test]
    fn the_preconditioner_key_is_written_only_when_chosen() {
        let c = RunConfig::default();
        let text = toml::to_string(&c).unwrap();
        assert!(!text.contains("preconditioner"), "{text}");
        let mut f = c.clone();
        f.run.preconditioner = crate::config::PreconditionerChoice::BlockJacobi;
        let text = toml::to_string(&f).unwrap();
        assert!(text.contains("preconditioner = \"block_jacobi\""), "{text}");
        let back: RunConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, f);
    }

    /// run.dt_scale multiplies the chosen step whichever limit binds, and leaves the choice of
    /// the binding limit alone; 1 is the plain controller.
    #[test]
    fn dt_scale_multiplies_every_limit() {
        let mut cfg = RunConfig::default();
        cfg.system.n = 80;
        cfg.flow.pe = Some(1000.0);
        let mut sim = Simulation::new(&cfg).unwrap();
        sim.run_until(0.05, &mut ()).unwrap();
        let plain = sim.choose_dt();
        for scale in [0.5, 2.0] {
            sim.cfg.run.dt_scale = scale;
            let scaled = sim.choose_dt();
            assert_eq!(scaled.dt, plain.dt * scale);
            assert_eq!(scaled.limit, plain.limit);
            assert_eq!(scaled.pair, plain.pair);
        }
        // a strain-limited choice is scaled too
        sim.cfg.run.dt_max_strain = 1e-9;
        sim.cfg.run.dt_scale = 1.0;
        let strain = sim.choose_dt();
        assert_eq!(strain.limit, DtLimit::Strain);
        sim.cfg.run.dt_scale = 0.5;
        assert_eq!(sim.choose_dt().dt, 0.5 * strain.dt);
    }

    /// A step that would need γ̇ ≤ 0 runs at flow.min_rate and is counted.
    #[test]
    fn stress_control_floors_the_rate() {
        let mut cfg = RunConfig::default();
        cfg.system.n = 80;
        cfg.flow.pe = None;
        cfg.flow.shear_stress = Some(1e-9);
        cfg.model.brownian = false;
        let mut sim = Simulation::new(&cfg).unwrap();
        let mut floored = 0;
        for _ in 0..20 {
            sim.advance(1.0, &mut ()).unwrap();
            if sim.shear_rate() == cfg.flow.min_rate {
                floored += 1;
            } else {
                assert!(sim.shear_rate() > cfg.flow.min_rate);
            }
        }
        // the initial springs (gaps from 0.005 d) carry far more than the 1e-9 kT/d³ target:
        // for this seed their σxy is positive, so the rate would be negative
        assert!(floored > 0);
        assert_eq!(sim.dt_limit_counts().rate_floor, floored);
    }

    /// Snapshot → restore continues bit-identically with all three extensions on (the
    /// stress-control warm starts and the radii are part of the snapshot).
    #[test]
    fn restore_is_bit_identical_with_the_extensions() {
        let mut cfg = RunConfig::default();
        cfg.system.n = 60;
        cfg.system.size_ratio = 1.4;
        cfg.flow.pe = None;
        cfg.flow.shear_stress = Some(500.0);
        cfg.model.shear_modes = true;
        let mut a = Simulation::new(&cfg).unwrap();
        a.run_until(0.03, &mut ()).unwrap();
        let snap = a.snapshot();
        a.run_until(0.06, &mut ()).unwrap();
        let mut b = Simulation::restore(&cfg, snap).unwrap();
        b.run_until(0.06, &mut ()).unwrap();
        let bits = |s: &Simulation| -> Vec<u64> {
            s.pos
                .iter()
                .flatten()
                .chain(s.u_prev.iter().flatten())
                .map(|x| x.to_bits())
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a.shear_rate().to_bits(), b.shear_rate().to_bits());
        assert_eq!(a.radii(), b.radii());
    }
}
