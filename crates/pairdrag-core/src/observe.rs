//! The per-sample observer interface (ARCHITECTURE.md): the simulation pushes a [`Sample`] to an
//! [`Observer`] at every sample boundary. Writers, online accumulators and progress reporters are
//! observers; the solver knows nothing of files.

/// Error an observer may return; it stops the run and is reported with the run's context.
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// Symmetric stress tensor in kT/d³ (tension positive), or V·σ when used per bond.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StressTensor {
    pub xx: f64,
    pub yy: f64,
    pub zz: f64,
    pub xy: f64,
    pub xz: f64,
    pub yz: f64,
}

impl StressTensor {
    /// Adds the symmetrised dyad `s · sym(a ⊗ b)`.
    #[inline]
    pub fn add_dyad(&mut self, s: f64, a: [f64; 3], b: [f64; 3]) {
        self.xx += s * a[0] * b[0];
        self.yy += s * a[1] * b[1];
        self.zz += s * a[2] * b[2];
        self.xy += 0.5 * s * (a[0] * b[1] + a[1] * b[0]);
        self.xz += 0.5 * s * (a[0] * b[2] + a[2] * b[0]);
        self.yz += 0.5 * s * (a[1] * b[2] + a[2] * b[1]);
    }
    pub fn scaled(&self, s: f64) -> StressTensor {
        StressTensor {
            xx: self.xx * s,
            yy: self.yy * s,
            zz: self.zz * s,
            xy: self.xy * s,
            xz: self.xz * s,
            yz: self.yz * s,
        }
    }
    pub fn plus(&self, o: &StressTensor) -> StressTensor {
        StressTensor {
            xx: self.xx + o.xx,
            yy: self.yy + o.yy,
            zz: self.zz + o.zz,
            xy: self.xy + o.xy,
            xz: self.xz + o.xz,
            yz: self.yz + o.yz,
        }
    }
    /// N₁ = σxx − σyy.
    pub fn n1(&self) -> f64 {
        self.xx - self.yy
    }
    /// N₂ = σyy − σzz.
    pub fn n2(&self) -> f64 {
        self.yy - self.zz
    }
    pub fn components(&self) -> [f64; 6] {
        [self.xx, self.yy, self.zz, self.xy, self.xz, self.yz]
    }
    pub fn is_finite(&self) -> bool {
        self.components().iter().all(|c| c.is_finite())
    }
}

/// The particle stress split by origin (docs/model.md §7.3), each in kT/d³.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StressParts {
    /// Lubrication of pairs whose coats touch (h < 2δ), deterministic velocities.
    pub coat_lubrication: StressTensor,
    /// Lubrication of pairs with 2δ ≤ h < h_c, deterministic velocities.
    pub outer_lubrication: StressTensor,
    /// Conservative coat (or hard-sphere) springs.
    pub spring: StressTensor,
    /// Mid-point Brownian stress (docs/model.md §7.2) plus the kinetic term −n kT I.
    pub brownian: StressTensor,
}

impl StressParts {
    pub fn total(&self) -> StressTensor {
        self.coat_lubrication
            .plus(&self.outer_lubrication)
            .plus(&self.spring)
            .plus(&self.brownian)
    }
}

/// Compression: the pair approaches, (v_j − v_i)·n < 0, so lubrication pushes it apart.
/// Extension: the pair separates and lubrication pulls it together (docs/model.md §7.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BondClass {
    Compression,
    Extension,
}

impl BondClass {
    pub fn as_str(self) -> &'static str {
        match self {
            BondClass::Compression => "compression",
            BondClass::Extension => "extension",
        }
    }
}

