//! Voronoi and radical (power) tessellation of the Lees–Edwards sheared periodic box
//! (docs/model.md §8.1, pitfall 7 of §10).
//!
//! **Geometry.** At time t the Lees–Edwards images of particle j sit at
//! r_j + n₁a₁ + n₂a₂ + n₃a₃ with a₁ = (L_x,0,0), a₂ = (Δ_x, L_y, 0), a₃ = (0,0,L_z), so the
//! periodic point set is a lattice-periodic set in real (Eulerian) space and its tessellation is
//! well defined. Positions are first wrapped with [`LeesEdwardsBox::wrap`]; the image shifts
//! reported in [`VoronoiFace::shift`] refer to these wrapped positions.
//!
//! **Planes.** The cell of i is the set of x with π_i(x) ≤ π_j(x) for every image j, where
//! π_i(x) = |x − r_i|² − w_i. Ordinary Voronoi: w = 0 (bisecting planes). Radical (power)
//! tessellation: w_i = r_i². With d = r_j − r_i (image-resolved) and x measured from r_i the
//! half-space is n·x ≤ s_ij, n = d/|d|, s_ij = (|d|² + w_i − w_j) / (2|d|).
//!
//! **Algorithm** (the voro++ idea, written here because no crate handles the sheared box):
//! 1. gather the image-resolved candidates within R of r_i from a cell list over the wrapped
//!    positions, enumerating the sheared image rows (any offset, any R, also R > L, so a
//!    particle's own images and several images of one particle are candidates; the zero-shift
//!    self is never one); R starts at 2.5 (V/N)^{1/3};
//! 2. start from the cube of half-side R/2 around r_i;
//! 3. clip it by the half-space of each candidate, nearest first;
//! 4. stop when the next candidate cannot cut: its plane distance is at least
//!    (ρ² + w_i − w_max)/(2ρ) (= ρ/2 for Voronoi, so "2·max vertex distance < ρ"), and this bound
//!    grows with ρ, so once it exceeds the largest vertex distance no later candidate cuts.
//!    If the candidates run out before that (checked with ρ = R), enlarge R by 1.5 and clip
//!    on with the new shell R < ρ ≤ 1.5R (the result does not depend on the clipping order);
//!    if a face of the starting cube survives, redo from the cube of the enlarged R. R is
//!    capped where the cube holds the Wigner–Seitz cell of the image lattice, which contains
//!    every cell (Voronoi or power), so the loop always ends.
//!
//! Clipping keeps the polyhedron as shared vertices plus oriented face polygons (vertex
//! indices); each cut runs Sutherland–Hodgman on the faces it touches and closes the hole
//! with the convex hull of the vertices on the plane. A vertex within ε = 10⁻¹¹·(R/2) of a
//! plane counts as lying on it, so planes through existing vertices (SC, FCC, BCC, the ordered
//! string phase) touch without cutting sliver faces. Each cut edge gets one intersection
//! vertex, computed from its inside end.
//!
//! **Measures.** Volume: Σ over faces of the fan tetrahedra from r_i,
//! V_i = Σ_f Σ_k (1/6) p₀·(p_k × p_{k+1}) (signed, outward-oriented faces, points relative to
//! r_i). Face area: ½ |Σ_k (p_k − p₀) × (p_{k+1} − p₀)|. Faces with area ≤ `min_face_area`
//! (docs/model.md: 10⁻⁶ d²) are not reported as neighbours, but their volume counts.
//! Check: Σ V_i = V.

use pairdrag_core::lees_edwards::LeesEdwardsBox;
use pairdrag_core::vec3::{dot, scale, V3};
use rayon::prelude::*;

mod poly;

use poly::{Candidate, Clip, Label, Poly, Work};

/// Clipping tolerance relative to the starting cube's half-side.
const EPS_REL: f64 = 1e-11;
/// Two points closer than this times the mean spacing (V/N)^{1/3} are an error.
const COINCIDE_REL: f64 = 1e-8;
/// Starting candidate radius in units of the mean spacing.
const R0_REL: f64 = 2.5;
const GROW: f64 = 1.5;

/// One face of a cell, shared with the image r_j + shift[0]·a₁ + shift[1]·a₂ + shift[2]·a₃ of
/// particle j = `neighbour` (r_j the wrapped position).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct VoronoiFace {
    pub neighbour: u32,
    pub shift: [i32; 3],
    pub area: f64,
}

/// A cell: its volume and its faces with area above the tolerance, sorted by (neighbour, shift).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct VoronoiCell {
    pub volume: f64,
    pub faces: Vec<VoronoiFace>,
}

/// One cell per particle, in input order.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Tessellation {
    pub cells: Vec<VoronoiCell>,
}

impl Tessellation {
    /// Σ_i V_i (equals the box volume up to rounding).
    pub fn total_volume(&self) -> f64 {
        self.cells.iter().map(|c| c.volume).sum()
    }

