//! Static structure factor on the Lees–Edwards lattice and a string order parameter
//! (docs/model.md §8.7).
//!
//! At offset Δx the periodic images form the lattice a₁ = (Lx,0,0), a₂ = (Δx,Ly,0),
//! a₃ = (0,0,Lz). exp(−i q·r) is the same for a point and all its images exactly when q·a_i ∈ 2πℤ,
//! i.e. q lies on the reciprocal lattice b₁ = 2π(1/Lx, −Δx/(Lx Ly), 0), b₂ = 2π(0, 1/Ly, 0),
//! b₃ = 2π(0, 0, 1/Lz) (b_i·a_j = 2πδ_ij). Only those wavevectors are used.

use pairdrag_core::LeesEdwardsBox;
use rayon::prelude::*;
use std::f64::consts::TAU;

/// Bad input for the structure-factor functions.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StructureError {
    #[error("no points")]
    Empty,
    #[error("position {0} is not finite")]
    NonFinite(usize),
    #[error("{0} wavevectors but {1} values")]
    LengthMismatch(usize, usize),
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    #[error("S(q) maps with different boxes or ranges cannot be merged")]
    MapMismatch,
}

/// A wavevector q = n₁b₁ + n₂b₂ + n₃b₃ of the current Lees–Edwards reciprocal lattice.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WaveVector {
    pub n: [i32; 3],
    pub q: [f64; 3],
}

/// Relative slack on |q| ≤ q_max so that a wavevector exactly on the sphere is kept despite
/// rounding.
const Q_SLACK: f64 = 1e-12;

fn check_box(bx: &LeesEdwardsBox, q_max: f64) -> Result<(), StructureError> {
    if !bx.lengths.iter().all(|l| l.is_finite() && *l > 0.0) || !bx.offset.is_finite() {
        return Err(StructureError::InvalidArgument(format!(
            "box lengths {:?} and offset {} must be finite, lengths > 0",
            bx.lengths, bx.offset
        )));
    }
    if !(q_max.is_finite() && q_max >= 0.0) {
        return Err(StructureError::InvalidArgument(format!(
            "q_max {q_max} must be finite and ≥ 0"
        )));
    }
    Ok(())
}

/// The integer range of n for which n·c lies in [centre − half, centre + half] (c = 1 unit).
fn int_range(centre: f64, half: f64) -> std::ops::RangeInclusive<i32> {
    ((centre - half).ceil() as i32)..=((centre + half).floor() as i32)
}

/// The reciprocal-lattice vector q = n₁b₁ + n₂b₂ + n₃b₃ of `bx`:
/// (2πn₁/Lx, 2π(n₂ − n₁Δx/Lx)/Ly, 2πn₃/Lz).
fn reciprocal(bx: &LeesEdwardsBox, n: [i32; 3]) -> [f64; 3] {
    let [lx, ly, lz] = bx.lengths;
    [
        TAU * n[0] as f64 / lx,
        TAU * (n[1] as f64 - n[0] as f64 * bx.offset / lx) / ly,
        TAU * n[2] as f64 / lz,
    ]
}

/// The wavevectors with 0 < |q| ≤ q_max in the plane where the index `zero` (0 or 2) vanishes,
/// the other two running over `outer` then `inner` (= 1, the gradient index) ascending. Along
/// q_y the integer range is centred on the shear shift n₁Δx/Lx, so no wavevector is missed.
fn plane_wavevectors(
    bx: &LeesEdwardsBox,
    q_max: f64,
    zero: usize,
) -> Result<Vec<WaveVector>, StructureError> {
    check_box(bx, q_max)?;
    let outer = 2 - zero; // flow–gradient: n₁ outer; gradient–vorticity: n₃ outer
    let q2max = q_max * q_max * (1.0 + 2.0 * Q_SLACK);
    let outer_max = (q_max * (1.0 + Q_SLACK) * bx.lengths[outer] / TAU).floor() as i32;
    let ly = bx.lengths[1];
    let mut out = Vec::new();
    for a in -outer_max..=outer_max {
        let mut n = [0i32; 3];
        n[outer] = a;
        let q_outer = reciprocal(bx, n)[outer];
        let rem = q2max - q_outer * q_outer;
        if rem < 0.0 {
            continue;
        }
        let shift = n[0] as f64 * bx.offset / bx.lengths[0]; // q_y = 2π(n₂ − shift)/Ly
        for b in int_range(shift, rem.sqrt() * ly / TAU) {
            n[1] = b;
            let q = reciprocal(bx, n);
            if n != [0, 0, 0] && q[0] * q[0] + q[1] * q[1] + q[2] * q[2] <= q2max {
                out.push(WaveVector { n, q });
            }
        }
    }
    Ok(out)
}

