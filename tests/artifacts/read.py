#!/usr/bin/env python3
"""Reads msm's artifact files with third-party readers and cross-checks them.

Usage: python read.py DIR [DIR...]   (tests/artifacts/run installs the readers)

Each DIR holds `result.json` (the job result `msm run JOB --out DIR` prints)
and the files its `artifacts` list names. Every listed file is read by the
readers a user would open it with (numpy, meshio, VTK, the LAMMPS Python
module) and compared with the job result and with the scene's other files; see
README.md beside this file for the list of checks. One line per file, then
`ok N files`; on any failure the differences are printed and the exit status
is 1.
"""

import csv
import ctypes
import gzip
import json
import os
import re
import shutil
import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np

# Relative tolerance of the float comparisons between two readers of the same
# numbers, or between a file's numbers and ours recomputed from the npz.
REL = 1e-9
# The bond energy LAMMPS sums against ours (the brief's 1e-8).
ENERGY_REL = 1e-8

TEXT = "text/plain; charset=utf-8"
# format -> (file name suffix after "scene-N", content type)
FORMATS = {
    "npz": (".npz", "application/zip"),
    "vtu": (".vtu", "application/octet-stream"),
    "vtp": (".vtp", "application/octet-stream"),
    "vtk": (".vtk", TEXT),
    "json": (".json", "application/json"),
    "lammps": (".lammps", TEXT),
    "lammps.gz": (".lammps.gz", "application/gzip"),
    "view": (".view", "application/vnd.msm.view"),
}
# summary files: suffix -> content types accepted
SUMMARY = {
    "-profile.csv": ("text/csv; charset=utf-8", "text/csv"),
    "-broken.csv": ("text/csv; charset=utf-8", "text/csv"),
    "-top.svg": ("image/svg+xml",),
}
PROFILE_HEADERS = {
    "cantilever": ["x", "deflection", "euler_bernoulli", "timoshenko"],
    "drying": ["step", "broken", "relaxations", "iterations", "solver_seconds"],
    "point_force": ["r", "strain_xy", "kelvin_strain_xy", "stress_xy", "kelvin_stress_xy"],
}
# where the result holds the profile's rows itself (a list of objects keyed
# by the CSV's columns)
PROFILE_IN_RESULT = {"cantilever": "profile", "drying": "log"}
BROKEN_HEADER = ["spring", "i", "j", "step", "load", "time", "strain", "threshold", "avalanche"]
NPZ_ARRAYS = {
    # name: (dtype kind check, shape from (n, m, d))
    "positions": (np.float64, lambda n, m, d: (n, d)),
    "displacements": (np.float64, lambda n, m, d: (n, d)),
    "springs": (np.uint32, lambda n, m, d: (m, 2)),
    "spring_constants": (np.float64, lambda n, m, d: (m,)),
    "rest_lengths": (np.float64, lambda n, m, d: (m,)),
    "constraints": (np.bool_, lambda n, m, d: (n, d)),
    "removed": (np.bool_, lambda n, m, d: (m,)),
    "masses": (np.float64, lambda n, m, d: (n,)),
}
# with angular springs (2D Kirkwood lattices); p = the result's angular_springs
NPZ_ANGLE_ARRAYS = {
    "angles": (np.uint32, lambda p: (p, 3)),
    "angle_constants": (np.float64, lambda p: (p,)),
    "rest_angles": (np.float64, lambda p: (p,)),
}
VTK_LINE = 3


class Fail(Exception):
    """A check failed; the message says what differs."""


def need(cond, msg):
    if not cond:
        raise Fail(msg)


def pad3(a):
    out = np.zeros((a.shape[0], 3), dtype=a.dtype)
    out[:, : a.shape[1]] = a
    return out


def close(what, got, want, rel=REL):
    """got == want within rel of want's largest magnitude (the arrays hold
    values of one kind, so the scale of the array is the natural one)."""
    got = np.asarray(got, dtype=float)
    want = np.asarray(want, dtype=float)
    need(got.shape == want.shape, f"{what}: shape {got.shape}, expected {want.shape}")
    if got.size == 0:
        return
    need(np.all(np.isfinite(got)), f"{what}: not finite at {np.argwhere(~np.isfinite(got))[:3].tolist()}")
    scale = max(float(np.abs(want).max()), np.finfo(float).tiny)
    err = np.abs(got - want)
    worst = np.unravel_index(int(err.argmax()), err.shape)
    need(
        err[worst] <= rel * scale,
        f"{what}: differs by {err[worst]:.3e} (> {rel:g} x {scale:.3e}) at {[int(i) for i in worst]}: "
        f"{got[worst].item()!r} vs {want[worst].item()!r}",
    )


def equal(what, got, want):
    got, want = np.asarray(got), np.asarray(want)
    need(got.shape == want.shape, f"{what}: shape {got.shape}, expected {want.shape}")
    diff = np.argwhere(got != want)
    if len(diff):
        at = tuple(diff[0])
        raise Fail(
            f"{what}: {len(diff)} entries differ, first at {diff[0].tolist()}: "
            f"{got[at].item()!r} vs {want[at].item()!r}"
        )


class Scene:
    """What the scene's files say, as one set of arrays: the reference the
    other files are compared with (from the npz, else the json)."""

    def __init__(self, source, positions, displacements, springs, k, rest, constraints, removed, angles=None):
        # angles: None, or (vertex-a-b ids (p, 3), beta (p,), rest angle (p,))
        self.angles = angles
        self.source = source
        self.positions = positions
        self.displacements = displacements
        self.springs = springs.astype(np.int64)
        self.k = k
        self.rest = rest
        self.constraints = constraints
        self.removed = removed

    def deformed(self):
        return pad3(self.positions + self.displacements)

    def kept(self):
        return np.nonzero(~self.removed)[0]

    def lengths(self, idx=None):
        x = self.deformed()
        s = self.springs if idx is None else self.springs[idx]
        return np.linalg.norm(x[s[:, 1]] - x[s[:, 0]], axis=1)

    def forces(self, idx):
        return self.k[idx] * (self.lengths(idx) - self.rest[idx])

    def strains(self, idx):
        return self.lengths(idx) / self.rest[idx] - 1.0

    def angle_energy(self):
        """Sum of (beta/2)(theta - rest)^2 over the angles at the deformed
        positions, theta the counter-clockwise angle from the bond to a to the
        bond to b at the vertex."""
        ids, beta, rest = self.angles
        x = self.deformed()
        ra = x[ids[:, 1]] - x[ids[:, 0]]
        rb = x[ids[:, 2]] - x[ids[:, 0]]
        theta = np.arctan2(ra[:, 0] * rb[:, 1] - ra[:, 1] * rb[:, 0], (ra * rb).sum(axis=1))
        return float((0.5 * beta * (theta - rest) ** 2).sum())

    def compare(self, what, other):
        """Every array of two references equal (float round trip)."""
        for name in ("positions", "displacements", "springs", "k", "rest", "constraints", "removed"):
            equal(f"{what} {name} vs {self.source}", getattr(other, name), getattr(self, name))
        need((self.angles is None) == (other.angles is None), f"{what}: angles in one of {self.source} and {other.source} only")
        if self.angles is not None:
            for i, name in enumerate(("angles", "angle constants", "rest angles")):
                equal(f"{what} {name} vs {self.source}", other.angles[i], self.angles[i])


