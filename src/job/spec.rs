//! The job format, exactly as clients write it (`api/examples/`). Every struct
//! denies unknown fields so a typo is an error, not a silent default.
//! Units: lengths a0, spring constants k0, moduli k0/a0 (3D) or k0 (2D).
//!
//! The types derive their JSON Schema (`utoipa::ToSchema`): the per-field
//! constraints (`exclusive_minimum`, `maximum`, enums, required fields) are
//! stated once, here, in `#[schema(..)]`; the schema that `msm schema` prints
//! and the service publishes is generated from them, and admission enforces
//! the same schema ([`crate::job::schema::check`]). Rules that tie several
//! fields together are in [`crate::job::validate`].

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::job::tagged::tagged_enum;

mod artifacts;
mod dynamic;
mod given;
mod load;
mod modes;
mod scenes;

pub use artifacts::{AllFormats, Artifacts};
pub use dynamic::{
    check_on as check_dynamic_on, DampingSpec, DynamicSpec, TimedLoadSpec, VelocitySpec,
};
pub use given::{GivenSpec, SpringsSpec};
pub use load::{
    check_on as check_load_on, AppliedLoadSpec, BoxRegionSpec, EstimateSpec, LoadSpec, PlaneSpec,
    RegionSpec, SphereRegionSpec, SupportSpec,
};
pub use modes::{check_count as check_modes_count, check_on as check_modes_on, ModesSpec};
pub use scenes::{axis, CantileverSpec, DryingSpec, HomogenizeSpec, PointForceSpec, UniaxialSpec};

