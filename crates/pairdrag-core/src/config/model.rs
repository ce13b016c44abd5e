//! `[model]`: the pair law, tagged by `law`, and the keys every law shares (docs/config.md).
//!
//! A `law = "coated"` table (the default) takes the coat keys, a `law = "hard_sphere"` table
//! the `regularisation` and `hs_*` keys; a key of the other law is an error that names it.
//! Every number is a range-checked newtype (`bounded.rs`), checked as the file is read.
//!
//! Records (run.json, the Parquet metadata, digests) keep one flat table with the keys of
//! both laws, the unused law's at their defaults, so that their bytes do not depend on this
//! type's shape; [`RecordedModel`] reads them back and ignores the unused law's keys.

use super::bounded::*;
use serde::{Deserialize, Serialize};

/// `model.law`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// Coat-modified squeeze lubrication + coat spring (docs/model.md §2.2, §3.2).
    Coated,
    /// Regularised Reynolds + short stiff spring (docs/model.md §2.5, the control run).
    HardSphere,
}

impl LawKind {
    fn name(self) -> &'static str {
        match self {
            LawKind::Coated => "coated",
            LawKind::HardSphere => "hard_sphere",
        }
    }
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

/// The coated law's parameters (docs/model.md §2.2, §3.2).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CoatedLaw {
    /// Coat thickness δ (default 0.01 d) [SEED]; coats touch at h = 2δ.
    pub coat_thickness: CoatThickness,
    /// Coat pore (Brinkman) length d_p (default 0.0005 d) [SEED].
    pub pore_size: PoreSize,
    /// "darcy" (default) or "multiplicative" coat lubrication [ASSUMED].
    pub coat_lubrication: CoatLubricationKind,
    /// Compression exponent m of κ(H) = d_p²[(H/2δ)^m + κ₀] (default 2) [ASSUMED].
    pub permeability_m: PermeabilityExponent,
    /// Permeability floor κ₀ (default 1e-3) [ASSUMED; checked by the calibration of
    /// docs/model.md §3.3 step 4 and kept: 1e-2 and 0.1 leave γ̇τ_c at Pe 10⁴ unchanged].
    pub permeability_floor: PermeabilityFloor,
    /// Prefactor c of A = c (δ/d_p)² for the multiplicative form (default 0.01) [ASSUMED].
    pub multiplicative_a: MultiplicativePrefactor,
    /// Exponent q of the multiplicative form (default 2) [ASSUMED].
    pub multiplicative_q: MultiplicativeExponent,
    /// Coat spring law (default "power") [ASSUMED].
    pub spring_law: SpringKind,
    /// Spring constant k_c (default 6.6e4 kT/d², calibrated by docs/model.md §3.3 so that γ̇τ_c
    /// first reaches 1 at Pe 200: results/reports/calibration/REPORT.md; docs/model.md's
    /// starting value was 1e5) [ASSUMED, calibrated].
    pub spring_k: Stiffness,
    /// Spring exponent p (default 1) [ASSUMED; checked by the calibration of docs/model.md §3.3
    /// step 4 and kept: p = 3 and 5 move the onset above Pe 200 at every allowed k_c].
    pub spring_p: SpringExponent,
}

impl Default for CoatLubricationKind {
    fn default() -> Self {
        CoatLubricationKind::Darcy
    }
}
impl Default for SpringKind {
    fn default() -> Self {
        SpringKind::Power
    }
}

/// The hard-sphere control law's parameters (docs/model.md §2.5).
#[derive(Clone, Debug, PartialEq)]
pub struct HardSphereLaw {
    /// `regularisation`: ε in the Reynolds drag 1/(h + ε) (default 5e-4 d = 1e-3 a).
    pub regularisation: Regularisation,
    /// `hs_spring_range`: range of the short repulsive spring (default 0.01 d).
    pub spring_range: SpringRange,
    /// `hs_spring_k`: stiffness of the short spring F = k (range − h) (default 1e6 kT/d²).
    pub spring_k: Stiffness,
    /// `hs_spring_k_per_pe`, rate control: when given, the spring stiffness is
    /// k = hs_spring_k_per_pe · Pe (Pe = γ̇τ_a, docs/model.md §1.2) instead of `hs_spring_k`,
    /// so the largest spring force k · range grows with the shear forces and the compression
    /// (range − h)/range of a loaded contact does not depend on Pe: the hard-sphere limit at
    /// every Pe. A fixed k is overrun at high Pe (k = 10⁷ fails at Pe 10⁴, docs/model.md
    /// §3.2). Unset by default.
    pub spring_k_per_pe: Option<Stiffness>,
}

