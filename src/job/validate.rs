//! Validation of a parsed job before any work (called once, by
//! [`crate::job::admit`]), of the rules that tie fields together: the network
//! and the shape of the same dimension, each scene on a shape it fits, the
//! material reachable (the Cauchy relation), and for random networks a density
//! below RSA's jamming limit. The single-field rules (ranges, enums, lengths)
//! are the schema's ([`crate::job::schema`]), checked when the job is read.
//! The scenes' refusals that need only the job's numbers are here too (a
//! grip deeper than the bar, a base as thick as the block, a bar's section);
//! the ones that need the built network stay with the scenes.
//! Each error names the offending field by its dotted path.

use crate::error::{Error, Result};
use crate::job::plan::random_params;
use crate::job::spec::*;
use crate::scenes::common::section;
use crate::scenes::{drying, uniaxial};
use crate::theory::isotropic::Isotropic;
use crate::theory::target::cauchy_error;

pub fn validate(job: &Job, shape: &crate::geometry::Shape) -> Result<()> {
    let shape = shape.clone();
    let net_dim = match &job.network {
        NetworkSpec::Triangular(_) => 2,
        // RSA fills either: disks in 2D, spheres in 3D
        NetworkSpec::Random(_) => shape.dim(),
        NetworkSpec::Cubic(_) => 3,
        // its nodes' dimension, which admission matched the shape to
        NetworkSpec::Given(_) => shape.dim(),
    };
    if shape.dim() != net_dim {
        return Err(Error::invalid(
            "shape.kind",
            format!(
                "a {} network fills {}D shapes ({}), not a {}",
                network_kind(&job.network),
                net_dim,
                if net_dim == 3 {
                    "box, sphere, cylinder, mesh"
                } else {
                    "rectangle, disk"
                },
                job.shape.as_ref().map_or("shape", shape_kind)
            ),
        ));
    }
    let mut has_angular = false;
    let mut auto_angular = false;
    match &job.network {
        // whole cells and the site count: the estimate, which counts them
        NetworkSpec::Cubic(c) => {
            if c.surface == Surface::Corrected && c.placement == Placement::Corner {
                return Err(Error::invalid(
                    "network.surface",
                    "corner placement already weights its surface springs by element superposition (its Eq. 20 k is the bulk k); \"corrected\" applies to node_centered lattices",
                ));
            }
        }
        NetworkSpec::Random(r) => {
            if r.min_distance >= r.max_distance {
                return Err(Error::invalid(
                    "network.max_distance",
                    format!(
                        "must exceed min_distance ({} >= {}): springs join pairs closer than max_distance and no pair is closer than min_distance",
                        r.min_distance, r.max_distance
                    ),
                ));
            }
            if let Some(seeds) = &r.seeds {
                if r.seed != 0 {
                    return Err(Error::invalid(
                        "network.seeds",
                        "give seed (one network) or seeds (an ensemble), not both",
                    ));
                }
                for (i, s) in seeds.iter().enumerate() {
                    if seeds[..i].contains(s) {
                        return Err(Error::invalid(
                            format!("network.seeds[{i}]"),
                            format!("seed {s} is already in the ensemble: the seeds must differ"),
                        ));
                    }
                }
            }
            match (r.density, r.nodes) {
                (Some(_), None) | (None, Some(_)) => {}
                _ => {
                    return Err(Error::invalid(
                        "network.density",
                        "give exactly one of network.density (nodes per unit volume) and network.nodes (node count)",
                    ))
                }
            }
            if r.surface == Surface::Corrected && net_dim == 2 {
                return Err(Error::invalid(
                    "network.surface",
                    "the random networks' surface layer is fitted in 3D; 2D random networks take surface \"none\"",
                ));
            }
            if r.density != Some(OrAuto::Auto) {
                random_params(r, 1.0).check_reachable(&shape)?;
                if r.surface == Surface::Corrected {
                    // the bulk Eq. 20 and the correction need nodes deeper
                    // than max_distance plus a node spacing
                    let count = random_params(r, 1.0).target(&shape) as f64;
                    let spacing = (shape.measure() / count.max(1.0)).cbrt();
                    let (lo, hi) = shape.bounds();
                    let inner = match shape {
                        crate::geometry::Shape::Cylinder { radius, height } => {
                            radius.min(0.5 * height)
                        }
                        _ => (0..3)
                            .map(|d| 0.5 * (hi[d] - lo[d]))
                            .fold(f64::INFINITY, f64::min),
                    };
                    let need = r.max_distance + spacing;
                    if inner <= need {
                        return Err(Error::invalid(
                            "network.surface",
                            format!(
                                "\"corrected\" calibrates on the nodes deeper than max_distance plus a node spacing ({need:.4}), and this object is {inner:.4} deep at most: use a larger object or surface \"none\""
                            ),
                        ));
                    }
                }
            }
        }
        NetworkSpec::Triangular(t) => match t.angular {
            Some(Angular::Beta(b)) => has_angular = b > 0.0,
            Some(Angular::Mode(AngularMode::Auto)) => {
                has_angular = true;
                auto_angular = true;
            }
            None => {}
        },
        // checked by admission (job/given.rs), its material below
        NetworkSpec::Given(_) => {}
    }
    let given = matches!(&job.network, NetworkSpec::Given(_));
    if given && job.material.youngs_modulus.is_none() && job.material.spring_constant.is_none() {
        // the given constants as they are
    } else {
        validate_material(&job.material, net_dim, has_angular, auto_angular)?;
    }
    if !given && job.material.calibration == Calibration::Scale {
        return Err(Error::invalid(
            "material.calibration",
            "\"scale\" keeps the ratios of a given network's own constants; a generated network's are the generator's: use \"eq20\" or \"homogenized\"",
        ));
    }
    if !given && job.material.calibration == Calibration::VanGelder {
        return Err(Error::invalid(
            "material.calibration",
            "\"van_gelder\" gives each spring k from the tetrahedra around it, and a built network has no tetrahedra: it is for given networks with `tetrahedra`; use \"eq20\" or \"homogenized\"",
        ));
    }
    if net_dim == 2
        && matches!(&job.network, NetworkSpec::Random(_))
        && job.material.calibration == Calibration::Homogenized
    {
        return Err(Error::invalid(
            "material.calibration",
            "\"homogenized\" measures random networks on 3D periodic cells; a 2D random network takes \"eq20\" (its homogenize scene gives the exact tensor)",
        ));
    }
    let auto = match &job.network {
        NetworkSpec::Cubic(c) => (c.spacing == OrAuto::Auto).then_some("network.spacing"),
        NetworkSpec::Random(r) => (r.density == Some(OrAuto::Auto)).then_some("network.density"),
        NetworkSpec::Triangular(_) | NetworkSpec::Given(_) => None,
    };
    match (auto, &job.accuracy) {
        (Some(field), None) => {
            return Err(Error::invalid(
                field,
                "\"auto\" is chosen for the job's accuracy: give accuracy.relative_error, or a number",
            ))
        }
        (None, Some(_)) => {
            return Err(Error::invalid(
                "accuracy",
                "an accuracy target chooses the resolution: give network.spacing (lattices) or network.density (random networks) as \"auto\"",
            ))
        }
        _ => {}
    }
    for (i, scene) in job.scenes.iter().enumerate() {
        let at = format!("scenes[{i}]");
        match scene {
            SceneSpec::Moduli(_) => {}
            SceneSpec::Uniaxial(u) => {
                if matches!(job.shape, Some(ShapeSpec::Mesh(_))) {
                    return Err(Error::invalid(
                        format!("{at}.kind"),
                        "uniaxial compresses a prism against its cross-section, which a mesh has not: load a mesh with the `load` scene (moduli works on any shape)",
                    ));
                }
                if net_dim == 2 && u.axis == "z" {
                    return Err(Error::invalid(
                        format!("{at}.axis"),
                        "a 2D network lies in the x-y plane: load it along x or y",
                    ));
                }
                if net_dim == 2 && !matches!(job.shape, Some(ShapeSpec::Rectangle(_))) {
                    return Err(Error::invalid(
                        format!("{at}.kind"),
                        "uniaxial in 2D loads a strip: the shape must be a rectangle",
                    ));
                }
                let a = axis(&u.axis, &format!("{at}.axis"))?.index();
                if let Some(grip) = u.grip_depth {
                    let (lo, hi) = shape.bounds();
                    uniaxial::check_grip(grip, hi[a] - lo[a]).map_err(|e| e.within(&at))?;
                }
                // a bar along the axis: its cross-section
                section(&shape, a, (a + 1) % net_dim)?;
            }
            SceneSpec::PointForce(pf) => {
                pf.validate(&at)?;
                if !matches!(job.shape, Some(ShapeSpec::Sphere(_))) {
                    return Err(Error::invalid(
                        format!("{at}.kind"),
                        "point_force needs a sphere",
                    ));
                }
            }
            SceneSpec::Homogenize(_) => {}
            SceneSpec::Load(l) => {
                check_load_on(&l.params(&at)?, &shape, &at)?;
            }
            SceneSpec::Modes(m) => {
                check_modes_on(&m.params(&at)?, &shape)?;
            }
            SceneSpec::Dynamic(m) => {
                crate::job::spec::check_dynamic_on(&m.params(&at)?, &shape)?;
            }
            SceneSpec::Drying(d) => {
                if net_dim != 3 {
                    return Err(Error::invalid(
                        format!("{at}.kind"),
                        "drying runs on 3D networks",
                    ));
                }
                if !matches!(job.shape, Some(ShapeSpec::Box(_) | ShapeSpec::Cylinder(_))) {
                    return Err(Error::invalid(
                        format!("{at}.kind"),
                        "drying needs a flat top face: the shape must be a cylinder or a box",
                    ));
                }
                // a base as thick as the object holds every node
                let (lo, hi) = shape.bounds();
                match d.base_depth {
                    Some(b) if b >= hi[2] - lo[2] => {
                        return Err(drying::base_refused(b).within(&at))
                    }
                    _ => {}
                }
            }
            SceneSpec::Cantilever(c) => {
                if !matches!(job.shape, Some(ShapeSpec::Box(_) | ShapeSpec::Rectangle(_))) {
                    return Err(Error::invalid(
                        format!("{at}.kind"),
                        "a cantilever is a bar: the shape must be a box along x (a rectangle along x in 2D)",
                    ));
                }
                if net_dim == 2 && c.direction.contains('z') {
                    return Err(Error::invalid(
                        format!("{at}.direction"),
                        "a 2D cantilever bends in its plane: the force is along -y or +y",
                    ));
                }
            }
        }
    }
    Ok(())
}