/// One job: a network filling a shape, a material to match, scenes to run.
/// Besides the rules each field states, a job is refused (422 `invalid_job`)
/// when its network and shape differ in dimension (cubic fills box, sphere or
/// cylinder; triangular fills rectangle or disk; random fills either), when a
/// scene does not fit the shape (point_force needs a sphere, cantilever a box or
/// in 2D a rectangle, uniaxial in 2D a rectangle, drying a box or a cylinder),
/// when the material is unreachable (give exactly one of
/// youngs_modulus and spring_constant; central springs have the Cauchy Poisson
/// ratio 1/4 in 3D, 1/3 in 2D), and (422 `job_too_big`) when its estimated
/// size is over the server's limits.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// The JSON Schema this file follows, for editors (`"../job.schema.json"`);
    /// ignored.
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// Free-form label, echoed in results.
    #[serde(default)]
    #[schema(max_length = 200)]
    pub name: Option<String>,
    /// The spring network and how it is generated.
    pub network: NetworkSpec,
    /// The object the network fills. Optional for a `given` network only:
    /// without it the object is the convex hull of the nodes (its volume
    /// the V of Eq. 19/20).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(nullable = false)]
    pub shape: Option<ShapeSpec>,
    /// The material the springs are calibrated to.
    pub material: MaterialSpec,
    /// Scenes to run, in order; results come back in the same order (at most
    /// the server's `--max-scenes`, 16 by default). None: the network is built
    /// and calibrated, and its statistics reported.
    pub scenes: Vec<SceneSpec>,
    /// Linear solver for the scenes that solve: `method` (`auto` | `direct` |
    /// `cg` | `multigrid`), `tolerance` (relative residual, default 1e-10),
    /// `max_iterations`.
    #[serde(default)]
    pub solver: crate::solve::SolverOptions,
    /// The error the job accepts, with `network.spacing` (lattices) or
    /// `network.density` (random networks) `"auto"`: msm picks the coarsest
    /// network whose error model meets it for the scenes asked for, and the
    /// result reports the choice and the predicted errors.
    #[serde(default)]
    pub accuracy: Option<AccuracySpec>,
    /// Files to write for the scenes that solve: `"all"` or a list of formats
    /// (`summary`, `vtu`, `vtp`, `vtk`, `npz`, `json`, `lammps`, `lammps.gz`;
    /// api/artifacts.md); absent: `["summary"]`, the small files only. A
    /// scene's own `artifacts` replaces this for that scene.
    #[serde(default)]
    #[schema(schema_with = artifacts::schema)]
    pub artifacts: Option<Artifacts>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NetworkSpec {
    /// Cubic lattice (physics.md 3.1-3.3).
    Cubic(CubicSpec),
    /// Random network by random sequential addition (physics.md 3.4): of
    /// spheres in a 3D shape, of disks in a 2D one.
    Random(RandomSpec),
    /// 2D triangular lattice, optionally with Kirkwood angular springs (3.5).
    Triangular(TriangularSpec),
    /// Your own network: nodes and springs given inline, or a file msm
    /// exported (its JSON or npz artifact), checked before any work.
    Given(GivenSpec),
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Connectivity {
    /// Nearest neighbours and face diagonals, one k (18 springs per bulk node).
    #[default]
    S18,
    /// Nearest neighbours (kappa) and body diagonals (3/8 kappa), 14 per bulk node.
    S14,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Nodes at cell centres, 0.5 a inside the surface.
    #[default]
    NodeCentered,
    /// Nodes at cell corners, element superposition (weaker surface springs).
    Corner,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CubicSpec {
    /// `s18` (default) or `s14`.
    #[serde(default)]
    #[schema(default = "s18")]
    pub connectivity: Connectivity,
    /// Lattice spacing a (a0), or `"auto"`: the coarsest spacing whose
    /// error model meets the job's `accuracy` (docs/accuracy.md).
    #[schema(schema_with = spacing_schema)]
    pub spacing: OrAuto,
    /// `node_centered` (default) or `corner`.
    #[serde(default)]
    #[schema(default = "node_centered")]
    pub placement: Placement,
    /// `none` (default) or `corrected`: scale the face and edge springs of a
    /// node-centred lattice so that its surface layer is as stiff as the
    /// bulk, and calibrate k for the bulk (docs/physics.md 3.6).
    #[serde(default)]
    #[schema(default = "none")]
    pub surface: Surface,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Surface {
    /// Springs as built (the paper).
    #[default]
    None,
    /// Surface springs scaled to restore the bulk's stiffness at the surface.
    Corrected,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// Hard minimum distance between nodes, minL (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub min_distance: f64,
    /// Springs join every pair closer than maxL (a0); must exceed min_distance.
    #[schema(exclusive_minimum = 0.0)]
    pub max_distance: f64,
    /// Nodes per unit volume n (per unit area in 2D); give exactly one of this
    /// and `nodes`. Below
    /// random sequential addition's jamming density for min_distance. Or
    /// `"auto"`: the coarsest density whose error model meets the job's
    /// `accuracy`; min_distance and max_distance are then multiples of the
    /// node spacing l = n^(-1/3), so refining keeps the statistics (set A:
    /// 0.87 and 1.63).
    #[serde(default)]
    #[schema(schema_with = density_schema)]
    pub density: Option<OrAuto>,
    /// Exact number of nodes N inside the object; give exactly one of this and
    /// `density`.
    #[serde(default)]
    #[schema(minimum = 1, maximum = 2147483647)]
    pub nodes: Option<u64>,
    /// Seed of the random generator (default 0); same seed, same network.
    #[serde(default)]
    #[schema(default = 0)]
    pub seed: u64,
    /// An ensemble, instead of `seed`: the job runs on a network of each seed
    /// (at least 2, all different), and the result's `ensemble` gives every
    /// number as mean, standard deviation and 95% interval over them.
    #[serde(default)]
    #[schema(min_items = 2)]
    pub seeds: Option<Vec<u64>>,
    /// Remove floppy nodes (fewer than 3 non-coplanar springs, the "floppy tails"
    /// of low-S networks) before calibration, repeatedly, and count them in the
    /// result's `network.pruned_nodes` (default true). False keeps them: they
    /// are reported, and a solve refuses them naming them.
    #[serde(default = "prune_floppy_default")]
    #[schema(default = true)]
    pub prune_floppy: bool,
    /// `none` (default) or `corrected`: scale the springs of the nodes within
    /// one node spacing of a face by a fitted 1.44 per face, so that the
    /// surface layer is as stiff as the bulk, and calibrate k for the bulk
    /// (docs/physics.md 3.6). The object must be deeper than max_distance
    /// plus a node spacing.
    #[serde(default)]
    #[schema(default = "none")]
    pub surface: Surface,
    /// The nodes' lumped masses: `uniform` (default), rho V / N each, or
    /// `voronoi`, rho times the volume of each node's Voronoi cell inside
    /// the object (exact in a box, sampled where a cell crosses a curved
    /// surface; docs/physics.md 3.4). The result's `network.mass` states
    /// the total against rho V.
    #[serde(default)]
    #[schema(default = "uniform")]
    pub masses: RandomMasses,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RandomMasses {
    /// rho V / N per node.
    #[default]
    Uniform,
    /// rho times each node's Voronoi volume inside the object.
    Voronoi,
}

/// Random networks drop their floppy nodes unless told to keep them.
fn prune_floppy_default() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TriangularSpec {
    /// Triangle side a (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub spacing: f64,
    /// Kirkwood angular springs: beta in the paper's convention (k0 a0^2 per
    /// rad^2; nu2 = (1 - x)/(3 + x) with x = 3 beta / (2 k a^2)), or `"auto"` to
    /// choose beta from `material.poisson_ratio`. Absent or 0: none.
    #[serde(default)]
    #[schema(schema_with = angular_schema)]
    pub angular: Option<Angular>,
}

/// A positive number, or `"auto"` (chosen for the job's `accuracy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OrAuto {
    Value(f64),
    Auto,
}

impl OrAuto {
    /// The number, `None` for `"auto"`.
    pub fn value(&self) -> Option<f64> {
        match self {
            OrAuto::Value(v) => Some(*v),
            OrAuto::Auto => None,
        }
    }
}

impl Serialize for OrAuto {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            OrAuto::Value(v) => s.serialize_f64(*v),
            OrAuto::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for OrAuto {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::Number(n) => Ok(OrAuto::Value(n.as_f64().unwrap_or(f64::NAN))),
            serde_json::Value::String(s) if s == "auto" => Ok(OrAuto::Auto),
            other => Err(serde::de::Error::custom(format!(
                "must be a positive number or \"auto\", got {other}"
            ))),
        }
    }
}

/// A positive number (`what`) or `"auto"`, described by `doc` (the field's
/// whole description); `nullable` for an optional field.
fn or_auto_schema(
    what: &str,
    doc: &str,
    nullable: bool,
) -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Schema, Type};
    let mut one_of = OneOfBuilder::new();
    if nullable {
        one_of = one_of.item(ObjectBuilder::new().schema_type(Type::Null));
    }
    let one_of = one_of
        .item(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .exclusive_minimum(Some(0.0))
                .description(Some(what.to_string())),
        )
        .item(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some(["auto"]))
                .description(Some("chosen for the job's accuracy")),
        )
        .description(Some(doc.to_string()))
        .build();
    utoipa::openapi::RefOr::T(Schema::OneOf(one_of))
}

