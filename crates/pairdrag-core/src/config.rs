//! The run configuration (docs/config.md): TOML sections `[system]`, `[flow]`, `[model]`, `[run]`,
//! `[output]`. Unknown keys are rejected; every field has a default equal to docs/model.md's
//! default, documented on the field. [`RunConfig::validate`] checks ranges and names the key.
//! All lengths are in particle diameters d, times in τ_a = 6πηa³/kT, forces in kT/d.

use serde::{Deserialize, Serialize};

/// Random close packing: the generator refuses φ at or above this.
pub const PHI_RCP: f64 = 0.64;

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    pub system: SystemConfig,
    pub flow: FlowConfig,
    pub model: ModelConfig,
    pub run: RunControl,
    pub output: OutputConfig,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SystemConfig {
    /// Number of spheres (default 200). Ignored when `init` is given (the file decides).
    pub n: usize,
    /// Volume fraction φ = Σ_k π d_k³/(6V) (default 0.54); sets the cubic box for the
    /// generator.
    pub phi: f64,
    /// Master seed of the run (default 1): packing and Brownian noise derive from it.
    pub seed: u64,
    /// Optional `x,y,z` CSV of initial centres (in d); requires `box`. Relative paths are
    /// resolved against the config file's folder.
    pub init: Option<String>,
    /// Box lengths [Lx, Ly, Lz] in d, required with `init`.
    #[serde(rename = "box")]
    pub box_lengths: Option<[f64; 3]>,
    /// The generator packs spheres of diameter 1 + init_min_gap so every initial gap is at
    /// least this (default 0.005 d; keeps the first coat forces moderate).
    pub init_min_gap: f64,
    /// Bidisperse suspensions: diameter of the large spheres over that of the small ones,
    /// which set the length unit d (default 1 = monodisperse; at most 10).
    pub size_ratio: f64,
    /// Number fraction of large spheres (default 0.5; used when size_ratio ≠ 1). Particles
    /// 0 … n_large − 1 are the large ones, n_large = round(large_fraction · n).
    pub large_fraction: f64,
}

impl SystemConfig {
    /// Radii (in d) of the generator's n particles: see [`species_radii`].
    pub fn radii(&self) -> Vec<f64> {
        species_radii(self.n, self.size_ratio, self.large_fraction)
    }
}

/// Radii of a bidisperse set: the first round(large_fraction·n) particles have radius
/// size_ratio/2, the rest 1/2 (in d). size_ratio = 1 gives n equal radii 1/2.
pub fn species_radii(n: usize, size_ratio: f64, large_fraction: f64) -> Vec<f64> {
    let n_large = if size_ratio == 1.0 {
        0
    } else {
        (large_fraction * n as f64).round() as usize
    };
    (0..n)
        .map(|k| if k < n_large { 0.5 * size_ratio } else { 0.5 })
        .collect()
}

impl Default for SystemConfig {
    fn default() -> Self {
        SystemConfig {
            n: 200,
            phi: 0.54,
            seed: 1,
            init: None,
            box_lengths: None,
            init_min_gap: 0.005,
            size_ratio: 1.0,
            large_fraction: 0.5,
        }
    }
}

/// Which a³/d³ and prefactor the user's Pe refers to (docs/model.md §1.2).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PeConvention {
    /// Pe = 6πηa³γ̇/kT (primary; γ̇τ_a = Pe).
    #[serde(rename = "6pi_eta_a3")]
    SixPiEtaA3,
    /// Pe' = ηa³γ̇/kT = Pe/(6π).
    EtaA3,
    /// Pe'' = ηd³γ̇/kT = 8 Pe/(6π).
    EtaD3,
}

impl PeConvention {
    /// Converts a Péclet number in this convention into the primary one (= γ̇ τ_a).
    pub fn to_primary(self, pe: f64) -> f64 {
        use std::f64::consts::PI;
        match self {
            PeConvention::SixPiEtaA3 => pe,
            PeConvention::EtaA3 => 6.0 * PI * pe,
            PeConvention::EtaD3 => 6.0 * PI * pe / 8.0,
        }
    }
    pub fn describe(self) -> &'static str {
        match self {
            PeConvention::SixPiEtaA3 => "Pe = 6 pi eta a^3 gammadot / kT (a = d/2)",
            PeConvention::EtaA3 => "Pe = eta a^3 gammadot / kT (a = d/2)",
            PeConvention::EtaD3 => "Pe = eta d^3 gammadot / kT",
        }
    }
}