def check_springs(what, springs, n, rest=None):
    if springs.size:
        need(springs.min() >= 0 and springs.max() < n, f"{what}: node ids outside 0..{n - 1}")
        need(np.all(springs[:, 0] != springs[:, 1]), f"{what}: a spring joins a node to itself")
    if rest is not None:
        need(np.all(rest > 0), f"{what}: a rest length is not positive")


# --- npz ---------------------------------------------------------------------


def read_npz(path, n, m, d, p=0):
    need(zipfile.is_zipfile(path), "not a zip file")
    with np.load(path, allow_pickle=False) as z:
        names = set(z.files)
        want = set(NPZ_ARRAYS) | (set(NPZ_ANGLE_ARRAYS) if p else set())
        need(names == want, f"arrays {sorted(names)}, expected {sorted(want)}")
        a = {}
        for name, (dtype, shape) in NPZ_ARRAYS.items():
            v = z[name]
            need(v.dtype == dtype, f"{name}: dtype {v.dtype}, expected {np.dtype(dtype)}")
            need(v.shape == shape(n, m, d), f"{name}: shape {v.shape}, expected {shape(n, m, d)}")
            a[name] = v
        angles = None
        if p:
            for name, (dtype, shape) in NPZ_ANGLE_ARRAYS.items():
                v = z[name]
                need(v.dtype == dtype, f"{name}: dtype {v.dtype}, expected {np.dtype(dtype)}")
                need(v.shape == shape(p), f"{name}: shape {v.shape}, expected {shape(p)}")
                a[name] = v
            ids = a["angles"].astype(np.int64)
            need(ids.min() >= 0 and ids.max() < n, "angles: node ids outside the network")
            angles = (ids, a["angle_constants"], a["rest_angles"])
    for name in ("positions", "displacements", "spring_constants", "rest_lengths"):
        need(np.all(np.isfinite(a[name])), f"{name}: not finite")
    check_springs("springs", a["springs"].astype(np.int64), n, a["rest_lengths"])
    s = Scene(
        "npz",
        a["positions"],
        a["displacements"],
        a["springs"],
        a["spring_constants"],
        a["rest_lengths"],
        a["constraints"],
        a["removed"],
        angles,
    )
    return s, f"{n} nodes, {m} springs, {p} angles, {int(s.removed.sum())} removed (numpy)"


# --- json --------------------------------------------------------------------


def read_json(path, n, m, d, p=0):
    with open(path, encoding="utf-8") as f:
        j = json.load(f)
    angles = None
    need(("angles" in j) == (p > 0), f"angles {'missing' if p else 'present'}: the result has {p} angular springs")
    if p:
        an = j["angles"]
        need(an.get("columns") == ["center", "a", "b", "beta", "rest_angle"], f"angles.columns {an.get('columns')!r}")
        rows = an["rows"]
        need(len(rows) == p, f"{len(rows)} angle rows, expected {p}")
        ids = np.array([r[:3] for r in rows], dtype=np.int64).reshape(-1, 3)
        need(ids.min() >= 0 and ids.max() < n, "angles: node ids outside the network")
        angles = (ids, np.array([r[3] for r in rows], dtype=float), np.array([r[4] for r in rows], dtype=float))
    need(j.get("dimension") == d, f"dimension {j.get('dimension')!r}, expected {d}")

    def coords(key):
        v = np.array(j[key], dtype=float)
        need(
            v.ndim == 2 and v.shape[0] == n and v.shape[1] in (d, 3),
            f"{key}: shape {v.shape}, expected ({n}, {d}) or ({n}, 3)",
        )
        if v.shape[1] > d:
            need(np.all(v[:, d:] == 0), f"{key}: a 2D network with non-zero z")
        return v[:, :d]

    pos, disp = coords("positions"), coords("displacements")
    sp = j["springs"]
    need(sp.get("columns") == ["i", "j", "k", "rest_length"], f"springs.columns {sp.get('columns')!r}")
    rows = sp["rows"]
    need(len(rows) == m, f"{len(rows)} spring rows, expected {m}")
    need(all(len(r) == 4 for r in rows), "a spring row without 4 entries")
    need(all(isinstance(r[0], int) and isinstance(r[1], int) for r in rows), "a spring row with a non-integer node id")
    springs = np.array([[r[0], r[1]] for r in rows], dtype=np.int64).reshape(-1, 2)
    k = np.array([r[2] for r in rows], dtype=float)
    rest = np.array([r[3] for r in rows], dtype=float)
    check_springs("springs.rows", springs, n, rest)
    con = j["constrained"]
    need(con.get("columns") == ["node", "component"], f"constrained.columns {con.get('columns')!r}")
    constraints = np.zeros((n, d), dtype=bool)
    for r in con["rows"]:
        need(len(r) == 2 and 0 <= r[0] < n and 0 <= r[1] < d, f"constrained row {r!r} out of range")
        need(not constraints[r[0], r[1]], f"constrained row {r!r} twice")
        constraints[r[0], r[1]] = True
    need("removed_springs" in j, "no removed_springs")
    removed = np.zeros(m, dtype=bool)
    for s in j["removed_springs"]:
        need(isinstance(s, int) and 0 <= s < m, f"removed_springs: {s!r} is not a spring index")
        need(not removed[s], f"removed_springs: {s} twice")
        removed[s] = True
    scene = Scene("json", pos, disp, springs, k, rest, constraints, removed, angles)
    return scene, f"{n} nodes, {m} springs, {p} angles, {int(removed.sum())} removed (json)"


# --- meshes: vtu, vtp, legacy vtk ---------------------------------------------


class Mesh:
    """A mesh file as one reader saw it."""

    def __init__(self, reader, points, lines, point_data, cell_data):
        self.reader = reader
        self.points = np.asarray(points, dtype=float)
        self.lines = np.asarray(lines, dtype=np.int64).reshape(-1, 2)
        self.point_data = point_data
        self.cell_data = cell_data


