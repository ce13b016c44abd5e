//! Initial states (docs/model.md §9.1): a generated random packing of spheres with given radii
//! (equal or not), or centres — and optionally radii — read from a CSV file.
//!
//! Lengths are in d, the diameter of the small spheres; radii a_k are in d too (a = 0.5 for a
//! monodisperse suspension). The surface gap of a pair is h = r − (a_i + a_j) and the volume
//! fraction φ = Σ_k (4/3)π a_k³ / V ([`volume_fraction`]).
//!
//! # Random packing: soft-sphere energy minimisation
//!
//! [`random_packing`] places N centres uniformly at random in the periodic box (no shear
//! offset), then removes every overlap by minimising the soft harmonic energy
//!
//! ```text
//! E = Σ_{i<j, r_ij < σ_ij} ½ (σ_ij − r_ij)²,     σ_ij = (a_i + a_j + min_gap)(1 + 10⁻³)
//! ```
//!
//! i.e. it packs spheres of radius a_k + min_gap/2, with FIRE (Bitzek et al., PRL 97, 170201,
//! 2006, in the semi-implicit "FIRE 2.0" form of Guénolé et al., Comput. Mater. Sci. 175,
//! 109584, 2020; unit masses, whatever the radius: only the minimum matters, not the path). The
//! 10⁻³ margin makes the minimiser aim slightly beyond the target, so the target is cleared long
//! before E reaches zero. Pairs are found with a Verlet list built from a periodic cell list; its
//! cut-off is the largest contact distance σ_max = (2 a_max + min_gap)(1 + 10⁻³) plus a skin,
//! so it holds every pair that can interact whatever the species (with very unequal radii the
//! list therefore carries many small–small pairs that never interact, a cost, not an error).
//! Cells are at least σ_max + skin wide; when a box has fewer than three cells along some axis,
//! the list is built by brute force over all pairs. The list is rebuilt whenever some centre has
//! moved more than skin/2 since the last build, so it always holds every pair closer than its
//! σ_ij. Distances use the minimum image, which needs σ_max < L/2 along every axis.
//!
//! **Stopping criterion**: minimisation stops as soon as every pair satisfies
//! r ≥ a_i + a_j + min_gap (surface gap ≥ min_gap); the centres are then wrapped into [0, L)
//! and checked once more against a freshly built list. If FIRE instead settles into a jammed
//! minimum (largest force below 10⁻¹³ with overlaps left, which happens when the effective
//! volume fraction of the enlarged spheres is above the system's jamming density, ≈ 0.64 for
//! large monodisperse N but lower and scattered for small N), it starts again from fresh random
//! centres, up to [`MAX_ATTEMPTS`] starts while iterations × N stays below 5·10⁷. If all fail
//! or [`MAX_ITERATIONS`] FIRE steps are spent, the result is [`InitError::PackingFailed`].
//! Volume fractions φ ≥ 0.64 (monodisperse random close packing) are refused up front with
//! [`InitError::TooDense`], for unequal radii too, although bidisperse packings jam somewhat
//! above it. In practice, for equal radii, φ ≤ 0.61 (min_gap = 0.005) succeeds at the first
//! start in a few hundred FIRE steps; φ = 0.62 needs restarts for N ≲ 200; φ = 0.63 fails.
//! A 1:1.4 (diameter) half-and-half mixture packs more easily: at N = 300, φ ≤ 0.60 takes
//! ≲ 300 steps, φ = 0.62 about 10³ and φ = 0.63 3·10³–10⁴ (N = 2000: 2·10³), while φ = 0.635
//! succeeds for some seeds only.
//!
//! **Determinism**: the result is a pure function of (radii, lengths, min_gap, seed). Particle
//! i's start point in attempt a comes from
//! `SplitMix64::new(hash_words(&[INIT_STREAM, seed, a, i]))` (independent of its radius).
//! Forces and neighbour lists are computed in parallel with rayon, but each particle sums its
//! own pair terms in its own neighbour-list order (which depends only on the positions), and
//! every reduction over particles runs sequentially in index order, so the bits do not depend
//! on the thread count or scheduling. With all radii 0.5 the arithmetic is that of the former
//! unit-diameter generator (a_i + a_j = 1 exactly), so monodisperse packings are unchanged.
//!
//! # CSV input
//!
//! [`read_positions_csv`] reads one `x,y,z` or `x,y,z,radius` row per line, wraps the centres
//! into the box and refuses any pair with r ≤ a_i + a_j (touching or overlapping hard cores;
//! a_i = 0.5 without a radius column).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::lees_edwards::LeesEdwardsBox;
use crate::neighbours::build_verlet_list;
use crate::rng::{hash_words, SplitMix64};
use crate::vec3::{dot, sub, V3};

/// The generator refuses φ = Σ_k (4/3)π a_k³ / V at or above (monodisperse) random close
/// packing.
pub const PHI_MAX: f64 = crate::config::PHI_RCP;

