//! The cell as a convex polyhedron, and its clipping by one bisecting plane at a time.

use pairdrag_core::vec3::{add, cross, dot, norm, scale, sub, V3};

#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub(super) d2: f64,
    pub(super) d: V3,
    pub(super) j: u32,
    pub(super) shift: [i32; 3],
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Label {
    /// a face of the starting cube
    Wall,
    Image(u32, [i32; 3]),
}

/// A face polygon: `len` vertex indices from `start` in `Poly::idx`, counter-clockwise seen
/// from outside.
#[derive(Clone, Copy, Debug)]
pub(super) struct Face {
    pub(super) label: Label,
    pub(super) start: usize,
    pub(super) len: usize,
}

/// Convex polyhedron: vertices relative to the cell's centre, faces as vertex-index polygons.
#[derive(Default)]
pub(super) struct Poly {
    pub(super) verts: Vec<V3>,
    pub(super) idx: Vec<u32>,
    pub(super) faces: Vec<Face>,
}

pub(super) enum Clip {
    None,
    Cut,
    Empty,
}

impl Poly {
    /// The cube [−h, h]³, faces oriented outward.
    pub(super) fn cube(&mut self, h: f64) {
        self.verts.clear();
        self.idx.clear();
        self.faces.clear();
        // vertex k has coordinates (±h, ±h, ±h) with bit 0, 1, 2 of k choosing + for x, y, z
        for k in 0..8 {
            self.verts
                .push([0, 1, 2].map(|b| if k >> b & 1 == 1 { h } else { -h }));
        }
        let quads: [[u32; 4]; 6] = [
            [1, 3, 7, 5], // +x
            [0, 4, 6, 2], // −x
            [2, 6, 7, 3], // +y
            [0, 1, 5, 4], // −y
            [4, 5, 7, 6], // +z
            [0, 2, 3, 1], // −z
        ];
        for q in quads {
            self.faces.push(Face {
                label: Label::Wall,
                start: self.idx.len(),
                len: 4,
            });
            self.idx.extend_from_slice(&q);
        }
    }

    pub(super) fn max_r2(&self) -> f64 {
        let mut m = 0.0;
        for p in &self.verts {
            let r2 = dot(*p, *p);
            if r2 > m {
                m = r2;
            }
        }
        m
    }

    pub(super) fn has_wall(&self) -> bool {
        self.faces.iter().any(|f| f.label == Label::Wall)
    }

    pub(super) fn face_pts(&self, f: &Face) -> impl Iterator<Item = V3> + '_ {
        self.idx[f.start..f.start + f.len]
            .iter()
            .map(|&k| self.verts[k as usize])
    }

    /// Signed volume: Σ_f Σ_k (1/6) p₀·(p_k × p_{k+1}).
    pub(super) fn volume(&self) -> f64 {
        let mut v = 0.0;
        for f in &self.faces {
            let mut p = self.face_pts(f);
            let p0 = p.next().unwrap();
            let mut prev = p.next().unwrap();
            for q in p {
                v += dot(p0, cross(prev, q));
                prev = q;
            }
        }
        v / 6.0
    }

    /// ½ |Σ_k (p_k − p₀) × (p_{k+1} − p₀)|.
    pub(super) fn area(&self, f: &Face) -> f64 {
        let mut p = self.face_pts(f);
        let p0 = p.next().unwrap();
        let mut prev = sub(p.next().unwrap(), p0);
        let mut a = [0.0; 3];
        for q in p {
            let q = sub(q, p0);
            a = add(a, cross(prev, q));
            prev = q;
        }
        0.5 * norm(a)
    }
}

/// Scratch buffers, one per rayon job.
#[derive(Default)]
pub(super) struct Work {
    pub(super) poly: Poly,
    pub(super) next: Poly,
    pub(super) dist: Vec<f64>,
    pub(super) side: Vec<u8>,
    /// old vertex index → new index (`u32::MAX`: cut away)
    pub(super) remap: Vec<u32>,
    /// new vertices on the plane: kept "on" vertices and edge intersections
    pub(super) cut: Vec<u32>,
    /// edge (old a, old b) → its intersection vertex
    pub(super) edge_pts: Vec<(u32, u32, u32)>,
    pub(super) flat: Vec<(f64, f64, usize)>,
    pub(super) hull: Vec<(f64, f64, usize)>,
    pub(super) cands: Vec<Candidate>,
    pub(super) order: Vec<(u64, u32)>,
}

/// Side of a vertex against the clipping plane: inside, on it (within ε), or outside.
const IN: u8 = 0;

const ON: u8 = 1;

const OUT: u8 = 2;

impl Work {
    /// Clip `poly` by the half-space n·x ≤ s. Vertices within ε of the plane count as on it.
    pub(super) fn clip(&mut self, n: V3, s: f64, label: Label, eps: f64) -> Clip {
        let Work {
            poly,
            next,
            dist,
            side,
            remap,
            cut,
            edge_pts,
            flat,
            hull,
            ..
        } = self;
        // most planes miss the cell: test them before storing anything
        let dmax = max_height(poly, n) - s;
        if dmax <= eps {
            return Clip::None;
        }
        if !vertex_sides(poly, n, s, eps, dist, side) {
            // nothing strictly inside: at most a flat remnant of zero volume
            poly.verts.clear();
            poly.idx.clear();
            poly.faces.clear();
            return Clip::Empty;
        }
        next.verts.clear();
        next.idx.clear();
        next.faces.clear();
        remap.clear();
        cut.clear();
        edge_pts.clear();
        keep_vertices(poly, side, next, remap, cut);
        for f in &poly.faces {
            clip_face(poly, f, dist, side, remap, next, cut, edge_pts);
        }
        close_cut(n, label, next, cut, flat, hull);
        std::mem::swap(poly, next);
        Clip::Cut
    }
}