def xml_head(path, kind, meshio_reads):
    """The XML part of an appended-raw VTK file (before its binary data):
    the attributes the spec fixes, and each DataArray's type."""
    with open(path, "rb") as f:
        data = f.read()
    at = data.find(b"<AppendedData")
    need(at > 0, "no <AppendedData> section")
    tail = data[at:]
    m = re.match(rb'<AppendedData\s+encoding="([^"]*)"\s*>\s*_', tail)
    need(m is not None and m.group(1) == b"raw", "the appended data is not encoding=\"raw\" starting with '_'")
    need(
        data.rstrip().endswith(b"</AppendedData>\n</VTKFile>") or data.rstrip().endswith(b"</VTKFile>"),
        "the file does not end with </VTKFile>",
    )
    root = ET.fromstring(data[:at] + b"</VTKFile>")
    want = {
        "type": kind,
        "version": "1.0",
        "byte_order": "LittleEndian",
        "header_type": "UInt64",
        "compressor": "vtkZLibDataCompressor",
    }
    for key, value in want.items():
        need(root.get(key) == value, f"VTKFile {key}={root.get(key)!r}, expected {value!r}")
    types = {}
    for arr in root.iter("DataArray"):
        need(
            arr.get("format") == "appended",
            f"DataArray {arr.get('Name')} format={arr.get('format')!r}, expected appended",
        )
        types[arr.get("Name")] = arr.get("type")
        # meshio finds each array by the exact text offset="N" (str(N)): a
        # zero-padded or space-padded number inside the quotes is not found
        # (VTK reads it). Room reserved for a number is spaces after the quote.
        off = arr.get("offset") or ""
        need(
            not meshio_reads or off.isdigit() and off == str(int(off)),
            f"DataArray {arr.get('Name')} offset={off!r}: meshio needs the plain number "
            f"(no zeros or spaces inside the quotes; pad after the closing quote instead)",
        )
    return types


def check_xml_types(types, topology):
    want = {
        "Points": "Float64",
        "displacement": "Float64",
        "constrained": "UInt8",
        "spring": "UInt32",
        "spring_force": "Float64",
        "strain": "Float64",
    }
    if topology == "Cells":
        want["types"] = "UInt8"
    for name, t in want.items():
        need(types.get(name) == t, f"DataArray {name}: type {types.get(name)!r}, expected {t}")
    ids = {types.get("connectivity"), types.get("offsets")}
    need(
        len(ids) == 1 and ids <= {"Int32", "Int64"},
        f"connectivity/offsets types {types.get('connectivity')!r}/{types.get('offsets')!r}, expected both Int32 or both Int64",
    )
    return types["connectivity"]


class VtkErrors:
    """Collects the errors and warnings a VTK reader reports (it prints them
    and carries on; a check must fail instead)."""

    def __init__(self, obj):
        self.messages = []
        for event in ("ErrorEvent", "WarningEvent"):
            obj.AddObserver(event, self.seen)

    def seen(self, obj, event, *args):
        self.messages.append(f"{event}: {obj.GetClassName()}")

    def check(self):
        need(not self.messages, "VTK reported " + "; ".join(self.messages))


def vtk_arrays(data, dtypes):
    from vtkmodules.util.numpy_support import vtk_to_numpy

    out = {}
    for i in range(data.GetNumberOfArrays()):
        arr = data.GetAbstractArray(i)
        name = arr.GetName()
        out[name] = vtk_to_numpy(arr)
        dtypes[name] = arr.GetDataTypeAsString()
    return out


def vtk_lines(cells):
    from vtkmodules.util.numpy_support import vtk_to_numpy

    conn = vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64)
    offs = vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64)
    need(len(offs) == cells.GetNumberOfCells() + 1, "cell offsets do not match the cell count")
    need(np.all(np.diff(offs) == 2), "a cell that is not a 2-point line")
    return conn.reshape(-1, 2)


def read_vtk_module(path, kind):
    """VTK's own reader: XML UnstructuredGrid/PolyData, or legacy POLYDATA."""
    import vtk
    from vtkmodules.util.numpy_support import vtk_to_numpy

    reader = {
        "vtu": vtk.vtkXMLUnstructuredGridReader,
        "vtp": vtk.vtkXMLPolyDataReader,
        "vtk": vtk.vtkPolyDataReader,
    }[kind]()
    errors = VtkErrors(reader)
    reader.SetFileName(path)
    if kind == "vtk":
        reader.ReadAllScalarsOn()
        reader.ReadAllVectorsOn()
    reader.Update()
    errors.check()
    if kind == "vtk":
        need(reader.IsFilePolyData() == 1, "not a legacy POLYDATA file")
    out = reader.GetOutput()
    need(out.GetPoints() is not None or out.GetNumberOfPoints() == 0, "no points")
    dtypes = {}
    points = vtk_to_numpy(out.GetPoints().GetData()) if out.GetNumberOfPoints() else np.zeros((0, 3))
    dtypes["Points"] = out.GetPoints().GetData().GetDataTypeAsString() if out.GetNumberOfPoints() else "double"
    if kind == "vtu":
        types = vtk_to_numpy(out.GetCellTypes()) if out.GetNumberOfCells() else np.zeros(0)
        need(np.all(types == VTK_LINE), f"cell types {sorted(set(types.tolist()))}, expected only VTK_LINE (3)")
        lines = vtk_lines(out.GetCells())
    else:
        for name in ("Verts", "Polys", "Strips"):
            need(getattr(out, "GetNumberOf" + name)() == 0, f"has {name}: only Lines expected")
        lines = vtk_lines(out.GetLines())
    mesh = Mesh("vtk", points, lines, vtk_arrays(out.GetPointData(), dtypes), vtk_arrays(out.GetCellData(), dtypes))
    mesh.dtypes = dtypes
    return mesh


def read_meshio(path, fmt):
    """meshio's reader of the format, called directly: meshio.read() answers
    a file it cannot read with sys.exit(1), not an exception."""
    import meshio

    mesh = getattr(meshio, fmt).read(path)
    blocks = [(b.type, b.data) for b in mesh.cells]
    need(all(t == "line" for t, _ in blocks), f"meshio cell blocks {[t for t, _ in blocks]}, expected only 'line'")
    lines = np.concatenate([b for _, b in blocks]) if blocks else np.zeros((0, 2), np.int64)
    cell_data = {}
    for name, per_block in mesh.cell_data.items():
        v = np.concatenate(per_block) if per_block else np.zeros(0)
        # meshio keeps NumberOfComponents="1" as a (c, 1) column
        cell_data[name] = v.reshape(-1) if v.ndim == 2 and v.shape[1] == 1 else v
    return Mesh("meshio", mesh.points, lines, dict(mesh.point_data), cell_data)