/// Relative margin of the minimiser's contact distance σ_ij over the target a_i + a_j + min_gap.
pub const SIGMA_MARGIN: f64 = 1e-3;

/// Iteration cap of the FIRE minimisation, summed over all attempts.
pub const MAX_ITERATIONS: usize = 500_000;

/// Fresh random starts tried (the first included) when FIRE finds a jammed minimum.
pub const MAX_ATTEMPTS: u64 = 4;

/// Radius of a sphere in a CSV file without a radius column (d/2).
pub const DEFAULT_RADIUS: f64 = crate::laws::RADIUS;

/// No further attempt once iterations × N exceeds this (about 25 000 iterations at N = 2000).
const RETRY_WORK: f64 = 5e7;

/// Key word separating the packing's random stream from every other use of the seed.
const INIT_STREAM: u64 = 0x1a17_5eed_7061_636b;

/// Verlet skin, in units of σ_max.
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

/// Particles per rayon work item in the force and neighbour loops.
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
    /// The caller's stop request (a signal during set-up) ended the packing.
    #[error("random packing stopped on request after {iterations} iterations")]
    Stopped { iterations: usize },
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("invalid radius a = {value} of particle {i} (0-based): must be positive and finite")]
    InvalidRadius { i: usize, value: f64 },
    #[error(
        "box length L = {length} is too small: the minimum image needs L > {min} \
         (twice the largest contact distance)"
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
        "particles {i} and {j} (0-based, in file order) overlap: surface gap \
         r - (a_i + a_j) = {gap} (must be > 0)"
    )]
    Overlap { i: usize, j: usize, gap: f64 },
}

/// φ = Σ_k (4/3)π a_k³ / V = Σ_k π d_k³ / (6V) of spheres with radii `radii` (in d) in the box
/// `lengths`. The sum is compensated (Neumaier), so φ is correct to rounding for any N and
/// order; with all radii 0.5 it is N π/(6V) bit for bit.
pub fn volume_fraction(radii: &[f64], lengths: [f64; 3]) -> f64 {
    sum_diameters_cubed(radii) * crate::units::SPHERE_VOLUME
        / (lengths[0] * lengths[1] * lengths[2])
}

/// Edge of the cubic box in which spheres with radii `radii` have volume fraction `phi`:
/// L = (Σ_k π d_k³ / (6φ))^(1/3). With all radii 0.5 it equals
/// [`crate::units::cubic_box_length`] bit for bit.
pub fn cubic_box_length_for(radii: &[f64], phi: f64) -> f64 {
    (sum_diameters_cubed(radii) * crate::units::SPHERE_VOLUME / phi).cbrt()
}

/// Σ_k (2 a_k)³ with Neumaier's compensated summation (exact for equal radii 0.5: Σ 1 = N).
fn sum_diameters_cubed(radii: &[f64]) -> f64 {
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    for &a in radii {
        let d = 2.0 * a;
        let x = d * d * d;
        let t = sum + x;
        comp += if sum.abs() >= x.abs() {
            (sum - t) + x
        } else {
            (x - t) + sum
        };
        sum = t;
    }
    sum + comp
}

/// Largest radius, after checking that every radius is positive and finite.
fn check_radii(radii: &[f64]) -> Result<f64, InitError> {
    let mut a_max: f64 = 0.0;
    for (i, &a) in radii.iter().enumerate() {
        if !(a.is_finite() && a > 0.0) {
            return Err(InitError::InvalidRadius { i, value: a });
        }
        a_max = a_max.max(a);
    }
    Ok(a_max)
}

fn check_lengths_finite(lengths: V3) -> Result<(), InitError> {
    for &l in &lengths {
        if !(l.is_finite() && l > 0.0) {
            return Err(InitError::InvalidParameter {
                name: "box length",
                value: l,
                reason: "must be positive and finite",
            });
        }
    }
    Ok(())
}

