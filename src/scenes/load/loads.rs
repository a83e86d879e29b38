//! Loads and their distribution over the nodes: a total `force` spread over
//! its region's nodes by their share (area for a surface region, volume for a
//! solid one: `regions.rs`), a `pressure` on a mesh's face group, and
//! `gravity`, a body force of each node's mass (`material.density`) times the
//! acceleration.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{Shape, Vec3};
use crate::network::Network;
use crate::solve::bc::BoundaryConditions;

use super::faces;
use super::regions::{Region, Share};

/// One load, resolved at admission; `at` is its path (`scenes[0].loads[1]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Load {
    Force {
        at: String,
        region: Region,
        force: Vec3,
    },
    Pressure {
        at: String,
        group: String,
        pressure: f64,
    },
    Gravity {
        at: String,
        acceleration: Vec3,
    },
}

/// A load as applied, as the result reports it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AppliedLoad {
    /// `force`, `pressure` or `gravity`.
    pub kind: String,
    /// The nodes it acts on.
    pub nodes: usize,
    /// The sum of its nodal forces (k0 a0).
    pub total: Vec3,
    /// How it was spread: `area` (each node's area of the region's surface),
    /// `volume` (each node's volume), `mass` (gravity: each node's mass); a
    /// pressure's is `area`: each node takes the pressure times the
    /// area-weighted normal of the group's faces nearest it (`faces.rs`).
    pub share: Share,
}

/// Add every load's nodal forces to `bc`; returns what each applied.
pub fn apply(
    loads: &[Load],
    net: &Network,
    shape: &Shape,
    bc: &mut BoundaryConditions,
) -> Result<Vec<AppliedLoad>> {
    let d = net.dim;
    let mut out = Vec::with_capacity(loads.len());
    for load in loads {
        let applied = match load {
            Load::Force { at, region, force } => {
                let path = format!("{at}.region");
                let nodes = region.select(net, shape, &path)?;
                if nodes.is_empty() {
                    return Err(empty(&path, region));
                }
                let shares = region.shares(net, shape, &nodes);
                let mut total = [0.0; 3];
                for (&v, w) in nodes.iter().zip(&shares) {
                    let f = force.map(|c| c * w);
                    bc.add_force(v, &f);
                    (0..d).for_each(|c| total[c] += f[c]);
                }
                AppliedLoad {
                    kind: "force".into(),
                    nodes: nodes.len(),
                    total,
                    share: region.share(),
                }
            }
            Load::Pressure {
                at,
                group,
                pressure,
            } => {
                // the group's region (one node layer) takes its faces' forces
                let path = format!("{at}.group");
                let region = Region::Group {
                    group: group.clone(),
                    depth: None,
                };
                let nodes = region.select(net, shape, &path)?;
                if nodes.is_empty() {
                    return Err(empty(&path, &region));
                }
                let mesh = shape.mesh().expect("a group region's shape is a mesh");
                let mut total = [0.0; 3];
                for (&v, part) in nodes.iter().zip(faces::parts(net, mesh, group, &nodes)) {
                    // along the inward normal: against the outward one
                    let f = part.normal.map(|n| -pressure * n);
                    bc.add_force(v, &f);
                    (0..d).for_each(|c| total[c] += f[c]);
                }
                AppliedLoad {
                    kind: "pressure".into(),
                    nodes: nodes.len(),
                    total,
                    share: Share::Area,
                }
            }
            Load::Gravity { acceleration, .. } => {
                let mut total = [0.0; 3];
                for v in 0..net.nodes() {
                    let f = acceleration.map(|g| g * net.mass[v]);
                    bc.add_force(v as u32, &f);
                    (0..d).for_each(|c| total[c] += f[c]);
                }
                AppliedLoad {
                    kind: "gravity".into(),
                    nodes: net.nodes(),
                    total,
                    share: Share::Mass,
                }
            }
        };
        out.push(applied);
    }
    Ok(out)
}

/// A region that selected no node of the built network.
pub fn empty(path: &str, region: &Region) -> Error {
    Error::invalid(
        path,
        format!(
            "selects no node of the network (a {} region): make it larger or move it into the object",
            region.kind()
        ),
    )
}
