//! Networks the user gives (`"network": {"kind": "given"}`): nodes, springs
//! and (2D) angular springs read from the job itself or from a file (msm's
//! JSON, `.npz` and LAMMPS exports, or a LAMMPS data file another tool
//! wrote), checked before any work, and turned into a [`Network`]. The
//! checks refuse, naming the field, with the
//! count of offenders and the first one: springs naming missing nodes,
//! self-springs, zero-length springs, duplicate springs (refused, never
//! merged: a duplicate is a modelling error the user should see), arrays of
//! the wrong length and non-finite or non-positive data.
//!
//! The object's volume (the V of Eq. 19/20) comes, in this order, from the
//! network's tetrahedra (a tet mesh, `cells.rs`), the shape given beside
//! the network, or the convex hull of the nodes ([`hull_measure`]); the
//! result states which.
//!
//! Files: the data and its checks (here), the plan and the result's report
//! (`report.rs`: source, counts, fingerprint, the constants against one
//! uniform k), the convex hull's measure (`hull.rs`), and the readers of
//! msm's JSON (`read.rs`) and npz (`npz.rs`) exports, of LAMMPS data
//! files, msm's or anyone's (`lammps.rs`), and of mesh files
//! (`meshfile.rs` what they share): Gmsh MSH 4.1 (`msh.rs`), TetGen
//! `.node` + `.ele` (`tetgen.rs`), VTU (`vtu.rs`). A mesh's springs are its
//! cells' unique edges, plus the hexahedra's face diagonals by default
//! (`cells.rs`, [`MeshSprings`]). The duplicate springs and the unique
//! edges come from the pairs grouped by their smaller end (`pairs.rs`).

mod cells;
mod hull;
mod lammps;
mod meshfile;
mod msh;
mod npz;
mod pairs;
mod read;
mod report;
#[cfg(test)]
mod tests;
mod tetgen;
mod vtu;

pub use cells::{
    hex_volume, mesh_springs, tet_edges, tet_volume, MeshSprings, HEX_EDGES, HEX_FACE_DIAGONALS,
    TET_EDGES,
};
pub use hull::hull_measure;
pub use lammps::read_lammps;
pub use meshfile::{apply_mesh_springs, mesh_springs_of, CellsReport};
pub use msh::read_msh;
pub use npz::read_npz;
pub use read::{read_file, read_json, FileFormat};
pub use report::*;
pub use tetgen::read_tetgen;
pub use vtu::read_vtu;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::Vec3;
use crate::network::{Angles, Lattice, Network, Springs};

/// A given network's data as read: node ids as given (springs not yet
/// ordered i < j), the optional arrays absent when not given.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GivenData {
    /// 2 or 3.
    pub dim: usize,
    /// Node positions; z = 0 in 2D.
    pub pos: Vec<Vec3>,
    /// Spring ends, as given (u64: an id past the nodes is refused, not
    /// wrapped).
    pub springs: Vec<[u64; 2]>,
    pub spring_constants: Option<Vec<f64>>,
    pub rest_lengths: Option<Vec<f64>>,
    pub masses: Option<Vec<f64>>,
    /// Angular springs `[a, c, b]`: the angle at `c` between its bonds to
    /// `a` and `b` (2D only).
    pub angles: Vec<[u64; 3]>,
    pub angle_constants: Option<Vec<f64>>,
    /// Rest angles (rad); default the angles as given.
    pub rest_angles: Option<Vec<f64>>,
    /// The tetrahedra of a tet mesh network `[a, b, c, d]` (3D only; empty
    /// when the network came without cells): the object's volume is theirs,
    /// and per-edge calibrations read them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tets: Vec<[u64; 4]>,
    /// The hexahedra of a hex mesh file `[c0, ..., c7]` (VTK corner order;
    /// kept apart from `tets`, see `cells.rs`): their volume is the
    /// object's with the tetrahedra's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hexes: Vec<[u64; 8]>,
    /// A mesh file's cells of other types, skipped, by type name.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub skipped_cells: std::collections::BTreeMap<String, u64>,
    /// What a reader did that the result should say (a LAMMPS file's
    /// skipped sections, second-order cells read as their corners).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Where a check's refusal points: the job's field for each array (inline
