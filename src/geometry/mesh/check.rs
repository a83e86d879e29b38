//! The check every mesh passes before any work, in this order, each refusal
//! with its count and the first offender's position: the triangle limit, at
//! least 4 triangles, finite coordinates; vertices at the same coordinates
//! merged; degenerate triangles (area at most [`DEGENERATE`] times the
//! squared bounding-box diagonal, or a repeated vertex); open edges (of one
//! triangle) and non-manifold ones (of three or more); orientation, made
//! consistent across every edge by flipping whole components (refused where
//! no flip can, as on a Moebius strip);
//! components that enclose no volume; triangles that cross one another
//! (`overlap`). Then nesting: a component
//! inside an odd number of others is a hole. Each component is oriented so
//! that its normals point away from the material (out of a body, into a
//! hole), and one that was inside-out is flipped with a note.

use rustc_hash::FxHashMap;

use super::error::{at, MeshError, Problem};
use super::query::Index;
use super::read::{too_many, Format};
use super::{Component, Mesh};
use crate::geometry::Vec3;

/// A degenerate triangle's area, relative to the squared bounding-box
/// diagonal.
pub const DEGENERATE: f64 = 1e-14;

/// A component's enclosed volume below this times its bounding box's volume
/// is none (a flat sheet folded onto itself).
pub const ZERO_VOLUME: f64 = 1e-9;

/// A mesh as a reader makes it.
pub(crate) struct Raw {
    pub format: Format,
    pub vertices: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub group: Vec<u32>,
    pub group_names: Vec<String>,
}

