//! Per-particle stress, its extreme eigenvalues and their history: the seed's Fig. 3
//! (docs/model.md §8.6, §9.2 item 8).

use pairdrag_core::observe::Bond;

use crate::radii::{centre_distance, check_radii, RadiiError};
use crate::tensor::Sym3;

/// Bad input to the per-particle stress functions.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParticleStressError {
    #[error("bond ({i}, {j}) refers to a particle ≥ n_particles = {n}")]
    BadIndex { i: u32, j: u32, n: usize },
    #[error("bond ({i}, {j}) has a non-finite field")]
    NonFiniteBond { i: u32, j: u32 },
    #[error("particle {0}: non-finite stress")]
    NonFiniteStress(usize),
    #[error("{stresses} stresses but {volumes} volumes")]
    LengthMismatch { stresses: usize, volumes: usize },
    #[error("particle {index}: volume must be finite and > 0, got {value}")]
    BadVolume { index: usize, value: f64 },
    #[error("no particles")]
    Empty,
    #[error("tracked particle {index} ≥ number of particles {n}")]
    BadTracked { index: u32, n: usize },
    #[error("strain {strain} is not finite or not after the previous sample {previous}")]
    BadStrain { strain: f64, previous: f64 },
    #[error("series needs ≥ 3 finite points with uniform strain spacing: {0}")]
    BadSeries(&'static str),
    #[error(transparent)]
    Radii(#[from] RadiiError),
}

/// Per-particle stresses S_i in kT (docs/model.md §8.6):
///
///   S_i = −Σ_{j∈bonds(i)} (r_i − r_j) ⊗ f_ij, symmetrised.
///
/// With n the unit vector from i to j and r = a_i + a_j + gap the centre distance (`radii` in
/// d, indexed by particle; `None` = unit diameters, r = 1 + gap), r_i − r_j = −r n and the
/// force on i is f_ij = −f_total n (f_total > 0 pushes the pair apart), so each bond adds
/// −r f_total n nᵀ to both S_i and S_j (compression negative, as σ). Hence Σ_i S_i = 2 V σ^p
/// over the bonds, and Σ_i S_i,xy = 2 Σ_b sxy for normal forces (a tangential lubrication
/// force, present in the bonds' `sxy` with shear modes, is not in `Bond` and not counted
/// here). Sums run in bond order (deterministic); bonds outside 0..n_particles, or radii of
/// another length, are an error.
pub fn particle_stresses(
    n_particles: usize,
    bonds: &[Bond],
    radii: Option<&[f64]>,
) -> Result<Vec<Sym3>, ParticleStressError> {
    if let Some(r) = radii {
        check_radii(r, n_particles)?;
    }
    let mut s = vec![Sym3::default(); n_particles];
    for b in bonds {
        let (i, j) = (b.i as usize, b.j as usize);
        if i >= n_particles || j >= n_particles {
            return Err(ParticleStressError::BadIndex {
                i: b.i,
                j: b.j,
                n: n_particles,
            });
        }
        let finite = [b.gap, b.f_lub, b.f_spring]
            .iter()
            .chain(&b.n)
            .all(|x| x.is_finite());
        if !finite {
            return Err(ParticleStressError::NonFiniteBond { i: b.i, j: b.j });
        }
        let d = Sym3::dyad(-centre_distance(b, radii)? * b.f_total(), b.n, b.n);
        s[i].add_assign(&d);
        s[j].add_assign(&d);
    }
    Ok(s)
}

/// Local stresses S_i / V_i in kT/d³, with V_i the particle's (Voronoi) volume (docs/model.md §8.6).
pub fn local_stresses(
    stresses: &[Sym3],
    volumes: &[f64],
) -> Result<Vec<Sym3>, ParticleStressError> {
    if stresses.len() != volumes.len() {
        return Err(ParticleStressError::LengthMismatch {
            stresses: stresses.len(),
            volumes: volumes.len(),
        });
    }
    stresses
        .iter()
        .zip(volumes)
        .enumerate()
        .map(|(index, (s, &v))| {
            if v.is_finite() && v > 0.0 {
                Ok(s.scaled(1.0 / v))
            } else {
                Err(ParticleStressError::BadVolume { index, value: v })
            }
        })
        .collect()
}

/// (λ_min, λ_max) of a stress tensor, checked finite (the eigen solver wants finite input).
fn min_max(s: &Sym3, index: usize) -> Result<(f64, f64), ParticleStressError> {
    if !s.0.iter().all(|c| c.is_finite()) {
        return Err(ParticleStressError::NonFiniteStress(index));
    }
    let e = s.eigenvalues();
    Ok((e[2], e[0]))
}

/// System extremes of the per-particle stress eigenvalues.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StressExtremes {
    /// min over particles of the smallest eigenvalue (most compressive, negative when compressed).
    pub most_compressive: f64,
    /// max over particles of the largest eigenvalue (most tensile).
    pub most_tensile: f64,
    /// Particle holding `most_compressive` (lowest index on ties).
    pub argmin: u32,
    /// Particle holding `most_tensile` (lowest index on ties).
    pub argmax: u32,
}

