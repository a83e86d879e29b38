//! A `dynamic` scene's stored frames (`store_frames`): with `vtu`, one VTU
//! per frame (`scene-N-frame-00000.vtu`, the deformed network with its
//! `displacement`) and the ParaView collection `scene-N-frames.pvd` that
//! plays them in time; with `npz`, one time series `scene-N-frames.npz`:
//! `time` (f,) and `step` (f,) float64, `displacements` (f, n, d) float32,
//! `positions` (n, d) float64.

use std::io::{Seek, Write};

use super::npz::{floats, Npz};
use crate::network::Network;

/// One stored frame: every node's displacement, `dim` f32 each.
#[derive(Debug, Clone, Default)]
pub struct StoredFrame {
    pub step: usize,
    pub time: f64,
    pub displacement: Vec<f32>,
}

pub fn vtu_name(scene: usize, k: usize) -> String {
    format!("scene-{scene}-frame-{k:05}.vtu")
}

pub fn pvd_name(scene: usize) -> String {
    format!("scene-{scene}-frames.pvd")
}

pub fn npz_name(scene: usize) -> String {
    format!("scene-{scene}-frames.npz")
}

/// The ParaView collection of the frames' VTU files, by time.
pub fn write_pvd(mut w: impl Write, scene: usize, frames: &[StoredFrame]) -> std::io::Result<()> {
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(w, "  <Collection>")?;
    for (k, f) in frames.iter().enumerate() {
        writeln!(
            w,
            "    <DataSet timestep=\"{:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            f.time,
            vtu_name(scene, k)
        )?;
    }
    writeln!(w, "  </Collection>")?;
    writeln!(w, "</VTKFile>")?;
    w.flush()
}

/// The frames as one `.npz` time series.
pub fn write_npz(
    w: impl Write + Seek,
    net: &Network,
    frames: &[StoredFrame],
) -> std::io::Result<()> {
    let (n, d, f) = (net.nodes(), net.dim, frames.len());
    let mut npz = Npz::new(w);
    let times: Vec<f64> = frames.iter().map(|f| f.time).collect();
    let steps: Vec<f64> = frames.iter().map(|f| f.step as f64).collect();
    npz.entry("time", "<f8", &[f], 8 * f, &mut floats(&times))?;
    npz.entry("step", "<f8", &[f], 8 * f, &mut floats(&steps))?;
    npz.entry(
        "displacements",
        "<f4",
        &[f, n, d],
        4 * f * n * d,
        &mut |w| {
            for fr in frames {
                for x in &fr.displacement {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
            Ok(())
        },
    )?;
    npz.entry("positions", "<f8", &[n, d], 8 * n * d, &mut |w| {
        for p in &net.pos {
            for x in &p[..d] {
                w.write_all(&x.to_le_bytes())?;
            }
        }
        Ok(())
    })?;
    npz.finish()
}