/// Box lengths positive and finite and each above twice the largest contact distance.
fn check_lengths(lengths: V3, contact: f64) -> Result<(), InitError> {
    check_lengths_finite(lengths)?;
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

/// Smallest r_ij − (a_i + a_j + min_gap) over all pairs closer than `cutoff` (minimum image),
/// or +∞ if none is. `cutoff` must exceed every a_i + a_j + min_gap, so that a non-negative
/// result means no pair anywhere is closer than its target.
fn min_excess(pos: &[V3], radii: &[f64], min_gap: f64, lengths: V3, cutoff: f64) -> f64 {
    let bx = LeesEdwardsBox::new(lengths);
    let nl = build_neighbours(pos, lengths, cutoff, true);
    let mut emin = f64::INFINITY;
    for (i, &pi) in pos.iter().enumerate() {
        for &j in nl.of(i) {
            let j = j as usize;
            let d = bx.minimum_image(sub(pos[j], pi));
            emin = emin.min(dot(d, d).sqrt() - (radii[i] + radii[j] + min_gap));
        }
    }
    emin
}

/// Soft harmonic forces F_i = Σ_j (σ_ij − r_ij) r̂_ji over listed pairs with r < σ_ij,
/// σ_ij = (a_i + a_j + min_gap)(1 + [`SIGMA_MARGIN`]), and each particle's smallest excess
/// r_ij − (a_i + a_j + min_gap) among them (+∞ if none). Each particle sums its own terms in
/// list order.
///
/// The excess (rather than r) is what the stopping test needs with unequal radii; for IEEE
/// doubles r − t ≥ 0 exactly when r ≥ t, so with equal radii the test decides as the former
/// "smallest r ≥ 1 + min_gap" did.
fn soft_forces(
    pos: &[V3],
    radii: &[f64],
    min_gap: f64,
    nl: &NeighbourList,
    lengths: V3,
    force: &mut [V3],
    excess: &mut [f64],
) {
    let bx = LeesEdwardsBox::new(lengths);
    force
        .par_iter_mut()
        .zip(excess.par_iter_mut())
        .enumerate()
        .with_min_len(PAR_MIN_LEN)
        .for_each(|(i, (f, ex))| {
            let pi = pos[i];
            let ai = radii[i];
            let mut acc = [0.0; 3];
            let mut m = f64::INFINITY;
            for &j in nl.of(i) {
                let j = j as usize;
                let target = ai + radii[j] + min_gap;
                let sigma = target * (1.0 + SIGMA_MARGIN);
                let d = bx.minimum_image(sub(pos[j], pi));
                let r2 = dot(d, d);
                if r2 < sigma * sigma && r2 > 0.0 {
                    let r = r2.sqrt();
                    // force on i pushes it away from j: −(σ − r) d/r
                    let c = (sigma - r) / r;
                    acc[0] -= c * d[0];
                    acc[1] -= c * d[1];
                    acc[2] -= c * d[2];
                    m = m.min(r - target);
                } else if r2 == 0.0 {
                    m = m.min(-target);
                }
            }
            *f = acc;
            *ex = m;
        });
}

/// Non-overlapping spheres with radii `radii` (in d; n = radii.len() ≥ 2) in the periodic box
/// `lengths` (no shear offset): every pair ends with surface gap r − (a_i + a_j) ≥ `min_gap`
/// (minimum image), centres wrapped into [0, L). The volume fraction
/// φ = Σ_k (4/3)π a_k³ / V must be below [`PHI_MAX`]. Deterministic for a seed, whatever the
/// rayon thread count. See the module documentation for the method.
pub fn random_packing(
    radii: &[f64],
    lengths: [f64; 3],
    min_gap: f64,
    seed: u64,
) -> Result<Vec<[f64; 3]>, InitError> {
    random_packing_unless_stopped(radii, lengths, min_gap, seed, &|| false)
}

/// [`random_packing`] that asks `stop` before every FIRE iteration and returns
/// [`InitError::Stopped`] once it says yes: a packing of 10⁴–10⁵ spheres takes seconds to
/// minutes, and a signal during it must not wait for the end.
pub fn random_packing_unless_stopped(
    radii: &[f64],
    lengths: [f64; 3],
    min_gap: f64,
    seed: u64,
    stop: &dyn Fn() -> bool,
) -> Result<Vec<[f64; 3]>, InitError> {
    packing_with_stats(radii, lengths, min_gap, seed, stop).map(|(pos, _)| pos)
}

/// How one FIRE minimisation ended.
enum Outcome {
    /// Every pair reached r ≥ a_i + a_j + min_gap.
    Converged,
    /// Forces vanished with pairs still closer than that.
    Jammed,
    /// The iteration budget ran out.
    Exhausted,
    /// The caller asked to stop.
    Stopped,
}

/// FIRE minimiser of the soft harmonic energy over a fixed set of centres.
struct Minimiser<'a> {
    radii: &'a [f64],
    min_gap: f64,
    lengths: V3,
    cutoff: f64,
    half_skin2: f64,
    pos: Vec<V3>,
    reference: Vec<V3>,
    nl: NeighbourList,
    vel: Vec<V3>,
    force: Vec<V3>,
    excess: Vec<f64>,
    iterations: usize,
    rebuilds: usize,
}

impl<'a> Minimiser<'a> {
    /// `cutoff − skin` must be at least the largest σ_ij.
    fn new(
        pos: Vec<V3>,
        radii: &'a [f64],
        min_gap: f64,
        lengths: V3,
        cutoff: f64,
        skin: f64,
    ) -> Self {
        let n = pos.len();
        let nl = build_neighbours(&pos, lengths, cutoff, false);
        Minimiser {
            radii,
            min_gap,
            lengths,
            cutoff,
            half_skin2: 0.25 * skin * skin,
            reference: pos.clone(),
            pos,
            nl,
            vel: vec![[0.0; 3]; n],
            force: vec![[0.0; 3]; n],
            excess: vec![0.0; n],
            iterations: 0,
            rebuilds: 0,
        }
    }

