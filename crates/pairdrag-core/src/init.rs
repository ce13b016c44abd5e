//! Initial states (physics.md §9.1): a generated random packing of unit-diameter spheres, or
//! centres read from an `x,y,z` CSV file.
//!
//! # Random packing: soft-sphere energy minimisation
//!
//! [`random_packing`] places N centres uniformly at random in the periodic box (no shear
//! offset), then removes every overlap by minimising the soft harmonic energy
//!
//! ```text
//! E = Σ_{i<j, r_ij < σ} ½ (σ − r_ij)²,     σ = (1 + min_gap)(1 + 10⁻³)
//! ```
//!
//! with FIRE (Bitzek et al., PRL 97, 170201, 2006, in the semi-implicit "FIRE 2.0" form of
//! Guénolé et al., Comput. Mater. Sci. 175, 109584, 2020; unit masses). The 10⁻³ margin makes
//! the minimiser aim slightly beyond the target, so the target is cleared long before E reaches
//! zero. Pairs are found with a Verlet list (cut-off σ + skin) built from a periodic cell list
//! with cells at least σ + skin wide; when a box has fewer than three cells along some axis, the
//! list is built by brute force over all pairs. The list is rebuilt whenever some centre has
//! moved more than skin/2 since the last build, so it always holds every pair closer than σ.
//! Distances use the minimum image, which needs σ < L/2 along every axis.
//!
//! **Stopping criterion**: minimisation stops as soon as every pair's centre distance satisfies
//! r ≥ 1 + min_gap (surface gap ≥ min_gap); the centres are then wrapped into [0, L) and checked
//! once more against a freshly built list. If FIRE instead settles into a jammed minimum (largest
//! force below 10⁻¹³ with overlaps left, which happens when the effective φ·σ³ is above the
//! system's jamming density, ≈ 0.64 for large N but lower and scattered for small N), it starts
//! again from fresh random centres, up to [`MAX_ATTEMPTS`] starts while iterations × N stays
//! below 5·10⁷. If all fail or [`MAX_ITERATIONS`] FIRE steps are spent, the result is
//! [`InitError::PackingFailed`]. Volume fractions φ = Nπ/(6V) ≥ 0.64 (random close packing) are
//! refused up front with [`InitError::TooDense`]. In practice φ ≤ 0.61 (min_gap = 0.005)
//! succeeds at the first start in a few hundred FIRE steps; φ = 0.62 needs restarts for
//! N ≲ 200; φ = 0.63 fails.
//!
//! **Determinism**: the result is a pure function of (n, lengths, min_gap, seed). Particle i's
//! start point in attempt a comes from
//! `SplitMix64::new(hash_words(&[INIT_STREAM, seed, a, i]))`. Forces and neighbour lists are
//! computed in parallel with rayon, but each particle sums its own pair terms in its own
//! neighbour-list order (which depends only on the positions), and every reduction
//! over particles runs sequentially in index order, so the bits do not depend on the thread
//! count or scheduling.
//!
//! # CSV input
//!
//! [`read_positions_csv`] reads one `x,y,z` centre per line, wraps it into the box and refuses
//! any pair with centre distance r ≤ 1 (touching or overlapping hard cores).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::lees_edwards::LeesEdwardsBox;
use crate::neighbours::build_verlet_list;
use crate::rng::{hash_words, SplitMix64};
use crate::vec3::{dot, sub, V3};

/// The generator refuses φ = Nπ/(6V) at or above random close packing.
pub const PHI_MAX: f64 = crate::config::PHI_RCP;

/// Relative margin of the minimiser's contact distance σ over the target 1 + min_gap.
pub const SIGMA_MARGIN: f64 = 1e-3;

/// Iteration cap of the FIRE minimisation, summed over all attempts.
pub const MAX_ITERATIONS: usize = 500_000;

/// Fresh random starts tried (the first included) when FIRE finds a jammed minimum.
pub const MAX_ATTEMPTS: u64 = 4;

/// No further attempt once iterations × N exceeds this (about 25 000 iterations at N = 2000).
const RETRY_WORK: f64 = 5e7;