def meshio_has_reader(fmt):
    import meshio

    return "." + fmt in meshio.extension_to_filetypes


def meshio_view(path, fmt, notes):
    """meshio's view of the file, or None where meshio has no reader for it
    (said in `notes`, printed on the file's line)."""
    import meshio

    if not meshio_has_reader(fmt):
        notes.append(f"meshio {meshio.__version__} has no .{fmt} reader")
        return None
    try:
        return read_meshio(path, fmt)
    except AssertionError as e:
        raise Fail(f"meshio cannot read it: a failed assertion in its reader ({e!r})") from e
    except meshio.ReadError as e:
        if fmt == "vtk" and "POLYDATA" in str(e):
            notes.append(f"meshio {meshio.__version__} reads no legacy POLYDATA")
            return None
        raise Fail(f"meshio cannot read it: {e}") from e


def legacy_head(path):
    with open(path, "rb") as f:
        head = [f.readline().rstrip(b"\r\n") for _ in range(4)]
    need(head[0] == b"# vtk DataFile Version 3.0", f"first line {head[0]!r}")
    need(head[2] == b"ASCII", f"third line {head[2]!r}, expected ASCII")
    need(head[3] == b"DATASET POLYDATA", f"fourth line {head[3]!r}, expected DATASET POLYDATA")


def check_mesh(mesh, ref, n, m, d, full):
    """One reader's view of a mesh file against the reference arrays.
    `full`: the XML formats (constrained and spring arrays too)."""
    who = mesh.reader
    need(mesh.points.shape == (n, 3), f"{who}: points shape {mesh.points.shape}, expected ({n}, 3)")
    point_names = {"displacement", "constrained"} if full else {"displacement"}
    cell_names = {"spring", "spring_force", "strain"} if full else {"spring_force", "strain"}
    need(
        set(mesh.point_data) == point_names,
        f"{who}: point data {sorted(mesh.point_data)}, expected {sorted(point_names)}",
    )
    need(set(mesh.cell_data) == cell_names, f"{who}: cell data {sorted(mesh.cell_data)}, expected {sorted(cell_names)}")
    c = len(mesh.lines)
    for name, v in mesh.cell_data.items():
        need(len(v) == c, f"{who}: cell data {name} has {len(v)} values for {c} cells")
    disp = np.asarray(mesh.point_data["displacement"], dtype=float)
    need(disp.shape == (n, 3), f"{who}: displacement shape {disp.shape}, expected ({n}, 3)")
    if d == 2:
        need(np.all(mesh.points[:, 2] == 0) and np.all(disp[:, 2] == 0), f"{who}: a 2D network with non-zero z")
    if full:
        con = np.asarray(mesh.point_data["constrained"])
        need(con.shape == (n, 3), f"{who}: constrained shape {con.shape}, expected ({n}, 3)")
        need(set(np.unique(con).tolist()) <= {0, 1}, f"{who}: constrained holds values other than 0 and 1")
    if ref is None:
        return c
    kept = ref.kept()
    need(c == len(kept), f"{who}: {c} cells, expected {len(kept)} (= {m} springs - {m - len(kept)} removed)")
    equal(f"{who}: cells vs {ref.source} springs[~removed]", mesh.lines, ref.springs[kept])
    close(f"{who}: points vs {ref.source} positions + displacements", mesh.points, ref.deformed())
    close(f"{who}: displacement vs {ref.source}", disp, pad3(ref.displacements))
    close(f"{who}: spring_force vs k (L - L0) from {ref.source}", mesh.cell_data["spring_force"], ref.forces(kept))
    close(f"{who}: strain vs L/L0 - 1 from {ref.source}", mesh.cell_data["strain"], ref.strains(kept))
    if full:
        equal(f"{who}: spring vs indices of the kept springs", np.asarray(mesh.cell_data["spring"], np.int64), kept)
        equal(
            f"{who}: constrained vs {ref.source} constraints",
            np.asarray(mesh.point_data["constrained"]) == 1,
            pad3(ref.constraints),
        )
    return c


def compare_meshes(a, b, name):
    """Two readers of one file agree exactly."""
    equal(f"{name}: {a.reader} vs {b.reader} cells", a.lines, b.lines)
    equal(f"{name}: {a.reader} vs {b.reader} points", a.points, b.points)
    for group in ("point_data", "cell_data"):
        ga, gb = getattr(a, group), getattr(b, group)
        need(set(ga) == set(gb), f"{name}: {a.reader} vs {b.reader} {group} names {sorted(ga)} vs {sorted(gb)}")
        for key in ga:
            equal(
                f"{name}: {a.reader} vs {b.reader} {key}",
                np.asarray(ga[key]).reshape(np.asarray(gb[key]).shape),
                gb[key],
            )


def read_mesh_file(path, fmt, ref, n, m, d):
    name = os.path.basename(path)
    meshes = []
    if fmt == "vtk":
        legacy_head(path)
        full = False
    else:
        kind = {"vtu": "UnstructuredGrid", "vtp": "PolyData"}[fmt]
        idtype = check_xml_types(xml_head(path, kind, meshio_has_reader(fmt)), "Cells" if fmt == "vtu" else "Lines")
        full = True
    notes = [] if ref is not None else ["no npz or json in this scene: only counts and readers compared"]
    view = meshio_view(path, fmt, notes)
    if view is not None:
        meshes.append(view)
    vtk_mesh = read_vtk_module(path, fmt)
    if full:
        for key, want in (
            ("Points", "double"),
            ("displacement", "double"),
            ("constrained", "unsigned char"),
            ("spring", "unsigned int"),
            ("spring_force", "double"),
            ("strain", "double"),
        ):
            need(vtk_mesh.dtypes.get(key) == want, f"vtk: {key} read as {vtk_mesh.dtypes.get(key)!r}, expected {want}")
    meshes.append(vtk_mesh)
    c = None
    for mesh in meshes:
        c = check_mesh(mesh, ref, n, m, d, full)
    for other in meshes[:-1]:
        compare_meshes(other, meshes[-1], name)
    readers = ", ".join([x.reader for x in meshes] + ([f"{idtype} ids"] if fmt != "vtk" else []) + notes)
    return meshes[-1], f"{n} points, {c} cells ({readers})"


# --- lammps ------------------------------------------------------------------


def lammps_module():
    """The LAMMPS wheel links MPICH's libmpi.so.12, which the `mpich` wheel
    installs into the venv's lib/ (not on the loader's path): load it first."""
    lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    import lammps

    return lammps


