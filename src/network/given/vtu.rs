//! VTK XML UnstructuredGrid files (`.vtu`): one `Piece`, its `Points`
//! (Float32 or Float64, 3 components) and its `Cells` (connectivity,
//! offsets, types); cells of type 10 (VTK_TETRA) and 12
//! (VTK_HEXAHEDRON) are kept, 24 (VTK_QUADRATIC_TETRA) read as its 4
//! corners with a note, others skipped and counted. Data arrays in any of
//! VTK's encodings: `ascii`, `binary` (base64, inline) and `appended`
//! (raw or base64), each uncompressed or zlib-compressed
//! (`vtkZLibDataCompressor`), UInt32 or UInt64 headers, either byte order.
//!
//! The XML is parsed by quick-xml; the data arrays are decoded here. Not by
//! the `vtkio` crate: its one release that reads VTU (0.7.0-rc2) gates
//! raw appended data behind a feature it does not declare (so it never
//! reads it) and slices a file's claimed offsets and sizes without bounds
//! checks (a truncated file panics); every size here is checked against
//! the file and the limits before it is allocated.

use std::io::Read;

use base64::Engine;
use quick_xml::events::{BytesStart, Event};

use super::meshfile::{claimed, finite, Cells};
use super::*;
use crate::error::{Error, Result};

/// A `DataArray` as declared, its content not yet decoded.
#[derive(Default)]
struct Array {
    name: String,
    kind: String,
    components: usize,
    format: String,
    offset: usize,
    /// The inline content's bytes in the file.
    text: (usize, usize),
}

#[derive(Clone, Copy)]
struct Layout {
    little: bool,
    header: usize,
    zlib: bool,
}

fn attrs(e: &BytesStart, field: &str) -> Result<Vec<(String, String)>> {
    let mut v = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| {
            Error::invalid(
                field,
                format!("the VTU file's XML has a bad attribute: {err}"),
            )
        })?;
        v.push((
            String::from_utf8_lossy(a.key.as_ref()).into_owned(),
            String::from_utf8_lossy(&a.value).into_owned(),
        ));
    }
    Ok(v)
}

fn get<'a>(a: &'a [(String, String)], key: &str) -> Option<&'a str> {
    a.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

fn scalar_size(kind: &str) -> Option<usize> {
    Some(match kind {
        "Int8" | "UInt8" => 1,
        "Int16" | "UInt16" => 2,
        "Int32" | "UInt32" | "Float32" => 4,
        "Int64" | "UInt64" | "Float64" => 8,
        _ => return None,
    })
}

fn find(s: &[u8], from: usize, what: &[u8]) -> Option<usize> {
    s.get(from..)?
        .windows(what.len())
        .position(|w| w == what)
        .map(|p| from + p)
}

/// base64 characters for `n` bytes.
fn b64_len(n: usize) -> usize {
    n.div_ceil(3).saturating_mul(4)
}

/// An array's own base64 characters for `len` bytes at the start of `t`:
/// appended arrays follow each other, each with its own padding.
fn own(t: &[u8], len: usize) -> &[u8] {
    &t[..b64_len(len).min(t.len())]
}

