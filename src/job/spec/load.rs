//! The `load` scene's JSON parameters (`scenes[i]` with `"kind": "load"`), as
//! clients write them: regions, supports, loads, probes; and their resolution
//! into the scene's typed parameters ([`crate::scenes::load`]). Each object
//! takes exactly one of its alternative keys (a region one of `plane`, `box`,
//! `sphere`, `group`, `nodes`; a load one of `force`, `pressure`, `gravity`;
//! a support one of `fix`, `displacement`), and anything else is refused with
//! its path, never read as a default. The checks that need the shape (a
//! region outside the object, a face group the shape does not have, a probe
//! outside) are [`check_on`], called by validation.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::scenes::load::{Estimate, Load, LoadParams, Region, Side, Support, SupportKind};

/// A set of nodes. Give exactly one of `plane`, `box`, `sphere`, `group`
/// (with `depth`) and `nodes`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// The nodes within `depth` of the shape's extreme along an axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<PlaneSpec>,
    /// The nodes in an axis-aligned box.
    #[serde(rename = "box", default, skip_serializing_if = "Option::is_none")]
    pub r#box: Option<BoxRegionSpec>,
    /// The nodes in a ball.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere: Option<SphereRegionSpec>,
    /// The nodes within `depth` of a mesh's named face group (mesh shapes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
    /// With `group`: the distance from the group's faces (a0); default one
    /// node layer (the nodes within half a spacing, for a random network
    /// 1.1 min_distance, beyond the distance of the group's nearest node).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0)]
    pub depth: Option<f64>,
    /// Node ids of the built network.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nodes: Option<Vec<u64>>,
}

/// Three numbers, a point or a vector (the schema's `[f64; 3]`).
pub(crate) fn vec3(description: &str) -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(ObjectBuilder::new().schema_type(Type::Number))
        .min_items(Some(3))
        .max_items(Some(3))
        .description(Some(description))
        .build()
}

fn corner_min() -> utoipa::openapi::schema::Array {
    vec3("lower corner [x, y, z] (a0)")
}

fn corner_max() -> utoipa::openapi::schema::Array {
    vec3("upper corner [x, y, z] (a0), at least min in every coordinate")
}

fn center() -> utoipa::openapi::schema::Array {
    vec3("centre [x, y, z] (a0)")
}

fn force() -> utoipa::openapi::schema::Array {
    vec3("total force [Fx, Fy, Fz] (k0 a0), spread over the region's nodes by their share of it (area for plane and group regions, volume for the others)")
}

fn gravity() -> utoipa::openapi::schema::Array {
    vec3("acceleration [gx, gy, gz] of a body force on every node's mass (material.density)")
}

pub(crate) fn probes() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::ArrayBuilder;
    ArrayBuilder::new()
        .items(utoipa::openapi::schema::ArrayItems::RefOrSchema(Box::new(
            utoipa::openapi::RefOr::T(utoipa::openapi::schema::Schema::Array(vec3(
                "a point [x, y, z] inside the object (a0)",
            ))),
        )))
        .description(Some(
            "points inside the object where the displacement is reported (a0)",
        ))
        .build()
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// `x`, `y` or `z`.
    #[schema(schema_with = axis_schema)]
    pub axis: String,
    /// `min` or `max`: the extreme of the shape along the axis.
    pub side: Side,
    /// Distance from the extreme (a0).
    #[schema(exclusive_minimum = 0.0)]
    pub depth: f64,
}

fn axis_schema() -> utoipa::openapi::schema::Object {
    crate::job::schema::string_enum(&["x", "y", "z"], None, "axis")
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct BoxRegionSpec {
    #[schema(schema_with = corner_min)]
    pub min: [f64; 3],
    #[schema(schema_with = corner_max)]
    pub max: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SphereRegionSpec {
    #[schema(schema_with = center)]
    pub center: [f64; 3],
    #[schema(exclusive_minimum = 0.0)]
    pub radius: f64,
}

/// A support: a region held, with exactly one of `fix` and `displacement`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    pub region: RegionSpec,
    /// The components held at zero: any of `x`, `y`, `z`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fix: Option<Vec<String>>,
    /// The displacement imposed [ux, uy, uz] (a0); a `null` component is
    /// left free.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = displacement_schema)]
    pub displacement: Option<Vec<Option<f64>>>,
}

fn displacement_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(utoipa::openapi::schema::SchemaType::from_iter([
                    Type::Number,
                    Type::Null,
                ]))
                .build(),
        )
        .min_items(Some(3))
        .max_items(Some(3))
        .description(Some(
            "imposed displacement [ux, uy, uz] (a0); null leaves a component free",
        ))
        .build()
}