    /// Unordered neighbour pairs (i < j, each once, sorted) over the reported faces
    /// (area > `min_face_area`). A particle touching its own image gives no pair.
    pub fn neighbour_pairs(&self) -> Vec<(u32, u32)> {
        let mut pairs: Vec<(u32, u32)> = self
            .cells
            .iter()
            .enumerate()
            .flat_map(|(i, c)| {
                let i = i as u32;
                c.faces
                    .iter()
                    .filter(move |f| f.neighbour != i)
                    .map(move |f| (i.min(f.neighbour), i.max(f.neighbour)))
            })
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        pairs
    }
}

#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum VoronoiError {
    #[error("no particles")]
    Empty,
    #[error("box lengths must be finite and positive and the offset finite: {lengths:?}, offset {offset}")]
    BadBox { lengths: [f64; 3], offset: f64 },
    #[error("position {index} is not finite")]
    NonFinitePosition { index: usize },
    #[error("{got} radii for {expected} particles")]
    RadiiLength { expected: usize, got: usize },
    #[error("radius {index} = {value} is not finite and non-negative")]
    BadRadius { index: usize, value: f64 },
    #[error("min_face_area = {0} is not finite and non-negative")]
    BadMinFaceArea(f64),
    #[error("particles {i} and {j} coincide (modulo the image lattice)")]
    CoincidentPoints { i: usize, j: usize },
    #[error("cell {index} did not close (internal error)")]
    CellNotClosed { index: usize },
}

/// Voronoi (`radii = None`) or radical tessellation (`Some(r)`, weights w_i = r_i², planes
/// |x − r_i|² − r_i² = |x − r_j|² − r_j²) of the Lees–Edwards periodic point set; see the module
/// doc (docs/model.md §8.1) for the algorithm. Positions may be unwrapped. Power cells of strongly
/// overlapping spheres may be empty (volume 0, no faces). Faces with area ≤ `min_face_area`
/// are dropped from the face lists (their volume still counts).
/// Deterministic whatever the rayon thread count (cells are independent, collected in order).
pub fn tessellate(
    bx: &LeesEdwardsBox,
    positions: &[[f64; 3]],
    radii: Option<&[f64]>,
    min_face_area: f64,
) -> Result<Tessellation, VoronoiError> {
    let ctx = Ctx::new(bx, positions, radii, min_face_area)?;
    let cells: Vec<Result<VoronoiCell, VoronoiError>> = (0..positions.len())
        .into_par_iter()
        .map_init(Work::default, |work, i| ctx.cell(i, work))
        .collect();
    // first error in input order, so the error is deterministic too
    let cells = cells.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(Tessellation { cells })
}

/// Everything shared by the per-cell computations.
struct Ctx<'a> {
    bx: &'a LeesEdwardsBox,
    pos: Vec<V3>,
    w: Vec<f64>,
    w_max: f64,
    grid: Grid,
    r0: f64,
    r_limit: f64,
    coincide2: f64,
    min_face_area: f64,
}

