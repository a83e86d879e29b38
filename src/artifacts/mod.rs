//! Files for the tools people already use, written per solved scene: the deformed
//! network as legacy VTK (`vtk.rs`), the undeformed network as a LAMMPS data file
//! (`lammps.rs`), everything as JSON, and profiles as CSV. Formats: `api/artifacts.md`.

pub mod cracks;
pub mod lammps;
pub mod vtk;

use std::io::Write;
use std::path::Path;

use serde_json::json;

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
    /// The VTK file leaves removed springs out; the JSON lists them.
    pub removed: Vec<bool>,
    /// Further files (name suffix, contents): a crack image, a table.
    pub files: Vec<(String, String)>,
}

/// A write error names the file, not its directory: the message reaches service
/// clients, who must not learn the server's paths (the CLI user knows `--out`).
fn io(path: &Path, e: std::io::Error) -> Error {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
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
        .map(std::io::BufWriter::new)
        .map_err(|e| io(path, e))
}

/// Write the artifacts of scene `index` into `dir`; returns the file names.
/// Each file is written under a hidden temporary name (`.<name>.partial`) and
/// renamed when complete, so a reader never sees half a file.
pub fn write_scene(dir: &Path, index: usize, net: &Network, f: &Fields) -> Result<Vec<String>> {
    let mut names = Vec::new();
    let base = format!("scene-{index}");
    let mut put = |name: String, write: &dyn Fn(&Path) -> Result<()>| -> Result<()> {
        let tmp = dir.join(format!(".{name}.partial"));
        write(&tmp)?;
        let path = dir.join(&name);
        std::fs::rename(&tmp, &path).map_err(|e| io(&path, e))?;
        names.push(name);
        Ok(())
    };
    put(format!("{base}.vtk"), &|p| {
        vtk::write(p, net, &f.displacement, &f.removed).map_err(|e| io(p, e))
    })?;
    put(format!("{base}.lammps"), &|p| {
        lammps::write(p, net).map_err(|e| io(p, e))
    })?;
    put(format!("{base}.json"), &|p| {
        write_json(p, net, f).map_err(|e| io(p, e))
    })?;
    if let Some((header, rows)) = &f.profile {
        put(format!("{base}-profile.csv"), &|p| {
            let mut w = create(p)?;
            (|| -> std::io::Result<()> {
                writeln!(w, "{}", header.join(","))?;
                for r in rows {
                    let cells: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
                    writeln!(w, "{}", cells.join(","))?;
                }
                w.flush()
            })()
            .map_err(|e| io(p, e))
        })?;
    }
    for (suffix, contents) in &f.files {
        put(format!("{base}-{suffix}"), &|p| {
            let mut w = create(p)?;
            w.write_all(contents.as_bytes())
                .and_then(|_| w.flush())
                .map_err(|e| io(p, e))
        })?;
    }
    Ok(names)
}

/// A sequence serialised straight from an iterator (no intermediate values).
struct Seq<F>(F);

impl<I, F> serde::Serialize for Seq<F>
where
    F: Fn() -> I,
    I: Iterator,
    I::Item: serde::Serialize,
{
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_seq((self.0)())
    }
}

#[derive(serde::Serialize)]
struct Table<R> {
    columns: &'static [&'static str],
    rows: R,
}

/// The JSON artifact, streamed to the file: its size in memory does not grow
/// with the network. Keys in alphabetical order, as a JSON map prints them.
#[derive(serde::Serialize)]
struct JsonDoc<A, B, C, D, E> {
    constrained: Table<A>,
    dimension: usize,
    displacements: B,
    positions: C,
    removed_springs: D,
    springs: Table<E>,
    units: serde_json::Value,
}

fn write_json(path: &Path, net: &Network, f: &Fields) -> std::io::Result<()> {
    let d = net.dim;
    let sp = &net.springs;
    let doc = JsonDoc {
        constrained: Table {
            columns: &["node", "component"],
            rows: Seq(|| {
                f.fixed
                    .iter()
                    .enumerate()
                    .filter(|(_, &x)| x)
                    .map(|(dof, _)| [dof / d, dof % d])
            }),
        },
        dimension: d,
        displacements: Seq(|| f.displacement.chunks(d)),
        positions: Seq(|| net.pos.iter().map(|p| &p[..d])),
        removed_springs: Seq(|| (0..f.removed.len()).filter(|&s| f.removed[s])),
        springs: Table {
            columns: &["i", "j", "k", "rest_length"],
            rows: Seq(|| (0..sp.len()).map(|s| (sp.i[s], sp.j[s], sp.k[s], sp.rest[s]))),
        },
        units: json!({"length": "a0", "spring_constant": "k0", "force": "k0 a0"}),
    };
    let mut w = create(path).map_err(|e| std::io::Error::other(e.message()))?;
    serde_json::to_writer(&mut w, &doc)?;
    w.flush()
}
