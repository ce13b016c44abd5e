//! Online accumulator of the production-window means reported in summary.json
//! (docs/outputs.md). Samples with strain ≥ warmup_strain (time ≥ warmup_time at Pe = 0) are
//! kept as scalar series; the standard
//! error of each mean is from batch means: the series is cut into B = 10 contiguous blocks
//! (fewer when there are fewer than 20 samples: every block holds at least two; below four
//! samples the error is NaN), SE = sd(block means)/√B, which accounts for the
//! correlation between neighbouring samples as long as a block is longer than the
//! correlation strain.

use crate::config::Clock;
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

/// Time average per unit strain for stress control, where samples are spaced in strain and
/// the rate fluctuates: sample i (i ≥ 1) stands for the interval (t_{i−1}, t_i] of duration
/// w_i and strain Δγ_i. Returns Σ v_i w_i / Σ Δγ_i, i.e. ⟨v⟩_t/⟨γ̇⟩_t (for v = σxy, the
/// viscosity σxy/⟨γ̇⟩ of time averages), with the error sd(block values)/√B over contiguous
/// blocks (NaN below two blocks). Averaging σ/γ̇ or γ̇ per sample instead would weight
/// fast-flowing stretches by their strain, not their duration.
pub fn per_strain_time_average(v: &[f64], time: &[f64], strain: &[f64], blocks: usize) -> Estimate {
    let n = v.len().min(time.len()).min(strain.len());
    let term = |lo: usize, hi: usize| {
        let (mut num, mut den) = (0.0, 0.0);
        for i in lo.max(1)..hi {
            num += v[i] * (time[i] - time[i - 1]);
            den += strain[i] - strain[i - 1];
        }
        num / den
    };
    let mean = term(1, n);
    let nb = blocks.min(n.saturating_sub(1) / 2);
    if nb < 2 {
        return Estimate {
            mean,
            err: f64::NAN,
        };
    }
    let vals: Vec<f64> = (0..nb)
        .map(|k| term(1 + k * (n - 1) / nb, 1 + (k + 1) * (n - 1) / nb))
        .collect();
    let m = vals.iter().sum::<f64>() / nb as f64;
    let var = vals.iter().map(|r| (r - m) * (r - m)).sum::<f64>() / (nb - 1) as f64;
    Estimate {
        mean,
        err: (var / nb as f64).sqrt(),
    }
}

/// Time-averaged shear rate Δγ/Δt over the samples, with block errors (stress control).
pub fn mean_rate(time: &[f64], strain: &[f64], blocks: usize) -> Estimate {
    let ones = vec![1.0; time.len()];
    let inv = per_strain_time_average(&ones, time, strain, blocks);
    // Δt/Δγ per block → Δγ/Δt; the relative error carries over
    Estimate {
        mean: 1.0 / inv.mean,
        err: inv.err / (inv.mean * inv.mean),
    }
}

/// Collects the production-window series.
#[derive(Clone, Debug, Default)]
pub struct SummaryAccumulator {
    /// The warm-up on `clock`: samples before it are left out.
    warmup: f64,
    n_particles: usize,
    /// What the warm-up is measured in: strain, or time at Pe = 0 (set by the caller).
    pub clock: Clock,
    /// Stress control: report time averages ⟨σ⟩_t/⟨γ̇⟩_t (see [`per_strain_time_average`])
    /// instead of per-sample σ/Pe (set by the caller).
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
    /// The sampled steps' shear rate γ̇τ_a, time and strain, and σxy, N₁, N₂, σxy^B
    /// (kT/d³), for the time averages of stress control.
    pub shear_rate: Vec<f64>,
    pub time: Vec<f64>,
    pub strain: Vec<f64>,
    pub sigma_xy: Vec<f64>,
    pub sigma_n1: Vec<f64>,
    pub sigma_n2: Vec<f64>,
    pub sigma_brownian_xy: Vec<f64>,
    /// N₁ and N₂ of the Brownian stress alone (kT/d³).
    pub sigma_brownian_n1: Vec<f64>,
    pub sigma_brownian_n2: Vec<f64>,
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
    /// Mean background-drag power over mean shear power σxy·γ̇ (docs/model.md §4 diagnostic).
    pub background_drag_power_fraction: f64,
    /// The stress itself (kT/d³), batch means over the samples: σxy, N₁ = σxx − σyy,
    /// N₂ = σyy − σzz, total and Brownian part. At Pe = 0 the σ/Pe estimates above are NaN
    /// and these are what an equilibrium run reports. NaN when a resumed checkpoint from
    /// before these series lacks the early samples.
    pub stress: StressEstimates,
    pub samples: usize,
}

/// The stress estimates of [`SummaryNumbers::stress`] (kT/d³).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StressEstimates {
    pub xy: Estimate,
    pub n1: Estimate,
    pub n2: Estimate,
    pub brownian_xy: Estimate,
    pub brownian_n1: Estimate,
    pub brownian_n2: Estimate,
}

pub const BLOCKS: usize = 10;
/// Number of series in a checkpoint.
const SERIES: usize = 18;
/// Series in the checkpoints before the Brownian normal stresses (16) and before the
/// stress-control series (9): they load with the later series empty.
const EARLIER_SERIES: [usize; 2] = [16, 9];