impl Default for HardSphereLaw {
    fn default() -> Self {
        HardSphereLaw {
            regularisation: Regularisation::default(),
            spring_range: SpringRange::default(),
            spring_k: Stiffness::new(1e6).expect("in range"),
            spring_k_per_pe: None,
        }
    }
}

/// The pair law, `model.law`.
#[derive(Clone, Debug, PartialEq)]
pub enum LawConfig {
    Coated(CoatedLaw),
    HardSphere(HardSphereLaw),
}

impl LawConfig {
    pub fn kind(&self) -> LawKind {
        match self {
            LawConfig::Coated(_) => LawKind::Coated,
            LawConfig::HardSphere(_) => LawKind::HardSphere,
        }
    }
    /// Gap below which the spring acts: 2δ (coated) or the hard-sphere spring's range.
    pub fn contact_range(&self) -> f64 {
        match self {
            LawConfig::Coated(c) => 2.0 * c.coat_thickness.get(),
            LawConfig::HardSphere(h) => h.spring_range.get(),
        }
    }
    /// The coated law's parameters, `None` for the hard-sphere law.
    pub fn coated(&self) -> Option<&CoatedLaw> {
        match self {
            LawConfig::Coated(c) => Some(c),
            LawConfig::HardSphere(_) => None,
        }
    }
    pub fn coated_mut(&mut self) -> Option<&mut CoatedLaw> {
        match self {
            LawConfig::Coated(c) => Some(c),
            LawConfig::HardSphere(_) => None,
        }
    }
    /// The hard-sphere law's parameters, `None` for the coated law.
    pub fn hard_sphere(&self) -> Option<&HardSphereLaw> {
        match self {
            LawConfig::HardSphere(h) => Some(h),
            LawConfig::Coated(_) => None,
        }
    }
    pub fn hard_sphere_mut(&mut self) -> Option<&mut HardSphereLaw> {
        match self {
            LawConfig::HardSphere(h) => Some(h),
            LawConfig::Coated(_) => None,
        }
    }
}

/// `[model]`: the pair law and the keys every law shares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ModelRecord", into = "ModelRecord")]
pub struct ModelConfig {
    /// `law` with its own keys: "coated" (default) or "hard_sphere".
    pub law: LawConfig,
    /// Pair drag acts for gaps h < cutoff (default 0.25 d = LF_DEM's 0.5 a) [ASSUMED].
    pub cutoff: Cutoff,
    /// Shift α by α(h_c) so that it vanishes continuously at the cutoff (default true; false
    /// leaves a jump in R there, docs/model.md §2.4) [ASSUMED].
    pub cutoff_shift: bool,
    /// One-body drag relative to the affine flow, as a fraction of Stokes drag 6πηa
    /// (default 0.01; 0 switches it off and uses the zero-mode projection) [ASSUMED].
    pub background_drag: DragFraction,
    /// Pairwise Brownian forces on/off (default true).
    pub brownian: bool,
    /// Tangential (shear) lubrication modes, docs/model.md §2.3 (default false): sliding with
    /// the frame-invariant lever arms, and pumping; angular velocities become unknowns (6N
    /// system). Needs background_drag > 0 (it removes the rotational zero modes).
    pub shear_modes: bool,
    /// With shear modes: include the pumping (relative rolling) mode (default true).
    pub pumping_mode: bool,
    /// Add the (9/40) ln(a/h) next-order squeeze term to the drag law (default false).
    pub reynolds_log_term: bool,
    /// Numerical inner guard h_min: gaps at or below it count as core overlap (default 1e-7 d).
    pub min_gap: MinGap,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            law: LawConfig::Coated(CoatedLaw::default()),
            cutoff: Cutoff::default(),
            cutoff_shift: true,
            background_drag: DragFraction::default(),
            brownian: true,
            shear_modes: false,
            pumping_mode: true,
            reynolds_log_term: false,
            min_gap: MinGap::default(),
        }
    }
}

