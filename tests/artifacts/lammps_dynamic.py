"""Runs a `dynamic` scene's LAMMPS deck (scene-N.in, beside its data files)
in LAMMPS' own Python module, and compares the end state LAMMPS writes
(scene-N-end.dump) with msm's (scene-N.npz: positions + displacements).

Usage: python lammps_dynamic.py DIR SCENE [--compare-only]
(--compare-only: LAMMPS has run the deck already)
Prints one JSON line: {"nodes", "steps_per_second", "max_position_error",
"max_displacement", "relative_error", "max_velocity_error"}; exits 1 when the
deck does not run.
"""

import ctypes
import json
import os
import sys
import time

import numpy as np


def lammps_module():
    # the LAMMPS wheel links MPICH's libmpi.so.12 from the venv's lib/
    lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    import lammps

    return lammps


def read_dump(path):
    with open(path) as f:
        lines = f.read().split("\n")
    i = lines.index("ITEM: NUMBER OF ATOMS")
    n = int(lines[i + 1])
    j = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[j].split()[2:]
    rows = np.array([[float(x) for x in l.split()] for l in lines[j + 1 : j + 1 + n]])
    rows = rows[np.argsort(rows[:, cols.index("id")])]
    return {c: rows[:, k] for k, c in enumerate(cols)}


def main():
    d, scene = sys.argv[1], int(sys.argv[2])
    os.chdir(d)
    steps, seconds = None, None
    if "--compare-only" not in sys.argv:
        lammps = lammps_module()
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        t = time.perf_counter()
        lmp.file(f"scene-{scene}.in")
        seconds = time.perf_counter() - t
        steps = lmp.extract_global("ntimestep")
        lmp.close()
    end = read_dump(f"scene-{scene}-end.dump")
    z = np.load(f"scene-{scene}.npz")
    pos, u = z["positions"], z["displacements"]
    dim = pos.shape[1]
    x = np.stack([end[c] for c in "xyz"[:dim]], axis=1)
    err = np.abs(x - (pos + u)).max()
    scale = np.abs(u).max()
    out = {
        "nodes": int(pos.shape[0]),
        "steps": steps,
        "steps_per_second": steps / seconds if steps else None,
        "max_position_error": float(err),
        "max_displacement": float(scale),
        "relative_error": float(err / scale),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