fn spacing_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    or_auto_schema(
        "lattice spacing a (a0)",
        "Lattice spacing a (a0; a box side or a cylinder's height must be a whole number of cells), or \"auto\": the coarsest spacing whose error model meets the job's accuracy (docs/accuracy.md).",
        false,
    )
}

fn density_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    or_auto_schema(
        "nodes per unit volume",
        "Nodes per unit volume n; give exactly one of this and nodes. Below random sequential addition's jamming density for min_distance. Or \"auto\": the coarsest density whose error model meets the job's accuracy; min_distance and max_distance are then multiples of the node spacing l = n^(-1/3), so that refining keeps the statistics (set A: 0.87 and 1.63).",
        true,
    )
}

/// `accuracy`: the error a job asks for (with `spacing` or `density` `"auto"`).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AccuracySpec {
    /// The largest relative error against theory the job accepts, for every
    /// scene it runs, as the error model predicts it (docs/accuracy.md); a
    /// `load` scene's is its error estimate, which refines the network
    /// until it is met or the limits stop it (docs/physics.md 4.6).
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0)]
    pub relative_error: f64,
}

/// `angular`: a non-negative beta or `"auto"` (or null: none).
fn angular_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Schema, Type};
    let one_of = OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .item(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .minimum(Some(0.0))
                .description(Some("beta (k0 a0^2 per rad^2); 0: no angular springs")),
        )
        .item(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some(["auto"]))
                .description(Some("choose beta from material.poisson_ratio")),
        )
        .description(Some(
            "Kirkwood angular springs: beta, or \"auto\" to choose it from material.poisson_ratio (which must then be at most 1/3); absent, null or 0: none",
        ))
        .build();
    utoipa::openapi::RefOr::T(Schema::OneOf(one_of))
}

#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Angular {
    Beta(f64),
    Mode(AngularMode),
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AngularMode {
    Auto,
}

