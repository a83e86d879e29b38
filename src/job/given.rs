//! Admission of a given network (`"network": {"kind": "given"}`): its data
//! read (inline, or a file through [`Sources`]) and checked
//! (`network::given`), its counts against the limits before the rest is
//! read, the object's volume from the `shape` beside it or the nodes'
//! convex hull, and the rules of what runs on it: `moduli` on any given
//! network; `load` (without its coarser-network error estimate, which needs
//! a generator) and, when the nodes fill a box, `uniaxial` and `cantilever`,
//! given a `shape`; calibration `eq20`, `scale`, `van_gelder` (with
//! tetrahedra) or none, never `homogenized`.

use crate::error::{Error, Result};
use crate::geometry::Shape;
use crate::job::limits::Limits;
use crate::job::sources::Sources;
use crate::job::spec::*;
use crate::network::given::{
    hull_measure, Fields, GivenData, GivenPlan, GivenSource, VolumeSource,
};

/// The shape and plan of a given network.
pub fn admit(
    g: &GivenSpec,
    job: &Job,
    sources: &Sources,
    limits: &Limits,
) -> Result<(Shape, GivenPlan)> {
    let inline = g.nodes.is_some()
        || matches!(g.springs, Some(SpringsSpec::Pairs(_)))
        || g.tetrahedra.is_some()
        || g.spring_constants.is_some()
        || g.rest_lengths.is_some()
        || g.masses.is_some()
        || g.angles.is_some()
        || g.angle_constants.is_some();
    if let (Some(_), Some(SpringsSpec::Pairs(_)), None) =
        (g.file.as_ref().or(g.input.as_ref()), &g.springs, &g.nodes)
    {
        return Err(Error::invalid(
            "network.springs",
            "with a `file`, the springs are the file's: for a mesh file, choose \"edges\" or \"edges+face_diagonals\"; [i, j] pairs are for a network given inline",
        ));
    }
    let given_as =
        usize::from(inline) + usize::from(g.file.is_some()) + usize::from(g.input.is_some());
    if given_as > 1 {
        return Err(Error::invalid(
            if g.input.is_some() { "network.input" } else { "network.file" },
            "give the network one way: inline (nodes, springs, ...), as a `file` (msm run) or as an uploaded `input`",
        ));
    }
    let mode = match &g.springs {
        Some(SpringsSpec::Mesh(m)) => Some(*m),
        _ => None,
    };
    if let Some(id) = &g.input {
        let (path, sha256, data, format) =
            sources.network_input(id, mode, limits.max_nodes, limits.max_springs)?;
        let source = GivenSource::Input {
            path,
            input: id.clone(),
            sha256,
            format,
        };
        return finish(data, source, mode, job, sources, limits);
    }
    let (data, source) = match (&g.file, inline) {
        (None, false) if g.springs.is_some() => {
            return Err(Error::invalid(
                "network.springs",
                "\"edges\" and \"edges+face_diagonals\" choose the springs of a mesh `file`'s or `input`'s cells, and none is given",
            ))
        }
        (None, false) => {
            return Err(Error::invalid(
                "network.nodes",
                "missing: a given network has `nodes` and `springs` inline, a `file` (msm run) or an uploaded `input`",
            ))
        }
        (Some(file), _) => {
            let (path, sha256, data, format) =
                sources.network_file(file, mode, limits.max_nodes, limits.max_springs)?;
            let source = GivenSource::File {
                path,
                file: file.clone(),
                sha256,
                format,
            };
            (data, source)
        }
        (None, true) => {
            let data = inline_data(g, limits)?;
            data.check(&Fields {
                root: "network",
                per_array: true,
            })?;
            (data.clone(), GivenSource::Inline { data: Box::new(data) })
        }
    };
    finish(data, source, mode, job, sources, limits)
}