    fn rebuild(&mut self) {
        self.nl = build_neighbours(&self.pos, self.lengths, self.cutoff, false);
        self.reference.copy_from_slice(&self.pos);
        self.rebuilds += 1;
    }

    /// Minimises E from rest until every pair has r ≥ a_i + a_j + min_gap, the forces vanish,
    /// or `self.iterations` reaches `max_iterations`.
    /// Asks `stop` before each iteration.
    fn run(&mut self, max_iterations: usize, stop: &dyn Fn() -> bool) -> Outcome {
        let mut dt = FIRE_DT_START;
        let mut alpha = FIRE_ALPHA_START;
        let mut n_positive = 0usize;
        self.vel.iter_mut().for_each(|v| *v = [0.0; 3]);
        while self.iterations < max_iterations {
            if stop() {
                return Outcome::Stopped;
            }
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
                self.radii,
                self.min_gap,
                &self.nl,
                self.lengths,
                &mut self.force,
                &mut self.excess,
            );
            let smallest = self.excess.iter().cloned().fold(f64::INFINITY, f64::min);
            if smallest >= 0.0 {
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
    radii: &[f64],
    lengths: [f64; 3],
    min_gap: f64,
    seed: u64,
    stop: &dyn Fn() -> bool,
) -> Result<(Vec<[f64; 3]>, usize), InitError> {
    let n = radii.len();
    if n < 2 {
        return Err(InitError::TooFewParticles { n });
    }
    let a_max = check_radii(radii)?;
    if !(min_gap.is_finite() && min_gap >= 0.0) {
        return Err(InitError::InvalidParameter {
            name: "min_gap",
            value: min_gap,
            reason: "must be finite and non-negative",
        });
    }
    // the largest contact distance, of two of the largest spheres: it sets the list cut-off
    // and the minimum-image limit (2 a_max = 1 for equal radii 0.5, as before)
    let sigma_max = (2.0 * a_max + min_gap) * (1.0 + SIGMA_MARGIN);
    check_lengths(lengths, sigma_max)?;
    let phi = volume_fraction(radii, lengths);
    // relative tolerance: a box made for exactly φ = 0.64 rounds to 0.63999…
    if phi >= PHI_MAX * (1.0 - 1e-12) {
        return Err(InitError::TooDense { phi });
    }
    let bx = LeesEdwardsBox::new(lengths);

    // the skin may not push the list cut-off past what the minimum image supports; it only
    // has to be positive.
    let lmin = lengths.iter().cloned().fold(f64::INFINITY, f64::min);
    let skin = (SKIN_FRACTION * sigma_max)
        .min(0.5 * lmin - sigma_max)
        .max(1e-3 * sigma_max);
    let cutoff = sigma_max + skin;

    let mut iterations = 0;
    for attempt in 0..MAX_ATTEMPTS {
        let start: Vec<V3> = (0..n)
            .map(|i| {
                let mut g = SplitMix64::new(hash_words(&[INIT_STREAM, seed, attempt, i as u64]));
                [0, 1, 2].map(|k| g.uniform() * lengths[k])
            })
            .collect();
        let mut m = Minimiser::new(start, radii, min_gap, lengths, cutoff, skin);
        let outcome = loop {
            match m.run(MAX_ITERATIONS - iterations, stop) {
                Outcome::Converged => {
                    let wrapped: Vec<V3> = m.pos.iter().map(|&p| bx.wrap(p)).collect();
                    if min_excess(&wrapped, radii, min_gap, lengths, cutoff) >= 0.0 {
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
        if matches!(outcome, Outcome::Stopped) {
            return Err(InitError::Stopped { iterations });
        }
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

/// Reads centres, and radii if given, from a CSV file: one `x,y,z` or `x,y,z,radius` row per
/// line (comma-separated, in d); blank lines and lines starting with `#` are ignored; the first
/// other line may be a header (it starts with a letter, e.g. `x,y,z,radius`). All rows must
/// have the same number of values: the header fixes it when it names 3 or 4 columns, otherwise
/// the first row does, so a file where only some rows carry a radius is refused with the line
/// of the first row that differs. Radii must be positive and finite.
///
/// The centres are wrapped into the periodic box `lengths`, and no pair may have
/// r ≤ a_i + a_j (minimum image, no shear offset; a = [`DEFAULT_RADIUS`] without radii), so
/// each box length must exceed 4 a_max. Needs at least 2 rows. Returns the wrapped centres and
/// `Some(radii)` in file order, or `None` for an `x,y,z` file.
// the tuple is the documented interface; a type alias would only hide it
#[allow(clippy::type_complexity)]
pub fn read_positions_csv(
    path: &Path,
    lengths: [f64; 3],
) -> Result<(Vec<[f64; 3]>, Option<Vec<f64>>), InitError> {
    check_lengths_finite(lengths)?;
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
    let describe = |count: usize| {
        if count == 4 {
            "4 values x,y,z,radius"
        } else {
            "3 values x,y,z"
        }
    };
    let mut pos: Vec<V3> = Vec::new();
    let mut radii: Vec<f64> = Vec::new();
    // (number of columns, line that fixed it, whether that line is the header)
    let mut columns: Option<(usize, usize, bool)> = None;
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
                let count = line.split(',').count();
                if count == 3 || count == 4 {
                    columns = Some((count, line_no, true));
                }
                continue; // header
            }
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        match columns {
            None => {
                if fields.len() != 3 && fields.len() != 4 {
                    return Err(csv_err(
                        line_no,
                        format!(
                            "expected 3 comma-separated values x,y,z or 4 values x,y,z,radius, \
                             found {}",
                            fields.len()
                        ),
                    ));
                }
                columns = Some((fields.len(), line_no, false));
            }
            Some((count, at, header)) if fields.len() != count => {
                let mixed = if fields.len() == 3 || fields.len() == 4 {
                    " (every row must give a radius, or none)"
                } else {
                    ""
                };
                return Err(csv_err(
                    line_no,
                    format!(
                        "expected {} as {} on line {at}, found {} comma-separated values{mixed}",
                        describe(count),
                        if header {
                            "named by the header"
                        } else {
                            "given"
                        },
                        fields.len()
                    ),
                ));
            }
            Some(_) => {}
        }
        let mut p = [0.0; 3];
        for (c, (field, name)) in fields.iter().zip(["x", "y", "z", "radius"]).enumerate() {
            let v: f64 = field
                .parse()
                .map_err(|_| csv_err(line_no, format!("{name} = {field:?} is not a number")))?;
            if !v.is_finite() {
                return Err(csv_err(
                    line_no,
                    format!("{name} = {field:?} is not finite"),
                ));
            }
            if c < 3 {
                p[c] = v;
            } else if v > 0.0 {
                radii.push(v);
            } else {
                return Err(csv_err(
                    line_no,
                    format!("radius = {field:?} must be positive"),
                ));
            }
        }
        pos.push(bx.wrap(p));
    }
    if pos.len() < 2 {
        let rows = pos.len();
        return Err(csv_err(
            text.lines().count().max(1),
            format!("system.init needs at least 2 rows of x,y,z, found {rows}"),
        ));
    }
    let radii = (!radii.is_empty()).then_some(radii);
    let default_radii;
    let a: &[f64] = match &radii {
        Some(r) => r,
        None => {
            default_radii = vec![DEFAULT_RADIUS; pos.len()];
            &default_radii
        }
    };
    let a_max = a.iter().cloned().fold(0.0, f64::max);
    // the largest contact distance is 2 a_max; the minimum image needs it below L/2
    check_lengths(lengths, 2.0 * a_max)?;
    // the first overlapping pair in (i, j) order; the list's cut-off is just above the largest
    // contact so that touching pairs (r = a_i + a_j) are listed
    let nl = build_neighbours(&pos, lengths, 2.0 * a_max * (1.0 + 1e-12), true);
    for (i, &pi) in pos.iter().enumerate() {
        let mut worst: Option<(usize, f64)> = None;
        for &j in nl.of(i) {
            let j = j as usize;
            let d = bx.minimum_image(sub(pos[j], pi));
            let gap = dot(d, d).sqrt() - (a[i] + a[j]);
            if gap <= 0.0 && worst.is_none_or(|(jw, _)| j < jw) {
                worst = Some((j, gap));
            }
        }
        if let Some((j, gap)) = worst {
            return Err(InitError::Overlap { i, j, gap });
        }
    }
    Ok((pos, radii))
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::config::species_radii;
    use crate::units::cubic_box_length;

    /// A stop request ends the packing before the FIRE iteration it is asked at: asked
    /// before the 8th, the packing has taken exactly 7, and nothing is returned.
    #[test]
    fn a_stop_request_ends_the_packing_at_the_next_iteration() {
        let radii = vec![0.5; 500];
        let l = cubic_box_length_for(&radii, 0.6);
        let asked = std::cell::Cell::new(0usize);
        let stop = || {
            asked.set(asked.get() + 1);
            asked.get() == 8
        };
        match random_packing_unless_stopped(&radii, [l; 3], 0.005, 1, &stop) {
            Err(InitError::Stopped { iterations }) => assert_eq!(iterations, 7),
            other => panic!("expected a stopped packing, got {other:?}"),
        }
        assert_eq!(asked.get(), 8);
        // never asked to stop, the same packing converges (it needs far more than 7)
        let (_, iterations) = packing_with_stats(&radii, [l; 3], 0.005, 1, &|| false).unwrap();
        assert!(iterations > 50, "{iterations}");
    }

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

    /// Smallest surface gap r − (a_i + a_j) over all pairs by brute force, with its pair.
    fn brute_min_gap(pos: &[V3], radii: &[f64], lengths: V3) -> (f64, usize, usize) {
        let bx = LeesEdwardsBox::new(lengths);
        let mut m = (f64::INFINITY, 0, 0);
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let d = bx.minimum_image(sub(pos[j], pos[i]));
                let h = dot(d, d).sqrt() - (radii[i] + radii[j]);
                if h < m.0 {
                    m = (h, i, j);
                }
            }
        }
        m
    }

    fn mono(n: usize) -> Vec<f64> {
        vec![0.5; n]
    }

    fn check_packing(n: usize, phi: f64, min_gap: f64, seed: u64) -> Vec<V3> {
        let l = cubic_box_length(n, phi);
        let lengths = [l; 3];
        let pos = random_packing(&mono(n), lengths, min_gap, seed).expect("packing");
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
                .install(|| random_packing(&mono(200), [l; 3], 0.005, 11).unwrap())
        };
        assert_eq!(bits(&run(1)), bits(&run(3)));
    }

    #[test]
    fn small_box_uses_brute_force_neighbours() {
        // N = 50 at φ = 0.54: L = 3.65 < 3 cells of width σ + skin
        check_packing(50, 0.54, 0.005, 1);
        // non-cubic box: one short axis
        let pos = random_packing(&mono(60), [3.0, 6.0, 6.0], 0.0, 2).unwrap();
        assert!(brute_min_distance(&pos, [3.0, 6.0, 6.0]) >= 1.0);
    }

    /// The 1:1.4 mixture of the bidisperse runs: species_radii puts the 150 large spheres (a = 0.7) first.
    fn bidisperse_300() -> Vec<f64> {
        let radii = species_radii(300, 1.4, 0.5);
        assert_eq!(radii.iter().filter(|&&a| a == 0.7).count(), 150);
        assert_eq!(radii.iter().filter(|&&a| a == 0.5).count(), 150);
        radii
    }

    #[test]
    fn bidisperse_packing_has_no_overlap_at_the_requested_phi() {
        let radii = bidisperse_300();
        let min_gap = 0.005;
        let l = cubic_box_length_for(&radii, 0.54);
        let lengths = [l; 3];
        // φ from the radii: Σ d³ = 150 (1.4³ + 1) = 561.6, φ = 561.6 π/(6 L³)
        let phi = volume_fraction(&radii, lengths);
        assert!(
            (phi - 0.54).abs() <= 4.0 * f64::EPSILON * 0.54,
            "phi = {phi}"
        );
        let by_hand = 561.6 * std::f64::consts::PI / (6.0 * l * l * l);
        assert!(
            (phi - by_hand).abs() <= 4.0 * f64::EPSILON * 0.54,
            "{phi} vs {by_hand}"
        );
        // L = 8.17 gives four cells of width σ_max + skin = 1.83: the cell-list path
        assert!(l / ((1.4 + min_gap) * (1.0 + SIGMA_MARGIN) * (1.0 + SKIN_FRACTION)) >= 4.0);

        let run = |threads, seed| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| random_packing(&radii, lengths, min_gap, seed).unwrap())
        };
        let a = run(1, 5);
        assert_eq!(a.len(), 300);
        for p in &a {
            for k in 0..3 {
                assert!((0.0..l).contains(&p[k]), "{p:?} outside [0, {l})");
            }
        }
        let (h, i, j) = brute_min_gap(&a, &radii, lengths);
        assert!(h >= min_gap, "pair ({i}, {j}) has gap {h} < {min_gap}");
        // every species pair was held at its own contact distance: large–large pairs are
        // pushed to r ≥ 1.4 + min_gap, not to the small spheres' 1 + min_gap
        let large: Vec<V3> = a[..150].to_vec();
        assert!(brute_min_distance(&large, lengths) >= 1.4 + min_gap);
        // deterministic, and the same on 2 threads
        assert_eq!(bits(&run(1, 5)), bits(&a));
        assert_eq!(bits(&run(2, 5)), bits(&a));
        assert_ne!(bits(&run(2, 6)), bits(&a));
    }

    #[test]
    fn bidisperse_packing_at_062_succeeds() {
        let radii = bidisperse_300();
        let lengths = [cubic_box_length_for(&radii, 0.62); 3];
        let (pos, iterations) = packing_with_stats(&radii, lengths, 0.005, 1, &|| false).unwrap();
        assert!(iterations > 0);
        assert!(brute_min_gap(&pos, &radii, lengths).0 >= 0.005);
    }

    #[test]
    fn equal_radii_volume_fraction_and_box_match_the_unit_formulas() {
        let lengths = [cubic_box_length(200, 0.54); 3];
        assert_eq!(
            cubic_box_length_for(&mono(200), 0.54).to_bits(),
            lengths[0].to_bits()
        );
        let phi = 200.0 * crate::units::SPHERE_VOLUME / (lengths[0] * lengths[1] * lengths[2]);
        assert_eq!(
            volume_fraction(&mono(200), lengths).to_bits(),
            phi.to_bits()
        );
        // two spheres of diameter 2 and 1 in a 3 × 4 × 5 box: φ = 9π/(6·60) = π/40
        let phi = volume_fraction(&[1.0, 0.5], [3.0, 4.0, 5.0]);
        assert!((phi - std::f64::consts::PI / 40.0).abs() < 1e-16, "{phi}");
    }

    #[test]
    fn too_dense_and_bad_input_are_refused() {
        let l = cubic_box_length(100, 0.64);
        match random_packing(&mono(100), [l; 3], 0.005, 1) {
            Err(InitError::TooDense { phi }) => assert!((phi - 0.64).abs() < 1e-9),
            other => panic!("expected TooDense, got {other:?}"),
        }
        // φ from the radii: the bidisperse box for 0.64 is refused as well
        let radii = bidisperse_300();
        let l = cubic_box_length_for(&radii, 0.64);
        match random_packing(&radii, [l; 3], 0.005, 1) {
            Err(e @ InitError::TooDense { .. }) => {
                assert!(e.to_string().contains("phi = 0.6"), "{e}")
            }
            other => panic!("expected TooDense, got {other:?}"),
        }
        assert!(matches!(
            random_packing(&mono(1), [5.0; 3], 0.0, 1),
            Err(InitError::TooFewParticles { n: 1 })
        ));
        assert!(matches!(
            random_packing(&[], [5.0; 3], 0.0, 1),
            Err(InitError::TooFewParticles { n: 0 })
        ));
        assert!(matches!(
            random_packing(&mono(10), [5.0; 3], -0.1, 1),
            Err(InitError::InvalidParameter { .. })
        ));
        assert!(matches!(
            random_packing(&mono(2), [1.5, 5.0, 5.0], 0.0, 1),
            Err(InitError::BoxTooSmall { .. })
        ));
        // the limit is twice the largest contact distance 2 a_max + min_gap (times 1 + 10⁻³)
        match random_packing(&[0.5, 1.0], [4.0, 10.0, 10.0], 0.0, 1) {
            Err(InitError::BoxTooSmall { length, min }) => {
                assert_eq!(length, 4.0);
                assert!((min - 4.004).abs() < 1e-12, "min {min}");
            }
            other => panic!("expected BoxTooSmall, got {other:?}"),
        }
        for bad in [0.0, -0.5, f64::NAN, f64::INFINITY] {
            match random_packing(&[0.5, 0.5, bad], [5.0; 3], 0.0, 1) {
                Err(e @ InitError::InvalidRadius { i: 2, .. }) => {
                    assert!(e.to_string().contains("radius a = "), "{e}")
                }
                other => panic!("expected InvalidRadius, got {other:?}"),
            }
        }
    }

    #[test]
    fn jammed_packing_fails_with_phi_and_iterations() {
        let l = cubic_box_length(100, 0.635);
        match random_packing(&mono(100), [l; 3], 0.005, 1) {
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
        assert_eq!(
            InitError::InvalidRadius { i: 3, value: -1.0 }.to_string(),
            "invalid radius a = -1 of particle 3 (0-based): must be positive and finite"
        );
        assert_eq!(
            InitError::Overlap {
                i: 1,
                j: 2,
                gap: -0.25
            }
            .to_string(),
            "particles 1 and 2 (0-based, in file order) overlap: surface gap \
             r - (a_i + a_j) = -0.25 (must be > 0)"
        );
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
        let pos = random_packing(&mono(50), lengths, 0.005, 5).unwrap();
        let mut text = String::from("x,y,z\n# written by the init test\n\n");
        for p in &pos {
            text.push_str(&format!("{},{},{}\n", p[0], p[1], p[2]));
        }
        text.push_str("# trailing comment\n");
        let f = TempFile::new("roundtrip", &text);
        let (back, radii) = read_positions_csv(&f.0, lengths).unwrap();
        assert_eq!(bits(&back), bits(&pos));
        assert_eq!(radii, None);
    }

    #[test]
    fn csv_with_radii_round_trips() {
        // 40 large (a = 0.7) and 40 small spheres
        let radii = species_radii(80, 1.4, 0.5);
        let l = cubic_box_length_for(&radii, 0.45);
        let lengths = [l; 3];
        let pos = random_packing(&radii, lengths, 0.005, 9).unwrap();
        let mut text = String::from("# bidisperse\nx,y,z,radius\n");
        for (p, a) in pos.iter().zip(&radii) {
            text.push_str(&format!("{}, {}, {}, {}\n", p[0], p[1], p[2], a));
        }
        let f = TempFile::new("radii", &text);
        let (back, back_radii) = read_positions_csv(&f.0, lengths).unwrap();
        assert_eq!(bits(&back), bits(&pos));
        assert_eq!(back_radii, Some(radii));
        // without a header too
        let f = TempFile::new("radii-nohdr", "1,1,1,0.25\n2,1,1,0.125\n");
        let (back, back_radii) = read_positions_csv(&f.0, [10.0; 3]).unwrap();
        assert_eq!(back, vec![[1.0, 1.0, 1.0], [2.0, 1.0, 1.0]]);
        assert_eq!(back_radii, Some(vec![0.25, 0.125]));
    }

    #[test]
    fn csv_positions_are_wrapped() {
        let f = TempFile::new("wrap", "-0.5, 2.0, 11.0\n3.0,3.0,3.0\r\n");
        let (pos, radii) = read_positions_csv(&f.0, [10.0; 3]).unwrap();
        assert_eq!(pos[0], [9.5, 2.0, 1.0]);
        assert_eq!(pos[1], [3.0, 3.0, 3.0]);
        assert_eq!(radii, None);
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
    fn csv_overlap_of_unequal_spheres_names_the_pair() {
        // r_02 = 1.5 < a_0 + a_2 = 0.5 + 1.25 = 1.75, which r > 1 would have let through;
        // 1 and 3 (a = 0.25 each) are 1.5 apart across the boundary in z and do not overlap
        let f = TempFile::new(
            "overlap-radii",
            "x,y,z,radius\n1,1,1,0.5\n5,5,9.25,0.25\n2.5,1,1,1.25\n5,5,0.75,0.25\n",
        );
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(e @ InitError::Overlap { .. }) => {
                let InitError::Overlap { i, j, gap } = e else {
                    unreachable!()
                };
                assert_eq!((i, j, gap), (0, 2, -0.25));
                assert!(e.to_string().contains("particles 0 and 2"), "{e}");
            }
            other => panic!("expected Overlap, got {other:?}"),
        }
        // touching unequal spheres (r = a_i + a_j = 1.5 exactly) are refused, gap exactly 0
        let f = TempFile::new("touch-radii", "1,1,1,0.25\n2.5,1,1,1.25\n");
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(InitError::Overlap { i, j, gap }) => assert_eq!((i, j, gap), (0, 1, 0.0)),
            other => panic!("expected Overlap, got {other:?}"),
        }
        // small spheres closer than 1 but apart: accepted
        let f = TempFile::new("small-radii", "1,1,1,0.25\n1.75,1,1,0.25\n");
        assert!(read_positions_csv(&f.0, [10.0; 3]).is_ok());
        // the minimum image needs L > 4 a_max
        let f = TempFile::new("big-radius", "1,1,1,0.5\n5,5,5,3\n");
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(InitError::BoxTooSmall { length, min }) => assert_eq!((length, min), (10.0, 12.0)),
            other => panic!("expected BoxTooSmall, got {other:?}"),
        }
    }