fn validate_material(m: &MaterialSpec, dim: usize, has_angular: bool, auto: bool) -> Result<()> {
    match (m.youngs_modulus, m.spring_constant) {
        (Some(_), None) | (None, Some(_)) => {}
        (Some(_), Some(_)) => {
            return Err(Error::invalid(
                "material.spring_constant",
                "give either material.youngs_modulus (k is calibrated by Eq. 20) or material.spring_constant, not both",
            ))
        }
        (None, None) => {
            return Err(Error::invalid(
                "material.youngs_modulus",
                "missing: give material.youngs_modulus (k is calibrated by Eq. 20) or material.spring_constant",
            ))
        }
    }
    if m.calibration == Calibration::Homogenized {
        if m.spring_constant.is_some() {
            return Err(Error::invalid(
                "material.calibration",
                "\"homogenized\" chooses k for a material.youngs_modulus; with material.spring_constant k is given",
            ));
        }
        if has_angular && !auto {
            return Err(Error::invalid(
                "material.calibration",
                "\"homogenized\" scales k and beta together to the bulk's target E; with a numeric network.angular beta is given, so use \"eq20\", or network.angular \"auto\"",
            ));
        }
    }
    let cauchy = Isotropic::cauchy_poisson_ratio(dim);
    match m.poisson_ratio {
        Some(nu) => {
            // (-1, 1) is the schema's; a 3D solid is stable below 1/2
            if dim == 3 && nu >= 0.5 {
                return Err(Error::invalid(
                    "material.poisson_ratio",
                    format!("must lie in (-1, 0.5) for a stable isotropic solid in 3D, got {nu}"),
                ));
            }
            if auto {
                if nu > cauchy + 1e-12 {
                    return Err(Error::invalid(
                        "material.poisson_ratio",
                        format!("angular springs stiffen shear and so lower the Poisson ratio from 1/3: {nu} > 1/3 cannot be reached"),
                    ));
                }
            } else if has_angular {
                return Err(Error::invalid(
                    "material.poisson_ratio",
                    "with a numeric network.angular the Poisson ratio follows from it; set network.angular to \"auto\" to choose the angular constant from material.poisson_ratio instead",
                ));
            } else if (nu - cauchy).abs() > 1e-9 {
                return Err(cauchy_error(dim, nu));
            }
        }
        None => {
            if auto {
                return Err(Error::invalid(
                    "material.poisson_ratio",
                    "missing: network.angular = \"auto\" chooses the angular constant from it",
                ));
            }
        }
    }
    Ok(())
}

pub fn network_kind(n: &NetworkSpec) -> &'static str {
    match n {
        NetworkSpec::Cubic(_) => "cubic",
        NetworkSpec::Random(_) => "random",
        NetworkSpec::Triangular(_) => "triangular",
        NetworkSpec::Given(_) => "given",
    }
}

fn shape_kind(s: &ShapeSpec) -> &'static str {
    match s {
        ShapeSpec::Box(_) => "box",
        ShapeSpec::Sphere(_) => "sphere",
        ShapeSpec::Cylinder(_) => "cylinder",
        ShapeSpec::Rectangle(_) => "rectangle",
        ShapeSpec::Disk(_) => "disk",
        ShapeSpec::Mesh(_) => "mesh",
    }
}
