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

/// Collects the production-window series.
#[derive(Clone, Debug, Default)]
pub struct SummaryAccumulator {
    warmup_strain: f64,
    n_particles: usize,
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
    /// Mean background-drag power over mean shear power σxy·γ̇ (physics.md §4 diagnostic).
    pub background_drag_power_fraction: f64,
    pub samples: usize,
}

pub const BLOCKS: usize = 10;

impl SummaryAccumulator {
    pub fn new(warmup_strain: f64, n_particles: usize) -> Self {
        SummaryAccumulator {
            warmup_strain,
            n_particles,
            ..Default::default()
        }
    }

    fn series_mut(&mut self) -> [&mut Vec<f64>; 9] {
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
        ]
    }

    /// The collected series, for a checkpoint (in [`Self::series_mut`]'s order, the one
    /// place that lists them).
    pub fn to_series(&self) -> Vec<Vec<f64>> {
        let mut me = self.clone();
        me.series_mut().into_iter().map(std::mem::take).collect()
    }

    /// Rebuilds an accumulator from [`Self::to_series`]; `None` if the count does not match.
    pub fn from_series(
        warmup_strain: f64,
        n_particles: usize,
        series: Vec<Vec<f64>>,
    ) -> Option<Self> {
        let mut acc = SummaryAccumulator::new(warmup_strain, n_particles);
        if series.len() != 9 {
            return None;
        }
        for (dst, src) in acc.series_mut().into_iter().zip(series) {
            *dst = src;
        }
        Some(acc)
    }

    pub fn numbers(&self) -> SummaryNumbers {
        let v = batch_means(&self.viscosity, BLOCKS);
        SummaryNumbers {
            viscosity: v,
            relative_viscosity: Estimate {
                mean: 1.0 + RELATIVE_VISCOSITY_FACTOR * v.mean,
                err: RELATIVE_VISCOSITY_FACTOR * v.err,
            },
            n1_over_pe: batch_means(&self.n1_over_pe, BLOCKS),
            n2_over_pe: batch_means(&self.n2_over_pe, BLOCKS),
            brownian_viscosity: batch_means(&self.brownian_viscosity, BLOCKS),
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
}
