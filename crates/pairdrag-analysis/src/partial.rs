//! Partial stress and fabric over bond subsets: the seed's Table 1 (docs/model.md §7.4, §9.2 item 6).
//!
//! A subset S of the sampled bonds (the contact network, or the bonds with a large lubrication
//! force) is split into "compression" and "extension" bonds. For each half the partial stress
//! σ^S = (1/V) Σ_{b∈S} r n ⊗ f_b (tension positive, so a bond with normal force f adds −r f n nᵀ/V)
//! gives σ^S_xy/Pe and N₁^S/Pe, and the partial fabric F^S = Σ_{b∈S} n nᵀ / |S| gives the principal
//! axis reported as (x, y) with y > 0.

use pairdrag_core::observe::{Bond, BondClass};

use crate::radii::{centre_distance, check_radii, RadiiError};
use crate::tensor::Sym3;

/// Bad input to the partial-stress accumulator.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PartialError {
    #[error("force threshold must be finite and ≥ 0, got {0}")]
    BadThreshold(f64),
    #[error("bond ({i}, {j}) has a non-finite field")]
    NonFiniteBond { i: u32, j: u32 },
    #[error("{what} must be finite and > 0, got {value}")]
    BadScale { what: &'static str, value: f64 },
    #[error("the number of blocks must be ≥ 1")]
    NoBlocks,
    #[error("no samples were added")]
    NoSamples,
    #[error(transparent)]
    Radii(#[from] RadiiError),
    #[error("{numerator} numerator values but {denominator} denominator values")]
    LengthMismatch {
        numerator: usize,
        denominator: usize,
    },
    #[error("the mean of the denominator is {0}: no ratio")]
    ZeroDenominator(f64),
    #[error("cannot append the samples of another subset, split or set of radii")]
    NotTheSameSubset,
}

/// Which bonds enter the partial sums (docs/model.md §7.4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BondSubset {
    /// Coats in contact, `bond.in_contact` (h < 2δ): the seed's set at Pe = 500, 1000, 3000.
    Contact,
    /// |f_lub| > threshold (kT/d): the seed's set at Pe = 100 with threshold 2×10³.
    ForceAbove(f64),
    /// Every sampled bond.
    All,
}

impl BondSubset {
    pub fn contains(&self, b: &Bond) -> bool {
        match *self {
            BondSubset::Contact => b.in_contact,
            BondSubset::ForceAbove(f) => b.f_lub.abs() > f,
            BondSubset::All => true,
        }
    }
}

/// How a subset is split into its compression and extension halves (docs/model.md §7.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// `bond.class`: lubrication force repulsive (pair approaching) = compression. The primary,
    /// [ASSUMED] rule.
    LubricationClass,
    /// Net normal force f_total = f_lub + f_spring > 0 (repulsive) = compression, ≤ 0 =
    /// extension: the alternative docs/model.md asks to report too.
    NetForceSign,
}

impl Split {
    pub fn is_compression(&self, b: &Bond) -> bool {
        match self {
            Split::LubricationClass => b.class == BondClass::Compression,
            Split::NetForceSign => b.f_total() > 0.0,
        }
    }
}

/// One half's sums over one sample (the only per-sample memory kept).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct HalfSample {
    count: usize,
    sxy: f64,
    n1: f64,
    n2: f64,
}