/// Wavevectors in the flow–gradient plane (n₃ = 0, so q_z = 0) with 0 < |q| ≤ q_max:
/// q_x = 2πn₁/Lx, q_y = 2π(n₂ − n₁Δx/Lx)/Ly (docs/model.md §8.7). Both q and −q are listed;
/// order: n₁ ascending, then n₂ ascending.
pub fn flow_gradient_wavevectors(
    bx: &LeesEdwardsBox,
    q_max: f64,
) -> Result<Vec<WaveVector>, StructureError> {
    plane_wavevectors(bx, q_max, 2)
}

/// Wavevectors in the gradient–vorticity plane (n₁ = 0, so q_x = 0) with 0 < |q| ≤ q_max:
/// q = (0, 2πn₂/Ly, 2πn₃/Lz), independent of the offset. Both q and −q are listed; order: n₃
/// ascending, then n₂ ascending.
pub fn gradient_vorticity_wavevectors(
    bx: &LeesEdwardsBox,
    q_max: f64,
) -> Result<Vec<WaveVector>, StructureError> {
    plane_wavevectors(bx, q_max, 0)
}

/// S(q) = (1/M) |Σ_k exp(−i q·r_k)|² = (1/M)[(Σ cos q·r_k)² + (Σ sin q·r_k)²] over the M points
/// given (all particles, or a subset P for the partial S_P of docs/model.md §8.7), one value per
/// wavevector in order. For lattice-compatible q the points need not be wrapped (any image gives
/// the same phase factor). Direct summation, parallel over q; each sum runs in point order, so
/// the result does not depend on the thread count.
/// Errors: `Empty` for no points, `NonFinite` for a NaN/∞ coordinate.
pub fn structure_factor(
    positions: &[[f64; 3]],
    qs: &[WaveVector],
) -> Result<Vec<f64>, StructureError> {
    if positions.is_empty() {
        return Err(StructureError::Empty);
    }
    if let Some(k) = positions
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(StructureError::NonFinite(k));
    }
    let m = positions.len() as f64;
    Ok(qs
        .par_iter()
        .map(|wv| {
            let [qx, qy, qz] = wv.q;
            let (mut c, mut s) = (0.0, 0.0);
            for p in positions {
                let (sn, cs) = (qx * p[0] + qy * p[1] + qz * p[2]).sin_cos();
                c += cs;
                s += sn;
            }
            (c * c + s * s) / m
        })
        .collect())
}

/// The same S(q) as [`structure_factor`], for wavevectors of `bx`'s reciprocal lattice
/// (as generated by [`flow_gradient_wavevectors`] / [`gradient_vorticity_wavevectors`]), by
/// factorising the phase: with fractional coordinates r = s₁a₁ + s₂a₂ + s₃a₃
/// (s₂ = y/Ly, s₃ = z/Lz, s₁ = (x − s₂Δx)/Lx) and q = Σ nᵢbᵢ, q·r = 2π(n₁s₁ + n₂s₂ + n₃s₃), so
/// exp(−iq·r) = Π_k exp(−2πi n_k s_k). The factors are tabulated once per point and axis
/// (each by its own sin_cos, no recurrence), leaving two complex products per (point, q)
/// instead of a sin_cos: about ten times faster for a few hundred wavevectors.
/// Errors: as [`structure_factor`], plus `InvalidArgument` for a bad box.
pub fn structure_factor_in_box(
    bx: &LeesEdwardsBox,
    positions: &[[f64; 3]],
    qs: &[WaveVector],
) -> Result<Vec<f64>, StructureError> {
    check_box(bx, 0.0)?;
    if positions.is_empty() {
        return Err(StructureError::Empty);
    }
    if let Some(k) = positions
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(StructureError::NonFinite(k));
    }
    let [lx, ly, lz] = bx.lengths;
    let mut nmax = [0usize; 3];
    for wv in qs {
        for (m, n) in nmax.iter_mut().zip(wv.n) {
            *m = (*m).max(n.unsigned_abs() as usize);
        }
    }
    // tables[k][p * width_k + (n + nmax_k)] = exp(−2πi n s_k(p)) as (cos, −sin)
    let widths = nmax.map(|m| 2 * m + 1);
    let mut tables: [Vec<(f64, f64)>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for (k, table) in tables.iter_mut().enumerate() {
        table.reserve(positions.len() * widths[k]);
        for p in positions {
            let s2 = p[1] / ly;
            let s = match k {
                0 => (p[0] - s2 * bx.offset) / lx,
                1 => s2,
                _ => p[2] / lz,
            };
            for n in -(nmax[k] as i64)..=(nmax[k] as i64) {
                let (sn, cs) = (TAU * n as f64 * s).sin_cos();
                table.push((cs, -sn));
            }
        }
    }
    let m = positions.len() as f64;
    Ok(qs
        .par_iter()
        .map(|wv| {
            let idx = [0, 1, 2].map(|k| (wv.n[k] + nmax[k] as i32) as usize);
            let (mut re, mut im) = (0.0, 0.0);
            for p in 0..positions.len() {
                let a = tables[0][p * widths[0] + idx[0]];
                let b = tables[1][p * widths[1] + idx[1]];
                let c = tables[2][p * widths[2] + idx[2]];
                let ab = (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
                re += ab.0 * c.0 - ab.1 * c.1;
                im += ab.0 * c.1 + ab.1 * c.0;
            }
            (re * re + im * im) / m
        })
        .collect())
}

/// One bin of an [`SqMap`]: grid point (q_x, q_y), mean S and the number of values averaged.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SqPoint {
    pub qx: f64,
    pub qy: f64,
    pub s: f64,
    pub count: u64,
}

