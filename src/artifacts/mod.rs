//! Files for the tools people already use, written per solved scene in the
//! formats the job asks for (`format.rs`): the deformed network as VTK XML
//! (`vtk_xml.rs`, binary and compressed) or legacy VTK (`vtk.rs`), its arrays
//! as NumPy `.npz` (`npz.rs`) or JSON (`json.rs`), the undeformed network as a
//! LAMMPS data file (`lammps.rs`, plain or gzipped), and the scene's small
//! summaries (`summary.rs`: profile CSV; drying: the top view of `cracks.rs`
//! and the broken springs). Every writer streams through a buffered file and
//! holds no second copy of the network. Formats: `api/artifacts.md`.

pub mod cracks;
pub mod format;
pub mod json;
pub mod lammps;
pub mod npz;
pub mod summary;
pub mod vtk;
pub mod vtk_xml;

use std::path::Path;

use serde::Serialize;

pub use format::{Artifacts, Format};

use crate::error::{Error, Result};
use crate::network::Network;

/// The fields of a solved scene that its artifacts show.
#[derive(Debug, Clone, Default)]
pub struct Fields {
    /// Displacement per dof.
    pub displacement: Vec<f64>,
    /// Which dofs were prescribed.
    pub fixed: Vec<bool>,
    /// Profile rows for CSV (header, rows), if the scene has one.
    pub profile: Option<(Vec<&'static str>, Vec<Vec<f64>>)>,
    /// Per spring: removed (broken) in the deformed state; empty for none.
    /// The VTK files leave removed springs out; the JSON and npz list them.
    pub removed: Vec<bool>,
    /// Further summary files (name suffix, contents): a crack image, a table.
    pub files: Vec<(String, String)>,
}

/// One file written for a scene, as the job's result lists it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Artifact {
    /// Index of the scene in `scenes`.
    pub scene: usize,
    /// File name, for `GET /jobs/{id}/artifacts/{name}`.
    pub name: String,
    pub format: Format,
    pub bytes: u64,
    pub content_type: String,
}

/// A write error names the file, not its directory: the message reaches service
/// clients, who must not learn the server's paths (the CLI user knows `--out`).
fn io(path: &Path, e: std::io::Error) -> Error {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let name = name.trim_start_matches('.').trim_end_matches(".partial");
    Error::failed("artifacts", format!("cannot write {name}: {e}"))
}

pub fn create(path: &Path) -> Result<std::io::BufWriter<std::fs::File>> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| {
            Error::failed(
                "artifacts",
                format!("cannot create the artifact directory: {e}"),
            )
        })?;
    }
    std::fs::File::create(path)
        .map(|f| std::io::BufWriter::with_capacity(1 << 16, f))
        .map_err(|e| io(path, e))
}

/// The deformed length of spring `s` under displacements `u`.
pub(crate) fn spring_length(net: &Network, u: &[f64], s: usize) -> f64 {
    let d = net.dim;
    let (i, j) = (net.springs.i[s] as usize, net.springs.j[s] as usize);
    let mut r2 = 0.0;
    for c in 0..3 {
        let mut r = net.pos[j][c] - net.pos[i][c];
        if c < d {
            r += u[d * j + c] - u[d * i + c];
        }
        r2 += r * r;
    }
    r2.sqrt()
}

/// The content type of a file by its name.
pub fn content_type(name: &str) -> &'static str {
    if name.ends_with(".svg") {
        return "image/svg+xml";
    }
    Format::ALL
        .into_iter()
        .filter(|f| *f != Format::Summary)
        .find(|f| name.ends_with(&format!(".{}", f.name())))
        .map_or(Format::Summary.content_type(), Format::content_type)
}