impl HalfSample {
    fn plus(&self, o: &HalfSample) -> HalfSample {
        HalfSample {
            count: self.count + o.count,
            sxy: self.sxy + o.sxy,
            n1: self.n1 + o.n1,
            n2: self.n2 + o.n2,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct SampleSums {
    /// Every bond of the sample, selected or not (for the fraction of all bonds).
    all_bonds: usize,
    /// [compression, extension].
    half: [HalfSample; 2],
}

/// Accumulates partial stress and fabric of one bond subset over many samples.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct PartialStress {
    subset: BondSubset,
    split: Split,
    samples: Vec<SampleSums>,
    /// Σ n nᵀ over every selected bond of every sample, [compression, extension].
    fabric: [Sym3; 2],
    /// Particle radii for the centre distance of the N₂ term (`None` = unit diameters).
    radii: Option<Vec<f64>>,
}

/// Mean over samples with its batch-means standard error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MeanErr {
    pub mean: f64,
    /// `None` when fewer than 2 blocks of ≥ 2 samples are available.
    pub err: Option<f64>,
    /// Number of blocks actually used for `err`.
    pub blocks: usize,
}

/// Mean of `values` and its standard error by batch means over contiguous blocks.
///
/// The number of blocks is b = min(`blocks`, ⌊n/2⌋), so each block holds m = ⌊n/b⌋ ≥ 2 samples;
/// the first b·m samples are used for the error and the last n − b·m (< m) are left out of it
/// (not out of the mean, which is over all n). With block means B_k and their average B̄,
/// err = √(Σ_k (B_k − B̄)² / (b (b − 1))). `err` is `None` when b < 2 (fewer than 4 samples).
/// Blocks must be longer than the correlation length for the error to be honest.
pub fn batch_means(values: &[f64], blocks: usize) -> Result<MeanErr, PartialError> {
    if blocks == 0 {
        return Err(PartialError::NoBlocks);
    }
    if values.is_empty() {
        return Err(PartialError::NoSamples);
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let b = blocks.min(n / 2);
    if b < 2 {
        return Ok(MeanErr {
            mean,
            err: None,
            blocks: b,
        });
    }
    let m = n / b;
    let block_means: Vec<f64> = values[..b * m]
        .chunks_exact(m)
        .map(|c| c.iter().sum::<f64>() / m as f64)
        .collect();
    let bbar = block_means.iter().sum::<f64>() / b as f64;
    let ss: f64 = block_means.iter().map(|x| (x - bbar).powi(2)).sum();
    Ok(MeanErr {
        mean,
        err: Some((ss / (b as f64 * (b as f64 - 1.0))).sqrt()),
        blocks: b,
    })
}

/// Ratio of means R = x̄/ȳ of two series sampled together (e.g. σxy and the realised shear
/// rate of a stress-controlled run: the viscosity ⟨σxy⟩/⟨γ̇⟩, not the mean of σxy/γ̇), with a
/// batch-means standard error by the delta method.
///
/// x̄ and ȳ are over all n samples. With the blocks of [`batch_means`] (b = min(`blocks`,
/// ⌊n/2⌋) blocks of m = ⌊n/b⌋ samples), block means X_k, Y_k and the residuals
/// D_k = X_k − R Y_k, err = √(Σ_k (D_k − D̄)² / (b (b − 1))) / |ȳ|: the standard error of x̄ − R ȳ
/// divided by ȳ. When y is constant it is the [`batch_means`] error of x/y. `err` is `None`
/// when b < 2. Errors: different lengths, an empty series, ȳ = 0 or not finite.
pub fn ratio_of_means(x: &[f64], y: &[f64], blocks: usize) -> Result<MeanErr, PartialError> {
    if x.len() != y.len() {
        return Err(PartialError::LengthMismatch {
            numerator: x.len(),
            denominator: y.len(),
        });
    }
    if blocks == 0 {
        return Err(PartialError::NoBlocks);
    }
    if x.is_empty() {
        return Err(PartialError::NoSamples);
    }
    let n = x.len();
    let x_bar = x.iter().sum::<f64>() / n as f64;
    let y_bar = y.iter().sum::<f64>() / n as f64;
    if !(y_bar.is_finite() && y_bar != 0.0) {
        return Err(PartialError::ZeroDenominator(y_bar));
    }
    let ratio = x_bar / y_bar;
    let b = blocks.min(n / 2);
    if b < 2 {
        return Ok(MeanErr {
            mean: ratio,
            err: None,
            blocks: b,
        });
    }
    let m = n / b;
    let residuals: Vec<f64> = x[..b * m]
        .chunks_exact(m)
        .zip(y[..b * m].chunks_exact(m))
        .map(|(xs, ys)| {
            let xk = xs.iter().sum::<f64>() / m as f64;
            let yk = ys.iter().sum::<f64>() / m as f64;
            xk - ratio * yk
        })
        .collect();
    let d_bar = residuals.iter().sum::<f64>() / b as f64;
    let ss: f64 = residuals.iter().map(|d| (d - d_bar).powi(2)).sum();
    Ok(MeanErr {
        mean: ratio,
        err: Some((ss / (b as f64 * (b as f64 - 1.0))).sqrt() / y_bar.abs()),
        blocks: b,
    })
}

/// Principal axis of a fabric tensor (docs/model.md §7.4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FabricAxis {
    /// F = Σ n nᵀ / (number of bonds), so its trace is 1.
    pub tensor: Sym3,
    /// Unit eigenvector of the largest eigenvalue, sign chosen with y > 0 (x > 0 when y = 0).
    pub axis: [f64; 3],
    /// atan2(y, x) of the axis in degrees from +x, in [0°, 180°): 135° is the compression axis
    /// x = −y and 45° the extension axis x = y. Arbitrary when the two largest eigenvalues are
    /// equal (isotropic fabric).
    pub angle_deg: f64,
}

impl FabricAxis {
    fn of(sum: &Sym3, count: usize) -> Option<FabricAxis> {
        if count == 0 {
            return None;
        }
        let tensor = sum.scaled(1.0 / count as f64);
        let axis = tensor.principal_axis();
        Some(FabricAxis {
            tensor,
            axis,
            angle_deg: axis[1].atan2(axis[0]).to_degrees(),
        })
    }
}

/// Table 1 row for one half (or the whole subset).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HalfResult {
    /// σ^S_xy/Pe = Σ sxy / (V Pe), averaged over samples ("visco" in Table 1).
    pub sigma_xy_over_pe: MeanErr,
    /// N₁^S/Pe = Σ n1 / (V Pe) = (σ^S_xx − σ^S_yy)/Pe.
    pub n1_over_pe: MeanErr,
    /// N₂^S/Pe = (σ^S_yy − σ^S_zz)/Pe = Σ −r f (n_y² − n_z²) / (V Pe), r = a_i + a_j + gap.
    pub n2_over_pe: MeanErr,
    /// Mean number of bonds of this half per sample.
    pub mean_bonds: f64,
    /// Bonds of this half / bonds of the subset, over all samples (`None` if the subset is empty).
    pub fraction_of_subset: Option<f64>,
    /// Bonds of this half / all sampled bonds, over all samples (`None` if there were no bonds).
    pub fraction_of_all_bonds: Option<f64>,
    /// Principal fabric axis of the accumulated fabric (`None` if the half is empty).
    pub fabric: Option<FabricAxis>,
}