/// Péclet number of a rate-controlled run that names neither `pe` nor `shear_stress`.
pub const DEFAULT_PE: f64 = 1000.0;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FlowConfig {
    /// Péclet number of the imposed simple shear (rate control), in `pe_convention`
    /// (default 1000 when `shear_stress` is not given either). A key left out of the TOML
    /// file is `None` here, so that giving both `pe` and `shear_stress` is an error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pe: Option<f64>,
    /// Convention of `pe` (default "6pi_eta_a3"; also "eta_a3", "eta_d3").
    pub pe_convention: PeConvention,
    /// Stress control: the imposed shear stress σxy in kT/d³ (default: none, rate control).
    /// Each step solves for the shear rate that gives this deterministic (hydrodynamic +
    /// spring) σxy at the step's start configuration (see `stress_control.rs`). The realised rate γ̇τ_a
    /// plays Pe, so σxy/γ̇ is the viscosity in the units of a rate-controlled σxy/Pe.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_stress: Option<f64>,
    /// Stress control: floor of the solved rate, in 1/τ_a (default 1e-3). A step whose
    /// springs alone carry more than the target stress would need γ̇ ≤ 0; it runs at this
    /// floor instead (counted in summary.json `dt_limits.rate_floor`) [ASSUMED].
    pub min_rate: f64,
}

impl Default for FlowConfig {
    fn default() -> Self {
        FlowConfig {
            pe: Some(DEFAULT_PE),
            pe_convention: PeConvention::SixPiEtaA3,
            shear_stress: None,
            min_rate: 1e-3,
        }
    }
}