impl<'de> Deserialize<'de> for Angular {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match serde_json::Value::deserialize(d)? {
            serde_json::Value::Number(n) => Ok(Angular::Beta(n.as_f64().unwrap_or(f64::NAN))),
            serde_json::Value::String(s) if s == "auto" => Ok(Angular::Mode(AngularMode::Auto)),
            other => Err(serde::de::Error::custom(format!(
                "must be a number (beta in the paper's convention, k0 a0^2 per rad^2) or \"auto\", got {other}"
            ))),
        }
    }
}

#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ShapeSpec {
    /// Box [0, size] (a0).
    Box(BoxSpec),
    /// Sphere of `radius` centred at the origin.
    Sphere(SphereSpec),
    /// Cylinder of `radius` with axis z from 0 to `height`.
    Cylinder(CylinderSpec),
    /// 2D rectangle [0, size].
    Rectangle(RectangleSpec),
    /// 2D disk of `radius` centred at the origin.
    Disk(DiskSpec),
    /// A closed triangle mesh (STL, OBJ, PLY, glTF): an uploaded `input`,
    /// or in `msm run` a `file` relative to the job file; placed by `scale`,
    /// then `rotate`, then `translate`.
    Mesh(MeshSpec),
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// An uploaded input (`POST /inputs`): `sha256:<64 hex digits>`. Give
    /// exactly one of this and `file`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(pattern = "^sha256:[0-9a-f]{64}$")]
    pub input: Option<String>,
    /// A mesh file, relative to the job file (`msm run` only; the service
    /// takes `input`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(max_length = 4096)]
    pub file: Option<String>,
    /// Uniform scale about the origin, applied first (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0)]
    pub scale: Option<f64>,
    /// Degrees about x, then y, then z (fixed axes), applied after `scale`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = vector3)]
    pub rotate: Option<[f64; 3]>,
    /// Translation (a0), applied last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = vector3)]
    pub translate: Option<[f64; 3]>,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Edge lengths [Lx, Ly, Lz] (a0).
    #[schema(schema_with = size3)]
    pub size: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    /// Radius (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub radius: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Radius (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub radius: f64,
    /// Height along z (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub height: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RectangleSpec {
    /// Edge lengths [Lx, Ly] (a0).
    #[schema(schema_with = size2)]
    pub size: [f64; 2],
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DiskSpec {
    /// Radius (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub radius: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Target Young's modulus E (k0/a0; k0 in 2D): k is set by Eq. 20 on the
    /// network, or for its bulk material (`calibration`). Give exactly one of
    /// this and `spring_constant` (a given network may have neither: its
    /// own constants are kept).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub youngs_modulus: Option<f64>,
    /// Spring constant k (k0), taken as given (nearest-neighbour k, kappa for
    /// s14; every spring of a given network).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub spring_constant: Option<f64>,
    /// Target Poisson ratio: must be 1/4 (3D) or 1/3 (2D) for central springs;
    /// with `network.angular: "auto"` any value up to 1/3 (2D).
    #[serde(default)]
    #[schema(exclusive_minimum = -1.0, exclusive_maximum = 1.0)]
    pub poisson_ratio: Option<f64>,
    /// Mass density (m0/a0^3, m0/a0^2 in 2D), default 1.
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub density: Option<f64>,
    /// How k is chosen for `youngs_modulus`: `eq20` (default, the paper: Eq.
    /// 20 on the network built, its surface included; on a given network one
    /// k for all springs), `homogenized` (the network's bulk material has E:
    /// lattices by their closed form, random networks by periodic
    /// homogenisation of cells with the same statistics, over 4 seeds other
    /// than the network's; docs/physics.md 2; not for given networks), or
    /// `scale` (given networks: their own constants' ratios kept, all scaled
    /// to E), or `van_gelder` (given networks with tetrahedra: each edge's
    /// k = E times the volume of the tetrahedra around it over its squared
    /// length; docs/physics.md 3.8).
    #[serde(default)]
    #[schema(default = "eq20")]
    pub calibration: Calibration,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Calibration {
    /// Eq. 20 on the network built (the paper); on a given network one k
    /// for all its springs.
    #[default]
    Eq20,
    /// The bulk material's exact E: closed forms, or periodic cells.
    Homogenized,
    /// Given networks: keep the given constants' ratios, scale them all so
    /// that Eq. 20 gives the target E.
    Scale,
    /// Given networks with tetrahedra: k_e = E sum_{T around e} V_T / L_e^2
    /// (Van Gelder 1998, in 3D), whose Born tensor's isotropic projection
    /// is E on any tet mesh.
    VanGelder,
}

// a job holds a few scenes, parsed once: the dynamic spec's size costs nothing
// worth a box (which the kind-tagged parser, tagged.rs, would have to unwrap)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SceneSpec {
    /// Theoretical moduli: Eq. 19/20, the Born tensor, closed forms.
    Moduli(ModuliSpec),
    /// Uniaxial compression: measured E and nu (physics.md 4.1).
    Uniaxial(UniaxialSpec),
    /// Cantilever deflection against beam theory (physics.md 4.3).
    Cantilever(CantileverSpec),
    /// Exact elastic tensor of a periodic cell against Eq. 20 (physics.md 4.5).
    Homogenize(HomogenizeSpec),
    /// Point force in a sphere against Kelvin's solution (physics.md 4.2).
    PointForce(PointForceSpec),
    /// Drying cracks on the top face of a bonded block (physics.md 4.4).
    Drying(DryingSpec),
    /// Supports and loads of your own on any object (physics.md 4.6).
    Load(LoadSpec),
    /// The lowest free vibrations against beam theory (physics.md 4.7).
    Modes(ModesSpec),
    /// The network in time: vibrations and waves against theory
    /// (physics.md 4.8).
    Dynamic(DynamicSpec),
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModuliSpec {}

/// An array of `n` positive lengths.
fn sizes(n: usize) -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .exclusive_minimum(Some(0.0)),
        )
        .min_items(Some(n))
        .max_items(Some(n))
        .description(Some(format!("edge lengths, {n} positive numbers (a0)")))
        .build()
}

