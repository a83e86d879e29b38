//! The `dynamic` scene's JSON parameters (`scenes[i]` with `"kind":
//! "dynamic"`) and their resolution into
//! [`crate::scenes::dynamic::DynamicParams`]. Supports are the `modes`
//! scene's (`fix` only; default the x-min clamp; `[]` a free body), loads
//! and regions the `load` scene's, each load with a time course.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::scenes::dynamic::{
    DampingParams, DynamicParams, Length, TimeStep, Velocity, MAX_PROBES, MAX_RECORDS,
};
use crate::scenes::load::{Load, LoadParams};
use crate::solve::dynamics::{History, Integrator};

use super::load::{load_params, loads_params, AppliedLoadSpec, RegionSpec, SupportSpec};

/// A load of the `dynamic` scene: the `load` scene's (`force` with
/// `region`, `pressure` with `group`, or `gravity`) and its time course.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TimedLoadSpec {
    pub load: AppliedLoadSpec,
    /// How long it acts from t = 0 (t0); absent: a step, on for the whole
    /// run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0)]
    pub duration: Option<f64>,
}

/// An initial velocity on a region: v = velocity + angular_velocity x (X -
/// center) at each of its nodes.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct VelocitySpec {
    pub region: RegionSpec,
    /// [vx, vy, vz] (a0 / t0), default 0.
    #[serde(default)]
    #[schema(schema_with = velocity_schema)]
    pub velocity: [f64; 3],
    /// [wx, wy, wz] (1 / t0): a rigid spin about `center`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = angular_schema)]
    pub angular_velocity: Option<[f64; 3]>,
    /// With `angular_velocity`: the point it spins about (a0); default the
    /// region's centre of mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = center_schema)]
    pub center: Option<[f64; 3]>,
}

/// Damping: exactly one of `rayleigh` and `ratio`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    /// [alpha, beta] of C = alpha M + beta K.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = rayleigh_schema)]
    pub rayleigh: Option<[f64; 2]>,
    /// The damping ratio zeta at `frequency`: alpha = zeta omega, beta =
    /// zeta / omega (the ratio is least there and zeta).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0.0)]
    pub ratio: Option<f64>,
    /// With `ratio`: the frequency f (1/t0) it holds at; absent: the
    /// network's first elastic mode's (solved for).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0)]
    pub frequency: Option<f64>,
}

/// Scene `dynamic`: time integration (physics.md 4.8, docs/dynamics.md).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DynamicSpec {
    /// `verlet` (explicit velocity Verlet, default) or `newmark` (implicit
    /// average acceleration, unconditionally stable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = integrator_schema)]
    pub integrator: Option<String>,
    /// The time step (t0), or `"auto"` (default): `dt_fraction` of the
    /// explicit stability limit 2 / omega_max. A verlet dt above the limit
    /// is refused, naming it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = dt_schema)]
    pub dt: Option<serde_json::Value>,
    /// With `"dt": "auto"`: the fraction of the limit, default 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0, maximum = 1.0)]
    pub dt_fraction: Option<f64>,
    /// Steps to run; give exactly one of `steps` and `duration`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 1)]
    pub steps: Option<usize>,
    /// The time to run (t0), in whole steps (rounded up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(exclusive_minimum = 0.0)]
    pub duration: Option<f64>,
    /// The held regions, as the `modes` scene's (`fix` only); default: the
    /// first node layer at x-min clamped; `[]`: a free body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supports: Option<Vec<SupportSpec>>,
    /// Start from the static solution of these loads (with the supports),
    /// released at t = 0: a plucked cantilever. Default: at rest,
    /// undeformed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub release: Vec<AppliedLoadSpec>,
    /// Initial velocities on regions (an impulse); later entries win where
    /// regions overlap.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub velocity: Vec<VelocitySpec>,
    /// Loads acting during the run, each a step or a pulse.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub loads: Vec<TimedLoadSpec>,
    /// Damping; default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<DampingSpec>,
    /// Points inside the object whose nearest node's displacement and
    /// velocity are recorded (a0).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schema(schema_with = probes_schema)]
    pub probes: Vec<[f64; 3]>,
    /// Record the probes and energies every this many steps; default so
    /// that a run keeps about 4000 records.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 1)]
    pub record_every: Option<usize>,
    /// Geometrically exact springs (large motion), default false.
    #[serde(default)]
    #[schema(default = false)]
    pub nonlinear: bool,
    /// Every this many steps (and at step 0) a frame of the nodes'
    /// displacements: a `frame` event on the job's event stream while it
    /// runs (f32; above 65536 nodes every k-th node, stated), and with
    /// `store_frames` a file. Default: no frames.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 1)]
    pub frame_every: Option<usize>,
    /// Keep the frames (every node) as files, in the scene's `vtu` (one VTU
    /// per frame and a `.pvd` collection ParaView plays) and `npz` (one time
    /// series) formats; at most 1000 frames. Needs `frame_every` and one of
    /// those formats.
    #[serde(default)]
    #[schema(default = false)]
    pub store_frames: bool,
    /// Files to write for this scene, replacing the job's `artifacts`:
    /// `"all"` or a list of formats.
    #[serde(default)]
    #[schema(schema_with = super::artifacts::schema)]
    pub artifacts: Option<super::Artifacts>,
}

