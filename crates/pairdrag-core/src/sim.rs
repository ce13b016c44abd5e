//! One simulation as callers use it: [`Simulation`] bundles the resolved [`Params`], the
//! [`State`] a checkpoint holds and the [`Workspace`] of the step, and forwards to the
//! functions that do the work — [`crate::schedule::advance`] (sampling schedule),
//! [`crate::integrate::step`] (the Ball–Melrose mid-point step, docs/model.md §5.2, §6.6),
//! [`crate::timestep`] (§6.4), [`crate::stress_control`], [`crate::factor_policy`] and
//! [`crate::sample`] (§7, §8.2).

use crate::config::RunConfig;
use crate::laws::PairLaw;
use crate::observe::Observer;
use crate::params::{check_radii, Params};
use crate::state::{initial_configuration, StartFrame, State};
use crate::vec3::V3;
use crate::workspace::Workspace;

pub use crate::error::SimError;
pub use crate::measure::StageTimes;
pub use crate::params::uses_factor;
pub use crate::params::{check_box, list_range};
pub use crate::schedule::Advanced;
pub use crate::state::FactorState;
pub use crate::state::{RunStats, Snapshot};
pub use crate::timestep::DtLimitCounts;

/// A run: its parameters, state and workspace, with the config it was built from.
pub struct Simulation {
    cfg: RunConfig,
    params: Params,
    state: State,
    work: Workspace,
}

impl Simulation {
    /// Validates the config and builds the initial state (random packing, or the CSV file of
    /// `system.init`, read as given: resolve relative paths before calling).
    pub fn new(cfg: &RunConfig) -> Result<Simulation, SimError> {
        Self::new_unless_stopped(cfg, &|| false)
    }

    /// [`Simulation::new`] whose random packing ends with
    /// [`crate::init::InitError::Stopped`] once `stop` says yes (a signal during set-up).
    pub fn new_unless_stopped(
        cfg: &RunConfig,
        stop: &dyn Fn() -> bool,
    ) -> Result<Simulation, SimError> {
        cfg.validate()?;
        let (lengths, pos, radii) = initial_configuration(cfg, stop)?;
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
        Self::build(cfg, lengths, 0.0, pos, radii)
    }

    /// Starts at strain 0 from another run's frame (`system.start_from`): its box, positions,
    /// radii and Lees–Edwards offset, which the new run's offset continues from
    /// (Δx = Δx₀ + γ Ly). The warm starts are zero, as for a new packing.
    pub fn from_frame(cfg: &RunConfig, frame: StartFrame) -> Result<Simulation, SimError> {
        let offset = frame.lees_edwards_offset;
        if !(offset.is_finite() && (0.0..frame.lengths[0]).contains(&offset)) {
            return Err(crate::config::ConfigError {
                key: "system.start_from".into(),
                message: format!(
                    "the frame's Lees–Edwards offset {offset} d is not in [0, Lx = {})",
                    frame.lengths[0]
                ),
            }
            .into());
        }
        Self::build(cfg, frame.lengths, offset, frame.positions, frame.radii)
    }

    /// A new run at strain 0 from the given box, its Lees–Edwards offset there, positions
    /// and radii.
    fn build(
        cfg: &RunConfig,
        lengths: [f64; 3],
        initial_offset: f64,
        pos: Vec<V3>,
        radii: Vec<f64>,
    ) -> Result<Simulation, SimError> {
        let (params, state) = Self::checked(cfg, lengths, initial_offset, pos, radii)?;
        let work = Workspace::new(&params, &state);
        Ok(Simulation {
            cfg: cfg.clone(),
            params,
            state,
            work,
        })
    }