impl FlowConfig {
    /// The rate-control Péclet number as written (`None` under stress control).
    pub fn rate_pe(&self) -> Option<f64> {
        match (self.pe, self.shear_stress) {
            (Some(pe), _) => Some(pe),
            (None, None) => Some(DEFAULT_PE),
            (None, Some(_)) => None,
        }
    }
    /// Stress-controlled (`shear_stress` given)?
    pub fn stress_controlled(&self) -> bool {
        self.shear_stress.is_some()
    }
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// Coat-modified squeeze lubrication + coat spring (docs/model.md §2.2, §3.2).
    Coated,
    /// Regularised Reynolds + short stiff spring (docs/model.md §2.5, the control run).
    HardSphere,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CoatLubricationKind {
    /// Reynolds–Darcy thin-gap integral (docs/model.md §2.2), tabulated at start-up.
    Darcy,
    /// α_R(h)[1 + A((2δ − h)/h)^q], A = multiplicative_a (δ/d_p)².
    Multiplicative,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SpringKind {
    /// F = k 2δ[(2δ/h)^p − 1]/p (p → 0: k 2δ ln(2δ/h)); docs/model.md §3.2.
    Power,
    /// F = k (2δ − h): Hookean with a hard core (overlap → step rejection).
    Hookean,
    /// Winkler thin elastic layer F = π R* k (2δ − h)²/(2δ) (k plays the modulus E_c).
    Winkler,
    /// Alexander–de Gennes brush (Derjaguin): F ∝ 7x^(−5/4) + 5x^(7/4) − 12, x = h/2δ,
    /// normalised so F(δ) = k·2δ as for the power law.
    AlexanderDeGennes,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// "coated" (default) or "hard_sphere".
    pub law: LawKind,
    /// Coat thickness δ (default 0.01 d) [SEED]; coats touch at h = 2δ.
    pub coat_thickness: f64,
    /// Coat pore (Brinkman) length d_p (default 0.0005 d) [SEED].
    pub pore_size: f64,
    /// "darcy" (default) or "multiplicative" coat lubrication [ASSUMED].
    pub coat_lubrication: CoatLubricationKind,
    /// Compression exponent m of κ(H) = d_p²[(H/2δ)^m + κ₀] (default 2) [ASSUMED].
    pub permeability_m: f64,
    /// Permeability floor κ₀ (default 1e-3) [ASSUMED; checked by the calibration of
    /// docs/model.md §3.3 step 4 and kept: 1e-2 and 0.1 leave γ̇τ_c at Pe 10⁴ unchanged].
    pub permeability_floor: f64,
    /// Prefactor c of A = c (δ/d_p)² for the multiplicative form (default 0.01) [ASSUMED].
    pub multiplicative_a: f64,
    /// Exponent q of the multiplicative form (default 2) [ASSUMED].
    pub multiplicative_q: f64,
    /// Coat spring law (default "power") [ASSUMED].
    pub spring_law: SpringKind,
    /// Spring constant k_c (default 6.6e4 kT/d², calibrated by docs/model.md §3.3 so that γ̇τ_c
    /// first reaches 1 at Pe 200: results/reports/calibration/REPORT.md; docs/model.md's starting
    /// value was 1e5) [ASSUMED, calibrated].
    pub spring_k: f64,
    /// Spring exponent p (default 1) [ASSUMED; checked by the calibration of docs/model.md §3.3
    /// step 4 and kept: p = 3 and 5 move the onset above Pe 200 at every allowed k_c].
    pub spring_p: f64,
    /// Pair drag acts for gaps h < cutoff (default 0.25 d = LF_DEM's 0.5 a) [ASSUMED].
    pub cutoff: f64,
    /// Shift α by α(h_c) so that it vanishes continuously at the cutoff (default true; false
    /// leaves a jump in R there, docs/model.md §2.4) [ASSUMED].
    pub cutoff_shift: bool,
    /// One-body drag relative to the affine flow, as a fraction of Stokes drag 6πηa
    /// (default 0.01; 0 switches it off and uses the zero-mode projection) [ASSUMED].
    pub background_drag: f64,
    /// Pairwise Brownian forces on/off (default true).
    pub brownian: bool,
    /// Tangential (shear) lubrication modes, docs/model.md §2.3 (default false): sliding with
    /// the frame-invariant lever arms, and pumping; angular velocities become unknowns (6N
    /// system). Needs background_drag > 0 (it removes the rotational zero modes).
    pub shear_modes: bool,
    /// With shear modes: include the pumping (relative rolling) mode (default true).
    pub pumping_mode: bool,
    /// Hard-sphere law: Reynolds regularisation ε in 1/(h + ε) (default 5e-4 d = 1e-3 a).
    pub regularisation: f64,
    /// Add the (9/40) ln(a/h) next-order squeeze term to Reynolds (default false).
    pub reynolds_log_term: bool,
    /// Numerical inner guard h_min: gaps at or below it count as core overlap (default 1e-7 d).
    pub min_gap: f64,
    /// Hard-sphere law: range of the short repulsive spring (default 0.01 d).
    pub hs_spring_range: f64,
    /// Hard-sphere law: stiffness of the short spring F = k (range − h) (default 1e6 kT/d²).
    pub hs_spring_k: f64,
    /// Hard-sphere law, rate control: when given, the spring stiffness is
    /// k = hs_spring_k_per_pe · Pe (Pe = γ̇τ_a, docs/model.md §1.2) instead of `hs_spring_k`, so
    /// the largest spring force k · range grows with the shear forces and the compression
    /// (range − h)/range of a loaded contact does not depend on Pe: the hard-sphere limit at
    /// every Pe. A fixed k is overrun at high Pe (k = 10⁷ fails at Pe 10⁴, docs/model.md
    /// §3.2). Unset by default.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hs_spring_k_per_pe: Option<f64>,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            law: LawKind::Coated,
            coat_thickness: 0.01,
            pore_size: 0.0005,
            coat_lubrication: CoatLubricationKind::Darcy,
            permeability_m: 2.0,
            permeability_floor: 1e-3,
            multiplicative_a: 0.01,
            multiplicative_q: 2.0,
            spring_law: SpringKind::Power,
            spring_k: 6.6e4,
            spring_p: 1.0,
            cutoff: 0.25,
            cutoff_shift: true,
            background_drag: 0.01,
            brownian: true,
            shear_modes: false,
            pumping_mode: true,
            regularisation: 5e-4,
            reynolds_log_term: false,
            min_gap: 1e-7,
            hs_spring_range: 0.01,
            hs_spring_k: 1e6,
            hs_spring_k_per_pe: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RunControl {
    /// Total strain γ̇t to simulate (default 5: a short run; production runs per docs/model.md
    /// §9.1 set 60 with warmup 10, as `campaigns/melrose2000.toml` does).
    pub strain: f64,
    /// Strain before the production window of summary.json (default 1).
    pub warmup_strain: f64,
    /// Strain between samples (stress row + bonds) (default 0.01).
    pub sample_every: f64,
    /// Strain between position frames (default 0.5; 0 = no frames).
    pub frames_every: f64,
    /// Largest strain per step Δγ_max (default 1e-3) (docs/model.md §6.4).
    pub dt_max_strain: f64,
    /// Δt ≤ this × min h/|ḣ| (default 0.1).
    pub dt_gap_fraction: f64,
    /// Δt ≤ this × min τ_c = α/k over compressed bonds (default 0.1).
    pub dt_spring_fraction: f64,
    /// Brownian runs: Δt ≤ this × min α h²/kT (default 0.005).
    pub dt_brownian_fraction: f64,
    /// Multiplies all four limits above at once (default 1): 0.5 and 2 are the Δt-halved and
    /// Δt-doubled runs of the Δt-independence check (docs/model.md §9.2 item 11,
    /// `campaigns/dt-check.toml`).
    pub dt_scale: f64,
    /// Hard floor of the time step in τ_a (default 1e-12): below it the run fails.
    pub dt_min: f64,
    /// Halvings of one step before the run fails (default 30).
    pub max_rejections: u32,
    /// CG stops at ‖r‖ ≤ tol ‖b‖ (default 1e-6; docs/model.md §6.3 names 1e-8: 1e-6 needs 41 %
    /// fewer iterations and leaves the production averages unchanged, see docs/model.md
    /// §6.3 and `tests/physics.rs`).
    pub cg_tolerance: f64,
    /// CG iteration limit per solve (default 20000).
    pub cg_max_iterations: u32,
    /// The CG preconditioner (default "auto"): "block_jacobi" (inverse 3×3 diagonal blocks
    /// with the uniform translations deflated), "factor" (a sparse Cholesky factor of R at
    /// an earlier step, refreshed when its solves slow down; squeeze mode with background
    /// drag only) or "auto" (the factor where it applies and N ≤ 500, else block Jacobi).
    /// See ARCHITECTURE.md "Stale Cholesky factor as preconditioner". Written out only when not
    /// "auto", so run folders from before this key still resume from their checkpoints.
    #[serde(skip_serializing_if = "PreconditionerChoice::is_auto")]
    pub preconditioner: PreconditionerChoice,
    /// Verlet skin (default 0.1 d).
    pub neighbour_skin: f64,
}

impl Default for RunControl {
    fn default() -> Self {
        RunControl {
            strain: 5.0,
            warmup_strain: 1.0,
            sample_every: 0.01,
            frames_every: 0.5,
            dt_max_strain: 1e-3,
            dt_gap_fraction: 0.1,
            dt_spring_fraction: 0.1,
            dt_brownian_fraction: 0.005,
            dt_scale: 1.0,
            dt_min: 1e-12,
            max_rejections: 30,
            cg_tolerance: 1e-6,
            cg_max_iterations: 20000,
            preconditioner: PreconditionerChoice::Auto,
            neighbour_skin: 0.1,
        }
    }
}

/// `run.preconditioner` (see [`RunControl::preconditioner`]).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PreconditionerChoice {
    #[default]
    Auto,
    BlockJacobi,
    Factor,
}

/// "auto" uses the factor up to this many particles. Measured from fresh packings at Pe 1000
/// (`scripts/bench-run.sh`, 1 thread): N = 500 10.1 → 7.7 s per strain unit, but N = 1000
/// 30.4 → 36.9 and N = 2000 79.1 → 127.5, because the factor's fill, and so the cost of
/// building and applying it, grows faster than N (ARCHITECTURE.md "Stale Cholesky
/// factor as preconditioner").
pub const FACTOR_AUTO_MAX_PARTICLES: usize = 500;

impl PreconditionerChoice {
    pub fn is_auto(&self) -> bool {
        *self == PreconditionerChoice::Auto
    }
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Compression {
    Zstd,
    None,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Write stress.parquet (default true).
    pub stress: bool,
    /// Write bonds.parquet (default true).
    pub bonds: bool,
    /// Write frames.parquet (default true).
    pub frames: bool,
    /// Parquet compression: "zstd" (default) or "none".
    pub compression: Compression,
    /// Rows per Parquet row group for bonds and frames (default 65536); bounds memory.
    pub row_group_rows: usize,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            stress: true,
            bonds: true,
            frames: true,
            compression: Compression::Zstd,
            row_group_rows: 65536,
        }
    }
}

/// A bad value, with the dotted key it belongs to.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{key}: {message}")]
pub struct ConfigError {
    pub key: String,
    pub message: String,
}

fn bad(key: &str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.to_string(),
        message: message.into(),
    }
}

