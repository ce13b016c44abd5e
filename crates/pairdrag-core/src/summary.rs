//! Online accumulator of the production-window means reported in summary.json
//! (design.md §5). Samples with strain ≥ warmup_strain are kept as scalar series; the standard
//! error of each mean is from batch means: the series is cut into B = 10 contiguous blocks
//! (fewer when there are fewer than 20 samples: every block holds at least two; below four
//! samples the error is NaN), SE = sd(block means)/√B, which accounts for the
//! correlation between neighbouring samples as long as a block is longer than the
//! correlation strain.

use crate::observe::{Observer, ObserverError, Sample};
use crate::units::RELATIVE_VISCOSITY_FACTOR;

/// Mean and standard error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    pub mean: f64,
    pub err: f64,
}

/// Batch-means estimate over `blocks` contiguous blocks (NaN error below two blocks).
pub fn batch_means(series: &[f64], blocks: usize) -> Estimate {
    let n = series.len();
    if n == 0 {
        return Estimate {
            mean: f64::NAN,
            err: f64::NAN,
        };
    }
    let mean = series.iter().sum::<f64>() / n as f64;
    // at least two samples per block, so a block mean is never a single correlated sample
    let b = blocks.min(n / 2);
    if b < 2 {
        return Estimate {
            mean,
            err: f64::NAN,
        };
    }
    let means: Vec<f64> = (0..b)
        .map(|k| {
            let (lo, hi) = (k * n / b, (k + 1) * n / b);
            series[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
        })
        .collect();
    let mb = means.iter().sum::<f64>() / b as f64;
    let var = means.iter().map(|m| (m - mb) * (m - mb)).sum::<f64>() / (b - 1) as f64;
    Estimate {
        mean,
        err: (var / b as f64).sqrt(),
    }
}

/// Ratio-of-means estimate ⟨a⟩/⟨b⟩ over `blocks` contiguous blocks: the mean is Σa/Σb, the
/// error sd(block ratios)/√B (NaN below two blocks). Used for stress-controlled runs, whose
/// viscosity is ⟨σxy⟩/⟨γ̇⟩ rather than the mean of σxy/γ̇.
pub fn ratio_of_means(a: &[f64], b: &[f64], blocks: usize) -> Estimate {
    let n = a.len().min(b.len());
    let mean = a[..n].iter().sum::<f64>() / b[..n].iter().sum::<f64>();
    let nb = blocks.min(n / 2);
    if nb < 2 {
        return Estimate {
            mean,
            err: f64::NAN,
        };
    }
    let ratios: Vec<f64> = (0..nb)
        .map(|k| {
            let (lo, hi) = (k * n / nb, (k + 1) * n / nb);
            a[lo..hi].iter().sum::<f64>() / b[lo..hi].iter().sum::<f64>()
        })
        .collect();
    let m = ratios.iter().sum::<f64>() / nb as f64;
    let var = ratios.iter().map(|r| (r - m) * (r - m)).sum::<f64>() / (nb - 1) as f64;
    Estimate {
        mean,
        err: (var / nb as f64).sqrt(),
    }
}

/// Collects the production-window series.
#[derive(Clone, Debug, Default)]
pub struct SummaryAccumulator {
    warmup_strain: f64,
    n_particles: usize,
    /// Stress control: report ⟨σ⟩/⟨γ̇⟩ instead of ⟨σ/γ̇⟩ (set by the caller).
    pub stress_controlled: bool,
    pub viscosity: Vec<f64>,
    pub n1_over_pe: Vec<f64>,
    pub n2_over_pe: Vec<f64>,
    pub brownian_viscosity: Vec<f64>,
    pub contact_fraction: Vec<f64>,
    pub contact_coordination: Vec<f64>,
    pub bonds_per_particle: Vec<f64>,
    pub background_drag_power: Vec<f64>,
    /// σxy·γ̇: the power the imposed shear puts in (per volume).
    pub shear_power: Vec<f64>,
    /// The sampled steps' shear rate γ̇τ_a, and σxy, N₁, N₂, σxy^B (kT/d³), for the
    /// ratio-of-means estimates of stress control.
    pub shear_rate: Vec<f64>,
    pub sigma_xy: Vec<f64>,
    pub sigma_n1: Vec<f64>,
    pub sigma_n2: Vec<f64>,
    pub sigma_brownian_xy: Vec<f64>,
}

/// The means written to summary.json.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SummaryNumbers {
    pub viscosity: Estimate,
    pub relative_viscosity: Estimate,
    pub n1_over_pe: Estimate,
    pub n2_over_pe: Estimate,
    pub brownian_viscosity: Estimate,
    pub contact_fraction: Estimate,
    pub contact_coordination: Estimate,
    pub bonds_per_particle: Estimate,
    /// Mean shear rate γ̇τ_a (the imposed Pe under rate control).
    pub shear_rate: Estimate,
    /// Mean background-drag power over mean shear power σxy·γ̇ (physics.md §4 diagnostic).
    pub background_drag_power_fraction: f64,
    pub samples: usize,
}