/// max over the vertices of n·p.
fn max_height(poly: &Poly, n: V3) -> f64 {
    let mut dmax = f64::NEG_INFINITY;
    for p in &poly.verts {
        let d = dot(n, *p);
        if d > dmax {
            dmax = d;
        }
    }
    dmax
}

/// Each vertex's signed distance n·p − s and side (IN, ON within ε, OUT); false when none is
/// strictly inside.
fn vertex_sides(
    poly: &Poly,
    n: V3,
    s: f64,
    eps: f64,
    dist: &mut Vec<f64>,
    side: &mut Vec<u8>,
) -> bool {
    dist.clear();
    side.clear();
    let mut any_in = false;
    for p in &poly.verts {
        let d = dot(n, *p) - s;
        dist.push(d);
        let c = if d < -eps {
            any_in = true;
            IN
        } else if d <= eps {
            ON
        } else {
            OUT
        };
        side.push(c);
    }
    any_in
}

/// Copies the vertices not cut away into `next` (`remap`: old index → new), listing those on
/// the plane in `cut`.
fn keep_vertices(
    poly: &Poly,
    side: &[u8],
    next: &mut Poly,
    remap: &mut Vec<u32>,
    cut: &mut Vec<u32>,
) {
    for (p, &c) in poly.verts.iter().zip(side.iter()) {
        if c == OUT {
            remap.push(u32::MAX);
        } else {
            let k = next.verts.len() as u32;
            remap.push(k);
            next.verts.push(*p);
            if c == ON {
                cut.push(k);
            }
        }
    }
}

/// Sutherland–Hodgman on one face of `poly`, into `next`; a face left with fewer than three
/// vertices is dropped.
#[allow(clippy::too_many_arguments)]
fn clip_face(
    poly: &Poly,
    f: &Face,
    dist: &[f64],
    side: &[u8],
    remap: &[u32],
    next: &mut Poly,
    cut: &mut Vec<u32>,
    edge_pts: &mut Vec<(u32, u32, u32)>,
) {
    let start = next.idx.len();
    let ids = &poly.idx[f.start..f.start + f.len];
    if ids.iter().fold(IN, |acc, &k| acc | side[k as usize]) == IN {
        // untouched face (the common case)
        next.idx.extend(ids.iter().map(|&k| remap[k as usize]));
        next.faces.push(Face { start, ..*f });
        return;
    }
    let mut b = ids[f.len - 1]; // the edge (b, a) ends at a
    for &a in ids {
        let (sa, sb) = (side[a as usize], side[b as usize]);
        if sa ^ sb == IN ^ OUT {
            // each edge is in two faces: make its intersection vertex once
            let key = (a.min(b), a.max(b));
            let k = match edge_pts.iter().find(|e| (e.0, e.1) == key) {
                Some(e) => e.2,
                None => {
                    // from the inside end, so the point does not depend on the face
                    let (pi, po) = if sa == IN { (a, b) } else { (b, a) };
                    let (di, dout) = (dist[pi as usize], dist[po as usize]);
                    let (pi, po) = (poly.verts[pi as usize], poly.verts[po as usize]);
                    let k = next.verts.len() as u32;
                    next.verts
                        .push(add(pi, scale(di / (di - dout), sub(po, pi))));
                    edge_pts.push((key.0, key.1, k));
                    cut.push(k);
                    k
                }
            };
            next.idx.push(k);
        }
        if sa != OUT {
            next.idx.push(remap[a as usize]);
        }
        b = a;
    }
    let len = next.idx.len() - start;
    if len >= 3 {
        next.faces.push(Face {
            label: f.label,
            start,
            len,
        });
    } else {
        next.idx.truncate(start);
    }
}

/// The new face: convex hull of the cut vertices in the plane, counter-clockwise about n.
fn close_cut(
    n: V3,
    label: Label,
    next: &mut Poly,
    cut: &[u32],
    flat: &mut Vec<(f64, f64, usize)>,
    hull: &mut Vec<(f64, f64, usize)>,
) {
    let u = perpendicular(n);
    let v = cross(n, u);
    flat.clear();
    flat.extend(cut.iter().map(|&k| {
        let p = next.verts[k as usize];
        (dot(u, p), dot(v, p), k as usize)
    }));
    convex_hull(flat, hull);
    if hull.len() >= 3 {
        next.faces.push(Face {
            label,
            start: next.idx.len(),
            len: hull.len(),
        });
        next.idx.extend(hull.iter().map(|h| h.2 as u32));
    }
}

/// A unit vector perpendicular to the unit vector n; (u, n × u) is then right-handed about n.
fn perpendicular(n: V3) -> V3 {
    let a = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = sub(a, scale(dot(a, n), n));
    scale(1.0 / norm(u), u)
}

/// Andrew's monotone chain: the counter-clockwise hull of `pts` into `out` (collinear and
/// repeated points dropped; fewer than 3 points when degenerate).
fn convex_hull(pts: &mut [(f64, f64, usize)], out: &mut Vec<(f64, f64, usize)>) {
    out.clear();
    if pts.len() < 3 {
        return;
    }
    pts.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let turn = |o: (f64, f64, usize), a: (f64, f64, usize), b: (f64, f64, usize)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    for &p in pts.iter() {
        while out.len() >= 2 && turn(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
            out.pop();
        }
        out.push(p);
    }
    // the upper chain starts from the rightmost point, already in `out`
    let lower = out.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while out.len() >= lower && turn(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
            out.pop();
        }
        out.push(p);
    }
    out.pop(); // the leftmost point again
}
