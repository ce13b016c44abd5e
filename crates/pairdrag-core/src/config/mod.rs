//! The run configuration (docs/config.md): TOML sections `[system]`, `[flow]`, `[model]`, `[run]`,
//! `[output]`. Unknown keys are rejected; every field has a default equal to docs/model.md's
//! default, documented on the field. [`RunConfig::validate`] checks ranges and names the key.
//! All lengths are in particle diameters d, times in τ_a = 6πηa³/kT, forces in kT/d.

use serde::{Deserialize, Deserializer, Serialize};

mod bounded;
mod model;
mod toml_key;

pub use bounded::*;
pub use model::{
    CoatLubricationKind, CoatedLaw, HardSphereLaw, LawConfig, LawKind, ModelConfig, ModelRecord,
    RecordedModel, SpringKind,
};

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

/// [`RunConfig`] as records hold it: see [`RunConfig::deserialize_record`].
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct RecordedRunConfig {
    system: SystemConfig,
    flow: FlowConfig,
    model: RecordedModel,
    run: RunControl,
    output: OutputConfig,
}

/// A recorded config, read with [`RunConfig::deserialize_record`].
#[derive(Clone, Debug, PartialEq)]
pub struct Recorded(pub RunConfig);

impl<'de> Deserialize<'de> for Recorded {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Recorded, D::Error> {
        RunConfig::deserialize_record(d).map(Recorded)
    }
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
    /// Box lengths [Lx, Ly, Lz] in d, required with `init`. With `start_from` the source's
    /// box: optional in a config (checked against the source when given), always recorded.
    #[serde(rename = "box")]
    pub box_lengths: Option<[f64; 3]>,
    /// Another run's state to start from: a run folder or a `frames.parquet` file, whose last
    /// frame gives the positions, radii, box and Lees–Edwards offset (docs/config.md). The run
    /// starts at strain 0 with its own config and seed. Absent from records that lack it, so
    /// the records of every other run stay as they were.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_from: Option<String>,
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
    /// The particles come from a file (`init` or `start_from`): the file decides N, and
    /// the box φ.
    pub fn from_file(&self) -> bool {
        self.init.is_some() || self.start_from.is_some()
    }

    /// The key that names the file the particles come from, if any.
    pub fn file_key(&self) -> Option<&'static str> {
        match (&self.init, &self.start_from) {
            (Some(_), _) => Some("system.init"),
            (None, Some(_)) => Some("system.start_from"),
            (None, None) => None,
        }
    }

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
            start_from: None,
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

