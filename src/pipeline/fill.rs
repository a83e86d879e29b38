//! What a job on a mesh reports of its fill: the mesh (volume, area,
//! bounding box, groups, notes), the fraction of the mesh's volume the
//! network's nodes stand for, and its pieces. A fill with no node is
//! refused; a fill in several pieces is reported with their sizes.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::mesh::MeshSummary;
use crate::network::{Lattice, Network};

#[derive(Debug, Clone, Serialize, Deserialize, utoipa::ToSchema)]
pub struct MeshReport {
    /// The mesh as placed: format, triangles, groups, bounds, volume, area.
    #[serde(flatten)]
    pub mesh: MeshSummary,
    /// The volume the network stands for (a lattice's nodes or cells times
    /// a^3; a random network's is the mesh's) over the mesh's volume.
    pub volume_fraction: f64,
    /// Nodes of each connected piece of the network, largest first (one
    /// entry for a network in one piece).
    pub pieces: Vec<usize>,
}

/// The report of a network filling a mesh, or None for the built-in shapes.
pub fn report(shape: &crate::geometry::Shape, net: &Network) -> Result<Option<MeshReport>> {
    let Some(mesh) = shape.mesh() else {
        return Ok(None);
    };
    if net.nodes() == 0 {
        return Err(Error::invalid(
            "network",
            "no node of the network falls inside the mesh: use a finer network (a smaller spacing, or more nodes)",
        ));
    }
    let stands_for = match net.lattice {
        Lattice::Cubic {
            a, corner: false, ..
        } => net.nodes() as f64 * a.powi(3),
        _ => net.volume,
    };
    let mut pieces: Vec<usize> = crate::network::stats::pieces(net)
        .iter()
        .map(|p| p.len())
        .collect();
    pieces.sort_unstable_by(|a, b| b.cmp(a));
    Ok(Some(MeshReport {
        mesh: mesh.summary(),
        volume_fraction: stands_for / mesh.volume(),
        pieces,
    }))
}