/// A load: exactly one of `force` (with `region`), `pressure` (with
/// `group`) and `gravity`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AppliedLoadSpec {
    /// With `force`: the nodes it is spread over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<RegionSpec>,
    /// Total force [Fx, Fy, Fz] (k0 a0), spread over the region's nodes by
    /// their share of it (area for `plane` and `group` regions, volume for
    /// the others).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = force)]
    pub force: Option<[f64; 3]>,
    /// With `pressure`: the mesh's face group it pushes on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
    /// Pressure on the group's faces, along their inward normal (k0/a0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<f64>,
    /// Acceleration [gx, gy, gz] of a body force on every node's mass
    /// (`material.density`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = gravity)]
    pub gravity: Option<[f64; 3]>,
}

/// `true` (default): one network of twice the spacing; `"three"`: two, which
/// measure the order; `false`: none.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum EstimateSpec {
    Flag(bool),
    Mode(String),
}

impl Default for EstimateSpec {
    fn default() -> Self {
        EstimateSpec::Flag(true)
    }
}

fn estimate_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
    let one_of = OneOfBuilder::new()
        .item(ObjectBuilder::new().schema_type(Type::Boolean))
        .item(crate::job::schema::string_enum(&["three"], None, "a third network measures the order"))
        .default(Some(serde_json::json!(true)))
        .description(Some(
            "error estimate: true (default) solves the case again on a network of twice the spacing (Richardson, first order assumed), \"three\" on two (the order measured), false skips it",
        ))
        .build();
    utoipa::openapi::RefOr::T(utoipa::openapi::schema::Schema::OneOf(one_of))
}

/// Scene `load`: supports and loads of your own (physics.md 4.6).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoadSpec {
    /// The held regions; together they must remove every rigid-body mode.
    pub supports: Vec<SupportSpec>,
    /// The loads (none: the supports' displacements alone).
    #[serde(default)]
    pub loads: Vec<AppliedLoadSpec>,
    /// Points inside the object where the displacement is reported (a0).
    #[serde(default)]
    #[schema(schema_with = probes)]
    pub probes: Vec<[f64; 3]>,
    /// Geometrically exact (large-load) solve with Newton and load steps,
    /// default false.
    #[serde(default)]
    #[schema(default = false)]
    pub nonlinear: bool,
    #[serde(default)]
    #[schema(schema_with = estimate_schema)]
    pub error_estimate: EstimateSpec,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

impl RegionSpec {
    pub(crate) fn params(&self, at: &str) -> Result<Region> {
        let given: Vec<&str> = [
            ("plane", self.plane.is_some()),
            ("box", self.r#box.is_some()),
            ("sphere", self.sphere.is_some()),
            ("group", self.group.is_some()),
            ("nodes", self.nodes.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, g)| g.then_some(k))
        .collect();
        if given.len() != 1 {
            return Err(Error::invalid(
                at,
                format!(
                    "give exactly one of plane, box, sphere, group and nodes{}",
                    if given.is_empty() {
                        String::new()
                    } else {
                        format!(", not {}", given.join(" and "))
                    }
                ),
            ));
        }
        if self.depth.is_some() && self.group.is_none() {
            return Err(Error::invalid(
                format!("{at}.depth"),
                "depth goes with group (a plane takes its own depth)",
            ));
        }
        Ok(if let Some(p) = &self.plane {
            Region::Plane {
                axis: super::axis(&p.axis, &format!("{at}.plane.axis"))?,
                side: p.side,
                depth: p.depth,
            }
        } else if let Some(b) = &self.r#box {
            if let Some(k) = (0..3).find(|&k| b.min[k] > b.max[k]) {
                return Err(Error::invalid(
                    format!("{at}.box.max"),
                    format!(
                        "must be at least min in every coordinate ({} < {} in {})",
                        b.max[k],
                        b.min[k],
                        ["x", "y", "z"][k]
                    ),
                ));
            }
            Region::Box {
                min: b.min,
                max: b.max,
            }
        } else if let Some(s) = &self.sphere {
            Region::Sphere {
                center: s.center,
                radius: s.radius,
            }
        } else if let Some(g) = &self.group {
            Region::Group {
                group: g.clone(),
                depth: self.depth,
            }
        } else {
            let ids = self.nodes.clone().unwrap_or_default();
            if ids.is_empty() {
                return Err(Error::invalid(format!("{at}.nodes"), "lists no node"));
            }
            let mut nodes = Vec::with_capacity(ids.len());
            for (k, &v) in ids.iter().enumerate() {
                nodes.push(u32::try_from(v).map_err(|_| {
                    Error::invalid(
                        format!("{at}.nodes[{k}]"),
                        format!("node {v} does not exist: node ids are below 2^32"),
                    )
                })?);
            }
            Region::Nodes(nodes)
        })
    }
}