def read_lammps(path, ref, mesh, n, m, d, p=0):
    lammps = lammps_module()
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        # atom_style bond and bond_style harmonic are the MOLECULE package's
        need("MOLECULE" in lmp.installed_packages, "this LAMMPS has no MOLECULE package (atom_style bond)")
        if path.endswith(".gz"):
            # read_data pipes a .gz file through `gzip -c -d`
            need(lmp.has_gzip_support, "this LAMMPS reads no gzip-compressed files")
            need(
                shutil.which("gzip") is not None, "LAMMPS reads a .gz data file through the gzip program: none on PATH"
            )
        return lammps_checks(lammps, lmp, path, ref, mesh, n, m, d, p)
    except Exception as e:
        if isinstance(e, Fail):
            raise
        raise Fail(f"LAMMPS: {type(e).__name__}: {e}") from e
    finally:
        lmp.close()


def lammps_checks(lammps, lmp, path, ref, mesh, n, m, d, p=0):
    """`ref`: the scene's npz/json arrays, else None; then `mesh` (a mesh file
    of the scene, or None) is what the data file is compared with. `p`
    angular springs: the file is for atom_style angle, angle_style harmonic."""
    # fixed boundaries while reading: an atom outside the file's box is an
    # error ("Did not assign all atoms correctly"), not silently wrapped
    for cmd in (
        "units lj",
        f"dimension {d}",
        "boundary f f f" if d == 3 else "boundary f f p",
        "atom_style angle" if p else "atom_style bond",
        "bond_style harmonic",
        *(["angle_style harmonic"] if p else []),
        f'read_data "{path}"',
    ):
        lmp.command(cmd)
    nangles = lmp.extract_global("nangles") if p else 0
    need(nangles == p, f"LAMMPS: {nangles} angles, expected {p}")
    natoms = lmp.get_natoms()
    nbonds = lmp.extract_global("nbonds")
    need(natoms == n, f"LAMMPS: {natoms} atoms, expected {n}")
    need(nbonds == m, f"LAMMPS: {nbonds} bonds, expected {m}")
    x = np.array(lmp.gather_atoms("x", 1, 3), dtype=float).reshape(n, 3)
    if d == 2:
        need(np.all(x[:, 2] == 0), "LAMMPS: a 2D network with non-zero z")
    count, flat = lmp.gather_bonds()
    bonds = np.array(flat[: 3 * count], dtype=np.int64).reshape(count, 3)
    need(count == m, f"LAMMPS: gather_bonds gave {count} bonds, expected {m}")
    need(ref is not None or not p, f"LAMMPS: {p} angles, and no npz or json in the scene to check them against")
    if ref is None:
        if mesh is None:
            return f"{n} atoms, {m} bonds (lammps; no npz, json or mesh file in this scene to compare with)"
        return lammps_vs_mesh(lammps, lmp, x, bonds, mesh, n, d)
    close(f"LAMMPS atom positions vs {ref.source} positions", x, pad3(ref.positions))
    got = bonds[np.lexsort((bonds[:, 2], bonds[:, 1]))][:, 1:]
    want = ref.springs + 1
    want = want[np.lexsort((want[:, 1], want[:, 0]))]
    equal(f"LAMMPS bonds (atom ids) vs {ref.source} springs + 1", got, want)
    # now the deformed network: every bond's length and energy, and the total
    ebond, local, pairs = lammps_deformed(lammps, lmp, ref.deformed(), n, m, d)
    L = ref.lengths()
    energy = 0.5 * ref.k * (L - ref.rest) ** 2
    total = float(energy.sum())
    need(
        abs(ebond - total) <= ENERGY_REL * max(abs(total), np.finfo(float).tiny),
        f"LAMMPS bond energy {ebond!r} vs sum (k/2)(L - L0)^2 = {total!r} (relative {abs(ebond - total) / max(total, 1e-300):.2e})",
    )
    order = bond_order(pairs, ref.springs)
    need(np.all(order >= 0), "LAMMPS: compute property/local names a bond that is no spring")
    close("LAMMPS per-bond length vs deformed L", local[:, 0], L[order])
    close("LAMMPS per-bond energy (K = k/2, r0 = L0) vs (k/2)(L - L0)^2", local[:, 1], energy[order], ENERGY_REL)
    if p:
        need(ref.angles is not None, f"LAMMPS: {p} angles, but the {ref.source} has none")
        eangle = lmp.get_thermo("eangle")
        want = ref.angle_energy()
        need(
            abs(eangle - want) <= ENERGY_REL * max(abs(want), np.finfo(float).tiny),
            f"LAMMPS angle energy {eangle!r} vs sum (beta/2)(theta - theta0)^2 = {want!r}",
        )
        return f"{n} atoms, {m} bonds, {p} angles, bond energy {ebond:.6e}, angle energy {eangle:.6e} (lammps)"
    return f"{n} atoms, {m} bonds, bond energy {ebond:.6e} (lammps)"


def lammps_deformed(lammps, lmp, deformed, n, m, d):
    """Moves the atoms to `deformed` and runs 0 steps: the total bond energy,
    each bond's (length, energy) and its (atom1, atom2)."""
    lmp.command("change_box all boundary s s s" if d == 3 else "change_box all boundary s s p")
    lmp.scatter_atoms("x", 1, 3, (ctypes.c_double * (3 * n))(*deformed.ravel()))
    for cmd in (
        "thermo_style custom step ebond eangle",
        "thermo_modify norm no",
        "compute bl all bond/local dist engpot",
        "compute pl all property/local batom1 batom2",
        "run 0 post no",
    ):
        lmp.command(cmd)
    ebond = lmp.get_thermo("ebond")
    local = lmp.numpy.extract_compute("bl", lammps.LMP_STYLE_LOCAL, lammps.LMP_TYPE_ARRAY)
    pairs = lmp.numpy.extract_compute("pl", lammps.LMP_STYLE_LOCAL, lammps.LMP_TYPE_ARRAY)
    need(
        local is not None and len(local) == m and len(pairs) == m, "LAMMPS: compute bond/local did not give every bond"
    )
    return ebond, np.asarray(local, dtype=float), np.asarray(pairs, dtype=np.int64)


def bond_order(pairs, springs):
    """For each LAMMPS bond (1-based atom ids), the index of that spring
    (0-based node ids) in `springs`, or -1."""
    index = {(int(i), int(j)): s for s, (i, j) in enumerate(springs + 1)}
    return np.array([index.get((int(i), int(j)), index.get((int(j), int(i)), -1)) for i, j in pairs], dtype=np.int64)


