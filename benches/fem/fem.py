"""The finite-element reference of `cargo bench --bench fem`: each object of
benches/fem/cases.json solved by scikit-fem with quadratic tetrahedra
(ElementTetP2), isotropic linear elasticity at the cases' E and nu, on
tetrahedral meshes made by gmsh, refined until the answer converges.

Usage:
  fem.py stl CASES OUTDIR          write OUTDIR/NAME.stl for each case (ASCII)
  fem.py solve CASES NAME [--tol 1e-3] [--levels N] [--start K]
                                   the convergence study of one case: one JSON
                                   line per mesh level on stderr, the answer
                                   (the finest level, with the study) as one
                                   JSON line on stdout
  fem.py key CASES                 what an answer depends on: the SHA-256 of
                                   this script, CASES and the pins beside it
                                   (an answer's `key`; benches/fem.rs reuses a
                                   kept answer while it is the same)

Geometry: a polygonal profile in the x-y plane (holes are regular polygons)
extruded along z. gmsh's built-in kernel builds exactly that polyhedron, so
the tetrahedral mesh and the STL have the same faces, and msm fills the same
object the finite elements solve. gmsh meshes with a size field that grades
the tetrahedra towards the singular edges, where the stress is unbounded and
a uniform mesh converges slowly: the four edges of the clamped face (a clamped
face meeting a free one) and the re-entrant edges of the profile (the bracket's
inner corner). The size at distance d from them is
    h(d) = h * max(min(1, (d / R)^g), m),   R = 1, g = 1/2, m = 1/8,
for level k's nominal size h = H0 / 2^(k/2), H0 = 0.5: each level has 2 to
2.8 times the tetrahedra of the one before (fewer where the floor m holds).
gmsh is deterministic with one thread.

The solve: CG on the free dofs, preconditioned by a two-level cycle whose
coarse space is the P1 field of the same mesh (`solve_p2`), to a relative
residual of 1e-11.

Boundary conditions: u = 0 on the clamped face (every node of its facets);
the total force as a uniform traction F / A on the loaded face (A its area,
integrated over the facets found on that face).

Outputs, per level: the displacement at each probe (the P2 field evaluated
at the point), the reaction force on the clamped face (sum over its dofs of
K u - f: the force the clamp exerts on the object, -F by equilibrium, a check
of the assembly), the strain energy (1/2) u.K u, which equals half the
external work F.u for a linear solve, and the external work itself. The
study stops when the estimated remaining error of every compared quantity
(the energy and each probe's displacement components larger than 1% of that
probe's magnitude) is below --tol relative: the Richardson estimate where
three levels converge at a steady rate, and never less than the last change
from one level to the next. The answer is the last level's, with the last
change and the estimated remaining error per quantity.
"""

import argparse
import json
import math
import resource
import sys
import time

import numpy as np


def load_cases(path):
    with open(path) as f:
        doc = json.load(f)
    return doc["material"], {c["name"]: c for c in doc["cases"]}


def polygon(hole):
    """A hole's vertices, clockwise (the material on the left of each edge)."""
    cx, cy = hole["center"]
    r, n = hole["radius"], hole["sides"]
    return [
        [cx + r * math.cos(-2 * math.pi * k / n), cy + r * math.sin(-2 * math.pi * k / n)]
        for k in range(n)
    ]


def loops(case):
    return [case["outer"]] + [polygon(h) for h in case["holes"]]


def reflex_vertices(outer):
    """The outer loop's re-entrant corners (counter-clockwise loop)."""
    out = []
    n = len(outer)
    for i in range(n):
        a, b, c = np.array(outer[i - 1]), np.array(outer[i]), np.array(outer[(i + 1) % n])
        u, v = b - a, c - b
        if u[0] * v[1] - u[1] * v[0] < 0:
            out.append(outer[i])
    return out


