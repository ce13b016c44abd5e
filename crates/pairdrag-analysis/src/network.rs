//! Contact network: contact fraction, contact coordination and percolation (docs/model.md §8.3).
//!
//! Graph algorithms here work on image-resolved [`Edge`]s (bond vectors), so a cluster can be
//! unwrapped by accumulating vectors along a spanning tree without looking at positions.

use std::collections::VecDeque;

use pairdrag_core::vec3::{add, scale, sub, V3};
use pairdrag_core::{Bond, LeesEdwardsBox};

use crate::radii::{centre_distance, RadiiError};

/// Bad input to the network and cluster functions.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NetworkError {
    #[error("no particles")]
    NoParticles,
    #[error("edge {edge} joins particle {index}, but there are only {n} particles")]
    IndexOutOfRange { edge: usize, index: u32, n: usize },
    #[error("edge {edge} has a non-finite vector")]
    NonFiniteVector { edge: usize },
    #[error("box lengths {lengths:?} must be finite and positive and the offset {offset} finite")]
    BadBox { lengths: [f64; 3], offset: f64 },
    #[error(
        "loop mismatch {mismatch:?} is not a lattice vector of the box \
         (wrong box offset or inconsistent bond vectors)"
    )]
    NotALatticeVector { mismatch: [f64; 3] },
    #[error("empty point set")]
    EmptyPoints,
    #[error("point {index} is not finite")]
    NonFinitePoint { index: usize },
}

/// An image-resolved edge of a particle graph: `vector` = r_j − r_i as the minimum-image
/// separation at the sample time, i.e. the bond vector from i to j (docs/model.md §0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    pub i: u32,
    pub j: u32,
    pub vector: [f64; 3],
}

impl From<&Bond> for Edge {
    /// Equal spheres (d = 1): the centre distance is r = 1 + gap, so vector = n (1 + gap).
    /// Runs with other radii use [`Edge::from_bond`] (or [`Edge::from_bond_with_distance`]
    /// with the true distance).
    fn from(b: &Bond) -> Edge {
        Edge::from_bond_with_distance(b, 1.0 + b.gap)
    }
}

impl Edge {
    /// vector = n (a_i + a_j + gap), the centre distance from the particles' radii (in d;
    /// `None` = unit diameters, the same as `Edge::from`). Radii 1/2 give the unit-diameter
    /// vector bit for bit.
    pub fn from_bond(b: &Bond, radii: Option<&[f64]>) -> Result<Edge, RadiiError> {
        Ok(Edge::from_bond_with_distance(b, centre_distance(b, radii)?))
    }

    /// vector = n r, with r the centre distance of the pair (in d).
    pub fn from_bond_with_distance(b: &Bond, r: f64) -> Edge {
        Edge {
            i: b.i,
            j: b.j,
            vector: scale(r, b.n),
        }
    }
}

/// Contact-network counts of one sample (docs/model.md §8.3).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ContactStats {
    pub bonds: u64,
    pub contacts: u64,
    /// N_contact / N_bonds (0 when there are no bonds).
    pub contact_fraction: f64,
    /// Z_c = 2 N_contact / N.
    pub contact_coordination: f64,
}

/// Contact statistics (docs/model.md §8.3): a bond is a contact when its coats touch, h < 2δ
/// (the `in_contact` flag set by the simulation). Contact fraction = N_contact / N_bonds
/// (defined as 0 for an empty bond list); mean contact coordination Z_c = 2 N_contact / N,
/// each contact counting for both of its particles.
pub fn contact_stats(bonds: &[Bond], n_particles: usize) -> Result<ContactStats, NetworkError> {
    if n_particles == 0 {
        return Err(NetworkError::NoParticles);
    }
    for (k, b) in bonds.iter().enumerate() {
        for index in [b.i, b.j] {
            if index as usize >= n_particles {
                return Err(NetworkError::IndexOutOfRange {
                    edge: k,
                    index,
                    n: n_particles,
                });
            }
        }
    }
    let n_bonds = bonds.len() as u64;
    let n_contacts = bonds.iter().filter(|b| b.in_contact).count() as u64;
    let contact_fraction = if n_bonds == 0 {
        0.0
    } else {
        n_contacts as f64 / n_bonds as f64
    };
    Ok(ContactStats {
        bonds: n_bonds,
        contacts: n_contacts,
        contact_fraction,
        contact_coordination: 2.0 * n_contacts as f64 / n_particles as f64,
    })
}