pub const BLOCKS: usize = 10;
/// Number of series in a checkpoint.
const SERIES: usize = 14;

impl SummaryAccumulator {
    pub fn new(warmup_strain: f64, n_particles: usize) -> Self {
        SummaryAccumulator {
            warmup_strain,
            n_particles,
            ..Default::default()
        }
    }

    fn series_mut(&mut self) -> [&mut Vec<f64>; SERIES] {
        [
            &mut self.viscosity,
            &mut self.n1_over_pe,
            &mut self.n2_over_pe,
            &mut self.brownian_viscosity,
            &mut self.contact_fraction,
            &mut self.contact_coordination,
            &mut self.bonds_per_particle,
            &mut self.background_drag_power,
            &mut self.shear_power,
            &mut self.shear_rate,
            &mut self.sigma_xy,
            &mut self.sigma_n1,
            &mut self.sigma_n2,
            &mut self.sigma_brownian_xy,
        ]
    }

    /// The collected series, for a checkpoint (in [`Self::series_mut`]'s order, the one
    /// place that lists them).
    pub fn to_series(&self) -> Vec<Vec<f64>> {
        let mut me = self.clone();
        me.series_mut().into_iter().map(std::mem::take).collect()
    }

    /// Rebuilds an accumulator from [`Self::to_series`]; `None` if the count does not match.
    /// A checkpoint from before the stress-control series (9 series, rate control) loads
    /// with those series empty.
    pub fn from_series(
        warmup_strain: f64,
        n_particles: usize,
        series: Vec<Vec<f64>>,
    ) -> Option<Self> {
        let mut acc = SummaryAccumulator::new(warmup_strain, n_particles);
        if series.len() != SERIES && series.len() != 9 {
            return None;
        }
        for (dst, src) in acc.series_mut().into_iter().zip(series) {
            *dst = src;
        }
        Some(acc)
    }

    pub fn numbers(&self) -> SummaryNumbers {
        let ratio = |a: &[f64]| ratio_of_means(a, &self.shear_rate, BLOCKS);
        let sc = self.stress_controlled;
        let v = if sc {
            ratio(&self.sigma_xy)
        } else {
            batch_means(&self.viscosity, BLOCKS)
        };
        SummaryNumbers {
            viscosity: v,
            relative_viscosity: Estimate {
                mean: 1.0 + RELATIVE_VISCOSITY_FACTOR * v.mean,
                err: RELATIVE_VISCOSITY_FACTOR * v.err,
            },
            n1_over_pe: if sc {
                ratio(&self.sigma_n1)
            } else {
                batch_means(&self.n1_over_pe, BLOCKS)
            },
            n2_over_pe: if sc {
                ratio(&self.sigma_n2)
            } else {
                batch_means(&self.n2_over_pe, BLOCKS)
            },
            brownian_viscosity: if sc {
                ratio(&self.sigma_brownian_xy)
            } else {
                batch_means(&self.brownian_viscosity, BLOCKS)
            },
            shear_rate: batch_means(&self.shear_rate, BLOCKS),
            contact_fraction: batch_means(&self.contact_fraction, BLOCKS),
            contact_coordination: batch_means(&self.contact_coordination, BLOCKS),
            bonds_per_particle: batch_means(&self.bonds_per_particle, BLOCKS),
            background_drag_power_fraction: batch_means(&self.background_drag_power, BLOCKS).mean
                / batch_means(&self.shear_power, BLOCKS).mean,
            samples: self.viscosity.len(),
        }
    }
}

