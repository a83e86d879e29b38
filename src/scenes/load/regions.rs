//! Regions: the node sets a `load` scene's supports and loads act on, and
//! each node's share of its region. A region is a `plane` (within `depth` of
//! the shape's extreme along an axis), a `box`, a `sphere`, a mesh's face
//! `group` (within `depth` of its faces) or a list of `nodes`. The share a
//! force is spread by is the node's area of the region's surface for the
//! surface regions (`plane`, `group`), its volume for the solid ones.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::cells::CellList;
use crate::network::{Lattice, Network};
use crate::scenes::common::{connection_range, Axis};

/// `min` or `max`: which extreme of the shape a plane region is at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Min,
    Max,
}

/// A set of nodes, resolved at admission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    Plane {
        axis: Axis,
        side: Side,
        depth: f64,
    },
    Box {
        min: Vec3,
        max: Vec3,
    },
    Sphere {
        center: Vec3,
        radius: f64,
    },
    /// A mesh's named face group; depth None: one node layer.
    Group {
        group: String,
        depth: Option<f64>,
    },
    Nodes(Vec<u32>),
}

/// How a region's nodes share a force spread over it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Share {
    /// Each node's area of the region's surface: the face sampled on a fine
    /// grid, each sample given to the region's node nearest to it.
    Area,
    /// Each node's volume (its mass over the density).
    Volume,
    /// Each node's mass (gravity).
    Mass,
}

/// Samples per node of a surface region's area (lattices: 8 x 8 per cell).
const SAMPLES_PER_NODE: f64 = 64.0;
/// Most samples of one surface region.
const MAX_SAMPLES: f64 = 4.0e6;