/// Write the artifacts of scene `index` in `formats` into `dir`; returns what
/// was written. Each file is written under a hidden temporary name
/// (`.<name>.partial`) and renamed when complete, so a reader never sees half
/// a file.
pub fn write_scene(
    dir: &Path,
    index: usize,
    net: &Network,
    f: &Fields,
    formats: &[Format],
) -> Result<Vec<Artifact>> {
    let mut written = Vec::new();
    let mut put = |name: String,
                   format: Format,
                   write: &dyn Fn(&Path) -> std::io::Result<()>|
     -> Result<()> {
        let tmp = dir.join(format!(".{name}.partial"));
        write(&tmp).map_err(|e| io(&tmp, e))?;
        let path = dir.join(&name);
        std::fs::rename(&tmp, &path).map_err(|e| io(&path, e))?;
        let bytes = std::fs::metadata(&path).map_err(|e| io(&path, e))?.len();
        written.push(Artifact {
            scene: index,
            content_type: content_type(&name).to_string(),
            name,
            format,
            bytes,
        });
        Ok(())
    };
    let (u, fixed, removed) = (&f.displacement, &f.fixed, &f.removed);
    for &format in formats {
        let name = format.file_name(index);
        match format {
            Format::Summary => {
                for (name, contents) in summary::files(index, f) {
                    put(name, format, &|p| summary::write(p, &contents))?;
                }
            }
            Format::Vtu => put(name, format, &|p| {
                vtk_xml::write(p, vtk_xml::Kind::UnstructuredGrid, net, u, fixed, removed)
            })?,
            Format::Vtp => put(name, format, &|p| {
                vtk_xml::write(p, vtk_xml::Kind::PolyData, net, u, fixed, removed)
            })?,
            Format::Vtk => put(name, format, &|p| vtk::write(p, net, u, removed))?,
            Format::Npz => put(name, format, &|p| npz::write(p, net, u, fixed, removed))?,
            Format::Json => put(name, format, &|p| json::write(p, net, f))?,
            Format::Lammps => put(name, format, &|p| lammps::write(p, net, false))?,
            Format::LammpsGz => put(name, format, &|p| lammps::write(p, net, true))?,
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Control;
    use crate::job::{admit, Limits};

    fn network(job: &str) -> Network {
        let plan = admit(job, &Limits::default()).unwrap();
        crate::job::run::build_network(&plan, &Control::silent()).unwrap()
    }

    /// Admission's bound of each format holds for the widest numbers `{:e}`
    /// prints, for a lattice, a random network (a bond type per spring in
    /// LAMMPS) and a 2D lattice.
    #[test]
    fn every_file_is_within_the_bound_admission_counts() {
        let material = r#""material": {"spring_constant": 1}, "scenes": []"#;
        let jobs = [
            format!(
                r#"{{"network": {{"kind": "cubic", "spacing": 1}}, "shape": {{"kind": "box", "size": [6, 3, 3]}}, {material}}}"#
            ),
            format!(
                r#"{{"network": {{"kind": "random", "min_distance": 0.8, "max_distance": 1.5, "nodes": 300, "seed": 1}}, "shape": {{"kind": "sphere", "radius": 4}}, {material}}}"#
            ),
            format!(
                r#"{{"network": {{"kind": "triangular", "spacing": 1}}, "shape": {{"kind": "disk", "radius": 6}}, {material}}}"#
            ),
        ];
        let dir = std::env::temp_dir().join(format!("msm-bounds-{}", std::process::id()));
        for job in &jobs {
            let net = network(job);
            let (n, m, d) = (net.nodes(), net.springs.len(), net.dim);
            let fields = Fields {
                displacement: (0..n * d)
                    .map(|i| -1.234_567_890_123_456_7e-100 * (1.0 + i as f64 * 1e-9))
                    .collect(),
                fixed: (0..n * d).map(|i| i % 3 == 0).collect(),
                removed: (0..m).map(|s| s % 7 == 0).collect(),
                ..Fields::default()
            };
            let written = write_scene(&dir, 0, &net, &fields, &Format::ALL).unwrap();
            assert_eq!(written.len(), Format::ALL.len() - 1, "{written:?}");
            for a in written {
                let bound = a.format.max_bytes(n as f64, m as f64, d as f64);
                assert!(
                    (a.bytes as f64) <= bound,
                    "{}: {} bytes over the bound {bound} ({n} nodes, {m} springs)",
                    a.name,
                    a.bytes
                );
                assert_eq!(a.content_type, a.format.content_type());
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