/// One pair inside the drag cutoff at the start of a sampled step, with forces from the
/// deterministic velocities (docs/model.md §8.2). Normal forces are positive when they push the
/// pair apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bond {
    pub i: u32,
    pub j: u32,
    /// Surface gap h = r − (a_i + a_j), in d.
    pub gap: f64,
    /// Unit vector from i to j (minimum image).
    pub n: [f64; 3],
    /// Lubrication normal force α(h)·(v_i − v_j)·n, kT/d.
    pub f_lub: f64,
    /// Spring normal force F_c(h) ≥ 0, kT/d.
    pub f_spring: f64,
    /// Coats touch: h < 2δ (hard-sphere law: h below the spring range).
    pub in_contact: bool,
    pub class: BondClass,
    /// This bond's contribution to V·σxy = −r f n_x n_y (f = f_lub + f_spring), plus
    /// r·sym(n ⊗ f_t)_xy of the tangential lubrication force f_t on i with shear modes.
    pub sxy: f64,
    /// This bond's contribution to V·(σxx − σyy) = −r f (n_x² − n_y²) (+ the tangential
    /// part r(n_x f_t,x − n_y f_t,y) with shear modes).
    pub n1: f64,
}

impl Bond {
    pub fn f_total(&self) -> f64 {
        self.f_lub + self.f_spring
    }
}

/// Particle positions (wrapped into the box), non-affine velocities u = v − γ̇ y e_x and
/// radii (in d; 0.5 for the monodisperse default).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    pub lees_edwards_offset: f64,
    pub positions: Vec<[f64; 3]>,
    pub velocities: Vec<[f64; 3]>,
    pub radii: Vec<f64>,
}

/// Everything handed out at one sample boundary.
#[derive(Clone, Debug)]
pub struct Sample<'a> {
    /// 0, 1, 2, … in order of emission.
    pub index: u64,
    /// Accumulated strain γ̇ t at the start of the sampled step.
    pub strain: f64,
    /// Time in τ_a.
    pub time: f64,
    /// Where the run stands on its clock: `strain`, or `time` in an equilibrium run
    /// (`flow.pe = 0`, [`crate::config::RunConfig::clock`]).
    pub progress: f64,
    /// Time step of the sampled step, τ_a.
    pub dt: f64,
    /// Accepted steps so far.
    pub step: u64,
    /// The shear rate γ̇ τ_a of the sampled step (= Pe in the primary convention; the
    /// realised rate under stress control).
    pub pe: f64,
    /// Trapezoid average over the two stages of the sampled step (docs/model.md §7.1).
    pub stress: StressParts,
    /// Mean CG iterations per solve since the previous sample.
    pub solver_iterations: f64,
    /// Rejected steps so far (cumulative).
    pub rejected_steps: u64,
    /// Power per volume dissipated by the background drag, ζ Σ|u_i|²/V (deterministic
    /// velocities at the step start), in kT/(d³τ_a); compare with σxy·γ̇ (docs/model.md §4).
    pub background_drag_power: f64,
    pub bonds: &'a [Bond],
    /// Present every `frames_every` strain units.
    pub frame: Option<&'a Frame>,
}

impl Sample<'_> {
    /// σxy/Pe: the paper's "viscosity" (docs/model.md §1); NaN at Pe = 0, where it is
    /// undefined (an equilibrium run reports the stress itself).
    pub fn viscosity(&self) -> f64 {
        self.over_pe(self.stress.total().xy)
    }
    /// N₁/Pe (NaN at Pe = 0).
    pub fn n1_over_pe(&self) -> f64 {
        self.over_pe(self.stress.total().n1())
    }
    /// N₂/Pe (NaN at Pe = 0).
    pub fn n2_over_pe(&self) -> f64 {
        self.over_pe(self.stress.total().n2())
    }
    /// x/Pe, NaN at Pe = 0.
    pub fn over_pe(&self, x: f64) -> f64 {
        if self.pe == 0.0 {
            f64::NAN
        } else {
            x / self.pe
        }
    }
}

/// Receives samples. Returning an error stops the run.
pub trait Observer {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError>;
}

impl Observer for () {
    fn sample(&mut self, _s: &Sample) -> Result<(), ObserverError> {
        Ok(())
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        (**self).sample(s)
    }
}

impl<O: Observer + ?Sized> Observer for Box<O> {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        (**self).sample(s)
    }
}

/// Hands every sample to each observer in turn.
impl<O: Observer> Observer for Vec<O> {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        self.iter_mut().try_for_each(|o| o.sample(s))
    }
}
