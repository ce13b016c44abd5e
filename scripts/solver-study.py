#!/usr/bin/env python3
"""Why the PCG needs ~10^3 iterations, and which preconditioners could help.

Reads states written by `cargo run --release --example dump_resistance -- RUN_DIR OUT.txt`
and prints, for each: the low spectrum of the block-Jacobi-scaled R, and the PCG iterations to
relative residual 1e-6 from a cold start, for the deterministic right-hand side F_E + F_C and
for one pairwise Brownian right-hand side, with
  block Jacobi (what pairdrag uses), symmetric block Gauss-Seidel, block Jacobi over
  strongly bonded clusters (up to 64 particles), a two-level method with the rigid-body modes
  of 4x4x4 spatial aggregates, and deflation by the k softest exact eigenvectors (k = 50,
  100, 200); with --stale LATER.txt, also the same eigenvectors used on a later state; with
  --coarse, deflation by the uniform translations of spatial aggregates (1^3 ... 6^3 cells)
  and of greedy clusters over the strongest bonds (cheap coarse spaces: no eigensolve); with
  --stale-factor LATER.txt ..., the sparse factor of the first state's R as the preconditioner
  of each later state's R (pairdrag's run.preconditioner = "factor"; SuperLU in symmetric
  mode stands in for faer's Cholesky: the same factor, up to round-off).
  python3 scripts/solver-study.py STATE.txt [--stale LATER.txt] [--coarse]
      [--stale-factor LATER.txt ...] [--zeta 0.04]
Needs numpy and scipy. zeta = background_drag * 6 pi eta a = 0.01 * 4 by default.
"""
import argparse
import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spl


def load(path):
    with open(path) as f:
        head = f.readline().split()
        n, m = int(head[0]), int(head[1])
        lengths, strain = np.array(head[2:5], float), float(head[5])
        pairs = np.array([f.readline().split() for _ in range(m)], float)
        parts = np.array([f.readline().split() for _ in range(n)], float)
    return n, pairs, parts, lengths, strain


def resistance(n, pairs, zeta):
    """R = zeta I + sum_p alpha_p (n n^T) (x) [[1, -1], [-1, 1]] on (i, j)."""
    i, j, a, nv = pairs[:, 0].astype(int), pairs[:, 1].astype(int), pairs[:, 2], pairs[:, 3:6]
    rows, cols, vals = [], [], []
    for c1 in range(3):
        for c2 in range(3):
            w = a * nv[:, c1] * nv[:, c2]
            for r, c, s in [(i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)]:
                rows.append(3 * r + c1)
                cols.append(3 * c + c2)
                vals.append(s * w)
    coo = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(3 * n, 3 * n))
    return (coo.tocsr() + zeta * sp.identity(3 * n)).tocsr()


def brownian_rhs(n, pairs, zeta, seed):
    """One pairwise Brownian force (unit time step): sqrt(2 alpha) xi n on each pair, plus
    the one-body sqrt(2 zeta) xi."""
    rng = np.random.default_rng(seed)
    i, j, a, nv = pairs[:, 0].astype(int), pairs[:, 1].astype(int), pairs[:, 2], pairs[:, 3:6]
    f = np.sqrt(2 * a) * rng.standard_normal(len(pairs))
    out = np.zeros((n, 3))
    np.add.at(out, i, -f[:, None] * nv)
    np.add.at(out, j, f[:, None] * nv)
    return (out + np.sqrt(2 * zeta) * rng.standard_normal((n, 3))).ravel()


def pcg(a, b, precondition, project=None, x0=None, tol=1e-6, max_it=20000):
    """PCG iterations to ||r|| <= tol ||b||; `project` (deflation) is applied to every z."""
    x = np.zeros_like(b) if x0 is None else x0.copy()
    r = b - a @ x
    z = precondition(r)
    if project:
        z = project(z)
    p, rz, b_norm = z.copy(), r @ z, np.linalg.norm(b)
    for it in range(max_it):
        if np.linalg.norm(r) <= tol * b_norm:
            return it
        q = a @ p
        alpha = rz / (p @ q)
        x += alpha * p
        r -= alpha * q
        z = precondition(r)
        if project:
            z = project(z)
        rz_new = r @ z
        p = z + (rz_new / rz) * p
        rz = rz_new
    return max_it


def diagonal_blocks(r, n):
    return np.array([r[3 * k:3 * k + 3, 3 * k:3 * k + 3].toarray() for k in range(n)])


def block_jacobi(r, n):
    inv = np.linalg.inv(diagonal_blocks(r, n))
    return lambda v: np.einsum('kab,kb->ka', inv, v.reshape(n, 3)).ravel()


def symmetric_gauss_seidel(r):
    lower = sp.tril(r, -1, format='csr')
    diag = r - lower - lower.T
    dl, du = (diag + lower).tocsr(), (diag + lower.T).tocsr()
    return lambda v: spl.spsolve_triangular(du, diag @ spl.spsolve_triangular(dl, v, lower=True),
                                            lower=False)


