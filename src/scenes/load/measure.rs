//! What a solved `load` case reports: the largest displacement and where;
//! the displacement at the probes (inverse-distance weighted over the nearest
//! nodes); each support's reaction and how well the reactions balance the
//! loads; strain energy and external work; spring strain and force
//! statistics; and the node stress (the virial of the springs meeting at a
//! node over the node's volume) with its statistics.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;
use crate::network::Network;
use crate::solve::assemble::{energy_and_gradient, linear_forces, linear_tension};
use crate::solve::bc::BoundaryConditions;

/// Nodes a probe's displacement is interpolated from (3D; 2D: 4).
pub const PROBE_NODES: usize = 8;

/// How the probes' displacements are interpolated.
pub const PROBE_METHOD: &str = "inverse-distance weighted mean of the displacements of the 8 nearest nodes (4 in 2D), weights 1/distance^2; the node's own at a node";

/// How the node stress is measured.
pub const STRESS_METHOD: &str = "virial: sum over the springs meeting at the node of half their tension times r (x) r / |r|, over the node's volume (its share of the object's volume by mass); tension positive";

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Stats {
    pub min: f64,
    pub max: f64,
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
}

impl Stats {
    pub fn of(values: impl Iterator<Item = f64>) -> Stats {
        let (mut min, mut max, mut sum, mut sq, mut n) =
            (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0, 0usize);
        for x in values {
            min = min.min(x);
            max = max.max(x);
            sum += x;
            sq += x * x;
            n += 1;
        }
        if n == 0 {
            return Stats {
                min: 0.0,
                max: 0.0,
                mean: 0.0,
                rms: 0.0,
            };
        }
        Stats {
            min,
            max,
            mean: sum / n as f64,
            rms: (sq / n as f64).sqrt(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Largest {
    pub node: u32,
    /// The node's position (a0, undeformed).
    pub position: Vec3,
    pub displacement: Vec3,
    /// |displacement| (a0).
    pub magnitude: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Probe {
    pub point: Vec3,
    pub displacement: Vec3,
    /// Distance from the point to the nearest node (a0).
    pub nearest_distance: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SpringStats {
    /// Engineering strain (l - L) / L of every spring.
    pub strain: Stats,
    /// Tension (k0 a0, positive in tension).
    pub force: Stats,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StressStats {
    pub method: String,
    /// Von Mises stress of the node stress (k0/a0 in 3D).
    pub von_mises: Stats,
    /// The node with the largest von Mises stress and where it is.
    pub von_mises_max_node: u32,
    pub von_mises_max_position: Vec3,
    /// The volume-weighted mean node stress, Voigt xx yy zz yz xz xy.
    pub mean: [f64; 6],
}

/// The state a solve left: displacement, and per dof the internal force
/// (linear K u, or the exact spring forces of a nonlinear solve).
pub struct State<'a> {
    pub net: &'a Network,
    pub u: &'a [f64],
    pub internal: Vec<f64>,
    pub strain_energy: f64,
    pub nonlinear: bool,
}

impl<'a> State<'a> {
    pub fn new(net: &'a Network, u: &'a [f64], nonlinear: bool) -> Self {
        let mut internal = vec![0.0; u.len()];
        let strain_energy = if nonlinear {
            energy_and_gradient(net, u, &mut internal, None)
        } else {
            linear_forces(net, u, &mut internal);
            0.5 * u.iter().zip(&internal).map(|(a, b)| a * b).sum::<f64>()
        };
        State {
            net,
            u,
            internal,
            strain_energy,
            nonlinear,
        }
    }

    /// A spring's tension and its current unit direction.
    fn tension(&self, s: usize) -> (f64, f64) {
        let net = self.net;
        if self.nonlinear {
            let l = crate::artifacts::spring_length(net, self.u, s);
            let rest = net.springs.rest[s];
            (net.springs.k[s] * (l - rest), (l - rest) / rest)
        } else {
            let (t, _) = linear_tension(net, self.u, s);
            let k = net.springs.k[s];
            let strain = if k > 0.0 {
                t / k / net.springs.rest[s]
            } else {
                0.0
            };
            (t, strain)
        }
    }

    /// The reaction of a support: the internal force less the applied load,
    /// summed over the dofs it holds.
    pub fn reaction(&self, bc: &BoundaryConditions, dofs: &[usize]) -> Vec3 {
        let d = self.net.dim;
        let mut r = [0.0; 3];
        for &dof in dofs {
            r[dof % d] += self.internal[dof] - bc.force[dof];
        }
        r
    }

    pub fn largest(&self) -> Largest {
        let d = self.net.dim;
        let mag = |v: usize| {
            (0..d)
                .map(|c| self.u[d * v + c].powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let v = (0..self.net.nodes())
            .max_by(|&a, &b| mag(a).total_cmp(&mag(b)).then(b.cmp(&a)))
            .unwrap_or(0);
        let mut disp = [0.0; 3];
        (0..d).for_each(|c| disp[c] = self.u[d * v + c]);
        Largest {
            node: v as u32,
            position: self.net.pos[v],
            displacement: disp,
            magnitude: mag(v),
        }
    }

    pub fn probe(&self, p: &Vec3) -> Probe {
        let net = self.net;
        let d = net.dim;
        let dist2 = |v: usize| (0..3).map(|k| (net.pos[v][k] - p[k]).powi(2)).sum::<f64>();
        let mut ids: Vec<usize> = (0..net.nodes()).collect();
        let k = if d == 3 { PROBE_NODES } else { 4 }.min(ids.len());
        let cmp = |a: &usize, b: &usize| dist2(*a).total_cmp(&dist2(*b)).then(a.cmp(b));
        if k < ids.len() {
            ids.select_nth_unstable_by(k - 1, cmp);
        }
        let mut near: Vec<usize> = ids[..k].to_vec();
        near.sort_by(cmp);
        let nearest = dist2(near[0]).sqrt();
        let mut disp = [0.0; 3];
        let scale = net.volume.powf(1.0 / d as f64);
        if nearest <= 1e-12 * scale {
            (0..d).for_each(|c| disp[c] = self.u[d * near[0] + c]);
        } else {
            let w: Vec<f64> = near.iter().map(|&v| 1.0 / dist2(v)).collect();
            let total: f64 = w.iter().sum();
            for (&v, wv) in near.iter().zip(&w) {
                (0..d).for_each(|c| disp[c] += wv / total * self.u[d * v + c]);
            }
        }
        Probe {
            point: *p,
            displacement: disp,
            nearest_distance: nearest,
        }
    }

    pub fn springs(&self) -> SpringStats {
        let n = self.net.springs.len();
        let t: Vec<(f64, f64)> = (0..n).map(|s| self.tension(s)).collect();
        SpringStats {
            strain: Stats::of(t.iter().map(|x| x.1)),
            force: Stats::of(t.iter().map(|x| x.0)),
        }
    }

    /// Per node the virial stress (Voigt), and its statistics.
    pub fn stress(&self) -> (Vec<[f64; 6]>, StressStats) {
        let net = self.net;
        let n = net.nodes();
        let total_mass: f64 = net.mass.iter().sum();
        let volume = |v: usize| net.volume * net.mass[v] / total_mass;
        let mut sigma = vec![[0.0; 6]; n];
        const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
        for s in 0..net.springs.len() {
            let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
            let (t, _) = self.tension(s);
            let r: Vec3 = std::array::from_fn(|c| net.pos[j][c] - net.pos[i][c]);
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            for (k, &(a, b)) in PAIRS.iter().enumerate() {
                let x = 0.5 * t * r[a] * r[b] / len;
                sigma[i][k] += x;
                sigma[j][k] += x;
            }
        }
        let mut mean = [0.0; 6];
        for (v, s) in sigma.iter_mut().enumerate() {
            let vol = volume(v);
            for k in 0..6 {
                mean[k] += s[k] / net.volume;
                s[k] /= vol;
            }
        }
        let vm = |s: &[f64; 6]| {
            let (a, b, c) = (s[0] - s[1], s[1] - s[2], s[2] - s[0]);
            (0.5 * (a * a + b * b + c * c) + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5])).sqrt()
        };
        let top = (0..n)
            .max_by(|&a, &b| vm(&sigma[a]).total_cmp(&vm(&sigma[b])).then(b.cmp(&a)))
            .unwrap_or(0);
        let stats = StressStats {
            method: STRESS_METHOD.into(),
            von_mises: Stats::of(sigma.iter().map(vm)),
            von_mises_max_node: top as u32,
            von_mises_max_position: net.pos[top],
            mean,
        };
        (sigma, stats)
    }
}