/// Percolation of a graph in the periodic (sheared) box (docs/model.md §8.3).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Percolation {
    /// Some cluster wraps the periodic box (a loop with a nonzero lattice shift).
    pub percolates: bool,
    /// Rank of the lattice shifts of all loops of a cluster, maximised over clusters:
    /// 0 none, 1 a wrapping chain, 2 a wrapping sheet, 3 wrapping in all directions.
    pub dimension: u8,
    /// Number of particles in the largest connected component (isolated particles count 1).
    pub largest_cluster: usize,
    /// Number of particles in percolating components.
    pub percolating_particles: usize,
}

/// Percolation of the graph `edges` over `n_particles` particles in the box `bx` at the sample
/// time (docs/model.md §8.3).
///
/// A breadth-first search (from the lowest unvisited index, neighbours in edge order) gives every
/// particle an unwrapped position u relative to its component's root, accumulated along the
/// spanning tree. Each edge then closes a loop with mismatch Δ = u_i + vector − u_j, which is a
/// lattice vector of the sheared image lattice, Δ = m₁a₁ + m₂a₂ + m₃a₃ with a₁ = (Lx,0,0),
/// a₂ = (offset, Ly, 0), a₃ = (0,0,Lz) (see [`lattice_shift`]). The shifts of the fundamental
/// loops generate those of all loops, so a component percolates iff some m ≠ 0, and its
/// dimension is the rank of its set of m vectors. Tree edges give Δ = 0 up to rounding.
///
/// Errors: a bad box, an edge index ≥ `n_particles`, a non-finite vector, or a mismatch that is
/// not a lattice vector (the edge vectors do not belong to this box).
pub fn percolation(
    bx: &LeesEdwardsBox,
    n_particles: usize,
    edges: &[Edge],
) -> Result<Percolation, NetworkError> {
    check_box(bx)?;
    let forest = spanning_forest(n_particles, edges)?;
    // independent lattice shifts found so far, per component (at most 3)
    let mut basis: Vec<Vec<[i64; 3]>> = vec![Vec::new(); forest.components.len()];
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let mismatch = sub(add(forest.unwrapped[i], e.vector), forest.unwrapped[j]);
        let m = lattice_shift(bx, mismatch)?;
        let b = &mut basis[forest.component_of[i] as usize];
        if is_independent(b, m) {
            b.push(m);
        }
    }
    let mut result = Percolation {
        percolates: false,
        dimension: 0,
        largest_cluster: 0,
        percolating_particles: 0,
    };
    for (members, b) in forest.components.iter().zip(&basis) {
        result.largest_cluster = result.largest_cluster.max(members.len());
        if !b.is_empty() {
            result.percolates = true;
            result.dimension = result.dimension.max(b.len() as u8);
            result.percolating_particles += members.len();
        }
    }
    Ok(result)
}