/// The object and the plan of checked data: the volume from the cells, the
/// shape or the hull, and what runs on it.
fn finish(
    data: GivenData,
    source: GivenSource,
    mesh_springs: Option<crate::network::given::MeshSprings>,
    job: &Job,
    sources: &Sources,
    limits: &Limits,
) -> Result<(Shape, GivenPlan)> {
    let density = job.material.density.unwrap_or(1.0);
    let (shape, volume, volume_source) = match &job.shape {
        Some(spec) => {
            let shape = crate::job::plan::shape_of(spec, sources, limits)?;
            if shape.dim() != data.dim {
                return Err(Error::invalid(
                    "shape.kind",
                    format!(
                        "the given network is {}D (its nodes have {} coordinates), and a {} is {}D",
                        data.dim,
                        data.dim,
                        shape.kind(),
                        shape.dim()
                    ),
                ));
            }
            outside(&data, &shape)?;
            let v = shape.measure();
            (shape, v, VolumeSource::Shape)
        }
        None => {
            let Some(v) = hull_measure(data.dim, &data.pos) else {
                return Err(Error::invalid(
                    "network.nodes",
                    format!(
                        "the nodes span no {} (all {}), so their convex hull gives no volume for Eq. 19/20: give the object as `shape` beside the network",
                        if data.dim == 3 { "volume" } else { "area" },
                        if data.dim == 3 { "in one plane" } else { "on one line" }
                    ),
                ));
            };
            // the scenes that need the object refuse a job without one
            // (validate_scenes); the plan's shape is the nodes' box then,
            // for the dimension only
            let (lo, hi) = bounds(&data);
            let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
            let shape = if data.dim == 3 {
                Shape::Box { size }
            } else {
                Shape::Rectangle {
                    size: [size[0], size[1]],
                }
            };
            (shape, v, VolumeSource::ConvexHull)
        }
    };
    // a tet mesh's own cells come first: they are the object
    let (volume, volume_source) = match data.cells_volume() {
        Some(v) => (v, VolumeSource::Tetrahedra),
        None => (volume, volume_source),
    };
    validate(job, &data, &shape)?;
    let cells = data.cells_report();
    let plan = GivenPlan {
        cells,
        notes: data.notes.clone(),
        mesh_springs,
        dim: data.dim,
        nodes: data.pos.len(),
        springs: data.springs.len(),
        angles: data.angles.len(),
        source,
        volume,
        volume_source,
        density,
        masses: data.masses.is_some(),
    };
    Ok((shape, plan))
}