impl LoadSpec {
    /// The scene's parameters; `at` is the scene's path (`scenes[2]`), which
    /// every support and load keeps for the refusals only the built network
    /// can make.
    pub fn params(&self, at: &str) -> Result<LoadParams> {
        let supports = supports_params(&self.supports, at)?;
        if supports.is_empty() {
            return Err(Error::invalid(
                format!("{at}.supports"),
                "holds nothing: the object would move as a rigid body; give at least one support",
            ));
        }
        let loads = loads_params(&self.loads, &format!("{at}.loads"))?;
        for (k, p) in self.probes.iter().enumerate() {
            if p.iter().any(|x| !x.is_finite()) {
                return Err(Error::invalid(
                    format!("{at}.probes[{k}]"),
                    "must be finite",
                ));
            }
        }
        let estimate = match &self.error_estimate {
            EstimateSpec::Flag(true) => Estimate::Two,
            EstimateSpec::Flag(false) => Estimate::Off,
            EstimateSpec::Mode(m) if m == "three" => Estimate::Three,
            EstimateSpec::Mode(m) => {
                return Err(Error::invalid(
                    format!("{at}.error_estimate"),
                    format!("must be true, false or \"three\", got {m:?}"),
                ))
            }
        };
        Ok(LoadParams {
            at: at.to_string(),
            supports,
            loads,
            probes: self.probes.clone(),
            nonlinear: self.nonlinear,
            estimate,
        })
    }
}

/// One load's typed parameters; `path` is its own (`scenes[0].loads[1]`).
pub fn load_params(l: &AppliedLoadSpec, path: &str) -> Result<Load> {
    let path = path.to_string();
    let finite = |v: &[f64; 3], field: &str| -> Result<()> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(c) => Err(Error::invalid(
                format!("{path}.{field}[{c}]"),
                "must be finite",
            )),
            None => Ok(()),
        }
    };
    let load = match (l.force, l.pressure, l.gravity) {
        (Some(force), None, None) => {
            finite(&force, "force")?;
            if l.group.is_some() {
                return Err(Error::invalid(
                    format!("{path}.group"),
                    "a force acts on a region: put the group in region ({\"group\": ..., \"depth\": ...})",
                ));
            }
            let region = l.region.as_ref().ok_or_else(|| {
                Error::invalid(
                    format!("{path}.region"),
                    "a force needs the region it acts on",
                )
            })?;
            Load::Force {
                at: path.clone(),
                region: region.params(&format!("{path}.region"))?,
                force,
            }
        }
        (None, Some(pressure), None) => {
            if l.region.is_some() {
                return Err(Error::invalid(
                    format!("{path}.region"),
                    "a pressure acts on a mesh's face group: give group, not region",
                ));
            }
            let group = l.group.clone().ok_or_else(|| {
                Error::invalid(
                    format!("{path}.group"),
                    "a pressure needs the face group it pushes on",
                )
            })?;
            if !pressure.is_finite() {
                return Err(Error::invalid(format!("{path}.pressure"), "must be finite"));
            }
            Load::Pressure {
                at: path.clone(),
                group,
                pressure,
            }
        }
        (None, None, Some(g)) => {
            finite(&g, "gravity")?;
            if l.region.is_some() || l.group.is_some() {
                return Err(Error::invalid(
                    format!("{path}.region"),
                    "gravity acts on every node: give no region or group",
                ));
            }
            Load::Gravity {
                at: path.clone(),
                acceleration: g,
            }
        }
        _ => {
            return Err(Error::invalid(
                path,
                "give exactly one of force (with region), pressure (with group) and gravity",
            ))
        }
    };
    Ok(load)
}