#[cfg(test)]
mod tests {
    use crate::control::Control;
    use crate::geometry::mesh::tests::{ascii_stl, uv_sphere};
    use crate::job::inputs::{InputDir, NoInputs};
    use crate::job::sources::Sources;
    use crate::job::{admit, admit_in, Limits, Plan};
    use crate::pipeline::run::{run, JobResult};

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("msm-fill-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn job(network: &str, shape: &str) -> String {
        format!(
            r#"{{"network": {network}, "shape": {shape},
                "material": {{"youngs_modulus": 1}}, "scenes": [{{"kind": "moduli"}}]}}"#
        )
    }

    fn ran(plan: &Plan) -> JobResult {
        run(plan, &Control::silent(), &mut |_, _| {}, None).unwrap()
    }

    #[test]
    fn a_sphere_mesh_fills_as_the_built_in_sphere_does() {
        let d = dir("sphere");
        // radius 3.05: no lattice site lies on the sphere (at radius 3, 30
        // do, which the built-in sphere keeps and the inscribed mesh may not)
        let (v, t) = uv_sphere(3.05, 60, 120);
        std::fs::write(d.join("ball.stl"), ascii_stl(&v, &t)).unwrap();
        let sources = Sources {
            inputs: &NoInputs,
            base: Some(&d),
        };
        let lattice = r#"{"kind": "cubic", "spacing": 0.5}"#;
        let mesh = r#"{"kind": "mesh", "file": "ball.stl"}"#;
        let plan = admit_in(&job(lattice, mesh), &Limits::default(), None, &sources).unwrap();
        let built_in = admit(
            &job(lattice, r#"{"kind": "sphere", "radius": 3.05}"#),
            &Limits::default(),
        )
        .unwrap();
        let (m, s) = (ran(&plan), ran(&built_in));
        let (nm, ns) = (m.network.nodes as f64, s.network.nodes as f64);
        assert_eq!(nm, ns);
        let k = m.material.spring_constant / s.material.spring_constant;
        assert!((k - 1.0).abs() < 0.01, "{k}");
        let report = m.mesh.expect("a mesh job reports its mesh");
        assert_eq!(report.pieces, [m.network.nodes]);
        assert!(
            (report.volume_fraction - 1.0).abs() < 0.02,
            "{}",
            report.volume_fraction
        );
        assert_eq!(report.mesh.triangles, t.len());
        assert!(s.mesh.is_none());
        // admission's estimate counted the nodes the run built
        assert_eq!(plan.estimate.network.nodes, nm);
        // the stored plan keeps the reference; the run reads the file again
        let stored = Plan::from_stored(&plan.to_stored()).unwrap();
        assert!(!plan.to_stored().contains("vertices"));
        assert_eq!(ran(&stored).network.nodes, m.network.nodes);
        // and refuses a file that changed since
        let (v2, t2) = uv_sphere(2.0, 60, 120);
        std::fs::write(d.join("ball.stl"), ascii_stl(&v2, &t2)).unwrap();
        let stored = Plan::from_stored(&plan.to_stored()).unwrap();
        let e = run(&stored, &Control::silent(), &mut |_, _| {}, None).unwrap_err();
        assert_eq!(e.field(), Some("shape"), "{e}");
        assert!(
            e.message().contains("changed since the job was admitted"),
            "{e}"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn corner_and_random_networks_fill_a_mesh() {
        let d = dir("kinds");
        let (v, t) = uv_sphere(3.0, 30, 60);
        std::fs::write(d.join("ball.stl"), ascii_stl(&v, &t)).unwrap();
        let sources = Sources {
            inputs: &NoInputs,
            base: Some(&d),
        };
        let mesh = r#"{"kind": "mesh", "file": "ball.stl", "scale": 2, "translate": [10, 0, 0]}"#;
        let corner = r#"{"kind": "cubic", "spacing": 1, "placement": "corner"}"#;
        let plan = admit_in(&job(corner, mesh), &Limits::default(), None, &sources).unwrap();
        let r = ran(&plan);
        let report = r.mesh.unwrap();
        // cells wholly inside: less than the mesh's volume, most of it
        assert!(
            report.volume_fraction < 1.0 && report.volume_fraction > 0.5,
            "{}",
            report.volume_fraction
        );
        assert!(
            (report.mesh.bounds[0][0] - 4.0).abs() < 1e-6,
            "{:?}",
            report.mesh.bounds
        );
        let random = r#"{"kind": "random", "nodes": 1000, "min_distance": 0.8, "max_distance": 1.6, "seed": 3}"#;
        let plan = admit_in(&job(random, mesh), &Limits::default(), None, &sources).unwrap();
        let r = ran(&plan);
        assert!(
            r.network.nodes > 900 && r.network.nodes <= 1000,
            "{}",
            r.network.nodes
        );
        let pieces = r.mesh.unwrap().pieces;
        assert_eq!(pieces.iter().sum::<usize>(), r.network.nodes);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn admission_refuses_what_a_mesh_shape_cannot_be() {
        let d = dir("refusals");
        let lattice = r#"{"kind": "cubic", "spacing": 0.5}"#;
        let limits = Limits::default();
        let none = Sources::none();
        let field = |text: &str, s: &Sources| admit_in(text, &limits, None, s).unwrap_err();
        // the service has no local files, and no such input
        let e = field(&job(lattice, r#"{"kind": "mesh", "file": "x.stl"}"#), &none);
        assert_eq!(e.field(), Some("shape.file"), "{e}");
        let id = format!("sha256:{}", "ab".repeat(32));
        let inputs = InputDir::new(&d);
        let service = Sources {
            inputs: &inputs,
            base: None,
        };
        let e = field(
            &job(lattice, &format!(r#"{{"kind": "mesh", "input": "{id}"}}"#)),
            &service,
        );
        assert_eq!(e.field(), Some("shape.input"), "{e}");
        // an open mesh, uploaded: refused with field shape and the check's reason
        let (v, t) = uv_sphere(3.0, 10, 20);
        let hex = "cd".repeat(32);
        std::fs::write(d.join(&hex), ascii_stl(&v, &t[1..])).unwrap();
        let e = field(
            &job(
                lattice,
                &format!(r#"{{"kind": "mesh", "input": "sha256:{hex}"}}"#),
            ),
            &service,
        );
        assert_eq!(e.field(), Some("shape"), "{e}");
        assert!(e.message().contains("open edges"), "{e}");
        // a closed one is admitted
        std::fs::write(d.join(&hex), ascii_stl(&v, &t)).unwrap();
        let plan = admit_in(
            &job(
                lattice,
                &format!(r#"{{"kind": "mesh", "input": "sha256:{hex}"}}"#),
            ),
            &limits,
            None,
            &service,
        )
        .unwrap();
        assert!(plan.estimate.network.nodes > 0.0);
        // more triangles than --max-triangles
        let few = Limits {
            max_triangles: 10,
            ..Limits::default()
        };
        let e = admit_in(
            &job(
                lattice,
                &format!(r#"{{"kind": "mesh", "input": "sha256:{hex}"}}"#),
            ),
            &few,
            None,
            &service,
        )
        .unwrap_err();
        assert!(e.message().contains("over the limit of 10"), "{e}");
        // scenes made for a prism or a sphere refuse a mesh
        let uniaxial = job(
            lattice,
            &format!(r#"{{"kind": "mesh", "input": "sha256:{hex}"}}"#),
        )
        .replace(
            r#"{"kind": "moduli"}"#,
            r#"{"kind": "uniaxial", "strain": 0.001}"#,
        );
        let e = field(&uniaxial, &service);
        assert_eq!(e.field(), Some("scenes[0].kind"), "{e}");
        // a spacing with no site inside the mesh
        let coarse = r#"{"kind": "cubic", "spacing": 40, "placement": "corner"}"#;
        let e = field(
            &job(
                coarse,
                &format!(
                    r#"{{"kind": "mesh", "input": "sha256:{hex}", "translate": [20, 20, 20]}}"#
                ),
            ),
            &service,
        );
        assert!(e.message().contains("0 node"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
