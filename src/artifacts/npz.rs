//! NumPy `.npz` (a zip of `.npy` arrays, deflated; `numpy.load`) of a solved
//! scene: `positions` (n, d) and `displacements` (n, d) float64, `springs`
//! (m, 2) uint32 node ids, `spring_constants` and `rest_lengths` (m,)
//! float64, `constraints` (n, d) bool (prescribed dofs), `removed` (m,) bool
//! (broken or detached springs), `masses` (n,) float64; with angular
//! springs also `angles` (p, 3)
//! uint32 (vertex, a, b), `angle_constants` and `rest_angles` (p,) float64
//! (beta, rad). Each array is streamed into its zip entry:
//! nothing the size of the network is held besides the network.

use std::io::{Seek, Write};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use crate::network::Network;

/// The `.npy` 1.0 header of an array: magic, version, header length, the
/// dict padded with spaces so the data starts on a 64-byte boundary.
fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// A `.npz` being written: each array streamed into its deflated entry.
pub(crate) struct Npz<W: Write + Seek> {
    zip: ZipWriter<W>,
}

impl<W: Write + Seek> Npz<W> {
    pub(crate) fn new(w: W) -> Self {
        Npz {
            zip: ZipWriter::new(w),
        }
    }

    /// One array: its dtype (`<f8`), shape, bytes, and a body writing its
    /// values in C order.
    pub(crate) fn entry(
        &mut self,
        name: &str,
        descr: &str,
        shape: &[usize],
        bytes: usize,
        body: &mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let options = SimpleFileOptions::default()
            .compression_method(CompressionMethod::Deflated)
            .compression_level(Some(1))
            // zip64 for an entry over 2 GiB: deflate's stored blocks can
            // grow incompressible data a little
            .large_file(bytes >= 1 << 31);
        self.zip
            .start_file(format!("{name}.npy"), options)
            .map_err(std::io::Error::other)?;
        self.zip.write_all(&npy_header(descr, shape))?;
        // the zip entry's writer is not buffered: batch the small writes
        let mut b = std::io::BufWriter::with_capacity(1 << 16, &mut self.zip);
        body(&mut b)?;
        b.flush()
    }

    pub(crate) fn finish(self) -> std::io::Result<()> {
        let mut w = self.zip.finish().map_err(std::io::Error::other)?;
        w.flush()
    }
}

pub fn write(
    w: impl Write + Seek,
    net: &Network,
    u: &[f64],
    fixed: &[bool],
    removed: &[bool],
) -> std::io::Result<()> {
    let mut npz = Npz::new(w);
    let (n, m, d) = (net.nodes(), net.springs.len(), net.dim);
    let sp = &net.springs;
    let mut entry = |name: &str,
                     descr: &str,
                     shape: &[usize],
                     bytes: usize,
                     body: &mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>|
     -> std::io::Result<()> { npz.entry(name, descr, shape, bytes, body) };
    entry("positions", "<f8", &[n, d], 8 * n * d, &mut |w| {
        for p in &net.pos {
            for x in &p[..d] {
                w.write_all(&x.to_le_bytes())?;
            }
        }
        Ok(())
    })?;
    entry("displacements", "<f8", &[n, d], 8 * n * d, &mut floats(u))?;
    entry("springs", "<u4", &[m, 2], 8 * m, &mut |w| {
        for s in 0..m {
            w.write_all(&sp.i[s].to_le_bytes())?;
            w.write_all(&sp.j[s].to_le_bytes())?;
        }
        Ok(())
    })?;
    entry("spring_constants", "<f8", &[m], 8 * m, &mut floats(&sp.k))?;
    entry("rest_lengths", "<f8", &[m], 8 * m, &mut floats(&sp.rest))?;
    let an = &net.angles;
    let na = an.len();
    if na > 0 {
        entry("angles", "<u4", &[na, 3], 12 * na, &mut |w| {
            for t in 0..na {
                for v in [an.center[t], an.a[t], an.b[t]] {
                    w.write_all(&v.to_le_bytes())?;
                }
            }
            Ok(())
        })?;
        entry(
            "angle_constants",
            "<f8",
            &[na],
            8 * na,
            &mut floats(&an.beta),
        )?;
        entry("rest_angles", "<f8", &[na], 8 * na, &mut floats(&an.rest))?;
    }
    entry("constraints", "|b1", &[n, d], n * d, &mut |w| {
        for i in 0..n * d {
            w.write_all(&[u8::from(fixed.get(i).copied().unwrap_or(false))])?;
        }
        Ok(())
    })?;
    entry("removed", "|b1", &[m], m, &mut |w| {
        for s in 0..m {
            w.write_all(&[u8::from(removed.get(s).copied().unwrap_or(false))])?;
        }
        Ok(())
    })?;
    // the node masses: a network read back (`network.kind: "given"`) is the
    // same to the bit
    entry("masses", "<f8", &[n], 8 * n, &mut floats(&net.mass))?;
    npz.finish()
}

/// The body of a float64 array entry, its values in order.
pub(crate) fn floats(v: &[f64]) -> impl FnMut(&mut dyn Write) -> std::io::Result<()> + '_ {
    move |w| {
        for x in v {
            w.write_all(&x.to_le_bytes())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::npy_header;

    #[test]
    fn npy_headers_align_the_data_to_64_bytes() {
        for shape in [&[3usize, 2][..], &[7], &[123456789, 3]] {
            let h = npy_header("<f8", shape);
            assert_eq!(h.len() % 64, 0);
            assert_eq!(*h.last().unwrap(), b'\n');
            let len = u16::from_le_bytes([h[8], h[9]]) as usize;
            assert_eq!(len + 10, h.len());
        }
        let bytes = npy_header("<u4", &[5]);
        let h = String::from_utf8_lossy(&bytes[10..]);
        assert!(h.contains("'shape': (5,), }"), "{h}");
    }
}