/// Key word separating the packing's random stream from every other use of the seed.
const INIT_STREAM: u64 = 0x1a17_5eed_7061_636b;

/// Verlet skin, in units of σ.
const SKIN_FRACTION: f64 = 0.3;

/// FIRE parameters (Bitzek et al. 2006; Guénolé et al. 2020).
const FIRE_DT_START: f64 = 0.05;
const FIRE_DT_MAX: f64 = 0.5;
const FIRE_DT_MIN: f64 = 1e-4;
const FIRE_N_DELAY: usize = 5;
const FIRE_F_INC: f64 = 1.1;
const FIRE_F_DEC: f64 = 0.5;
const FIRE_ALPHA_START: f64 = 0.1;
const FIRE_F_ALPHA: f64 = 0.99;

/// Below this largest force (in the soft energy's units, spring constant 1) with overlaps
/// left, the minimiser has found a jammed minimum and cannot remove them.
const JAMMED_FORCE: f64 = 1e-13;

/// Particles per rayon task in the force and neighbour loops.
const PAR_MIN_LEN: usize = 128;

/// Why an initial state could not be made or read.
#[derive(Debug, thiserror::Error)]
pub enum InitError {
    #[error(
        "volume fraction phi = {phi} is at or above random close packing ({PHI_MAX}); \
         no random packing exists"
    )]
    TooDense { phi: f64 },
    #[error(
        "random packing failed to remove overlaps at phi = {phi} after {iterations} iterations"
    )]
    PackingFailed { phi: f64, iterations: usize },
    #[error("need at least 2 particles, got n = {n}")]
    TooFewParticles { n: usize },
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error(
        "box length L = {length} is too small: the minimum image needs L > {min} \
         (twice the contact distance)"
    )]
    BoxTooSmall { length: f64, min: f64 },
    #[error("cannot read positions file {}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", .path.display())]
    Csv {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error(
        "particles {i} and {j} (0-based, in file order) overlap: surface gap r - 1 = {gap} \
         (must be > 0)"
    )]
    Overlap { i: usize, j: usize, gap: f64 },
}

/// φ = Nπ/(6V) for N unit spheres in a box.
fn volume_fraction(n: usize, lengths: V3) -> f64 {
    n as f64 * crate::units::SPHERE_VOLUME / (lengths[0] * lengths[1] * lengths[2])
}

fn check_lengths(lengths: V3, contact: f64) -> Result<(), InitError> {
    for &l in &lengths {
        if !(l.is_finite() && l > 0.0) {
            return Err(InitError::InvalidParameter {
                name: "box length",
                value: l,
                reason: "must be positive and finite",
            });
        }
    }
    for &l in &lengths {
        if l <= 2.0 * contact {
            return Err(InitError::BoxTooSmall {
                length: l,
                min: 2.0 * contact,
            });
        }
    }
    Ok(())
}

/// A neighbour list in compressed rows: the neighbours of i are `list[start[i]..start[i + 1]]`.
struct NeighbourList {
    start: Vec<usize>,
    list: Vec<u32>,
}

impl NeighbourList {
    #[inline]
    fn of(&self, i: usize) -> &[u32] {
        &self.list[self.start[i]..self.start[i + 1]]
    }
}

/// For every i, the j with minimum-image distance below `cutoff` (only j > i with `half`),
/// sorted by index: the simulation's cell list with a zero shear offset.
fn build_neighbours(pos: &[V3], lengths: V3, cutoff: f64, half: bool) -> NeighbourList {
    let verlet = build_verlet_list(&LeesEdwardsBox::new(lengths), pos, cutoff);
    if half {
        NeighbourList {
            start: verlet.starts,
            list: verlet.partners,
        }
    } else {
        let (start, list) = verlet.full_rows();
        NeighbourList { start, list }
    }
}

/// Smallest minimum-image centre distance over all pairs closer than `cutoff`, or `cutoff` if
/// none is.
fn min_pair_distance(pos: &[V3], lengths: V3, cutoff: f64) -> f64 {
    let bx = LeesEdwardsBox::new(lengths);
    let nl = build_neighbours(pos, lengths, cutoff, true);
    let mut rmin = cutoff;
    for (i, &pi) in pos.iter().enumerate() {
        for &j in nl.of(i) {
            let d = bx.minimum_image(sub(pos[j as usize], pi));
            rmin = rmin.min(dot(d, d).sqrt());
        }
    }
    rmin
}