/// Result of [`PartialStress::finish`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PartialStressResult {
    pub subset: BondSubset,
    pub split: Split,
    pub samples: usize,
    pub compression: HalfResult,
    pub extension: HalfResult,
    /// The whole subset (compression + extension).
    pub total: HalfResult,
    /// mean ext N₁ / mean total N₁: the seed says ≈ 2/3 (§9.2 item 6). `None` if total N₁ = 0.
    pub extension_n1_share: Option<f64>,
}

impl PartialStress {
    /// Appends the samples of a later stretch of the same run (same subset, split and radii),
    /// as if they had been added here: the per-sample sums follow these, the fabric sums add.
    pub fn append(&mut self, later: &PartialStress) -> Result<(), PartialError> {
        if self.subset != later.subset || self.split != later.split || self.radii != later.radii {
            return Err(PartialError::NotTheSameSubset);
        }
        self.samples.extend_from_slice(&later.samples);
        for (a, b) in self.fabric.iter_mut().zip(&later.fabric) {
            a.add_assign(b);
        }
        Ok(())
    }

    /// A new accumulator; `ForceAbove` needs a finite threshold ≥ 0.
    pub fn new(subset: BondSubset, split: Split) -> Result<PartialStress, PartialError> {
        if let BondSubset::ForceAbove(f) = subset {
            if !(f.is_finite() && f >= 0.0) {
                return Err(PartialError::BadThreshold(f));
            }
        }
        Ok(PartialStress {
            subset,
            split,
            samples: Vec::new(),
            fabric: [Sym3::default(); 2],
            radii: None,
        })
    }

    /// Uses the particles' radii (in d, all finite and > 0) for the centre distance
    /// r = a_i + a_j + gap of the N₂ term; without, r = 1 + gap (unit diameters). Radii 1/2
    /// give the unit-diameter sums bit for bit. `sxy` and `n1` come from the bonds as stored.
    pub fn with_radii(mut self, radii: &[f64]) -> Result<PartialStress, PartialError> {
        check_radii(radii, radii.len())?;
        self.radii = Some(radii.to_vec());
        Ok(self)
    }

    pub fn samples(&self) -> usize {
        self.samples.len()
    }

    /// Adds one sample's bonds. Each selected bond adds to its half: one to the count, its
    /// stored V·σ contributions `sxy` = −r f n_x n_y and `n1` = −r f (n_x² − n_y²) (f = f_total,
    /// docs/model.md §7.1), −r f (n_y² − n_z²) with the centre distance r = a_i + a_j + gap
    /// ([`Self::with_radii`]; 1 + gap by default) to the N₂ sum, and n nᵀ to the fabric. A bond
    /// with a non-finite field, or without radii, is an error and the sample is not added.
    pub fn add_sample(&mut self, bonds: &[Bond]) -> Result<(), PartialError> {
        let mut s = SampleSums {
            all_bonds: bonds.len(),
            ..SampleSums::default()
        };
        let mut fabric = [Sym3::default(); 2];
        for b in bonds {
            let finite = [b.gap, b.f_lub, b.f_spring, b.sxy, b.n1]
                .iter()
                .chain(&b.n)
                .all(|x| x.is_finite());
            if !finite {
                return Err(PartialError::NonFiniteBond { i: b.i, j: b.j });
            }
            if !self.subset.contains(b) {
                continue;
            }
            let k = if self.split.is_compression(b) { 0 } else { 1 };
            let r = centre_distance(b, self.radii.as_deref())?;
            let h = &mut s.half[k];
            h.count += 1;
            h.sxy += b.sxy;
            h.n1 += b.n1;
            h.n2 += -r * b.f_total() * (b.n[1] * b.n[1] - b.n[2] * b.n[2]);
            fabric[k].add_assign(&Sym3::dyad(1.0, b.n, b.n));
        }
        for (acc, f) in self.fabric.iter_mut().zip(&fabric) {
            acc.add_assign(f);
        }
        self.samples.push(s);
        Ok(())
    }

