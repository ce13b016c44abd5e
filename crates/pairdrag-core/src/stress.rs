//! Pair-virial stress (docs/model.md §7): σ = (1/V) Σ_pairs r n ⊗ f_ij with f_ij the force on i
//! due to j, tension positive. For a normal force f (positive = pushes the pair apart),
//! f_ij = −f n, so a pair contributes −(r f / V) n n. A repulsive spring therefore gives a
//! negative (compressive) σ along its axis; lubrication gives positive σxy in both the
//! compression and the extension quadrant.

use crate::observe::StressTensor;
use crate::resistance::ActivePair;
use crate::vec3::V3;
use rayon::prelude::*;

const PAIR_CHUNK: usize = 1024;

/// Sums (1/V)·(−r f n n) over pairs for the normal force `force(p)`, separately for pairs in
/// contact (h < contact_range) and the rest. Fixed chunks, summed in order: deterministic.
pub fn split_virial(
    pairs: &[ActivePair],
    volume: f64,
    contact_range: f64,
    force: impl Fn(&ActivePair) -> f64 + Sync,
) -> (StressTensor, StressTensor) {
    split_virial_with_tangential(pairs, volume, contact_range, |p| (force(p), [0.0; 3]))
}

/// As [`split_virial`] with a tangential force f_t on i as well: each pair adds
/// (1/V)[−r f n n + r sym(n ⊗ f_t)].
pub fn split_virial_with_tangential(
    pairs: &[ActivePair],
    volume: f64,
    contact_range: f64,
    force: impl Fn(&ActivePair) -> (f64, V3) + Sync,
) -> (StressTensor, StressTensor) {
    let partials: Vec<(StressTensor, StressTensor)> = pairs
        .par_chunks(PAIR_CHUNK)
        .map(|chunk| {
            let (mut inner, mut outer) = (StressTensor::default(), StressTensor::default());
            for p in chunk {
                let (f, ft) = force(p);
                let target = if p.h < contact_range {
                    &mut inner
                } else {
                    &mut outer
                };
                target.add_dyad(-p.r * f, p.n, p.n);
                if ft != [0.0; 3] {
                    target.add_dyad(p.r, p.n, ft);
                }
            }
            (inner, outer)
        })
        .collect();
    let (mut inner, mut outer) = (StressTensor::default(), StressTensor::default());
    for (a, b) in &partials {
        inner = inner.plus(a);
        outer = outer.plus(b);
    }
    (inner.scaled(1.0 / volume), outer.scaled(1.0 / volume))
}

/// Lubrication stress for the unknowns x (non-affine velocities of `n_particles`, then with
/// shear modes their angular velocities) and shear rate γ̇ (γ̇ = 0 for the Brownian
/// velocities): (coat part h < 2δ, outer part). With shear modes the sliding force −α_t s
/// adds r sym(n ⊗ f_t).
pub fn lubrication_stress(
    pairs: &[ActivePair],
    x: &[V3],
    n_particles: usize,
    rate: f64,
    volume: f64,
    contact_range: f64,
) -> (StressTensor, StressTensor) {
    split_virial_with_tangential(pairs, volume, contact_range, |p| {
        (
            p.lubrication_force(x, rate),
            p.tangential_force(x, n_particles, rate),
        )
    })
}

/// Spring stress −(1/V) Σ r F_c n n.
pub fn spring_stress(pairs: &[ActivePair], volume: f64) -> StressTensor {
    let (a, b) = split_virial(pairs, volume, f64::INFINITY, |p| p.terms.spring.force);
    a.plus(&b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{PairTerms, SpringTerms};

    fn pair(n: V3, r: f64, alpha: f64, spring: f64) -> ActivePair {
        ActivePair {
            i: 0,
            j: 1,
            n,
            r,
            h: r - 1.0,
            lever_i: 0.5 * r,
            lever_j: 0.5 * r,
            terms: PairTerms {
                alpha,
                alpha_unshifted: alpha,
                spring: SpringTerms {
                    force: spring,
                    stiffness: 0.0,
                },
                contact: r - 1.0 < 0.02,
                alpha_t: 0.0,
                alpha_p: 0.0,
            },
        }
    }

    #[test]
    fn compressed_spring_gives_negative_stress_along_its_axis() {
        let p = pair([1.0, 0.0, 0.0], 0.99, 0.0, 500.0);
        let s = spring_stress(&[p], 2.0);
        assert_eq!(s.xx, -0.99 * 500.0 / 2.0);
        assert_eq!(s.yy, 0.0);
        assert_eq!(s.xy, 0.0);
    }

    #[test]
    fn lubrication_gives_positive_shear_stress_in_both_quadrants() {
        let h = 1.0 / 2f64.sqrt();
        let u = vec![[0.0; 3]; 2];
        // compression quadrant (n along x = −y): the pair approaches under the shear
        let comp = pair([-h, h, 0.0], 1.01, 10.0, 0.0);
        let f = comp.lubrication_force(&u, 100.0);
        assert!(
            (f - 10.0 * 100.0 * 1.01 * 0.5).abs() < 1e-9,
            "pushes apart: {f}"
        );
        let (c, _) = lubrication_stress(&[comp], &u, 2, 100.0, 1.0, 0.02);
        assert!((c.xy - 1.01 * f * 0.5).abs() < 1e-9 && c.xy > 0.0);
        assert!(c.xx < 0.0 && c.yy < 0.0); // repulsive: compressive normal components
                                           // extension quadrant (n along x = y): the pair separates, the drag pulls it together
        let ext = pair([h, h, 0.0], 1.01, 10.0, 0.0);
        let f = ext.lubrication_force(&u, 100.0);
        assert!(f < 0.0);
        let (c, _) = lubrication_stress(&[ext], &u, 2, 100.0, 1.0, 0.02);
        assert!(c.xy > 0.0 && c.xx > 0.0 && c.yy > 0.0);
    }

    #[test]
    fn contact_split() {
        let u = vec![[0.0; 3]; 2];
        let h = 1.0 / 2f64.sqrt();
        let near = pair([-h, h, 0.0], 1.01, 10.0, 0.0);
        let far = pair([-h, h, 0.0], 1.1, 1.0, 0.0);
        let (c, o) = lubrication_stress(&[near, far], &u, 2, 1.0, 1.0, 0.02);
        assert!((c.xy - 1.01 * 10.0 * 1.01 * 0.5 * 0.5).abs() < 1e-12);
        assert!((o.xy - 1.1 * 1.0 * 1.1 * 0.5 * 0.5).abs() < 1e-12);
    }
}
