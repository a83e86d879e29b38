//! Networks the user gives (`"network": {"kind": "given"}`): nodes, springs
//! and (2D) angular springs read from the job itself or from a file msm
//! exported (its JSON and `.npz` artifacts), checked before any work, and
//! turned into a [`Network`]. The checks refuse, naming the field, with the
//! count of offenders and the first one: springs naming missing nodes,
//! self-springs, zero-length springs, duplicate springs (refused, never
//! merged: a duplicate is a modelling error the user should see), arrays of
//! the wrong length and non-finite or non-positive data.
//!
//! The object's volume (the V of Eq. 19/20) comes from the shape given
//! beside the network or, without one, from the convex hull of the nodes
//! ([`hull_measure`]); the result states which.

use std::io::Read;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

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
        let bad: Vec<usize> = (0..n)
            .filter(|&v| !self.pos[v].iter().all(|x| x.is_finite()))
            .collect();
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
            let bad: Vec<usize> = (0..values.len())
                .filter(|&s| !(values[s].is_finite() && values[s] > 0.0))
                .collect();
            // rest angles are signed (from a to b), constants may be 0
            let bad: Vec<usize> = if name == "rest_angles" {
                (0..values.len())
                    .filter(|&s| !values[s].is_finite())
                    .collect()
            } else if name == "angle_constants" {
                (0..values.len())
                    .filter(|&s| !(values[s].is_finite() && values[s] >= 0.0))
                    .collect()
            } else {
                bad
            };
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
        let missing: Vec<usize> = (0..m)
            .filter(|&s| self.springs[s].iter().any(|&v| v >= n as u64))
            .collect();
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
        let selfs: Vec<usize> = (0..m)
            .filter(|&s| self.springs[s][0] == self.springs[s][1])
            .collect();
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
        let zero: Vec<usize> = (0..m)
            .filter(|&s| {
                let [i, j] = self.springs[s];
                distance(&self.pos[i as usize], &self.pos[j as usize]) == 0.0
            })
            .collect();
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
        // duplicates: the same pair in either order, refused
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
            let bad: Vec<usize> = (0..p)
                .filter(|&t| {
                    let [a, c, b] = self.angles[t];
                    a >= n as u64 || b >= n as u64 || c >= n as u64 || a == c || b == c || a == b
                })
                .collect();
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
            let flat: Vec<usize> = (0..p)
                .filter(|&t| {
                    let [a, c, b] = self.angles[t].map(|v| self.pos[v as usize]);
                    distance(&a, &c) == 0.0 || distance(&b, &c) == 0.0
                })
                .collect();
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

    /// The network of checked data, with the object's `volume` (or area);
    /// masses default to `density` V / N each, constants to 1, rest lengths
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
            mass: self
                .masses
                .clone()
                .unwrap_or_else(|| vec![density * volume / n as f64; n]),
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

/// Where a given network's data is: in the plan (inline), or in a file
/// read again, its digest verified, by every run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GivenSource {
    Inline {
        data: GivenData,
    },
    File {
        /// The file read (absolute).
        path: PathBuf,
        /// As the job named it.
        file: String,
        /// SHA-256 of the file's content, lowercase hex.
        sha256: String,
        format: FileFormat,
    },
}

/// Where the object's volume (the V of Eq. 19/20) came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeSource {
    /// The `shape` given beside the network.
    Shape,
    /// The convex hull of the nodes (no shape given).
    ConvexHull,
}

/// A given network as admitted: its source, counts and volume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GivenPlan {
    pub source: GivenSource,
    pub dim: usize,
    pub nodes: usize,
    pub springs: usize,
    pub angles: usize,
    pub volume: f64,
    pub volume_source: VolumeSource,
    /// Mass density, for the default masses.
    pub density: f64,
    /// Masses were given (they are then part of the fingerprint).
    #[serde(default)]
    pub masses: bool,
}

