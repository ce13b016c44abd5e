//! Verlet neighbour list with a skin, built through a cell list in the sheared frame
//! (docs/model.md §6.5). The list holds index pairs only; separations are recomputed with the
//! current Lees–Edwards offset at every stage, so the list stays valid while the offset moves
//! as long as the rebuild rule below holds.
//!
//! Cell search across the sheared boundary: seen from particle i, a particle j in the row
//! above the top (wrapped to the bottom row) has its relevant image at x_j + Δx, one in the
//! row below the bottom at x_j − Δx. So for those rows the searched x columns are centred on
//! x_i − Δx and x_i + Δx respectively. With cells at least `range` wide, three columns (or
//! all of them when a dimension has fewer than three cells: brute force) cover every partner.
//!
//! Each particle's partners are sorted by index, so the pair order, and with it every
//! floating-point sum, is independent of when the list was built and of the thread count.

use crate::lees_edwards::LeesEdwardsBox;
use crate::vec3::{norm, sub, V3};
use rayon::prelude::*;

/// Half list: for each i, the partners j > i with centre distance below `range` at build time.
#[derive(Clone, Debug, Default)]
pub struct VerletList {
    /// Row starts into `partners` (length N + 1).
    pub starts: Vec<usize>,
    pub partners: Vec<u32>,
    /// The particle index of every slot (same length as `partners`).
    pub owner: Vec<u32>,
    /// Centre-distance range r_list = 1 + h_c + skin.
    pub range: f64,
}

impl VerletList {
    pub fn len(&self) -> usize {
        self.partners.len()
    }
    pub fn is_empty(&self) -> bool {
        self.partners.is_empty()
    }

