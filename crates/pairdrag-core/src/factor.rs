//! A sparse Cholesky factor R₀ = L Lᵀ of the squeeze resistance at one configuration, used as
//! the CG preconditioner of the resistances of the steps that follow ("stale factor",
//! `run.preconditioner = "factor"`, ARCHITECTURE.md "Stale Cholesky factor as preconditioner").
//!
//! R = ζ I + Σ_pairs α_p (n nᵀ) ⊗ (e_i − e_j)(e_i − e_j)ᵀ changes little from one step to the
//! next (Δt keeps every gap change below `run.dt_gap_fraction` = 0.2 of the gap), so M = R₀ is close to R: M⁻¹R = I + E with E
//! small, and PCG needs a handful of iterations where block Jacobi needs hundreds (the soft
//! modes of the near-isostatic contact network are in R₀ exactly). On a melrose2000 state at
//! Pe 3000, N = 500, a factor 10⁻⁴ strain old takes 4 iterations to 10⁻⁶, 10⁻³ old 10,
//! against ~710 for block Jacobi (`scripts/solver-study.py STATE --stale-factor LATER…`,
//! results/reports/performance/REPORT.md, 2026-12-15, commit 219e70a). The three uniform
//! translations need no deflation: R W = ζ W = R₀ W for every R, so M⁻¹R W = W.
//!
//! faer's supernodal LLᵀ with its AMD ordering, always sequential (`Par::Seq`): the factor,
//! and so every solve, is the same bit for bit whatever the thread count. Squeeze mode with
//! background drag only (R positive definite); with shear modes or ζ = 0 the solver keeps
//! block Jacobi.

use crate::resistance::Resistance;
use crate::vec3::V3;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FactorError {
    #[error("the Cholesky factor needs squeeze mode only and background drag")]
    Unsupported,
    #[error("the Cholesky factorisation of R failed: {0}")]
    Failed(String),
    #[error("the particle order ({0} entries) is not a permutation of 0..{1}")]
    NotAPermutation(usize, usize),
}

/// L Lᵀ = R₀ (see the module doc) and the scratch its solves need.
pub struct ResistanceFactor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    scratch: MemBuffer,
    rhs: Vec<f64>,
}

impl std::fmt::Debug for ResistanceFactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResistanceFactor")
            .field("unknowns", &self.rhs.len())
            .field("factor_values", &self.values.len())
            .finish()
    }
}

/// The lower triangle of R in compressed columns, unknown 3k + c for component c of
/// particle k: column 3k + c holds the diagonal block's rows 3k + c.. 3k + 2
/// (ζ_k δ + Σ_edges α nnᵀ, summed in the particle's edge order) and then, for each partner
/// o > k in increasing order, the rows 3o..3o + 2 of −α n nᵀ.
fn lower_triangle(op: &Resistance) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let ps = op.pairs;
    let n = ps.n_particles();
    let mut col_ptr = Vec::with_capacity(3 * n + 1);
    let mut rows = Vec::new();
    let mut values = Vec::new();
    col_ptr.push(0);
    for k in 0..n {
        let zeta = op.drag.translational[k];
        let mut diag = [[0.0; 3]; 3];
        for &(p, _) in ps.edges_of(k) {
            let pair = &ps.pairs[p as usize];
            let a = pair.terms.alpha;
            for (r, row) in diag.iter_mut().enumerate() {
                for (c, d) in row.iter_mut().enumerate() {
                    *d += a * pair.n[r] * pair.n[c];
                }
            }
        }
        for c in 0..3 {
            for (r, row) in diag.iter().enumerate().skip(c) {
                rows.push(3 * k + r);
                values.push(row[c] + if r == c { zeta } else { 0.0 });
            }
            // pairs are ordered by (i, j): the edges where k is i have partners j > k, in
            // increasing order
            for &(p, sign) in ps.edges_of(k) {
                if sign < 0.0 {
                    continue;
                }
                let pair = &ps.pairs[p as usize];
                let a = pair.terms.alpha;
                for r in 0..3 {
                    rows.push(3 * pair.j as usize + r);
                    values.push(-a * pair.n[r] * pair.n[c]);
                }
            }
            col_ptr.push(rows.len());
        }
    }
    (col_ptr, rows, values)
}