def build(gmsh, case):
    """The extruded profile in gmsh's built-in kernel; returns the volume tag."""
    geo = gmsh.model.geo
    curve_loops = []
    for loop in loops(case):
        pts = [geo.addPoint(x, y, 0.0) for x, y in loop]
        lines = [geo.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
        curve_loops.append(geo.addCurveLoop(lines))
    surface = geo.addPlaneSurface(curve_loops)
    out = geo.extrude([(2, surface)], 0, 0, case["thickness"])
    geo.synchronize()
    return [tag for dim, tag in out if dim == 3][0]


def bounds(case):
    xy = np.array(case["outer"], dtype=float)
    lo = [xy[:, 0].min(), xy[:, 1].min(), 0.0]
    hi = [xy[:, 0].max(), xy[:, 1].max(), float(case["thickness"])]
    return np.array(lo), np.array(hi)


def face_box(case, face, eps=1e-9):
    """The bounding box (for gmsh's queries) of the plane at a face's side."""
    lo, hi = bounds(case)
    axis = "xyz".index(face["axis"])
    value = lo[axis] if face["side"] == "min" else hi[axis]
    a, b = lo - 1.0, hi + 1.0
    a[axis], b[axis] = value - eps, value + eps
    return value, list(a) + list(b)


def singular_curves(gmsh, case):
    _, box = face_box(case, case["clamp"])
    curves = [tag for _, tag in gmsh.model.getEntitiesInBoundingBox(*box, dim=1)]
    t = case["thickness"]
    for x, y in reflex_vertices(case["outer"]):
        e = 1e-9
        curves += [
            tag
            for _, tag in gmsh.model.getEntitiesInBoundingBox(x - e, y - e, -e, x + e, y + e, t + e, dim=1)
        ]
    return sorted(set(curves))


def gmsh_session():
    import gmsh

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.RandomSeed", 1)
    return gmsh


def write_stl(case, path):
    """The object's surface with the fewest triangles gmsh makes (one segment
    per polygon edge, no interior nodes), every triangle oriented outwards
    (checked: the signed volume is the profile's area times the thickness)."""
    gmsh = gmsh_session()
    try:
        gmsh.model.add(case["name"])
        build(gmsh, case)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 1e3)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 1e3)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        index = {int(t): i for i, t in enumerate(tags)}
        p = coords.reshape(-1, 3)
        tris = []
        for dim, tag in gmsh.model.getEntities(2):
            types, _, nodes = gmsh.model.mesh.getElements(dim, tag)
            for ty, nd in zip(types, nodes):
                if ty == 2:
                    tris += [[index[int(n)] for n in tri] for tri in nd.reshape(-1, 3)]
    finally:
        gmsh.finalize()
    tris = np.array(tris)
    # orient each triangle outwards: a point just off its centroid along its
    # normal must lie outside the object
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    probe = (a + b + c) / 3 + 1e-6 * n
    inside = contains(case, probe)
    tris[inside] = tris[inside][:, [0, 2, 1]]
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
    assert abs(volume - area(case) * case["thickness"]) < 1e-9 * volume, volume
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    with open(path, "w") as f:
        f.write(f"solid {case['name']}\n")
        for t, nn in zip(tris, n):
            f.write(f"  facet normal {nn[0]:.9g} {nn[1]:.9g} {nn[2]:.9g}\n    outer loop\n")
            for v in t:
                f.write(f"      vertex {p[v][0]:.12g} {p[v][1]:.12g} {p[v][2]:.12g}\n")
            f.write("    endloop\n  endfacet\n")
        f.write(f"endsolid {case['name']}\n")
    return len(tris)


def polygon_area(loop):
    xy = np.array(loop, dtype=float)
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def area(case):
    """The profile's area (holes are clockwise, so their areas are negative)."""
    return sum(polygon_area(loop) for loop in loops(case))


def in_loop(loop, x, y):
    """Even-odd ray casting, vectorised over the points."""
    inside = np.zeros(len(x), dtype=bool)
    n = len(loop)
    for i in range(n):
        (x1, y1), (x2, y2) = loop[i], loop[(i + 1) % n]
        crosses = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < xc)
    return inside


def contains(case, p):
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    inside = (z > 0) & (z < case["thickness"])
    inside &= in_loop(case["outer"], x, y)
    for loop in loops(case)[1:]:
        inside &= ~in_loop(loop, x, y)
    return inside