    /// The symmetric (full) list: for each i all partners, sorted by index, as
    /// (row starts, partners).
    pub fn full_rows(&self) -> (Vec<usize>, Vec<u32>) {
        let n = self.starts.len() - 1;
        let mut start = vec![0usize; n + 1];
        for (&i, &j) in self.owner.iter().zip(&self.partners) {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
        for k in 1..=n {
            start[k] += start[k - 1];
        }
        let mut fill = start[..n].to_vec();
        let mut list = vec![0u32; 2 * self.partners.len()];
        // pairs come in (i, j) order, so row k receives its partners below k (as j) in
        // increasing order before those above k (as i)
        for (&i, &j) in self.owner.iter().zip(&self.partners) {
            list[fill[i as usize]] = j;
            fill[i as usize] += 1;
            list[fill[j as usize]] = i;
            fill[j as usize] += 1;
        }
        (start, list)
    }
}

/// Builds the list of pairs with minimum-image distance below `range`. Parallel over
/// particles; the result is identical for any thread count.
pub fn build_verlet_list(b: &LeesEdwardsBox, pos: &[V3], range: f64) -> VerletList {
    let n = pos.len();
    let ncell: [usize; 3] = [0, 1, 2].map(|d| ((b.lengths[d] / range).floor() as usize).max(1));
    let rows: Vec<Vec<u32>> = if ncell.iter().any(|&c| c < 3) {
        (0..n)
            .into_par_iter()
            .map(|i| {
                ((i + 1)..n)
                    .filter(|&j| norm(b.minimum_image(sub(pos[j], pos[i]))) < range)
                    .map(|j| j as u32)
                    .collect()
            })
            .collect()
    } else {
        let width = [0, 1, 2].map(|d| b.lengths[d] / ncell[d] as f64);
        let cell_of = |p: V3| -> [usize; 3] {
            [0, 1, 2].map(|d| ((p[d] / width[d]) as usize).min(ncell[d] - 1))
        };
        let flat = |c: [usize; 3]| (c[2] * ncell[1] + c[1]) * ncell[0] + c[0];
        // counting sort of particles into cells
        let mut head = vec![0usize; ncell[0] * ncell[1] * ncell[2] + 1];
        let cells: Vec<usize> = pos.iter().map(|&p| flat(cell_of(b.wrap(p)))).collect();
        for &c in &cells {
            head[c + 1] += 1;
        }
        for k in 1..head.len() {
            head[k] += head[k - 1];
        }
        let mut fill = head.clone();
        let mut members = vec![0u32; n];
        for (i, &c) in cells.iter().enumerate() {
            members[fill[c]] = i as u32;
            fill[c] += 1;
        }

        (0..n)
            .into_par_iter()
            .map(|i| {
                let p = b.wrap(pos[i]); // cells need wrapped coordinates
                let c = cell_of(p);
                let mut out = Vec::with_capacity(32);
                for dy in [-1i64, 0, 1] {
                    let raw = c[1] as i64 + dy;
                    let (cy, x_centre) = if raw < 0 {
                        (ncell[1] - 1, p[0] + b.offset) // image below: x_j − Δx ≈ x_i
                    } else if raw >= ncell[1] as i64 {
                        (0, p[0] - b.offset) // image above: x_j + Δx ≈ x_i
                    } else {
                        (raw as usize, p[0])
                    };
                    let lo = ((x_centre - range) / width[0]).floor() as i64;
                    let hi = ((x_centre + range) / width[0]).floor() as i64;
                    let mut columns = [usize::MAX; 4];
                    for (slot, cx) in (lo..=hi).enumerate().take(4) {
                        let w = cx.rem_euclid(ncell[0] as i64) as usize;
                        if !columns[..slot].contains(&w) {
                            columns[slot] = w;
                        }
                    }
                    for &cx in columns.iter().filter(|&&w| w != usize::MAX) {
                        for dz in [-1i64, 0, 1] {
                            let cz = (c[2] as i64 + dz).rem_euclid(ncell[2] as i64) as usize;
                            let cell = flat([cx, cy, cz]);
                            for &j in &members[head[cell]..head[cell + 1]] {
                                if (j as usize) > i
                                    && norm(b.minimum_image(sub(pos[j as usize], pos[i]))) < range
                                {
                                    out.push(j);
                                }
                            }
                        }
                    }
                }
                out.sort_unstable();
                out
            })
            .collect()
    };
    let mut starts = Vec::with_capacity(n + 1);
    starts.push(0);
    for r in &rows {
        starts.push(starts.last().unwrap() + r.len());
    }
    let mut partners = Vec::with_capacity(*starts.last().unwrap());
    let mut owner = Vec::with_capacity(partners.capacity());
    for (i, r) in rows.into_iter().enumerate() {
        owner.extend(std::iter::repeat_n(i as u32, r.len()));
        partners.extend(r);
    }
    VerletList {
        starts,
        partners,
        owner,
        range,
    }
}

/// Decides when the list must be rebuilt. A pair's separation changes by at most
/// 2·max|D| + (range + skin)·Δγ since the build, where D is a particle's non-affine
/// displacement and Δγ the strain since the build; the list is rebuilt once that bound
/// reaches half the skin (half, so the predictor stage of the next step is covered too).
#[derive(Clone, Debug, Default)]
pub struct RebuildTracker {
    displacement: Vec<V3>,
    strain_at_build: f64,
    skin: f64,
    range: f64,
}

impl RebuildTracker {
    pub fn new(n: usize, skin: f64, range: f64, strain: f64) -> Self {
        RebuildTracker {
            displacement: vec![[0.0; 3]; n],
            strain_at_build: strain,
            skin,
            range,
        }
    }
    pub fn reset(&mut self, strain: f64) {
        self.displacement.iter_mut().for_each(|d| *d = [0.0; 3]);
        self.strain_at_build = strain;
    }
    /// Adds one accepted step's non-affine displacements.
    pub fn add(&mut self, step: &[V3]) {
        self.displacement
            .par_iter_mut()
            .with_min_len(256)
            .zip(step.par_iter())
            .for_each(|(d, s)| *d = crate::vec3::add(*d, *s));
    }
    /// Bound on how much any pair separation has changed since the build, at `strain`.
    pub fn bound(&self, strain: f64) -> f64 {
        let max_d = self
            .displacement
            .iter()
            .map(|&d| norm(d))
            .fold(0.0, f64::max);
        2.0 * max_d + (self.range + self.skin) * (strain - self.strain_at_build).abs()
    }