pub(crate) fn checked(raw: Raw, max_triangles: usize) -> Result<Mesh, MeshError> {
    let Raw {
        format,
        vertices,
        mut triangles,
        group,
        group_names,
    } = raw;
    let nt = triangles.len();
    too_many(nt as u64, max_triangles, "the mesh has")?;
    if nt < 4 {
        return Err(MeshError::new(
            Problem::TooFew,
            format!("the mesh has {nt} triangles; a closed surface needs at least 4"),
        ));
    }
    debug_assert_eq!(group.len(), nt);
    if let Some(bad) = triangles
        .iter()
        .flatten()
        .find(|&&v| v as usize >= vertices.len())
    {
        return Err(MeshError::format(format!(
            "a triangle names vertex {bad}, past the {} vertices",
            vertices.len()
        )));
    }
    // non-finite coordinates (of the vertices triangles use)
    let mut used = vec![false; vertices.len()];
    for &v in triangles.iter().flatten() {
        used[v as usize] = true;
    }
    let bad: Vec<usize> = (0..vertices.len())
        .filter(|&v| used[v] && vertices[v].iter().any(|c| !c.is_finite()))
        .collect();
    if let Some(&first) = bad.first() {
        let p = vertices[first];
        return Err(MeshError::new(
            Problem::NonFinite,
            format!(
                "{} vertices have a non-finite coordinate (NaN or infinite), the first (vertex {first}) is [{}, {}, {}]",
                bad.len(),
                p[0],
                p[1],
                p[2]
            ),
        ));
    }
    // merge vertices at the same coordinates (-0 and 0 alike)
    let mut merged: Vec<Vec3> = Vec::new();
    let mut map = vec![u32::MAX; vertices.len()];
    {
        let mut seen: FxHashMap<[u64; 3], u32> = FxHashMap::default();
        for v in 0..vertices.len() {
            if !used[v] {
                continue;
            }
            let key = vertices[v].map(|c| (c + 0.0).to_bits());
            map[v] = *seen.entry(key).or_insert_with(|| {
                merged.push(vertices[v]);
                (merged.len() - 1) as u32
            });
        }
    }
    for t in &mut triangles {
        *t = t.map(|v| map[v as usize]);
    }
    let vertices = merged;
    let bounds = bounds_of(vertices.iter());
    let diag2: f64 = (0..3).map(|d| (bounds.1[d] - bounds.0[d]).powi(2)).sum();
    // degenerate triangles
    let degenerate: Vec<usize> = (0..nt)
        .filter(|&t| {
            let [a, b, c] = triangles[t];
            a == b || b == c || a == c || area(&vertices, &triangles[t]) <= DEGENERATE * diag2
        })
        .collect();
    if let Some(&first) = degenerate.first() {
        return Err(MeshError::new(
            Problem::Degenerate,
            format!(
                "{} triangles are degenerate (area at most {DEGENERATE:e} of the squared bounding-box diagonal, or a repeated vertex), the first (triangle {first}) at {}",
                degenerate.len(),
                at(&centroid(&vertices, &triangles[first]))
            ),
        ));
    }
    // edges: (low, high) -> the triangles using it and whether each runs low -> high
    let mut edges: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(3 * nt);
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), t as u32, a < b));
        }
    }
    edges.sort_unstable();
    let mut open = (0usize, None);
    let mut non_manifold = (0usize, None);
    let mut neighbours: Vec<(u32, u32, bool)> = Vec::with_capacity(3 * nt / 2);
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        let mid = || midpoint(&vertices, edges[i].0, edges[i].1);
        match j - i {
            1 => {
                open.0 += 1;
                open.1 = open.1.or_else(|| Some(mid()));
            }
            2 => neighbours.push((edges[i].2, edges[i + 1].2, edges[i].3 == edges[i + 1].3)),
            _ => {
                non_manifold.0 += 1;
                non_manifold.1 = non_manifold.1.or_else(|| Some(mid()));
            }
        }
        i = j;
    }
    if let (n, Some(p)) = open {
        return Err(MeshError::new(
            Problem::OpenEdges,
            format!(
                "the mesh is not closed: {n} open edges (of one triangle only), the first at {}",
                at(&p)
            ),
        ));
    }
    if let (n, Some(p)) = non_manifold {
        return Err(MeshError::new(
            Problem::NonManifold,
            format!(
                "the mesh is non-manifold: {n} edges shared by three or more triangles, the first at {}",
                at(&p)
            ),
        ));
    }
    // orientation: flip[t] so that every edge runs both ways
    let mut adjacency: Vec<Vec<(u32, bool)>> = vec![Vec::new(); nt];
    for &(a, b, same) in &neighbours {
        adjacency[a as usize].push((b, same));
        adjacency[b as usize].push((a, same));
    }
    let mut flip = vec![false; nt];
    let mut component = vec![u32::MAX; nt];
    let mut members: Vec<Vec<u32>> = Vec::new();
    let mut conflicts = (0usize, None);
    for seed in 0..nt {
        if component[seed] != u32::MAX {
            continue;
        }
        let c = members.len() as u32;
        let mut list = vec![seed as u32];
        component[seed] = c;
        let mut k = 0;
        while k < list.len() {
            let t = list[k] as usize;
            k += 1;
            for &(u, same) in &adjacency[t] {
                let want = flip[t] ^ same;
                if component[u as usize] == u32::MAX {
                    component[u as usize] = c;
                    flip[u as usize] = want;
                    list.push(u);
                } else if flip[u as usize] != want && t < u as usize {
                    conflicts.0 += 1;
                    conflicts.1 = conflicts
                        .1
                        .or_else(|| Some(centroid(&vertices, &triangles[t])));
                }
            }
        }
        members.push(list);
    }
    if let (n, Some(p)) = conflicts {
        return Err(MeshError::new(
            Problem::Orientation,
            format!(
                "the mesh cannot be oriented: {n} edges join triangles of opposite orientation that no flip of whole components reconciles (a one-sided surface), the first near {}",
                at(&p)
            ),
        ));
    }
    for t in 0..nt {
        if flip[t] {
            triangles[t].swap(1, 2);
        }
    }
    // volumes, and components that enclose none
    let mut volume = vec![0.0; members.len()];
    for t in 0..nt {
        volume[component[t] as usize] += signed_volume(&vertices, &triangles[t]);
    }
    for (c, list) in members.iter().enumerate() {
        let b = bounds_of(
            list.iter()
                .flat_map(|&t| triangles[t as usize])
                .map(|v| &vertices[v as usize]),
        );
        let box_volume: f64 = (0..3).map(|d| b.1[d] - b.0[d]).product();
        if volume[c].abs() <= ZERO_VOLUME * box_volume || volume[c] == 0.0 {
            return Err(MeshError::new(
                Problem::ZeroVolume,
                format!(
                    "the mesh encloses no volume: its closed surface of {} triangles near {} is flat (volume {:.3e})",
                    list.len(),
                    at(&b.0),
                    volume[c]
                ),
            ));
        }
    }
    super::overlap::check(&vertices, &triangles, diag2)?;
    // nesting: how many other components hold a vertex of each
    let index = Index::new(&vertices, &triangles, &bounds);
    let depth: Vec<usize> = members
        .iter()
        .enumerate()
        .map(|(c, list)| {
            let v = vertices[triangles[list[0] as usize][0] as usize];
            index.holders(&vertices, &triangles, &component, c as u32, &v)
        })
        .collect();
    let mut notes = Vec::new();
    let mut components = Vec::with_capacity(members.len());
    for (c, list) in members.iter().enumerate() {
        let hole = depth[c] % 2 == 1;
        // a body's volume is positive with outward normals, a hole's negative
        if (volume[c] > 0.0) == hole {
            for &t in list {
                triangles[t as usize].swap(1, 2);
            }
            volume[c] = -volume[c];
            notes.push(if members.len() == 1 {
                "the mesh was inside-out (its normals pointed inwards) and is flipped".to_string()
            } else {
                format!(
                    "component {c} ({} triangles{}) was inside-out and is flipped",
                    list.len(),
                    if hole { ", a hole" } else { "" }
                )
            });
        }
        components.push(Component {
            triangles: list.len(),
            hole,
            volume: volume[c].abs(),
        });
    }
    let total: f64 = volume.iter().sum();
    let area_total: f64 = triangles.iter().map(|t| area(&vertices, t)).sum();
    // the index again: the flips changed the crossings' signs
    let index = Index::new(&vertices, &triangles, &bounds);
    Ok(Mesh {
        format,
        distance: super::query::Distance::new(&vertices, &triangles, &group, group_names.len()),
        vertices,
        triangles,
        group,
        group_names,
        notes,
        components,
        volume: total,
        area: area_total,
        bounds,
        index,
    })
}

pub(crate) fn bounds_of<'a>(points: impl Iterator<Item = &'a Vec3>) -> (Vec3, Vec3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    (lo, hi)
}

fn sub(a: &Vec3, b: &Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn cross(a: &Vec3, b: &Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn area(v: &[Vec3], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|i| v[i as usize]);
    0.5 * crate::geometry::norm(&cross(&sub(&b, &a), &sub(&c, &a)))
}

fn signed_volume(v: &[Vec3], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|i| v[i as usize]);
    let n = cross(&b, &c);
    (a[0] * n[0] + a[1] * n[1] + a[2] * n[2]) / 6.0
}

pub(crate) fn centroid(v: &[Vec3], t: &[u32; 3]) -> Vec3 {
    let [a, b, c] = t.map(|i| v[i as usize]);
    std::array::from_fn(|d| (a[d] + b[d] + c[d]) / 3.0)
}

fn midpoint(v: &[Vec3], a: u32, b: u32) -> Vec3 {
    let (a, b) = (v[a as usize], v[b as usize]);
    std::array::from_fn(|d| 0.5 * (a[d] + b[d]))
}