/// What a result says of the given network it ran on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GivenReport {
    /// `inline` or `file`.
    pub source: String,
    /// The file as the job named it, its format (`json`, `npz`) and its
    /// content's SHA-256.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<FileFormat>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file_sha256: Option<String>,
    pub dimension: usize,
    pub nodes: usize,
    pub springs: usize,
    pub angular_springs: usize,
    /// `sha256:<hex>` of the network's canonical form as given (defaults
    /// applied, before calibration; [`fingerprint`]).
    pub fingerprint: String,
    /// The V of Eq. 19/20 and where it came from (`shape` or
    /// `convex_hull`): E is inversely proportional to it.
    pub volume: f64,
    pub volume_source: VolumeSource,
    /// How far the given constants are from one uniform k with the same
    /// Eq. 20 modulus.
    pub constants: ConstantsReport,
    /// The Cauchy relation, for a network of central springs only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cauchy: Option<String>,
}

/// The given spring constants against the uniform k that gives the same
/// Eq. 20 E, k_uniform = sum k L^2 / sum L^2: how wrong one k for all
/// springs (the `eq20` calibration) is for this network's own constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstantsReport {
    /// sum k L^2 / sum L^2 (k0).
    pub uniform_equivalent: f64,
    /// k_s / k_uniform over the springs: least, largest, and the standard
    /// deviation (0 for uniform constants).
    pub ratio_min: f64,
    pub ratio_max: f64,
    pub ratio_std: f64,
}

impl ConstantsReport {
    pub fn of(net: &Network) -> ConstantsReport {
        let sp = &net.springs;
        let (mut kl2, mut l2) = (0.0, 0.0);
        for s in 0..sp.len() {
            let r2 = sp.rest[s] * sp.rest[s];
            kl2 += sp.k[s] * r2;
            l2 += r2;
        }
        let ku = kl2 / l2;
        let m = sp.len().max(1) as f64;
        let (mut lo, mut hi, mut sum, mut sq) = (f64::INFINITY, 0.0f64, 0.0, 0.0);
        for &k in &sp.k {
            let r = k / ku;
            lo = lo.min(r);
            hi = hi.max(r);
            sum += r;
            sq += r * r;
        }
        let mean = sum / m;
        ConstantsReport {
            uniform_equivalent: ku,
            ratio_min: lo,
            ratio_max: hi,
            ratio_std: (sq / m - mean * mean).max(0.0).sqrt(),
        }
    }
}

impl GivenPlan {
    /// The data, from the plan or read again from its file (which must
    /// still hold the content admitted), checked again.
    pub fn data(&self) -> Result<GivenData> {
        match &self.source {
            GivenSource::Inline { data } => Ok(data.clone()),
            GivenSource::File { path, sha256, .. } => {
                let field = "network.file";
                let now = file_sha256(path, field)?;
                if &now != sha256 {
                    return Err(Error::failed(
                        "build",
                        format!(
                            "the network file {} changed since the job was admitted (sha256 {now}, admitted {sha256})",
                            path.display()
                        ),
                    ));
                }
                let (data, _) = read_file(path, field, self.nodes as u64, self.springs as u64)?;
                data.check(&Fields {
                    root: field,
                    per_array: false,
                })?;
                Ok(data)
            }
        }
    }

    /// The network, constants as given.
    pub fn build(&self) -> Result<Network> {
        Ok(self.data()?.network(self.volume, self.density))
    }

    /// What a result says of the network: `net` as [`GivenPlan::build`]
    /// made it (before calibration).
    pub fn report(&self, net: &Network) -> GivenReport {
        let (source, file, format, file_sha256) = match &self.source {
            GivenSource::Inline { .. } => ("inline", None, None, None),
            GivenSource::File {
                file,
                sha256,
                format,
                ..
            } => (
                "file",
                Some(file.clone()),
                Some(*format),
                Some(sha256.clone()),
            ),
        };
        GivenReport {
            source: source.into(),
            file,
            format,
            file_sha256,
            dimension: net.dim,
            nodes: net.nodes(),
            springs: net.springs.len(),
            angular_springs: net.angles.len(),
            fingerprint: format!("sha256:{}", fingerprint(net, self.masses)),
            volume: self.volume,
            volume_source: self.volume_source,
            constants: ConstantsReport::of(net),
            cauchy: net.angles.is_empty().then(|| {
                format!(
                    "central springs only: the Born moduli's isotropic projection has the Cauchy Poisson ratio {} whatever the constants (docs/physics.md 2); another nu needs angular springs (2D)",
                    if net.dim == 3 { "1/4" } else { "1/3" }
                )
            }),
        }
    }
}