impl<'a> Ctx<'a> {
    fn new(
        bx: &'a LeesEdwardsBox,
        positions: &[[f64; 3]],
        radii: Option<&[f64]>,
        min_face_area: f64,
    ) -> Result<Self, VoronoiError> {
        let n = positions.len();
        if n == 0 {
            return Err(VoronoiError::Empty);
        }
        if bx.lengths.iter().any(|l| !(l.is_finite() && *l > 0.0)) || !bx.offset.is_finite() {
            return Err(VoronoiError::BadBox {
                lengths: bx.lengths,
                offset: bx.offset,
            });
        }
        if !(min_face_area.is_finite() && min_face_area >= 0.0) {
            return Err(VoronoiError::BadMinFaceArea(min_face_area));
        }
        if let Some(index) = positions
            .iter()
            .position(|p| p.iter().any(|c| !c.is_finite()))
        {
            return Err(VoronoiError::NonFinitePosition { index });
        }
        let w = match radii {
            None => vec![0.0; n],
            Some(r) => {
                if r.len() != n {
                    return Err(VoronoiError::RadiiLength {
                        expected: n,
                        got: r.len(),
                    });
                }
                if let Some(index) = r.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
                    return Err(VoronoiError::BadRadius {
                        index,
                        value: r[index],
                    });
                }
                r.iter().map(|x| x * x).collect()
            }
        };
        let w_max = w.iter().cloned().fold(0.0, f64::max);
        let pos: Vec<V3> = positions.iter().map(|p| bx.wrap(*p)).collect();
        let spacing = (bx.volume() / n as f64).cbrt();
        // bins of 1.5 spacings: fewer bins to visit for a few more distance tests
        let grid = Grid::new(bx.lengths, &pos, 1.5 * spacing);
        // Every point is within D = ½(|a₁| + |a₂'| + |a₃|) of a lattice point (a₂' = a₂ with
        // the offset reduced to [−Lx/2, Lx/2]), so every cell lies within D of its centre. At
        // R = r_limit the cube (half-side ≥ 1.05 D) holds it and the stopping bound exceeds D.
        let [lx, ly, lz] = bx.lengths;
        let off = bx.offset - lx * (bx.offset / lx).round();
        let d_cover = 0.5 * (lx + (off * off + ly * ly).sqrt() + lz);
        let r0 = R0_REL * spacing;
        let r_limit = (2.1 * d_cover + 2.0 * w_max.sqrt() + spacing).max(r0);
        Ok(Ctx {
            bx,
            pos,
            w,
            w_max,
            grid,
            r0,
            r_limit,
            coincide2: (COINCIDE_REL * spacing).powi(2),
            min_face_area,
        })
    }

    /// Clip the cell of particle i, enlarging R until it is closed (module doc, steps 1–4).
    /// When the candidates run out but no face of the cube is left, the clipped cell is still
    /// valid (the result does not depend on the clipping order), so the next shell of
    /// candidates clips it further; a surviving cube face means a redo from a larger cube.
    fn cell(&self, i: usize, work: &mut Work) -> Result<VoronoiCell, VoronoiError> {
        let wi = self.w[i];
        let mut radius = self.r0;
        // candidates with d² ≤ done_r2 have already been applied to `work.poly`
        let mut done_r2 = -1.0;
        let mut eps = 0.0;
        let mut rmax = 0.0;
        loop {
            let at_limit = radius >= self.r_limit;
            self.gather(i, radius, &mut work.cands, &mut work.order);
            if let Some(&(_, k)) = work.order.first() {
                let c = work.cands[k as usize];
                if c.d2 < self.coincide2 {
                    return Err(VoronoiError::CoincidentPoints { i, j: c.j as usize });
                }
            }
            if done_r2 < 0.0 {
                let h = 0.5 * radius;
                eps = EPS_REL * h;
                work.poly.cube(h);
                rmax = h * 3f64.sqrt();
            }
            let mut status = Status::Open;
            for m in 0..work.order.len() {
                let c = work.cands[work.order[m].1 as usize];
                if c.d2 <= done_r2 {
                    continue;
                }
                let rho = c.d2.sqrt();
                // lower bound of this and every later plane distance
                if (c.d2 + wi - self.w_max) / (2.0 * rho) > rmax + eps {
                    status = Status::Complete;
                    break;
                }
                let s = (c.d2 + wi - self.w[c.j as usize]) / (2.0 * rho);
                if s > rmax + eps {
                    continue;
                }
                let n = scale(1.0 / rho, c.d);
                match work.clip(n, s, Label::Image(c.j, c.shift), eps) {
                    Clip::None => {}
                    Clip::Cut => rmax = work.poly.max_r2().sqrt(),
                    Clip::Empty => {
                        status = Status::Empty;
                        break;
                    }
                }
            }
            // candidates ran out: all others are beyond R
            if status == Status::Open
                && (radius * radius + wi - self.w_max) / (2.0 * radius) > rmax + eps
            {
                status = Status::Complete;
            }
            let wall = work.poly.has_wall();
            match status {
                Status::Complete if !wall => return Ok(work.poly.to_cell(self.min_face_area)),
                // the cube at r_limit holds the whole cell: empty means empty
                Status::Empty if at_limit => {
                    return Ok(VoronoiCell {
                        volume: 0.0,
                        faces: Vec::new(),
                    })
                }
                _ if at_limit => return Err(VoronoiError::CellNotClosed { index: i }),
                Status::Open if !wall => done_r2 = radius * radius,
                _ => done_r2 = -1.0,
            }
            radius = (radius * GROW).min(self.r_limit);
        }
    }

    /// All images r_j + n₁a₁ + n₂a₂ + n₃a₃ within `radius` of r_i except the zero-shift self,
    /// with `order` listing them nearest first. Each unwrapped bin index along y is one
    /// (row, n₂); along x, after removing the row's shift n₂Δx, one (column, n₁); so each
    /// image is visited exactly once.
    fn gather(&self, i: usize, radius: f64, out: &mut Vec<Candidate>, order: &mut Vec<(u64, u32)>) {
        out.clear();
        let g = &self.grid;
        let p = self.pos[i];
        let [lx, ly, lz] = self.bx.lengths;
        let r2 = radius * radius;
        // bin ranges slightly wider than the distance test
        let rq = radius * (1.0 + 1e-9);
        // bins within `reach` of coordinate c along axis k
        let range = |c: f64, reach: f64, k: usize| {
            let lo = ((c - reach) / g.width[k]).floor() as i64;
            let hi = ((c + reach) / g.width[k]).floor() as i64;
            lo..=hi
        };
        // distance from c to the nearest point of bin kb along axis k (0 inside)
        let gap = |c: f64, kb: i64, k: usize| {
            let lo = kb as f64 * g.width[k];
            (lo - c).max(c - lo - g.width[k]).max(0.0)
        };
        // the unwrapped bin index k = n·nbins + w: image shift n and wrapped bin w, stepped
        // without a division per bin
        let start = |k: i64, axis: usize| {
            let nb = g.n[axis] as i64;
            (k.div_euclid(nb), k.rem_euclid(nb) as usize)
        };
        let step = |n: &mut i64, w: &mut usize, axis: usize| {
            *w += 1;
            if *w == g.n[axis] {
                *w = 0;
                *n += 1;
            }
        };
        let ys = range(p[1], rq, 1);
        let (mut n2, mut wy) = start(*ys.start(), 1);
        for ky in ys {
            let gy = gap(p[1], ky, 1);
            let ry = (rq * rq - gy * gy).max(0.0).sqrt();
            let xshift = n2 as f64 * self.bx.offset;
            let oy = n2 as f64 * ly - p[1];
            let xs = range(p[0] - xshift, ry, 0);
            let (mut n1, mut wx) = start(*xs.start(), 0);
            for kx in xs {
                let gx = gap(p[0] - xshift, kx, 0);
                let rz = (ry * ry - gx * gx).max(0.0).sqrt();
                let ox = n1 as f64 * lx + xshift - p[0];
                let zs = range(p[2], rz, 2);
                let (mut n3, mut wz) = start(*zs.start(), 2);
                for _ in zs {
                    let oz = n3 as f64 * lz - p[2];
                    let b = g.index([wx, wy, wz]);
                    let zero_shift = n1 == 0 && n2 == 0 && n3 == 0;
                    for &j in &g.items[g.start[b] as usize..g.start[b + 1] as usize] {
                        if zero_shift && j as usize == i {
                            continue;
                        }
                        let q = self.pos[j as usize];
                        let d = [q[0] + ox, q[1] + oy, q[2] + oz];
                        let d2 = dot(d, d);
                        if d2 <= r2 {
                            out.push(Candidate {
                                d2,
                                d,
                                j,
                                shift: [n1 as i32, n2 as i32, n3 as i32],
                            });
                        }
                    }
                    step(&mut n3, &mut wz, 2);
                }
                step(&mut n1, &mut wx, 0);
            }
            step(&mut n2, &mut wy, 1);
        }
        // nearest first; sort small keys (d² ≥ 0, so its bits order like the value), ties
        // in the deterministic gather order
        order.clear();
        order.extend(
            out.iter()
                .enumerate()
                .map(|(k, c)| (c.d2.to_bits(), k as u32)),
        );
        order.sort_unstable();
    }
}