/// Checks `lo < v < hi` style ranges and finiteness, naming the key.
fn check_range(key: &str, v: f64, lo: f64, lo_open: bool, hi: f64) -> Result<(), ConfigError> {
    let above = if lo_open { v > lo } else { v >= lo };
    if !v.is_finite() || !above || v > hi {
        let lb = if lo_open { "(" } else { "[" };
        return Err(bad(
            key,
            format!("{v} is outside the allowed range {lb}{lo}, {hi}]"),
        ));
    }
    Ok(())
}

impl RunConfig {
    /// Parses TOML text; unknown keys and wrong types are errors that name the key.
    pub fn from_toml(text: &str) -> Result<RunConfig, ConfigError> {
        toml::from_str::<RunConfig>(text).map_err(|e| {
            let msg = e.message().to_string();
            ConfigError {
                key: "config".into(),
                message: msg,
            }
        })
    }

    /// The imposed shear rate γ̇ in 1/τ_a (= Pe in the primary convention); `None` under
    /// stress control, where each step solves for it.
    pub fn shear_rate(&self) -> Option<f64> {
        self.flow
            .rate_pe()
            .map(|pe| self.flow.pe_convention.to_primary(pe))
    }

    /// The model the pair law is built from: [`ModelConfig::hs_spring_k_per_pe`], when given,
    /// resolved against the shear rate, hs_spring_k = hs_spring_k_per_pe · Pe; otherwise the
    /// model as given.
    pub fn model_for_pairs(&self) -> ModelConfig {
        let mut m = self.model.clone();
        if let (Some(per_pe), Some(rate)) = (m.hs_spring_k_per_pe, self.shear_rate()) {
            m.hs_spring_k = per_pe * rate;
        }
        m
    }

