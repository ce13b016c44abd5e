//! The state of a run: what a checkpoint holds, and the initial configuration it starts from.

use crate::config::RunConfig;
use crate::error::SimError;
use crate::init::{cubic_box_length_for, random_packing_unless_stopped};
use crate::lees_edwards::LeesEdwardsBox;
use crate::vec3::V3;

/// Counters of a finished (or interrupted) run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected attempts (overlap or list coverage), each followed by a halved Δt.
    pub rejected_steps: u64,
    /// Linear solves.
    pub solves: u64,
    /// CG iterations over all solves.
    pub cg_iterations: u64,
    /// The strain reached.
    pub strain: f64,
    /// Samples handed to the observer.
    pub samples: u64,
}

/// Everything needed to continue a run bit-identically (the `checkpoint.bin` of a run
/// folder, encoded by `pairdrag-io`): positions, the warm start of the solver, counters and
/// the sampling schedule. The Verlet list is rebuilt on restore; results do not depend on
/// when it was built.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Box lengths (d).
    pub lengths: [f64; 3],
    /// Lees–Edwards offset at strain 0 (d; [`State::initial_offset`]).
    pub initial_offset: f64,
    /// Positions, wrapped into the box of `strain`.
    pub positions: Vec<V3>,
    /// Particle radii in d (empty = all 1/2, as in checkpoints before polydispersity).
    pub radii: Vec<f64>,
    /// Solver warm starts: the previous step's unknowns (N or, with shear modes, 2N
    /// entries; see [`WarmStarts::unknowns`]), followed under stress control by the spring-driven and the unit-rate parts.
    pub u_prev: Vec<V3>,
    /// Total strain.
    pub strain: f64,
    /// Time in τ_a.
    pub time: f64,
    /// Accepted steps (keys the noise of the next one).
    pub step: u64,
    /// The run's counters.
    pub stats: RunStats,
    /// Strain of the next sample and the next frame.
    pub next_sample: f64,
    pub next_frame: f64,
    /// Solver work since the last sample (its mean iterations per solve).
    pub iterations_since_sample: u64,
    pub solves_since_sample: u64,
    /// The stale-factor preconditioner (`run.preconditioner`): where its factor was built
    /// (the positions and strain of that step; empty when there is none) and its refresh
    /// state, so that a restored run rebuilds the same factor.
    pub factor: FactorState,
}

/// The solver's warm starts, carried from one accepted step to the next.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WarmStarts {
    /// The previous step's unknowns (N, or 2N with shear modes): the corrector's total, or,
    /// where the deterministic part is solved before Δt (Brownian forces, stress control),
    /// stage 0's deterministic part.
    pub unknowns: Vec<V3>,
    /// Stress control: the previous step's solutions of R U_C = F_C and R U_E = F_E(γ̇ = 1)
    /// (empty under rate control).
    pub springs: Vec<V3>,
    /// Stress control: the previous step's U_E (empty under rate control).
    pub unit_rate: Vec<V3>,
}

/// Where the next sample and frame fall, and the solver work since the last sample (a
/// sample reports its mean iterations per solve).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleSchedule {
    /// Strain at which the next sampling step starts.
    pub next_sample: f64,
    /// Strain at which the next frame is due (on a sampling step).
    pub next_frame: f64,
    /// CG iterations since the last sample.
    pub iterations_since_sample: u64,
    /// Solves since the last sample.
    pub solves_since_sample: u64,
}

/// The state at a step boundary: exactly what a [`Snapshot`] carries.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Box lengths (d).
    pub lengths: [f64; 3],
    /// Lees–Edwards offset Δx₀ at strain 0 (d): 0 for a run from a packing, the source
    /// frame's offset for a run started from another run's state (`system.start_from`).
    pub initial_offset: f64,
    /// Positions, wrapped into the Lees–Edwards box of `strain`.
    pub pos: Vec<V3>,
    /// Particle radii (d).
    pub radii: Vec<f64>,
    /// Total strain γ (sets the Lees–Edwards offset).
    pub strain: f64,
    /// Time in τ_a.
    pub time: f64,
    /// Accepted steps; keys the Brownian deviates.
    pub step: u64,
    /// The run's counters.
    pub stats: RunStats,
    /// The solver's warm starts.
    pub warm: WarmStarts,
    /// The sampling schedule.
    pub schedule: SampleSchedule,
    /// Where the stale factor was built and how it has done since.
    pub factor: FactorState,
}

impl State {
    /// The state before the first step: positions wrapped into the box at strain 0 (offset
    /// `initial_offset`), zero warm starts of `unknowns` entries (and the two stress-control
    /// parts when `stress_controlled`).
    pub fn new(
        lengths: [f64; 3],
        initial_offset: f64,
        pos: Vec<V3>,
        radii: Vec<f64>,
        unknowns: usize,
        stress_controlled: bool,
    ) -> State {
        let b = LeesEdwardsBox {
            lengths,
            offset: initial_offset,
        };
        let pos: Vec<V3> = pos.into_iter().map(|p| b.wrap(p)).collect();
        let zero = vec![[0.0; 3]; unknowns];
        let parts = if stress_controlled {
            zero.clone()
        } else {
            Vec::new()
        };
        State {
            lengths,
            initial_offset,
            pos,
            radii,
            strain: 0.0,
            time: 0.0,
            step: 0,
            stats: RunStats::default(),
            warm: WarmStarts {
                unknowns: zero,
                springs: parts.clone(),
                unit_rate: parts,
            },
            schedule: SampleSchedule::default(),
            factor: FactorState::default(),
        }
    }