    /// The validated parameters and the initial state of a run from the given box, its
    /// Lees–Edwards offset at strain 0, positions and radii.
    fn checked(
        cfg: &RunConfig,
        lengths: [f64; 3],
        initial_offset: f64,
        pos: Vec<V3>,
        radii: Vec<f64>,
    ) -> Result<(Params, State), SimError> {
        cfg.validate()?;
        check_radii(pos.len(), &radii)?;
        check_box(cfg, lengths, &radii)?;
        let params = Params::new(cfg, &radii)?;
        let state = State::new(
            lengths,
            initial_offset,
            pos,
            radii,
            params.unknowns,
            params.stress_controlled(),
        );
        Ok((params, state))
    }

    /// Continues from a snapshot taken with the same config.
    pub fn restore(cfg: &RunConfig, mut snap: Snapshot) -> Result<Simulation, SimError> {
        let positions = std::mem::take(&mut snap.positions);
        let radii = if snap.radii.is_empty() {
            vec![crate::laws::RADIUS; positions.len()]
        } else {
            std::mem::take(&mut snap.radii)
        };
        let (params, mut state) =
            Self::checked(cfg, snap.lengths, snap.initial_offset, positions, radii)?;
        state.resume(&snap)?;
        // the list must see the images at the snapshot's Lees–Edwards offset
        let mut work = Workspace::new(&params, &state);
        crate::factor_policy::restore_factor(&params, &mut state, &mut work, snap.factor)?;
        Ok(Simulation {
            cfg: cfg.clone(),
            params,
            state,
            work,
        })
    }

    /// The state at the current step boundary.
    pub fn snapshot(&self) -> Snapshot {
        self.state.snapshot()
    }

    /// Runs to `run.strain` (`run.time` at Pe = 0), handing a sample to `observer` every
    /// `run.sample_every`.
    pub fn run(&mut self, observer: &mut dyn Observer) -> Result<RunStats, SimError> {
        let end = self.params.schedule.end;
        self.run_until(end, observer)
    }

    /// Advances to `until` on the run's clock (strain; time at Pe = 0), sampling on the way.
    pub fn run_until(
        &mut self,
        until: f64,
        observer: &mut dyn Observer,
    ) -> Result<RunStats, SimError> {
        let (p, s, ws) = self.parts_mut();
        crate::schedule::run_until(p, s, ws, until, observer)
    }

    /// Takes one step towards `until` on the run's clock and says what happened
    /// ([`crate::schedule::advance`]). The state between two calls is a valid checkpoint.
    pub fn advance(
        &mut self,
        until: f64,
        observer: &mut dyn Observer,
    ) -> Result<Advanced, SimError> {
        let (p, s, ws) = self.parts_mut();
        crate::schedule::advance(p, s, ws, until, observer)
    }

    /// The three parts, for calling the step functions directly.
    pub fn parts_mut(&mut self) -> (&Params, &mut State, &mut Workspace) {
        (&self.params, &mut self.state, &mut self.work)
    }