impl Observer for SummaryAccumulator {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        if s.strain < self.warmup_strain - 1e-12 {
            return Ok(());
        }
        let contacts = s.bonds.iter().filter(|b| b.in_contact).count() as f64;
        let bonds = s.bonds.len() as f64;
        self.viscosity.push(s.viscosity());
        self.n1_over_pe.push(s.n1_over_pe());
        self.n2_over_pe.push(s.n2_over_pe());
        self.brownian_viscosity.push(s.stress.brownian.xy / s.pe);
        self.contact_fraction
            .push(if bonds > 0.0 { contacts / bonds } else { 0.0 });
        self.contact_coordination
            .push(2.0 * contacts / self.n_particles as f64);
        self.bonds_per_particle
            .push(2.0 * bonds / self.n_particles as f64);
        self.background_drag_power.push(s.background_drag_power);
        self.shear_power.push(s.stress.total().xy * s.pe);
        let total = s.stress.total();
        self.shear_rate.push(s.pe);
        self.sigma_xy.push(total.xy);
        self.sigma_n1.push(total.n1());
        self.sigma_n2.push(total.n2());
        self.sigma_brownian_xy.push(s.stress.brownian.xy);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batch_means_of_known_series() {
        // blocks of a 0,1,…,19 series with 10 blocks: block means 0.5, 2.5, …, 18.5
        let s: Vec<f64> = (0..20).map(|k| k as f64).collect();
        let e = batch_means(&s, 10);
        assert_eq!(e.mean, 9.5);
        // sd of 0.5..18.5 step 2 = 2·sqrt(55/6); SE = that/√10
        let want = 2.0 * (55.0f64 / 6.0).sqrt() / 10f64.sqrt();
        assert!((e.err - want).abs() < 1e-12);
        assert!(batch_means(&[1.0], 10).err.is_nan());
        assert!(batch_means(&[1.0, 2.0, 3.0], 10).err.is_nan());
        // 5 samples: 2 blocks [0, 1] and [2, 3, 4], means 0.5 and 3: SE = |3 − 0.5|/2
        let e = batch_means(&[0.0, 1.0, 2.0, 3.0, 4.0], 10);
        assert!((e.err - 1.25).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn ratio_of_means_of_known_series() {
        // a = 2b + noise-free: the ratio is exactly 2 in every block, error 0
        let b: Vec<f64> = (1..=20).map(|k| k as f64).collect();
        let a: Vec<f64> = b.iter().map(|x| 2.0 * x).collect();
        let e = ratio_of_means(&a, &b, 10);
        assert_eq!(e.mean, 2.0);
        assert_eq!(e.err, 0.0);
        // Σa/Σb, not the mean of a/b: a = [1, 1], b = [1, 3] gives 0.5 (mean of ratios 2/3)
        assert_eq!(ratio_of_means(&[1.0, 1.0], &[1.0, 3.0], 10).mean, 0.5);
        // 4 samples, 2 blocks: ratios 2/2 = 1 and 6/4 = 1.5; SE = sd/√2 = 0.25
        let e = ratio_of_means(&[1.0, 1.0, 3.0, 3.0], &[1.0, 1.0, 2.0, 2.0], 10);
        assert!((e.mean - 8.0 / 6.0).abs() < 1e-15);
        assert!((e.err - 0.25).abs() < 1e-15, "{e:?}");
    }
}