def lammps_vs_mesh(lammps, lmp, x, bonds, mesh, n, d):
    """No npz or json: the data file against a mesh file of the scene. Atoms
    at the mesh's points - displacement; every kept spring a bond; moved to
    the mesh's points, each of those bonds has the mesh's length, and energy
    F (L - L0) / 2 with F the mesh's spring_force and L0 = L / (1 + strain)."""
    disp = np.asarray(mesh.point_data["displacement"], dtype=float)
    close("LAMMPS atom positions vs the mesh file's points - displacement", x, mesh.points - disp)
    have = {(int(i), int(j)) for i, j in bonds[:, 1:]}
    missing = [(int(i), int(j)) for i, j in mesh.lines + 1 if (i, j) not in have]
    need(
        not missing,
        f"LAMMPS: {len(missing)} springs of the mesh file are no bond, first {missing[0] if missing else ''}",
    )
    m = len(bonds)
    ebond, local, pairs = lammps_deformed(lammps, lmp, mesh.points, n, m, d)
    order = bond_order(pairs, mesh.lines)
    on = order >= 0
    need(int(on.sum()) == len(mesh.lines), "LAMMPS: the mesh file's springs do not each match one bond")
    idx = order[on]
    d_ = mesh.points[mesh.lines[:, 1]] - mesh.points[mesh.lines[:, 0]]
    L = np.linalg.norm(d_, axis=1)
    strain = np.asarray(mesh.cell_data["strain"], dtype=float)
    force = np.asarray(mesh.cell_data["spring_force"], dtype=float)
    energy = 0.5 * force * (L - L / (1 + strain))
    close("LAMMPS per-bond length vs the mesh file's deformed L", local[on, 0], L[idx])
    close("LAMMPS per-bond energy vs the mesh file's F (L - L0) / 2", local[on, 1], energy[idx], ENERGY_REL)
    return (
        f"{n} atoms, {m} bonds, bond energy {ebond:.6e} (lammps; no npz or json in this scene: "
        f"compared with the mesh file's {len(mesh.lines)} springs)"
    )


# --- summary files ------------------------------------------------------------


def read_csv(path, header):
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    need(rows, "empty")
    need(rows[0] == header, f"header {rows[0]!r}, expected {header!r}")
    body = rows[1:]
    for r in body:
        need(len(r) == len(header), f"row {r!r}: {len(r)} fields, expected {len(header)}")
        try:
            [float(v) for v in r]
        except ValueError as e:
            raise Fail(f"row {r!r}: {e}") from None
    return body


def read_summary(path, suffix, scene, ref):
    kind = scene.get("kind")
    if suffix == "-top.svg":
        root = ET.parse(path).getroot()
        need(root.tag in ("svg", "{http://www.w3.org/2000/svg}svg"), f"root element {root.tag!r}, not svg")
        return f"svg, {sum(1 for _ in root.iter())} elements (xml)"
    if suffix == "-profile.csv":
        need(kind in PROFILE_HEADERS, f"a profile for a {kind!r} scene (no known header)")
        header = PROFILE_HEADERS[kind]
        body = read_csv(path, header)
        need(body, "no rows")
        if kind in PROFILE_IN_RESULT:
            rows = scene.get(PROFILE_IN_RESULT[kind])
            need(isinstance(rows, list), f"the result's scene has no {PROFILE_IN_RESULT[kind]!r} list")
            need(len(body) == len(rows), f"{len(body)} rows, the result's {PROFILE_IN_RESULT[kind]} has {len(rows)}")
            for r, want in zip(body, rows):
                got = [float(v) for v in r]
                need(got == [float(want[c]) for c in header], f"row {r!r} differs from the result's {want!r}")
            return f"{len(body)} rows, equal to the result's {PROFILE_IN_RESULT[kind]} (csv)"
        # point_force: the result's samples, the xy (Voigt index 5) components
        samples = scene.get("samples")
        need(isinstance(samples, list), "the result's scene has no samples list")
        need(len(body) == len(samples), f"{len(body)} rows, the result has {len(samples)} samples")
        for r, smp in zip(body, samples):
            want = [smp["r"], smp["strain"][5], smp["kelvin_strain"][5], smp["stress"][5], smp["kelvin_stress"][5]]
            need(
                [float(v) for v in r] == [float(w) for w in want],
                f"row {r!r} differs from the result's sample {want!r}",
            )
        return f"{len(body)} rows, equal to the result's samples (xy components) (csv)"
    need(kind == "drying", f"a broken-spring list for a {kind!r} scene")
    body = read_csv(path, BROKEN_HEADER)
    need(
        len(body) == scene.get("broken_springs"), f"{len(body)} rows, broken_springs is {scene.get('broken_springs')!r}"
    )
    # the list is in this file only; the result has the counts per step
    steps = scene.get("steps")
    loads = []
    for r in body:
        step, load, time, avalanche = int(r[3]), float(r[4]), float(r[5]), r[8]
        need(step - 1 <= load <= step, f"row {r!r}: load {load} outside its step {step}")
        need(abs(time - load / steps) <= 1e-12, f"row {r!r}: time is not load / steps")
        need(avalanche in ("0", "1"), f"row {r!r}: avalanche is not 0 or 1")
        need(float(r[6]) >= float(r[7]) * (1 - 1e-9), f"row {r!r}: broke below its threshold")
        loads.append(load)
    need(loads == sorted(loads), "the breaks are not in order of load")
    for entry in scene.get("log", []):
        upto = sum(1 for r in body if int(r[3]) <= entry["step"])
        need(upto == entry["broken"], f"{upto} rows up to step {entry['step']}, the result's log has {entry['broken']}")
    springs = [int(r[0]) for r in body]
    if ref is not None:
        need(all(ref.removed[s] for s in springs), f"a broken spring that the {ref.source} does not mark removed")
        need(
            all((ref.springs[s_] == [int(r[1]), int(r[2])]).all() for s_, r in zip(springs, body)),
            f"a row whose i, j are not the {ref.source}'s spring's nodes",
        )
    return f"{len(body)} broken springs, in order, matching the result's per-step counts (csv)"


# --- physics -----------------------------------------------------------------


def crossing_springs(c, lines):
    """The springs crossing a plane normal to the axis between two layers of
    nodes next to the middle (a plane through a layer would make the count
    depend on rounding). c: the nodes' undeformed coordinate along the axis."""
    mid = 0.5 * (c.min() + c.max())
    levels = np.unique(c)
    below, above = levels[levels <= mid], levels[levels > mid]
    need(len(below) and len(above), "uniaxial: the network has a single layer along the axis")
    plane = 0.5 * (below.max() + above.min())
    crossing = (c[lines[:, 0]] < plane) != (c[lines[:, 1]] < plane)
    need(crossing.any(), "uniaxial: no spring crosses the mid-plane")
    return crossing


