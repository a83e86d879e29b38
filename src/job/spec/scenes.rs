//! The scenes' JSON parameters, as clients write them (`scenes[i]` of a job):
//! each with its serde defaults and the schema's bounds, and its resolution
//! into the scene's own typed parameters (`crate::scenes`), which is all a
//! plan keeps. A value the schema allows only from a list (an axis, a
//! direction) is resolved to an enum here, and anything else is refused,
//! never read as a default.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::scenes::cantilever::{CantileverParams, Direction};
use crate::scenes::common::Axis;
use crate::scenes::drying::{BreakPath, DryingParams, Refactor};
use crate::scenes::point_force::{Outer, PointForceParams};
use crate::scenes::uniaxial::{Ends, UniaxialParams};

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UniaxialSpec {
    /// Loading axis: `x` (default), `y` or `z` (2D: `x` or `y`).
    #[serde(default = "default_axis")]
    #[schema(schema_with = axis_schema)]
    pub axis: String,
    /// Imposed engineering strain, default -0.001 (compression); non-zero, of
    /// magnitude at most 0.1 (the scene is linear).
    #[serde(default = "default_strain")]
    #[schema(minimum = -0.1, maximum = 0.1, default = -0.001)]
    pub strain: f64,
    /// `free` (default) or `clamped` lateral motion of the grips.
    #[serde(default)]
    #[schema(default = "free")]
    pub ends: Ends,
    /// Depth of each grip from the object's end (a0); default 1.5 x the
    /// connection range.
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub grip_depth: Option<f64>,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

fn axis_schema() -> utoipa::openapi::schema::Object {
    crate::job::schema::string_enum(&["x", "y", "z"], Some("x"), "loading axis")
}

fn default_axis() -> String {
    "x".into()
}

fn default_strain() -> f64 {
    -0.001
}

impl UniaxialSpec {
    /// The scene's parameters; `at` is the scene's path (`scenes[2]`).
    pub fn params(&self, at: &str) -> Result<UniaxialParams> {
        Ok(UniaxialParams {
            axis: axis(&self.axis, &format!("{at}.axis"))?,
            strain: self.strain,
            ends: self.ends,
            grip_depth: self.grip_depth,
        })
    }
}

/// `x`, `y` or `z`.
pub fn axis(name: &str, field: &str) -> Result<Axis> {
    match name {
        "x" => Ok(Axis::X),
        "y" => Ok(Axis::Y),
        "z" => Ok(Axis::Z),
        other => Err(Error::invalid(
            field,
            format!("must be x, y or z, got {other:?}"),
        )),
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CantileverSpec {
    /// Total end force (k0 a0), default 0.1.
    #[serde(default = "default_cantilever_force")]
    #[schema(default = 0.1)]
    pub force: f64,
    /// Force direction: `-y` (default), `+y`, `-z`, `+z` (2D: `-y` or `+y`).
    #[serde(default = "default_direction")]
    #[schema(schema_with = direction_schema)]
    pub direction: String,
    /// Geometrically exact (large-load) solve, default false.
    #[serde(default)]
    #[schema(default = false)]
    pub nonlinear: bool,
    /// Points of the deflection profile (default: one per lattice layer, 16 for
    /// random networks).
    #[serde(default)]
    #[schema(minimum = 2)]
    pub samples: Option<usize>,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

fn direction_schema() -> utoipa::openapi::schema::Object {
    crate::job::schema::string_enum(
        &["-y", "+y", "y", "-z", "+z", "z"],
        Some("-y"),
        "force direction, perpendicular to the bar (which lies along x); `y` is `+y`",
    )
}

fn default_cantilever_force() -> f64 {
    0.1
}

fn default_direction() -> String {
    "-y".into()
}

impl CantileverSpec {
    /// The scene's parameters; `at` is the scene's path (`scenes[2]`).
    pub fn params(&self, at: &str) -> Result<CantileverParams> {
        let direction = match self.direction.as_str() {
            "-y" => Direction::MinusY,
            "+y" | "y" => Direction::PlusY,
            "-z" => Direction::MinusZ,
            "+z" | "z" => Direction::PlusZ,
            other => {
                return Err(Error::invalid(
                    format!("{at}.direction"),
                    format!("must be -y, +y, -z or +z, got {other:?}"),
                ))
            }
        };
        Ok(CantileverParams {
            force: self.force,
            direction,
            nonlinear: self.nonlinear,
            samples: self.samples,
        })
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PointForceSpec {
    /// Force on the central node (k0 a0), default [0, 10, 0].
    #[serde(default = "default_point_force")]
    #[schema(schema_with = force_schema)]
    pub force: [f64; 3],
    /// Outer shell: `fixed` (default, the paper) or `kelvin` (exact displacement).
    #[serde(default)]
    #[schema(default = "fixed")]
    pub outer: Outer,
    /// Sample points on the ray, default 100.
    #[serde(default = "default_samples")]
    #[schema(minimum = 2, default = 100)]
    pub samples: usize,
    /// Sample indices [first, last] compared with Kelvin, default [15, 80];
    /// first <= last < samples.
    #[serde(default = "default_window")]
    #[schema(schema_with = window_schema)]
    pub window: [usize; 2],
    /// Averaging radius h (a0); default 2 x the characteristic length.
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub radius: Option<f64>,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

fn force_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(ObjectBuilder::new().schema_type(Type::Number))
        .min_items(Some(3))
        .max_items(Some(3))
        .default(Some(serde_json::json!([0.0, 10.0, 0.0])))
        .description(Some(
            "force on the central node [Fx, Fy, Fz] (k0 a0), not all zero; default [0, 10, 0]",
        ))
        .build()
}

fn window_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(ObjectBuilder::new().schema_type(Type::Integer).minimum(Some(0)))
        .min_items(Some(2))
        .max_items(Some(2))
        .default(Some(serde_json::json!([15, 80])))
        .description(Some(
            "sample indices [first, last] compared with Kelvin, first <= last < samples; default [15, 80]",
        ))
        .build()
}

fn default_point_force() -> [f64; 3] {
    [0.0, 10.0, 0.0]
}

fn default_samples() -> usize {
    100
}

fn default_window() -> [usize; 2] {
    [15, 80]
}

impl PointForceSpec {
    pub fn validate(&self, at: &str) -> Result<()> {
        // single-field rules (a non-zero force, the samples' bounds): the
        // schema and the job limit on samples; here the window against samples
        if self.window[0] > self.window[1] || self.window[1] >= self.samples {
            return Err(Error::invalid(
                format!("{at}.window"),
                format!(
                    "must be [first, last] with first <= last < samples ({})",
                    self.samples
                ),
            ));
        }
        Ok(())
    }

    /// The scene's parameters.
    pub fn params(&self) -> PointForceParams {
        PointForceParams {
            force: self.force,
            outer: self.outer,
            samples: self.samples,
            window: self.window,
            radius: self.radius,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DryingSpec {
    /// Final eigenstrain (rest-length shrink) at the top face, default 0.05.
    #[serde(default = "default_shrinkage")]
    #[schema(exclusive_minimum = 0.0, maximum = 0.5, default = 0.05)]
    pub shrinkage: f64,
    /// Decay length of the shrinkage below the top face (a0); default a
    /// quarter of the block's height.
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub depth: Option<f64>,
    /// Drying steps (progress events and the `step` of each break), default 10.
    #[serde(default = "default_steps")]
    #[schema(minimum = 1, default = 10)]
    pub steps: usize,
    /// Breaking strain, default 0.01.
    #[serde(default = "default_threshold")]
    #[schema(exclusive_minimum = 0.0, exclusive_maximum = 1.0, default = 0.01)]
    pub threshold: f64,
    /// Relative spread of the thresholds, in [0, 1), default 0.
    #[serde(default)]
    #[schema(minimum = 0.0, exclusive_maximum = 1.0, default = 0.0)]
    pub threshold_spread: f64,
    /// Seed of the thresholds' spread, default 1.
    #[serde(default = "default_seed")]
    #[schema(default = 1)]
    pub seed: u64,
    /// Springs broken at once in an avalanche, default 1.
    #[serde(default = "default_batch")]
    #[schema(minimum = 1, maximum = 100000, default = 1)]
    pub batch: usize,
    /// Stop after this many breaks, default 100000.
    #[serde(default = "default_max_breaks")]
    #[schema(minimum = 1, default = 100000)]
    pub max_breaks: usize,
    /// Thickness of the bonded base layer (a0); default one node layer
    /// (half a spacing; 1.1 minL for random networks).
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub base_depth: Option<f64>,
    /// `update` (default): keep the factorisation or hierarchy across breaks
    /// and rebuild it when that pays; `rebuild`: rebuild it after every break
    /// (for measurement: the same physics to the solver tolerance, slower).
    #[serde(default)]
    #[schema(default = "update")]
    pub refactor: Refactor,
    /// `auto` (default): `fast` above 5000 nodes, `exact` below; `exact`:
    /// every break re-solves the whole network; `fast`: a break relaxes its
    /// neighbourhood (the nodes within two springs, then every dof whose
    /// residual is over 5e-3 of the largest spring tension), breaking one
    /// spring at a time, and the whole network is re-solved at each step's
    /// start and end (docs/benchmarks.md compares the two).
    #[serde(default)]
    #[schema(default = "auto")]
    pub path: BreakPath,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

fn default_shrinkage() -> f64 {
    0.05
}
fn default_steps() -> usize {
    10
}
fn default_threshold() -> f64 {
    0.01
}
fn default_seed() -> u64 {
    1
}
fn default_batch() -> usize {
    1
}
fn default_max_breaks() -> usize {
    100_000
}

impl DryingSpec {
    /// The scene's parameters.
    pub fn params(&self) -> DryingParams {
        DryingParams {
            shrinkage: self.shrinkage,
            depth: self.depth,
            steps: self.steps,
            threshold: self.threshold,
            threshold_spread: self.threshold_spread,
            seed: self.seed,
            batch: self.batch,
            max_breaks: self.max_breaks,
            base_depth: self.base_depth,
            refactor: self.refactor,
            path: self.path,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HomogenizeSpec {
    /// Lattices: cells per side of the periodic cell (default 4; triangular:
    /// columns, with an even number of rows about as tall).
    #[serde(default)]
    #[schema(minimum = 3)]
    pub cells: Option<usize>,
    /// Random networks: side of the periodic box (square in 2D) (a0);
    /// default: about 3000 nodes.
    #[serde(default)]
    #[schema(exclusive_minimum = 0.0)]
    pub size: Option<f64>,
}