    /// Table 1 numbers for each half and the whole subset: per-sample values Σ/(V Pe) averaged
    /// over samples, errors by [`batch_means`] over `blocks` contiguous blocks (`volume` = box
    /// volume in d³, `pe` = the Péclet number used to normalise, both > 0).
    pub fn finish(
        &self,
        volume: f64,
        pe: f64,
        blocks: usize,
    ) -> Result<PartialStressResult, PartialError> {
        for (what, value) in [("volume", volume), ("pe", pe)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(PartialError::BadScale { what, value });
            }
        }
        if blocks == 0 {
            return Err(PartialError::NoBlocks);
        }
        if self.samples.is_empty() {
            return Err(PartialError::NoSamples);
        }
        let all_bonds: usize = self.samples.iter().map(|s| s.all_bonds).sum();
        let subset_bonds: usize = self
            .samples
            .iter()
            .map(|s| s.half[0].count + s.half[1].count)
            .sum();
        let mut total_fabric = self.fabric[0];
        total_fabric.add_assign(&self.fabric[1]);
        let scale = 1.0 / (volume * pe);
        let half = |pick: fn(&SampleSums) -> HalfSample, fabric: &Sym3| {
            let per: Vec<HalfSample> = self.samples.iter().map(pick).collect();
            half_result(&per, fabric, scale, blocks, subset_bonds, all_bonds)
        };
        let compression = half(|s| s.half[0], &self.fabric[0])?;
        let extension = half(|s| s.half[1], &self.fabric[1])?;
        let total = half(|s| s.half[0].plus(&s.half[1]), &total_fabric)?;
        let tn1 = total.n1_over_pe.mean;
        Ok(PartialStressResult {
            subset: self.subset,
            split: self.split,
            samples: self.samples.len(),
            compression,
            extension,
            total,
            extension_n1_share: (tn1 != 0.0).then(|| extension.n1_over_pe.mean / tn1),
        })
    }
}

