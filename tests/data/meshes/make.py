"""Writes the mesh fixtures of tests/mesh.rs with trimesh and numpy-stl (run in
a venv with `pip install trimesh numpy-stl`; the files are committed)."""
import numpy as np
import trimesh
from stl import mesh as npstl
from stl import Mode

# a sphere of radius 2 (icosphere, 320 triangles)
sphere = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
sphere.export("sphere_binary.stl")                      # trimesh: binary STL
small = trimesh.creation.icosphere(subdivisions=1, radius=2.0)
small.export("sphere_ascii.stl", file_type="stl_ascii")   # 80 triangles
sphere.export("sphere_ascii.ply", encoding="ascii")
sphere.export("sphere_binary.ply", encoding="binary")

# a box [0,2]x[0,1]x[0,3] with a sphere hole, as a two-part OBJ and glTF
box = trimesh.creation.box(extents=[2.0, 1.0, 3.0])
box.apply_translation([1.0, 0.5, 1.5])
lid = trimesh.creation.icosphere(subdivisions=1, radius=0.3)
lid.apply_translation([1.0, 0.5, 1.5])
lid.invert()
scene = trimesh.Scene()
scene.add_geometry(box, node_name="body", geom_name="body")
scene.add_geometry(lid, node_name="cavity", geom_name="cavity")
scene.export("box_with_cavity.glb")
scene.export("box_with_cavity.obj", include_normals=False, include_texture=False)

# numpy-stl: a binary STL whose header starts with "solid" (as some exporters write)
tetra = npstl.Mesh(np.zeros(4, dtype=npstl.Mesh.dtype))
pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
for i, f in enumerate(faces):
    tetra.vectors[i] = pts[f]
tetra.save("tetra_solid_header.stl", mode=Mode.BINARY)
with open("tetra_solid_header.stl", "r+b") as f:
    f.write(b"solid tetra, binary")