impl Region {
    /// `plane`, `box`, `sphere`, `group` or `nodes`.
    pub fn kind(&self) -> &'static str {
        match self {
            Region::Plane { .. } => "plane",
            Region::Box { .. } => "box",
            Region::Sphere { .. } => "sphere",
            Region::Group { .. } => "group",
            Region::Nodes(_) => "nodes",
        }
    }

    pub fn share(&self) -> Share {
        match self {
            Region::Plane { .. } | Region::Group { .. } => Share::Area,
            _ => Share::Volume,
        }
    }

    /// Node ids are the built network's own: meaningless on another network
    /// (the error estimate's coarser ones).
    pub fn by_id(&self) -> bool {
        matches!(self, Region::Nodes(_))
    }

    /// Refuse, before any network is built, a region the shape shows can
    /// hold no node (`path` is the region's, `scenes[0].loads[1].region`).
    pub fn check_on(&self, shape: &Shape, path: &str) -> Result<()> {
        let (lo, hi) = shape.bounds();
        let dim = shape.dim();
        match self {
            Region::Box { min, max } => {
                if let Some(k) = (0..dim).find(|&k| max[k] < lo[k] || min[k] > hi[k]) {
                    return Err(Error::invalid(
                        format!("{path}.box"),
                        format!(
                            "lies outside the object: {} from {} to {} misses its extent {} to {}",
                            ["x", "y", "z"][k],
                            min[k],
                            max[k],
                            lo[k],
                            hi[k]
                        ),
                    ));
                }
            }
            Region::Sphere { center, radius } => {
                // a lower bound of the distance outside: a sphere it keeps
                // out of the object holds none of its nodes
                let gap = shape.signed_distance(center);
                if gap > *radius {
                    return Err(Error::invalid(
                        format!("{path}.sphere"),
                        format!(
                            "lies outside the object: its centre is {gap:.4} from the surface, more than its radius {radius}"
                        ),
                    ));
                }
            }
            Region::Plane { axis, .. } if axis.index() >= dim => {
                return Err(Error::invalid(
                    format!("{path}.plane.axis"),
                    "a 2D object lies in the x-y plane: use x or y",
                ))
            }
            Region::Group { group, .. } => {
                Region::has_group(shape, group, &format!("{path}.group"))?
            }
            _ => {}
        }
        Ok(())
    }

    /// Refuse a face group the shape does not have: a mesh's groups come
    /// from its file (its summary lists them, so admission knows them before
    /// the mesh is loaded); the built-in shapes have none.
    pub fn has_group(shape: &Shape, group: &str, path: &str) -> Result<()> {
        let Shape::Mesh(m) = shape else {
            return Err(Error::invalid(
                path,
                format!("the shape has no face group {group:?}: a {} has no named face groups (a mesh's come from its file: OBJ groups, glTF mesh names)", shape.kind()),
            ));
        };
        let groups = &m.summary.groups;
        if groups.iter().any(|g| g == group) {
            return Ok(());
        }
        Err(Error::invalid(
            path,
            format!("the mesh has no face group {group:?}; its groups are {groups:?}"),
        ))
    }

    /// The region's nodes, in id order.
    pub fn select(&self, net: &Network, shape: &Shape, path: &str) -> Result<Vec<u32>> {
        let all = 0..net.nodes() as u32;
        let at = |v: &u32| net.pos[*v as usize];
        // bounds are inclusive, by a rounding tolerance: a region that ends
        // on a node layer (a plane region one spacing deep ends on the first
        // layer of the network of twice the spacing) takes the layer
        let (lo, hi) = shape.bounds();
        let tol = 1e-9 * (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
        Ok(match self {
            Region::Plane { axis, side, depth } => {
                let a = axis.index();
                all.filter(|v| match side {
                    Side::Min => at(v)[a] <= lo[a] + depth + tol,
                    Side::Max => at(v)[a] >= hi[a] - depth - tol,
                })
                .collect()
            }
            Region::Box { min, max } => all
                .filter(|v| (0..3).all(|k| at(v)[k] >= min[k] - tol && at(v)[k] <= max[k] + tol))
                .collect(),
            Region::Sphere { center, radius } => all
                .filter(|v| {
                    let p = at(v);
                    let d2 = (0..3).map(|k| (p[k] - center[k]).powi(2)).sum::<f64>();
                    d2.sqrt() <= radius + tol
                })
                .collect(),
            Region::Group { group, depth } => {
                let path = format!("{path}.group");
                Region::has_group(shape, group, &path)?;
                let mesh = shape.mesh().expect("has_group accepts mesh shapes only");
                let dist = all
                    .map(|v| mesh.group_distance(group, &at(&v)))
                    .collect::<std::result::Result<Vec<f64>, _>>()
                    .map_err(|e| Error::invalid(path.as_str(), e.to_string()))?;
                let nearest = dist.iter().copied().fold(f64::INFINITY, f64::min);
                let depth = depth.unwrap_or_else(|| nearest + half_layer(net));
                (0..net.nodes() as u32)
                    .filter(|&v| dist[v as usize] <= depth + tol)
                    .collect()
            }
            Region::Nodes(ids) => {
                if let Some(k) = ids.iter().position(|&v| v as usize >= net.nodes()) {
                    return Err(Error::invalid(
                        format!("{path}.nodes[{k}]"),
                        format!(
                            "node {} does not exist: the network has {} nodes (ids 0 to {})",
                            ids[k],
                            net.nodes(),
                            net.nodes().saturating_sub(1)
                        ),
                    ));
                }
                let mut ids = ids.clone();
                ids.sort_unstable();
                ids.dedup();
                ids
            }
        })
    }

    /// Each node's share of the region (summing to 1), in the order of
    /// `nodes` (non-empty).
    pub fn shares(&self, net: &Network, shape: &Shape, nodes: &[u32]) -> Vec<f64> {
        let weights = match self {
            Region::Plane { axis, side, depth } => {
                plane_areas(net, shape, nodes, axis.index(), *side, *depth)
            }
            Region::Group { group, .. } => match shape.mesh() {
                Some(mesh) => super::faces::parts(net, mesh, group, nodes)
                    .iter()
                    .map(|p| p.area)
                    .collect(),
                None => vec![1.0; nodes.len()],
            },
            _ => nodes.iter().map(|&v| net.mass[v as usize]).collect(),
        };
        let total: f64 = weights.iter().sum();
        if total > 0.0 && total.is_finite() {
            weights.iter().map(|w| w / total).collect()
        } else {
            vec![1.0 / nodes.len() as f64; nodes.len()]
        }
    }
}