/// Soft harmonic forces F_i = Σ_j (σ − r_ij) r̂_ji over listed pairs with r < σ, and each
/// particle's smallest centre distance among them (σ if none). Each particle sums its own
/// terms in list order.
fn soft_forces(
    pos: &[V3],
    nl: &NeighbourList,
    lengths: V3,
    sigma: f64,
    force: &mut [V3],
    rmin: &mut [f64],
) {
    let bx = LeesEdwardsBox::new(lengths);
    let s2 = sigma * sigma;
    force
        .par_iter_mut()
        .zip(rmin.par_iter_mut())
        .enumerate()
        .with_min_len(PAR_MIN_LEN)
        .for_each(|(i, (f, rm))| {
            let pi = pos[i];
            let mut acc = [0.0; 3];
            let mut m = sigma;
            for &j in nl.of(i) {
                let d = bx.minimum_image(sub(pos[j as usize], pi));
                let r2 = dot(d, d);
                if r2 < s2 && r2 > 0.0 {
                    let r = r2.sqrt();
                    // force on i pushes it away from j: −(σ − r) d/r
                    let c = (sigma - r) / r;
                    acc[0] -= c * d[0];
                    acc[1] -= c * d[1];
                    acc[2] -= c * d[2];
                    m = m.min(r);
                } else if r2 == 0.0 {
                    m = 0.0;
                }
            }
            *f = acc;
            *rm = m;
        });
}

/// N non-overlapping unit-diameter spheres in the periodic box `lengths` (no shear offset),
/// every pair's centre distance r ≥ 1 + `min_gap`, centres wrapped into [0, L). Deterministic
/// for a seed, whatever the rayon thread count. See the module documentation for the method.
pub fn random_packing(
    n: usize,
    lengths: [f64; 3],
    min_gap: f64,
    seed: u64,
) -> Result<Vec<[f64; 3]>, InitError> {
    packing_with_stats(n, lengths, min_gap, seed).map(|(pos, _)| pos)
}

/// How one FIRE minimisation ended.
enum Outcome {
    /// Every pair reached r ≥ the stopping distance.
    Converged,
    /// Forces vanished with pairs still closer than the stopping distance.
    Jammed,
    /// The iteration budget ran out.
    Exhausted,
}

/// FIRE minimiser of the soft harmonic energy over a fixed set of centres.
struct Minimiser {
    lengths: V3,
    cutoff: f64,
    half_skin2: f64,
    pos: Vec<V3>,
    reference: Vec<V3>,
    nl: NeighbourList,
    vel: Vec<V3>,
    force: Vec<V3>,
    rmin: Vec<f64>,
    iterations: usize,
    rebuilds: usize,
}

impl Minimiser {
    fn new(pos: Vec<V3>, lengths: V3, cutoff: f64, skin: f64) -> Self {
        let n = pos.len();
        let nl = build_neighbours(&pos, lengths, cutoff, false);
        Minimiser {
            lengths,
            cutoff,
            half_skin2: 0.25 * skin * skin,
            reference: pos.clone(),
            pos,
            nl,
            vel: vec![[0.0; 3]; n],
            force: vec![[0.0; 3]; n],
            rmin: vec![0.0; n],
            iterations: 0,
            rebuilds: 0,
        }
    }

    fn rebuild(&mut self) {
        self.nl = build_neighbours(&self.pos, self.lengths, self.cutoff, false);
        self.reference.copy_from_slice(&self.pos);
        self.rebuilds += 1;
    }