def strong_clusters(n, pairs, max_size, quantile=0.5):
    """Greedy breadth-first aggregates over bonds stronger than the given alpha quantile."""
    threshold = np.quantile(pairs[:, 2], quantile)
    adjacency = [[] for _ in range(n)]
    for i, j, a in pairs[:, :3]:
        if a > threshold:
            adjacency[int(i)].append(int(j))
            adjacency[int(j)].append(int(i))
    label, count = -np.ones(n, int), 0
    for seed in range(n):
        if label[seed] >= 0:
            continue
        queue, label[seed], size, head = [seed], count, 1, 0
        while head < len(queue) and size < max_size:
            for v in adjacency[queue[head]]:
                if label[v] < 0 and size < max_size:
                    label[v] = count
                    queue.append(v)
                    size += 1
            head += 1
        count += 1
    return label


def cluster_block_jacobi(r, label):
    factors = []
    for c in range(label.max() + 1):
        idx = (3 * np.where(label == c)[0][:, None] + np.arange(3)).ravel()
        factors.append((idx, sl.cho_factor(r[idx][:, idx].toarray())))

    def apply(v):
        z = np.empty_like(v)
        for idx, f in factors:
            z[idx] = sl.cho_solve(f, v[idx])
        return z
    return apply


def rigid_two_level(r, jacobi, pos, lengths, strain, cells):
    """Multiplicative two-level: coarse solve on the 3 translations + 3 rotations of each
    spatial aggregate, block-Jacobi smoothing, coarse solve again (symmetric)."""
    n = len(pos)
    label = spatial_labels(pos, lengths, cells)
    rows, cols, vals = [], [], []
    for c in np.unique(label):
        members = np.where(label == c)[0]
        d = pos[members] - pos[members[0]]
        shift_y = np.round(d[:, 1] / lengths[1])
        d[:, 0] -= shift_y * ((strain * lengths[1]) % lengths[0])
        d[:, 1] -= shift_y * lengths[1]
        d[:, [0, 2]] -= np.round(d[:, [0, 2]] / lengths[[0, 2]]) * lengths[[0, 2]]
        d -= d.mean(0)
        for k, dk in zip(members, d):
            for e in range(3):
                rows.append(3 * k + e)
                cols.append(6 * c + e)
                vals.append(1.0)
                u = np.cross(np.eye(3)[e], dk)
                for comp in range(3):
                    rows.append(3 * k + comp)
                    cols.append(6 * c + 3 + e)
                    vals.append(u[comp])
    p = sp.coo_matrix((vals, (rows, cols)), shape=(3 * n, 6 * cells ** 3)).tocsr()
    coarse = (p.T @ r @ p).toarray()
    coarse += 1e-12 * np.trace(coarse) / len(coarse) * np.eye(len(coarse))
    f = sl.cho_factor(coarse)

    def apply(v):
        x = p @ sl.cho_solve(f, p.T @ v)
        x = x + jacobi(v - r @ x)
        return x + p @ sl.cho_solve(f, p.T @ (v - r @ x))
    return apply


def spatial_labels(pos, lengths, cells):
    """Aggregate of each particle: its cell in a cells^3 grid over the box."""
    label = np.floor(pos / lengths * cells).astype(int) % cells
    return (label[:, 0] * cells + label[:, 1]) * cells + label[:, 2]


def translations(label):
    """W: one column per (aggregate, axis), 1 on the aggregate's rows of that axis."""
    _, dense = np.unique(label, return_inverse=True)
    n = len(label)
    rows = (3 * np.arange(n)[:, None] + np.arange(3)).ravel()
    cols = (3 * dense[:, None] + np.arange(3)).ravel()
    return sp.csc_matrix((np.ones(3 * n), (rows, cols)), shape=(3 * n, 3 * (dense.max() + 1)))


def sparse_deflated_iterations(r, b, jacobi, w):
    """Deflated PCG with a sparse W (E = W^T R W is small and dense)."""
    rw = (r @ w).tocsc()
    e_inv = np.linalg.inv((w.T @ rw).toarray())
    rw_t = rw.T.tocsr()
    x0 = w @ (e_inv @ (w.T @ b))
    return pcg(r, b, jacobi, lambda z: z - w @ (e_inv @ (rw_t @ z)), x0=x0)


def softest_modes(r, n):
    """Generalised eigenpairs of R v = lambda D v (D the 3x3 diagonal blocks), ascending."""
    d = np.zeros((3 * n, 3 * n))
    for k, blk in enumerate(diagonal_blocks(r, n)):
        d[3 * k:3 * k + 3, 3 * k:3 * k + 3] = blk
    return sl.eigh(r.toarray(), d)


def deflation(r, w):
    """z -> z - W E^-1 (R W)^T z, E = W^T R W (R-orthogonal to span W)."""
    rw = r @ w
    e_inv = np.linalg.inv(w.T @ rw)
    return lambda z: z - w @ (e_inv @ (rw.T @ z))