/// Whether the integer vector m is outside the span of the (independent) `basis`: exact
/// integer tests (nonzero, nonzero cross product, nonzero determinant).
fn is_independent(basis: &[[i64; 3]], m: [i64; 3]) -> bool {
    let cross = |a: [i64; 3], b: [i64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    match basis {
        [] => m != [0, 0, 0],
        [a] => cross(*a, m) != [0, 0, 0],
        [a, b] => {
            let c = cross(*a, *b);
            c[0] * m[0] + c[1] * m[1] + c[2] * m[2] != 0
        }
        _ => false,
    }
}

/// Relative tolerance on the residual of a lattice vector (in units of each box length).
const LATTICE_TOL: f64 = 1e-6;

/// Integer coordinates (m₁, m₂, m₃) of a lattice vector Δ = m₁a₁ + m₂a₂ + m₃a₃ of the sheared
/// image lattice a₁ = (Lx,0,0), a₂ = (offset, Ly, 0), a₃ = (0,0,Lz) (docs/model.md §6.5, §8.1):
/// m₂ = round(Δy/Ly), m₁ = round((Δx − m₂·offset)/Lx), m₃ = round(Δz/Lz). Errors when the
/// residual exceeds 10⁻⁶ of a box length, i.e. Δ is not a lattice vector of this box.
pub(crate) fn lattice_shift(bx: &LeesEdwardsBox, d: V3) -> Result<[i64; 3], NetworkError> {
    let [lx, ly, lz] = bx.lengths;
    let m2 = (d[1] / ly).round();
    let m1 = ((d[0] - m2 * bx.offset) / lx).round();
    let m3 = (d[2] / lz).round();
    let residual = [
        d[0] - m1 * lx - m2 * bx.offset,
        d[1] - m2 * ly,
        d[2] - m3 * lz,
    ];
    let ok = residual
        .iter()
        .zip(bx.lengths)
        .all(|(r, l)| r.abs() <= LATTICE_TOL * l);
    if !ok {
        return Err(NetworkError::NotALatticeVector { mismatch: d });
    }
    Ok([m1 as i64, m2 as i64, m3 as i64])
}

pub(crate) fn check_box(bx: &LeesEdwardsBox) -> Result<(), NetworkError> {
    let good = bx.lengths.iter().all(|l| l.is_finite() && *l > 0.0) && bx.offset.is_finite();
    if good {
        Ok(())
    } else {
        Err(NetworkError::BadBox {
            lengths: bx.lengths,
            offset: bx.offset,
        })
    }
}

/// Connected components with a BFS spanning tree each.
pub(crate) struct Forest {
    /// Components in order of their root (the lowest index); members in BFS order, root first.
    pub components: Vec<Vec<u32>>,
    /// Component index of every particle.
    pub component_of: Vec<u32>,
    /// Position of every particle relative to its component's root, accumulated along the tree.
    pub unwrapped: Vec<V3>,
}

/// BFS over the graph from the lowest unvisited index, visiting neighbours in edge order, so
/// the result depends only on the input order. u_j = u_i + vector for a tree edge i → j (and
/// u_i = u_j − vector when it is walked from j).
pub(crate) fn spanning_forest(n: usize, edges: &[Edge]) -> Result<Forest, NetworkError> {
    for (k, e) in edges.iter().enumerate() {
        for index in [e.i, e.j] {
            if index as usize >= n {
                return Err(NetworkError::IndexOutOfRange { edge: k, index, n });
            }
        }
        if !e.vector.iter().all(|c| c.is_finite()) {
            return Err(NetworkError::NonFiniteVector { edge: k });
        }
    }
    // compressed adjacency lists; filling in edge order keeps each list in edge order
    let mut start = vec![0usize; n + 1];
    for e in edges {
        start[e.i as usize + 1] += 1;
        start[e.j as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut adjacency = vec![(0u32, [0.0; 3]); 2 * edges.len()];
    for e in edges {
        adjacency[fill[e.i as usize]] = (e.j, e.vector);
        fill[e.i as usize] += 1;
        adjacency[fill[e.j as usize]] = (e.i, scale(-1.0, e.vector));
        fill[e.j as usize] += 1;
    }

    const UNSEEN: u32 = u32::MAX;
    let mut component_of = vec![UNSEEN; n];
    let mut unwrapped = vec![[0.0; 3]; n];
    let mut components = Vec::new();
    let mut queue = VecDeque::new();
    for root in 0..n {
        if component_of[root] != UNSEEN {
            continue;
        }
        let c = components.len() as u32;
        component_of[root] = c;
        let mut members = vec![root as u32];
        queue.push_back(root);
        while let Some(a) = queue.pop_front() {
            for &(b, v) in &adjacency[start[a]..start[a + 1]] {
                let b = b as usize;
                if component_of[b] == UNSEEN {
                    component_of[b] = c;
                    unwrapped[b] = add(unwrapped[a], v);
                    members.push(b as u32);
                    queue.push_back(b);
                }
            }
        }
        components.push(members);
    }
    Ok(Forest {
        components,
        component_of,
        unwrapped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pairdrag_core::BondClass;

    fn bond(i: u32, j: u32, gap: f64, n: [f64; 3], in_contact: bool) -> Bond {
        Bond {
            i,
            j,
            gap,
            n,
            f_lub: 0.0,
            f_spring: 0.0,
            in_contact,
            class: BondClass::Compression,
            sxy: 0.0,
            n1: 0.0,
        }
    }

    /// Edges between consecutive points of a closed loop, with vectors from the box's minimum
    /// image, as the simulation would produce them.
    fn ring_edges(bx: &LeesEdwardsBox, points: &[V3], first: u32) -> Vec<Edge> {
        (0..points.len())
            .map(|k| {
                let l = (k + 1) % points.len();
                Edge {
                    i: first + k as u32,
                    j: first + l as u32,
                    vector: bx.minimum_image(sub(points[l], points[k])),
                }
            })
            .collect()
    }

    #[test]
    fn edge_from_bond_is_n_times_distance() {
        let b = bond(3, 7, 0.25, [0.6, 0.8, 0.0], false);
        let e = Edge::from(&b);
        assert_eq!((e.i, e.j), (3, 7));
        assert_eq!(e.vector, [0.75, 1.0, 0.0]);
        let e2 = Edge::from_bond_with_distance(&b, 2.0);
        assert_eq!(e2.vector, [1.2, 1.6, 0.0]);
        // radii 0.5 and 0.7 (diameters 1 and 1.4): r = 1.2 + 0.25
        let radii = [0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.7];
        let e3 = Edge::from_bond(&b, Some(&radii)).unwrap();
        assert!((e3.vector[0] - 0.87).abs() < 1e-15 && (e3.vector[1] - 1.16).abs() < 1e-15);
        assert_eq!(Edge::from_bond(&b, None).unwrap(), e);
        assert_eq!(Edge::from_bond(&b, Some(&[0.5; 8])).unwrap(), e);
        assert!(Edge::from_bond(&b, Some(&[0.5; 7])).is_err());
    }

    /// A bidisperse chain along x, radii alternating 0.5 and 0.7 with gaps 0.01, closes through
    /// x = Lx = 4 × 1.21 only with the true centre distances; unit diameters (r = 1.01) leave a
    /// mismatch of −0.8 that is no lattice vector.
    #[test]
    fn bidisperse_chain_percolates_with_its_radii() {
        let radii = [0.5, 0.7, 0.5, 0.7];
        let bx = LeesEdwardsBox {
            lengths: [4.0 * 1.21, 6.0, 6.0],
            offset: 0.9,
        };
        let x = [1.0, 0.0, 0.0];
        let bonds: Vec<Bond> = (0..4u32)
            .map(|k| bond(k, (k + 1) % 4, 0.01, x, true))
            .collect();
        let edges: Vec<Edge> = bonds
            .iter()
            .map(|b| Edge::from_bond(b, Some(&radii)).unwrap())
            .collect();
        let p = percolation(&bx, 4, &edges).unwrap();
        assert!(p.percolates && p.dimension == 1 && p.percolating_particles == 4);
        let unit: Vec<Edge> = bonds.iter().map(Edge::from).collect();
        assert!(matches!(
            percolation(&bx, 4, &unit),
            Err(NetworkError::NotALatticeVector { .. })
        ));
    }

    #[test]
    fn contact_stats_counts_exactly() {
        let x = [1.0, 0.0, 0.0];
        let bonds = [
            bond(0, 1, 0.01, x, true),
            bond(1, 2, 0.2, x, false),
            bond(2, 3, 0.02, x, true),
            bond(3, 4, 0.02, x, true),
            bond(0, 4, 0.5, x, false),
        ];
        let s = contact_stats(&bonds, 10).unwrap();
        assert_eq!((s.bonds, s.contacts), (5, 3));
        assert_eq!(s.contact_fraction, 3.0 / 5.0);
        assert_eq!(s.contact_coordination, 2.0 * 3.0 / 10.0);
        let empty = contact_stats(&[], 4).unwrap();
        assert_eq!(
            (empty.contact_fraction, empty.contact_coordination),
            (0.0, 0.0)
        );
        assert_eq!(contact_stats(&bonds, 0), Err(NetworkError::NoParticles));
        assert!(matches!(
            contact_stats(&bonds, 4),
            Err(NetworkError::IndexOutOfRange {
                edge: 3,
                index: 4,
                n: 4
            })
        ));
    }

    #[test]
    fn lattice_shift_uses_the_offset() {
        let bx = LeesEdwardsBox {
            lengths: [6.0, 6.0, 5.0],
            offset: 4.0,
        };
        // −2 = offset − Lx: one image up and one back in x; ignoring the offset would give m₁ = 0
        assert_eq!(lattice_shift(&bx, [-2.0, 6.0, 0.0]), Ok([-1, 1, 0]));
        assert_eq!(lattice_shift(&bx, [12.0, 0.0, -5.0]), Ok([2, 0, -1]));
        assert_eq!(lattice_shift(&bx, [-8.0, -12.0, 0.0]), Ok([0, -2, 0]));
        assert!(lattice_shift(&bx, [1.0, 6.0, 0.0]).is_err());
    }

    #[test]
    fn chain_closing_through_x_percolates_in_one_dimension() {
        let bx = LeesEdwardsBox {
            lengths: [5.0, 8.0, 8.0],
            offset: 1.3,
        };
        let chain: Vec<V3> = (0..5).map(|k| [0.5 + k as f64, 4.0, 4.0]).collect();
        let edges = ring_edges(&bx, &chain, 0);
        // the closing bond 4 → 0 crosses x = Lx
        assert_eq!(edges[4].vector, [1.0, 0.0, 0.0]);
        let p = percolation(&bx, 7, &edges).unwrap();
        assert_eq!(
            p,
            Percolation {
                percolates: true,
                dimension: 1,
                largest_cluster: 5,
                percolating_particles: 5,
            }
        );
    }

    #[test]
    fn chain_closing_through_the_sheared_y_boundary_percolates() {
        // Lx = Ly = 6, offset 4. Six bonds (−1/3, 1, 0) climb one box height and move −2 in x,
        // which is offset − Lx: the chain closes on itself only through the sheared image.
        let bx = LeesEdwardsBox {
            lengths: [6.0, 6.0, 6.0],
            offset: 4.0,
        };
        let chain: Vec<V3> = (0..6)
            .map(|k| [4.0 - k as f64 / 3.0, 0.5 + k as f64, 3.0])
            .collect();
        let edges = ring_edges(&bx, &chain, 0);
        // the closing bond 5 → 0 crosses y = Ly and carries the offset
        let closing = edges[5].vector;
        assert!((closing[0] + 1.0 / 3.0).abs() < 1e-12 && (closing[1] - 1.0).abs() < 1e-12);
        let p = percolation(&bx, 6, &edges).unwrap();
        assert!(p.percolates);
        assert_eq!(
            (p.dimension, p.largest_cluster, p.percolating_particles),
            (1, 6, 6)
        );
        // the same vectors are not a loop of an unsheared box: the offset matters
        let unsheared = LeesEdwardsBox::new(bx.lengths);
        assert!(matches!(
            percolation(&unsheared, 6, &edges),
            Err(NetworkError::NotALatticeVector { .. })
        ));
    }

    #[test]
    fn closed_ring_inside_the_box_does_not_percolate() {
        let bx = LeesEdwardsBox {
            lengths: [10.0, 10.0, 10.0],
            offset: 2.0,
        };
        let ring: Vec<V3> = (0..6)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 6.0;
                [5.0 + a.cos(), 5.0 + a.sin(), 5.0]
            })
            .collect();
        // plus a percolating x chain on particles 6..=15 in another part of the box
        let chain: Vec<V3> = (0..10).map(|k| [0.5 + k as f64, 1.0, 1.0]).collect();
        let ring_only = ring_edges(&bx, &ring, 0);
        let p = percolation(&bx, 16, &ring_only).unwrap();
        assert_eq!(
            p,
            Percolation {
                percolates: false,
                dimension: 0,
                largest_cluster: 6,
                percolating_particles: 0,
            }
        );
        let mut both = ring_only;
        both.extend(ring_edges(&bx, &chain, 6));
        let p = percolation(&bx, 16, &both).unwrap();
        assert_eq!(
            (
                p.percolates,
                p.dimension,
                p.largest_cluster,
                p.percolating_particles
            ),
            (true, 1, 10, 10)
        );
    }

    /// Unit-spaced n×n×n lattice with bonds to the +x, +y, +z neighbours (periodic), on the
    /// axes listed.
    fn lattice_edges(n: u32, axes: &[usize]) -> Vec<Edge> {
        let index = |x: u32, y: u32, z: u32| x + n * (y + n * z);
        let mut edges = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    for &a in axes {
                        let mut c = [x, y, z];
                        c[a] = (c[a] + 1) % n;
                        let mut v = [0.0; 3];
                        v[a] = 1.0;
                        edges.push(Edge {
                            i: index(x, y, z),
                            j: index(c[0], c[1], c[2]),
                            vector: v,
                        });
                    }
                }
            }
        }
        edges
    }

    #[test]
    fn fully_bonded_cubic_lattice_has_dimension_three() {
        let bx = LeesEdwardsBox::new([4.0, 4.0, 4.0]);
        let p = percolation(&bx, 64, &lattice_edges(4, &[0, 1, 2])).unwrap();
        assert_eq!(
            p,
            Percolation {
                percolates: true,
                dimension: 3,
                largest_cluster: 64,
                percolating_particles: 64,
            }
        );
        // x–z sheets only: four separate sheets, each wrapping in two directions
        let p = percolation(&bx, 64, &lattice_edges(4, &[0, 2])).unwrap();
        assert_eq!(
            (p.dimension, p.largest_cluster, p.percolating_particles),
            (2, 16, 64)
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let bx = LeesEdwardsBox::new([4.0, 4.0, 4.0]);
        let e = |v| Edge {
            i: 0,
            j: 1,
            vector: v,
        };
        assert!(matches!(
            percolation(&bx, 1, &[e([1.0, 0.0, 0.0])]),
            Err(NetworkError::IndexOutOfRange { index: 1, .. })
        ));
        assert_eq!(
            percolation(&bx, 2, &[e([f64::NAN, 0.0, 0.0])]),
            Err(NetworkError::NonFiniteVector { edge: 0 })
        );
        let bad = LeesEdwardsBox::new([4.0, 0.0, 4.0]);
        assert!(matches!(
            percolation(&bad, 2, &[]),
            Err(NetworkError::BadBox { .. })
        ));
        let none = percolation(&bx, 0, &[]).unwrap();
        assert_eq!((none.percolates, none.largest_cluster), (false, 0));
    }
}