def uniaxial_balance(scene, ref, mesh_view):
    """The axial force the springs crossing the mid-plane carry equals the
    reaction force, in two forms:
    - linear (the scene is linear elasticity): k e0.(u_j - u_i) along the
      undeformed unit direction e0: exact up to the solve's residual, so to
      REL or the result's solver.relative_residual, whichever is larger (the
      free nodes between the plane and a grip are out of balance by the
      residual; measured 0.02 to 0.05 x relative_residual with cg);
    - the spec's: the files' spring_force k (L - L0) along the deformed unit
      direction. That differs from the linear force by terms of first order
      in the strain (rotation of the springs, their transverse stretch), so
      it is checked to 2 |imposed_strain| (measured: 0.3 to 0.9 |strain|)."""
    need(
        scene.get("axis") in ("x", "y", "z"),
        f"uniaxial: the result's scene has axis {scene.get('axis')!r}, not x, y or z",
    )
    for key in ("reaction_force", "imposed_strain"):
        need(
            isinstance(scene.get(key), (int, float)) and scene[key] != 0,
            f"uniaxial: the result's {key} is {scene.get(key)!r}",
        )
    axis = "xyz".index(scene["axis"])
    want = float(scene["reaction_force"])
    out = []
    if ref is not None:
        kept = ref.kept()
        lines = ref.springs[kept]
        x0 = pad3(ref.positions)
        crossing = crossing_springs(x0[:, axis], lines)
        a, b = lines[crossing, 0], lines[crossing, 1]
        d0 = x0[b] - x0[a]
        e0 = d0 / np.linalg.norm(d0, axis=1)[:, None]
        du = pad3(ref.displacements)[b] - pad3(ref.displacements)[a]
        linear = float((ref.k[kept][crossing] * np.einsum("ij,ij->i", e0, du) * np.abs(e0[:, axis])).sum())
        rel = abs(linear - want) / abs(want)
        residual = (scene.get("solver") or {}).get("relative_residual")
        tol = max(REL, float(residual)) if isinstance(residual, (int, float)) else REL
        need(
            rel <= tol,
            f"uniaxial: the {int(crossing.sum())} springs crossing the mid-plane carry {linear!r} "
            f"(linear forces), reaction_force is {want!r} (relative {rel:.2e} > {tol:.1e}, "
            f"the larger of {REL:g} and the solver's relative_residual {residual!r})",
        )
        out.append(f"linear {linear:.12g} (relative {rel:.1e} <= {tol:.1e})")
    else:
        out.append("linear: not checked (no npz or json: no spring constants)")
    if mesh_view is not None:
        x, lines = mesh_view.points, mesh_view.lines
        force = np.asarray(mesh_view.cell_data["spring_force"], dtype=float)
        source = "the mesh file's spring_force"
    else:
        x, lines = ref.deformed(), ref.springs[ref.kept()]
        force = ref.forces(ref.kept())
        source = "k (L - L0)"
    if ref is not None:
        undeformed = pad3(ref.positions)
    else:
        undeformed = x - np.asarray(mesh_view.point_data["displacement"], dtype=float)
    crossing = crossing_springs(undeformed[:, axis], lines)
    a, b = lines[crossing, 0], lines[crossing, 1]
    d = x[b] - x[a]
    total = float((force[crossing] * np.abs(d[:, axis]) / np.linalg.norm(d, axis=1)).sum())
    rel = abs(total - want) / abs(want)
    tol = 2 * abs(float(scene["imposed_strain"]))
    need(
        rel <= tol,
        f"uniaxial: {source} of the {int(crossing.sum())} springs crossing the mid-plane, along their "
        f"deformed direction, sums to {total!r}; reaction_force is {want!r} (relative {rel:.2e} > 2 |strain| = {tol:g})",
    )
    out.append(f"deformed {total:.12g} (relative {rel:.1e} <= 2 |strain|)")
    return (
        f"physics: the {int(crossing.sum())} springs across the mid-plane carry reaction_force {want:.12g}: "
        + "; ".join(out)
    )


# --- one directory --------------------------------------------------------------


def expected_entry(e, scenes):
    """Check one `artifacts` entry's fields; returns (format, summary suffix)."""
    for key in ("scene", "name", "format", "bytes", "content_type"):
        need(key in e, f"the artifacts entry has no {key!r}: {e!r}")
    N, name, fmt = e["scene"], e["name"], e["format"]
    need(isinstance(N, int) and 0 <= N < len(scenes), f"scene {N!r} is not a scene index")
    if fmt == "summary":
        for suffix, types in SUMMARY.items():
            if name == f"scene-{N}{suffix}":
                need(e["content_type"] in types, f"content_type {e['content_type']!r}, expected {types[0]!r}")
                return fmt, suffix
        raise Fail(f"a summary file must be scene-{N}{{{','.join(SUMMARY)}}}")
    need(fmt in FORMATS, f"unknown format {fmt!r}")
    suffix, ctype = FORMATS[fmt]
    need(name == f"scene-{N}{suffix}", f"format {fmt} is scene-{N}{suffix}")
    need(e["content_type"] == ctype, f"content_type {e['content_type']!r}, expected {ctype!r}")
    return fmt, None


ORDER = ["npz", "json", "vtu", "vtp", "vtk", "lammps", "lammps.gz", "view", "summary"]

# f32 against the f64 reference
F32_REL = 1e-6


def read_view(path, ref, n, m, d):
    """The dashboard's 3D view (api/artifacts.md, "view"): the magic, the
    JSON header, the arrays at their offsets; checked against the reference
    arrays in f32 precision."""
    with open(path, "rb") as f:
        data = f.read()
    need(data[:8] == b"MSMVIEW1", "no MSMVIEW1 magic")
    length = int(np.frombuffer(data[8:12], dtype="<u4")[0])
    need((12 + length) % 4 == 0, "the arrays do not start at a multiple of 4")
    header = json.loads(data[12 : 12 + length].decode("utf-8"))
    body = data[12 + length :]
    need(header["subset"] == "all", f"subset {header['subset']!r} of a small network")
    need((header["nodes"], header["springs"]) == (n, m), f"{header['nodes']} nodes, {header['springs']} springs")
    arrays = {}
    for a in header["arrays"]:
        dtype = "<f4" if a["type"] == "f32" else "<u4"
        count = a["count"] * a["components"]
        need(a["offset"] % 4 == 0 and a["offset"] + 4 * count <= len(body), f"array {a['name']} out of the file")
        arr = np.frombuffer(body, dtype=dtype, count=count, offset=a["offset"])
        arrays[a["name"]] = arr.reshape(a["count"], a["components"]) if a["components"] > 1 else arr
    what = f"{n} nodes, {m} springs, fields {', '.join(f['name'] for f in header['fields'])}"
    for f in header["fields"]:
        need(f["lo"] <= f["min"] and f["hi"] >= f["max"], f"field {f['name']}: the bar does not cover it")
        need(f["unit"], f"field {f['name']} has no unit")
    if ref is None:
        return what
    close("positions vs the " + ref.source, arrays["positions"], pad3(ref.positions), F32_REL)
    equal("springs vs the " + ref.source, arrays["springs"].astype(np.int64), ref.springs)
    close("displacement vs the " + ref.source, arrays["displacement"], pad3(ref.displacements), F32_REL)
    if "strain" in arrays:
        idx = ref.kept()
        close("strain vs the " + ref.source, arrays["strain"][idx], ref.strains(idx), F32_REL)
        close("force vs the " + ref.source, arrays["force"][idx], ref.forces(idx), F32_REL)
    if "broken_step" in arrays:
        equal("broken or detached vs removed in the " + ref.source, arrays["broken_step"] != 0, ref.removed)
    return what + f", equal to the {ref.source} in f32"