/// Frame average of S(q) in the flow–gradient plane on the fixed grid (i 2π/Lx, j 2π/Ly).
/// q_x = 2πn₁/Lx is always on the grid, but q_y = 2π(n₂ − n₁Δx/Lx)/Ly moves with the offset,
/// so each value goes to the nearest grid point (i, j) = (round(q_x/δq_x), round(q_y/δq_y)).
/// The grid covers |i| ≤ ⌈q_max/δq_x⌉ + 1, |j| ≤ ⌈q_max/δq_y⌉ + 1; values outside it are counted
/// in `dropped`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SqMap {
    pub lengths: [f64; 3],
    pub q_max: f64,
    /// Grid spacing (2π/Lx, 2π/Ly).
    pub dq: [f64; 2],
    /// Grid half-widths in index units.
    pub half: [usize; 2],
    /// Sum of S per bin, row-major in (i, j) from (−half₀, −half₁).
    pub sum: Vec<f64>,
    pub count: Vec<u64>,
    pub dropped: u64,
}

impl SqMap {
    pub fn new(bx_lengths: [f64; 3], q_max: f64) -> Result<Self, StructureError> {
        check_box(&LeesEdwardsBox::new(bx_lengths), q_max)?;
        let dq = [TAU / bx_lengths[0], TAU / bx_lengths[1]];
        let half = dq.map(|d| (q_max / d).ceil() as usize + 1);
        let size = (2 * half[0] + 1) * (2 * half[1] + 1);
        Ok(SqMap {
            lengths: bx_lengths,
            q_max,
            dq,
            half,
            sum: vec![0.0; size],
            count: vec![0; size],
            dropped: 0,
        })
    }

    fn index(&self, qx: f64, qy: f64) -> Option<usize> {
        let i = (qx / self.dq[0]).round();
        let j = (qy / self.dq[1]).round();
        let (hi, hj) = (self.half[0] as f64, self.half[1] as f64);
        if i.abs() > hi || j.abs() > hj {
            return None;
        }
        Some((i + hi) as usize * (2 * self.half[1] + 1) + (j + hj) as usize)
    }

    /// Adds one frame's S values (from [`structure_factor`] on flow–gradient wavevectors).
    /// Errors: length mismatch, q_z ≠ 0, non-finite q or S.
    pub fn add(&mut self, qs: &[WaveVector], s: &[f64]) -> Result<(), StructureError> {
        if qs.len() != s.len() {
            return Err(StructureError::LengthMismatch(qs.len(), s.len()));
        }
        if let Some(wv) = qs.iter().find(|wv| wv.q[2] != 0.0) {
            return Err(StructureError::InvalidArgument(format!(
                "q = {:?} is not in the flow–gradient plane",
                wv.q
            )));
        }
        if qs
            .iter()
            .any(|wv| !(wv.q[0].is_finite() && wv.q[1].is_finite()))
            || s.iter().any(|v| !v.is_finite())
        {
            return Err(StructureError::InvalidArgument(
                "non-finite wavevector or S value".into(),
            ));
        }
        for (wv, &v) in qs.iter().zip(s) {
            match self.index(wv.q[0], wv.q[1]) {
                Some(k) => {
                    self.sum[k] += v;
                    self.count[k] += 1;
                }
                None => self.dropped += 1,
            }
        }
        Ok(())
    }