impl ModelConfig {
    /// The hard-sphere law at its defaults, with the shared keys' defaults.
    pub fn hard_sphere() -> ModelConfig {
        ModelConfig {
            law: LawConfig::HardSphere(HardSphereLaw::default()),
            ..ModelConfig::default()
        }
    }
}

/// `[model]` as a flat table: what the TOML file holds and what records write. Field order
/// is the order of the records' keys.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelRecord {
    #[serde(skip_serializing_if = "Option::is_none")]
    law: Option<LawKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    coat_thickness: Option<CoatThickness>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pore_size: Option<PoreSize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    coat_lubrication: Option<CoatLubricationKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    permeability_m: Option<PermeabilityExponent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    permeability_floor: Option<PermeabilityFloor>,
    #[serde(skip_serializing_if = "Option::is_none")]
    multiplicative_a: Option<MultiplicativePrefactor>,
    #[serde(skip_serializing_if = "Option::is_none")]
    multiplicative_q: Option<MultiplicativeExponent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    spring_law: Option<SpringKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    spring_k: Option<Stiffness>,
    #[serde(skip_serializing_if = "Option::is_none")]
    spring_p: Option<SpringExponent>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cutoff: Option<Cutoff>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cutoff_shift: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    background_drag: Option<DragFraction>,
    #[serde(skip_serializing_if = "Option::is_none")]
    brownian: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    shear_modes: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pumping_mode: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    regularisation: Option<Regularisation>,
    #[serde(skip_serializing_if = "Option::is_none")]
    reynolds_log_term: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_gap: Option<MinGap>,
    #[serde(skip_serializing_if = "Option::is_none")]
    hs_spring_range: Option<SpringRange>,
    #[serde(skip_serializing_if = "Option::is_none")]
    hs_spring_k: Option<Stiffness>,
    #[serde(skip_serializing_if = "Option::is_none")]
    hs_spring_k_per_pe: Option<Stiffness>,
}