def check_dir(root, say):
    """Check one directory; returns (files checked, failures)."""
    with open(os.path.join(root, "result.json"), encoding="utf-8") as f:
        result = json.load(f)
    if "error" in result:
        say(f"FAILED {root}/result.json: the job failed: {result['error']!r}")
        return 0, 1
    net, scenes = result["network"], result["scenes"]
    n, m, d = net["nodes"], net["springs"], net["dimension"]
    p = net.get("angular_springs", 0)
    arts = result.get("artifacts")
    if not isinstance(arts, list):
        say(f"FAILED {root}/result.json: no artifacts list")
        return 0, 1
    checked = failures = 0

    def fail(name, msg):
        nonlocal failures
        failures += 1
        if len(msg) > 600:
            msg = msg[:600] + " ..."
        say(f"FAILED {name}: {msg}")

    if not arts:
        say("(the result lists no artifact files)")
    names = [e.get("name") for e in arts]
    for dup in sorted({x for x in names if names.count(x) > 1}, key=str):
        fail(dup, "listed more than once")
    listed = set(names)
    for f in sorted(os.listdir(root)):
        if f != "result.json" and f not in listed:
            fail(f, "in the directory but not in the result's artifacts")

    # per scene: the entries in ORDER, so the npz/json reference comes first
    by_scene = {}
    for e in arts:
        try:
            fmt, suffix = expected_entry(e, scenes)
        except Fail as x:
            fail(e.get("name", "?"), str(x))
            continue
        by_scene.setdefault(e["scene"], []).append((ORDER.index(fmt), e, fmt, suffix))
    for N in sorted(by_scene):
        scene = scenes[N]
        ref = None
        mesh_view = None  # the scene's first mesh file, as VTK read it
        lammps_text = {}
        for _, e, fmt, suffix in sorted(by_scene[N], key=lambda t: (t[0], t[1]["name"])):
            name = e["name"]
            path = os.path.join(root, name)
            checked += 1
            try:
                need(os.path.isfile(path), "listed, but no such file")
                size = os.path.getsize(path)
                need(size == e["bytes"], f"{size} bytes, the result says {e['bytes']}")
                if fmt in ("npz", "json"):
                    s, what = (read_npz if fmt == "npz" else read_json)(path, n, m, d, p)
                    if ref is None:
                        ref = s
                    else:
                        ref.compare(fmt, s)
                        what += f", equal to the {ref.source}"
                    removed = int(s.removed.sum())
                    if scene.get("kind") == "drying":
                        need(
                            removed >= scene["broken_springs"],
                            f"{removed} removed springs, fewer than broken_springs {scene['broken_springs']}",
                        )
                        # the broken springs are listed in the scene's CSV (when written)
                        listed = os.path.join(root, f"scene-{N}-broken.csv")
                        if os.path.exists(listed):
                            springs = [int(r[0]) for r in read_csv(listed, BROKEN_HEADER)]
                            missing = [sp for sp in springs if not s.removed[sp]]
                            need(not missing, f"broken springs {missing[:5]} not marked removed")
                    else:
                        need(removed == 0, f"{removed} removed springs in a {scene.get('kind')!r} scene")
                elif fmt in ("vtu", "vtp", "vtk"):
                    mesh, what = read_mesh_file(path, fmt, ref, n, m, d)
                    if mesh_view is None:
                        mesh_view = mesh
                    elif ref is None:  # no reference: the mesh files agree with each other
                        equal("cells vs the scene's first mesh file", mesh.lines, mesh_view.lines)
                        close("points vs the scene's first mesh file", mesh.points, mesh_view.points)
                        for key in ("spring_force", "strain"):
                            close(
                                f"{key} vs the scene's first mesh file", mesh.cell_data[key], mesh_view.cell_data[key]
                            )
                elif fmt == "view":
                    what = read_view(path, ref, n, m, d)
                elif fmt in ("lammps", "lammps.gz"):
                    if fmt == "lammps.gz":
                        with open(path, "rb") as f:
                            need(f.read(2) == b"\x1f\x8b", "not gzip data")
                        with gzip.open(path, "rb") as f:
                            lammps_text[fmt] = f.read()
                    else:
                        with open(path, "rb") as f:
                            lammps_text[fmt] = f.read()
                    what = read_lammps(path, ref, mesh_view, n, m, d, p)
                    if len(lammps_text) == 2:
                        need(
                            lammps_text["lammps"] == lammps_text["lammps.gz"],
                            "its gunzipped text differs from the scene's .lammps file",
                        )
                        what += ", gunzips to the .lammps file"
                else:
                    what = read_summary(path, suffix, scene, ref)
                say(f"ok {name}: {what}")
            except Fail as x:
                fail(name, str(x))
            except Exception as x:  # a reader's own error: the file is not what it claims
                fail(name, f"{type(x).__name__}: {x}")
        if scene.get("kind") == "uniaxial":
            try:
                if ref is not None or mesh_view is not None:
                    line = uniaxial_balance(scene, ref, mesh_view)
                else:
                    line = "physics: not checked (no npz, json or mesh file for this scene)"
                say(f"ok scene {N} {line}")
            except Fail as x:
                fail(f"scene {N}", str(x))
            except Exception as x:
                fail(f"scene {N}", f"uniaxial check: {type(x).__name__}: {x}")
    return checked, failures


def main(argv):
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    files = failures = 0
    for root in argv:
        print(f"== {root}")
        try:
            c, f = check_dir(root, print)
        except (OSError, ValueError, KeyError) as e:
            print(f"FAILED {root}: {type(e).__name__}: {e}")
            c, f = 0, 1
        files += c
        failures += f
    if failures:
        print(f"FAILED: {failures} failure(s) in {files} files")
        return 1
    if files == 0:
        print("FAILED: no artifact files listed")
        return 1
    print(f"ok {files} files")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
