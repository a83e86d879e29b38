//! Files for the tools people already use, written per solved scene in the
//! formats the job asks for (`format.rs`): the deformed network as VTK XML
//! (`vtk_xml.rs`, binary and compressed) or legacy VTK (`vtk.rs`), its arrays
//! as NumPy `.npz` (`npz.rs`) or JSON (`json.rs`), the undeformed network as a
//! LAMMPS data file (`lammps.rs`, plain or gzipped), and the scene's small
//! summaries (`summary.rs`: profile CSV; drying: the top view of `cracks.rs`
//! and the broken springs), and the dashboard's 3D view (`view.rs`: a compact
//! binary of the network, its displacement and fields). Every writer streams through a buffered file and
//! holds no second copy of the network. Formats: `api/artifacts.md`.

pub mod cracks;
pub mod format;
pub mod frames;
pub mod json;
pub mod lammps;
pub mod lammps_deck;
pub mod npz;
pub mod summary;
pub mod view;
pub mod vtk;
pub mod vtk_xml;

use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

pub use format::Format;

use crate::control::Control;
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
    /// Per node the stress (Voigt xx yy zz yz xz xy), for the scenes that
    /// measure one (`load`); empty for none. The VTK XML files show it.
    pub node_stress: Vec<[f64; 6]>,
    /// Further displacement fields per dof, each a point field of the VTK
    /// XML files named `mode_1`, `mode_2`, ... (the `modes` scene's mode
    /// shapes); empty for none.
    pub modes: Vec<Vec<f64>>,
    /// A `dynamic` scene's stored frames (`store_frames`): with `vtu`, a
    /// VTU each and a `.pvd`; with `npz`, one time series (`frames.rs`).
    pub frames: Vec<frames::StoredFrame>,
    /// A `dynamic` scene's run, for its LAMMPS deck (`lammps_deck.rs`),
    /// written with the `lammps` formats.
    pub lammps_run: Option<Box<lammps_deck::Run>>,
    /// Per spring the drying step (1-based) it broke in, 0 for none; empty
    /// for a scene that breaks nothing. The view colours cracks by it.
    pub broken_step: Vec<u32>,
}

/// One file written for a scene, as the job's result lists it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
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
/// A full or read-only disk is the disk's error (`storage_full`,
/// `storage_unavailable`), any other a failed stage.
fn io(name: &str, e: std::io::Error) -> Error {
    Error::io("artifacts", format!("cannot write {name}: {e}"), &e)
}

/// An artifact file being written: checks the job's cancel flag every
/// [`Out::CHECK_BYTES`], so that a cancel or a timeout stops a long write.
pub struct Out<'a> {
    file: std::fs::File,
    ctl: &'a Control<'a>,
    unchecked: usize,
}

impl Out<'_> {
    const CHECK_BYTES: usize = 8 << 20;
}

impl Write for Out<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.unchecked += buf.len();
        if self.unchecked >= Self::CHECK_BYTES {
            self.unchecked = 0;
            if self.ctl.is_canceled() {
                return Err(std::io::Error::other("stopped"));
            }
        }
        self.file.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for Out<'_> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

/// Create an artifact file (and its directory), buffered.
pub fn create<'a>(path: &Path, ctl: &'a Control<'a>) -> std::io::Result<BufWriter<Out<'a>>> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| {
            std::io::Error::new(
                e.kind(),
                format!("cannot create the artifact directory: {e}"),
            )
        })?;
    }
    let file = std::fs::File::create(path)?;
    Ok(BufWriter::with_capacity(
        1 << 16,
        Out {
            file,
            ctl,
            unchecked: 0,
        },
    ))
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
    if name.ends_with(".pvd") {
        return "application/xml";
    }
    if name.ends_with(".in") {
        return "text/plain; charset=utf-8";
    }
    Format::ALL
        .into_iter()
        .filter(|f| *f != Format::Summary)
        .find(|f| name.ends_with(&format!(".{}", f.name())))
        .map_or(Format::Summary.content_type(), Format::content_type)
}