/// The inline arrays as data: every node of one dimension, the counts
/// within the limits.
fn inline_data(g: &GivenSpec, limits: &Limits) -> Result<GivenData> {
    let nodes = g.nodes.as_deref().unwrap_or_default();
    let tets = g.tetrahedra.clone().unwrap_or_default();
    if tets.len() as u64 > limits.max_springs {
        return Err(Error::TooBig {
            field: "network.tetrahedra".into(),
            message: format!(
                "{} given, over the limit of {} (max_springs)",
                tets.len(),
                limits.max_springs
            ),
            estimate: tets.len() as f64,
            limit: limits.max_springs as f64,
        });
    }
    let springs = match &g.springs {
        Some(SpringsSpec::Pairs(s)) => s.clone(),
        Some(SpringsSpec::Mesh(_)) => {
            return Err(Error::invalid(
                "network.springs",
                "\"edges\" and \"edges+face_diagonals\" choose the springs of a mesh `file`'s cells; inline, give the springs as [i, j] pairs (or leave them out with `tetrahedra`: their edges)",
            ))
        }
        None => crate::network::given::tet_edges(&tets),
    };
    for (field, count, limit, name) in [
        ("network.nodes", nodes.len(), limits.max_nodes, "max_nodes"),
        (
            "network.springs",
            springs.len(),
            limits.max_springs,
            "max_springs",
        ),
    ] {
        if count as u64 > limit {
            return Err(Error::TooBig {
                field: field.into(),
                message: format!("{count} given, over the limit of {limit} ({name})"),
                estimate: count as f64,
                limit: limit as f64,
            });
        }
    }
    let dim = nodes.first().map_or(3, Vec::len);
    if !(dim == 2 || dim == 3) {
        return Err(Error::invalid(
            "network.nodes",
            format!("a node has 2 or 3 coordinates: nodes[0] has {dim}"),
        ));
    }
    let mut pos = Vec::with_capacity(nodes.len());
    for (v, p) in nodes.iter().enumerate() {
        if p.len() != dim {
            return Err(Error::invalid(
                "network.nodes",
                format!(
                    "nodes[{v}] has {} coordinates, and nodes[0] has {dim}: every node has the network's dimension",
                    p.len()
                ),
            ));
        }
        pos.push([p[0], p[1], if dim == 3 { p[2] } else { 0.0 }]);
    }
    let angles = g.angles.clone().unwrap_or_default();
    if g.angle_constants.is_some() && angles.is_empty() {
        return Err(Error::invalid(
            "network.angle_constants",
            "given without `angles`: the constants are one per angular spring",
        ));
    }
    Ok(GivenData {
        dim,
        pos,
        springs,
        spring_constants: g.spring_constants.clone(),
        rest_lengths: g.rest_lengths.clone(),
        masses: g.masses.clone(),
        angles,
        angle_constants: g.angle_constants.clone(),
        rest_angles: None,
        tets,
        ..GivenData::default()
    })
}

fn bounds(data: &GivenData) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &data.pos {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    (lo, hi)
}

/// Nodes outside the given shape (beyond a millionth of its size) are
/// refused: the shape is the object the network stands for.
fn outside(data: &GivenData, shape: &Shape) -> Result<()> {
    let (lo, hi) = shape.bounds();
    let scale = (0..3).map(|c| hi[c] - lo[c]).fold(0.0, f64::max);
    let out: Vec<usize> = (0..data.pos.len())
        .filter(|&v| shape.signed_distance(&data.pos[v]) > 1e-6 * scale)
        .collect();
    if let Some(&v) = out.first() {
        return Err(Error::invalid(
            "shape",
            format!(
                "{} of {} nodes lie outside the {}; the first: nodes[{v}] = {:?}, {:.4e} outside: the shape is the object the network stands for (its volume is Eq. 20's V)",
                out.len(),
                data.pos.len(),
                shape.kind(),
                &data.pos[v][..data.dim],
                shape.signed_distance(&data.pos[v])
            ),
        ));
    }
    Ok(())
}