def tet_mesh(case, h):
    """gmsh's tetrahedra of the object at nominal size h, graded towards the
    singular edges; returns (points 3 x n, tetrahedra 4 x m)."""
    gmsh = gmsh_session()
    try:
        gmsh.model.add(case["name"])
        build(gmsh, case)
        f = gmsh.model.mesh.field
        dist = f.add("Distance")
        f.setNumbers(dist, "CurvesList", singular_curves(gmsh, case))
        f.setNumber(dist, "Sampling", 200)
        size = f.add("MathEval")
        f.setString(size, "F", f"{h} * Max(Min(1, Sqrt(F{dist})), 0.125)")
        f.setAsBackgroundMesh(size)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.Algorithm3D", 1)
        gmsh.option.setNumber("Mesh.Optimize", 1)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, tet_nodes = gmsh.model.mesh.getElementsByType(4)
    finally:
        gmsh.finalize()
    p = coords.reshape(-1, 3)
    lookup = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    lookup[tags.astype(np.int64)] = np.arange(len(tags))
    t = lookup[tet_nodes.astype(np.int64)].reshape(-1, 4)
    # drop the nodes no tetrahedron uses (gmsh keeps the geometry's own)
    used = np.unique(t)
    renumber = -np.ones(len(p), dtype=np.int64)
    renumber[used] = np.arange(len(used))
    return p[used].T.copy(), renumber[t].T.copy()


def rigid_modes(x):
    """The 6 rigid-body modes on the dofs of a vector basis (3 x ndofs/3 locations)."""
    n = x.shape[1]
    c = x - x.mean(axis=1, keepdims=True)
    B = np.zeros((3 * n, 6))
    for i in range(3):
        B[i::3, i] = 1.0
    # rotations about x, y, z: w x r
    B[1::3, 3], B[2::3, 3] = -c[2], c[1]
    B[0::3, 4], B[2::3, 4] = c[2], -c[0]
    B[0::3, 5], B[1::3, 5] = -c[1], c[0]
    return B


def solve_level(case, material, h):
    from skfem import Basis, ElementTetP2, ElementVector, FacetBasis, LinearForm, MeshTet, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    t0 = time.perf_counter()
    p, t = tet_mesh(case, h)
    mesh = MeshTet(p, t)
    mesh_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    E, nu = material["youngs_modulus"], material["poissons_ratio"]
    e = ElementVector(ElementTetP2())
    basis = Basis(mesh, e, intorder=2)
    K = asm(linear_elasticity(*lame_parameters(E, nu)), basis).tocsr()

    clamp_value, _ = face_box(case, case["clamp"])
    load_value, _ = face_box(case, case["load"])
    ca = "xyz".index(case["clamp"]["axis"])
    la = "xyz".index(case["load"]["axis"])
    clamp_facets = mesh.facets_satisfying(lambda x: np.abs(x[ca] - clamp_value) < 1e-9, boundaries_only=True)
    load_facets = mesh.facets_satisfying(lambda x: np.abs(x[la] - load_value) < 1e-9, boundaries_only=True)
    fb = FacetBasis(mesh, e, facets=load_facets, intorder=4)
    load_area = asm(_area_form(), FacetBasis(mesh, ElementTetP2(), facets=load_facets))
    F = np.array(case["load"]["force"], dtype=float)
    traction = F / load_area

    @LinearForm
    def surface_load(v, w):
        return traction[0] * v[0] + traction[1] * v[1] + traction[2] * v[2]

    f = asm(surface_load, fb)
    D = basis.get_dofs(clamp_facets).all()
    free = np.setdiff1d(np.arange(basis.N), D)
    A = K[free][:, free].tocsr()
    b = f[free]
    assemble_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    x, iterations, relres = solve_p2(A, b, prolongation(basis, mesh, free), mesh.p)
    u = np.zeros(basis.N)
    u[free] = x
    solve_s = time.perf_counter() - t0
    if relres > 1e-8:
        raise SystemExit(f"{case['name']} h={h}: CG stopped at relative residual {relres:.1e}")

    r = K @ u - f
    reaction = [float(r[D[D % 3 == i]].sum()) for i in range(3)]
    energy = 0.5 * float(u @ (K @ u))
    work = float(f @ u)
    points = np.array([pr["point"] for pr in case["probes"]], dtype=float).T
    values = basis.interpolator(u)(points)
    probes = {pr["name"]: [float(v) for v in values[:, i]] for i, pr in enumerate(case["probes"])}
    return {
        "h": h,
        "vertices": int(mesh.p.shape[1]),
        "tetrahedra": int(mesh.t.shape[1]),
        "dofs": int(basis.N),
        "free_dofs": int(len(free)),
        "load_area": float(load_area),
        "probes": probes,
        "reaction": reaction,
        "energy": energy,
        "work": work,
        "cg_iterations": iterations,
        "relative_residual": relres,
        "mesh_s": mesh_s,
        "assemble_s": assemble_s,
        "solve_s": solve_s,
        "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def prolongation(basis, mesh, free):
    """The P1 field on the mesh's vertices as a P2 field (vertex dofs taken
    as they are, each edge's midpoint dofs the mean of its two vertices'),
    restricted to the free dofs: free P2 rows x the P1 dofs 3 v + c whose
    vertex dof is free."""
    nv = mesh.p.shape[1]
    rows, cols, vals = [], [], []
    for c in range(3):
        rows.append(basis.nodal_dofs[c])
        cols.append(3 * np.arange(nv) + c)
        vals.append(np.ones(nv))
        for end in range(2):
            rows.append(basis.edge_dofs[c])
            cols.append(3 * mesh.edges[end] + c)
            vals.append(np.full(mesh.edges.shape[1], 0.5))
    import scipy.sparse as sp

    P = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(basis.N, 3 * nv)
    )
    is_free = np.zeros(basis.N, dtype=bool)
    is_free[free] = True
    free_p1 = np.flatnonzero(is_free[basis.nodal_dofs.T.reshape(-1)])
    return P[free][:, free_p1].tocsr(), free_p1