/// Whether `order` holds each of 0..n exactly once.
fn is_permutation(order: &[usize], n: usize) -> bool {
    let mut seen = vec![false; n];
    order.len() == n
        && order
            .iter()
            .all(|&k| k < n && !std::mem::replace(&mut seen[k], true))
}

impl ResistanceFactor {
    /// Factors R of `op` (squeeze only, with background drag).
    /// The elimination order is faer's AMD.
    pub fn new(op: &Resistance) -> Result<ResistanceFactor, FactorError> {
        Self::ordered(op, None)
    }

    /// Factors R of `op` eliminating the particles in the order `order` (a permutation of
    /// 0..N, the three components of a particle together), for comparing orderings
    /// (`cargo bench -p pairdrag-core --bench ordering`); the simulation uses [`Self::new`].
    pub fn with_particle_order(
        op: &Resistance,
        order: &[usize],
    ) -> Result<ResistanceFactor, FactorError> {
        Self::ordered(op, Some(order))
    }

    fn ordered(op: &Resistance, order: Option<&[usize]>) -> Result<ResistanceFactor, FactorError> {
        if op.pairs.rotations || !op.has_drag() {
            return Err(FactorError::Unsupported);
        }
        let dim = op.pairs.unknowns() * 3;
        let (col_ptr, rows, values) = lower_triangle(op);
        let pattern = SymbolicSparseColMatRef::new_checked(dim, dim, &col_ptr, None, &rows);
        // the scalar permutation: new position → old unknown, and its inverse
        let permutation = match order {
            None => None,
            Some(o) if is_permutation(o, dim / 3) => {
                let forward: Vec<usize> = o
                    .iter()
                    .flat_map(|&k| [3 * k, 3 * k + 1, 3 * k + 2])
                    .collect();
                let mut inverse = vec![0; dim];
                for (new, &old) in forward.iter().enumerate() {
                    inverse[old] = new;
                }
                Some((forward, inverse))
            }
            Some(o) => return Err(FactorError::NotAPermutation(o.len(), dim / 3)),
        };
        let ordering = match &permutation {
            None => SymmetricOrdering::Amd,
            Some((forward, inverse)) => {
                SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(forward, inverse, dim))
            }
        };
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Lower,
            ordering,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| FactorError::Failed(format!("{e:?}")))?;
        let mut l_values = vec![0.0; symbolic.len_val()];
        let mut scratch = MemBuffer::new(StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]));
        symbolic
            .factorize_numeric_llt(
                &mut l_values,
                SparseColMatRef::new(pattern, &values),
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut scratch),
                Default::default(),
            )
            .map_err(|e| FactorError::Failed(format!("{e:?}")))?;
        Ok(ResistanceFactor {
            symbolic,
            values: l_values,
            scratch,
            rhs: vec![0.0; dim],
        })
    }

    /// Unknowns (particles) the factor was built for.
    pub fn particles(&self) -> usize {
        self.rhs.len() / 3
    }

    /// Stored values of L (supernodal blocks included): its memory is 8 bytes each.
    pub fn factor_values(&self) -> usize {
        self.values.len()
    }

    /// v ← R₀⁻¹ v (two sparse triangular solves).
    pub fn solve_in_place(&mut self, v: &mut [V3]) {
        assert_eq!(3 * v.len(), self.rhs.len(), "unknowns of the factor");
        for (dst, src) in self.rhs.chunks_exact_mut(3).zip(v.iter()) {
            dst.copy_from_slice(src);
        }
        let dim = self.rhs.len();
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs, dim, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
        for (dst, src) in v.iter_mut().zip(self.rhs.chunks_exact(3)) {
            dst.copy_from_slice(src);
        }
    }
}