fn rayleigh_schema() -> utoipa::openapi::schema::Array {
    use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Type};
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .minimum(Some(0.0)),
        )
        .min_items(Some(2))
        .max_items(Some(2))
        .description(Some(
            "[alpha, beta] of C = alpha M + beta K, each at least 0",
        ))
        .build()
}

fn velocity_schema() -> utoipa::openapi::schema::Array {
    super::load::vec3("[vx, vy, vz] (a0 / t0), default 0")
}

fn angular_schema() -> utoipa::openapi::schema::Array {
    super::load::vec3("[wx, wy, wz] (1 / t0): a rigid spin about `center`")
}

fn center_schema() -> utoipa::openapi::schema::Array {
    super::load::vec3("the point a spin is about (a0); default the region's centre of mass")
}

/// The `load` scene's probes, at most [`MAX_PROBES`].
fn probes_schema() -> utoipa::openapi::schema::Array {
    let mut a = super::load::probes();
    a.max_items = Some(MAX_PROBES);
    a
}

fn integrator_schema() -> utoipa::openapi::schema::Object {
    crate::job::schema::string_enum(
        &["verlet", "newmark"],
        Some("verlet"),
        "the time integrator",
    )
}

fn dt_schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
    let one_of = OneOfBuilder::new()
        .item(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .exclusive_minimum(Some(0.0)),
        )
        .item(crate::job::schema::string_enum(&["auto"], None, "a fraction of the stability limit"))
        .default(Some(serde_json::json!("auto")))
        .description(Some(
            "time step (t0), or \"auto\": dt_fraction (default 0.5) of the explicit limit 2 / omega_max",
        ))
        .build();
    utoipa::openapi::RefOr::T(utoipa::openapi::schema::Schema::OneOf(one_of))
}