/// A VTU file read into nodes, cells and the springs on their edges.
pub fn read_vtu(s: &[u8], field: &str, max_nodes: u64, max_springs: u64) -> Result<GivenData> {
    let bad = |m: String| Error::invalid(field, m);
    // the appended data is not XML: the markup is what comes before it
    let (xml, appended, appended_base64) = match find(s, 0, b"<AppendedData") {
        Some(a) => {
            let gt = find(s, a, b">").ok_or_else(|| {
                bad("the VTU file's <AppendedData> tag does not end: truncated".into())
            })?;
            let tag = String::from_utf8_lossy(&s[a..gt]);
            let base64 = tag.contains("\"base64\"");
            let us = find(s, gt, b"_").ok_or_else(|| {
                bad("the VTU file's <AppendedData> has no `_` before its data: truncated".into())
            })?;
            // the data ends at the closing tag (absent: the file is cut)
            let end = s
                .windows(15)
                .rposition(|w| w == b"</AppendedData>")
                .filter(|&e| e > us)
                .unwrap_or(s.len());
            (&s[..a], Some(&s[us + 1..end]), base64)
        }
        None => (s, None, false),
    };
    let mut reader = quick_xml::Reader::from_reader(xml);
    reader.config_mut().check_end_names = false;
    let mut grid = false;
    let mut layout = Layout {
        little: true,
        header: 4,
        zlib: false,
    };
    let mut counts: Option<(u64, u64)> = None;
    let mut pieces = 0;
    let mut section = "";
    let mut points: Option<Array> = None;
    let mut cell_arrays: Vec<Array> = Vec::new();
    loop {
        let event = reader.read_event().map_err(|e| {
            bad(format!(
                "the VTU file's XML is not readable at byte {}: {e}",
                reader.buffer_position()
            ))
        })?;
        let (e, empty) = match &event {
            Event::Eof => break,
            Event::Start(e) => (e.clone(), false),
            Event::Empty(e) => (e.clone(), true),
            Event::End(e) => {
                match e.name().as_ref() {
                    b"Points" | b"Cells" | b"PointData" | b"CellData" => section = "",
                    _ => {}
                }
                continue;
            }
            _ => continue,
        };
        let a = attrs(&e, field)?;
        match e.name().as_ref() {
            b"VTKFile" => {
                if get(&a, "type") != Some("UnstructuredGrid") {
                    return Err(bad(format!(
                        "the VTU file is a VTK {:?} file, and msm reads an UnstructuredGrid",
                        get(&a, "type").unwrap_or("")
                    )));
                }
                grid = true;
                layout.little = get(&a, "byte_order") != Some("BigEndian");
                layout.header = if get(&a, "header_type") == Some("UInt64") {
                    8
                } else {
                    4
                };
                layout.zlib = match get(&a, "compressor") {
                    None | Some("") => false,
                    Some("vtkZLibDataCompressor") => true,
                    Some(c) => {
                        return Err(bad(format!(
                            "the VTU file's data is compressed by {c}, and msm reads vtkZLibDataCompressor (zlib) or uncompressed data"
                        )))
                    }
                };
            }
            b"Piece" => {
                pieces += 1;
                if pieces > 1 {
                    return Err(bad("the VTU file has more than one Piece: msm reads one (merge them, e.g. with ParaView's Merge Blocks)".into()));
                }
                let num = |k: &str| -> Result<u64> {
                    get(&a, k)
                        .and_then(|v| v.trim().parse().ok())
                        .ok_or_else(|| bad(format!("the VTU file's Piece has no {k}")))
                };
                let (n, c) = (num("NumberOfPoints")?, num("NumberOfCells")?);
                claimed(field, "nodes", n, max_nodes, max_springs)?;
                claimed(field, "cells", c, max_nodes, max_springs)?;
                counts = Some((n, c));
            }
            b"Points" => section = "points",
            b"Cells" => section = "cells",
            b"PointData" | b"CellData" => section = "data",
            b"DataArray" if section == "points" || section == "cells" => {
                let start = reader.buffer_position() as usize;
                let end = if empty {
                    start
                } else {
                    find(xml, start, b"</DataArray").ok_or_else(|| {
                        bad(format!(
                            "the VTU file's DataArray at byte {start} does not end: truncated"
                        ))
                    })?
                };
                let arr = Array {
                    name: get(&a, "Name").unwrap_or("").to_string(),
                    kind: get(&a, "type").unwrap_or("").to_string(),
                    components: get(&a, "NumberOfComponents")
                        .and_then(|v| v.trim().parse().ok())
                        .unwrap_or(1),
                    format: get(&a, "format").unwrap_or("ascii").to_string(),
                    offset: get(&a, "offset")
                        .and_then(|v| v.trim().parse().ok())
                        .unwrap_or(0),
                    text: (start, end),
                };
                if section == "points" {
                    if points.is_none() {
                        points = Some(arr);
                    }
                } else {
                    cell_arrays.push(arr);
                }
            }
            _ => {}
        }
    }
    if !grid {
        return Err(bad(
            "the file is not a VTK XML file (no <VTKFile type=\"UnstructuredGrid\">)".into(),
        ));
    }
    let Some((n, c)) = counts else {
        return Err(bad("the VTU file has no Piece".into()));
    };
    let (n, c) = (n as usize, c as usize);
    let src = Source {
        xml,
        appended,
        appended_base64,
        layout,
        field,
    };
    let Some(pts) = points else {
        return Err(bad("the VTU file's Piece has no Points".into()));
    };
    if pts.components != 3 || !(pts.kind == "Float32" || pts.kind == "Float64") {
        return Err(bad(format!(
            "the VTU file's Points are {} {}, and msm reads 3 components of Float32 or Float64",
            pts.components, pts.kind
        )));
    }
    let xyz = src.floats(&pts, 3 * n)?;
    let mut pos = Vec::with_capacity(n);
    for v in 0..n {
        let p = [xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]];
        pos.push(finite(field, p, || format!("the VTU file's point {v}"))?);
    }
    drop(xyz);
    let named = |name: &str| {
        cell_arrays
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| bad(format!("the VTU file's Cells have no {name:?} DataArray")))
    };
    let offsets = src.ints(named("offsets")?, c)?;
    let types = src.ints(named("types")?, c)?;
    let mut last = 0i64;
    for (k, &o) in offsets.iter().enumerate() {
        if o < last {
            return Err(bad(format!(
                "the VTU file's cell offsets decrease at cell {k} ({o} after {last})"
            )));
        }
        last = o;
    }
    // a cell of more than 64 nodes on average is no mesh msm reads
    if last as u64 > 64 * c as u64 {
        return Err(bad(format!(
            "the VTU file's cells claim {last} corners for {c} cells, more than 64 each"
        )));
    }
    let conn = src.ints(named("connectivity")?, last as usize)?;
    let mut cells = Cells::default();
    let (mut start, mut quadratic) = (0usize, 0u64);
    for k in 0..c {
        let end = offsets[k] as usize;
        let corners = &conn[start..end];
        let kind = types[k];
        let want = match kind {
            10 => 4,
            24 => 10,
            12 => 8,
            _ => {
                cells.skip(format!("cells of VTK type {kind}"), 1);
                start = end;
                continue;
            }
        };
        if corners.len() != want {
            return Err(bad(format!(
                "the VTU file's cell {k} (type {kind}) has {} corners, and its type has {want}",
                corners.len()
            )));
        }
        let mut id = [0u64; 8];
        for (slot, &v) in corners.iter().enumerate() {
            if v < 0 || v as usize >= n {
                return Err(bad(format!(
                    "the VTU file's cell {k} names point {v}, and there are {n} points"
                )));
            }
            if slot < 8 {
                id[slot] = v as u64;
            }
        }
        if kind == 12 {
            cells.hexes.push(id);
        } else {
            cells.tets.push([id[0], id[1], id[2], id[3]]);
            quadratic += u64::from(kind == 24);
        }
        start = end;
    }
    if quadratic > 0 {
        cells.notes.push(format!(
            "{quadratic} quadratic tetrahedra (VTK type 24) read as their 4 corners: their mid-edge nodes are nodes without springs (floppy)"
        ));
    }
    cells.data(field, pos, max_springs)
}