/// Cell list over the wrapped positions, CSR layout.
struct Grid {
    n: [usize; 3],
    width: [f64; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(lengths: [f64; 3], pos: &[V3], spacing: f64) -> Grid {
        let n = lengths.map(|l| ((l / spacing).floor() as usize).max(1));
        let width = [0, 1, 2].map(|k| lengths[k] / n[k] as f64);
        let mut g = Grid {
            n,
            width,
            start: vec![0; n[0] * n[1] * n[2] + 1],
            items: vec![0; pos.len()],
        };
        let bins: Vec<usize> = pos
            .iter()
            .map(|p| g.index([0, 1, 2].map(|k| ((p[k] / width[k]) as usize).min(n[k] - 1))))
            .collect();
        for &b in &bins {
            g.start[b + 1] += 1;
        }
        for b in 0..g.start.len() - 1 {
            g.start[b + 1] += g.start[b];
        }
        let mut fill = g.start.clone();
        for (j, &b) in bins.iter().enumerate() {
            g.items[fill[b] as usize] = j as u32;
            fill[b] += 1;
        }
        g
    }

    fn index(&self, w: [usize; 3]) -> usize {
        (w[0] * self.n[1] + w[1]) * self.n[2] + w[2]
    }
}

/// The finished cell's volume and its faces towards images (with their areas).
impl Poly {
    fn to_cell(&self, min_face_area: f64) -> VoronoiCell {
        let mut faces: Vec<VoronoiFace> = self
            .faces
            .iter()
            .filter_map(|f| match f.label {
                Label::Image(j, shift) => Some(VoronoiFace {
                    neighbour: j,
                    shift,
                    area: self.area(f),
                }),
                Label::Wall => None,
            })
            .filter(|f| f.area > min_face_area)
            .collect();
        faces.sort_by_key(|f| (f.neighbour, f.shift));
        VoronoiCell {
            volume: self.volume(),
            faces,
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Status {
    Open,
    Complete,
    Empty,
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::rng::SplitMix64;
    use pairdrag_core::vec3::{norm, sub};

    const AREA_MIN: f64 = 1e-6;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    fn sheared(l: [f64; 3], offset: f64) -> LeesEdwardsBox {
        LeesEdwardsBox { lengths: l, offset }
    }

    /// Position of the image of j named by a face (r_j wrapped).
    fn image(bx: &LeesEdwardsBox, pos: &[V3], j: u32, s: [i32; 3]) -> V3 {
        let p = bx.wrap(pos[j as usize]);
        let [lx, ly, lz] = bx.lengths;
        let s = s.map(|c| c as f64);
        [
            p[0] + s[0] * lx + s[1] * bx.offset,
            p[1] + s[1] * ly,
            p[2] + s[2] * lz,
        ]
    }

    fn lattice(n: usize, a: f64, basis: &[V3], origin: V3) -> Vec<V3> {
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    for b in basis {
                        pos.push([
                            origin[0] + a * (i as f64 + b[0]),
                            origin[1] + a * (j as f64 + b[1]),
                            origin[2] + a * (k as f64 + b[2]),
                        ]);
                    }
                }
            }
        }
        pos
    }