/// SHA-256 of a file, streamed, lowercase hex.
pub fn file_sha256(path: &Path, field: &str) -> Result<String> {
    let mut file = std::fs::File::open(path).map_err(|e| {
        Error::invalid(
            field,
            format!("cannot open the network file {}: {e}", path.display()),
        )
    })?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = file
            .read(&mut buf)
            .map_err(|e| Error::invalid(field, format!("cannot read the network file: {e}")))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// SHA-256 of a network's canonical form, lowercase hex: the dimension and
/// counts, then the positions (`dim` coordinates each), the springs (i, j,
/// k, rest), the masses (`with_masses`: when they were given; default
/// masses follow the volume, not the content) and the angles (centre, a,
/// b, beta, rest), every number little-endian (ids u32, values f64 bits).
/// Two networks with the same fingerprint are the same to the bit.
pub fn fingerprint(net: &Network, with_masses: bool) -> String {
    let mut h = Sha256::new();
    h.update(b"msm-network-v1");
    h.update([u8::from(with_masses)]);
    for c in [net.dim, net.nodes(), net.springs.len(), net.angles.len()] {
        h.update((c as u64).to_le_bytes());
    }
    let f = |h: &mut Sha256, x: f64| h.update(x.to_le_bytes());
    for p in &net.pos {
        for &x in &p[..net.dim] {
            f(&mut h, x);
        }
    }
    let sp = &net.springs;
    for s in 0..sp.len() {
        h.update(sp.i[s].to_le_bytes());
        h.update(sp.j[s].to_le_bytes());
        f(&mut h, sp.k[s]);
        f(&mut h, sp.rest[s]);
    }
    if with_masses {
        for &m in &net.mass {
            f(&mut h, m);
        }
    }
    let an = &net.angles;
    for t in 0..an.len() {
        for v in [an.center[t], an.a[t], an.b[t]] {
            h.update(v.to_le_bytes());
        }
        f(&mut h, an.beta[t]);
        f(&mut h, an.rest[t]);
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Volume (3D) or area (2D) of the nodes' convex hull; None when the nodes
/// span no volume (all coplanar, or collinear in 2D) or the hull fails.
pub fn hull_measure(dim: usize, pos: &[Vec3]) -> Option<f64> {
    let v = if dim == 2 {
        hull_area(pos)
    } else {
        let points: Vec<parry3d_f64::math::Point<f64>> = pos
            .iter()
            .map(|p| parry3d_f64::math::Point::new(p[0], p[1], p[2]))
            .collect();
        // quickhull on degenerate input may panic inside parry: a refusal,
        // never a panic of the job
        let hull =
            std::panic::catch_unwind(|| parry3d_f64::transformation::try_convex_hull(&points).ok())
                .ok()
                .flatten()?;
        let (v, t) = hull;
        let c = v
            .iter()
            .fold([0.0; 3], |c, p| [c[0] + p.x, c[1] + p.y, c[2] + p.z]);
        let c = c.map(|x| x / v.len().max(1) as f64);
        t.iter()
            .map(|tri| {
                let [a, b, d] = tri.map(|i| {
                    let p = v[i as usize];
                    [p.x - c[0], p.y - c[1], p.z - c[2]]
                });
                (a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0])
                    + a[2] * (b[0] * d[1] - b[1] * d[0]))
                    / 6.0
            })
            .sum::<f64>()
            .abs()
    };
    (v.is_finite() && v > 0.0).then_some(v)
}

/// Area of the 2D convex hull (Andrew's monotone chain).
fn hull_area(pos: &[Vec3]) -> f64 {
    let mut p: Vec<[f64; 2]> = pos.iter().map(|q| [q[0], q[1]]).collect();
    p.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    p.dedup();
    if p.len() < 3 {
        return 0.0;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let k = hull.len();
    (0..k)
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % k]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// The formats a network file may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FileFormat {
    /// msm's JSON artifact.
    Json,
    /// msm's `.npz` artifact.
    Npz,
}

/// Read a network file (msm's JSON or `.npz` artifact; the format from its
/// first bytes), refusing a claimed count beyond `max_nodes` or
/// `max_springs` before reading the arrays (`.npz`: from its headers).
pub fn read_file(
    path: &Path,
    field: &str,
    max_nodes: u64,
    max_springs: u64,
) -> Result<(GivenData, FileFormat)> {
    let bad = |m: String| Error::invalid(field, m);
    let mut head = [0u8; 4];
    let mut file = std::fs::File::open(path).map_err(|e| {
        bad(format!(
            "cannot open the network file {}: {e}",
            path.display()
        ))
    })?;
    let got = file.read(&mut head).unwrap_or(0);
    if got >= 4 && &head == b"PK\x03\x04" {
        return Ok((
            read_npz(path, field, max_nodes, max_springs)?,
            FileFormat::Npz,
        ));
    }
    let text = std::fs::read(path).map_err(|e| {
        bad(format!(
            "cannot read the network file {}: {e}",
            path.display()
        ))
    })?;
    Ok((
        read_json(&text, field, max_nodes, max_springs)?,
        FileFormat::Json,
    ))
}

/// Counts against the limits, before the arrays are read.
fn check_counts(
    field: &str,
    nodes: u64,
    springs: u64,
    max_nodes: u64,
    max_springs: u64,
) -> Result<()> {
    for (what, count, limit, name) in [
        ("nodes", nodes, max_nodes, "max_nodes"),
        ("springs", springs, max_springs, "max_springs"),
    ] {
        if count > limit {
            return Err(Error::TooBig {
                field: field.into(),
                message: format!(
                    "the network file has {count} {what}, over the limit of {limit} ({name}): give a smaller network"
                ),
                estimate: count as f64,
                limit: limit as f64,
            });
        }
    }
    Ok(())
}

#[derive(Deserialize)]
struct JsonTable {
    columns: Vec<String>,
    rows: Vec<Vec<serde_json::Value>>,
}

#[derive(Deserialize)]
struct JsonDoc {
    dimension: usize,
    positions: Vec<Vec<f64>>,
    springs: JsonTable,
    #[serde(default)]
    angles: Option<JsonTable>,
    #[serde(default)]
    masses: Option<Vec<f64>>,
}

/// msm's JSON artifact (`api/artifacts.md`): `dimension`, `positions`,
/// `springs` {columns i, j, k, rest_length}, optional `angles` {center, a,
/// b, beta, rest_angle}; displacements and constraints are ignored.
pub fn read_json(text: &[u8], field: &str, max_nodes: u64, max_springs: u64) -> Result<GivenData> {
    let bad = |m: String| Error::invalid(field, m);
    let doc: JsonDoc = serde_json::from_slice(text).map_err(|e| {
        bad(format!(
            "the network file is neither an npz nor msm's JSON network (dimension, positions, springs): {e}"
        ))
    })?;
    check_counts(
        field,
        doc.positions.len() as u64,
        doc.springs.rows.len() as u64,
        max_nodes,
        max_springs,
    )?;
    let d = doc.dimension;
    if !(d == 2 || d == 3) {
        return Err(bad(format!("`dimension` is 2 or 3, not {d}")));
    }
    let mut pos = Vec::with_capacity(doc.positions.len());
    for (v, p) in doc.positions.iter().enumerate() {
        if p.len() != d {
            return Err(bad(format!(
                "`positions[{v}]` has {} coordinates, and the dimension is {d}",
                p.len()
            )));
        }
        pos.push([p[0], p[1], if d == 3 { p[2] } else { 0.0 }]);
    }
    let col = |t: &JsonTable, name: &str, what: &str| -> Result<usize> {
        t.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| bad(format!("`{what}` has no column {name:?}")))
    };
    let num = |v: &serde_json::Value, at: String| -> Result<f64> {
        v.as_f64()
            .ok_or_else(|| bad(format!("`{at}` is not a number")))
    };
    let id = |v: &serde_json::Value, at: String| -> Result<u64> {
        v.as_u64()
            .ok_or_else(|| bad(format!("`{at}` is not a node id (a non-negative integer)")))
    };
    let t = &doc.springs;
    let (ci, cj) = (col(t, "i", "springs")?, col(t, "j", "springs")?);
    let ck = t.columns.iter().position(|c| c == "k");
    let cr = t.columns.iter().position(|c| c == "rest_length");
    let mut data = GivenData {
        dim: d,
        pos,
        masses: doc.masses,
        ..GivenData::default()
    };
    let mut k = ck.map(|_| Vec::with_capacity(t.rows.len()));
    let mut rest = cr.map(|_| Vec::with_capacity(t.rows.len()));
    for (s, row) in t.rows.iter().enumerate() {
        let cell = |c: usize| {
            row.get(c)
                .ok_or_else(|| bad(format!("`springs.rows[{s}]` has {} columns", row.len())))
        };
        data.springs.push([
            id(cell(ci)?, format!("springs.rows[{s}][{ci}]"))?,
            id(cell(cj)?, format!("springs.rows[{s}][{cj}]"))?,
        ]);
        if let (Some(c), Some(k)) = (ck, k.as_mut()) {
            k.push(num(cell(c)?, format!("springs.rows[{s}][{c}]"))?);
        }
        if let (Some(c), Some(r)) = (cr, rest.as_mut()) {
            r.push(num(cell(c)?, format!("springs.rows[{s}][{c}]"))?);
        }
    }
    data.spring_constants = k;
    data.rest_lengths = rest;
    if let Some(t) = &doc.angles {
        let (cc, ca, cb) = (
            col(t, "center", "angles")?,
            col(t, "a", "angles")?,
            col(t, "b", "angles")?,
        );
        let cbeta = col(t, "beta", "angles")?;
        let crest = t.columns.iter().position(|c| c == "rest_angle");
        let mut beta = Vec::with_capacity(t.rows.len());
        let mut rest = crest.map(|_| Vec::with_capacity(t.rows.len()));
        for (a, row) in t.rows.iter().enumerate() {
            let cell = |c: usize| {
                row.get(c)
                    .ok_or_else(|| bad(format!("`angles.rows[{a}]` has {} columns", row.len())))
            };
            data.angles.push([
                id(cell(ca)?, format!("angles.rows[{a}][{ca}]"))?,
                id(cell(cc)?, format!("angles.rows[{a}][{cc}]"))?,
                id(cell(cb)?, format!("angles.rows[{a}][{cb}]"))?,
            ]);
            beta.push(num(cell(cbeta)?, format!("angles.rows[{a}][{cbeta}]"))?);
            if let (Some(c), Some(r)) = (crest, rest.as_mut()) {
                r.push(num(cell(c)?, format!("angles.rows[{a}][{c}]"))?);
            }
        }
        data.angle_constants = Some(beta);
        data.rest_angles = rest;
    }
    Ok(data)
}

