//! The resolved, immutable parameters of a run: what the step needs from the config, with
//! the pair law and the background drag built once.

use crate::config::{Clock, ConfigError, RunConfig};
use crate::laws::PairLaw;
use crate::resistance::BackgroundDrag;

/// How the flow is driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Flow {
    /// Rate control: the imposed γ̇ τ_a.
    Rate(f64),
    /// Stress control: each step solves the rate that gives the target deterministic σxy
    /// (kT/d³), floored at `min_rate` ([`crate::stress_control`]).
    Stress {
        /// σ*, `flow.shear_stress`.
        target: f64,
        /// `flow.min_rate`.
        min_rate: f64,
    },
}

/// The limits of docs/model.md §6.4 and the rejection rule of §6.6 (`[run]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DtParams {
    /// The largest strain per step, `run.dt_max_strain`.
    pub max_strain: f64,
    /// c_g h/|ḣ|: `run.dt_gap_fraction`.
    pub gap_fraction: f64,
    /// c_s α/k: `run.dt_spring_fraction`.
    pub spring_fraction: f64,
    /// c_B of the pair limit c_B A L²: `run.dt_brownian_fraction`.
    pub brownian_fraction: f64,
    /// ζ s²/2 of a particle without pairs: `run.dt_one_body_fraction`.
    pub one_body_fraction: f64,
    /// ζ s²/2 of every particle: `run.dt_free_fraction`.
    pub free_fraction: f64,
    /// The gap below which the pair limit's length stops shrinking: `run.dt_brownian_gap_floor`.
    pub brownian_gap_floor: f64,
    /// Multiplies every limit at once (the Δt-independence check), `run.dt_scale`.
    pub scale: f64,
    /// Below this Δt the run fails, `run.dt_min`.
    pub min: f64,
    /// Halvings allowed for an overlap, `run.max_rejections`.
    pub max_rejections: u32,
}

/// The PCG stopping rule (`run.cg_tolerance`, `run.cg_max_iterations`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverParams {
    /// Relative residual to reach.
    pub tolerance: f64,
    /// Iterations before the solve fails.
    pub max_iterations: u32,
}

/// Where the run ends and how often it samples, on the run's clock (strain, or τ_a at
/// Pe = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduleParams {
    /// Strain, or time at Pe = 0 ([`RunConfig::clock`]).
    pub clock: Clock,
    /// `run.strain` (`run.time` at Pe = 0).
    pub end: f64,
    /// `run.sample_every`.
    pub sample_every: f64,
    /// `run.frames_every` (0: no frames).
    pub frames_every: f64,
}

/// Everything the step reads and never changes, resolved from a [`RunConfig`] and the
/// particle radii: the pair law, the background drag, the flow, the Brownian switch and
/// seed, the run-control values and whether the stale factor preconditions the solves.
pub struct Params {
    /// The pair law of `[model]` (with `hs_spring_k_per_pe` resolved).
    pub law: PairLaw,
    /// The one-body drag ζ of every particle (docs/model.md §6.3).
    pub drag: BackgroundDrag,
    /// Rate or stress control.
    pub flow: Flow,
    /// Brownian forces on (`model.brownian`).
    pub brownian: bool,
    /// The noise seed, `system.seed` (deviates keyed by seed, step, i, j).
    pub seed: u64,
    /// Unknowns of a solve: N, or 2N with shear modes (u, w).
    pub unknowns: usize,
    /// `run.preconditioner` resolved for this N: use the stale factor.
    pub use_factor: bool,
    /// The Verlet-list range, 2a_max + cutoff + skin ([`list_range`]).
    pub list_range: f64,
    /// The Verlet skin, `run.neighbour_skin`.
    pub neighbour_skin: f64,
    /// The time-step limits and the rejection rule.
    pub dt: DtParams,
    /// The PCG stopping rule.
    pub solver: SolverParams,
    /// The end of the run and its sampling intervals.
    pub schedule: ScheduleParams,
}