/// What a run's length, warm-up and sample spacing are measured in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Clock {
    /// Strain γ̇t: every sheared run.
    #[default]
    Strain,
    /// Time in τ_a: equilibrium runs (`flow.pe = 0`), where the strain stays 0.
    Time,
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

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RunControl {
    /// Total strain γ̇t to simulate (default 5: a short run; production runs per docs/model.md
    /// §9.1 set 60 with warmup 10, as `campaigns/melrose2000.toml` does). Not used at
    /// `flow.pe = 0`, where `time` is the length of the run.
    pub strain: f64,
    /// Strain before the production window of summary.json (default 1; at `flow.pe = 0`
    /// `warmup_time` instead).
    pub warmup_strain: f64,
    /// Equilibrium runs (`flow.pe = 0`, Brownian): the length of the run in τ_a; required
    /// there and refused at Pe > 0, where the strain measures a run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// Equilibrium runs: τ_a before the production window of summary.json (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warmup_time: Option<f64>,
    /// Strain between samples (stress row + bonds) (default 0.01; τ_a at `flow.pe = 0`).
    pub sample_every: f64,
    /// Strain between position frames (default 0.5; 0 = no frames; τ_a at `flow.pe = 0`).
    pub frames_every: f64,
    /// Largest strain per step Δγ_max (default 1e-3) (docs/model.md §6.4).
    pub dt_max_strain: f64,
    /// Δt ≤ this × min h/|ḣ| (default 0.2; 0.1 before 2026-12-24): Heun's error per e-fold of
    /// a gap is ~c_g²/6 [ASSUMED] (docs/model.md §6.4).
    pub dt_gap_fraction: f64,
    /// Δt ≤ this × min τ_c = α/k over compressed bonds (default 0.5; 0.1 before 2026-12-24):
    /// Δt λ ≤ this for every spring–drag mode, inside Heun's stability interval (0, 2)
    /// [ASSUMED] (docs/model.md §6.4).
    pub dt_spring_fraction: f64,
    /// Brownian runs: Δt ≤ this × min A L² over pairs (A the resistance to the gap's change, L
    /// the length over which it changes; docs/model.md §6.4): the gap's random change stays
    /// below √(2·this) L (default 0.00125: 0.05 L; 0.005 left the two-sphere density 0.56 of
    /// Boltzmann at h = 0.02–0.04 d, results/reports/brownian/REPORT.md) [ASSUMED].
    pub dt_brownian_fraction: f64,
    /// Brownian runs: a particle with no pair inside the cutoff takes Δt ≤ this × ζ s²/2, so
    /// its free random displacement stays below √this × the skin s per axis (default
    /// 0.000625: 0.025 s; docs/model.md §6.4) [ASSUMED]. Written out only when not the default.
    #[serde(skip_serializing_if = "RunControl::is_default_one_body_fraction")]
    pub dt_one_body_fraction: f64,
    /// Brownian runs: every particle takes Δt ≤ this × e s²/2, e = ζ + λ_min(Σ_pairs α n nᵀ)
    /// its resistance in its freest direction (a pair resists only the motion along its
    /// axis), so an attempt that moves a particle by a quarter skin stays a 4.5σ event
    /// (default 0.0031: 0.0056 s per axis; docs/model.md §6.4) [ASSUMED]. Written out only
    /// when not the default.
    #[serde(skip_serializing_if = "RunControl::is_default_free_fraction")]
    pub dt_free_fraction: f64,
    /// Brownian runs: the length L of the pair limit stops shrinking with the gap below this
    /// gap (default 1e-4 d; docs/model.md §6.4): L = min(max(h, this), A/|α'|). Without it
    /// a pair that Brownian motion brings to the cores (a Hookean coat has finite energy at
    /// contact) takes Δt ∝ h² → 0 and the run fails; with it a step there may cross h = 0 and
    /// is rejected and redrawn (§6.6) [ASSUMED]. Written out only when not the default.
    #[serde(skip_serializing_if = "RunControl::is_default_brownian_gap_floor")]
    pub dt_brownian_gap_floor: f64,
    /// Multiplies every Δt limit above at once (default 1): 0.5 and 2 are the Δt-halved and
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
            time: None,
            warmup_time: None,
            sample_every: 0.01,
            frames_every: 0.5,
            dt_max_strain: 1e-3,
            dt_gap_fraction: 0.2,
            dt_spring_fraction: 0.5,
            dt_brownian_fraction: 0.00125,
            dt_one_body_fraction: DEFAULT_ONE_BODY_FRACTION,
            dt_free_fraction: DEFAULT_FREE_FRACTION,
            dt_brownian_gap_floor: DEFAULT_BROWNIAN_GAP_FLOOR,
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

/// Default of [`RunControl::dt_one_body_fraction`]: an rms step of 0.025 skin per axis, ten
/// standard deviations below the quarter skin at which an attempt is halved (§6.5), and fine
/// enough against the drag's kink at the cutoff (results/reports/brownian/REPORT.md).
pub const DEFAULT_ONE_BODY_FRACTION: f64 = 0.000625;

/// Default of [`RunControl::dt_brownian_gap_floor`] (d): a rms gap step of 0.05 × 10⁻⁴ d at the
/// cores, so steps that cross h = 0 happen only within ~10⁻⁵ d of contact, far below the
/// 10⁻³ d of the equilibrium checks, while Δt stays near the coat-edge limit (~10⁻⁷ τ_a).
pub const DEFAULT_BROWNIAN_GAP_FLOOR: f64 = 1e-4;

/// Default of [`RunControl::dt_free_fraction`]: an rms step of 0.0056 skin per axis, so that
/// 4.5 standard deviations reach the quarter skin at which an attempt is halved (§6.5).
pub const DEFAULT_FREE_FRACTION: f64 = 0.0031;

impl RunControl {
    fn is_default_free_fraction(v: &f64) -> bool {
        *v == DEFAULT_FREE_FRACTION
    }
    fn is_default_one_body_fraction(v: &f64) -> bool {
        *v == DEFAULT_ONE_BODY_FRACTION
    }
    fn is_default_brownian_gap_floor(v: &f64) -> bool {
        *v == DEFAULT_BROWNIAN_GAP_FLOOR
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

/// The largest `system.n` [ASSUMED]: 10⁷ spheres need about 3 TB (docs/config.md, memory
/// estimate); every count fits a u32 index with room.
pub const MAX_N: usize = 10_000_000;

/// The largest `flow.pe` and `flow.shear_stress` [ASSUMED]: three decades above the
/// thickened state of the paper (Pe 10⁴); at 10³⁰⁰ the first step's Δt underflowed.
pub const MAX_PE: f64 = 1e7;

/// `system.n` of a run started from a file (`system.init` or `system.start_from`) that holds
/// `file_n` particles: the file's count (so run.json records it), or an error when the config
/// gives another `system.n` than its default. Without a file, `system.n` itself.
pub fn n_of_file(cfg: &RunConfig, file_n: usize) -> Result<usize, ConfigError> {
    let given = cfg.system.n;
    let Some(key) = cfg.system.file_key() else {
        return Ok(given);
    };
    if given != SystemConfig::default().n && given != file_n {
        return Err(bad(
            "system.n",
            format!(
                "{given}, but {key} holds {file_n} {}; the file decides N, drop system.n",
                if cfg.system.init.is_some() {
                    "centres"
                } else {
                    "particles"
                }
            ),
        ));
    }
    Ok(file_n)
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

fn check_box_lengths(b: [f64; 3]) -> Result<(), ConfigError> {
    if b.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
        return Err(bad(
            "system.box",
            format!("{b:?}: lengths must be positive"),
        ));
    }
    Ok(())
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
    /// Parses TOML text. Syntax errors, unknown keys, wrong types, values out of range and
    /// keys of the other pair law are errors that name the key and the line.
    pub fn from_toml(text: &str) -> Result<RunConfig, ConfigError> {
        toml::from_str::<RunConfig>(text).map_err(|e| {
            let message = e.message().trim();
            let span = e.span();
            let at = span
                .clone()
                .map(|s| format!("line {}: ", toml_key::line_of(text, s.start)))
                .unwrap_or_default();
            if let Some((key, rest)) = toml_key::split_keyed(message) {
                return bad(key, format!("{at}{rest}"));
            }
            let key = span
                .and_then(|s| toml_key::key_at(text, s.start))
                .unwrap_or_else(|| "config".into());
            bad(&key, format!("{at}{message}"))
        })
    }

    /// Reads back a config that pairdrag recorded (run.json, the Parquet metadata, digests):
    /// as [`RunConfig`]'s own reader, except that `[model]` holds the keys of both laws there,
    /// the unused law's at their defaults, and those are ignored.
    pub fn deserialize_record<'de, D: Deserializer<'de>>(d: D) -> Result<RunConfig, D::Error> {
        RecordedRunConfig::deserialize(d).map(|r| RunConfig {
            system: r.system,
            flow: r.flow,
            model: r.model.0,
            run: r.run,
            output: r.output,
        })
    }

    /// The imposed shear rate γ̇ in 1/τ_a (= Pe in the primary convention); `None` under
    /// stress control, where each step solves for it.
    pub fn shear_rate(&self) -> Option<f64> {
        self.flow
            .rate_pe()
            .map(|pe| self.flow.pe_convention.to_primary(pe))
    }

    /// An equilibrium run: rate control at Pe = 0 (Brownian motion only, no flow).
    pub fn equilibrium(&self) -> bool {
        self.shear_rate() == Some(0.0)
    }

    /// What measures the run's progress: time in τ_a at Pe = 0, strain otherwise.
    pub fn clock(&self) -> Clock {
        if self.equilibrium() {
            Clock::Time
        } else {
            Clock::Strain
        }
    }

    /// The length of the run on its [`Self::clock`]: `run.time` at Pe = 0, else `run.strain`.
    pub fn run_length(&self) -> f64 {
        match self.clock() {
            Clock::Time => self.run.time.unwrap_or(0.0),
            Clock::Strain => self.run.strain,
        }
    }

    /// The warm-up on the run's clock: `run.warmup_time` (default 0) at Pe = 0, else
    /// `run.warmup_strain`.
    pub fn warmup_length(&self) -> f64 {
        match self.clock() {
            Clock::Time => self.run.warmup_time.unwrap_or(0.0),
            Clock::Strain => self.run.warmup_strain,
        }
    }

    /// The model the pair law is built from: the hard-sphere law's `hs_spring_k_per_pe`, when
    /// given, resolved against the shear rate, hs_spring_k = hs_spring_k_per_pe · Pe; otherwise
    /// the model as given. Refused under stress control (the rate is not known in advance) and
    /// when the product is above the stiffness limit.
    pub fn model_for_pairs(&self) -> Result<ModelConfig, ConfigError> {
        let mut m = self.model.clone();
        if let LawConfig::HardSphere(h) = &mut m.law {
            if let Some(per_pe) = h.spring_k_per_pe {
                let key = "model.hs_spring_k_per_pe";
                let Some(rate) = self.shear_rate() else {
                    return Err(bad(
                        key,
                        "needs rate control (flow.pe): under flow.shear_stress the rate is not \
                         known in advance; give model.hs_spring_k instead",
                    ));
                };
                if rate == 0.0 {
                    return Err(bad(
                        key,
                        "needs a shear rate: at flow.pe = 0 it would give k = 0; give \
                         model.hs_spring_k instead",
                    ));
                }
                let k = per_pe.get() * rate;
                h.spring_k = Stiffness::new(k)
                    .map_err(|e| bad(key, format!("{} × Pe = {k} kT/d²: {e}", per_pe.get())))?;
            }
        }
        Ok(m)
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
        self.validate_system()?;
        self.validate_flow()?;
        self.validate_model()?;
        self.validate_run()?;
        if self.output.row_group_rows < 1024 {
            return Err(bad("output.row_group_rows", "must be at least 1024"));
        }
        Ok(())
    }

    fn validate_system(&self) -> Result<(), ConfigError> {
        let s = &self.system;
        if s.init.is_some() && s.start_from.is_some() {
            return Err(bad(
                "system.start_from",
                "give system.init (a CSV of centres) or system.start_from (a run's last \
                 frame), not both",
            ));
        }
        if let Some(from) = &s.start_from {
            if from.is_empty() {
                return Err(bad(
                    "system.start_from",
                    "empty: a run folder or a frames.parquet file",
                ));
            }
            if s.size_ratio != 1.0 {
                return Err(bad(
                    "system.size_ratio",
                    "the frame of system.start_from gives every particle's radius; leave \
                     size_ratio at 1",
                ));
            }
            if let Some(b) = s.box_lengths {
                check_box_lengths(b)?;
            }
        } else if s.init.is_none() {
            if s.n < 2 {
                return Err(bad(
                    "system.n",
                    format!("{} is below the minimum of 2", s.n),
                ));
            }
            if s.n > MAX_N {
                return Err(bad(
                    "system.n",
                    format!("{} is above the largest N, {MAX_N}", s.n),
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
                return Err(bad(
                    "system.box",
                    "only allowed together with system.init or system.start_from",
                ));
            }
        } else {
            let Some(b) = s.box_lengths else {
                return Err(bad(
                    "system.box",
                    "required with system.init: [Lx, Ly, Lz] in d",
                ));
            };
            check_box_lengths(b)?;
        }
        check_range("system.init_min_gap", s.init_min_gap, 0.0, false, 0.1)?;
        check_range("system.size_ratio", s.size_ratio, 1.0, false, 10.0)?;
        check_range("system.large_fraction", s.large_fraction, 0.0, false, 1.0)?;
        Ok(())
    }

    fn validate_flow(&self) -> Result<(), ConfigError> {
        match (self.flow.pe, self.flow.shear_stress) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "flow.shear_stress",
                    "give flow.pe (rate control) or flow.shear_stress (stress control), not both",
                ))
            }
            (Some(pe), None) if pe == 0.0 && !self.model.brownian => {
                return Err(bad(
                    "flow.pe",
                    "0 (an equilibrium run) needs model.brownian = true: without shear or \
                     Brownian forces nothing moves",
                ))
            }
            (Some(pe), None) if pe == 0.0 && self.model.background_drag.get() == 0.0 => {
                return Err(bad(
                    "flow.pe",
                    "0 (an equilibrium run) needs model.background_drag > 0: a particle without \
                     pairs has no other drag, so nothing would bound its step",
                ))
            }
            (Some(pe), None) if !(pe.is_finite() && pe >= 0.0) => {
                return Err(bad(
                    "flow.pe",
                    format!(
                        "{pe} must be a positive number (rate-controlled shear), or 0 for an \
                         equilibrium run"
                    ),
                ))
            }
            (Some(pe), None) if pe > MAX_PE => {
                return Err(bad(
                    "flow.pe",
                    format!(
                        "{pe:e} is above the largest Pe, {MAX_PE:e}: beyond it the strain and \
                         gap limits of the time step fall towards run.dt_min"
                    ),
                ))
            }
            (None, Some(s)) if !(s.is_finite() && s > 0.0) => {
                return Err(bad(
                    "flow.shear_stress",
                    format!("{s} must be a positive number (σxy in kT/d³)"),
                ))
            }
            (None, Some(s)) if s > MAX_PE => {
                return Err(bad(
                    "flow.shear_stress",
                    format!("{s:e} is above the largest target stress, {MAX_PE:e} kT/d³"),
                ))
            }
            _ => {}
        }
        check_range("flow.min_rate", self.flow.min_rate, 0.0, true, 1e6)?;
        Ok(())
    }

    /// The cross-key checks of `[model]` (each key's range is checked as it is read).
    fn validate_model(&self) -> Result<(), ConfigError> {
        let m = &self.model;
        let contact_range = m.law.contact_range();
        if contact_range >= m.cutoff.get() {
            let key = match m.law.kind() {
                LawKind::Coated => "model.coat_thickness",
                LawKind::HardSphere => "model.hs_spring_range",
            };
            return Err(bad(
                key,
                format!(
                    "the spring range {contact_range} d must be below model.cutoff = {} d, so every \
                     spring pair also carries drag (docs/model.md §2.4)",
                    m.cutoff.get()
                ),
            ));
        }
        self.model_for_pairs()?;
        if m.shear_modes && m.background_drag.get() == 0.0 {
            return Err(bad(
                "model.shear_modes",
                "shear modes need model.background_drag > 0: without it the rotations of \
                 isolated particles and clusters are zero modes of the 6N resistance",
            ));
        }
        Ok(())
    }

    /// The run's length and warm-up on its clock: `run.time` and `run.warmup_time` at
    /// Pe = 0 (and only there), `run.strain` and `run.warmup_strain` otherwise.
    fn validate_length(&self) -> Result<(), ConfigError> {
        let r = &self.run;
        let (length, warmup, names) = match self.clock() {
            Clock::Time => {
                let Some(time) = r.time else {
                    return Err(bad(
                        "run.time",
                        "required at flow.pe = 0: the length of the equilibrium run in τ_a \
                         (the strain stays 0)",
                    ));
                };
                (
                    time,
                    r.warmup_time.unwrap_or(0.0),
                    ("run.time", "run.warmup_time"),
                )
            }
            Clock::Strain => {
                for (key, given) in [("time", r.time), ("warmup_time", r.warmup_time)] {
                    if given.is_some() {
                        return Err(bad(
                            &format!("run.{key}"),
                            "only for equilibrium runs (flow.pe = 0); a sheared run is \
                             measured in strain: use run.strain and run.warmup_strain",
                        ));
                    }
                }
                (
                    r.strain,
                    r.warmup_strain,
                    ("run.strain", "run.warmup_strain"),
                )
            }
        };
        check_range(names.0, length, 0.0, true, 1e7)?;
        check_range(names.1, warmup, 0.0, false, 1e7)?;
        if warmup >= length {
            return Err(bad(
                names.1,
                format!("{warmup} must be below {} = {length}", names.0),
            ));
        }
        Ok(())
    }

    fn validate_run(&self) -> Result<(), ConfigError> {
        let (m, r) = (&self.model, &self.run);
        self.validate_length()?;
        check_range(
            "run.sample_every",
            r.sample_every,
            0.0,
            true,
            self.run_length(),
        )?;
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
        check_range(
            "run.dt_one_body_fraction",
            r.dt_one_body_fraction,
            0.0,
            true,
            1.0,
        )?;
        check_range("run.dt_free_fraction", r.dt_free_fraction, 0.0, true, 1.0)?;
        check_range(
            "run.dt_brownian_gap_floor",
            r.dt_brownian_gap_floor,
            0.0,
            false,
            0.1,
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
            && (m.shear_modes || m.background_drag.get() == 0.0)
        {
            return Err(bad(
                "run.preconditioner",
                "\"factor\" needs squeeze mode only (model.shear_modes = false) and \
                 model.background_drag > 0 (R positive definite); use \"auto\" or \
                 \"block_jacobi\"",
            ));
        }
        check_range("run.neighbour_skin", r.neighbour_skin, 0.0, true, 1.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hs_k(m: &ModelConfig) -> f64 {
        m.law.hard_sphere().unwrap().spring_k.get()
    }

    #[test]
    fn empty_toml_gives_documented_defaults() {
        let c = RunConfig::from_toml("").unwrap();
        assert_eq!(c, RunConfig::default());
        let coat = c.model.law.coated().unwrap();
        assert_eq!(coat.coat_thickness.get(), 0.01);
        assert_eq!(coat.pore_size.get(), 0.0005);
        assert_eq!(c.model.cutoff.get(), 0.25);
        assert_eq!(coat.spring_k.get(), 6.6e4); // calibrated: tests/calibration_defaults.rs
        c.validate().unwrap();
    }

    #[test]
    fn unknown_key_is_named() {
        let e = RunConfig::from_toml("[system]\nphii = 0.5\n").unwrap_err();
        assert!(e.message.contains("phii"), "{e}");
        assert_eq!(e.key, "system.phii");
    }

    /// Type, range and syntax errors of the TOML reader name the dotted key and the line.
    #[test]
    fn toml_errors_name_the_key_and_the_line() {
        let cases = [
            (
                "[system]\nn = \"30\"\n",
                "system.n",
                "line 2: invalid type: string",
            ),
            ("[flow]\npe = \"100\"\n", "flow.pe", "line 2: invalid type"),
            (
                "[model]\ncoat_thickness = 0.5\n",
                "model.coat_thickness",
                "line 2: 0.5 is outside",
            ),
            (
                "model.spring_law = \"foo\"\n",
                "model.spring_law",
                "line 1: unknown variant",
            ),
            (
                "[run]\nstrain = 1\nstrain = 2\n",
                "run.strain",
                "line 3: duplicate key",
            ),
            (
                "[output]\ncompression = \"lz4\"\n",
                "output.compression",
                "unknown variant",
            ),
        ];
        for (text, key, start) in cases {
            let e = RunConfig::from_toml(text).unwrap_err();
            assert_eq!(e.key, key, "{text}: {e}");
            assert!(e.message.contains(start), "{text}: {e}");
        }
    }

    /// `law` picks which keys a `[model]` takes: a key of the other law is refused, naming it
    /// and saying what to write instead.
    #[test]
    fn a_key_of_the_other_law_is_refused_by_name() {
        let e = RunConfig::from_toml("[model]\nhs_spring_k = 1e6\n").unwrap_err();
        assert_eq!(e.key, "model.hs_spring_k");
        assert!(e.message.contains("law = \"hard_sphere\""), "{e}");
        assert!(
            e.message.contains("the default when `law` is not given"),
            "{e}"
        );
        let e =
            RunConfig::from_toml("[model]\nlaw = \"hard_sphere\"\nspring_k = 1e5\n").unwrap_err();
        assert_eq!(e.key, "model.spring_k");
        assert!(e.message.contains("remove model.spring_k"), "{e}");
        let c =
            RunConfig::from_toml("[model]\nlaw = \"hard_sphere\"\nhs_spring_k = 2e6\n").unwrap();
        assert_eq!(hs_k(&c.model), 2e6);
        assert_eq!(
            c.model.cutoff.get(),
            0.25,
            "shared keys keep their defaults"
        );
    }

    /// `flow.pe = 0` is an equilibrium run: Brownian only, measured by `run.time` (τ_a),
    /// which a sheared run refuses; each error names its key.
    #[test]
    fn equilibrium_runs_are_measured_in_time() {
        let parse = |text: &str| RunConfig::from_toml(text).and_then(|c| c.validate().map(|()| c));
        let key = |text: &str| parse(text).unwrap_err().key;
        let c =
            parse("[flow]\npe = 0.0\n[run]\ntime = 20.0\nwarmup_time = 2.0\nsample_every = 0.05\n")
                .unwrap();
        assert!(c.equilibrium());
        assert_eq!(c.clock(), Clock::Time);
        assert_eq!((c.run_length(), c.warmup_length()), (20.0, 2.0));
        assert_eq!(key("[flow]\npe = 0.0\n"), "run.time");
        assert_eq!(
            key("[flow]\npe = 0.0\n[model]\nbrownian = false\n[run]\ntime = 1.0\n"),
            "flow.pe"
        );
        assert_eq!(
            key("[flow]\npe = 0.0\n[run]\ntime = 1.0\nwarmup_time = 1.0\n"),
            "run.warmup_time"
        );
        assert_eq!(
            key("[flow]\npe = 0.0\n[run]\ntime = 1.0\nsample_every = 2.0\n"),
            "run.sample_every"
        );
        assert_eq!(key("[flow]\npe = 100.0\n[run]\ntime = 1.0\n"), "run.time");
        assert_eq!(key("[run]\nwarmup_time = 1.0\n"), "run.warmup_time");
        assert_eq!(key("[flow]\npe = -1.0\n"), "flow.pe");
        assert_eq!(
            key("[flow]\npe = 0.0\n[model]\nbackground_drag = 0.0\n[run]\ntime = 1.0\n"),
            "flow.pe"
        );
        // a sheared run keeps its strain clock
        let sheared = RunConfig::default();
        assert!(!sheared.equilibrium());
        assert_eq!(
            (sheared.clock(), sheared.run_length()),
            (Clock::Strain, 5.0)
        );
    }

    /// Records hold both laws' keys (the unused law's at its defaults): the same bytes as the
    /// flat table before `law` was a tag, read back by `deserialize_record` but refused as input.
    #[test]
    fn records_list_both_laws_and_read_back() {
        let hs = RunConfig {
            model: ModelConfig::hard_sphere(),
            ..RunConfig::default()
        };
        for c in [RunConfig::default(), hs] {
            let text = toml::to_string(&c).unwrap();
            for key in [
                "coat_thickness = 0.01",
                "spring_k = 66000.0",
                "hs_spring_k = 1000000.0",
            ] {
                assert!(text.contains(key), "{key}: {text}");
            }
            let back: Recorded = toml::from_str(&text).unwrap();
            assert_eq!(back.0, c);
            let e = RunConfig::from_toml(&text).unwrap_err();
            assert!(e.key.starts_with("model."), "{e}");
        }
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
        // in range alone, but 2δ = 0.4 reaches the cutoff 0.25
        let mut c = RunConfig::default();
        c.model.law.coated_mut().unwrap().coat_thickness = CoatThickness::new(0.2).unwrap();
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
        assert_eq!(hs_k(&c.model_for_pairs().unwrap()), 1e9);
        assert_eq!(hs_k(&c.model), 1e6, "the given value stays in the config");
        let mut eta = c.clone();
        eta.flow.pe_convention = PeConvention::EtaA3;
        eta.flow.pe = Some(100.0);
        let k = hs_k(&eta.model_for_pairs().unwrap());
        assert!(
            (k - 1e5 * 6.0 * std::f64::consts::PI * 100.0).abs() < 1e-3,
            "{k}"
        );
        let plain = RunConfig::default();
        assert_eq!(plain.model_for_pairs().unwrap(), plain.model);
        // refused: not positive, above the stiffness limit once scaled, under stress control
        let e = RunConfig::from_toml(&text.replace("1e5", "-1.0")).unwrap_err();
        assert_eq!(e.key, "model.hs_spring_k_per_pe");
        let mut bad = c.clone();
        bad.model.law.hard_sphere_mut().unwrap().spring_k_per_pe =
            Some(Stiffness::new(1e9).unwrap());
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
        c.model.background_drag = DragFraction::new(0.0).unwrap();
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