/// One `.npy` array of an npz: its dtype (`<f8`, `<u4`, ...), shape and
/// the data's bytes.
struct Npy {
    descr: String,
    shape: Vec<u64>,
    data: Vec<u8>,
}

/// The header of an `.npy` entry: (descr, shape, header bytes).
fn npy_header(
    r: &mut impl Read,
    name: &str,
    bad: &dyn Fn(String) -> Error,
) -> Result<(String, Vec<u64>, bool)> {
    let mut magic = [0u8; 8];
    r.read_exact(&mut magic)
        .map_err(|e| bad(format!("`{name}` is not an .npy array: {e}")))?;
    if &magic[..6] != b"\x93NUMPY" {
        return Err(bad(format!("`{name}` is not an .npy array")));
    }
    let len = if magic[6] == 1 {
        let mut l = [0u8; 2];
        r.read_exact(&mut l)
            .map_err(|e| bad(format!("`{name}`: {e}")))?;
        u16::from_le_bytes(l) as usize
    } else {
        let mut l = [0u8; 4];
        r.read_exact(&mut l)
            .map_err(|e| bad(format!("`{name}`: {e}")))?;
        u32::from_le_bytes(l) as usize
    };
    if len > 1 << 16 {
        return Err(bad(format!("`{name}`: an .npy header of {len} bytes")));
    }
    let mut h = vec![0u8; len];
    r.read_exact(&mut h)
        .map_err(|e| bad(format!("`{name}`: {e}")))?;
    let h = String::from_utf8_lossy(&h).to_string();
    let field = |key: &str| -> Option<String> {
        let at = h.find(&format!("'{key}'"))? + key.len() + 2;
        let rest = h[at..].trim_start().strip_prefix(':')?.trim_start();
        Some(rest.to_string())
    };
    let descr = field("descr")
        .and_then(|r| {
            r.strip_prefix('\'')
                .and_then(|r| r.split('\'').next())
                .map(str::to_string)
        })
        .ok_or_else(|| bad(format!("`{name}`: the .npy header has no descr")))?;
    let fortran = field("fortran_order").is_some_and(|r| r.starts_with("True"));
    let shape = field("shape")
        .and_then(|r| {
            let inner = r.strip_prefix('(')?.split(')').next()?.to_string();
            inner
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(|s| s.parse::<u64>().ok())
                .collect::<Option<Vec<u64>>>()
        })
        .ok_or_else(|| bad(format!("`{name}`: the .npy header has no shape")))?;
    Ok((descr, shape, fortran))
}