    /// Minimises E with contact distance `sigma` (≤ cutoff − skin) from rest until every pair
    /// has r ≥ `stop_r`, the forces vanish, or `self.iterations` reaches `max_iterations`.
    fn run(&mut self, sigma: f64, stop_r: f64, max_iterations: usize) -> Outcome {
        let mut dt = FIRE_DT_START;
        let mut alpha = FIRE_ALPHA_START;
        let mut n_positive = 0usize;
        self.vel.iter_mut().for_each(|v| *v = [0.0; 3]);
        while self.iterations < max_iterations {
            // keep the list valid: rebuild once any centre moved more than skin/2
            let mut max_disp2: f64 = 0.0;
            for (p, r) in self.pos.iter().zip(&self.reference) {
                let d = sub(*p, *r);
                max_disp2 = max_disp2.max(dot(d, d));
            }
            if max_disp2 > self.half_skin2 {
                self.rebuild();
            }
            soft_forces(
                &self.pos,
                &self.nl,
                self.lengths,
                sigma,
                &mut self.force,
                &mut self.rmin,
            );
            let r_smallest = self.rmin.iter().cloned().fold(f64::INFINITY, f64::min);
            if r_smallest >= stop_r {
                return Outcome::Converged;
            }
            // sequential reductions in index order
            let (mut power, mut f2, mut fmax2) = (0.0, 0.0, 0.0f64);
            for (f, v) in self.force.iter().zip(&self.vel) {
                power += dot(*f, *v);
                let ff = dot(*f, *f);
                f2 += ff;
                fmax2 = fmax2.max(ff);
            }
            if fmax2.sqrt() < JAMMED_FORCE {
                return Outcome::Jammed;
            }
            self.iterations += 1;

            // FIRE 2.0 step (semi-implicit Euler, half-step back-off on uphill motion)
            if power > 0.0 {
                n_positive += 1;
                if n_positive > FIRE_N_DELAY {
                    dt = (dt * FIRE_F_INC).min(FIRE_DT_MAX);
                    alpha *= FIRE_F_ALPHA;
                }
            } else {
                n_positive = 0;
                dt = (dt * FIRE_F_DEC).max(FIRE_DT_MIN);
                alpha = FIRE_ALPHA_START;
                for (p, v) in self.pos.iter_mut().zip(self.vel.iter_mut()) {
                    for k in 0..3 {
                        p[k] -= 0.5 * dt * v[k];
                    }
                    *v = [0.0; 3];
                }
            }
            // v ← v + dt F, then mix v ← (1 − α) v + α |v| F̂ with the new |v|
            let mut v2 = 0.0;
            for (v, f) in self.vel.iter_mut().zip(&self.force) {
                for k in 0..3 {
                    v[k] += dt * f[k];
                }
                v2 += dot(*v, *v);
            }
            let mix = if f2 > 0.0 {
                alpha * (v2 / f2).sqrt()
            } else {
                0.0
            };
            for ((p, v), f) in self
                .pos
                .iter_mut()
                .zip(self.vel.iter_mut())
                .zip(&self.force)
            {
                for k in 0..3 {
                    v[k] = (1.0 - alpha) * v[k] + mix * f[k];
                    p[k] += dt * v[k];
                }
            }
        }
        Outcome::Exhausted
    }
}