    pub fn needs_rebuild(&self, strain: f64) -> bool {
        self.bound(strain) >= 0.5 * self.skin
    }

    /// Whether the list still holds every pair within `range − skin` after a further step
    /// with non-affine displacements up to `step_max` reaching `strain`.
    pub fn covers_step(&self, strain: f64, step_max: f64) -> bool {
        self.bound(strain) + 2.0 * step_max < self.skin
    }

    pub fn skin(&self) -> f64 {
        self.skin
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn brute(b: &LeesEdwardsBox, pos: &[V3], range: f64) -> Vec<(u32, u32)> {
        let mut v = vec![];
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if norm(b.minimum_image(sub(pos[j], pos[i]))) < range {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    fn pairs(l: &VerletList) -> Vec<(u32, u32)> {
        l.owner
            .iter()
            .copied()
            .zip(l.partners.iter().copied())
            .collect()
    }

    #[test]
    fn cell_list_matches_brute_force_for_any_offset() {
        let lengths = [9.3, 8.1, 7.2];
        let mut rng = SplitMix64::new(5);
        let pos: Vec<V3> = (0..400)
            .map(|_| [0, 1, 2].map(|d| rng.uniform() * lengths[d]))
            .collect();
        for offset in [0.0, 0.37, 2.9, 4.65, 9.0] {
            let b = LeesEdwardsBox { lengths, offset };
            let l = build_verlet_list(&b, &pos, 1.35);
            assert_eq!(pairs(&l), brute(&b, &pos, 1.35), "offset {offset}");
        }
    }

    #[test]
    fn small_box_falls_back_to_brute_force() {
        let lengths = [3.65, 3.65, 3.65];
        let mut rng = SplitMix64::new(9);
        let pos: Vec<V3> = (0..50)
            .map(|_| [0, 1, 2].map(|d| rng.uniform() * lengths[d]))
            .collect();
        let b = LeesEdwardsBox {
            lengths,
            offset: 1.1,
        };
        let l = build_verlet_list(&b, &pos, 1.35);
        assert_eq!(pairs(&l), brute(&b, &pos, 1.35));
    }

    #[test]
    fn full_rows_are_symmetric_and_sorted() {
        let lengths = [6.0; 3];
        let mut rng = SplitMix64::new(2);
        // unwrapped coordinates are accepted
        let pos: Vec<V3> = (0..120)
            .map(|_| [0, 1, 2].map(|d| (rng.uniform() * 3.0 - 1.0) * lengths[d]))
            .collect();
        let b = LeesEdwardsBox {
            lengths,
            offset: 1.7,
        };
        let l = build_verlet_list(&b, &pos, 1.35);
        assert_eq!(pairs(&l), brute(&b, &pos, 1.35));
        let (start, list) = l.full_rows();
        for i in 0..pos.len() {
            let row = &list[start[i]..start[i + 1]];
            assert!(row.windows(2).all(|w| w[0] < w[1]));
            let want: Vec<u32> = (0..pos.len() as u32)
                .filter(|&j| {
                    j as usize != i && norm(b.minimum_image(sub(pos[j as usize], pos[i]))) < 1.35
                })
                .collect();
            assert_eq!(row, &want[..]);
        }
    }

    #[test]
    fn rebuild_rule() {
        let mut t = RebuildTracker::new(2, 0.1, 1.35, 0.0);
        assert!(!t.needs_rebuild(0.0));
        t.add(&[[0.02, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        assert!(!t.needs_rebuild(0.0)); // 0.04 < 0.05
        t.add(&[[0.006, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        assert!(t.needs_rebuild(0.0)); // 0.052
        t.reset(1.0);
        assert!(!t.needs_rebuild(1.03)); // 1.45·0.03 = 0.0435
        assert!(t.needs_rebuild(1.04));
    }
}
