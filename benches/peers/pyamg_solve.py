"""pyamg's half of `cargo bench --bench peers`: solve msm's own linear system
with smoothed aggregation (rigid-body modes as the near-null space) and CG.

Usage: pyamg_solve.py DIR [--tol 1e-8] [--layout auto|csr|bsr|padded]

DIR holds what benches/peers.rs wrote: the free-dof stiffness K as CSR
(indptr.npy int64, indices.npy int32, data.npy float64), the right-hand side
b.npy, the near-null space B.npy (free dofs x 6: 3 translations, 3 rotations
through the centroid, exactly as msm's hierarchy starts from), dof.npy (the
global dof 3 * node + component of each free row, ascending), x_msm.npy (msm's
solution) and meta.json (msm's checksums of K and b).

How pyamg is handed the matrix (--layout):
  bsr     K as BSR 3x3 blocks. Only possible when every node has all 3 dofs free
          or none, so that each aligned triple of rows is one node.
  csr     K as it is, scalar CSR: pyamg aggregates single dofs instead of nodes
          (what it must do with a matrix that is not 3x3-blockable).
  padded  the prescribed dofs put back as decoupled rows (diagonal = the mean
          diagonal of K, zero right-hand side, zero rows of B), so the matrix is
          3x3-blockable and pyamg aggregates nodes: a different, larger matrix
          whose free block is K and whose solution on the free dofs is K's.
  auto    (default) bsr when possible, else csr: the same matrix as msm's.
The uniaxial load prescribes u_x only on the grip nodes (their y and z are
free) and a few single dofs to remove the rigid modes, so its K is never
3x3-blockable and `auto` means `csr`.

Prints one JSON line: set-up and solve seconds (the BSR conversion or the
padding is timed apart, in convert_s), CG iterations, the recomputed relative
residual ||b - A x|| / ||b|| in float64 on K itself, the Frobenius norm and sum
of the K it loaded, ||b||, the residual of msm's solution on this K, the
relative difference of the two solutions, the hierarchy's levels, their sizes and
its operator complexity, and the peak RSS of this process.
"""

import argparse
import json
import os
import resource
import time

import numpy as np
import pyamg
import scipy.sparse as sp


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--layout", choices=["auto", "csr", "bsr", "padded"], default="auto")
    ap.add_argument("--maxiter", type=int, default=1000)
    args = ap.parse_args()
    d = args.dir

    t = time.perf_counter()
    load = lambda name: np.load(os.path.join(d, name))
    meta = json.load(open(os.path.join(d, "meta.json")))
    n = meta["unknowns"]
    dim = meta["dim"]
    K = sp.csr_matrix((load("data.npy"), load("indices.npy"), load("indptr.npy")), shape=(n, n))
    b = load("b.npy")
    B = load("B.npy")
    dof = load("dof.npy")
    x_msm = load("x_msm.npy")
    load_s = time.perf_counter() - t

    # the free dofs per node: whole nodes only, or some with 1-2 free dofs?
    per_node = np.bincount(dof // dim, minlength=meta["nodes"])
    partial = int(np.count_nonzero((per_node > 0) & (per_node < dim)))
    layout = args.layout
    if layout == "auto":
        layout = "bsr" if partial == 0 else "csr"
    if layout == "bsr" and partial:
        raise SystemExit(f"{partial} nodes have only some dofs free: K is not {dim}x{dim}-blockable")

    t = time.perf_counter()
    if layout == "bsr":
        A, rhs, BB = K.tobsr(blocksize=(dim, dim)), b, B
    elif layout == "padded":
        full = dim * meta["nodes"]
        P = sp.csr_matrix((np.ones(n), (dof, np.arange(n))), shape=(full, n))
        fixed = np.ones(full, dtype=bool)
        fixed[dof] = False
        pad = sp.diags(np.where(fixed, K.diagonal().mean(), 0.0))
        A = (P @ K @ P.T + pad).tocsr().tobsr(blocksize=(dim, dim))
        rhs = np.zeros(full)
        rhs[dof] = b
        BB = np.zeros((full, B.shape[1]))
        BB[dof] = B
    else:
        A, rhs, BB = K, b, B
    convert_s = time.perf_counter() - t

    t = time.perf_counter()
    ml = pyamg.smoothed_aggregation_solver(
        A,
        B=BB,
        symmetry="symmetric",
        strength=("symmetric", {"theta": 0.0}),
        max_coarse=800,
    )
    setup_s = time.perf_counter() - t

    residuals = []
    t = time.perf_counter()
    x = ml.solve(rhs, tol=args.tol, accel="cg", maxiter=args.maxiter, residuals=residuals)
    solve_s = time.perf_counter() - t
    if layout == "padded":
        x = x[dof]

    def rel_residual(x):
        return float(np.linalg.norm(b - K @ x) / np.linalg.norm(b))

    out = {
        "layout": layout,
        "partial_nodes": partial,
        "load_s": load_s,
        "convert_s": convert_s,
        "setup_s": setup_s,
        "solve_s": solve_s,
        "iterations": len(residuals) - 1,
        "residual": rel_residual(x),
        "frobenius": float(np.sqrt(np.dot(K.data, K.data))),
        "sum": float(K.data.sum()),
        "b_norm": float(np.linalg.norm(b)),
        "msm_x_residual": rel_residual(x_msm),
        "x_difference": float(np.linalg.norm(x - x_msm) / np.linalg.norm(x_msm)),
        "levels": len(ml.levels),
        "level_sizes": [int(level.A.shape[0]) for level in ml.levels],
        "operator_complexity": float(ml.operator_complexity()),
        "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