/// The default depth of a group region is one node layer: the nodes within
/// this of the group's nearest node. A lattice's next layer lies a spacing
/// further from a flat face, so half a spacing takes the first only; a
/// random network's is the end layer of the other scenes.
pub fn half_layer(net: &Network) -> f64 {
    match net.lattice {
        Lattice::Cubic { a, .. } | Lattice::Triangular { a } => 0.5 * a,
        Lattice::Random { .. } => crate::scenes::common::end_layer(net),
    }
}

/// Each node's area of a plane region's face: the face (the plane at the
/// shape's extreme, where the shape's section at half the region's depth
/// is) sampled on a grid of about [`SAMPLES_PER_NODE`] points per node,
/// aligned with a lattice's cells, each sample given to the region's node
/// nearest it. In 2D the face is a line and the shares are lengths.
fn plane_areas(
    net: &Network,
    shape: &Shape,
    nodes: &[u32],
    a: usize,
    side: Side,
    depth: f64,
) -> Vec<f64> {
    let (lo, hi) = shape.bounds();
    let others: Vec<usize> = (0..net.dim).filter(|&k| k != a).collect();
    let face: f64 = others.iter().map(|&k| hi[k] - lo[k]).product();
    let per = (face / (SAMPLES_PER_NODE * nodes.len() as f64)).powf(1.0 / others.len() as f64);
    let per = per.max((face / MAX_SAMPLES).powf(1.0 / others.len() as f64));
    let step = match net.lattice {
        Lattice::Cubic { a: s, .. } | Lattice::Triangular { a: s } => {
            s / (s / per).round().max(1.0)
        }
        Lattice::Random { .. } => per,
    };
    let counts: Vec<usize> = others
        .iter()
        .map(|&k| (((hi[k] - lo[k]) / step).round() as usize).max(1))
        .collect();
    let plane = match side {
        Side::Min => lo[a],
        Side::Max => hi[a],
    };
    let inward = match side {
        Side::Min => 0.5 * depth,
        Side::Max => -0.5 * depth,
    };
    let pos: Vec<Vec3> = nodes.iter().map(|&v| net.pos[v as usize]).collect();
    let reach = connection_range(net).max(2.0 * step).max(depth);
    let cells = CellList::new(&pos, reach);
    let mut area = vec![0.0; nodes.len()];
    let total: usize = counts.iter().product();
    let cell_area: f64 = others
        .iter()
        .zip(&counts)
        .map(|(&k, &n)| (hi[k] - lo[k]) / n as f64)
        .product();
    for s in 0..total {
        let mut q = [0.0; 3];
        q[a] = plane;
        let mut rest = s;
        for (&k, &n) in others.iter().zip(&counts) {
            let i = rest % n;
            rest /= n;
            q[k] = lo[k] + (i as f64 + 0.5) * (hi[k] - lo[k]) / n as f64;
        }
        let mut inside = q;
        inside[a] += inward;
        if !shape.contains(&inside) {
            continue;
        }
        let near = cells.within(&pos, &q, reach);
        let best = near.iter().min_by(|&&x, &&y| {
            let d = |j: u32| {
                let p = pos[j as usize];
                (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>()
            };
            d(x).total_cmp(&d(y)).then(x.cmp(&y))
        });
        if let Some(&j) = best {
            area[j as usize] += cell_area;
        }
    }
    area
}