/// msm's `.npz` artifact (`api/artifacts.md`): `positions` (n, d),
/// `springs` (m, 2), `spring_constants`, `rest_lengths`, optional `masses`,
/// `angles` (p, 3: vertex, a, b), `angle_constants`, `rest_angles`. The
/// counts in the headers meet the limits before any array is read.
pub fn read_npz(path: &Path, field: &str, max_nodes: u64, max_springs: u64) -> Result<GivenData> {
    let bad = |m: String| Error::invalid(field, m);
    let file = std::fs::File::open(path).map_err(|e| {
        bad(format!(
            "cannot open the network file {}: {e}",
            path.display()
        ))
    })?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file))
        .map_err(|e| bad(format!("the network file is not a readable npz (zip): {e}")))?;
    // the headers first: counts against the limits before the data
    let mut shapes = std::collections::HashMap::new();
    for name in ["positions", "springs"] {
        let mut e = zip
            .by_name(&format!("{name}.npy"))
            .map_err(|_| bad(format!("the npz has no `{name}` array")))?;
        let (_, shape, _) = npy_header(&mut e, name, &bad)?;
        shapes.insert(name, shape);
    }
    let n = shapes["positions"].first().copied().unwrap_or(0);
    let m = shapes["springs"].first().copied().unwrap_or(0);
    check_counts(field, n, m, max_nodes, max_springs)?;
    let mut read = |name: &str, required: bool| -> Result<Option<Npy>> {
        let mut e = match zip.by_name(&format!("{name}.npy")) {
            Ok(e) => e,
            Err(_) if !required => return Ok(None),
            Err(_) => return Err(bad(format!("the npz has no `{name}` array"))),
        };
        let (descr, shape, fortran) = npy_header(&mut e, name, &bad)?;
        if fortran && shape.len() > 1 {
            return Err(bad(format!(
                "`{name}` is in Fortran order: save it C-ordered"
            )));
        }
        let width = match descr.as_str() {
            "<f8" | "<u8" | "<i8" => 8,
            "<u4" | "<i4" | "<f4" => 4,
            other => {
                return Err(bad(format!(
                    "`{name}` has dtype {other:?}: msm reads <f8, <f4, <u4, <i4, <u8, <i8"
                )))
            }
        };
        let count = shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d));
        let bytes = count
            .and_then(|c| c.checked_mul(width))
            .filter(|&b| b <= 16 * (max_springs.max(max_nodes) + 1) * 8)
            .ok_or_else(|| bad(format!("`{name}` of shape {shape:?} is too large")))?;
        let mut data = Vec::with_capacity(bytes as usize);
        (&mut e)
            .take(bytes)
            .read_to_end(&mut data)
            .map_err(|e| bad(format!("`{name}`: {e}")))?;
        if data.len() as u64 != bytes {
            return Err(bad(format!("`{name}` ends before its {bytes} bytes")));
        }
        Ok(Some(Npy { descr, shape, data }))
    };
    let floats = |a: &Npy| -> Vec<f64> {
        let w = if a.descr.ends_with('8') { 8 } else { 4 };
        a.data
            .chunks_exact(w)
            .map(|c| match a.descr.as_str() {
                "<f8" => f64::from_le_bytes(c.try_into().expect("8 bytes")),
                "<f4" => f32::from_le_bytes(c.try_into().expect("4 bytes")) as f64,
                "<u4" => u32::from_le_bytes(c.try_into().expect("4 bytes")) as f64,
                "<i4" => i32::from_le_bytes(c.try_into().expect("4 bytes")) as f64,
                "<u8" => u64::from_le_bytes(c.try_into().expect("8 bytes")) as f64,
                _ => i64::from_le_bytes(c.try_into().expect("8 bytes")) as f64,
            })
            .collect()
    };
    let ids = |a: &Npy, name: &str| -> Result<Vec<u64>> {
        let w = if a.descr.ends_with('8') { 8 } else { 4 };
        a.data
            .chunks_exact(w)
            .enumerate()
            .map(|(x, c)| {
                let v: i128 = match a.descr.as_str() {
                    "<u4" => u32::from_le_bytes(c.try_into().expect("4 bytes")) as i128,
                    "<i4" => i32::from_le_bytes(c.try_into().expect("4 bytes")) as i128,
                    "<u8" => u64::from_le_bytes(c.try_into().expect("8 bytes")) as i128,
                    "<i8" => i64::from_le_bytes(c.try_into().expect("8 bytes")) as i128,
                    other => {
                        return Err(bad(format!(
                            "`{name}` has dtype {other}: node ids are integers"
                        )))
                    }
                };
                u64::try_from(v).map_err(|_| {
                    bad(format!(
                        "`{name}` holds a negative node id at flat index {x}"
                    ))
                })
            })
            .collect()
    };
    let positions = read("positions", true)?.expect("required");
    let d = positions.shape.get(1).copied().unwrap_or(0) as usize;
    if positions.shape.len() != 2 || !(d == 2 || d == 3) {
        return Err(bad(format!(
            "`positions` has shape {:?}: (nodes, 2 or 3)",
            positions.shape
        )));
    }
    let pos: Vec<Vec3> = floats(&positions)
        .chunks_exact(d)
        .map(|c| [c[0], c[1], if d == 3 { c[2] } else { 0.0 }])
        .collect();
    let springs = read("springs", true)?.expect("required");
    if springs.shape.len() != 2 || springs.shape[1] != 2 {
        return Err(bad(format!(
            "`springs` has shape {:?}: (springs, 2)",
            springs.shape
        )));
    }
    let springs: Vec<[u64; 2]> = ids(&springs, "springs")?
        .chunks_exact(2)
        .map(|c| [c[0], c[1]])
        .collect();
    let vector = |a: Option<Npy>, name: &str, want: usize| -> Result<Option<Vec<f64>>> {
        let Some(a) = a else { return Ok(None) };
        if a.shape.len() != 1 || a.shape[0] as usize != want {
            return Err(bad(format!("`{name}` has shape {:?}: ({want},)", a.shape)));
        }
        Ok(Some(floats(&a)))
    };
    let m = springs.len();
    let spring_constants = vector(read("spring_constants", false)?, "spring_constants", m)?;
    let rest_lengths = vector(read("rest_lengths", false)?, "rest_lengths", m)?;
    let masses = vector(read("masses", false)?, "masses", pos.len())?;
    let (angles, angle_constants, rest_angles) = match read("angles", false)? {
        None => (Vec::new(), None, None),
        Some(a) => {
            if a.shape.len() != 2 || a.shape[1] != 3 {
                return Err(bad(format!(
                    "`angles` has shape {:?}: (angles, 3)",
                    a.shape
                )));
            }
            // stored (vertex, a, b); kept as [a, vertex, b]
            let angles: Vec<[u64; 3]> = ids(&a, "angles")?
                .chunks_exact(3)
                .map(|c| [c[1], c[0], c[2]])
                .collect();
            let p = angles.len();
            let beta = vector(read("angle_constants", false)?, "angle_constants", p)?;
            let rest = vector(read("rest_angles", false)?, "rest_angles", p)?;
            (angles, beta, rest)
        }
    };
    Ok(GivenData {
        dim: d,
        pos,
        springs,
        spring_constants,
        rest_lengths,
        masses,
        angles,
        angle_constants,
        rest_angles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> GivenData {
        GivenData {
            dim: 2,
            pos: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            springs: vec![[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]],
            ..GivenData::default()
        }
    }

    const INLINE: Fields = Fields {
        root: "network",
        per_array: true,
    };

    #[test]
    fn checks_name_the_field_the_count_and_the_first_offender() {
        assert!(square().check(&INLINE).is_ok());
        let mut d = square();
        d.springs.push([1, 9]);
        d.springs.push([2, 7]);
        let e = d.check(&INLINE).unwrap_err();
        assert_eq!(e.field(), Some("network.springs"));
        assert!(e.message().contains("2 of 7 springs"), "{e}");
        assert!(e.message().contains("springs[5] = [1, 9]"), "{e}");
        let mut d = square();
        d.springs.push([2, 2]);
        assert!(d
            .check(&INLINE)
            .unwrap_err()
            .message()
            .contains("to itself"));
        let mut d = square();
        d.springs.push([2, 0]);
        let e = d.check(&INLINE).unwrap_err();
        assert!(
            e.message()
                .contains("springs[5] = [2, 0] repeats springs[4]"),
            "{e}"
        );
        let mut d = square();
        d.pos[3] = [0.0, 0.0, 0.0];
        assert!(d
            .check(&INLINE)
            .unwrap_err()
            .message()
            .contains("zero length"));
        let mut d = square();
        d.pos[1][1] = f64::NAN;
        let e = d.check(&INLINE).unwrap_err();
        assert_eq!(e.field(), Some("network.nodes"));
        assert!(e.message().contains("nodes[1]"), "{e}");
        let mut d = square();
        d.spring_constants = Some(vec![1.0, 1.0, f64::INFINITY, 1.0, 1.0]);
        let e = d.check(&INLINE).unwrap_err();
        assert_eq!(e.field(), Some("network.spring_constants"));
        let mut d = square();
        d.masses = Some(vec![1.0]);
        let e = d.check(&INLINE).unwrap_err();
        assert_eq!(e.field(), Some("network.masses"));
        assert!(e.message().contains("4 nodes"), "{e}");
        let file = Fields {
            root: "network.file",
            per_array: false,
        };
        let mut d = square();
        d.rest_lengths = Some(vec![1.0, 0.0, 1.0, 1.0, 1.0]);
        let e = d.check(&file).unwrap_err();
        assert_eq!(e.field(), Some("network.file"));
        assert!(e.message().contains("`rest_lengths`"), "{e}");
    }

    #[test]
    fn hulls_measure_boxes_and_squares() {
        let mut cube = Vec::new();
        for x in 0..4 {
            for y in 0..3 {
                for z in 0..3 {
                    cube.push([x as f64, y as f64, z as f64]);
                }
            }
        }
        let v = hull_measure(3, &cube).unwrap();
        assert!((v - 12.0).abs() < 1e-9, "{v}");
        let sq = square().pos;
        assert!((hull_measure(2, &sq).unwrap() - 1.0).abs() < 1e-15);
        assert_eq!(hull_measure(2, &sq[..2]), None);
        let flat: Vec<Vec3> = cube.iter().filter(|p| p[2] == 0.0).copied().collect();
        assert_eq!(hull_measure(3, &flat), None);
    }

    #[test]
    fn a_network_of_given_data_keeps_it_and_fingerprints_it() {
        let d = square();
        let net = d.network(1.0, 2.0);
        assert_eq!(net.springs.i, vec![0, 1, 2, 0, 0]);
        assert_eq!(net.springs.j, vec![1, 2, 3, 3, 2]);
        assert_eq!(net.springs.rest[4], 2f64.sqrt());
        assert_eq!(net.mass, vec![0.5; 4]);
        let a = fingerprint(&net, false);
        let mut other = net.clone();
        other.springs.k[0] = f64::from_bits(1f64.to_bits() + 1);
        assert_ne!(fingerprint(&other, false), a);
        assert_eq!(fingerprint(&net.clone(), false), a);
        assert_ne!(fingerprint(&net, true), a);
        assert_eq!(a.len(), 64);
    }
}
