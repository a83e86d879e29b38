//! The job format's `"network": {"kind": "given"}`: the user's own network,
//! inline or from a file or an upload.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::rows;

/// `"network": {"kind": "given"}`: the nodes and springs inline (`nodes`,
/// `springs`, ...), or a `file` (`msm run`, relative to the job file) holding
/// msm's JSON or npz artifact of a network. Refused (422, naming the field,
/// with counts and the first offender): springs naming missing nodes,
/// self-springs, zero-length springs, duplicate springs (refused, not
/// merged), arrays of the wrong length, non-finite or non-positive values,
/// more nodes or springs than the limits. The object's volume (Eq. 19/20) is
/// the sum of the network's `tetrahedra` when it has them, else the
/// `shape`'s when one is given beside the network, else the nodes' convex
/// hull; the result's `given` says which.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GivenSpec {
    /// Node positions (a0): `[[x, y, z], ...]`, or `[[x, y], ...]` for a 2D
    /// network. Give either the inline arrays or `file`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = node_rows)]
    pub nodes: Option<Vec<Vec<f64>>>,
    /// Inline: springs as pairs of node ids (0-based), `[[i, j], ...]`; with
    /// `tetrahedra` and no springs, the tetrahedra's unique edges, each `[i,
    /// j]` with i < j, sorted (the order of the per-spring arrays). With a
    /// mesh `file` (MSH, TetGen, VTU): `"edges"` (the cells' unique edges,
    /// the default for tetrahedra) or `"edges+face_diagonals"` (plus each
    /// hexahedron's 12 face diagonals, s18-like, the default for
    /// hexahedra; `"edges"` on hexahedra is floppy, and the result says so).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = springs_schema)]
    pub springs: Option<SpringsSpec>,
    /// 3D only: the tetrahedra of a tet mesh network, `[[a, b, c, d], ...]`
    /// (node ids). The object's volume is then theirs (before any `shape`),
    /// and the springs default to their edges.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = tet_rows)]
    pub tetrahedra: Option<Vec<[u64; 4]>>,
    /// One positive constant per spring (k0); default 1 each. Calibration
    /// replaces them (`eq20`) or scales them (`scale`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spring_constants: Option<Vec<f64>>,
    /// One positive rest length per spring (a0); default the lengths as
    /// given (a network at rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_lengths: Option<Vec<f64>>,
    /// One positive mass per node (m0); default `material.density` times
    /// each node's share of the cells around it (a quarter of each
    /// tetrahedron's volume, an eighth of each hexahedron's) when every node
    /// is on a cell, else times the volume over the node count, each.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub masses: Option<Vec<f64>>,
    /// 2D only: Kirkwood angular springs `[[a, c, b], ...]`, the angle at
    /// node c between its bonds to a and b (rest angle: as given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = angle_rows)]
    pub angles: Option<Vec<[u64; 3]>>,
    /// One non-negative constant per angle (k0 a0^2 per rad^2, energy
    /// (beta/2)(theta - rest)^2); required with `angles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_constants: Option<Vec<f64>>,
    /// A network file, relative to the job file (`msm run` only), the
    /// format from the content (TetGen: the extension): msm's JSON or npz
    /// artifact, a LAMMPS data file, plain or gzipped (msm's `lammps`
    /// artifact or another tool's: Atoms, Masses, harmonic Bonds and Bond
    /// Coeffs, in 2D harmonic Angles and Angle Coeffs), a Gmsh MSH 4.1 mesh
    /// (ASCII or binary), a TetGen `.node` or `.ele` file (the other one
    /// beside it), or a VTU (VTK XML UnstructuredGrid) with tetrahedra or
    /// hexahedra. Give one of this, `input` and the inline arrays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 4096)]
    pub file: Option<String>,
    /// A network file uploaded to the service (`POST /inputs?kind=network`),
    /// by its id: `sha256:<64 hex digits>`. `msm submit` uploads a `file`
    /// and names it here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(pattern = "^sha256:[0-9a-f]{64}$")]
    pub input: Option<String>,
}

/// A given network's `springs`: the pairs inline, or which springs a mesh
/// file's cells give.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum SpringsSpec {
    Pairs(Vec<[u64; 2]>),
    Mesh(crate::network::given::MeshSprings),
}

/// A node id: a non-negative integer (ids are 32-bit: a larger one names
/// no node).
fn node_id() -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{ObjectBuilder, Type};
    ObjectBuilder::new()
        .schema_type(Type::Integer)
        .minimum(Some(0.0))
        .maximum(Some(4294967295.0))
        .build()
}

fn node_rows() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ObjectBuilder, Type};
    rows(
        ObjectBuilder::new().schema_type(Type::Number).build(),
        2,
        3,
        "node positions: [x, y, z] each, or [x, y] for a 2D network (a0)",
    )
}

fn springs_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Schema, Type};
    let one_of = OneOfBuilder::new()
        .item(rows(node_id(), 2, 2, "springs: [i, j] each, 0-based node ids"))
        .item(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some(["edges", "edges+face_diagonals"]))
                .description(Some("a mesh file's springs: its cells' edges, or the edges plus the hexahedra's face diagonals")),
        )
        .description(Some(
            "inline: the springs as [i, j] pairs; with a mesh file: \"edges\" (default for tetrahedra) or \"edges+face_diagonals\" (default for hexahedra)",
        ))
        .build();
    utoipa::openapi::RefOr::T(Schema::OneOf(one_of))
}

fn angle_rows() -> utoipa::openapi::schema::Array {
    rows(
        node_id(),
        3,
        3,
        "angular springs: [a, c, b] each, the angle at node c between its bonds to a and b",
    )
}

fn tet_rows() -> utoipa::openapi::schema::Array {
    rows(
        node_id(),
        4,
        4,
        "tetrahedra: [a, b, c, d] each, 0-based node ids",
    )
}