impl SummaryAccumulator {
    /// Samples before `warmup` (on the run's clock, see [`Self::clock`]) are left out.
    pub fn new(warmup: f64, n_particles: usize) -> Self {
        SummaryAccumulator {
            warmup,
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
            &mut self.time,
            &mut self.strain,
            &mut self.sigma_xy,
            &mut self.sigma_n1,
            &mut self.sigma_n2,
            &mut self.sigma_brownian_xy,
            &mut self.sigma_brownian_n1,
            &mut self.sigma_brownian_n2,
        ]
    }

    /// The collected series, for a checkpoint (in [`Self::series_mut`]'s order, the one
    /// place that lists them).
    pub fn to_series(&self) -> Vec<Vec<f64>> {
        let mut me = self.clone();
        me.series_mut().into_iter().map(std::mem::take).collect()
    }

    /// Rebuilds an accumulator from [`Self::to_series`]; `None` if the count does not match.
    /// A checkpoint with fewer series ([`EARLIER_SERIES`]) loads with the later ones empty.
    pub fn from_series(warmup: f64, n_particles: usize, series: Vec<Vec<f64>>) -> Option<Self> {
        let mut acc = SummaryAccumulator::new(warmup, n_particles);
        if series.len() != SERIES && !EARLIER_SERIES.contains(&series.len()) {
            return None;
        }
        for (dst, src) in acc.series_mut().into_iter().zip(series) {
            *dst = src;
        }
        Some(acc)
    }

    pub fn numbers(&self) -> SummaryNumbers {
        let ratio = |a: &[f64]| per_strain_time_average(a, &self.time, &self.strain, BLOCKS);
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
            shear_rate: if sc {
                mean_rate(&self.time, &self.strain, BLOCKS)
            } else {
                batch_means(&self.shear_rate, BLOCKS)
            },
            contact_fraction: batch_means(&self.contact_fraction, BLOCKS),
            contact_coordination: batch_means(&self.contact_coordination, BLOCKS),
            bonds_per_particle: batch_means(&self.bonds_per_particle, BLOCKS),
            background_drag_power_fraction: batch_means(&self.background_drag_power, BLOCKS).mean
                / batch_means(&self.shear_power, BLOCKS).mean,
            stress: self.stress_estimates(),
            samples: self.viscosity.len(),
        }
    }
}

impl SummaryAccumulator {
    /// Batch means of the stress series; NaN for a series shorter than the window (resumed
    /// from a checkpoint that did not keep it).
    fn stress_estimates(&self) -> StressEstimates {
        let samples = self.viscosity.len();
        let mean = |x: &[f64]| {
            if x.len() == samples {
                batch_means(x, BLOCKS)
            } else {
                Estimate {
                    mean: f64::NAN,
                    err: f64::NAN,
                }
            }
        };
        StressEstimates {
            xy: mean(&self.sigma_xy),
            n1: mean(&self.sigma_n1),
            n2: mean(&self.sigma_n2),
            brownian_xy: mean(&self.sigma_brownian_xy),
            brownian_n1: mean(&self.sigma_brownian_n1),
            brownian_n2: mean(&self.sigma_brownian_n2),
        }
    }
}

impl Observer for SummaryAccumulator {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        let at = match self.clock {
            Clock::Strain => s.strain,
            Clock::Time => s.time,
        };
        if at < self.warmup - 1e-12 {
            return Ok(());
        }
        let contacts = s.bonds.iter().filter(|b| b.in_contact).count() as f64;
        let bonds = s.bonds.len() as f64;
        self.viscosity.push(s.viscosity());
        self.n1_over_pe.push(s.n1_over_pe());
        self.n2_over_pe.push(s.n2_over_pe());
        self.brownian_viscosity
            .push(s.over_pe(s.stress.brownian.xy));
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
        self.time.push(s.time);
        self.strain.push(s.strain);
        self.sigma_xy.push(total.xy);
        self.sigma_n1.push(total.n1());
        self.sigma_n2.push(total.n2());
        self.sigma_brownian_xy.push(s.stress.brownian.xy);
        self.sigma_brownian_n1.push(s.stress.brownian.n1());
        self.sigma_brownian_n2.push(s.stress.brownian.n2());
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
    fn time_averages_of_known_series() {
        // strain every 0.01; the first interval lasts 1, the second 3 (the rate drops from
        // 0.01 to 0.01/3): σ = 10 then 20 → ⟨σ⟩_t = (10·1 + 20·3)/4 = 17.5,
        // ⟨γ̇⟩_t = 0.02/4 = 0.005, η = 17.5/0.005 = 3500 = Σσw/ΣΔγ = 70/0.02
        let time = [0.0, 1.0, 4.0];
        let strain = [0.0, 0.01, 0.02];
        let e = per_strain_time_average(&[99.0, 10.0, 20.0], &time, &strain, 10);
        assert!((e.mean - 3500.0).abs() < 1e-9, "{e:?}");
        assert!(e.err.is_nan()); // fewer than two blocks
        assert!((mean_rate(&time, &strain, 10).mean - 0.005).abs() < 1e-15);
        // a constant rate 2 and σ = 6: η = 3 in every block, error 0
        let t: Vec<f64> = (0..21).map(|k| k as f64 * 0.005).collect();
        let g: Vec<f64> = (0..21).map(|k| k as f64 * 0.01).collect();
        let e = per_strain_time_average(&[6.0; 21], &t, &g, 10);
        assert!((e.mean - 3.0).abs() < 1e-12 && e.err < 1e-12, "{e:?}");
        let r = mean_rate(&t, &g, 10);
        assert!((r.mean - 2.0).abs() < 1e-12 && r.err < 1e-12, "{r:?}");
    }
}