impl ModelRecord {
    /// The keys given that belong to `law`'s other law.
    fn foreign_keys(&self, law: LawKind) -> Vec<&'static str> {
        let coated = [
            ("coat_thickness", self.coat_thickness.is_some()),
            ("pore_size", self.pore_size.is_some()),
            ("coat_lubrication", self.coat_lubrication.is_some()),
            ("permeability_m", self.permeability_m.is_some()),
            ("permeability_floor", self.permeability_floor.is_some()),
            ("multiplicative_a", self.multiplicative_a.is_some()),
            ("multiplicative_q", self.multiplicative_q.is_some()),
            ("spring_law", self.spring_law.is_some()),
            ("spring_k", self.spring_k.is_some()),
            ("spring_p", self.spring_p.is_some()),
        ];
        let hard_sphere = [
            ("regularisation", self.regularisation.is_some()),
            ("hs_spring_range", self.hs_spring_range.is_some()),
            ("hs_spring_k", self.hs_spring_k.is_some()),
            ("hs_spring_k_per_pe", self.hs_spring_k_per_pe.is_some()),
        ];
        let given = |keys: &[(&'static str, bool)]| -> Vec<&'static str> {
            keys.iter().filter(|(_, g)| *g).map(|(k, _)| *k).collect()
        };
        match law {
            LawKind::Coated => given(&hard_sphere),
            LawKind::HardSphere => given(&coated),
        }
    }

    /// The typed model; the other law's keys are ignored (records) or refused (input).
    fn into_config(self, refuse_foreign: bool) -> Result<ModelConfig, String> {
        let kind = self.law.unwrap_or(LawKind::Coated);
        if refuse_foreign {
            if let Some(key) = self.foreign_keys(kind).first() {
                let other = match kind {
                    LawKind::Coated => LawKind::HardSphere,
                    LawKind::HardSphere => LawKind::Coated,
                };
                let given = if self.law.is_some() {
                    ""
                } else {
                    " (the default when `law` is not given)"
                };
                return Err(format!(
                    "model.{key}: a key of law = \"{}\", but this [model] has law = \"{}\"{given}; \
                     remove model.{key}, or set model.law = \"{}\"",
                    other.name(),
                    kind.name(),
                    other.name()
                ));
            }
        }
        let law = match kind {
            LawKind::Coated => LawConfig::Coated(CoatedLaw {
                coat_thickness: self.coat_thickness.unwrap_or_default(),
                pore_size: self.pore_size.unwrap_or_default(),
                coat_lubrication: self.coat_lubrication.unwrap_or_default(),
                permeability_m: self.permeability_m.unwrap_or_default(),
                permeability_floor: self.permeability_floor.unwrap_or_default(),
                multiplicative_a: self.multiplicative_a.unwrap_or_default(),
                multiplicative_q: self.multiplicative_q.unwrap_or_default(),
                spring_law: self.spring_law.unwrap_or_default(),
                spring_k: self.spring_k.unwrap_or_default(),
                spring_p: self.spring_p.unwrap_or_default(),
            }),
            LawKind::HardSphere => {
                let d = HardSphereLaw::default();
                LawConfig::HardSphere(HardSphereLaw {
                    regularisation: self.regularisation.unwrap_or(d.regularisation),
                    spring_range: self.hs_spring_range.unwrap_or(d.spring_range),
                    spring_k: self.hs_spring_k.unwrap_or(d.spring_k),
                    spring_k_per_pe: self.hs_spring_k_per_pe,
                })
            }
        };
        let d = ModelConfig::default();
        Ok(ModelConfig {
            law,
            cutoff: self.cutoff.unwrap_or(d.cutoff),
            cutoff_shift: self.cutoff_shift.unwrap_or(d.cutoff_shift),
            background_drag: self.background_drag.unwrap_or(d.background_drag),
            brownian: self.brownian.unwrap_or(d.brownian),
            shear_modes: self.shear_modes.unwrap_or(d.shear_modes),
            pumping_mode: self.pumping_mode.unwrap_or(d.pumping_mode),
            reynolds_log_term: self.reynolds_log_term.unwrap_or(d.reynolds_log_term),
            min_gap: self.min_gap.unwrap_or(d.min_gap),
        })
    }
}

impl TryFrom<ModelRecord> for ModelConfig {
    type Error = String;
    fn try_from(r: ModelRecord) -> Result<ModelConfig, String> {
        r.into_config(true)
    }
}

/// Every key of both laws, the unused law's at its default (what records hold).
impl From<ModelConfig> for ModelRecord {
    fn from(m: ModelConfig) -> ModelRecord {
        let coated = m.law.coated().cloned().unwrap_or_default();
        let hard_sphere = match &m.law {
            LawConfig::HardSphere(h) => h.clone(),
            LawConfig::Coated(_) => HardSphereLaw::default(),
        };
        ModelRecord {
            law: Some(m.law.kind()),
            coat_thickness: Some(coated.coat_thickness),
            pore_size: Some(coated.pore_size),
            coat_lubrication: Some(coated.coat_lubrication),
            permeability_m: Some(coated.permeability_m),
            permeability_floor: Some(coated.permeability_floor),
            multiplicative_a: Some(coated.multiplicative_a),
            multiplicative_q: Some(coated.multiplicative_q),
            spring_law: Some(coated.spring_law),
            spring_k: Some(coated.spring_k),
            spring_p: Some(coated.spring_p),
            cutoff: Some(m.cutoff),
            cutoff_shift: Some(m.cutoff_shift),
            background_drag: Some(m.background_drag),
            brownian: Some(m.brownian),
            shear_modes: Some(m.shear_modes),
            pumping_mode: Some(m.pumping_mode),
            regularisation: Some(hard_sphere.regularisation),
            reynolds_log_term: Some(m.reynolds_log_term),
            min_gap: Some(m.min_gap),
            hs_spring_range: Some(hard_sphere.spring_range),
            hs_spring_k: Some(hard_sphere.spring_k),
            hs_spring_k_per_pe: hard_sphere.spring_k_per_pe,
        }
    }
}

/// `[model]` of a record: like [`ModelConfig`], but the unused law's keys (which every record
/// holds at their defaults) are ignored rather than refused.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(try_from = "ModelRecord")]
pub struct RecordedModel(pub ModelConfig);

impl TryFrom<ModelRecord> for RecordedModel {
    type Error = String;
    fn try_from(r: ModelRecord) -> Result<RecordedModel, String> {
        r.into_config(false).map(RecordedModel)
    }
}