    const FCC: [V3; 4] = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    const BCC: [V3; 2] = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]];
    /// an origin off the box planes, so the wrap and the bins see generic coordinates
    const ORIGIN: V3 = [0.1234, 0.377, 0.91];

    fn uniform(n: usize, l: [f64; 3], seed: u64) -> Vec<V3> {
        let mut rng = SplitMix64::new(seed);
        (0..n).map(|_| l.map(|c| c * rng.uniform())).collect()
    }

    /// i lists (j, s) ⇔ j lists (i, −s), with the same area.
    fn assert_symmetric(t: &Tessellation) {
        for (i, c) in t.cells.iter().enumerate() {
            for f in &c.faces {
                let back = t.cells[f.neighbour as usize]
                    .faces
                    .iter()
                    .find(|g| g.neighbour == i as u32 && g.shift == f.shift.map(|x| -x))
                    .unwrap_or_else(|| panic!("cell {i} face {f:?} has no partner"));
                assert!(rel(back.area, f.area) < 1e-9, "{f:?} vs {back:?}");
            }
        }
    }

    #[test]
    fn cube_clipped_in_half() {
        let mut w = Work::default();
        w.poly.cube(0.5);
        assert!(rel(w.poly.volume(), 1.0) < 1e-15);
        for f in &w.poly.faces {
            assert!(rel(w.poly.area(f), 1.0) < 1e-15);
        }
        // the plane x + y ≤ 0 through two edges halves the cube, the new face is 1 × √2
        let n = [0.5f64.sqrt(), 0.5f64.sqrt(), 0.0];
        assert!(matches!(
            w.clip(n, 0.0, Label::Image(7, [0; 3]), 1e-12),
            Clip::Cut
        ));
        assert!(rel(w.poly.volume(), 0.5) < 1e-15);
        assert_eq!(w.poly.faces.len(), 5);
        let cell = w.poly.to_cell(0.0);
        assert_eq!(cell.faces.len(), 1);
        assert!(rel(cell.faces[0].area, 2f64.sqrt()) < 1e-15);
        // a plane touching one vertex only does not cut
        let m = [1.0 / 3f64.sqrt(); 3];
        assert!(matches!(
            w.clip(scale(-1.0, m), 0.5 * 3f64.sqrt(), Label::Wall, 1e-12),
            Clip::None
        ));
        // a plane with the whole cell outside empties it
        assert!(matches!(
            w.clip([1.0, 0.0, 0.0], -0.6, Label::Wall, 1e-12),
            Clip::Empty
        ));
    }

    #[test]
    fn single_particle_fills_the_box_with_its_own_images() {
        let l = [2.0, 3.0, 4.0];
        let t = tessellate(&LeesEdwardsBox::new(l), &[[0.3, 2.9, 1.0]], None, AREA_MIN).unwrap();
        let c = &t.cells[0];
        assert!(rel(c.volume, 24.0) < 1e-12);
        // faces with the six images ±a_k, areas Ly·Lz, Lx·Lz, Lx·Ly
        let expect = [
            ([-1, 0, 0], 12.0),
            ([0, -1, 0], 8.0),
            ([0, 0, -1], 6.0),
            ([0, 0, 1], 6.0),
            ([0, 1, 0], 8.0),
            ([1, 0, 0], 12.0),
        ];
        assert_eq!(c.faces.len(), 6);
        for (f, (s, a)) in c.faces.iter().zip(expect) {
            assert_eq!((f.neighbour, f.shift), (0, s));
            assert!(rel(f.area, a) < 1e-12, "{f:?}");
        }
        assert!(t.neighbour_pairs().is_empty());
        // sheared lattice, small box: the Wigner–Seitz cell still has the box volume
        for offset in [0.7, 1.3, 1.999] {
            let bx = sheared(l, offset);
            let t = tessellate(&bx, &[[0.3, 2.9, 1.0]], None, AREA_MIN).unwrap();
            assert!(rel(t.total_volume(), 24.0) < 1e-12);
            assert_symmetric(&t);
        }
    }

    /// Two particles one apart along x in a 2 × 1 × 1 box: the power planes sit at
    /// (1 + w₁ − w₂)/2 from particle 1 on both sides, so V₁ = 1 + w₁ − w₂, V₂ = 1 − w₁ + w₂.
    #[test]
    fn radical_slabs_of_two_particles() {
        let bx = LeesEdwardsBox::new([2.0, 1.0, 1.0]);
        let pos = [[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]];
        let (r1, r2) = (0.45, 0.3);
        let dw = r1 * r1 - r2 * r2;
        for (radii, v1) in [(None, 1.0), (Some([r1, r2]), 1.0 + dw)] {
            let t = tessellate(&bx, &pos, radii.as_ref().map(|r| &r[..]), AREA_MIN).unwrap();
            assert!(rel(t.cells[0].volume, v1) < 1e-12);
            assert!(rel(t.cells[1].volume, 2.0 - v1) < 1e-12);
            // cell 0: two unit faces with 1 (shifts 0 and −a₁), four faces of area v1 with itself
            let f = &t.cells[0].faces;
            assert_eq!(f.len(), 6);
            assert_eq!((f[0].neighbour, f[0].shift), (0, [0, -1, 0]));
            assert!(f[..4]
                .iter()
                .all(|f| f.neighbour == 0 && rel(f.area, v1) < 1e-12));
            assert_eq!((f[4].neighbour, f[4].shift), (1, [-1, 0, 0]));
            assert_eq!((f[5].neighbour, f[5].shift), (1, [0, 0, 0]));
            assert!(f[4..].iter().all(|f| rel(f.area, 1.0) < 1e-12));
            assert_eq!(t.neighbour_pairs(), vec![(0, 1)]);
            assert_symmetric(&t);
        }
    }

    /// FCC (lattice constant a, rhombic dodecahedra): V = a³/4, 12 rhombi with diagonals a/√2
    /// and a/2, so area a²√2/8, shared with neighbours at a/√2; 6N pairs.
    fn check_fcc(n: usize, offset_cells: f64) {
        let a = (2.0 * std::f64::consts::PI / (3.0 * 0.54)).cbrt(); // φ = 0.54
        let l = n as f64 * a;
        let bx = sheared([l; 3], offset_cells * a);
        let pos = lattice(n, a, &FCC, ORIGIN);
        let t = tessellate(&bx, &pos, None, AREA_MIN).unwrap();
        for (i, c) in t.cells.iter().enumerate() {
            assert!(
                rel(c.volume, a.powi(3) / 4.0) < 1e-9,
                "cell {i}: {}",
                c.volume
            );
            assert_eq!(c.faces.len(), 12, "cell {i}");
            let p = bx.wrap(pos[i]);
            for f in &c.faces {
                assert!(rel(f.area, a * a * 2f64.sqrt() / 8.0) < 1e-9, "{f:?}");
                let d = norm(sub(image(&bx, &pos, f.neighbour, f.shift), p));
                assert!(rel(d, a / 2f64.sqrt()) < 1e-12, "{f:?} at {d}");
            }
        }
        assert!(rel(t.total_volume(), bx.volume()) < 1e-12);
        assert_eq!(t.neighbour_pairs().len(), 6 * pos.len());
        assert_symmetric(&t);
        // the second-shell planes pass exactly through the 4-valent vertices: with the
        // tolerance they touch without cutting slivers, so even a zero area threshold sees 12
        let t0 = tessellate(&bx, &pos, None, 0.0).unwrap();
        assert!(t0.cells.iter().all(|c| c.faces.len() == 12));
    }

    #[test]
    fn fcc_rhombic_dodecahedra() {
        check_fcc(2, 0.0);
        check_fcc(3, 0.0);
    }

    #[test]
    fn fcc_with_lattice_compatible_shear() {
        check_fcc(3, 1.0);
        check_fcc(3, 2.0);
        check_fcc(4, 1.0);
        check_fcc(4, 3.0);
    }

    /// BCC (truncated octahedra): V = a³/2, edge e = a√2/4; 8 hexagons of area (3√3/2)e² =
    /// 3√3a²/16 shared with neighbours at a√3/2, 6 squares of area e² = a²/8 at distance a.
    fn check_bcc(n: usize, offset_cells: f64) {
        let a = 1.37;
        let l = n as f64 * a;
        let bx = sheared([l; 3], offset_cells * a);
        let pos = lattice(n, a, &BCC, ORIGIN);
        let t = tessellate(&bx, &pos, None, AREA_MIN).unwrap();
        for (i, c) in t.cells.iter().enumerate() {
            assert!(
                rel(c.volume, a.powi(3) / 2.0) < 1e-9,
                "cell {i}: {}",
                c.volume
            );
            assert_eq!(c.faces.len(), 14, "cell {i}");
            let p = bx.wrap(pos[i]);
            let (mut hex, mut sq) = (0, 0);
            for f in &c.faces {
                let d = norm(sub(image(&bx, &pos, f.neighbour, f.shift), p));
                if rel(d, a * 3f64.sqrt() / 2.0) < 1e-12 {
                    assert!(
                        rel(f.area, 3.0 * 3f64.sqrt() * a * a / 16.0) < 1e-9,
                        "{f:?}"
                    );
                    hex += 1;
                } else {
                    assert!(rel(d, a) < 1e-12, "{f:?} at {d}");
                    assert!(rel(f.area, a * a / 8.0) < 1e-9, "{f:?}");
                    sq += 1;
                }
            }
            assert_eq!((hex, sq), (8, 6), "cell {i}");
        }
        assert!(rel(t.total_volume(), bx.volume()) < 1e-12);
        assert_eq!(t.neighbour_pairs().len(), 7 * pos.len());
        assert_symmetric(&t);
        let t0 = tessellate(&bx, &pos, None, 0.0).unwrap();
        assert!(t0.cells.iter().all(|c| c.faces.len() == 14));
    }

    #[test]
    fn bcc_truncated_octahedra() {
        check_bcc(3, 0.0);
    }

    #[test]
    fn bcc_with_lattice_compatible_shear() {
        check_bcc(3, 1.0);
        check_bcc(3, 2.0);
        check_bcc(4, 1.0);
    }

    /// Simple cubic, the most degenerate case (8 cells at each vertex; the second- and
    /// third-shell planes pass through edges and vertices): cubes of volume a³ with 6 faces
    /// of area a², also with a zero area threshold and with lattice-compatible shear.
    #[test]
    fn simple_cubic_cubes() {
        let a = 1.1713;
        for (n, offset_cells) in [(3, 0.0), (4, 1.0), (4, 3.0)] {
            let bx = sheared([n as f64 * a; 3], offset_cells * a);
            let pos = lattice(n, a, &[[0.0; 3]], ORIGIN);
            let t = tessellate(&bx, &pos, None, 0.0).unwrap();
            for c in &t.cells {
                assert!(rel(c.volume, a.powi(3)) < 1e-9);
                assert_eq!(c.faces.len(), 6);
                assert!(c.faces.iter().all(|f| rel(f.area, a * a) < 1e-9));
            }
            assert_eq!(t.neighbour_pairs().len(), 3 * pos.len());
            assert_symmetric(&t);
        }
    }

    /// Box side for N spheres of diameter 1 at φ = 0.54.
    fn side(n: usize) -> f64 {
        (n as f64 * std::f64::consts::PI / (6.0 * 0.54)).cbrt()
    }

    #[test]
    fn random_points_tile_the_box() {
        for (n, seed) in [(200, 1), (50, 2), (50, 3)] {
            let l = side(n);
            let pos = uniform(n, [l; 3], seed);
            for offset in [0.0, 0.3717 * l] {
                let bx = sheared([l; 3], offset);
                let t = tessellate(&bx, &pos, None, AREA_MIN).unwrap();
                assert!(
                    rel(t.total_volume(), bx.volume()) < 1e-9,
                    "N = {n}, offset {offset}: {} vs {}",
                    t.total_volume(),
                    bx.volume()
                );
                assert!(t.cells.iter().all(|c| c.volume > 0.0 && c.faces.len() >= 4));
                assert_symmetric(&t);
            }
        }
    }

    #[test]
    fn non_cubic_box_and_unwrapped_input() {
        let l = [5.0, 3.0, 4.0];
        let pos = uniform(120, l, 11);
        let bx = sheared(l, 2.2);
        let t = tessellate(&bx, &pos, None, AREA_MIN).unwrap();
        assert!(rel(t.total_volume(), 60.0) < 1e-9);
        assert_symmetric(&t);
        // the same points moved by lattice vectors n₁a₁ + n₂a₂ + n₃a₃
        let mut rng = SplitMix64::new(5);
        let moved: Vec<V3> = pos
            .iter()
            .map(|p| {
                let k = [0; 3].map(|_| (rng.uniform() * 5.0).floor() - 2.0);
                [
                    p[0] + k[0] * l[0] + k[1] * bx.offset,
                    p[1] + k[1] * l[1],
                    p[2] + k[2] * l[2],
                ]
            })
            .collect();
        let u = tessellate(&bx, &moved, None, AREA_MIN).unwrap();
        assert_eq!(u.neighbour_pairs(), t.neighbour_pairs());
        for (a, b) in u.cells.iter().zip(&t.cells) {
            assert!(rel(a.volume, b.volume) < 1e-9);
        }
    }

    #[test]
    fn radical_with_equal_radii_is_voronoi() {
        let l = side(200);
        let pos = uniform(200, [l; 3], 7);
        let bx = sheared([l; 3], 0.41 * l);
        let v = tessellate(&bx, &pos, None, AREA_MIN).unwrap();
        let r = tessellate(&bx, &pos, Some(&vec![0.5; 200]), AREA_MIN).unwrap();
        for (a, b) in v.cells.iter().zip(&r.cells) {
            assert!(rel(a.volume, b.volume) < 1e-12);
            assert_eq!(a.faces.len(), b.faces.len());
            for (f, g) in a.faces.iter().zip(&b.faces) {
                assert_eq!((f.neighbour, f.shift), (g.neighbour, g.shift));
                assert!(rel(f.area, g.area) < 1e-12);
            }
        }
    }

    #[test]
    fn radical_with_unequal_radii_tiles_the_box() {
        for (n, seed) in [(200, 21), (50, 22)] {
            let l = side(n);
            let pos = uniform(n, [l; 3], seed);
            let mut rng = SplitMix64::new(seed + 100);
            let radii: Vec<f64> = (0..n).map(|_| 0.3 + 0.4 * rng.uniform()).collect();
            for offset in [0.0, 0.6181 * l] {
                let bx = sheared([l; 3], offset);
                let t = tessellate(&bx, &pos, Some(&radii), AREA_MIN).unwrap();
                assert!(rel(t.total_volume(), bx.volume()) < 1e-9);
                assert_symmetric(&t);
                // larger spheres get larger cells on average
                let big: Vec<f64> = (0..n)
                    .filter(|&i| radii[i] > 0.5)
                    .map(|i| t.cells[i].volume)
                    .collect();
                let small: Vec<f64> = (0..n)
                    .filter(|&i| radii[i] <= 0.5)
                    .map(|i| t.cells[i].volume)
                    .collect();
                let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
                assert!(mean(&big) > mean(&small));
            }
        }
    }

    #[test]
    fn same_result_with_one_or_two_threads() {
        let l = side(300);
        let pos = uniform(300, [l; 3], 9);
        let bx = sheared([l; 3], 0.77);
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| tessellate(&bx, &pos, None, AREA_MIN).unwrap())
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn bad_input_is_an_error() {
        let bx = LeesEdwardsBox::new([3.0; 3]);
        let ok = [[0.5, 0.5, 0.5], [1.5, 1.5, 1.5], [2.5, 0.5, 1.5]];
        assert!(tessellate(&bx, &ok, None, AREA_MIN).is_ok());
        assert_eq!(
            tessellate(&bx, &[], None, AREA_MIN),
            Err(VoronoiError::Empty)
        );
        let mut nan = ok;
        nan[1][2] = f64::NAN;
        assert_eq!(
            tessellate(&bx, &nan, None, AREA_MIN),
            Err(VoronoiError::NonFinitePosition { index: 1 })
        );
        // the same point twice, and a point on another's image (x + Lx, y + Ly with offset)
        let mut twice = ok;
        twice[2] = twice[0];
        assert_eq!(
            tessellate(&bx, &twice, None, AREA_MIN),
            Err(VoronoiError::CoincidentPoints { i: 0, j: 2 })
        );
        let sh = sheared([3.0; 3], 1.1);
        let mut image = ok;
        image[2] = [ok[1][0] + 3.0 + 1.1, ok[1][1] + 3.0, ok[1][2] - 3.0];
        assert_eq!(
            tessellate(&sh, &image, None, AREA_MIN),
            Err(VoronoiError::CoincidentPoints { i: 1, j: 2 })
        );
        assert!(matches!(
            tessellate(&bx, &ok, Some(&[0.5, 0.5]), AREA_MIN),
            Err(VoronoiError::RadiiLength {
                expected: 3,
                got: 2
            })
        ));
        assert!(matches!(
            tessellate(&bx, &ok, Some(&[0.5, -0.1, 0.5]), AREA_MIN),
            Err(VoronoiError::BadRadius { index: 1, .. })
        ));
        assert!(matches!(
            tessellate(&bx, &ok, Some(&[0.5, 0.5, f64::NAN]), AREA_MIN),
            Err(VoronoiError::BadRadius { index: 2, .. })
        ));
        assert!(matches!(
            tessellate(&LeesEdwardsBox::new([3.0, 0.0, 3.0]), &ok, None, AREA_MIN),
            Err(VoronoiError::BadBox { .. })
        ));
        assert!(matches!(
            tessellate(&sheared([3.0; 3], f64::INFINITY), &ok, None, AREA_MIN),
            Err(VoronoiError::BadBox { .. })
        ));
        assert!(matches!(
            tessellate(&bx, &ok, None, -1.0),
            Err(VoronoiError::BadMinFaceArea(_))
        ));
    }
}