/// data) or the file's field for all of them, with the array named in the
/// message.
pub struct Fields<'a> {
    /// `network` (inline) or `network.file`.
    pub root: &'a str,
    /// Inline: each array has its own field (`network.springs`).
    pub per_array: bool,
}

impl Fields<'_> {
    fn of(&self, array: &str) -> String {
        if self.per_array {
            format!("{}.{array}", self.root)
        } else {
            self.root.to_string()
        }
    }

    fn refuse(&self, array: &str, message: String) -> Error {
        let msg = if self.per_array {
            message
        } else {
            format!("`{array}`: {message}")
        };
        Error::invalid(self.of(array), msg)
    }
}

/// "3 of 120 springs ...; the first: springs[7] = [3, 200]".
fn offenders(count: usize, of: usize, what: &str, first: String) -> String {
    format!("{count} of {of} {what}; the first: {first}")
}

/// The offenders among items `0..len` (`bad`): their count and the first,
/// counted on every core, with nothing held per offender.
struct Offending {
    count: usize,
    first: Option<usize>,
}

impl Offending {
    fn first(&self) -> Option<&usize> {
        self.first.as_ref()
    }

    fn len(&self) -> usize {
        self.count
    }
}

fn offending(len: usize, bad: impl Fn(&usize) -> bool + Sync) -> Offending {
    use rayon::prelude::*;
    let (count, first) = (0..len)
        .into_par_iter()
        .with_min_len(1 << 14)
        .fold(
            || (0usize, usize::MAX),
            |(c, first), s| {
                if bad(&s) {
                    (c + 1, first.min(s))
                } else {
                    (c, first)
                }
            },
        )
        .reduce(|| (0, usize::MAX), |a, b| (a.0 + b.0, a.1.min(b.1)));
    Offending {
        count,
        first: (count > 0).then_some(first),
    }
}

fn distance(a: &Vec3, b: &Vec3) -> f64 {
    crate::geometry::norm(&crate::geometry::sub(a, b))
}

/// The signed angle at `c` from `a - c` to `b - c` (rad, in (-pi, pi]), as
/// the solver measures it (`solve/angle.rs`).
pub fn angle_at(a: &Vec3, c: &Vec3, b: &Vec3) -> f64 {
    let u = crate::geometry::sub(a, c);
    let v = crate::geometry::sub(b, c);
    let cross = u[0] * v[1] - u[1] * v[0];
    let dot = u[0] * v[0] + u[1] * v[1];
    cross.atan2(dot)
}