    /// This config with every default written out (`flow.pe` = 1000 when neither `pe` nor
    /// `shear_stress` was given): what run.json records.
    pub fn resolved(&self) -> RunConfig {
        let mut c = self.clone();
        if c.flow.shear_stress.is_none() {
            c.flow.pe = c.flow.rate_pe();
        }
        c
    }

    /// Range checks; the first failure is returned with its key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.system;
        let m = &self.model;
        let r = &self.run;
        if s.init.is_none() {
            if s.n < 2 {
                return Err(bad(
                    "system.n",
                    format!("{} is below the minimum of 2", s.n),
                ));
            }
            if !(s.phi > 0.0 && s.phi < PHI_RCP) {
                return Err(bad(
                    "system.phi",
                    format!(
                        "{} must lie in (0, {PHI_RCP}) (random close packing) for the packing generator",
                        s.phi
                    ),
                ));
            }
            if s.box_lengths.is_some() {
                return Err(bad("system.box", "only allowed together with system.init"));
            }
        } else {
            let Some(b) = s.box_lengths else {
                return Err(bad(
                    "system.box",
                    "required with system.init: [Lx, Ly, Lz] in d",
                ));
            };
            if b.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
                return Err(bad(
                    "system.box",
                    format!("{b:?}: lengths must be positive"),
                ));
            }
        }
        check_range("system.init_min_gap", s.init_min_gap, 0.0, false, 0.1)?;
        check_range("system.size_ratio", s.size_ratio, 1.0, false, 10.0)?;
        check_range("system.large_fraction", s.large_fraction, 0.0, false, 1.0)?;
        match (self.flow.pe, self.flow.shear_stress) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "flow.shear_stress",
                    "give flow.pe (rate control) or flow.shear_stress (stress control), not both",
                ))
            }
            (Some(pe), None) if !(pe.is_finite() && pe > 0.0) => {
                return Err(bad(
                    "flow.pe",
                    format!("{pe} must be a positive number (rate-controlled shear)"),
                ))
            }
            (None, Some(s)) if !(s.is_finite() && s > 0.0) => {
                return Err(bad(
                    "flow.shear_stress",
                    format!("{s} must be a positive number (σxy in kT/d³)"),
                ))
            }
            _ => {}
        }
        check_range("flow.min_rate", self.flow.min_rate, 0.0, true, 1e6)?;
        check_range("model.coat_thickness", m.coat_thickness, 0.0, true, 0.2)?;
        check_range("model.pore_size", m.pore_size, 0.0, true, 1.0)?;
        check_range("model.permeability_m", m.permeability_m, 0.0, false, 10.0)?;
        check_range(
            "model.permeability_floor",
            m.permeability_floor,
            0.0,
            false,
            1.0,
        )?;
        check_range(
            "model.multiplicative_a",
            m.multiplicative_a,
            0.0,
            false,
            1e6,
        )?;
        check_range(
            "model.multiplicative_q",
            m.multiplicative_q,
            0.0,
            true,
            10.0,
        )?;
        check_range("model.spring_k", m.spring_k, 0.0, false, 1e12)?;
        check_range("model.spring_p", m.spring_p, 0.0, false, 10.0)?;
        check_range("model.cutoff", m.cutoff, 0.0, true, 2.0)?;
        check_range(
            "model.background_drag",
            m.background_drag,
            0.0,
            false,
            100.0,
        )?;
        check_range("model.regularisation", m.regularisation, 0.0, false, 0.1)?;
        check_range("model.min_gap", m.min_gap, 0.0, true, 1e-3)?;
        check_range("model.hs_spring_range", m.hs_spring_range, 0.0, true, 0.5)?;
        check_range("model.hs_spring_k", m.hs_spring_k, 0.0, false, 1e12)?;
        if let Some(per_pe) = m.hs_spring_k_per_pe {
            check_range("model.hs_spring_k_per_pe", per_pe, 0.0, false, 1e12)?;
            if self.flow.stress_controlled() {
                return Err(bad(
                    "model.hs_spring_k_per_pe",
                    "needs rate control (flow.pe): under flow.shear_stress the rate is not \
                     known in advance; give model.hs_spring_k instead",
                ));
            }
            let k = self.model_for_pairs().hs_spring_k;
            if k > 1e12 {
                return Err(bad(
                    "model.hs_spring_k_per_pe",
                    format!("{per_pe} × Pe = {k} kT/d² is above the limit of 1e12"),
                ));
            }
        }
        let contact_range = match m.law {
            LawKind::Coated => 2.0 * m.coat_thickness,
            LawKind::HardSphere => m.hs_spring_range,
        };
        if contact_range >= m.cutoff {
            let key = match m.law {
                LawKind::Coated => "model.coat_thickness",
                LawKind::HardSphere => "model.hs_spring_range",
            };
            return Err(bad(
                key,
                format!(
                    "the spring range {contact_range} d must be below model.cutoff = {} d, so every \
                     spring pair also carries drag (docs/model.md §2.4)",
                    m.cutoff
                ),
            ));
        }
        if m.shear_modes && m.background_drag == 0.0 {
            return Err(bad(
                "model.shear_modes",
                "shear modes need model.background_drag > 0: without it the rotations of \
                 isolated particles and clusters are zero modes of the 6N resistance",
            ));
        }
        check_range("run.strain", r.strain, 0.0, true, 1e7)?;
        check_range("run.warmup_strain", r.warmup_strain, 0.0, false, 1e7)?;
        if r.warmup_strain >= r.strain {
            return Err(bad(
                "run.warmup_strain",
                format!(
                    "{} must be below run.strain = {}",
                    r.warmup_strain, r.strain
                ),
            ));
        }
        check_range("run.sample_every", r.sample_every, 0.0, true, r.strain)?;
        check_range("run.frames_every", r.frames_every, 0.0, false, 1e7)?;
        check_range("run.dt_max_strain", r.dt_max_strain, 0.0, true, 0.1)?;
        check_range("run.dt_gap_fraction", r.dt_gap_fraction, 0.0, true, 1.0)?;
        check_range(
            "run.dt_spring_fraction",
            r.dt_spring_fraction,
            0.0,
            true,
            2.0,
        )?;
        check_range(
            "run.dt_brownian_fraction",
            r.dt_brownian_fraction,
            0.0,
            true,
            1.0,
        )?;
        check_range("run.dt_scale", r.dt_scale, 0.0, true, 10.0)?;
        check_range("run.dt_min", r.dt_min, 0.0, true, 1.0)?;
        if r.max_rejections == 0 || r.max_rejections > 60 {
            return Err(bad(
                "run.max_rejections",
                format!("{} must be in [1, 60]", r.max_rejections),
            ));
        }
        check_range("run.cg_tolerance", r.cg_tolerance, 0.0, true, 1e-2)?;
        if r.cg_max_iterations == 0 {
            return Err(bad("run.cg_max_iterations", "must be at least 1"));
        }
        if r.preconditioner == PreconditionerChoice::Factor
            && (m.shear_modes || m.background_drag == 0.0)
        {
            return Err(bad(
                "run.preconditioner",
                "\"factor\" needs squeeze mode only (model.shear_modes = false) and \
                 model.background_drag > 0 (R positive definite); use \"auto\" or \
                 \"block_jacobi\"",
            ));
        }
        check_range("run.neighbour_skin", r.neighbour_skin, 0.0, true, 1.0)?;
        if self.output.row_group_rows < 1024 {
            return Err(bad("output.row_group_rows", "must be at least 1024"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_toml_gives_documented_defaults() {
        let c = RunConfig::from_toml("").unwrap();
        assert_eq!(c, RunConfig::default());
        assert_eq!(c.model.coat_thickness, 0.01);
        assert_eq!(c.model.pore_size, 0.0005);
        assert_eq!(c.model.cutoff, 0.25);
        assert_eq!(c.model.spring_k, 6.6e4); // calibrated: tests/calibration_defaults.rs
        c.validate().unwrap();
    }

    #[test]
    fn unknown_key_is_named() {
        let e = RunConfig::from_toml("[system]\nphii = 0.5\n").unwrap_err();
        assert!(e.message.contains("phii"), "{e}");
    }

    #[test]
    fn range_errors_name_the_key() {
        let mut c = RunConfig::default();
        c.system.phi = 0.65;
        assert_eq!(c.validate().unwrap_err().key, "system.phi");
        let mut c = RunConfig::default();
        c.flow.pe = Some(-1.0);
        assert_eq!(c.validate().unwrap_err().key, "flow.pe");
        let mut c = RunConfig::default();
        c.flow.shear_stress = Some(100.0);
        assert_eq!(c.validate().unwrap_err().key, "flow.shear_stress");
        c.flow.pe = None;
        c.validate().unwrap();
        c.flow.shear_stress = Some(-3.0);
        assert_eq!(c.validate().unwrap_err().key, "flow.shear_stress");
        let mut c = RunConfig::default();
        c.system.n = 1;
        assert_eq!(c.validate().unwrap_err().key, "system.n");
        let mut c = RunConfig::default();
        c.model.coat_thickness = 0.2;
        assert_eq!(c.validate().unwrap_err().key, "model.coat_thickness");
        let mut c = RunConfig::default();
        c.run.dt_scale = 0.0;
        assert_eq!(c.validate().unwrap_err().key, "run.dt_scale");
    }

    /// k = hs_spring_k_per_pe · Pe in the primary convention (Pe = γ̇τ_a): 1e5 · 1e4 = 1e9
    /// at Pe 10⁴; with Pe given in the "eta_a3" convention the primary rate is 6π times the
    /// number; unset, hs_spring_k is used as given.
    #[test]
    fn hs_spring_k_per_pe_scales_the_spring_with_the_rate() {
        let text =
            "[flow]\npe = 10000.0\n[model]\nlaw = \"hard_sphere\"\nhs_spring_k_per_pe = 1e5\n";
        let c = RunConfig::from_toml(text).unwrap();
        c.validate().unwrap();
        assert_eq!(c.model_for_pairs().hs_spring_k, 1e9);
        assert_eq!(
            c.model.hs_spring_k, 1e6,
            "the given value stays in the config"
        );
        let mut eta = c.clone();
        eta.flow.pe_convention = PeConvention::EtaA3;
        eta.flow.pe = Some(100.0);
        let k = eta.model_for_pairs().hs_spring_k;
        assert!(
            (k - 1e5 * 6.0 * std::f64::consts::PI * 100.0).abs() < 1e-3,
            "{k}"
        );
        let plain = RunConfig::default();
        assert_eq!(plain.model_for_pairs(), plain.model);
        // refused: not positive, above the stiffness limit once scaled, under stress control
        let mut bad = c.clone();
        bad.model.hs_spring_k_per_pe = Some(-1.0);
        assert_eq!(bad.validate().unwrap_err().key, "model.hs_spring_k_per_pe");
        bad.model.hs_spring_k_per_pe = Some(1e9);
        assert_eq!(bad.validate().unwrap_err().key, "model.hs_spring_k_per_pe");
        let mut stress = c.clone();
        stress.flow.pe = None;
        stress.flow.shear_stress = Some(100.0);
        let e = stress.validate().unwrap_err();
        assert_eq!(e.key, "model.hs_spring_k_per_pe");
        assert!(e.message.contains("rate control"), "{e}");
        // unset: not written out, so earlier run.json files read back unchanged
        let text = toml::to_string(&RunConfig::default()).unwrap();
        assert!(text.contains("hs_spring_k ="), "{text}");
        assert!(!text.contains("hs_spring_k_per_pe"), "{text}");
    }

    #[test]
    fn invalid_combinations_of_the_extensions_name_the_key() {
        let mut c = RunConfig::default();
        c.model.shear_modes = true;
        c.validate().unwrap();
        c.model.background_drag = 0.0;
        assert_eq!(c.validate().unwrap_err().key, "model.shear_modes");
        let mut c = RunConfig::default();
        c.system.size_ratio = 0.8;
        assert_eq!(c.validate().unwrap_err().key, "system.size_ratio");
        let mut c = RunConfig::default();
        c.system.large_fraction = 1.5;
        assert_eq!(c.validate().unwrap_err().key, "system.large_fraction");
        let mut c = RunConfig::default();
        c.flow.pe = None;
        c.flow.shear_stress = Some(10.0);
        c.flow.min_rate = 0.0;
        assert_eq!(c.validate().unwrap_err().key, "flow.min_rate");
        // TOML: pe and shear_stress together are refused; shear_stress alone is stress control
        let e = RunConfig::from_toml("[flow]\npe = 10.0\nshear_stress = 5.0\n")
            .unwrap()
            .validate()
            .unwrap_err();
        assert_eq!(e.key, "flow.shear_stress");
        let c = RunConfig::from_toml("[flow]\nshear_stress = 5.0\n").unwrap();
        c.validate().unwrap();
        assert_eq!((c.shear_rate(), c.flow.stress_controlled()), (None, true));
        // an empty [flow] is rate control at the default Pe, written out by resolved()
        let c = RunConfig::from_toml("").unwrap();
        assert_eq!(c.shear_rate(), Some(DEFAULT_PE));
        assert_eq!(c.resolved().flow.pe, Some(DEFAULT_PE));
    }

    #[test]
    fn species_radii_assign_the_large_spheres_first() {
        assert_eq!(species_radii(5, 1.4, 0.4), vec![0.7, 0.7, 0.5, 0.5, 0.5]);
        assert_eq!(species_radii(3, 1.0, 0.5), vec![0.5; 3]);
    }

    #[test]
    fn pe_conventions_convert_to_primary() {
        let pi = std::f64::consts::PI;
        assert_eq!(PeConvention::SixPiEtaA3.to_primary(100.0), 100.0);
        assert!((PeConvention::EtaA3.to_primary(1.0) - 6.0 * pi).abs() < 1e-12);
        assert!((PeConvention::EtaD3.to_primary(8.0) - 6.0 * pi).abs() < 1e-12);
    }
}