    /// The box at strain `strain`: Lees–Edwards offset Δx = (Δx₀ + γ Ly) mod Lx.
    pub fn le_box(&self, strain: f64) -> LeesEdwardsBox {
        LeesEdwardsBox::sheared_from(self.lengths, self.initial_offset, strain)
    }

    /// The box volume Lx Ly Lz.
    pub fn volume(&self) -> f64 {
        self.lengths.iter().product::<f64>()
    }

    /// The state as a checkpoint stores it.
    pub fn snapshot(&self) -> Snapshot {
        let mut u_prev = self.warm.unknowns.clone();
        u_prev.extend_from_slice(&self.warm.springs);
        u_prev.extend_from_slice(&self.warm.unit_rate);
        Snapshot {
            lengths: self.lengths,
            initial_offset: self.initial_offset,
            positions: self.pos.clone(),
            radii: self.radii.clone(),
            u_prev,
            strain: self.strain,
            time: self.time,
            step: self.step,
            stats: self.stats,
            next_sample: self.schedule.next_sample,
            next_frame: self.schedule.next_frame,
            iterations_since_sample: self.schedule.iterations_since_sample,
            solves_since_sample: self.schedule.solves_since_sample,
            factor: self.factor.clone(),
        }
    }

    /// Takes over a snapshot's warm starts, counters and schedule (the box, positions and
    /// radii were given to [`State::new`]; the factor state is the factor policy's, see
    /// [`crate::factor_policy::restore_factor`]). Fails when the warm starts do not fit the
    /// number of unknowns of this config.
    pub fn resume(&mut self, snap: &Snapshot) -> Result<(), SimError> {
        let (m, parts) = (self.warm.unknowns.len(), self.warm.springs.len());
        if snap.u_prev.len() != m + 2 * parts {
            return Err(SimError::NonFinite {
                step: snap.step,
                strain: snap.strain,
                what: "snapshot (warm-start length differs from the number of unknowns)",
            });
        }
        self.warm.unknowns.copy_from_slice(&snap.u_prev[..m]);
        self.warm
            .springs
            .copy_from_slice(&snap.u_prev[m..m + parts]);
        self.warm
            .unit_rate
            .copy_from_slice(&snap.u_prev[m + parts..]);
        self.strain = snap.strain;
        self.time = snap.time;
        self.step = snap.step;
        self.stats = snap.stats;
        self.schedule = SampleSchedule {
            next_sample: snap.next_sample,
            next_frame: snap.next_frame,
            iterations_since_sample: snap.iterations_since_sample,
            solves_since_sample: snap.solves_since_sample,
        };
        Ok(())
    }
}

/// The box lengths, positions and radii (d) a run starts from.
pub type Configuration = ([f64; 3], Vec<V3>, Vec<f64>);

/// Another run's state to start from (`system.start_from`, read by `pairdrag-io`): its box,
/// the Lees–Edwards offset of its frame, and the positions and radii (d).
#[derive(Clone, Debug, PartialEq)]
pub struct StartFrame {
    pub lengths: [f64; 3],
    pub lees_edwards_offset: f64,
    pub positions: Vec<V3>,
    pub radii: Vec<f64>,
}

/// The configuration a run starts from: the CSV file of `system.init` (read as given:
/// resolve relative paths before calling), or a random packing of `[system]`, which ends
/// with [`crate::init::InitError::Stopped`] once `stop` says yes. A `system.start_from`
/// frame is a Parquet file, which this crate does not read: start those runs with
/// [`crate::Simulation::from_frame`].
pub fn initial_configuration(
    cfg: &RunConfig,
    stop: &dyn Fn() -> bool,
) -> Result<Configuration, SimError> {
    if cfg.system.start_from.is_some() {
        return Err(crate::config::ConfigError {
            key: "system.start_from".into(),
            message: "a run's frame is read by the caller and given to Simulation::from_frame"
                .into(),
        }
        .into());
    }
    match (&cfg.system.init, cfg.system.box_lengths) {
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
            Ok((lengths, pos, radii))
        }
        _ => {
            let radii = cfg.system.radii();
            let l = cubic_box_length_for(&radii, cfg.system.phi);
            crate::params::check_box(cfg, [l; 3], &radii)?;
            let seed = crate::rng::hash_words(&[cfg.system.seed, 0x1417]);
            let pos =
                random_packing_unless_stopped(&radii, [l; 3], cfg.system.init_min_gap, seed, stop)?;
            Ok(([l; 3], pos, radii))
        }
    }
}

/// Where the stale Cholesky factor was built and how it has done since ([`crate::factor_policy::refresh_rule`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FactorState {
    /// Positions at the step the factor was built (empty: no factor yet).
    pub positions: Vec<V3>,
    /// Strain at that step (sets the Lees–Edwards offset of its pairs).
    pub strain: f64,
    /// Accepted steps since, and the sum over them of each step's CG iterations per solve.
    pub steps: u64,
    /// Σ w over those steps ([`crate::factor_policy::refresh_rule`]).
    pub iterations_per_solve: f64,
    /// Rebuild before the next step's solves.
    pub due: bool,
}
