//! A closed triangle mesh as a shape: the user's own object. A mesh is read
//! (`read`, one file per format), checked and oriented (`check`), moved
//! (`transform`) and then queried (`query`: inside test, signed distance,
//! distance to a named face group). Only a checked mesh exists outside this
//! folder: every constructor runs the check, so the queries may assume a
//! closed, manifold, consistently oriented surface whose material lies on the
//! side its normals point away from (nested components are holes).

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;

mod check;
mod error;
mod gltf;
mod obj;
mod overlap;
mod ply;
mod query;
mod read;
mod stl;
mod transform;

pub use error::{MeshError, Problem};
pub use read::{read_bytes, read_path, sniff, Format};
pub use transform::Transform;

/// The largest number of triangles admission accepts by default
/// (`--max-triangles`).
pub const DEFAULT_MAX_TRIANGLES: usize = 2_000_000;

/// A checked triangle mesh with its query structures.
pub struct Mesh {
    format: Format,
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// The face group of each triangle (an index into `group_names`).
    group: Vec<u32>,
    group_names: Vec<String>,
    /// What the check changed (components flipped).
    notes: Vec<String>,
    /// Triangles per closed component, and whether each is a hole.
    components: Vec<Component>,
    volume: f64,
    area: f64,
    bounds: (Vec3, Vec3),
    index: query::Index,
    distance: query::Distance,
}

impl std::fmt::Debug for Mesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mesh")
            .field("format", &self.format)
            .field("triangles", &self.triangles.len())
            .field("groups", &self.group_names)
            .field("volume", &self.volume)
            .finish_non_exhaustive()
    }
}

/// One closed component of a mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Component {
    pub triangles: usize,
    /// Enclosed inside another component: its volume is taken away.
    pub hole: bool,
    /// Its enclosed volume (positive, a hole's too).
    pub volume: f64,
}

/// A named face group: the `o`/`g` groups of an OBJ file, the meshes or nodes
/// of a glTF file; one group named after the format otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Group<'a> {
    pub name: &'a str,
    /// Indices into [`Mesh::triangles`].
    pub triangles: Vec<usize>,
}

/// What a mesh is, for results and the upload endpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct MeshSummary {
    /// `stl`, `obj`, `ply` or `gltf`.
    pub format: String,
    pub triangles: usize,
    /// The face groups' names, in the file's order.
    pub groups: Vec<String>,
    /// Axis-aligned bounding box, [min, max] (a0).
    #[schema(value_type = [[f64; 3]; 2])]
    pub bounds: [Vec3; 2],
    /// Enclosed volume, holes taken away (a0^3).
    pub volume: f64,
    /// Surface area, holes' included (a0^2).
    pub area: f64,
    /// Closed components (holes included).
    pub components: usize,
    /// What the check changed (inside-out components flipped).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl Mesh {
    /// A mesh from raw vertices, triangles and their groups (`group[t]`
    /// indexes `group_names`), checked (see [`check`](self)). Vertices at the
    /// same coordinates are merged first, so a format that repeats them per
    /// triangle (STL) or per group (OBJ, glTF) closes up.
    pub fn new(
        format: Format,
        vertices: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        group: Vec<u32>,
        group_names: Vec<String>,
        max_triangles: usize,
    ) -> Result<Mesh, MeshError> {
        check::checked(
            check::Raw {
                format,
                vertices,
                triangles,
                group,
                group_names,
            },
            max_triangles,
        )
    }

    pub fn format(&self) -> Format {
        self.format
    }

    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Triangles as vertex indices, oriented with outward normals (a hole's
    /// normals point into the hole, away from the material).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    pub fn components(&self) -> &[Component] {
        &self.components
    }

    /// Enclosed volume, holes taken away.
    pub fn volume(&self) -> f64 {
        self.volume
    }

    pub fn area(&self) -> f64 {
        self.area
    }

    /// (min, max) of the vertices.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The face groups, each with its triangles, in the file's order.
    pub fn groups(&self) -> Vec<Group<'_>> {
        let mut out: Vec<Group> = self
            .group_names
            .iter()
            .map(|name| Group {
                name,
                triangles: Vec::new(),
            })
            .collect();
        for (t, &g) in self.group.iter().enumerate() {
            out[g as usize].triangles.push(t);
        }
        out
    }

    pub fn group_names(&self) -> &[String] {
        &self.group_names
    }

    pub fn summary(&self) -> MeshSummary {
        MeshSummary {
            format: self.format.name().into(),
            triangles: self.triangles.len(),
            groups: self.group_names.clone(),
            bounds: [self.bounds.0, self.bounds.1],
            volume: self.volume,
            area: self.area,
            components: self.components.len(),
            notes: self.notes.clone(),
        }
    }

    /// Inside the material (holes excluded); a point on the surface may go
    /// either way.
    pub fn contains(&self, p: &Vec3) -> bool {
        self.index.contains(&self.vertices, &self.triangles, p)
    }

    /// Distance to the surface, negative inside.
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        let d = self.distance.to_surface(p);
        if self.contains(p) {
            -d
        } else {
            d
        }
    }

    /// Distance from `p` to the faces of the group `name`.
    pub fn group_distance(&self, name: &str, p: &Vec3) -> Result<f64, MeshError> {
        self.group_names
            .iter()
            .position(|n| n == name)
            .and_then(|g| {
                self.distance
                    .to_group(&self.vertices, &self.triangles, &self.group, g, p)
            })
            .ok_or_else(|| {
                MeshError::new(
                    Problem::UnknownGroup,
                    format!(
                        "the mesh has no face group {name:?}; its groups are {:?}",
                        self.group_names
                    ),
                )
            })
    }

    /// Which of the sites `x0 + i a` (i < `inside.len()`) on the line
    /// through (y, z) parallel to x are inside: one query for a whole
    /// lattice row.
    pub fn row(&self, y: f64, z: f64, x0: f64, a: f64, inside: &mut [bool]) {
        self.index
            .row(&self.vertices, &self.triangles, [y, z], x0, a, inside)
    }

    /// The same surface moved by `t` (scale, then rotations about x, y and z,
    /// then translation), checked and indexed again.
    pub fn transformed(&self, t: &Transform, max_triangles: usize) -> Result<Mesh, MeshError> {
        let vertices = self.vertices.iter().map(|v| t.apply(v)).collect();
        let mut m = Mesh::new(
            self.format,
            vertices,
            self.triangles.clone(),
            self.group.clone(),
            self.group_names.clone(),
            max_triangles,
        )?;
        // keep what the first check changed
        let mut notes = self.notes.clone();
        notes.append(&mut m.notes);
        m.notes = notes;
        Ok(m)
    }
}

#[cfg(test)]
pub(crate) mod tests;