/// One Table 1 row from per-sample sums: each per-sample value is multiplied by
/// `scale` = 1/(V Pe) before [`batch_means`].
fn half_result(
    per: &[HalfSample],
    fabric: &Sym3,
    scale: f64,
    blocks: usize,
    subset_bonds: usize,
    all_bonds: usize,
) -> Result<HalfResult, PartialError> {
    let series = |g: fn(&HalfSample) -> f64| {
        let v: Vec<f64> = per.iter().map(|h| g(h) * scale).collect();
        batch_means(&v, blocks)
    };
    let count: usize = per.iter().map(|h| h.count).sum();
    let ratio = |den: usize| (den > 0).then(|| count as f64 / den as f64);
    Ok(HalfResult {
        sigma_xy_over_pe: series(|h| h.sxy)?,
        n1_over_pe: series(|h| h.n1)?,
        n2_over_pe: series(|h| h.n2)?,
        mean_bonds: count as f64 / per.len() as f64,
        fraction_of_subset: ratio(subset_bonds),
        fraction_of_all_bonds: ratio(all_bonds),
        fabric: FabricAxis::of(fabric, count),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bond with sxy and n1 from the Bond formulas, r = 1 + gap, f = f_lub + f_spring.
    fn bond(gap: f64, n: [f64; 3], f_lub: f64, f_spring: f64, in_contact: bool) -> Bond {
        let r = 1.0 + gap;
        let f = f_lub + f_spring;
        Bond {
            i: 0,
            j: 1,
            gap,
            n,
            f_lub,
            f_spring,
            in_contact,
            class: if f_lub > 0.0 {
                BondClass::Compression
            } else {
                BondClass::Extension
            },
            sxy: -r * f * n[0] * n[1],
            n1: -r * f * (n[0] * n[0] - n[1] * n[1]),
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + b.abs())
    }

    /// Table 1 signs for a hand-built bond set.
    ///
    /// Compression bond: n = (0.8, −0.6) (i→j), i.e. the line through (−0.8, 0.6), at 143.13°,
    /// just "below" the compression axis at 135° (|n_x| > |n_y|). Repulsive: f_lub = 100,
    /// f_spring = 50, f = 150, gap 0.01 so r = 1.01. Then n_x n_y = −0.48 and n_x² − n_y² = +0.28:
    ///   sxy = −1.01·150·(−0.48) = +72.72 (σ_xy > 0), n1 = −1.01·150·0.28 = −42.42 (N₁ < 0),
    ///   N₂ term −r f (n_y² − n_z²) = −1.01·150·0.36 = −54.54.
    /// Extension bond: n = (0.6, 0.8) at 53.13°, just above the extension axis at 45°
    /// (n_y > n_x). Attractive: f_lub = −80, no spring, gap 0.1 so r = 1.1. n_x n_y = +0.48,
    /// n_x² − n_y² = −0.28:
    ///   sxy = −1.1·(−80)·0.48 = +42.24 (σ_xy > 0), n1 = −1.1·(−80)·(−0.28) = −24.64 (N₁ < 0),
    ///   N₂ term −1.1·(−80)·0.64 = +56.32.
    /// So both halves thicken and, with these tilts, both give N₁ < 0, as in Table 1 at
    /// Pe ≥ 500. V = 10, Pe = 2 divide everything by 20. Ext N₁ share = 24.64/67.06.
    #[test]
    fn table1_signs_for_a_hand_built_bond_set() {
        let comp = bond(0.01, [0.8, -0.6, 0.0], 100.0, 50.0, true);
        let ext = bond(0.1, [0.6, 0.8, 0.0], -80.0, 0.0, true);
        let outside = bond(0.2, [1.0, 0.0, 0.0], 5.0, 0.0, false);
        let mut acc = PartialStress::new(BondSubset::Contact, Split::LubricationClass).unwrap();
        acc.add_sample(&[comp, ext, outside]).unwrap();
        let res = acc.finish(10.0, 2.0, 4).unwrap();
        let (c, e, t) = (res.compression, res.extension, res.total);

        assert!(close(c.sigma_xy_over_pe.mean, 72.72 / 20.0), "{c:?}");
        assert!(close(c.n1_over_pe.mean, -42.42 / 20.0), "{c:?}");
        assert!(close(c.n2_over_pe.mean, -54.54 / 20.0), "{c:?}");
        assert!(close(e.sigma_xy_over_pe.mean, 42.24 / 20.0), "{e:?}");
        assert!(close(e.n1_over_pe.mean, -24.64 / 20.0), "{e:?}");
        assert!(close(e.n2_over_pe.mean, 56.32 / 20.0), "{e:?}");
        assert!(c.sigma_xy_over_pe.mean > 0.0 && e.sigma_xy_over_pe.mean > 0.0);
        assert!(close(t.sigma_xy_over_pe.mean, (72.72 + 42.24) / 20.0));
        assert!(close(t.n1_over_pe.mean, -(42.42 + 24.64) / 20.0));
        assert!(close(res.extension_n1_share.unwrap(), 24.64 / 67.06));
        // One sample: no error bar.
        assert_eq!(c.sigma_xy_over_pe.err, None);

        // Counts and fractions: 2 of 3 bonds are in contact.
        assert_eq!((c.mean_bonds, e.mean_bonds, t.mean_bonds), (1.0, 1.0, 2.0));
        assert_eq!(c.fraction_of_subset, Some(0.5));
        assert_eq!(t.fraction_of_subset, Some(1.0));
        assert!(close(t.fraction_of_all_bonds.unwrap(), 2.0 / 3.0));

        // Fabric of one bond: the axis is ±n exactly, with y > 0.
        let cf = c.fabric.unwrap();
        assert!(close(cf.axis[0], -0.8) && close(cf.axis[1], 0.6), "{cf:?}");
        assert!(close(cf.angle_deg, 180.0 - 0.75f64.atan().to_degrees()));
        assert!(cf.angle_deg > 135.0, "compression axis below x = −y");
        let ef = e.fabric.unwrap();
        assert!(close(ef.axis[0], 0.6) && close(ef.axis[1], 0.8), "{ef:?}");
        assert!(close(ef.angle_deg, (4.0f64 / 3.0).atan().to_degrees()));
        assert!(ef.angle_deg > 45.0, "extension axis above x = y");
        assert!(close(cf.tensor.trace(), 1.0));
    }

    #[test]
    fn fabric_axis_of_several_bonds_is_their_bisector() {
        // Unit vectors at θ₁, θ₂ in the xy plane: Σ n nᵀ = I_xy + ½ Σ (cos 2θ, sin 2θ) terms, so
        // the principal axis is at (θ₁ + θ₂)/2 = 145° and F_xx = (cos²140° + cos²150°)/2.
        let at = |deg: f64| {
            let t = deg.to_radians();
            [t.cos(), t.sin(), 0.0]
        };
        let mut acc = PartialStress::new(BondSubset::All, Split::LubricationClass).unwrap();
        acc.add_sample(&[bond(0.0, at(140.0), 10.0, 0.0, false)])
            .unwrap();
        acc.add_sample(&[bond(0.0, at(-30.0), 20.0, 0.0, false)])
            .unwrap();
        let res = acc.finish(1.0, 1.0, 1).unwrap();
        let f = res.compression.fabric.unwrap();
        assert!((f.angle_deg - 145.0).abs() < 1e-10, "{f:?}");
        let expect_xx =
            (140f64.to_radians().cos().powi(2) + 150f64.to_radians().cos().powi(2)) / 2.0;
        assert!(close(f.tensor.xx(), expect_xx));
        assert!(res.extension.fabric.is_none());
        assert_eq!(res.extension.fraction_of_subset, Some(0.0));
        assert_eq!(res.extension_n1_share, Some(0.0));
    }

    #[test]
    fn net_force_split_differs_when_a_spring_flips_the_sign() {
        // Separating pair (f_lub = −10, class Extension) whose compressed coat spring pushes
        // harder (f_spring = 30): f_total = +20 is repulsive, so NetForceSign calls it compression.
        let flipped = bond(0.005, [0.6, 0.8, 0.0], -10.0, 30.0, true);
        assert_eq!(flipped.class, BondClass::Extension);
        let plain = bond(0.005, [0.8, -0.6, 0.0], 40.0, 30.0, true);
        let bonds = [plain, flipped];

        let by = |split| {
            let mut acc = PartialStress::new(BondSubset::Contact, split).unwrap();
            acc.add_sample(&bonds).unwrap();
            acc.finish(1.0, 1.0, 1).unwrap()
        };
        let lub = by(Split::LubricationClass);
        let net = by(Split::NetForceSign);
        assert_eq!(
            (lub.compression.mean_bonds, lub.extension.mean_bonds),
            (1.0, 1.0)
        );
        assert_eq!(
            (net.compression.mean_bonds, net.extension.mean_bonds),
            (2.0, 0.0)
        );
        // The flipped bond's sxy = −1.005·20·0.48 < 0 moves from extension to compression.
        let s_flip = -1.005 * 20.0 * 0.48;
        assert!(close(lub.extension.sigma_xy_over_pe.mean, s_flip));
        assert!(close(
            net.compression.sigma_xy_over_pe.mean,
            lub.compression.sigma_xy_over_pe.mean + s_flip
        ));
        // The whole subset does not depend on the split.
        assert_eq!(lub.total, net.total);
    }

    #[test]
    fn force_threshold_selects_on_lubrication_magnitude() {
        let mut acc =
            PartialStress::new(BondSubset::ForceAbove(50.0), Split::LubricationClass).unwrap();
        let bonds = [
            bond(0.1, [1.0, 0.0, 0.0], 60.0, 0.0, false),
            bond(0.1, [0.0, 1.0, 0.0], -70.0, 0.0, false),
            bond(0.1, [0.0, 0.0, 1.0], 50.0, 1000.0, true), // |f_lub| = 50 is not > 50
        ];
        acc.add_sample(&bonds).unwrap();
        let res = acc.finish(1.0, 1.0, 1).unwrap();
        assert_eq!(
            (res.compression.mean_bonds, res.extension.mean_bonds),
            (1.0, 1.0)
        );
        assert!(close(res.total.fraction_of_all_bonds.unwrap(), 2.0 / 3.0));
    }

    #[test]
    fn batch_mean_errors_on_a_hand_made_series() {
        // 1..8 in 4 blocks: block means 1.5, 3.5, 5.5, 7.5, mean 4.5,
        // err = √((9 + 1 + 1 + 9) / (4·3)) = √(5/3).
        let v: Vec<f64> = (1..=8).map(f64::from).collect();
        let m = batch_means(&v, 4).unwrap();
        assert_eq!(m.mean, 4.5);
        assert_eq!(m.blocks, 4);
        assert!(close(m.err.unwrap(), (5.0f64 / 3.0).sqrt()));
        // Asking for 10 blocks of 8 samples gives 4 blocks of 2.
        assert_eq!(batch_means(&v, 10).unwrap(), m);
        // 9 samples in 4 blocks of 2: the 9th is left out of the error, not the mean.
        let mut v9 = v.clone();
        v9.push(100.0);
        let m9 = batch_means(&v9, 4).unwrap();
        assert!(close(m9.mean, 136.0 / 9.0));
        assert!(close(m9.err.unwrap(), (5.0f64 / 3.0).sqrt()));
        // 1..6 in 2 blocks: block means 2, 5, err = √(4.5/2) = 1.5.
        let m2 = batch_means(&v[..6], 2).unwrap();
        assert!(close(m2.err.unwrap(), 1.5));
        // Three samples make at most one block of 2: no error.
        let m1 = batch_means(&v[..3], 4).unwrap();
        assert_eq!((m1.mean, m1.err, m1.blocks), (2.0, None, 1));
        assert_eq!(batch_means(&v, 0), Err(PartialError::NoBlocks));
        assert_eq!(batch_means(&[], 2), Err(PartialError::NoSamples));
    }

    #[test]
    fn finish_uses_batch_means_of_the_per_sample_values() {
        // Sample k has one compression bond with V·σxy = k (k = 1..8); V Pe = 2.
        let mut acc = PartialStress::new(BondSubset::All, Split::LubricationClass).unwrap();
        for k in 1..=8 {
            let mut b = bond(0.0, [0.8, -0.6, 0.0], 1.0, 0.0, false);
            b.sxy = f64::from(k);
            acc.add_sample(&[b]).unwrap();
        }
        let res = acc.finish(1.0, 2.0, 4).unwrap();
        let s = res.compression.sigma_xy_over_pe;
        assert!(close(s.mean, 2.25));
        assert!(close(s.err.unwrap(), (5.0f64 / 3.0).sqrt() / 2.0));
        assert_eq!(res.extension.sigma_xy_over_pe.err, Some(0.0));
        assert_eq!(res.samples, 8);
    }

    #[test]
    fn appending_a_later_stretch_equals_adding_its_samples_here() {
        // samples 1..3 in one accumulator and 4..8 in another, appended: the whole run's
        // batch means (mean 2.25, err √(5/3)/2 as above) to the last bit, and its fabric up
        // to the order of the sum
        let sample = |k: u32| {
            let mut b = bond(0.0, [0.8, -0.6, 0.0], 1.0, 0.0, false);
            b.sxy = f64::from(k);
            let mut e = bond(0.1, [0.6, 0.8, 0.0], -f64::from(k), 0.0, true);
            e.sxy = -0.5 * f64::from(k);
            [b, e]
        };
        let new = || PartialStress::new(BondSubset::All, Split::LubricationClass).unwrap();
        let (mut whole, mut first, mut later) = (new(), new(), new());
        for k in 1..=8 {
            whole.add_sample(&sample(k)).unwrap();
            if k <= 3 { &mut first } else { &mut later }
                .add_sample(&sample(k))
                .unwrap();
        }
        first.append(&later).unwrap();
        let (got, want) = (
            first.finish(1.0, 2.0, 4).unwrap(),
            whole.finish(1.0, 2.0, 4).unwrap(),
        );
        assert_eq!(got.samples, 8);
        for (g, w) in [
            (got.compression, want.compression),
            (got.extension, want.extension),
            (got.total, want.total),
        ] {
            assert_eq!(g.sigma_xy_over_pe, w.sigma_xy_over_pe);
            assert_eq!((g.n1_over_pe, g.n2_over_pe), (w.n1_over_pe, w.n2_over_pe));
            let (gf, wf) = (g.fabric.unwrap(), w.fabric.unwrap());
            for (a, b) in gf.tensor.0.iter().zip(wf.tensor.0) {
                assert!((a - b).abs() < 1e-12, "{a} vs {b}");
            }
        }
        assert_eq!(got.extension_n1_share, want.extension_n1_share);
        assert!(close(want.compression.sigma_xy_over_pe.mean, 2.25));
        // another subset does not append
        let other = PartialStress::new(BondSubset::Contact, Split::LubricationClass).unwrap();
        assert_eq!(first.append(&other), Err(PartialError::NotTheSameSubset));
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            PartialStress::new(BondSubset::ForceAbove(f64::NAN), Split::NetForceSign),
            Err(PartialError::BadThreshold(_))
        ));
        assert_eq!(
            PartialStress::new(BondSubset::ForceAbove(-1.0), Split::NetForceSign).err(),
            Some(PartialError::BadThreshold(-1.0))
        );
        let mut acc = PartialStress::new(BondSubset::All, Split::NetForceSign).unwrap();
        assert_eq!(
            acc.finish(1.0, 1.0, 1).unwrap_err(),
            PartialError::NoSamples
        );
        let mut b = bond(0.0, [1.0, 0.0, 0.0], 1.0, 0.0, false);
        b.f_lub = f64::NAN;
        assert_eq!(
            acc.add_sample(&[b]),
            Err(PartialError::NonFiniteBond { i: 0, j: 1 })
        );
        assert_eq!(acc.samples(), 0);
        acc.add_sample(&[]).unwrap();
        assert!(matches!(
            acc.finish(0.0, 1.0, 1),
            Err(PartialError::BadScale { what: "volume", .. })
        ));
        assert!(matches!(
            acc.finish(1.0, f64::INFINITY, 1),
            Err(PartialError::BadScale { what: "pe", .. })
        ));
        assert_eq!(acc.finish(1.0, 1.0, 0).unwrap_err(), PartialError::NoBlocks);
        // An empty sample: zero stress, no fabric, no fractions.
        let res = acc.finish(1.0, 1.0, 1).unwrap();
        assert_eq!(res.total.sigma_xy_over_pe.mean, 0.0);
        assert_eq!(res.total.fabric, None);
        assert_eq!(res.total.fraction_of_all_bonds, None);
        assert_eq!(res.extension_n1_share, None);
    }

    #[test]
    fn ratio_of_means_is_the_ratio_of_the_means_with_a_delta_method_error() {
        // x = 1..8, y = 1, 1, 2, 2, 3, 3, 4, 4: x̄ = 4.5, ȳ = 2.5, R = 1.8 (the mean of x/y
        // would be (1 + 2 + 1.5 + 2 + 5/3 + 2 + 1.75 + 2)/8 = 1.7396).
        let x: Vec<f64> = (1..=8).map(f64::from).collect();
        let y = [1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 4.0, 4.0];
        let r = ratio_of_means(&x, &y, 4).unwrap();
        assert_eq!(r.mean, 4.5 / 2.5);
        // blocks of 2: X = 1.5, 3.5, 5.5, 7.5, Y = 1, 2, 3, 4, D = X − 1.8 Y = −0.3, −0.1, 0.1,
        // 0.3; D̄ = 0, Σ D² = 0.2, err = √(0.2/12)/2.5
        assert_eq!(r.blocks, 4);
        assert!(close(r.err.unwrap(), (0.2f64 / 12.0).sqrt() / 2.5));
        // y exactly proportional to x: R is exact and the error vanishes
        let y2: Vec<f64> = x.iter().map(|v| 0.5 * v).collect();
        let r2 = ratio_of_means(&x, &y2, 4).unwrap();
        assert_eq!(r2.mean, 2.0);
        assert!(r2.err.unwrap() < 1e-15);
        // a constant denominator: the batch-means error of x/c
        let c = vec![4.0; 8];
        let r3 = ratio_of_means(&x, &c, 4).unwrap();
        let xc: Vec<f64> = x.iter().map(|v| v / 4.0).collect();
        let b = batch_means(&xc, 4).unwrap();
        assert!(close(r3.mean, b.mean) && close(r3.err.unwrap(), b.err.unwrap()));
        // too few samples for an error; bad input
        assert_eq!(ratio_of_means(&x[..3], &y[..3], 4).unwrap().err, None);
        assert!(matches!(
            ratio_of_means(&x, &y[..7], 4),
            Err(PartialError::LengthMismatch {
                numerator: 8,
                denominator: 7
            })
        ));
        assert_eq!(ratio_of_means(&[], &[], 4), Err(PartialError::NoSamples));
        assert_eq!(ratio_of_means(&x, &y, 0), Err(PartialError::NoBlocks));
        assert_eq!(
            ratio_of_means(&[1.0, 2.0], &[1.0, -1.0], 1),
            Err(PartialError::ZeroDenominator(0.0))
        );
    }

    /// The N₂ term uses r = a_i + a_j + gap: one bond between radii 0.5 and 0.7 at gap 0.01
    /// (r = 1.21) along n = (0, 0.6, 0.8) with f = 10: −r f (n_y² − n_z²) = −12.1·(−0.28) =
    /// 3.388. Radii 0.5 reproduce the default bit for bit.
    #[test]
    fn radii_enter_the_n2_term() {
        let b = bond(0.01, [0.0, 0.6, 0.8], 10.0, 0.0, true);
        let run = |acc: PartialStress| {
            let mut acc = acc;
            acc.add_sample(&[b]).unwrap();
            acc.finish(1.0, 1.0, 1).unwrap().total.n2_over_pe.mean
        };
        let new = || PartialStress::new(BondSubset::All, Split::LubricationClass).unwrap();
        let bi = run(new().with_radii(&[0.5, 0.7]).unwrap());
        assert!(close(bi, 1.21 * 10.0 * 0.28), "{bi}");
        let unit = run(new());
        assert!(close(unit, 1.01 * 10.0 * 0.28));
        assert_eq!(
            run(new().with_radii(&[0.5, 0.5]).unwrap()).to_bits(),
            unit.to_bits()
        );
        // a bond to a particle without a radius, bad radii
        let mut acc = new().with_radii(&[0.5]).unwrap();
        assert!(matches!(
            acc.add_sample(&[b]),
            Err(PartialError::Radii(RadiiError::BondIndex { .. }))
        ));
        assert!(new().with_radii(&[0.5, -1.0]).is_err());
    }
}