    /// Adds another map with the same box lengths and q_max.
    pub fn merge(&mut self, o: &SqMap) -> Result<(), StructureError> {
        if o.lengths != self.lengths || o.q_max != self.q_max {
            return Err(StructureError::MapMismatch);
        }
        for (a, b) in self.sum.iter_mut().zip(&o.sum) {
            *a += b;
        }
        for (a, b) in self.count.iter_mut().zip(&o.count) {
            *a += b;
        }
        self.dropped += o.dropped;
        Ok(())
    }

    /// Mean S per non-empty bin, in row-major (i, j) order.
    pub fn mean(&self) -> Vec<SqPoint> {
        let rows = 2 * self.half[1] + 1;
        (0..self.sum.len())
            .filter(|&k| self.count[k] > 0)
            .map(|k| {
                let i = (k / rows) as f64 - self.half[0] as f64;
                let j = (k % rows) as f64 - self.half[1] as f64;
                SqPoint {
                    qx: i * self.dq[0],
                    qy: j * self.dq[1],
                    s: self.sum[k] / self.count[k] as f64,
                    count: self.count[k],
                }
            })
            .collect()
    }

    /// The bin with the largest mean S among bins with 0 < |q| ≤ q_max_peak (first in
    /// [`SqMap::mean`] order on ties); None if there is none.
    pub fn peak(&self, q_max_peak: f64) -> Option<SqPoint> {
        let q2 = q_max_peak * q_max_peak * (1.0 + 2.0 * Q_SLACK);
        self.mean()
            .into_iter()
            .filter(|p| {
                let r2 = p.qx * p.qx + p.qy * p.qy;
                r2 > 0.0 && r2 <= q2
            })
            .fold(None, |best: Option<SqPoint>, p| match best {
                Some(b) if b.s >= p.s => Some(b),
                _ => Some(p),
            })
    }
}