def solve_p2(A, b, prolong, vertices, tol=1e-11, maxiter=2000):
    """CG on the P2 system, preconditioned by a symmetric two-level cycle:
    a Gauss-Seidel sweep, the correction on the P1 space of the same mesh
    (its Galerkin matrix P^T A P, solved approximately by one V-cycle of
    pyamg's smoothed aggregation with the rigid-body modes), the reverse
    sweep. pyamg alone on the P2 matrix stalled (CG at 1e-8 after 300
    iterations on 8000 unknowns, or diverged): aggregation does not see the
    mid-edge unknowns' coupling; on P1 it works as it is meant to."""
    import pyamg
    import scipy.sparse.linalg as sla
    from pyamg.relaxation.relaxation import gauss_seidel

    P, free_p1 = prolong
    A1 = (P.T @ A @ P).tocsr()
    B1 = rigid_modes(vertices)[free_p1]
    ml = pyamg.smoothed_aggregation_solver(A1, B=B1, symmetry="hermitian", max_coarse=500)
    coarse = ml.aspreconditioner(cycle="V")

    def cycle(r):
        x = np.zeros_like(r)
        gauss_seidel(A, x, r, iterations=1, sweep="forward")
        x += P @ coarse.matvec(P.T @ (r - A @ x))
        gauss_seidel(A, x, r, iterations=1, sweep="backward")
        return x

    M = sla.LinearOperator(A.shape, matvec=cycle, dtype=float)
    count = [0]

    def step(_):
        count[0] += 1

    x, info = sla.cg(A, b, rtol=tol, atol=0.0, maxiter=maxiter, M=M, callback=step)
    relres = float(np.linalg.norm(b - A @ x) / np.linalg.norm(b))
    return x, count[0], relres


def _area_form():
    from skfem import Functional

    return Functional(lambda w: 1.0 + 0.0 * w.x[0])


def _node_locations(basis):
    """The location of each dof's node, 3 x (ndofs / 3): a vector basis
    numbers the three components of a node's dofs together (x, y, z), dof
    3 i + c being component c (asserted on the boundary's dofs)."""
    locs = basis.doflocs
    assert np.allclose(locs[:, 0::3], locs[:, 1::3]) and np.allclose(locs[:, 0::3], locs[:, 2::3])
    boundary = basis.get_dofs()
    for c, name in enumerate(["u^1", "u^2", "u^3"]):
        assert np.all(boundary.all(name) % 3 == c), name
    return locs[:, 0::3]