/// [`random_packing`] that also returns the number of FIRE iterations used.
fn packing_with_stats(
    n: usize,
    lengths: [f64; 3],
    min_gap: f64,
    seed: u64,
) -> Result<(Vec<[f64; 3]>, usize), InitError> {
    if n < 2 {
        return Err(InitError::TooFewParticles { n });
    }
    if !(min_gap.is_finite() && min_gap >= 0.0) {
        return Err(InitError::InvalidParameter {
            name: "min_gap",
            value: min_gap,
            reason: "must be finite and non-negative",
        });
    }
    let sigma = (1.0 + min_gap) * (1.0 + SIGMA_MARGIN);
    check_lengths(lengths, sigma)?;
    let phi = volume_fraction(n, lengths);
    // relative tolerance: a box made for exactly φ = 0.64 rounds to 0.63999…
    if phi >= PHI_MAX * (1.0 - 1e-12) {
        return Err(InitError::TooDense { phi });
    }
    let target = 1.0 + min_gap;
    let bx = LeesEdwardsBox::new(lengths);

    // the skin may not push the list cut-off past what the minimum image supports; it only
    // has to be positive.
    let lmin = lengths.iter().cloned().fold(f64::INFINITY, f64::min);
    let skin = (SKIN_FRACTION * sigma)
        .min(0.5 * lmin - sigma)
        .max(1e-3 * sigma);
    let cutoff = sigma + skin;

    let mut iterations = 0;
    for attempt in 0..MAX_ATTEMPTS {
        let start: Vec<V3> = (0..n)
            .map(|i| {
                let mut g = SplitMix64::new(hash_words(&[INIT_STREAM, seed, attempt, i as u64]));
                [0, 1, 2].map(|k| g.uniform() * lengths[k])
            })
            .collect();
        let mut m = Minimiser::new(start, lengths, cutoff, skin);
        let outcome = loop {
            match m.run(sigma, target, MAX_ITERATIONS - iterations) {
                Outcome::Converged => {
                    let wrapped: Vec<V3> = m.pos.iter().map(|&p| bx.wrap(p)).collect();
                    if min_pair_distance(&wrapped, lengths, cutoff) >= target {
                        iterations += m.iterations;
                        log::debug!(
                            "random packing: n = {n}, phi = {phi:.4}, converged after \
                             {iterations} iterations (attempt {attempt}, {} list rebuilds)",
                            m.rebuilds
                        );
                        return Ok((wrapped, iterations));
                    }
                    // wrapping rounded a pair below the target: go on from the wrapped centres
                    m.pos = wrapped;
                    m.rebuild();
                }
                other => break other,
            }
        };
        iterations += m.iterations;
        log::debug!(
            "random packing: attempt {attempt} at phi = {phi:.4} {} after {} iterations",
            if matches!(outcome, Outcome::Jammed) {
                "jammed"
            } else {
                "ran out of iterations"
            },
            m.iterations
        );
        // a fresh start helps small systems, whose jamming density fluctuates; large ones
        // jam at the same φ every time, so stop once the work spent is large
        if !matches!(outcome, Outcome::Jammed) || (iterations as f64) * (n as f64) > RETRY_WORK {
            break;
        }
    }
    Err(InitError::PackingFailed { phi, iterations })
}