impl DynamicSpec {
    /// The scene's parameters; `at` is the scene's path (`scenes[2]`).
    pub fn params(&self, at: &str) -> Result<DynamicParams> {
        let integrator = match self.integrator.as_deref() {
            None | Some("verlet") => Integrator::Verlet,
            Some("newmark") => Integrator::Newmark,
            Some(x) => {
                return Err(Error::invalid(
                    format!("{at}.integrator"),
                    format!("must be verlet or newmark, got {x:?}"),
                ))
            }
        };
        let fraction = self.dt_fraction.unwrap_or(0.5);
        if !(fraction > 0.0 && fraction <= 1.0) {
            return Err(Error::invalid(
                format!("{at}.dt_fraction"),
                format!("must be in (0, 1], got {fraction}"),
            ));
        }
        let dt = match &self.dt {
            None => TimeStep::Auto { fraction },
            Some(serde_json::Value::String(s)) if s == "auto" => TimeStep::Auto { fraction },
            Some(serde_json::Value::Number(x)) => {
                let x = x.as_f64().unwrap_or(f64::NAN);
                if !(x > 0.0 && x.is_finite()) {
                    return Err(Error::invalid(
                        format!("{at}.dt"),
                        format!("must be a positive time step (t0) or \"auto\", got {x}"),
                    ));
                }
                if self.dt_fraction.is_some() {
                    return Err(Error::invalid(
                        format!("{at}.dt_fraction"),
                        "goes with \"dt\": \"auto\" (a given dt is used as it is)",
                    ));
                }
                TimeStep::Given(x)
            }
            Some(v) => {
                return Err(Error::invalid(
                    format!("{at}.dt"),
                    format!("must be a positive number or \"auto\", got {v}"),
                ))
            }
        };
        let length = match (self.steps, self.duration) {
            (Some(n), None) if n >= 1 => Length::Steps(n),
            (None, Some(t)) if t > 0.0 && t.is_finite() => Length::Duration(t),
            (Some(_), None) => {
                return Err(Error::invalid(format!("{at}.steps"), "must be at least 1"))
            }
            (None, Some(t)) => {
                return Err(Error::invalid(
                    format!("{at}.duration"),
                    format!("must be a positive time (t0), got {t}"),
                ))
            }
            (Some(_), Some(_)) => {
                return Err(Error::invalid(
                    format!("{at}.duration"),
                    "give steps or duration, not both",
                ))
            }
            (None, None) => {
                return Err(Error::invalid(
                    format!("{at}.steps"),
                    "give the run's length: steps or duration",
                ))
            }
        };
        if let (Some(every), Length::Steps(n)) = (self.record_every, length) {
            if every == 0 {
                return Err(Error::invalid(
                    format!("{at}.record_every"),
                    "must be at least 1",
                ));
            }
            if n / every > MAX_RECORDS {
                return Err(Error::invalid(
                    format!("{at}.record_every"),
                    format!(
                        "{n} steps recorded every {every} make {} records, over the {MAX_RECORDS} a scene keeps: record every {} steps or more",
                        n / every,
                        n.div_ceil(MAX_RECORDS)
                    ),
                ));
            }
        }
        if self.record_every == Some(0) {
            return Err(Error::invalid(
                format!("{at}.record_every"),
                "must be at least 1",
            ));
        }
        let supports = super::modes::fixed_supports(
            self.supports.as_deref(),
            at,
            "a dynamic scene's support holds components at zero: give fix (start from an imposed displacement with release)",
        )?;
        let release = loads_params(&self.release, &format!("{at}.release"))?;
        let mut loads = Vec::with_capacity(self.loads.len());
        for (k, l) in self.loads.iter().enumerate() {
            let path = format!("{at}.loads[{k}]");
            let load = load_params(&l.load, &format!("{path}.load"))?;
            let history = match l.duration {
                None => History::Step,
                Some(d) if d > 0.0 && d.is_finite() => History::Pulse { duration: d },
                Some(d) => {
                    return Err(Error::invalid(
                        format!("{path}.duration"),
                        format!("must be a positive time (t0), got {d}"),
                    ))
                }
            };
            loads.push((load, history));
        }
        let mut velocity = Vec::with_capacity(self.velocity.len());
        for (k, v) in self.velocity.iter().enumerate() {
            let path = format!("{at}.velocity[{k}]");
            for (field, x) in [
                ("velocity", Some(v.velocity)),
                ("angular_velocity", v.angular_velocity),
                ("center", v.center),
            ] {
                if let Some(c) = x.and_then(|x| x.iter().position(|x| !x.is_finite())) {
                    return Err(Error::invalid(
                        format!("{path}.{field}[{c}]"),
                        "must be finite",
                    ));
                }
            }
            if v.center.is_some() && v.angular_velocity.is_none() {
                return Err(Error::invalid(
                    format!("{path}.center"),
                    "goes with angular_velocity (the point a spin is about)",
                ));
            }
            velocity.push(Velocity {
                at: path.clone(),
                region: v.region.params(&format!("{path}.region"))?,
                velocity: v.velocity,
                angular: v.angular_velocity,
                center: v.center,
            });
        }
        let damping = match &self.damping {
            None => DampingParams::None,
            Some(d) => damping(d, &format!("{at}.damping"))?,
        };
        if self.probes.len() > MAX_PROBES {
            return Err(Error::invalid(
                format!("{at}.probes"),
                format!(
                    "{} probes, over the {MAX_PROBES} a scene records",
                    self.probes.len()
                ),
            ));
        }
        for (k, p) in self.probes.iter().enumerate() {
            if let Some(c) = p.iter().position(|x| !x.is_finite()) {
                return Err(Error::invalid(
                    format!("{at}.probes[{k}][{c}]"),
                    "must be finite",
                ));
            }
        }
        if self.frame_every == Some(0) {
            return Err(Error::invalid(
                format!("{at}.frame_every"),
                "must be at least 1",
            ));
        }
        if self.store_frames && self.frame_every.is_none() {
            return Err(Error::invalid(
                format!("{at}.store_frames"),
                "goes with frame_every (how often a frame is kept)",
            ));
        }
        if let (Some(every), Some(steps)) = (self.frame_every, self.steps) {
            let frames = crate::scenes::dynamic::frames::count(steps, every);
            let most = crate::scenes::dynamic::frames::MAX_STORED_FRAMES;
            if self.store_frames && frames > most {
                return Err(Error::invalid(
                    format!("{at}.frame_every"),
                    format!("{frames} frames to store, over the {most} a scene keeps: take frame_every at least {}", steps / most + 1),
                ));
            }
        }
        Ok(DynamicParams {
            at: at.to_string(),
            integrator,
            dt,
            length,
            supports,
            release,
            velocity,
            loads,
            damping,
            probes: self.probes.clone(),
            record_every: self.record_every,
            nonlinear: self.nonlinear,
            frame_every: self.frame_every,
            store_frames: self.store_frames,
            // the admitting limits' (job::plan::estimated)
            max_steps: usize::MAX,
            max_frame_bytes: f64::INFINITY,
        })
    }
}