/// String order parameter of the ordered flowing-string phase (docs/model.md §8.7; below Pe ≈ 200):
/// ψ = max S(q)/N over the gradient–vorticity wavevectors (q_x = 0) with 0 < |q| ≤ q_ring.
///
/// With q_x = 0, S(q) only sees the positions projected along the flow direction onto the (y, z)
/// plane, so ψ is the Bragg-peak height of that projection. Strings along x on a 2D lattice in
/// (y, z) all project onto the lattice sites, and S = N at its reciprocal vectors: ψ = 1. A
/// disordered liquid has S = O(1) at every q, so ψ ≈ (ln K)/N for K independent wavevectors.
/// q_ring should include the first ring of the string lattice: for strings at spacing ≈ d,
/// q_ring = 2π·1.25/d covers the square (2π/d) and hexagonal (4π/(√3 d)) first rings.
/// Errors: as [`structure_factor`], and `InvalidArgument` when no wavevector has |q| ≤ q_ring.
pub fn string_order_parameter(
    bx: &LeesEdwardsBox,
    positions: &[[f64; 3]],
    q_ring: f64,
) -> Result<f64, StructureError> {
    let qs = gradient_vorticity_wavevectors(bx, q_ring)?;
    if qs.is_empty() {
        return Err(StructureError::InvalidArgument(format!(
            "no gradient–vorticity wavevector with |q| ≤ {q_ring}"
        )));
    }
    let s = structure_factor_in_box(bx, positions, &qs)?;
    let max = s.iter().copied().fold(0.0, f64::max);
    Ok(max / positions.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::rng::SplitMix64;

    fn sheared(lengths: [f64; 3], offset: f64) -> LeesEdwardsBox {
        LeesEdwardsBox { lengths, offset }
    }

    fn simple_cubic(n: usize, a: f64) -> Vec<[f64; 3]> {
        let mut p = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    p.push([i as f64 * a, j as f64 * a, k as f64 * a]);
                }
            }
        }
        p
    }

    fn random_points(seed: u64, n: usize, l: [f64; 3]) -> Vec<[f64; 3]> {
        let mut r = SplitMix64::new(seed);
        (0..n)
            .map(|_| [l[0] * r.uniform(), l[1] * r.uniform(), l[2] * r.uniform()])
            .collect()
    }

    /// Worst-case round-off of S at a q where the exact sum vanishes: each phase is off by
    /// ≲ 4ε|φ|, the running sums by ≲ Mε per addition, so |Σ| ≲ Mε(M + 4φ_max).
    fn round_off_bound(m: usize, q_max: f64, r_max: f64) -> f64 {
        let m = m as f64;
        let sum = m * f64::EPSILON * (m + 4.0 * q_max * r_max);
        sum * sum / m
    }

    /// Checks that S = M where q·a/2π has integer x and y components (the cubic-cell reciprocal
    /// lattice restricted by `allowed`) and S ≈ 0 elsewhere; returns the number of peaks.
    fn check_peaks(
        p: &[[f64; 3]],
        qs: &[WaveVector],
        a: f64,
        allowed: impl Fn([i64; 3]) -> bool,
        bound: f64,
    ) -> usize {
        let s = structure_factor(p, qs).unwrap();
        let m = p.len() as f64;
        let mut peaks = 0;
        for (wv, &v) in qs.iter().zip(&s) {
            let h = wv.q.map(|c| c * a / TAU);
            let hi = h.map(|c| c.round() as i64);
            let on_lattice = h.iter().zip(hi).all(|(c, r)| (c - r as f64).abs() < 1e-9);
            if on_lattice && allowed(hi) {
                assert!((v / m - 1.0).abs() < 1e-12, "S({:?}) = {v}, N = {m}", wv.q);
                peaks += 1;
            } else {
                assert!(v < bound, "S({:?}) = {v:e} > {bound:e}", wv.q);
            }
        }
        peaks
    }

    #[test]
    fn wavevectors_are_exactly_the_lattice_compatible_ones() {
        let bx = sheared([5.0, 6.0, 4.0], 1.37);
        let q_max = TAU * 1.1;
        let fg = flow_gradient_wavevectors(&bx, q_max).unwrap();
        let a = [[5.0, 0.0, 0.0], [1.37, 6.0, 0.0], [0.0, 0.0, 4.0]];
        for wv in &fg {
            let [n1, n2, _] = wv.n.map(|c| c as f64);
            // docs/model.md §8.7
            assert!((wv.q[0] - TAU * n1 / 5.0).abs() < 1e-14);
            assert!((wv.q[1] - TAU * (n2 / 6.0 - n1 * 1.37 / 30.0)).abs() < 1e-14);
            assert_eq!(wv.q[2], 0.0);
            // q·a_i = 2π n_i
            for (ai, ni) in a.iter().zip(wv.n) {
                let qa = wv.q.iter().zip(ai).map(|(q, x)| q * x).sum::<f64>();
                assert!((qa / TAU - ni as f64).abs() < 1e-12);
            }
            assert!(wv.q.iter().map(|c| c * c).sum::<f64>().sqrt() <= q_max * (1.0 + 1e-12));
        }
        // complete: brute force over a wide index range
        let q_of = |n1: i32, n2: i32| {
            let qx = TAU * n1 as f64 / 5.0;
            let qy = TAU * (n2 as f64 - n1 as f64 * 1.37 / 5.0) / 6.0;
            qx * qx + qy * qy
        };
        let brute = (-40..=40)
            .flat_map(|n1| (-40..=40).map(move |n2| (n1, n2)))
            .filter(|&(n1, n2)| (n1, n2) != (0, 0) && q_of(n1, n2) <= q_max * q_max)
            .count();
        assert_eq!(fg.len(), brute);
        let gv = gradient_vorticity_wavevectors(&bx, q_max).unwrap();
        // 2π(n₂/6, n₃/4) with n₂²/36 + n₃²/16 ≤ 1.21
        let brute = (-20..=20)
            .flat_map(|n2| (-20..=20).map(move |n3| (n2, n3)))
            .filter(|&(n2, n3)| {
                (n2, n3) != (0, 0) && (n2 * n2) as f64 / 36.0 + (n3 * n3) as f64 / 16.0 <= 1.21
            })
            .count();
        assert_eq!(gv.len(), brute);
        assert!(gv.iter().all(|wv| wv.q[0] == 0.0 && wv.n[0] == 0));
        // a wavevector exactly on the sphere is kept: |q| = 2π·1.5 at n = (0, 9) for Ly = 6
        let on = flow_gradient_wavevectors(&sheared([5.0, 6.0, 4.0], 0.0), TAU * 1.5).unwrap();
        assert!(on.iter().any(|wv| wv.n == [0, 9, 0]));
        assert!(flow_gradient_wavevectors(&bx, f64::NAN).is_err());
        assert!(flow_gradient_wavevectors(&sheared([0.0, 1.0, 1.0], 0.0), 1.0).is_err());
        assert!(flow_gradient_wavevectors(&bx, 0.5).unwrap().is_empty());
    }

    #[test]
    fn sq_of_a_lattice_peaks_at_its_reciprocal_vectors() {
        // 6³ simple cubic, a = 1, in a cubic box L = 6: S = N at q = 2π(m₁, m₂, 0), ≈ 0 elsewhere
        let p = simple_cubic(6, 1.0);
        let q_max = TAU * 1.5;
        let bound = round_off_bound(p.len(), q_max, 6.0 * 3f64.sqrt());
        let qs = flow_gradient_wavevectors(&LeesEdwardsBox::new([6.0; 3]), q_max).unwrap();
        // (±1,0), (0,±1), (±1,±1)
        assert_eq!(check_peaks(&p, &qs, 1.0, |_| true, bound), 8);
        // a lattice-compatible offset Δx = 2a: the generated q are shifted, the peaks are the
        // same 8 reciprocal vectors
        let bx = sheared([6.0; 3], 2.0);
        let qs = flow_gradient_wavevectors(&bx, q_max).unwrap();
        assert!(qs.iter().any(|wv| wv.n == [6, 2, 0])); // q = 2π(1, 0, 0) needs n₂ = n₁Δx/Lx
        assert_eq!(check_peaks(&p, &qs, 1.0, |_| true, bound), 8);
        let gv = gradient_vorticity_wavevectors(&bx, q_max).unwrap();
        assert_eq!(check_peaks(&p, &gv, 1.0, |_| true, bound), 8);
    }

    #[test]
    fn sq_is_invariant_under_image_shifts_for_every_generated_q() {
        // an offset that is not lattice compatible, random points
        let l = [5.0, 6.0, 4.0];
        let bx = sheared(l, 1.37);
        let p = random_points(9, 50, l);
        let mut qs = flow_gradient_wavevectors(&bx, TAU * 1.5).unwrap();
        qs.extend(gradient_vorticity_wavevectors(&bx, TAU * 1.5).unwrap());
        let s0 = structure_factor(&p, &qs).unwrap();
        let images = [[5.0, 0.0, 0.0], [1.37, 6.0, 0.0], [-1.37, -6.0, 4.0]];
        for (k, shift) in images.iter().enumerate() {
            let mut q = p.clone();
            q[k] = [q[k][0] + shift[0], q[k][1] + shift[1], q[k][2] + shift[2]];
            let s1 = structure_factor(&q, &qs).unwrap();
            for (a, b) in s0.iter().zip(&s1) {
                assert!((a - b).abs() < 1e-11, "{a} vs {b}");
            }
        }
        // the unsheared b₁ = (2π/Lx, 0, 0) is not periodic on this lattice: S changes
        let naive = [WaveVector {
            n: [1, 0, 0],
            q: [TAU / 5.0, 0.0, 0.0],
        }];
        let mut q = p.clone();
        q[1] = [q[1][0] + 1.37, q[1][1] + 6.0, q[1][2]];
        let d = structure_factor(&p, &naive).unwrap()[0] - structure_factor(&q, &naive).unwrap()[0];
        assert!(d.abs() > 1e-3, "{d}");
    }

    #[test]
    fn fcc_gives_its_111_peaks() {
        // 4³ conventional cells of a = 1.5 (N = 256): peaks at 2π(h,k,l)/a with h, k, l all odd
        // or all even
        let a = 1.5;
        let mut p = Vec::new();
        for c in simple_cubic(4, a) {
            for b in [
                [0.0, 0.0, 0.0],
                [0.5, 0.5, 0.0],
                [0.5, 0.0, 0.5],
                [0.0, 0.5, 0.5],
            ] {
                p.push([c[0] + a * b[0], c[1] + a * b[1], c[2] + a * b[2]]);
            }
        }
        let fcc = |h: [i64; 3]| h.iter().all(|c| c % 2 == 0) || h.iter().all(|c| c % 2 != 0);
        let bound = round_off_bound(p.len(), TAU * 12f64.sqrt() / a, 6.0 * 3f64.sqrt());
        let mut qs = Vec::new();
        for h in -2i32..=2 {
            for k in -2i32..=2 {
                for l in -2i32..=2 {
                    if (h, k, l) != (0, 0, 0) {
                        qs.push(WaveVector {
                            n: [4 * h, 4 * k, 4 * l],
                            q: [h, k, l].map(|c| TAU * c as f64 / a),
                        });
                    }
                }
            }
        }
        // 8 {111}, 6 {200}, 12 {220}, 8 {222} among the 124 cell-reciprocal vectors
        assert_eq!(check_peaks(&p, &qs, a, fcc, bound), 34);
        // in the flow–gradient plane: {200} and {220} only (l = 0 forces h, k even)
        let fg = flow_gradient_wavevectors(&LeesEdwardsBox::new([6.0; 3]), TAU * 2.9 / a).unwrap();
        assert_eq!(check_peaks(&p, &fg, a, fcc, bound), 8);
    }

    /// Strings along x at the given (y, z) sites, 8 points each at random x.
    fn strings(sites: &[[f64; 2]], lx: f64, seed: u64) -> Vec<[f64; 3]> {
        let mut r = SplitMix64::new(seed);
        let mut p = Vec::new();
        for s in sites {
            for _ in 0..8 {
                p.push([lx * r.uniform(), s[0], s[1]]);
            }
        }
        p
    }

    #[test]
    fn string_order_parameter_is_one_for_strings_and_small_for_a_liquid() {
        let q_ring = TAU * 1.25;
        // square lattice of strings, spacing 1, in Ly = Lz = 6; sheared box
        let sq: Vec<[f64; 2]> = (0..36).map(|k| [(k / 6) as f64, (k % 6) as f64]).collect();
        let bx = sheared([10.0, 6.0, 6.0], 3.3);
        let psi = string_order_parameter(&bx, &strings(&sq, 10.0, 1), q_ring).unwrap();
        assert!((psi - 1.0).abs() < 1e-12, "{psi}");
        // hexagonal lattice: rows along y at spacing 1, rows √3/2 apart in z, alternate rows
        // shifted by 1/2; Ly = 6, Lz = 4·√3/2 (commensurate)
        let hz = 3f64.sqrt() / 2.0;
        let hex: Vec<[f64; 2]> = (0..24)
            .map(|k| {
                let (row, col) = (k / 6, k % 6);
                [col as f64 + 0.5 * (row % 2) as f64, row as f64 * hz]
            })
            .collect();
        let bx = sheared([10.0, 6.0, 4.0 * hz], 1.1);
        let psi = string_order_parameter(&bx, &strings(&hex, 10.0, 2), q_ring).unwrap();
        assert!((psi - 1.0).abs() < 1e-12, "{psi}");
        // the first hexagonal ring 4π/√3 lies outside 2π·1.1: no Bragg peak in range
        let psi = string_order_parameter(&bx, &strings(&hex, 10.0, 2), TAU * 1.1).unwrap();
        assert!(psi < 0.5, "{psi}");
        // 500 random points: S ~ Exp(1) at each q, max over ~150 independent q ≈ 5.6 → ψ ≈ 0.011
        let l = [8.0; 3];
        let psi =
            string_order_parameter(&sheared(l, 2.5), &random_points(5, 500, l), q_ring).unwrap();
        assert!(psi < 0.05 && psi > 1.0 / 500.0, "{psi}");
        assert!(string_order_parameter(&bx, &[], q_ring).is_err());
        assert!(string_order_parameter(&bx, &[[0.0; 3]], 0.1).is_err());
    }

    #[test]
    fn structure_factor_rejects_bad_input_and_is_thread_count_independent() {
        let q = [WaveVector {
            n: [1, 0, 0],
            q: [1.0, 0.0, 0.0],
        }];
        assert_eq!(structure_factor(&[], &q), Err(StructureError::Empty));
        assert_eq!(
            structure_factor(&[[0.0; 3], [f64::NAN, 0.0, 0.0]], &q),
            Err(StructureError::NonFinite(1))
        );
        // two points at distance π along x: S(q = 1) = |1 + e^{−iπ}|²/2 = 0; S(2) = 2
        let two = [[0.0; 3], [std::f64::consts::PI, 0.0, 0.0]];
        let q2 = [
            q[0],
            WaveVector {
                n: [2, 0, 0],
                q: [2.0, 0.0, 0.0],
            },
        ];
        let s = structure_factor(&two, &q2).unwrap();
        assert!(s[0].abs() < 1e-30 && (s[1] - 2.0).abs() < 1e-15, "{s:?}");
        let l = [9.0, 8.0, 7.0];
        let bx = sheared(l, 2.2);
        let p = random_points(3, 300, l);
        let qs = flow_gradient_wavevectors(&bx, TAU).unwrap();
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| structure_factor(&p, &qs).unwrap())
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn sq_map_bins_and_averages_on_a_hand_made_case() {
        let l = [4.0, 5.0, 3.0];
        let (dx, dy) = (TAU / 4.0, TAU / 5.0);
        let mut map = SqMap::new(l, 3.0).unwrap();
        assert_eq!(map.half, [3, 4]); // ⌈3/1.571⌉ + 1, ⌈3/1.257⌉ + 1
        let wv = |qx: f64, qy: f64| WaveVector {
            n: [0; 3],
            q: [qx, qy, 0.0],
        };
        let frame1 = [
            wv(dx, 0.3 * dy),
            wv(dx, -0.4 * dy),
            wv(-dx, 1.6 * dy),
            wv(0.0, dy),
        ];
        map.add(&frame1, &[6.0, 4.0, 1.0, 3.0]).unwrap();
        let mut other = SqMap::new(l, 3.0).unwrap();
        other
            .add(&[wv(0.0, 1.2 * dy), wv(9.0 * dx, 0.0)], &[5.0, 7.0])
            .unwrap();
        map.merge(&other).unwrap();
        assert_eq!(map.dropped, 1); // i = 9 is off the grid
        let pt = |i: f64, j: f64, s: f64, count: u64| SqPoint {
            qx: i * dx,
            qy: j * dy,
            s,
            count,
        };
        assert_eq!(
            map.mean(),
            vec![
                pt(-1.0, 2.0, 1.0, 1),
                pt(0.0, 1.0, 4.0, 2),
                pt(1.0, 0.0, 5.0, 2)
            ]
        );
        assert_eq!(map.peak(10.0), Some(pt(1.0, 0.0, 5.0, 2)));
        assert_eq!(map.peak(1.3), Some(pt(0.0, 1.0, 4.0, 2))); // |q| = 1.257
        assert_eq!(map.peak(1.0), None);
        assert!(matches!(
            map.add(&frame1, &[1.0]),
            Err(StructureError::LengthMismatch(4, 1))
        ));
        let off_plane = [WaveVector {
            n: [0; 3],
            q: [0.0, 0.0, 1.0],
        }];
        assert!(map.add(&off_plane, &[1.0]).is_err());
        assert!(map.add(&frame1[..1], &[f64::NAN]).is_err());
        assert_eq!(
            map.merge(&SqMap::new(l, 2.0).unwrap()),
            Err(StructureError::MapMismatch)
        );
        assert!(SqMap::new([1.0, -1.0, 1.0], 1.0).is_err());
    }

    #[test]
    fn factorised_phases_equal_direct_summation() {
        // Random points in a sheared, non-cubic box, wavevectors of both planes: the
        // factorised sum equals the direct one to round-off, also for unwrapped points.
        let bx = sheared([5.3, 6.1, 4.7], 1.91);
        let mut rng = SplitMix64::new(77);
        let pos: Vec<[f64; 3]> = (0..300)
            .map(|_| {
                [
                    rng.uniform() * 12.0 - 3.0,
                    rng.uniform() * 6.1 + 6.1 * (rng.uniform() * 3.0 - 1.0).floor(),
                    rng.uniform() * 4.7,
                ]
            })
            .collect();
        let mut qs = flow_gradient_wavevectors(&bx, 9.0).unwrap();
        qs.extend(gradient_vorticity_wavevectors(&bx, 9.0).unwrap());
        let direct = structure_factor(&pos, &qs).unwrap();
        let fast = structure_factor_in_box(&bx, &pos, &qs).unwrap();
        for (d, f) in direct.iter().zip(&fast) {
            assert!((d - f).abs() <= 1e-9 * (1.0 + d.abs()), "{d} vs {f}");
        }
        assert!(structure_factor_in_box(&bx, &[], &qs).is_err());
    }
}