/// What runs on a given network: the scenes, the calibration.
fn validate(job: &Job, data: &GivenData, shape: &Shape) -> Result<()> {
    match job.material.calibration {
        Calibration::Homogenized => {
            return Err(Error::invalid(
                "material.calibration",
                "\"homogenized\" measures the bulk of periodic cells of a generator's network, and a given network has no generator to cut a periodic cell from: use \"eq20\" (one k for all springs) or \"scale\" (the given constants' ratios kept)",
            ))
        }
        Calibration::Scale if job.material.youngs_modulus.is_none() => {
            return Err(Error::invalid(
                "material.calibration",
                "\"scale\" scales the given constants to a material.youngs_modulus, which is missing",
            ))
        }
        Calibration::VanGelder => {
            if job.material.youngs_modulus.is_none() {
                return Err(Error::invalid(
                    "material.calibration",
                    "\"van_gelder\" gives each spring k = E sum V_T / L^2 for a material.youngs_modulus, which is missing",
                ));
            }
            if data.tets.is_empty() {
                return Err(Error::invalid(
                    "material.calibration",
                    "\"van_gelder\" gives each spring k from the volumes of the tetrahedra around it, and this network came without tetrahedra: give them (`tetrahedra`, or a tet mesh file), or use \"eq20\" (one k for all springs) or \"scale\"",
                ));
            }
            crate::theory::van_gelder::volume_shares(
                &data.pos,
                data.springs.len(),
                |s| data.springs[s],
                &data.tets,
            )?;
        }
        _ => {}
    }
    if job.material.poisson_ratio.is_some() && !data.angles.is_empty() {
        return Err(Error::invalid(
            "material.poisson_ratio",
            "a given network's angular constants are given, so its Poisson ratio follows from them: leave material.poisson_ratio out",
        ));
    }
    let max_rest = {
        let mut m = 0.0f64;
        for (s, &[i, j]) in data.springs.iter().enumerate() {
            let r = data.rest_lengths.as_ref().map_or_else(
                || {
                    crate::geometry::norm(&crate::geometry::sub(
                        &data.pos[i as usize],
                        &data.pos[j as usize],
                    ))
                },
                |r| r[s],
            );
            m = m.max(r);
        }
        m
    };
    for (i, scene) in job.scenes.iter().enumerate() {
        let at = format!("scenes[{i}]");
        let needs_shape = || {
            Error::invalid(
                format!("{at}.kind"),
                format!(
                    "{} loads the object the network stands for, and this job gives none: give it as `shape` beside the network (only moduli runs on the nodes' convex hull)",
                    scene.kind()
                ),
            )
        };
        match scene {
            SceneSpec::Moduli(_) => {}
            SceneSpec::Modes(_) | SceneSpec::Dynamic(_) => {
                if job.shape.is_none() {
                    return Err(needs_shape());
                }
            }
            SceneSpec::Load(l) => {
                if job.shape.is_none() {
                    return Err(needs_shape());
                }
                if !matches!(l.error_estimate, crate::job::spec::EstimateSpec::Flag(false)) {
                    return Err(Error::invalid(
                        format!("{at}.error_estimate"),
                        "the error estimate solves the case again on coarser networks of the same generator, and a given network has none: set error_estimate to false",
                    ));
                }
            }
            SceneSpec::Uniaxial(_) | SceneSpec::Cantilever(_) => {
                if job.shape.is_none() {
                    return Err(needs_shape());
                }
                fills_box(data, shape, max_rest, &at, scene.kind())?;
            }
            SceneSpec::Homogenize(_) | SceneSpec::PointForce(_) | SceneSpec::Drying(_) => {
                return Err(Error::invalid(
                    format!("{at}.kind"),
                    format!(
                        "{} does not run on a given network yet: moduli and load run on any, uniaxial and cantilever on one that fills a box",
                        scene.kind()
                    ),
                ))
            }
        }
    }
    Ok(())
}

/// Uniaxial and cantilever grip and load the faces of a box: the nodes must
/// reach each face of the given box (or rectangle) to within their longest
/// spring.
fn fills_box(data: &GivenData, shape: &Shape, reach: f64, at: &str, kind: &str) -> Result<()> {
    if !matches!(shape, Shape::Box { .. } | Shape::Rectangle { .. }) {
        return Err(Error::invalid(
            format!("{at}.kind"),
            format!(
                "{kind} loads the faces of a box: give the shape beside the given network as a box (a rectangle in 2D) that its nodes fill, not a {}",
                shape.kind()
            ),
        ));
    }
    let (slo, shi) = shape.bounds();
    let (lo, hi) = bounds(data);
    let axes = ["x", "y", "z"];
    for c in 0..data.dim {
        for (gap, side) in [(lo[c] - slo[c], "min"), (shi[c] - hi[c], "max")] {
            if gap > reach {
                return Err(Error::invalid(
                    format!("{at}.kind"),
                    format!(
                        "{kind} needs nodes that fill the box: the nearest node to its {side} {} face is {gap:.4e} away, more than the longest spring ({reach:.4e}); give the box the nodes fill, or use the load scene",
                        axes[c]
                    ),
                ));
            }
        }
    }
    Ok(())
}
