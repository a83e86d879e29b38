//! The job format, exactly as clients write it (`api/examples/`, `api/openapi.yaml`).
//! Every struct denies unknown fields so a typo is an error, not a silent default.
//! Units: lengths a0, spring constants k0, moduli k0/a0 (3D) or k0 (2D).

use serde::{Deserialize, Serialize};

use crate::job::tagged::tagged_enum;

/// One job: a network filling a shape, a material to match, scenes to run.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// Free-form label, echoed in results.
    #[serde(default)]
    pub name: Option<String>,
    /// The spring network and how it is generated.
    pub network: NetworkSpec,
    /// The object the network fills.
    pub shape: ShapeSpec,
    /// The material the springs are calibrated to.
    pub material: MaterialSpec,
    /// Scenes to run, in order; results come back in the same order.
    pub scenes: Vec<SceneSpec>,
    /// Linear solver for the scenes that solve: `method` (`auto` | `direct` |
    /// `cg` | `multigrid`), `tolerance` (relative residual, default 1e-10),
    /// `max_iterations`.
    #[serde(default)]
    pub solver: crate::solve::SolverOptions,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NetworkSpec {
    /// Cubic lattice (physics.md 3.1-3.3).
    Cubic(CubicSpec),
    /// Random network by random sequential addition (physics.md 3.4).
    Random(RandomSpec),
    /// 2D triangular lattice, optionally with Kirkwood angular springs (3.5).
    Triangular(TriangularSpec),
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Connectivity {
    /// Nearest neighbours and face diagonals, one k (18 springs per bulk node).
    #[default]
    S18,
    /// Nearest neighbours (kappa) and body diagonals (3/8 kappa), 14 per bulk node.
    S14,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Nodes at cell centres, 0.5 a inside the surface.
    #[default]
    NodeCentered,
    /// Nodes at cell corners, element superposition (weaker surface springs).
    Corner,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CubicSpec {
    /// `s18` (default) or `s14`.
    #[serde(default)]
    pub connectivity: Connectivity,
    /// Lattice spacing a (a0), > 0.
    pub spacing: f64,
    /// `node_centered` (default) or `corner`.
    #[serde(default)]
    pub placement: Placement,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// Hard minimum distance between nodes, minL (a0).
    pub min_distance: f64,
    /// Springs join every pair closer than maxL (a0), > min_distance.
    pub max_distance: f64,
    /// Nodes per unit volume n; give this or `nodes`.
    #[serde(default)]
    pub density: Option<f64>,
    /// Exact number of nodes N inside the object; give this or `density`.
    #[serde(default)]
    pub nodes: Option<u64>,
    /// Seed of the random generator (default 0); same seed, same network.
    #[serde(default)]
    pub seed: u64,
    /// Remove floppy nodes (fewer than 3 non-coplanar springs, the "floppy tails"
    /// of low-S networks) before calibration; default false (they are reported
    /// and a solve refuses them).
    #[serde(default)]
    pub prune_floppy: bool,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TriangularSpec {
    /// Triangle side a (a0), > 0.
    pub spacing: f64,
    /// Kirkwood angular springs: beta in the paper's convention (k0 a0^2 per
    /// rad^2; nu2 = (1 - x)/(3 + x) with x = 3 beta / (2 k a^2)), or `"auto"` to
    /// choose beta from `material.poisson_ratio`. Absent or 0: none.
    #[serde(default)]
    pub angular: Option<Angular>,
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
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Edge lengths [Lx, Ly, Lz] (a0).
    pub size: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    pub radius: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    pub radius: f64,
    pub height: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RectangleSpec {
    /// Edge lengths [Lx, Ly] (a0).
    pub size: [f64; 2],
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DiskSpec {
    pub radius: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Target Young's modulus E (k0/a0; k0 in 2D): k is set by Eq. 20 on the network.
    #[serde(default)]
    pub youngs_modulus: Option<f64>,
    /// Spring constant k (k0), taken as given (nearest-neighbour k, kappa for s14).
    #[serde(default)]
    pub spring_constant: Option<f64>,
    /// Target Poisson ratio: must be 1/4 (3D) or 1/3 (2D) for central springs.
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Mass density (m0/a0^3, m0/a0^2 in 2D), default 1.
    #[serde(default)]
    pub density: Option<f64>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SceneSpec {
    /// Theoretical moduli: Eq. 19/20, the Born tensor, closed forms.
    Moduli(ModuliSpec),
    /// Uniaxial compression: measured E and nu (physics.md 4.1).
    Uniaxial(crate::scenes::uniaxial::UniaxialSpec),
    /// Cantilever deflection against beam theory (physics.md 4.3).
    Cantilever(crate::scenes::cantilever::CantileverSpec),
    /// Exact elastic tensor of a periodic cell against Eq. 20 (physics.md 4.5).
    Homogenize(crate::scenes::homogenize::HomogenizeSpec),
    /// Point force in a sphere against Kelvin's solution (physics.md 4.2).
    PointForce(crate::scenes::point_force::PointForceSpec),
    /// Drying cracks on the top face of a bonded block (physics.md 4.4).
    Drying(crate::scenes::drying::DryingSpec),
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ModuliSpec {}

tagged_enum!(NetworkSpec {
    "cubic" => Cubic(CubicSpec),
    "random" => Random(RandomSpec),
    "triangular" => Triangular(TriangularSpec),
});

tagged_enum!(ShapeSpec {
    "box" => Box(BoxSpec),
    "sphere" => Sphere(SphereSpec),
    "cylinder" => Cylinder(CylinderSpec),
    "rectangle" => Rectangle(RectangleSpec),
    "disk" => Disk(DiskSpec),
});

tagged_enum!(SceneSpec {
    "moduli" => Moduli(ModuliSpec),
    "uniaxial" => Uniaxial(crate::scenes::uniaxial::UniaxialSpec),
    "cantilever" => Cantilever(crate::scenes::cantilever::CantileverSpec),
    "homogenize" => Homogenize(crate::scenes::homogenize::HomogenizeSpec),
    "point_force" => PointForce(crate::scenes::point_force::PointForceSpec),
    "drying" => Drying(crate::scenes::drying::DryingSpec),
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
        }
    }

    /// Does the scene solve an equilibrium (and so need the stiffness matrix)?
    pub fn solves(&self) -> bool {
        !matches!(self, SceneSpec::Moduli(_) | SceneSpec::Homogenize(_))
    }
}
