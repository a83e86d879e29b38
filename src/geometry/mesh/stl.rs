//! STL, binary and ASCII, through `stl_io`. A binary file is exactly 84 + 50
//! n bytes for the n triangles its header claims, so a header claiming 10^9
//! triangles in a small file is refused from the size before any read. The
//! binary/ASCII decision is ours (by that size rule): `stl_io` takes any file
//! starting with `solid ` for ASCII, and some exporters start binary headers
//! with it, so such a header's first bytes are masked before `stl_io` sees it.

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use super::check::Raw;
use super::error::{MeshError, Problem};
use super::read::{one_group, too_many, Format};

const HEADER: u64 = 84;
const RECORD: u64 = 50;

/// The triangle count a binary header claims, when `head` has one.
fn claimed(head: &[u8]) -> Option<u64> {
    let c = head.get(80..84)?;
    Some(u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as u64)
}

/// Is this a binary STL: 84 + 50 n bytes for the n its header claims, or a
/// file that does not start as ASCII STL does (then [`read`] says what is
/// wrong with its size)?
pub(crate) fn is_binary(head: &[u8], size: u64) -> bool {
    match claimed(head) {
        Some(n) => size == HEADER + RECORD * n,
        None => false,
    }
}

pub(crate) fn read(path: &Path, size: u64, max_triangles: usize) -> Result<Raw, MeshError> {
    let io = |e: std::io::Error| {
        MeshError::new(
            Problem::Format,
            format!("STL file cut short or unreadable: {e}"),
        )
    };
    let mut file = File::open(path).map_err(io)?;
    let mut head = [0u8; 84];
    let got = read_up_to(&mut file, &mut head).map_err(io)?;
    let head = &head[..got];
    let ascii = String::from_utf8_lossy(&head[..got.min(6)])
        .trim_start()
        .starts_with("solid")
        && !is_binary(head, size);
    let triangles = if ascii {
        file.seek(SeekFrom::Start(0)).map_err(io)?;
        let mut reader = BufReader::new(file);
        let iter = stl_io::create_stl_reader(&mut reader).map_err(io)?;
        collect(iter, max_triangles)?
    } else {
        let Some(n) = claimed(head) else {
            return Err(MeshError::format(format!(
                "a binary STL file has an 84-byte header; this one has {size} bytes"
            )));
        };
        too_many(n, max_triangles, "the binary STL header claims")?;
        if size != HEADER + RECORD * n {
            return Err(MeshError::format(format!(
                "the binary STL header claims {n} triangles, which take {} bytes, but the file has {size}",
                HEADER + RECORD * n
            )));
        }
        let mut masked = Masked { file, pos: 0 };
        masked.seek(SeekFrom::Start(0)).map_err(io)?;
        let iter = stl_io::create_stl_reader(&mut masked).map_err(io)?;
        collect(iter, max_triangles)?
    };
    let mut vertices = Vec::with_capacity(triangles.len() * 3);
    let mut tris = Vec::with_capacity(triangles.len());
    for t in triangles {
        let base = vertices.len() as u32;
        vertices.extend(t.vertices.iter().map(|v| v.0.map(f64::from)));
        tris.push([base, base + 1, base + 2]);
    }
    Ok(one_group(Format::Stl, vertices, tris))
}

fn read_up_to(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..])? {
            0 => break,
            n => got += n,
        }
    }
    Ok(got)
}

fn collect(
    iter: Box<dyn stl_io::TriangleIterator<Item = std::io::Result<stl_io::Triangle>> + '_>,
    max_triangles: usize,
) -> Result<Vec<stl_io::Triangle>, MeshError> {
    let mut out = Vec::new();
    for t in iter {
        let t = t.map_err(|e| MeshError::format(format!("STL file unreadable: {e}")))?;
        out.push(t);
        if out.len() > max_triangles {
            too_many(out.len() as u64, max_triangles, "the STL file has at least")?;
        }
    }
    Ok(out)
}

/// A binary STL file whose first five bytes read as zeros (the header is
/// free text that a reader ignores), so that `stl_io` never takes it for
/// ASCII.
struct Masked {
    file: File,
    pos: u64,
}

impl Read for Masked {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.file.read(buf)?;
        for (i, b) in buf[..n].iter_mut().enumerate() {
            if self.pos + (i as u64) < 5 {
                *b = 0;
            }
        }
        self.pos += n as u64;
        Ok(n)
    }
}

impl Seek for Masked {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.file.seek(to)?;
        Ok(self.pos)
    }
}
