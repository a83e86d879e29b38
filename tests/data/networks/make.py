"""Writes the given-network fixtures of tests/mesh_files.rs with other tools
(the files are committed; rerun to remake them):

- gmsh 4.15 (`pip install gmsh`): box.msh (MSH 4.1 ASCII) and box-binary.msh
  (MSH 4.1 binary) of one tet mesh of the box [0,3]x[0,1]x[0,1], every
  element saved (points, lines, triangles and tetrahedra);
- meshio 5.3 (`pip install meshio`): box-meshio.vtu (its default: binary,
  zlib) and box.node + box.ele (TetGen) of the same tetrahedra;
- VTK 9 (`pip install vtk`): box-vtk.vtu (vtkXMLUnstructuredGridWriter's
  defaults: appended, base64, zlib off) of the same tetrahedra;
- LAMMPS (`pip install lammps[mpi]`): lattice.data, write_data of a simple
  cubic lattice of 4 x 3 x 3 atoms bonded to their nearest neighbours (type
  1) and their face-diagonal ones (type 2), with harmonic bonds, masses and
  velocities.

Run in a venv holding all four: `python make.py` in this directory.
"""
import gmsh
import meshio
import numpy as np

gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
gmsh.model.add("box")
gmsh.model.occ.addBox(0, 0, 0, 3, 1, 1)
gmsh.model.occ.synchronize()
gmsh.option.setNumber("Mesh.MeshSizeMax", 0.4)
gmsh.option.setNumber("Mesh.RandomSeed", 1)
gmsh.model.mesh.generate(3)
gmsh.option.setNumber("Mesh.SaveAll", 1)
gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
gmsh.option.setNumber("Mesh.Binary", 0)
gmsh.write("box.msh")
gmsh.option.setNumber("Mesh.Binary", 1)
gmsh.write("box-binary.msh")
gmsh.finalize()

m = meshio.read("box.msh")
tets = np.concatenate([c.data for c in m.cells if c.type == "tetra"])
used = np.unique(tets)
# the nodes the tetrahedra use, in gmsh's order
remap = -np.ones(len(m.points), dtype=np.int64)
remap[used] = np.arange(len(used))
points = m.points[used]
cells = remap[tets]
meshio.write_points_cells("box-meshio.vtu", points, [("tetra", cells)])
meshio.write_points_cells("box.node", points, [("tetra", cells)], file_format="tetgen")

import vtk
from vtk.util.numpy_support import numpy_to_vtk

grid = vtk.vtkUnstructuredGrid()
pts = vtk.vtkPoints()
pts.SetData(numpy_to_vtk(points, deep=True))
grid.SetPoints(pts)
for c in cells:
    ids = vtk.vtkIdList()
    for v in c:
        ids.InsertNextId(int(v))
    grid.InsertNextCell(vtk.VTK_TETRA, ids)
w = vtk.vtkXMLUnstructuredGridWriter()
w.SetFileName("box-vtk.vtu")
w.SetInputData(grid)
w.Write()

import ctypes, os, sys

# the LAMMPS wheel links MPICH's libmpi.so.12, which the mpich wheel puts in
# the venv's lib/
lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
if os.path.exists(lib):
    ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
from lammps import lammps

lmp = lammps(cmdargs=["-log", "none", "-screen", "none"])
for line in """
units lj
atom_style bond
boundary f f f
lattice sc 1.0
region box block 0 4 0 3 0 3
create_box 1 box bond/types 2 extra/bond/per/atom 18
create_atoms 1 box
mass 1 0.5
pair_style zero 1.5
pair_coeff * *
bond_style harmonic
bond_coeff 1 25.0 1.0
bond_coeff 2 12.5 1.4142135623730951
create_bonds many all all 1 0.9 1.1
special_bonds lj/coul 0 1 1
create_bonds many all all 2 1.4 1.5
velocity all create 0.1 4928459 dist gaussian
write_data lattice.data
""".strip().splitlines():
    lmp.command(line)
lmp.close()