/// The most compressive smallest eigenvalue and the most tensile largest eigenvalue over all
/// particles, with the particles that hold them (docs/model.md §8.6).
pub fn extremes(stresses: &[Sym3]) -> Result<StressExtremes, ParticleStressError> {
    if stresses.is_empty() {
        return Err(ParticleStressError::Empty);
    }
    let mut out = StressExtremes {
        most_compressive: f64::INFINITY,
        most_tensile: f64::NEG_INFINITY,
        argmin: 0,
        argmax: 0,
    };
    for (k, s) in stresses.iter().enumerate() {
        let (lo, hi) = min_max(s, k)?;
        // Strict comparisons keep the lowest index on ties.
        if lo < out.most_compressive {
            out.most_compressive = lo;
            out.argmin = k as u32;
        }
        if hi > out.most_tensile {
            out.most_tensile = hi;
            out.argmax = k as u32;
        }
    }
    Ok(out)
}

/// The `k` particles with the most negative smallest eigenvalue (most compressed first, ties by
/// index); all particles if k exceeds their number. Used to choose whom to track at the start of
/// a Fig. 3 window.
pub fn most_stressed(stresses: &[Sym3], k: usize) -> Result<Vec<u32>, ParticleStressError> {
    let mut lo: Vec<(f64, u32)> = stresses
        .iter()
        .enumerate()
        .map(|(i, s)| min_max(s, i).map(|(l, _)| (l, i as u32)))
        .collect::<Result<_, _>>()?;
    lo.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    Ok(lo.into_iter().take(k).map(|(_, i)| i).collect())
}

/// One recorded sample of a [`StressHistory`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StressSample {
    pub strain: f64,
    /// (λ_min, λ_max) of each tracked particle, in the order of `StressHistory::tracked`.
    pub tracked: Vec<(f64, f64)>,
    pub extremes: StressExtremes,
}

/// History of per-particle stress eigenvalues for the Fig. 3 analogue (docs/model.md §8.6): the
/// same particles followed every Δγ ≈ 10⁻³, plus the system extremes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StressHistory {
    pub tracked: Vec<u32>,
    pub samples: Vec<StressSample>,
}

impl StressHistory {
    pub fn new(tracked: Vec<u32>) -> StressHistory {
        StressHistory {
            tracked,
            samples: Vec::new(),
        }
    }

    /// Records one sample; strains must be finite and strictly increasing. On error nothing is
    /// recorded.
    pub fn record(&mut self, strain: f64, stresses: &[Sym3]) -> Result<(), ParticleStressError> {
        let previous = self.samples.last().map_or(f64::NEG_INFINITY, |s| s.strain);
        if !(strain.is_finite() && strain > previous) {
            return Err(ParticleStressError::BadStrain { strain, previous });
        }
        let extremes = extremes(stresses)?;
        let tracked = self
            .tracked
            .iter()
            .map(|&index| {
                let k = index as usize;
                match stresses.get(k) {
                    Some(s) => min_max(s, k),
                    None => Err(ParticleStressError::BadTracked {
                        index,
                        n: stresses.len(),
                    }),
                }
            })
            .collect::<Result<_, _>>()?;
        self.samples.push(StressSample {
            strain,
            tracked,
            extremes,
        });
        Ok(())
    }