/// Three numbers (x, y, z).
fn vector3() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(ObjectBuilder::new().schema_type(Type::Number))
        .min_items(Some(3))
        .max_items(Some(3))
        .description(Some("three numbers: x, y, z"))
        .build()
}

/// Rows of `lo` to `hi` items made by `item`, described by `doc`.
fn rows(
    item: utoipa::openapi::schema::Object,
    lo: usize,
    hi: usize,
    doc: &str,
) -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::ArrayBuilder;
    ArrayBuilder::new()
        .items(
            ArrayBuilder::new()
                .items(item)
                .min_items(Some(lo))
                .max_items(Some(hi)),
        )
        .description(Some(doc.to_string()))
        .build()
}

fn size3() -> utoipa::openapi::schema::Array {
    sizes(3)
}

fn size2() -> utoipa::openapi::schema::Array {
    sizes(2)
}

tagged_enum!(NetworkSpec {
    "cubic" => Cubic(CubicSpec),
    "random" => Random(RandomSpec),
    "triangular" => Triangular(TriangularSpec),
    "given" => Given(GivenSpec),
});

tagged_enum!(ShapeSpec {
    "box" => Box(BoxSpec),
    "sphere" => Sphere(SphereSpec),
    "cylinder" => Cylinder(CylinderSpec),
    "rectangle" => Rectangle(RectangleSpec),
    "disk" => Disk(DiskSpec),
    "mesh" => Mesh(MeshSpec),
});

tagged_enum!(SceneSpec {
    "moduli" => Moduli(ModuliSpec),
    "uniaxial" => Uniaxial(UniaxialSpec),
    "cantilever" => Cantilever(CantileverSpec),
    "homogenize" => Homogenize(HomogenizeSpec),
    "point_force" => PointForce(PointForceSpec),
    "drying" => Drying(DryingSpec),
    "load" => Load(LoadSpec),
    "modes" => Modes(ModesSpec),
    "dynamic" => Dynamic(DynamicSpec),
});

impl SceneSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            SceneSpec::Moduli(_) => "moduli",
            SceneSpec::Uniaxial(_) => "uniaxial",
            SceneSpec::Cantilever(_) => "cantilever",
            SceneSpec::Homogenize(_) => "homogenize",
            SceneSpec::PointForce(_) => "point_force",
            SceneSpec::Drying(_) => "drying",
            SceneSpec::Load(_) => "load",
            SceneSpec::Modes(_) => "modes",
            SceneSpec::Dynamic(_) => "dynamic",
        }
    }

    /// Does the scene solve an equilibrium (and so need the stiffness matrix)?
    pub fn solves(&self) -> bool {
        !matches!(self, SceneSpec::Moduli(_) | SceneSpec::Homogenize(_))
    }
}