def compared(level):
    """The quantities the study converges: energy, and each probe component
    larger than 1% of that probe's displacement magnitude."""
    out = {"energy": level["energy"]}
    for name, u in level["probes"].items():
        m = max(abs(c) for c in u)
        for axis, c in zip("xyz", u):
            if abs(c) > 0.01 * m:
                out[f"{name}.u{axis}"] = c
    return out


def remaining(history):
    """The estimated error of the last level per compared quantity: with
    three levels whose changes shrink by a steady ratio r < 1 (a geometric
    sequence, as a fixed convergence rate gives on meshes refined by a fixed
    factor), the Richardson estimate |d| r / (1 - r) of the changes still to
    come; otherwise the last change |d| itself. Relative to the last value."""
    if len(history) < 2:
        return None
    q1, q2 = compared(history[-2]), compared(history[-1])
    q0 = compared(history[-3]) if len(history) >= 3 else {}
    out = {}
    for q in q2:
        if q not in q1:
            continue
        d2 = q2[q] - q1[q]
        est = abs(d2)
        if q in q0:
            d1 = q1[q] - q0[q]
            if d1 != 0 and 0 < d2 / d1 < 1:
                r = d2 / d1
                est = max(est, abs(d2) * r / (1 - r))
        out[q] = est / abs(q2[q])
    return out


def study(case, material, tol, levels, start, h0=0.5):
    """Refine until every compared quantity's estimated remaining error
    (`remaining`: the Richardson estimate where three levels converge
    steadily, else the last change, whichever is larger) is below tol."""
    history = []
    for k in range(start, start + levels):
        h = h0 / 2 ** (k / 2)
        level = solve_level(case, material, h)
        level["level"] = k
        history.append(level)
        if len(history) > 1:
            a, b = compared(history[-2]), compared(history[-1])
            level["change"] = {q: abs(b[q] - a[q]) / abs(b[q]) for q in b if q in a}
            level["remaining"] = remaining(history)
        print(json.dumps(level), file=sys.stderr, flush=True)
        if len(history) >= 3 and max(level["remaining"].values()) < tol:
            break
    last = history[-1]
    converged = len(history) >= 3 and max(last["remaining"].values()) < tol
    return {
        "case": case["name"],
        "element": "ElementTetP2 (quadratic tetrahedra), scikit-fem",
        "tolerance": tol,
        "converged": converged,
        "levels": history,
        "answer": {k: last[k] for k in ["probes", "reaction", "energy", "work", "dofs", "tetrahedra", "h"]},
        "change": last.get("change", {}),
        "remaining": last.get("remaining", {}),
    }


def key(cases_path):
    import hashlib
    import os

    here = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256()
    for path in [__file__, cases_path, os.path.join(here, "requirements.txt"), os.path.join(here, "constraints.txt")]:
        with open(path, "rb") as f:
            h.update(f.read())
    return h.hexdigest()


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("stl")
    s.add_argument("cases")
    s.add_argument("outdir")
    v = sub.add_parser("solve")
    v.add_argument("cases")
    v.add_argument("name")
    v.add_argument("--tol", type=float, default=1e-3)
    v.add_argument("--levels", type=int, default=8)
    v.add_argument("--start", type=int, default=0)
    k = sub.add_parser("key")
    k.add_argument("cases")
    args = ap.parse_args()
    if args.cmd == "key":
        print(key(args.cases))
        return
    material, cases = load_cases(args.cases)
    if args.cmd == "stl":
        for name, case in cases.items():
            n = write_stl(case, f"{args.outdir}/{name}.stl")
            print(f"{args.outdir}/{name}.stl: {n} triangles", file=sys.stderr)
        return
    import gmsh
    import numpy
    import scipy
    import skfem
    import pyamg

    t = time.perf_counter()
    out = study(cases[args.name], material, args.tol, args.levels, args.start)
    out["seconds"] = time.perf_counter() - t
    out["key"] = key(args.cases)
    out["versions"] = {
        "python": sys.version.split()[0],
        "scikit-fem": skfem.__version__ if hasattr(skfem, "__version__") else "?",
        "gmsh": gmsh.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "pyamg": pyamg.__version__,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