    /// The config the run was built from.
    pub fn config(&self) -> &RunConfig {
        &self.cfg
    }
    /// The resolved parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// The state at the current step boundary.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// The run's pair law.
    pub fn law(&self) -> &PairLaw {
        &self.params.law
    }
    /// Positions (d), wrapped into the box.
    pub fn positions(&self) -> &[V3] {
        &self.state.pos
    }
    /// Particle radii in d.
    pub fn radii(&self) -> &[f64] {
        &self.state.radii
    }
    /// Box lengths (d).
    pub fn box_lengths(&self) -> [f64; 3] {
        self.state.lengths
    }
    /// Total strain.
    pub fn strain(&self) -> f64 {
        self.state.strain
    }
    /// Time in τ_a.
    pub fn time(&self) -> f64 {
        self.state.time
    }
    /// Where the run stands on its clock ([`crate::config::RunConfig::clock`]): the strain,
    /// or the time at Pe = 0.
    pub fn progress(&self) -> f64 {
        self.params.progress(&self.state)
    }
    /// Which limit set the time steps (see [`DtLimitCounts`]).
    pub fn dt_limit_counts(&self) -> DtLimitCounts {
        self.work.meters.dt_limits
    }
    /// Stale factors built since the simulation was built or restored (measurement only).
    pub fn factorizations(&self) -> u64 {
        self.work.meters.factorizations
    }
    /// Where the wall time went (see [`StageTimes`]).
    pub fn stage_times(&self) -> StageTimes {
        self.work.meters.times
    }
    /// The run's counters.
    pub fn stats(&self) -> RunStats {
        self.state.stats
    }
    /// γ̇ τ_a of the last step (the imposed rate, or the solved one under stress control).
    pub fn shear_rate(&self) -> f64 {
        self.work.rate
    }
    /// N.
    pub fn n_particles(&self) -> usize {
        self.state.pos.len()
    }
    /// φ = Σ (4/3)π a_k³ / V.
    pub fn volume_fraction(&self) -> f64 {
        crate::init::volume_fraction(&self.state.radii, self.state.lengths)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            s.state
                .pos
                .iter()
                .flatten()
                .chain(s.state.warm.unknowns.iter().flatten())
                .map(|x| x.to_bits())
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a.shear_rate().to_bits(), b.shear_rate().to_bits());
        assert_eq!(a.radii(), b.radii());
    }

    /// An equilibrium run (Pe = 0, clock in τ_a) restored from a snapshot continues
    /// bit-identically, to the same end time. (Its fresh packing moves fast at first: before
    /// 2026-12-24 an attempt moving a particle by more than a quarter skin was halved only
    /// when the list did not cover it, which depends on when the list was built, and this
    /// run diverged two steps after the restore.)
    #[test]
    fn restore_is_bit_identical_in_an_equilibrium_run() {
        let mut cfg = RunConfig::default();
        cfg.system.n = 32;
        cfg.system.phi = 0.3;
        cfg.flow.pe = Some(0.0);
        cfg.run.time = Some(2e-4);
        cfg.run.sample_every = 5e-5;
        let mut a = Simulation::new(&cfg).unwrap();
        a.run_until(1e-4, &mut ()).unwrap();
        assert_eq!(a.time(), 1e-4);
        let snap = a.snapshot();
        a.run(&mut ()).unwrap();
        let mut b = Simulation::restore(&cfg, snap).unwrap();
        b.run(&mut ()).unwrap();
        let bits = |s: &Simulation| -> Vec<u64> {
            s.state.pos.iter().flatten().map(|x| x.to_bits()).collect()
        };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!((a.time(), b.time(), a.strain()), (2e-4, 2e-4, 0.0));
        assert_eq!(a.stats().steps, b.stats().steps);
    }

    /// A run started from another run's state (`system.start_from`) sees the same pairs:
    /// its first sample's bonds have the gaps, normals and spring forces of the source's
    /// sample at that state bit for bit, its offset continues the source's, and a snapshot of
    /// it keeps the offset. Started with offset 0 instead, spheres overlap across y.
    #[test]
    fn a_run_from_a_frame_continues_the_geometry_of_its_source() {
        /// i, j and the bits of the gap, the normal and the spring force.
        type BondBits = (u32, u32, u64, [u64; 3], u64);
        #[derive(Default)]
        struct Bonds(Vec<Vec<BondBits>>);
        impl Observer for Bonds {
            fn sample(&mut self, s: &crate::Sample) -> Result<(), crate::ObserverError> {
                let key = |b: &crate::Bond| {
                    (
                        b.i,
                        b.j,
                        b.gap.to_bits(),
                        b.n.map(f64::to_bits),
                        b.f_spring.to_bits(),
                    )
                };
                self.0.push(s.bonds.iter().map(key).collect());
                Ok(())
            }
        }
        let mut cfg = RunConfig::default();
        cfg.system.n = 60;
        cfg.system.size_ratio = 1.4;
        cfg.flow.pe = Some(1000.0);
        cfg.run.sample_every = 0.01;
        let mut a = Simulation::new(&cfg).unwrap();
        a.run_until(0.37, &mut ()).unwrap();
        let offset = a.state().le_box(a.strain()).offset;
        assert!(offset > 0.1, "a strain of 0.37 leaves an offset: {offset}");
        let (lengths, positions, radii) =
            (a.box_lengths(), a.positions().to_vec(), a.radii().to_vec());
        let frame = |offset| StartFrame {
            lengths,
            lees_edwards_offset: offset,
            positions: positions.clone(),
            radii: radii.clone(),
        };
        let mut restarted = RunConfig::default();
        restarted.system.seed = 99;
        restarted.flow.pe = Some(3000.0);
        restarted.run.sample_every = 0.01;
        let mut b = Simulation::from_frame(&restarted, frame(offset)).unwrap();
        let mut unshifted = Simulation::from_frame(&restarted, frame(0.0)).unwrap();
        assert_eq!((b.strain(), b.state().le_box(0.0).offset), (0.0, offset));
        let step = |s: &mut Simulation| {
            let mut seen = Bonds::default();
            let until = s.strain() + 0.001;
            assert_eq!(s.advance(until, &mut seen).unwrap(), Advanced::Sampled);
            seen.0.remove(0)
        };
        let (from_a, from_b) = (step(&mut a), step(&mut b));
        assert!(from_a.len() > 60, "{} bonds", from_a.len());
        assert_eq!(from_a, from_b);
        // with offset 0 the images across y belong to another configuration: spheres overlap
        assert!(matches!(
            unshifted.advance(0.001, &mut ()),
            Err(SimError::Overlap { .. })
        ));
        // Δx = Δx₀ + γ Ly, kept by a snapshot
        let restored = Simulation::restore(&restarted, b.snapshot()).unwrap();
        let want = (offset + b.strain() * b.box_lengths()[1]).rem_euclid(b.box_lengths()[0]);
        assert_eq!(restored.state().le_box(b.strain()).offset, want);
        assert_eq!(restored.state().initial_offset, offset);
        // an offset outside [0, Lx) is not a frame's
        let e = Simulation::from_frame(&restarted, frame(-1.0))
            .err()
            .unwrap();
        assert!(e.to_string().contains("system.start_from"), "{e}");
    }

    /// `advance` says what it did: a sampling step first (strain 0 is a sample boundary),
    /// plain steps in between, each sample as the observer sees it, and `Reached` (no
    /// step, state unchanged) once at the strain asked for.
    #[test]
    fn advance_reports_each_outcome() {
        struct Count(u64);
        impl Observer for Count {
            fn sample(&mut self, _: &crate::Sample) -> Result<(), crate::ObserverError> {
                self.0 += 1;
                Ok(())
            }
        }
        let mut cfg = RunConfig::default();
        cfg.system.n = 60;
        cfg.run.sample_every = 0.01;
        let mut sim = Simulation::new(&cfg).unwrap();
        let mut seen = Count(0);
        let mut outcomes = Vec::new();
        loop {
            let before = sim.stats();
            let a = sim.advance(0.03, &mut seen).unwrap();
            let after = sim.stats();
            match a {
                Advanced::Reached => {
                    assert_eq!(before.steps, after.steps);
                    break;
                }
                Advanced::Sampled => assert_eq!(after.samples, before.samples + 1),
                Advanced::Stepped => assert_eq!(after.samples, before.samples),
            }
            assert_eq!(after.steps, before.steps + 1);
            outcomes.push(a);
        }
        assert_eq!(outcomes[0], Advanced::Sampled);
        let sampled = outcomes.iter().filter(|a| **a == Advanced::Sampled).count();
        assert_eq!(sampled as u64, seen.0);
        assert_eq!(sampled, 3, "samples at strain 0, 0.01, 0.02");
        assert!(outcomes.contains(&Advanced::Stepped));
        assert!((sim.strain() - 0.03).abs() < 1e-12);
        assert_eq!(sim.advance(0.03, &mut seen).unwrap(), Advanced::Reached);
    }
}