fn damping(d: &DampingSpec, at: &str) -> Result<DampingParams> {
    match (d.rayleigh, d.ratio) {
        (Some([alpha, beta]), None) => {
            if d.frequency.is_some() {
                return Err(Error::invalid(
                    format!("{at}.frequency"),
                    "goes with ratio (rayleigh gives alpha and beta themselves)",
                ));
            }
            for (c, x) in [alpha, beta].into_iter().enumerate() {
                if !(x >= 0.0 && x.is_finite()) {
                    return Err(Error::invalid(
                        format!("{at}.rayleigh[{c}]"),
                        format!("must be a finite number at least 0 (negative damping feeds energy in), got {x}"),
                    ));
                }
            }
            Ok(DampingParams::Rayleigh(crate::solve::dynamics::Rayleigh {
                alpha,
                beta,
            }))
        }
        (None, Some(ratio)) => {
            if !(ratio >= 0.0 && ratio.is_finite()) {
                return Err(Error::invalid(
                    format!("{at}.ratio"),
                    format!("must be a finite number at least 0 (negative damping feeds energy in), got {ratio}"),
                ));
            }
            if let Some(f) = d.frequency {
                if !(f > 0.0 && f.is_finite()) {
                    return Err(Error::invalid(
                        format!("{at}.frequency"),
                        format!("must be a positive frequency (1/t0), got {f}"),
                    ));
                }
            }
            Ok(DampingParams::Ratio {
                ratio,
                frequency: d.frequency,
            })
        }
        _ => Err(Error::invalid(
            at,
            "give exactly one of rayleigh ([alpha, beta]) and ratio",
        )),
    }
}

/// The refusals the shape alone decides: a region outside the object, a
/// probe outside it.
pub fn check_on(params: &DynamicParams, shape: &Shape) -> Result<()> {
    for s in params.supports.iter().flatten() {
        s.region.check_on(shape, &format!("{}.region", s.at))?;
    }
    for v in &params.velocity {
        v.region.check_on(shape, &format!("{}.region", v.at))?;
    }
    let loads: Vec<Load> = params
        .release
        .iter()
        .cloned()
        .chain(params.loads.iter().map(|l| l.0.clone()))
        .collect();
    let as_load = LoadParams {
        at: params.at.clone(),
        supports: Vec::new(),
        loads,
        probes: params.probes.clone(),
        nonlinear: false,
        estimate: crate::scenes::load::Estimate::Off,
    };
    super::load::check_on(&as_load, shape, &params.at)
}