/// Write the artifacts of scene `index` in `formats` into `dir` (`mesh`: a
/// mesh shape's, for the view); returns what was written. Each file is written under a hidden temporary name
/// (`.<name>.partial`) and renamed when complete, so a reader never sees half
/// a file; a failed or stopped write removes its temporary file.
pub fn write_scene(
    dir: &Path,
    index: usize,
    net: &Network,
    f: &Fields,
    formats: &[Format],
    mesh: Option<&crate::geometry::mesh::Mesh>,
    ctl: &Control,
) -> Result<Vec<Artifact>> {
    let mut written = Vec::new();
    let mut put = |name: String,
                   format: Format,
                   write: &dyn Fn(&Path) -> std::io::Result<()>|
     -> Result<()> {
        ctl.check()?;
        ctl.stage(&format!("artifacts:{name}"), 0.0);
        let tmp = dir.join(format!(".{name}.partial"));
        if let Err(e) = write(&tmp) {
            let _ = std::fs::remove_file(&tmp);
            ctl.check()?;
            return Err(io(&name, e));
        }
        let path = dir.join(&name);
        std::fs::rename(&tmp, &path).map_err(|e| io(&name, e))?;
        let bytes = std::fs::metadata(&path).map_err(|e| io(&name, e))?.len();
        ctl.stage(&format!("artifacts:{name}"), 1.0);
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
        let file = |p: &Path| create(p, ctl);
        match format {
            Format::Summary => {
                for (name, contents) in summary::files(index, f) {
                    put(name, format, &|p| summary::write(file(p)?, &contents))?;
                }
            }
            Format::Vtu | Format::Vtp => put(name, format, &|p| {
                let kind = if format == Format::Vtu {
                    vtk_xml::Kind::UnstructuredGrid
                } else {
                    vtk_xml::Kind::PolyData
                };
                vtk_xml::write(
                    file(p)?,
                    kind,
                    net,
                    u,
                    fixed,
                    removed,
                    &f.node_stress,
                    &f.modes,
                )
            })?,
            Format::Vtk => put(name, format, &|p| vtk::write(file(p)?, net, u, removed))?,
            Format::Npz => put(name, format, &|p| {
                npz::write(file(p)?, net, u, fixed, removed)
            })?,
            Format::Json => put(name, format, &|p| json::write(file(p)?, net, f))?,
            Format::View => put(name, format, &|p| view::write(file(p)?, net, f, mesh))?,
            Format::Lammps => put(name, format, &|p| lammps::write(file(p)?, net, false))?,
            Format::LammpsGz => put(name, format, &|p| lammps::write(file(p)?, net, true))?,
        }
        if let (Some(run), Format::Lammps | Format::LammpsGz) = (&f.lammps_run, format) {
            let gzip = format == Format::LammpsGz;
            let forces: Vec<Vec<f64>> = run.loads.iter().map(|l| l.0.clone()).collect();
            let state = lammps::State {
                displacement: &run.displacement,
                velocity: &run.velocity,
                forces: &forces,
            };
            put(lammps_deck::start_name(index, gzip), format, &|p| {
                lammps::write_state(file(p)?, net, Some(&state), gzip)
            })?;
            put(lammps_deck::script_name(index), format, &|p| {
                lammps_deck::write_script(file(p)?, index, net, run, gzip)
            })?;
        }
        if f.frames.is_empty() {
            continue;
        }
        match format {
            Format::Vtu => {
                for (k, fr) in f.frames.iter().enumerate() {
                    let u: Vec<f64> = fr.displacement.iter().map(|&x| f64::from(x)).collect();
                    put(frames::vtu_name(index, k), format, &|p| {
                        vtk_xml::write(
                            file(p)?,
                            vtk_xml::Kind::UnstructuredGrid,
                            net,
                            &u,
                            fixed,
                            removed,
                            &[],
                            &[],
                        )
                    })?;
                }
                put(frames::pvd_name(index), format, &|p| {
                    frames::write_pvd(file(p)?, index, &f.frames)
                })?;
            }
            Format::Npz => put(frames::npz_name(index), format, &|p| {
                frames::write_npz(file(p)?, net, &f.frames)
            })?,
            _ => {}
        }
    }
    Ok(written)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::Shape;
    use crate::network::cubic::{self, CubicParams};
    use crate::network::random::{self, Count, RandomParams};
    use crate::network::triangular::{self, TriangularParams};

    /// An (uncalibrated) s18 cubic lattice of spacing `a` filling a box.
    pub fn cubic_box(size: [f64; 3], a: f64) -> Network {
        let params = CubicParams {
            spacing: a,
            s14: false,
            corner: false,
            density: 1.0,
        };
        cubic::build(&Shape::Box { size }, &params, &Control::silent()).unwrap()
    }

    /// An (uncalibrated) random network of `nodes` nodes in a sphere of
    /// radius 4 (minL 0.8, maxL 1.5).
    pub fn random_sphere(nodes: usize, seed: u64) -> Network {
        let params = RandomParams {
            min_distance: 0.8,
            max_distance: 1.5,
            count: Count::Nodes(nodes),
            seed,
            mass_density: 1.0,
        };
        random::build(&Shape::Sphere { radius: 4.0 }, &params, &Control::silent()).unwrap()
    }

    /// An (uncalibrated) triangular lattice of side 1 in a disk of radius 6,
    /// with angular springs of beta `angular` (0: none).
    fn triangular_disk(angular: f64) -> Network {
        let params = TriangularParams {
            spacing: 1.0,
            angular,
            density: 1.0,
        };
        triangular::build(&Shape::Disk { radius: 6.0 }, &params, &Control::silent()).unwrap()
    }

    /// The widest number `{:e}` prints (negative, 17 digits, a 3-digit
    /// exponent), a little different for each `i`.
    fn wide(i: usize) -> f64 {
        -1.234_567_890_123_456_7e-100 * (1.0 + i as f64 * 1e-9)
    }

    /// Admission's bound of each format holds when every number prints at
    /// its widest, for a lattice, a random network and a 2D lattice, with a
    /// bond type per spring in LAMMPS.
    #[test]
    fn every_file_is_within_the_bound_admission_counts() {
        let networks = [
            cubic_box([6.0, 3.0, 3.0], 1.0),
            random_sphere(300, 1),
            triangular_disk(0.0),
            triangular_disk(0.5),
        ];
        let dir = std::env::temp_dir().join(format!("msm-bounds-{}", std::process::id()));
        for mut net in networks {
            let (n, m, d) = (net.nodes(), net.springs.len(), net.dim);
            for (v, p) in net.pos.iter_mut().enumerate() {
                for (c, x) in p.iter_mut().enumerate().take(d) {
                    *x = wide(3 * v + c);
                }
            }
            for s in 0..m {
                net.springs.k[s] = wide(s);
                net.springs.rest[s] = -wide(m + s);
            }
            let angles = net.angles.len();
            for t in 0..angles {
                net.angles.beta[t] = wide(t);
                net.angles.rest[t] = -wide(angles + t);
            }
            let bounded = format::bound_springs(m as f64, angles as f64);
            net.mass
                .iter_mut()
                .enumerate()
                .for_each(|(v, x)| *x = -wide(v));
            let fields = Fields {
                displacement: (0..n * d).map(|i| wide(7 * i)).collect(),
                fixed: (0..n * d).map(|i| i % 3 == 0).collect(),
                removed: (0..m).map(|s| s % 7 == 0).collect(),
                ..Fields::default()
            };
            let written = write_scene(
                &dir,
                0,
                &net,
                &fields,
                &Format::ALL,
                None,
                &Control::silent(),
            )
            .unwrap();
            assert_eq!(written.len(), Format::ALL.len() - 1, "{written:?}");
            for a in written {
                let bound = a.format.max_bytes(n as f64, bounded, d as f64);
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

    #[test]
    fn a_canceled_write_stops_and_leaves_no_file() {
        let net = cubic_box([8.0, 4.0, 4.0], 0.25);
        let fields = Fields {
            displacement: vec![0.0; 3 * net.nodes()],
            ..Fields::default()
        };
        let cancel = std::sync::atomic::AtomicBool::new(true);
        let ctl = Control::new(&|_| {}, &cancel);
        let dir = std::env::temp_dir().join(format!("msm-cancel-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = write_scene(&dir, 0, &net, &fields, &[Format::Vtk], None, &ctl).unwrap_err();
        assert!(matches!(e, Error::Canceled), "{e}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        // a write under way stops at its next check
        let mut w = create(&dir.join("big"), &ctl).unwrap();
        let chunk = vec![0u8; 1 << 20];
        let stopped = (0..16).try_for_each(|_| w.write_all(&chunk));
        assert!(stopped.is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