/// A list of loads, each at `{prefix}[k]`.
pub fn loads_params(list: &[AppliedLoadSpec], prefix: &str) -> Result<Vec<Load>> {
    list.iter()
        .enumerate()
        .map(|(k, l)| load_params(l, &format!("{prefix}[{k}]")))
        .collect()
}

/// The supports' typed parameters (`at` the scene's path): shared by `load`
/// and `modes`.
pub fn supports_params(list: &[SupportSpec], at: &str) -> Result<Vec<Support>> {
    let mut supports = Vec::with_capacity(list.len());
    for (k, s) in list.iter().enumerate() {
        let path = format!("{at}.supports[{k}]");
        let region = s.region.params(&format!("{path}.region"))?;
        let kind = match (&s.fix, &s.displacement) {
            (Some(fix), None) => {
                let mut held = [false; 3];
                for (c, name) in fix.iter().enumerate() {
                    let a = super::axis(name, &format!("{path}.fix[{c}]"))?.index();
                    held[a] = true;
                }
                if !held.iter().any(|&h| h) {
                    return Err(Error::invalid(
                        format!("{path}.fix"),
                        "holds no component: give any of x, y, z",
                    ));
                }
                SupportKind::Fix(held)
            }
            (None, Some(d)) => {
                if d.len() != 3 {
                    return Err(Error::invalid(
                        format!("{path}.displacement"),
                        format!("must have 3 components [ux, uy, uz], got {}", d.len()),
                    ));
                }
                if d.iter().all(Option::is_none) {
                    return Err(Error::invalid(
                        format!("{path}.displacement"),
                        "imposes no component: give a number for at least one",
                    ));
                }
                if let Some(c) = d.iter().position(|v| v.is_some_and(|v| !v.is_finite())) {
                    return Err(Error::invalid(
                        format!("{path}.displacement[{c}]"),
                        "must be a finite number or null",
                    ));
                }
                SupportKind::Displacement([d[0], d[1], d[2]])
            }
            _ => {
                return Err(Error::invalid(
                    path,
                    "give exactly one of fix and displacement",
                ))
            }
        };
        supports.push(Support {
            at: path,
            region,
            kind,
        });
    }
    Ok(supports)
}

/// The refusals the shape alone decides, before any network is built: a box
/// or ball region wholly outside the object, a face group the shape does not
/// have (the built-in shapes have none), a probe outside the object.
pub fn check_on(params: &LoadParams, shape: &Shape, at: &str) -> Result<()> {
    let regions = params
        .supports
        .iter()
        .map(|s| (format!("{}.region", s.at), &s.region))
        .chain(params.loads.iter().filter_map(|l| match l {
            Load::Force { at, region, .. } => Some((format!("{at}.region"), region)),
            _ => None,
        }));
    for (path, region) in regions {
        region.check_on(shape, &path)?;
    }
    for l in &params.loads {
        if let Load::Pressure { at, group, .. } = l {
            Region::has_group(shape, group, &format!("{at}.group"))?;
        }
    }
    for (k, p) in params.probes.iter().enumerate() {
        let p: Vec3 = *p;
        if !shape.contains(&p) {
            return Err(Error::invalid(
                format!("{at}.probes[{k}]"),
                format!(
                    "[{}, {}, {}] is outside the object ({:.4} from its surface)",
                    p[0],
                    p[1],
                    p[2],
                    shape.signed_distance(&p)
                ),
            ));
        }
    }
    Ok(())
}