impl Params {
    /// Resolves `cfg` for particles of the given radii (validate the config first); fails only
    /// where [`RunConfig::model_for_pairs`] does.
    pub fn new(cfg: &RunConfig, radii: &[f64]) -> Result<Params, ConfigError> {
        let n = radii.len();
        let r = &cfg.run;
        let flow = match cfg.flow.shear_stress {
            Some(target) => Flow::Stress {
                target,
                min_rate: cfg.flow.min_rate,
            },
            None => Flow::Rate(cfg.shear_rate().unwrap_or(0.0)),
        };
        Ok(Params {
            law: PairLaw::from_model(&cfg.model_for_pairs()?),
            drag: BackgroundDrag::new(
                radii,
                cfg.model.background_drag.get(),
                cfg.model.shear_modes,
            ),
            flow,
            brownian: cfg.model.brownian,
            seed: cfg.system.seed,
            unknowns: if cfg.model.shear_modes { 2 * n } else { n },
            use_factor: uses_factor(cfg, n),
            list_range: list_range(cfg, radii),
            neighbour_skin: r.neighbour_skin,
            dt: DtParams {
                max_strain: r.dt_max_strain,
                gap_fraction: r.dt_gap_fraction,
                spring_fraction: r.dt_spring_fraction,
                brownian_fraction: r.dt_brownian_fraction,
                one_body_fraction: r.dt_one_body_fraction,
                free_fraction: r.dt_free_fraction,
                brownian_gap_floor: r.dt_brownian_gap_floor,
                scale: r.dt_scale,
                min: r.dt_min,
                max_rejections: r.max_rejections,
            },
            solver: SolverParams {
                tolerance: r.cg_tolerance,
                max_iterations: r.cg_max_iterations,
            },
            schedule: ScheduleParams {
                clock: cfg.clock(),
                end: cfg.run_length(),
                sample_every: r.sample_every,
                frames_every: r.frames_every,
            },
        })
    }

    /// Where the run stands on its clock: the strain, or the time at Pe = 0.
    pub fn progress(&self, s: &crate::state::State) -> f64 {
        match self.schedule.clock {
            Clock::Strain => s.strain,
            Clock::Time => s.time,
        }
    }

    /// Stress control on?
    pub fn stress_controlled(&self) -> bool {
        matches!(self.flow, Flow::Stress { .. })
    }

    /// The rate before any step: the imposed one, 0 under stress control (solved per step).
    pub fn initial_rate(&self) -> f64 {
        match self.flow {
            Flow::Rate(rate) => rate,
            Flow::Stress { .. } => 0.0,
        }
    }
}

/// Verlet-list range: the largest contact distance 2a_max plus cutoff and skin.
pub fn list_range(cfg: &RunConfig, radii: &[f64]) -> f64 {
    let a_max = radii.iter().copied().fold(crate::laws::RADIUS, f64::max);
    2.0 * a_max + cfg.model.cutoff.get() + cfg.run.neighbour_skin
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

/// Every particle needs a positive radius, one per position.
pub fn check_radii(n: usize, radii: &[f64]) -> Result<(), crate::config::ConfigError> {
    if radii.len() != n || radii.iter().any(|a| !(a.is_finite() && *a > 0.0)) {
        return Err(crate::config::ConfigError {
            key: "system".into(),
            message: format!(
                "{} radii for {} particles: every particle needs a positive radius",
                radii.len(),
                n
            ),
        });
    }
    Ok(())
}

/// Whether `run.preconditioner` means the stale factor for a run of `n` particles.
pub fn uses_factor(cfg: &RunConfig, n: usize) -> bool {
    use crate::config::{PreconditionerChoice, FACTOR_AUTO_MAX_PARTICLES};
    let applies = !cfg.model.shear_modes && cfg.model.background_drag.get() > 0.0;
    match cfg.run.preconditioner {
        PreconditionerChoice::BlockJacobi => false,
        PreconditionerChoice::Factor => applies,
        PreconditionerChoice::Auto => applies && n <= FACTOR_AUTO_MAX_PARTICLES,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let back: crate::config::Recorded = toml::from_str(&text).unwrap();
        assert_eq!(back.0, f);
    }

    /// Rate control keeps the imposed rate; stress control starts at 0 and carries the
    /// target and the floor.
    #[test]
    fn the_flow_is_resolved_from_the_config() {
        let mut c = RunConfig::default();
        let radii = vec![0.5; 10];
        let p = Params::new(&c, &radii).unwrap();
        assert_eq!(p.flow, Flow::Rate(c.shear_rate().unwrap()));
        assert_eq!(p.initial_rate(), c.shear_rate().unwrap());
        assert_eq!(p.unknowns, 10);
        c.flow.pe = None;
        c.flow.shear_stress = Some(200.0);
        c.model.shear_modes = true;
        let p = Params::new(&c, &radii).unwrap();
        assert!(p.stress_controlled());
        assert_eq!(
            p.flow,
            Flow::Stress {
                target: 200.0,
                min_rate: c.flow.min_rate
            }
        );
        assert_eq!(p.initial_rate(), 0.0);
        assert_eq!(p.unknowns, 20);
    }
}