/// Reads centres from an `x,y,z` CSV file (one centre per line, comma-separated; an optional
/// header line starting with a letter such as `x,y,z`; blank lines and lines starting with `#`
/// are ignored), wraps them into the periodic box `lengths` and checks that no pair has centre
/// distance r ≤ 1 (minimum image, no shear offset). Needs at least 2 centres.
pub fn read_positions_csv(path: &Path, lengths: [f64; 3]) -> Result<Vec<[f64; 3]>, InitError> {
    check_lengths(lengths, 1.0)?;
    let text = std::fs::read_to_string(path).map_err(|source| InitError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let bx = LeesEdwardsBox::new(lengths);
    let csv_err = |line: usize, message: String| InitError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut pos: Vec<V3> = Vec::new();
    let mut seen_data_or_header = false;
    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim_start_matches('\u{feff}').trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !seen_data_or_header {
            seen_data_or_header = true;
            if line.chars().next().is_some_and(|c| c.is_alphabetic()) {
                continue; // header
            }
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 3 {
            return Err(csv_err(
                line_no,
                format!(
                    "expected 3 comma-separated values x,y,z, found {}",
                    fields.len()
                ),
            ));
        }
        let mut p = [0.0; 3];
        for (c, (field, name)) in fields.iter().zip(["x", "y", "z"]).enumerate() {
            let v: f64 = field
                .parse()
                .map_err(|_| csv_err(line_no, format!("{name} = {field:?} is not a number")))?;
            if !v.is_finite() {
                return Err(csv_err(
                    line_no,
                    format!("{name} = {field:?} is not finite"),
                ));
            }
            p[c] = v;
        }
        pos.push(bx.wrap(p));
    }
    if pos.len() < 2 {
        return Err(InitError::TooFewParticles { n: pos.len() });
    }
    // the first overlapping pair in (i, j) order
    let nl = build_neighbours(&pos, lengths, 1.0 + 1e-12, true);
    for (i, &pi) in pos.iter().enumerate() {
        let mut worst: Option<(usize, f64)> = None;
        for &j in nl.of(i) {
            let j = j as usize;
            let d = bx.minimum_image(sub(pos[j], pi));
            let r = dot(d, d).sqrt();
            if r <= 1.0 && worst.is_none_or(|(jw, _)| j < jw) {
                worst = Some((j, r));
            }
        }
        if let Some((j, r)) = worst {
            return Err(InitError::Overlap { i, j, gap: r - 1.0 });
        }
    }
    Ok(pos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::cubic_box_length;

    /// Smallest centre distance over all pairs by brute force with the minimum image.
    fn brute_min_distance(pos: &[V3], lengths: V3) -> f64 {
        let bx = LeesEdwardsBox::new(lengths);
        let mut m = f64::INFINITY;
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let d = bx.minimum_image(sub(pos[j], pos[i]));
                m = m.min(dot(d, d).sqrt());
            }
        }
        m
    }

    fn check_packing(n: usize, phi: f64, min_gap: f64, seed: u64) -> Vec<V3> {
        let l = cubic_box_length(n, phi);
        let lengths = [l; 3];
        let pos = random_packing(n, lengths, min_gap, seed).expect("packing");
        assert_eq!(pos.len(), n);
        for p in &pos {
            for k in 0..3 {
                assert!((0.0..l).contains(&p[k]), "{p:?} outside [0, {l})");
            }
        }
        let m = brute_min_distance(&pos, lengths);
        assert!(m >= 1.0 + min_gap, "min distance {m} < {}", 1.0 + min_gap);
        pos
    }

    fn bits(pos: &[V3]) -> Vec<u64> {
        pos.iter().flat_map(|p| p.map(f64::to_bits)).collect()
    }

    #[test]
    fn packing_at_054_has_no_overlap_and_is_deterministic() {
        let a = check_packing(200, 0.54, 0.005, 7);
        let b = check_packing(200, 0.54, 0.005, 7);
        assert_eq!(bits(&a), bits(&b));
        let c = check_packing(200, 0.54, 0.005, 8);
        assert_ne!(bits(&a), bits(&c));
    }

    #[test]
    fn packing_at_060_has_no_overlap() {
        check_packing(100, 0.60, 0.005, 3);
    }

    #[test]
    fn packing_is_independent_of_thread_count() {
        let l = cubic_box_length(200, 0.56);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| random_packing(200, [l; 3], 0.005, 11).unwrap())
        };
        assert_eq!(bits(&run(1)), bits(&run(3)));
    }

    #[test]
    fn small_box_uses_brute_force_neighbours() {
        // N = 50 at φ = 0.54: L = 3.65 < 3 cells of width σ + skin
        check_packing(50, 0.54, 0.005, 1);
        // non-cubic box: one short axis
        let pos = random_packing(60, [3.0, 6.0, 6.0], 0.0, 2).unwrap();
        assert!(brute_min_distance(&pos, [3.0, 6.0, 6.0]) >= 1.0);
    }

    #[test]
    fn too_dense_and_bad_input_are_refused() {
        let l = cubic_box_length(100, 0.64);
        match random_packing(100, [l; 3], 0.005, 1) {
            Err(InitError::TooDense { phi }) => assert!((phi - 0.64).abs() < 1e-9),
            other => panic!("expected TooDense, got {other:?}"),
        }
        assert!(matches!(
            random_packing(1, [5.0; 3], 0.0, 1),
            Err(InitError::TooFewParticles { n: 1 })
        ));
        assert!(matches!(
            random_packing(10, [5.0; 3], -0.1, 1),
            Err(InitError::InvalidParameter { .. })
        ));
        assert!(matches!(
            random_packing(2, [1.5, 5.0, 5.0], 0.0, 1),
            Err(InitError::BoxTooSmall { .. })
        ));
    }

    #[test]
    fn jammed_packing_fails_with_phi_and_iterations() {
        let l = cubic_box_length(100, 0.635);
        match random_packing(100, [l; 3], 0.005, 1) {
            Err(e @ InitError::PackingFailed { .. }) => {
                let InitError::PackingFailed { phi, iterations } = e else {
                    unreachable!()
                };
                assert!((phi - 0.635).abs() < 1e-9 && iterations > 0);
                assert!(e.to_string().contains("phi = 0.63"), "{e}");
            }
            other => panic!("expected PackingFailed, got {other:?}"),
        }
    }

    #[test]
    fn error_messages_name_the_quantity() {
        let e = InitError::PackingFailed {
            phi: 0.63,
            iterations: 12,
        };
        assert_eq!(
            e.to_string(),
            "random packing failed to remove overlaps at phi = 0.63 after 12 iterations"
        );
        assert!(InitError::TooDense { phi: 0.65 }
            .to_string()
            .contains("phi = 0.65"));
    }

    struct TempFile(PathBuf);
    impl TempFile {
        fn new(tag: &str, contents: &str) -> Self {
            let name = format!(
                "pairdrag-init-{tag}-{}-{:?}.csv",
                std::process::id(),
                std::thread::current().id()
            )
            .replace(['(', ')'], "");
            let path = std::env::temp_dir().join(name);
            std::fs::write(&path, contents).unwrap();
            TempFile(path)
        }
    }
    impl Drop for TempFile {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    #[test]
    fn csv_round_trip_with_header_and_comment() {
        let l = cubic_box_length(50, 0.45);
        let lengths = [l; 3];
        let pos = random_packing(50, lengths, 0.005, 5).unwrap();
        let mut text = String::from("x,y,z\n# written by the init test\n\n");
        for p in &pos {
            text.push_str(&format!("{},{},{}\n", p[0], p[1], p[2]));
        }
        text.push_str("# trailing comment\n");
        let f = TempFile::new("roundtrip", &text);
        let back = read_positions_csv(&f.0, lengths).unwrap();
        assert_eq!(bits(&back), bits(&pos));
    }

    #[test]
    fn csv_positions_are_wrapped() {
        let f = TempFile::new("wrap", "-0.5, 2.0, 11.0\n3.0,3.0,3.0\r\n");
        let pos = read_positions_csv(&f.0, [10.0; 3]).unwrap();
        assert_eq!(pos[0], [9.5, 2.0, 1.0]);
        assert_eq!(pos[1], [3.0, 3.0, 3.0]);
    }

    #[test]
    fn csv_overlap_names_the_pair() {
        // 0 and 2 are apart; 1 and 3 overlap across the periodic boundary in x
        let f = TempFile::new("overlap", "x,y,z\n1,1,1\n0.2,5,5\n3,3,3\n9.5,5,5\n");
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(InitError::Overlap { i, j, gap }) => {
                assert_eq!((i, j), (1, 3));
                assert!((gap - (0.7 - 1.0)).abs() < 1e-12, "gap {gap}");
            }
            other => panic!("expected Overlap, got {other:?}"),
        }
        // touching (r = 1 exactly) is refused too
        let f = TempFile::new("touch", "1,1,1\n2,1,1\n");
        assert!(matches!(
            read_positions_csv(&f.0, [10.0; 3]),
            Err(InitError::Overlap { i: 0, j: 1, .. })
        ));
    }

    #[test]
    fn malformed_csv_names_the_line() {
        let f = TempFile::new("bad", "x,y,z\n# c\n1,1,1\n\n3,abc,3\n");
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(e @ InitError::Csv { line, .. }) => {
                assert_eq!(line, 5);
                let msg = e.to_string();
                assert!(msg.contains(":5:") && msg.contains("abc"), "{msg}");
            }
            other => panic!("expected Csv, got {other:?}"),
        }
        let f = TempFile::new("short", "1,1,1\n3,3\n");
        assert!(matches!(
            read_positions_csv(&f.0, [10.0; 3]),
            Err(InitError::Csv { line: 2, .. })
        ));
        let f = TempFile::new("one", "1,1,1\n");
        assert!(matches!(
            read_positions_csv(&f.0, [10.0; 3]),
            Err(InitError::TooFewParticles { n: 1 })
        ));
        let missing = std::env::temp_dir().join("pairdrag-init-no-such-file.csv");
        match read_positions_csv(&missing, [10.0; 3]) {
            Err(e @ InitError::Io { .. }) => {
                assert!(e.to_string().contains("pairdrag-init-no-such-file.csv"))
            }
            other => panic!("expected Io, got {other:?}"),
        }
    }
}