impl GivenData {
    /// Every check, before any work; `Ok` means [`GivenData::network`]
    /// builds a network the solvers can take (floppy nodes aside, which
    /// the statistics report).
    pub fn check(&self, f: &Fields) -> Result<()> {
        let n = self.pos.len();
        let m = self.springs.len();
        if !(self.dim == 2 || self.dim == 3) {
            return Err(f.refuse(
                "nodes",
                format!("nodes have 2 or 3 coordinates, not {}", self.dim),
            ));
        }
        if n == 0 {
            return Err(f.refuse("nodes", "the network has no node".into()));
        }
        if m == 0 {
            return Err(f.refuse("springs", "the network has no spring".into()));
        }
        let bad = offending(n, |&v| !self.pos[v].iter().all(|x| x.is_finite()));
        if let Some(&v) = bad.first() {
            return Err(f.refuse(
                "nodes",
                offenders(
                    bad.len(),
                    n,
                    "nodes have a coordinate that is not a finite number",
                    format!("nodes[{v}]"),
                ),
            ));
        }
        // the cells first: the springs may be their edges
        self.check_tets(f)?;
        self.check_hexes(f)?;
        let lengths = [
            (
                "spring_constants",
                self.spring_constants.as_ref(),
                m,
                "springs",
            ),
            ("rest_lengths", self.rest_lengths.as_ref(), m, "springs"),
            ("masses", self.masses.as_ref(), n, "nodes"),
            (
                "angle_constants",
                self.angle_constants.as_ref(),
                self.angles.len(),
                "angles",
            ),
            (
                "rest_angles",
                self.rest_angles.as_ref(),
                self.angles.len(),
                "angles",
            ),
        ];
        for (name, values, want, per) in lengths {
            let Some(values) = values else { continue };
            if values.len() != want {
                return Err(f.refuse(
                    name,
                    format!(
                        "has {} values, and there are {want} {per}: one per {}",
                        values.len(),
                        per.trim_end_matches('s')
                    ),
                ));
            }
            // rest angles are signed (from a to b), constants may be 0
            let bad = offending(values.len(), |&s| {
                let x = values[s];
                match name {
                    "rest_angles" => !x.is_finite(),
                    "angle_constants" => !(x.is_finite() && x >= 0.0),
                    _ => !(x.is_finite() && x > 0.0),
                }
            });
            if let Some(&s) = bad.first() {
                return Err(f.refuse(
                    name,
                    offenders(
                        bad.len(),
                        values.len(),
                        "values are not finite positive numbers (non-negative for angles)",
                        format!("{name}[{s}] = {}", values[s]),
                    ),
                ));
            }
        }
        // ids, self-springs, zero lengths
        let missing = offending(m, |&s| self.springs[s].iter().any(|&v| v >= n as u64));
        if let Some(&s) = missing.first() {
            return Err(f.refuse(
                "springs",
                offenders(
                    missing.len(),
                    m,
                    &format!(
                        "springs name a node that does not exist (there are {n}, ids 0 to {})",
                        n - 1
                    ),
                    format!("springs[{s}] = {:?}", self.springs[s]),
                ),
            ));
        }
        let selfs = offending(m, |&s| self.springs[s][0] == self.springs[s][1]);
        if let Some(&s) = selfs.first() {
            return Err(f.refuse(
                "springs",
                offenders(
                    selfs.len(),
                    m,
                    "springs join a node to itself",
                    format!("springs[{s}] = {:?}", self.springs[s]),
                ),
            ));
        }
        let zero = offending(m, |&s| {
            let [i, j] = self.springs[s];
            distance(&self.pos[i as usize], &self.pos[j as usize]) == 0.0
        });
        if let Some(&s) = zero.first() {
            return Err(f.refuse(
                "springs",
                offenders(
                    zero.len(),
                    m,
                    "springs join two nodes at the same position (zero length)",
                    format!("springs[{s}] = {:?}", self.springs[s]),
                ),
            ));
        }
        // duplicates: the same pair in either order, refused. Counted by
        // each node's larger ends (`pairs.rs`: 4 bytes a spring of a batch);
        // only when there are some, the sort below finds the first
        let mut dups = 0usize;
        let grouped = pairs::by_smaller_end(
            n,
            m,
            |f| {
                for &[i, j] in &self.springs {
                    f(i.min(j) as u32, i.max(j) as u32)
                }
            },
            |_, js| dups += js.windows(2).filter(|w| w[0] == w[1]).count(),
        );
        if grouped.is_none() || dups > 0 {
            self.check_duplicates(f)?;
        }
        // angles
        let p = self.angles.len();
        if p > 0 {
            if self.dim != 2 {
                return Err(f.refuse(
                    "angles",
                    "angular springs are for 2D networks (nodes with 2 coordinates)".into(),
                ));
            }
            if self.angle_constants.is_none() {
                return Err(f.refuse(
                    "angle_constants",
                    "angular springs need their constants (beta per angle, k0 a0^2 per rad^2)"
                        .into(),
                ));
            }
            let bad = offending(p, |&t| {
                let [a, c, b] = self.angles[t];
                a >= n as u64 || b >= n as u64 || c >= n as u64 || a == c || b == c || a == b
            });
            if let Some(&t) = bad.first() {
                return Err(f.refuse(
                    "angles",
                    offenders(
                        bad.len(),
                        p,
                        &format!("angles name a node that does not exist (there are {n}) or a node twice"),
                        format!("angles[{t}] = {:?}", self.angles[t]),
                    ),
                ));
            }
            let flat = offending(p, |&t| {
                let [a, c, b] = self.angles[t].map(|v| self.pos[v as usize]);
                distance(&a, &c) == 0.0 || distance(&b, &c) == 0.0
            });
            if let Some(&t) = flat.first() {
                return Err(f.refuse(
                    "angles",
                    offenders(
                        flat.len(),
                        p,
                        "angles have an arm of zero length",
                        format!("angles[{t}] = {:?}", self.angles[t]),
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The duplicate springs, by a sort of all the pairs: their count and
    /// the first spring that repeats an earlier one.
    fn check_duplicates(&self, f: &Fields) -> Result<()> {
        let m = self.springs.len();
        let mut pairs: Vec<(u64, u64, usize)> = self
            .springs
            .iter()
            .enumerate()
            .map(|(s, &[i, j])| (i.min(j), i.max(j), s))
            .collect();
        pairs.sort_unstable();
        let mut dups = 0;
        let mut first: Option<(usize, usize)> = None;
        for w in pairs.windows(2) {
            if (w[0].0, w[0].1) == (w[1].0, w[1].1) {
                dups += 1;
                let (a, b) = (w[0].2.min(w[1].2), w[0].2.max(w[1].2));
                if first.is_none_or(|(_, fb)| b < fb) {
                    first = Some((a, b));
                }
            }
        }
        if let Some((a, b)) = first {
            return Err(f.refuse(
                "springs",
                offenders(
                    dups,
                    m,
                    "springs repeat an earlier spring's pair of nodes (duplicates are refused, not merged: give each pair once, with the sum of the constants if both were meant)",
                    format!("springs[{b}] = {:?} repeats springs[{a}]", self.springs[b]),
                ),
            ));
        }
        Ok(())
    }

    /// The tetrahedra's checks: 3D only, every corner a node, four distinct
    /// corners, a volume above 1e-12 of the nodes' box (a flat or inverted
    /// cell would give a wrong V).
    fn check_tets(&self, f: &Fields) -> Result<()> {
        let q = self.tets.len();
        if q == 0 {
            return Ok(());
        }
        let n = self.pos.len();
        if self.dim != 3 {
            return Err(f.refuse(
                "tetrahedra",
                "tetrahedra are for 3D networks (nodes with 3 coordinates)".into(),
            ));
        }
        let bad = offending(q, |&t| {
            let c = self.tets[t];
            c.iter().any(|&v| v >= n as u64) || (0..4).any(|a| (a + 1..4).any(|b| c[a] == c[b]))
        });
        if let Some(&t) = bad.first() {
            return Err(f.refuse(
                "tetrahedra",
                offenders(
                    bad.len(),
                    q,
                    &format!(
                        "tetrahedra name a node that does not exist (there are {n}) or a node twice"
                    ),
                    format!("tetrahedra[{t}] = {:?}", self.tets[t]),
                ),
            ));
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &self.pos {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let box_volume = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
        let flat = offending(q, |&t| {
            tet_volume(&self.pos, &self.tets[t]).abs() <= 1e-12 * box_volume
        });
        if let Some(&t) = flat.first() {
            return Err(f.refuse(
                "tetrahedra",
                offenders(
                    flat.len(),
                    q,
                    "tetrahedra are flat (their four corners in one plane: volume 0)",
                    format!("tetrahedra[{t}] = {:?}", self.tets[t]),
                ),
            ));
        }
        Ok(())
    }

    /// The hexahedra's checks, as the tetrahedra's: 3D, eight distinct
    /// existing corners, a volume (six tetrahedra) above 1e-12 of the box.
    fn check_hexes(&self, f: &Fields) -> Result<()> {
        let q = self.hexes.len();
        if q == 0 {
            return Ok(());
        }
        let n = self.pos.len();
        if self.dim != 3 {
            return Err(f.refuse(
                "hexahedra",
                "hexahedra are for 3D networks (nodes with 3 coordinates)".into(),
            ));
        }
        let bad = (0..q).filter(|&h| {
            let c = self.hexes[h];
            c.iter().any(|&v| v >= n as u64) || (0..8).any(|a| (a + 1..8).any(|b| c[a] == c[b]))
        });
        let (count, first) = bad.fold((0, None), |(k, f), h| (k + 1, f.or(Some(h))));
        if let Some(h) = first {
            return Err(f.refuse(
                "hexahedra",
                offenders(
                    count,
                    q,
                    &format!(
                        "hexahedra name a node that does not exist (there are {n}) or a node twice"
                    ),
                    format!("hexahedra[{h}] = {:?}", self.hexes[h]),
                ),
            ));
        }
        let box_volume = {
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for p in &self.pos {
                for c in 0..3 {
                    lo[c] = lo[c].min(p[c]);
                    hi[c] = hi[c].max(p[c]);
                }
            }
            (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
        };
        let flat =
            (0..q).filter(|&h| hex_volume(&self.pos, &self.hexes[h]).abs() <= 1e-12 * box_volume);
        let (count, first) = flat.fold((0, None), |(k, f), h| (k + 1, f.or(Some(h))));
        if let Some(h) = first {
            return Err(f.refuse(
                "hexahedra",
                offenders(
                    count,
                    q,
                    "hexahedra are flat (volume 0)",
                    format!("hexahedra[{h}] = {:?}", self.hexes[h]),
                ),
            ));
        }
        Ok(())
    }

    /// The cells' total volume (tetrahedra and hexahedra), None without
    /// cells.
    pub fn cells_volume(&self) -> Option<f64> {
        (!self.tets.is_empty() || !self.hexes.is_empty()).then(|| {
            let t: f64 = self
                .tets
                .iter()
                .map(|t| tet_volume(&self.pos, t).abs())
                .sum();
            let h: f64 = self
                .hexes
                .iter()
                .map(|h| hex_volume(&self.pos, h).abs())
                .sum();
            t + h
        })
    }

    /// Each node's share of the cells around it, times `density`: a
    /// quarter of each tetrahedron's volume, an eighth of each hexahedron's.
    /// None without cells, or when a node is on none (it would get no mass).
    pub fn cell_masses(&self, density: f64) -> Option<Vec<f64>> {
        if self.tets.is_empty() && self.hexes.is_empty() {
            return None;
        }
        let mut m = vec![0.0; self.pos.len()];
        for t in &self.tets {
            let share = density * tet_volume(&self.pos, t).abs() / 4.0;
            for &v in t {
                m[v as usize] += share;
            }
        }
        for h in &self.hexes {
            let share = density * hex_volume(&self.pos, h).abs() / 8.0;
            for &v in h {
                m[v as usize] += share;
            }
        }
        m.iter().all(|&x| x > 0.0).then_some(m)
    }

    /// The network of checked data, with the object's `volume` (or area);
    /// masses default to each node's share of the cells around it (see
    /// [`Self::cell_masses`]), else `density` V / N each, constants to 1, rest lengths
    /// and angles to the given geometry. Its reference spring constant is
    /// the mean of the given constants (1 without them).
    pub fn network(&self, volume: f64, density: f64) -> Network {
        let n = self.pos.len();
        let mut springs = Springs::default();
        for (s, &[i, j]) in self.springs.iter().enumerate() {
            let (i, j) = (i as u32, j as u32);
            let k = self.spring_constants.as_ref().map_or(1.0, |k| k[s]);
            let rest = self.rest_lengths.as_ref().map_or_else(
                || distance(&self.pos[i as usize], &self.pos[j as usize]),
                |r| r[s],
            );
            springs.push(i, j, k, rest);
        }
        let mut angles = Angles::default();
        for (t, &[a, c, b]) in self.angles.iter().enumerate() {
            angles.center.push(c as u32);
            angles.a.push(a as u32);
            angles.b.push(b as u32);
            angles
                .beta
                .push(self.angle_constants.as_ref().map_or(0.0, |k| k[t]));
            angles.rest.push(self.rest_angles.as_ref().map_or_else(
                || {
                    angle_at(
                        &self.pos[a as usize],
                        &self.pos[c as usize],
                        &self.pos[b as usize],
                    )
                },
                |r| r[t],
            ));
        }
        let spring_constant = self
            .spring_constants
            .as_ref()
            .map_or(1.0, |k| k.iter().sum::<f64>() / k.len() as f64);
        let (lo, hi) = springs
            .rest
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
        Network {
            dim: self.dim,
            pos: self.pos.clone(),
            mass: self.masses.clone().unwrap_or_else(|| {
                self.cell_masses(density)
                    .unwrap_or_else(|| vec![density * volume / n as f64; n])
            }),
            surface: vec![false; n],
            springs,
            angles,
            volume,
            spring_constant,
            angular_constant: 0.0,
            // no closed form: treated as a disordered network, its range
            // the longest spring
            lattice: Lattice::Random {
                min_distance: lo,
                max_distance: hi,
            },
        }
    }
}