def deflated_iterations(r, b, jacobi, w):
    rw = r @ w
    x0 = w @ np.linalg.solve(w.T @ rw, w.T @ b)
    return pcg(r, b, jacobi, deflation(r, w), x0=x0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('state')
    ap.add_argument('--stale', help='a later state: deflate it with the first state\'s modes')
    ap.add_argument('--coarse', action='store_true',
                    help='also deflate by translations of aggregates and strong clusters')
    ap.add_argument('--stale-factor', nargs='+', default=[],
                    help='later states: precondition them with the first state\'s factor')
    ap.add_argument('--zeta', type=float, default=0.04)
    args = ap.parse_args()
    n, pairs, parts, lengths, strain = load(args.state)
    r = resistance(n, pairs, args.zeta)
    pos, det = parts[:, 0:3], parts[:, 3:6].ravel()
    noise = brownian_rhs(n, pairs, args.zeta, 1)
    print(f"{args.state}: N = {n}, {len(pairs)} pairs, alpha median {np.median(pairs[:, 2]):.3g}, "
          f"max {pairs[:, 2].max():.3g}, zeta {args.zeta}")
    lam, modes = softest_modes(r, n)
    print("block-Jacobi-scaled spectrum: lambda_min %.2e, lambda_max %.2f; modes below" %
          (lam[0], lam[-1]),
          ", ".join(f"{t:g}: {(lam < t).sum()}" for t in [1e-4, 1e-3, 1e-2, 1e-1]))
    jacobi = block_jacobi(r, n)
    rows = [
        ("block Jacobi", jacobi),
        ("symmetric block Gauss-Seidel", symmetric_gauss_seidel(r)),
        ("block Jacobi over strong clusters <= 64",
         cluster_block_jacobi(r, strong_clusters(n, pairs, 64))),
        ("two-level, rigid modes of 4^3 aggregates",
         rigid_two_level(r, jacobi, pos, lengths, strain, 4)),
    ]
    print(f"{'preconditioner':72s} {'F_E + F_C':>10s} {'Brownian':>10s}")
    for name, m in rows:
        print(f"{name:72s} {pcg(r, det, m):10d} {pcg(r, noise, m):10d}")
    for k in [50, 100, 200]:
        w = modes[:, :k]
        print(f"{'block Jacobi + deflation, %d exact modes' % k:72s} "
              f"{deflated_iterations(r, det, jacobi, w):10d} "
              f"{deflated_iterations(r, noise, jacobi, w):10d}")
    if args.coarse:
        coarse = [(f"translations of {c}^3 spatial aggregates", spatial_labels(pos, lengths, c))
                  for c in range(1, 7)]
        coarse += [(f"translations of clusters <= {m}, bonds above alpha q{q:g}",
                    strong_clusters(n, pairs, m, q)) for q in [0.5, 0.85] for m in [4, 16, 64]]
        for name, label in coarse:
            w = translations(label)
            row = f"block Jacobi + {name} ({w.shape[1]})"
            print(f"{row:72s} {sparse_deflated_iterations(r, det, jacobi, w):10d} "
                  f"{sparse_deflated_iterations(r, noise, jacobi, w):10d}")
    if args.stale:
        n2, pairs2, parts2, _, strain2 = load(args.stale)
        r2 = resistance(n2, pairs2, args.zeta)
        jacobi2 = block_jacobi(r2, n2)
        noise2 = brownian_rhs(n2, pairs2, args.zeta, 2)
        print(f"{args.stale} (strain {strain2 - strain:+.4f}), Brownian right-hand side:")
        print(f"{'block Jacobi':72s} {'':10s} {pcg(r2, noise2, jacobi2):10d}")
        for k in [50, 100, 200]:
            label = "  + deflation by the earlier state's %d modes" % k
            print(f"{label:72s} {'':10s} "
                  f"{deflated_iterations(r2, noise2, jacobi2, modes[:, :k]):10d}")
    if args.stale_factor:
        lu = spl.splu(r.tocsc(), permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,
                      options=dict(SymmetricMode=True))
        print(f"factor of {args.state}: {lu.L.nnz} nonzeros in L")
        for later in args.stale_factor:
            n2, pairs2, parts2, _, strain2 = load(later)
            r2 = resistance(n2, pairs2, args.zeta)
            det2, noise2 = parts2[:, 3:6].ravel(), brownian_rhs(n2, pairs2, args.zeta, 2)
            label = f"{later} (strain {strain2 - strain:+.4f}): block Jacobi / stale factor"
            print(f"{label:72s} {pcg(r2, det2, block_jacobi(r2, n2)):10d} "
                  f"{pcg(r2, det2, lu.solve):10d} (F_E + F_C), "
                  f"{pcg(r2, noise2, lu.solve):d} (Brownian)")


if __name__ == '__main__':
    main()