    #[test]
    fn csv_mixed_rows_name_the_line() {
        // the first row fixes the format
        let f = TempFile::new("mixed", "1,1,1,0.5\n# c\n3,3,3,0.5\n5,5,5\n");
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(e @ InitError::Csv { line: 4, .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(":4:") && msg.contains("line 1") && msg.contains("radius"),
                    "{msg}"
                );
            }
            other => panic!("expected Csv at line 4, got {other:?}"),
        }
        let f = TempFile::new("mixed2", "1,1,1\n3,3,3,0.5\n");
        assert!(matches!(
            read_positions_csv(&f.0, [10.0; 3]),
            Err(InitError::Csv { line: 2, .. })
        ));
        // a header naming 4 columns fixes the format for the first row too
        let f = TempFile::new("mixed-hdr", "x,y,z,radius\n1,1,1\n3,3,3\n");
        match read_positions_csv(&f.0, [10.0; 3]) {
            Err(e @ InitError::Csv { line: 2, .. }) => {
                assert!(e.to_string().contains("header"), "{e}")
            }
            other => panic!("expected Csv at line 2, got {other:?}"),
        }
    }

    #[test]
    fn csv_bad_radius_names_the_line() {
        for (bad, what) in [
            ("0", "positive"),
            ("-0.5", "positive"),
            ("nan", "finite"),
            ("inf", "finite"),
            ("big", "not a number"),
        ] {
            let f = TempFile::new("badradius", &format!("1,1,1,0.5\n3,3,3,{bad}\n"));
            match read_positions_csv(&f.0, [10.0; 3]) {
                Err(e @ InitError::Csv { line: 2, .. }) => {
                    let msg = e.to_string();
                    assert!(msg.contains("radius") && msg.contains(what), "{msg}");
                }
                other => panic!("expected Csv at line 2 for {bad}, got {other:?}"),
            }
        }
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
        let f = TempFile::new("long", "1,1,1,1,1\n3,3,3\n");
        assert!(matches!(
            read_positions_csv(&f.0, [10.0; 3]),
            Err(InitError::Csv { line: 1, .. })
        ));
        let f = TempFile::new("one", "1,1,1\n");
        assert!(matches!(
            read_positions_csv(&f.0, [10.0; 3]),
            Err(InitError::Csv { line: 1, ref message, .. }) if message.contains("system.init") && message.contains("found 1")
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