struct Source<'a> {
    xml: &'a [u8],
    appended: Option<&'a [u8]>,
    appended_base64: bool,
    layout: Layout,
    field: &'a str,
}

impl Source<'_> {
    fn bad(&self, m: String) -> Error {
        Error::invalid(self.field, m)
    }

    /// One scalar's bytes (1 to 8), little-endian in the low bytes of a
    /// word whatever the file's byte order.
    fn word(&self, c: &[u8]) -> [u8; 8] {
        let mut w = [0u8; 8];
        w[..c.len()].copy_from_slice(c);
        if !self.layout.little {
            w[..c.len()].reverse();
        }
        w
    }

    fn floats(&self, a: &Array, count: usize) -> Result<Vec<f64>> {
        if a.format == "ascii" {
            return self.ascii(a, count);
        }
        let b = self.bytes(a, count)?;
        let size = scalar_size(&a.kind).expect("a float type");
        Ok(b.chunks_exact(size)
            .map(|c| {
                let w = self.word(c);
                if size == 4 {
                    f32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64
                } else {
                    f64::from_le_bytes(w)
                }
            })
            .collect())
    }

    fn ints(&self, a: &Array, count: usize) -> Result<Vec<i64>> {
        if a.kind.starts_with("Float") || scalar_size(&a.kind).is_none() {
            return Err(self.bad(format!(
                "the VTU file's {:?} DataArray is of type {:?}, and its values are integers",
                a.name, a.kind
            )));
        }
        if a.format == "ascii" {
            let v = self.ascii(a, count)?;
            return v
                .iter()
                .enumerate()
                .map(|(k, &x)| {
                    if x.fract() == 0.0 && x.abs() < 9.0e15 {
                        Ok(x as i64)
                    } else {
                        Err(self.bad(format!(
                            "the VTU file's {:?}[{k}] = {x} is not an integer",
                            a.name
                        )))
                    }
                })
                .collect();
        }
        let b = self.bytes(a, count)?;
        let size = scalar_size(&a.kind).expect("an int type");
        let signed = a.kind.starts_with("Int");
        Ok(b.chunks_exact(size)
            .map(|c| {
                let u = u64::from_le_bytes(self.word(c));
                if signed && size < 8 && u >> (8 * size - 1) & 1 == 1 {
                    (u | (u64::MAX << (8 * size))) as i64
                } else {
                    u as i64
                }
            })
            .collect())
    }

    fn ascii(&self, a: &Array, count: usize) -> Result<Vec<f64>> {
        let text = &self.xml[a.text.0..a.text.1];
        if count.saturating_mul(2) > text.len() + 1 {
            return Err(self.bad(format!(
                "the VTU file's {:?} DataArray holds fewer than the {count} values the Piece claims: truncated",
                a.name
            )));
        }
        let mut v = Vec::with_capacity(count);
        for w in text
            .split(|b| b.is_ascii_whitespace())
            .filter(|w| !w.is_empty())
        {
            let x: f64 = std::str::from_utf8(w)
                .ok()
                .and_then(|t| t.parse().ok())
                .ok_or_else(|| {
                    self.bad(format!(
                        "the VTU file's {:?} DataArray: value {} ({:?}) is not a number",
                        a.name,
                        v.len(),
                        String::from_utf8_lossy(&w[..w.len().min(40)])
                    ))
                })?;
            v.push(x);
        }
        if v.len() != count {
            return Err(self.bad(format!(
                "the VTU file's {:?} DataArray has {} values, and the Piece claims {count}",
                a.name,
                v.len()
            )));
        }
        Ok(v)
    }

    /// The array's decoded bytes (`count` values of its type), from
    /// base64 or raw, inline or appended, decompressed.
    fn bytes(&self, a: &Array, count: usize) -> Result<Vec<u8>> {
        let size = scalar_size(&a.kind).ok_or_else(|| {
            self.bad(format!(
                "the VTU file's {:?} DataArray has type {:?}",
                a.name, a.kind
            ))
        })?;
        let want = count * size;
        let name = &a.name;
        let truncated = || {
            self.bad(format!(
                "the VTU file's {name:?} DataArray is shorter than its header says: truncated"
            ))
        };
        let h = self.layout.header;
        let (raw, base64): (&[u8], bool) = match a.format.as_str() {
            "binary" => (&self.xml[a.text.0..a.text.1], true),
            "appended" => {
                let Some(app) = self.appended else {
                    return Err(self.bad(format!("the VTU file's {name:?} DataArray is appended, and the file has no AppendedData")));
                };
                (
                    app.get(a.offset..).ok_or_else(truncated)?,
                    self.appended_base64,
                )
            }
            f => {
                return Err(self.bad(format!(
                    "the VTU file's {name:?} DataArray has format {f:?}: ascii, binary or appended"
                )))
            }
        };
        // a header number; usize::MAX (refused as a size below) when the
        // header is short
        let header_num = |b: &[u8]| -> usize {
            if b.len() < h {
                return usize::MAX;
            }
            let mut w = [0u8; 8];
            w[..h].copy_from_slice(&b[..h]);
            if !self.layout.little {
                w[..h].reverse();
            }
            u64::from_le_bytes(w) as usize
        };
        // the data's length in bytes, from its header: the compressed
        // blocks' sizes, or the one size
        let data_len = |header: &[u8]| {
            if self.layout.zlib {
                (0..(header.len() / h).saturating_sub(3))
                    .map(|k| header_num(&header[(3 + k) * h..]))
                    .fold(0usize, usize::saturating_add)
            } else {
                header_num(header)
            }
        };
        // base64: the header and the data are encoded apart (VTK's way),
        // or as one stream; whitespace is not part of it
        let text: Vec<u8>;
        let b64 = base64::engine::general_purpose::STANDARD;
        let decode = |t: &[u8]| {
            b64.decode(t).map_err(|e| {
                self.bad(format!(
                    "the VTU file's {name:?} DataArray is not base64: {e}"
                ))
            })
        };
        let (header, body): (Vec<u8>, Vec<u8>);
        if base64 {
            text = raw
                .iter()
                .copied()
                .filter(|b| !b.is_ascii_whitespace())
                .take_while(|&b| b != b'<')
                .collect();
            let first = if self.layout.zlib { 3 * h } else { h };
            let head_chars = b64_len(first);
            let lead = decode(text.get(..head_chars).ok_or_else(truncated)?);
            let apart = text[..head_chars].contains(&b'=') || self.layout.zlib;
            if self.layout.zlib {
                let lead = lead?;
                let blocks = header_num(&lead);
                if blocks > want + 1 {
                    return Err(truncated());
                }
                let full = (3 + blocks) * h;
                let hc = b64_len(full);
                header = decode(text.get(..hc).ok_or_else(truncated)?)?;
                body = decode(own(&text[hc..], data_len(&header)))?;
            } else if apart {
                header = lead?;
                body = decode(own(&text[head_chars..], data_len(&header)))?;
            } else {
                let all = decode(&text[..b64_len(h + want).min(text.len())])?;
                header = all[..h.min(all.len())].to_vec();
                body = all.get(h..).unwrap_or_default().to_vec();
            }
        } else {
            let first = if self.layout.zlib { 3 * h } else { h };
            let lead = raw.get(..first).ok_or_else(truncated)?;
            let full = if self.layout.zlib {
                let blocks = header_num(lead);
                if blocks > want + 1 {
                    return Err(truncated());
                }
                (3 + blocks) * h
            } else {
                h
            };
            header = raw.get(..full).ok_or_else(truncated)?.to_vec();
            body = raw
                .get(full..full.saturating_add(data_len(&header)))
                .ok_or_else(truncated)?
                .to_vec();
        }
        if header.len() < h {
            return Err(truncated());
        }
        if !self.layout.zlib {
            let n = header_num(&header);
            if n != want || body.len() < want {
                return Err(self.bad(format!(
                    "the VTU file's {name:?} DataArray holds {} bytes, and the Piece's counts need {want}",
                    n.min(body.len())
                )));
            }
            let mut body = body;
            body.truncate(want);
            return Ok(body);
        }
        // zlib: [blocks, block size, last block size, compressed sizes...]
        let blocks = header_num(&header);
        if header.len() < (3 + blocks) * h {
            return Err(truncated());
        }
        let block = header_num(&header[h..]);
        let last = header_num(&header[2 * h..]);
        let total = if blocks == 0 {
            0
        } else {
            (blocks - 1)
                .saturating_mul(block)
                .saturating_add(if last == 0 { block } else { last })
        };
        if total != want {
            return Err(self.bad(format!(
                "the VTU file's {name:?} DataArray holds {total} bytes, and the Piece's counts need {want}"
            )));
        }
        let mut out = Vec::with_capacity(want);
        let mut at = 0usize;
        for k in 0..blocks {
            let csize = header_num(&header[(3 + k) * h..]);
            let chunk = body
                .get(at..at.saturating_add(csize))
                .ok_or_else(truncated)?;
            at += csize;
            let size = if k + 1 == blocks && last != 0 {
                last
            } else {
                block
            };
            let before = out.len();
            flate2::read::ZlibDecoder::new(chunk)
                .take(size as u64)
                .read_to_end(&mut out)
                .map_err(|e| {
                    self.bad(format!(
                        "the VTU file's {name:?} DataArray does not decompress: {e}"
                    ))
                })?;
            if out.len() - before != size {
                return Err(truncated());
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube of five tetrahedra and one triangle (type 5, skipped),
    /// ASCII.
    fn cube() -> String {
        let xyz: Vec<String> = (0..8)
            .map(|v| format!("{} {} {}", v & 1, v >> 1 & 1, v >> 2 & 1))
            .collect();
        format!(
            r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
<UnstructuredGrid><Piece NumberOfPoints="8" NumberOfCells="6">
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">{}</DataArray></Points>
<Cells>
<DataArray type="Int32" Name="connectivity" format="ascii">1 2 4 7 0 1 2 4 3 1 2 7 5 1 4 7 6 2 4 7 0 1 2</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">4 8 12 16 20 23</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">10 10 10 10 10 5</DataArray>
</Cells></Piece></UnstructuredGrid></VTKFile>
"#,
            xyz.join(" ")
        )
    }

    fn refused(s: &str) -> String {
        read_vtu(s.as_bytes(), "network.file", 100, 1000)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_cube_reads_its_tetrahedra_and_skips_its_triangle() {
        let d = read_vtu(cube().as_bytes(), "network.file", 100, 1000).unwrap();
        assert_eq!(d.pos.len(), 8);
        assert_eq!(d.tets.len(), 5);
        assert_eq!(d.springs.len(), 18);
        assert_eq!(d.skipped_cells["cells of VTK type 5"], 1);
    }

    #[test]
    fn bad_vtu_files_are_refused_with_the_reason() {
        let c = cube();
        let m = refused(&c.replace("UnstructuredGrid\" version", "PolyData\" version"));
        assert!(m.contains("PolyData"), "{m}");
        let m = refused(&c.replace("NumberOfPoints=\"8\"", "NumberOfPoints=\"800\""));
        assert!(m.contains("max_nodes"), "{m}");
        let m = refused(&c.replace("NumberOfPoints=\"8\"", "NumberOfPoints=\"9\""));
        assert!(m.contains("27 values"), "{m}");
        let m = refused(&c.replace("Name=\"connectivity\"", "Name=\"conn\""));
        assert!(m.contains("no \"connectivity\""), "{m}");
        let m = refused(&c.replace("6 2 4 7 0 1 2", "6 2 4 9 0 1 2"));
        assert!(m.contains("cell 4 names point 9"), "{m}");
        let m = refused(&c.replace("format=\"ascii\">0 0 0", "format=\"ascii\">0 nan 0"));
        assert!(m.contains("point 0") && m.contains("not a finite"), "{m}");
        let m = refused(&c.replace("4 8 12 16 20 23", "4 8 12 16 21 23"));
        assert!(m.contains("cell 4 (type 10) has 5 corners"), "{m}");
        let m = refused(&c.replace("4 8 12 16 20 23", "4 8 12 10 20 23"));
        assert!(m.contains("offsets decrease at cell 3"), "{m}");
        let m = refused(&c.replace(
            "byte_order=\"LittleEndian\"",
            "byte_order=\"LittleEndian\" compressor=\"vtkLZMADataCompressor\"",
        ));
        assert!(m.contains("vtkLZMADataCompressor"), "{m}");
        let m = refused(&c.replace(
            "</Piece>",
            "</Piece><Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"></Piece>",
        ));
        assert!(m.contains("more than one Piece"), "{m}");
        let m = refused(&c[..c.find("<Cells>").unwrap()]);
        assert!(m.contains("no \"offsets\""), "{m}");
        // binary: a header claiming more bytes than there are
        let b64 = base64::engine::general_purpose::STANDARD;
        let bin = c.replace(
            "format=\"ascii\">10 10 10 10 10 5",
            &format!(
                "format=\"binary\">{}{}",
                b64.encode(7u32.to_le_bytes()),
                b64.encode([10u8; 6])
            ),
        );
        let m = refused(&bin);
        assert!(m.contains("\"types\" DataArray holds"), "{m}");
        // appended raw data cut short
        let app = c
            .replace(
                "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10 10 10 10 10 5</DataArray>",
                "<DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"0\"/>",
            )
            .replace("</VTKFile>", "<AppendedData encoding=\"raw\">_\x06\x00\x00\x00\x0a\x0a</AppendedData></VTKFile>");
        let m = refused(&app);
        assert!(m.contains("truncated"), "{m}");
    }
}