    /// (strain, λ_min) of the tracked particle in slot `slot` (not its particle index).
    pub fn min_series(&self, slot: usize) -> Vec<(f64, f64)> {
        self.samples
            .iter()
            .filter_map(|s| s.tracked.get(slot).map(|t| (s.strain, t.0)))
            .collect()
    }

    /// (strain, λ_max) of the tracked particle in slot `slot`.
    pub fn max_series(&self, slot: usize) -> Vec<(f64, f64)> {
        self.samples
            .iter()
            .filter_map(|s| s.tracked.get(slot).map(|t| (s.strain, t.1)))
            .collect()
    }

    /// (strain, system most compressive eigenvalue).
    pub fn most_compressive_series(&self) -> Vec<(f64, f64)> {
        self.samples
            .iter()
            .map(|s| (s.strain, s.extremes.most_compressive))
            .collect()
    }
}

/// Correlation strain of a (strain, value) series with uniform strain spacing Δγ: the lag where
/// the normalised autocorrelation
///
///   C(k) = Σ_{t=0}^{n−1−k} (x_t − x̄)(x_{t+k} − x̄) / Σ_{t=0}^{n−1} (x_t − x̄)²
///
/// (the usual biased estimator, |C| ≤ 1) first drops below 1/e, linearly interpolated between
/// the lags k − 1 and k that bracket the crossing and returned as a strain (k − 1 + fraction)·Δγ.
/// For an exponentially correlated series C(k) = e^(−kΔγ/ξ) this recovers ξ. It quantifies the
/// seed's "build-up and decay over about 0.1 strain" (§9.2 item 8).
///
/// `Ok(None)` when the series is constant (zero variance: no correlation time is defined) or
/// when C stays ≥ 1/e up to lag n/2 (correlated over more than half the window). Errors: fewer
/// than 3 points, non-finite values, or spacing not uniform to 10⁻⁶ relative.
pub fn autocorrelation_strain(series: &[(f64, f64)]) -> Result<Option<f64>, ParticleStressError> {
    let n = series.len();
    if n < 3 {
        return Err(ParticleStressError::BadSeries("fewer than 3 points"));
    }
    if !series.iter().all(|(s, x)| s.is_finite() && x.is_finite()) {
        return Err(ParticleStressError::BadSeries("non-finite point"));
    }
    let dg = (series[n - 1].0 - series[0].0) / (n - 1) as f64;
    let uniform = dg > 0.0
        && series
            .windows(2)
            .all(|w| ((w[1].0 - w[0].0) - dg).abs() <= 1e-6 * dg);
    if !uniform {
        return Err(ParticleStressError::BadSeries("non-uniform strain spacing"));
    }
    // Constant series: no correlation time (tested exactly, as the mean may be off by rounding).
    if series.iter().all(|p| p.1 == series[0].1) {
        return Ok(None);
    }
    let mean = series.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let x: Vec<f64> = series.iter().map(|p| p.1 - mean).collect();
    let c0: f64 = x.iter().map(|v| v * v).sum();
    let target = (-1.0f64).exp();
    let mut prev = 1.0;
    for k in 1..=n / 2 {
        let c = x[..n - k]
            .iter()
            .zip(&x[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / c0;
        if c < target {
            let frac = (prev - target) / (prev - c);
            return Ok(Some((k as f64 - 1.0 + frac) * dg));
        }
        prev = c;
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::observe::BondClass;
    use pairdrag_core::rng::SplitMix64;

    fn bond(i: u32, j: u32, gap: f64, n: [f64; 3], f_lub: f64, f_spring: f64) -> Bond {
        let r = 1.0 + gap;
        let f = f_lub + f_spring;
        Bond {
            i,
            j,
            gap,
            n,
            f_lub,
            f_spring,
            in_contact: gap < 0.02,
            class: if f_lub > 0.0 {
                BondClass::Compression
            } else {
                BondClass::Extension
            },
            sxy: -r * f * n[0] * n[1],
            n1: -r * f * (n[0] * n[0] - n[1] * n[1]),
        }
    }

    /// With radii 0.7 (particle 0) and 0.5, the bond at gap 0.01 has r = 1.21; radii 0.5 give
    /// the unit-diameter stresses bit for bit.
    #[test]
    fn radii_set_the_lever_arm() {
        let bonds = [
            bond(0, 1, 0.01, [1.0, 0.0, 0.0], 100.0, 20.0),
            bond(1, 2, 0.2, [0.0, -1.0, 0.0], -50.0, 0.0),
        ];
        let s = particle_stresses(3, &bonds, Some(&[0.7, 0.5, 0.5])).unwrap();
        assert!((s[0].xx() + 1.21 * 120.0).abs() < 1e-12, "{:?}", s[0]);
        assert!((s[2].yy() - 1.2 * 50.0).abs() < 1e-12, "{:?}", s[2]);
        let unit = particle_stresses(3, &bonds, None).unwrap();
        assert_eq!(particle_stresses(3, &bonds, Some(&[0.5; 3])).unwrap(), unit);
        assert!(matches!(
            particle_stresses(3, &bonds, Some(&[0.5; 2])),
            Err(ParticleStressError::Radii(RadiiError::Length { .. }))
        ));
    }

    #[test]
    fn particle_with_a_compression_and_an_extension_bond() {
        // Particle 0: bond to 1 along x, repulsive f = 100 + 20 at gap 0.01 (r = 1.01) adds
        // −1.01·120 = −121.2 to S_xx; bond to 2 along −y, attractive f = −50 at gap 0.2 (r = 1.2)
        // adds +60 to S_yy. Particles 1 and 2 get one term each; particle 3 none.
        let bonds = [
            bond(0, 1, 0.01, [1.0, 0.0, 0.0], 100.0, 20.0),
            bond(0, 2, 0.2, [0.0, -1.0, 0.0], -50.0, 0.0),
        ];
        let s = particle_stresses(4, &bonds, None).unwrap();
        assert_eq!(s.len(), 4);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let s0 = s[0].0;
        assert!(close(s0[0], -121.2) && close(s0[1], 60.0), "{s0:?}");
        assert_eq!([s0[2], s0[3], s0[4], s0[5]], [0.0; 4]);
        assert!(close(s[1].xx(), -121.2) && s[1].yy() == 0.0);
        assert!(close(s[2].yy(), 60.0) && s[2].xx() == 0.0);
        assert_eq!(s[3], Sym3::default());
        // Eigenvalues of particle 0: λ_max = 60 (tension along y), λ_min = −121.2 (along x).
        let e = extremes(&s).unwrap();
        assert!(
            close(e.most_compressive, -121.2) && close(e.most_tensile, 60.0),
            "{e:?}"
        );
        // Particles 0 and 1 tie at −121.2 and 0 and 2 at 60: the lowest index wins.
        assert_eq!((e.argmin, e.argmax), (0, 0));
        // Local stress with volumes 2 d³.
        let l = local_stresses(&s, &[2.0; 4]).unwrap();
        assert!(close(l[0].xx(), -60.6) && close(l[0].yy(), 30.0));
    }

    #[test]
    fn sum_of_particle_stresses_is_twice_the_bond_virial() {
        let mut rng = SplitMix64::new(7);
        let n = 20u32;
        let mut bonds = Vec::new();
        for i in 0..n {
            for j in (i + 1)..n {
                if rng.uniform() < 0.3 {
                    let v = [rng.normal(), rng.normal(), rng.normal()];
                    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    let u = v.map(|c| c / len);
                    let f_lub = 100.0 * rng.normal();
                    let f_spring = if rng.uniform() < 0.5 {
                        50.0 * rng.uniform()
                    } else {
                        0.0
                    };
                    bonds.push(bond(i, j, 0.25 * rng.uniform(), u, f_lub, f_spring));
                }
            }
        }
        let s = particle_stresses(n as usize, &bonds, None).unwrap();
        let mut total = Sym3::default();
        for t in &s {
            total.add_assign(t);
        }
        let sxy: f64 = bonds.iter().map(|b| b.sxy).sum();
        let n1: f64 = bonds.iter().map(|b| b.n1).sum();
        let scale: f64 = bonds.iter().map(|b| b.sxy.abs()).sum();
        assert!(
            (total.xy() - 2.0 * sxy).abs() < 1e-12 * scale,
            "{total:?} {sxy}"
        );
        assert!((total.xx() - total.yy() - 2.0 * n1).abs() < 1e-12 * scale * 4.0);
        // Trace: each bond adds −2 r f (n·n = 1).
        let tr: f64 = bonds
            .iter()
            .map(|b| -2.0 * (1.0 + b.gap) * b.f_total())
            .sum();
        assert!((total.trace() - tr).abs() < 1e-12 * scale * 10.0);
    }

    #[test]
    fn extremes_and_most_stressed_pick_the_right_particles() {
        // Diagonal tensors: eigenvalues are the diagonal entries.
        let s = vec![
            Sym3([-1.0, 2.0, 0.0, 0.0, 0.0, 0.0]),
            Sym3([5.0, -3.0, 0.5, 0.0, 0.0, 0.0]),
            Sym3([0.0, 0.0, 9.0, 0.0, 0.0, 0.0]),
            Sym3([-3.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ];
        let e = extremes(&s).unwrap();
        assert_eq!(e.most_compressive, -3.0);
        assert_eq!(
            e.argmin, 1,
            "tie at −3 between 1 and 3 goes to the lower index"
        );
        assert_eq!((e.most_tensile, e.argmax), (9.0, 2));
        assert_eq!(most_stressed(&s, 3).unwrap(), vec![1, 3, 0]);
        assert_eq!(most_stressed(&s, 10).unwrap(), vec![1, 3, 0, 2]);
        // A pure shear tensor xy = 4 has eigenvalues ±4 along the extension / compression axes.
        let shear = [Sym3([0.0, 0.0, 0.0, 4.0, 0.0, 0.0])];
        let e = extremes(&shear).unwrap();
        assert!((e.most_compressive + 4.0).abs() < 1e-12 && (e.most_tensile - 4.0).abs() < 1e-12);

        assert_eq!(extremes(&[]), Err(ParticleStressError::Empty));
        let bad = [Sym3([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])];
        assert_eq!(extremes(&bad), Err(ParticleStressError::NonFiniteStress(0)));
        assert_eq!(
            most_stressed(&bad, 1),
            Err(ParticleStressError::NonFiniteStress(0))
        );
    }

    #[test]
    fn history_records_tracked_particles_and_extremes() {
        let s1 = vec![
            Sym3([-1.0, 2.0, 0.0, 0.0, 0.0, 0.0]),
            Sym3([-4.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
        ];
        let s2 = vec![
            Sym3([-6.0, 0.0, 3.0, 0.0, 0.0, 0.0]),
            Sym3([-2.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
        ];
        let tracked = most_stressed(&s1, 1).unwrap();
        assert_eq!(tracked, vec![1]);
        let mut h = StressHistory::new(tracked);
        h.record(50.0, &s1).unwrap();
        h.record(50.001, &s2).unwrap();
        assert_eq!(h.min_series(0), vec![(50.0, -4.0), (50.001, -2.0)]);
        assert_eq!(h.max_series(0), vec![(50.0, 1.0), (50.001, 1.0)]);
        assert_eq!(
            h.most_compressive_series(),
            vec![(50.0, -4.0), (50.001, -6.0)]
        );
        assert_eq!(h.samples[1].extremes.argmin, 0);
        assert_eq!(
            (
                h.samples[1].extremes.most_tensile,
                h.samples[1].extremes.argmax
            ),
            (3.0, 0)
        );
        // Strain must increase; a tracked index must exist; failed records leave no trace.
        assert!(matches!(
            h.record(50.001, &s2),
            Err(ParticleStressError::BadStrain { .. })
        ));
        let mut h2 = StressHistory::new(vec![5]);
        assert_eq!(
            h2.record(0.0, &s1),
            Err(ParticleStressError::BadTracked { index: 5, n: 2 })
        );
        assert!(h2.samples.is_empty());
    }

    #[test]
    fn autocorrelation_of_an_exact_alternating_series() {
        // x = +1, −1, … (n = 10): mean 0, C(1) = −9/10, so the interpolated crossing of 1/e is at
        // lag (1 − 1/e)/(1 + 0.9), times Δγ = 0.5.
        let s: Vec<(f64, f64)> = (0..10)
            .map(|k| (0.5 * k as f64, if k % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let got = autocorrelation_strain(&s).unwrap().unwrap();
        let expect = 0.5 * (1.0 - (-1.0f64).exp()) / 1.9;
        assert!((got - expect).abs() < 1e-14, "{got} vs {expect}");
    }

    #[test]
    fn autocorrelation_recovers_an_ar1_correlation_strain() {
        // AR(1) x_t = φ x_{t−1} + √(1 − φ²) ε_t with φ = e^(−Δγ/ξ) has C(k) = e^(−kΔγ/ξ), which
        // crosses 1/e at lag ξ/Δγ = 20. Bartlett's formula gives var C(20) ≈ 12/n, so with
        // n = 10⁵ the standard error of C is 0.011 and, divided by the slope |C'| = e⁻¹/20 per lag,
        // 0.6 lags = 3 % of ξ: the 15 % tolerance is 5 standard errors.
        let (dg, xi, n): (f64, f64, usize) = (1e-3, 0.02, 100_000);
        let phi = (-dg / xi).exp();
        let mut rng = SplitMix64::new(2024);
        let mut x = rng.normal();
        let mut s = Vec::with_capacity(n);
        for k in 0..n {
            s.push((50.0 + k as f64 * dg, x));
            x = phi * x + (1.0 - phi * phi).sqrt() * rng.normal();
        }
        let got = autocorrelation_strain(&s).unwrap().unwrap();
        assert!((got / xi - 1.0).abs() < 0.15, "ξ = {got} vs {xi}");
    }

    #[test]
    fn autocorrelation_of_a_constant_series_is_none() {
        let s: Vec<(f64, f64)> = (0..50).map(|k| (k as f64 * 1e-3, -7.5)).collect();
        assert_eq!(autocorrelation_strain(&s), Ok(None));
        assert!(autocorrelation_strain(&s[..2]).is_err());
        let mut uneven = s.clone();
        uneven[3].0 += 1e-4;
        assert_eq!(
            autocorrelation_strain(&uneven),
            Err(ParticleStressError::BadSeries("non-uniform strain spacing"))
        );
        let mut nan = s.clone();
        nan[1].1 = f64::NAN;
        assert!(autocorrelation_strain(&nan).is_err());
    }

    #[test]
    fn bad_bonds_and_volumes_are_errors() {
        let b = bond(0, 3, 0.1, [1.0, 0.0, 0.0], 1.0, 0.0);
        assert_eq!(
            particle_stresses(3, &[b], None),
            Err(ParticleStressError::BadIndex { i: 0, j: 3, n: 3 })
        );
        let mut nb = bond(0, 1, 0.1, [1.0, 0.0, 0.0], 1.0, 0.0);
        nb.f_spring = f64::INFINITY;
        assert_eq!(
            particle_stresses(3, &[nb], None),
            Err(ParticleStressError::NonFiniteBond { i: 0, j: 1 })
        );
        let s = vec![Sym3::default(); 2];
        assert!(matches!(
            local_stresses(&s, &[1.0]),
            Err(ParticleStressError::LengthMismatch { .. })
        ));
        assert_eq!(
            local_stresses(&s, &[1.0, 0.0]),
            Err(ParticleStressError::BadVolume {
                index: 1,
                value: 0.0
            })
        );
    }
}
