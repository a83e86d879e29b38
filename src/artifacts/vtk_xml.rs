//! VTK XML files of the deformed network: UnstructuredGrid (`.vtu`, one
//! VTK_LINE cell per spring) or PolyData (`.vtp`, springs as `Lines`), binary:
//! every array zlib-compressed in blocks (`vtkZLibDataCompressor`, UInt64
//! headers) in the appended raw section. Opens in ParaView and with VTK's own
//! readers and meshio. Point data: `displacement`, `constrained` (1 where that
//! component is prescribed), and `stress` (6 components, Voigt xx yy zz yz
//! xz xy) for the scenes that measure a node stress, and `mode_1`, `mode_2`,
//! ... (3 components) for the mode shapes of `modes`; cell data: `spring` (the spring's index in the
//! network; removed springs are left out), `spring_force` (k (L - L0), tension
//! positive), `strain` (L/L0 - 1).
//!
//! Streamed: each array is generated value by value, compressed a batch of
//! blocks at a time (the blocks of a batch in parallel) and written, so memory
//! does not grow with the network. An array's block sizes and its offset in
//! the appended section are known only once it is compressed: the block
//! header is reserved and written by seeking back, and the XML part is given
//! room for the widest offsets, then written with the real ones, padded with
//! whitespace between elements.

use std::io::{Seek, SeekFrom, Write};

use flate2::write::ZlibEncoder;
use flate2::Compression;
use rayon::prelude::*;

use super::spring_length;
use crate::network::Network;

/// Uncompressed bytes per block (VTK's readers take any size from the header).
const BLOCK: usize = 1 << 18;
/// Blocks compressed together, in parallel.
const BATCH: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    UnstructuredGrid,
    PolyData,
}

/// What each array holds, in the order it is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Data {
    Displacement,
    Constrained,
    Stress,
    /// The k-th extra displacement field (a mode shape).
    Mode(usize),
    Spring,
    Force,
    Strain,
    Points,
    Connectivity,
    Offsets,
    Types,
}

struct Array {
    data: Data,
    name: std::borrow::Cow<'static, str>,
    vtk_type: &'static str,
    components: usize,
    /// Bytes of one component.
    size: usize,
    /// Values (tuples) in the array.
    tuples: usize,
}

#[allow(clippy::too_many_arguments)]
pub fn write(
    mut w: impl Write + Seek,
    kind: Kind,
    net: &Network,
    u: &[f64],
    fixed: &[bool],
    removed: &[bool],
    stress: &[[f64; 6]],
    modes: &[Vec<f64>],
) -> std::io::Result<()> {
    let n = net.nodes();
    let is_removed = |s: usize| removed.get(s).copied().unwrap_or(false);
    let kept = (0..net.springs.len()).filter(|&s| !is_removed(s)).count();
    // 32-bit ids while they fit (they always do below 2^31 nodes)
    let wide = n > i32::MAX as usize || 2 * kept > i32::MAX as usize;
    let (int_type, int_size) = if wide { ("Int64", 8) } else { ("Int32", 4) };
    let array = |data, name: &'static str, vtk_type, components, size, tuples| Array {
        data,
        name: name.into(),
        vtk_type,
        components,
        size,
        tuples,
    };
    let mut point_data = vec![
        array(Data::Displacement, "displacement", "Float64", 3, 8, n),
        array(Data::Constrained, "constrained", "UInt8", 3, 1, n),
    ];
    if stress.len() == n && n > 0 {
        point_data.push(array(Data::Stress, "stress", "Float64", 6, 8, n));
    }
    for (k, m) in modes.iter().enumerate() {
        if m.len() == net.dim * n {
            point_data.push(Array {
                name: format!("mode_{}", k + 1).into(),
                ..array(Data::Mode(k), "", "Float64", 3, 8, n)
            });
        }
    }
    let cell_data = [
        array(Data::Spring, "spring", "UInt32", 1, 4, kept),
        array(Data::Force, "spring_force", "Float64", 1, 8, kept),
        array(Data::Strain, "strain", "Float64", 1, 8, kept),
    ];
    let points = [array(Data::Points, "Points", "Float64", 3, 8, n)];
    let mut cells = vec![
        array(
            Data::Connectivity,
            "connectivity",
            int_type,
            1,
            int_size,
            2 * kept,
        ),
        array(Data::Offsets, "offsets", int_type, 1, int_size, kept),
    ];
    if kind == Kind::UnstructuredGrid {
        cells.push(array(Data::Types, "types", "UInt8", 1, 1, kept));
    }

    let (grid, cells_tag) = match kind {
        Kind::UnstructuredGrid => ("UnstructuredGrid", "Cells"),
        Kind::PolyData => ("PolyData", "Lines"),
    };
    let piece = match kind {
        Kind::UnstructuredGrid => format!("NumberOfPoints=\"{n}\" NumberOfCells=\"{kept}\""),
        Kind::PolyData => format!(
            "NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"{kept}\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"0\""
        ),
    };
    let sections: [(String, &[Array]); 4] = [
        ("PointData Vectors=\"displacement\"".into(), &point_data),
        ("CellData Scalars=\"spring_force\"".into(), &cell_data),
        ("Points".into(), &points),
        (cells_tag.into(), &cells),
    ];
    let arrays: Vec<&Array> = sections.iter().flat_map(|(_, a)| a.iter()).collect();
    // The XML part, given each array's offset in the appended section, and
    // `pad` spaces before `<AppendedData>` (whitespace between elements).
    let header = |offsets: &[u64], pad: usize| -> String {
        let mut xml = format!(
            "<?xml version=\"1.0\"?>\n<!-- msm network, deformed (units a0, k0) -->\n\
             <VTKFile type=\"{grid}\" version=\"1.0\" byte_order=\"LittleEndian\" \
             header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\">\n  <{grid}>\n    \
             <Piece {piece}>\n"
        );
        let mut offset = offsets.iter();
        for (open, arrays) in &sections {
            let tag = open.split(' ').next().unwrap_or_default();
            xml.push_str(&format!("      <{open}>\n"));
            for a in arrays.iter() {
                xml.push_str(&format!(
                    "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" \
                     format=\"appended\" offset=\"{}\"/>\n",
                    a.vtk_type,
                    a.name,
                    a.components,
                    offset.next().copied().unwrap_or_default()
                ));
            }
            xml.push_str(&format!("      </{tag}>\n"));
        }
        xml.push_str(&format!("    </Piece>\n  </{grid}>\n  "));
        xml.push_str(&" ".repeat(pad));
        xml.push_str("<AppendedData encoding=\"raw\">\n   _");
        xml
    };
    // Room for the XML with the widest offsets; the data follows it. Once the
    // offsets are known, the XML is written there, padded to fill the room.
    let room = header(&vec![u64::MAX; arrays.len()], 0).len();

    w.write_all(&vec![b' '; room])?;
    let mut offsets = Vec::with_capacity(arrays.len());
    for a in &arrays {
        offsets.push(w.stream_position()? - room as u64);
        let mut sink = Blocks::begin(&mut w, a.tuples * a.components * a.size)?;
        fill(&mut sink, a, net, u, fixed, stress, modes, &is_removed)?;
        sink.finish()?;
    }
    w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")?;
    let short = header(&offsets, 0).len();
    w.seek(SeekFrom::Start(0))?;
    w.write_all(header(&offsets, room - short).as_bytes())?;
    w.flush()
}

/// Generate one array's values into the sink.
#[allow(clippy::too_many_arguments)]
fn fill<W: Write + Seek>(
    sink: &mut Blocks<'_, W>,
    a: &Array,
    net: &Network,
    u: &[f64],
    fixed: &[bool],
    stress: &[[f64; 6]],
    modes: &[Vec<f64>],
    is_removed: &dyn Fn(usize) -> bool,
) -> std::io::Result<()> {
    let d = net.dim;
    let sp = &net.springs;
    let kept = || (0..sp.len()).filter(|&s| !is_removed(s));
    let data = a.data;
    match data {
        Data::Displacement | Data::Points | Data::Constrained => {
            for v in 0..net.nodes() {
                for c in 0..3 {
                    let x = if c < d { u[d * v + c] } else { 0.0 };
                    match data {
                        Data::Displacement => sink.put(&x.to_le_bytes())?,
                        Data::Points => sink.put(&(net.pos[v][c] + x).to_le_bytes())?,
                        _ => {
                            let prescribed = c < d && fixed.get(d * v + c) == Some(&true);
                            sink.put(&[u8::from(prescribed)])?
                        }
                    }
                }
            }
        }
        Data::Mode(k) => {
            let m = &modes[k];
            for v in 0..net.nodes() {
                for c in 0..3 {
                    let x = if c < d { m[d * v + c] } else { 0.0 };
                    sink.put(&x.to_le_bytes())?;
                }
            }
        }
        Data::Stress => {
            for v in stress {
                for x in v {
                    sink.put(&x.to_le_bytes())?;
                }
            }
        }
        Data::Spring => {
            for s in kept() {
                sink.put(&(s as u32).to_le_bytes())?;
            }
        }
        Data::Force | Data::Strain => {
            for s in kept() {
                let len = spring_length(net, u, s);
                let x = if data == Data::Force {
                    sp.k[s] * (len - sp.rest[s])
                } else {
                    len / sp.rest[s] - 1.0
                };
                sink.put(&x.to_le_bytes())?;
            }
        }
        Data::Connectivity | Data::Offsets => {
            let wide = a.size == 8;
            let mut put = |x: u64| {
                if wide {
                    sink.put(&(x as i64).to_le_bytes())
                } else {
                    sink.put(&(x as i32).to_le_bytes())
                }
            };
            for (c, s) in kept().enumerate() {
                if data == Data::Connectivity {
                    put(sp.i[s] as u64)?;
                    put(sp.j[s] as u64)?;
                } else {
                    put(2 * (c as u64 + 1))?;
                }
            }
        }
        Data::Types => {
            const VTK_LINE: u8 = 3;
            for _ in kept() {
                sink.put(&[VTK_LINE])?;
            }
        }
    }
    Ok(())
}

/// One array's compressed blocks, written as they fill; its header (block
/// count, block size, last block's size, each block's compressed size) is
/// reserved first and written once the sizes are known.
struct Blocks<'a, W: Write + Seek> {
    w: &'a mut W,
    header_at: u64,
    total: usize,
    block: Vec<u8>,
    batch: Vec<Vec<u8>>,
    sizes: Vec<u64>,
}

impl<'a, W: Write + Seek> Blocks<'a, W> {
    fn begin(w: &'a mut W, total: usize) -> std::io::Result<Self> {
        let header_at = w.stream_position()?;
        let blocks = total.div_ceil(BLOCK);
        w.write_all(&vec![0u8; 8 * (3 + blocks)])?;
        Ok(Blocks {
            w,
            header_at,
            total,
            block: Vec::with_capacity(BLOCK.min(total)),
            batch: Vec::new(),
            sizes: Vec::with_capacity(blocks),
        })
    }

    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        let mut rest = bytes;
        while !rest.is_empty() {
            let room = BLOCK - self.block.len();
            let (now, later) = rest.split_at(room.min(rest.len()));
            self.block.extend_from_slice(now);
            rest = later;
            if self.block.len() == BLOCK {
                let full = std::mem::replace(&mut self.block, Vec::with_capacity(BLOCK));
                self.batch.push(full);
                if self.batch.len() == BATCH {
                    self.flush_batch()?;
                }
            }
        }
        Ok(())
    }

    fn flush_batch(&mut self) -> std::io::Result<()> {
        let compressed: Vec<std::io::Result<Vec<u8>>> = self
            .batch
            .par_iter()
            .map(|b| {
                let mut z = ZlibEncoder::new(Vec::with_capacity(b.len() / 2), Compression::fast());
                z.write_all(b)?;
                z.finish()
            })
            .collect();
        self.batch.clear();
        for c in compressed {
            let c = c?;
            self.w.write_all(&c)?;
            self.sizes.push(c.len() as u64);
        }
        Ok(())
    }

    fn finish(mut self) -> std::io::Result<()> {
        if !self.block.is_empty() {
            let last = std::mem::take(&mut self.block);
            self.batch.push(last);
        }
        self.flush_batch()?;
        let blocks = self.total.div_ceil(BLOCK);
        if self.sizes.len() != blocks {
            return Err(std::io::Error::other(format!(
                "an array of {} bytes filled {} blocks, expected {blocks}",
                self.total,
                self.sizes.len()
            )));
        }
        let end = self.w.stream_position()?;
        self.w.seek(SeekFrom::Start(self.header_at))?;
        let mut header = Vec::with_capacity(8 * (3 + blocks));
        for x in [blocks as u64, BLOCK as u64, (self.total % BLOCK) as u64]
            .into_iter()
            .chain(self.sizes.iter().copied())
        {
            header.extend_from_slice(&x.to_le_bytes());
        }
        self.w.write_all(&header)?;
        self.w.seek(SeekFrom::Start(end))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::io::Read;

    use super::*;
    use crate::artifacts::tests::cubic_box;

    /// The arrays of a file this module wrote, decoded as a VTK reader does:
    /// each DataArray's offset into the appended section, its UInt64 block
    /// header, the zlib blocks. (name, raw bytes) in the order of the XML.
    fn decode(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
        let text = String::from_utf8_lossy(bytes);
        let start = text.find("encoding=\"raw\">").unwrap();
        let data = start + bytes[start..].iter().position(|&b| b == b'_').unwrap() + 1;
        let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        let mut out = Vec::new();
        for tag in text[..start].split("<DataArray ").skip(1) {
            let attr = |key: &str| {
                let from = tag.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
                tag[from..from + tag[from..].find('"').unwrap()].to_string()
            };
            let at = data + attr("offset").parse::<usize>().unwrap();
            let (blocks, block, last) = (word(at), word(at + 8), word(at + 16));
            let mut pos = at + 24 + 8 * blocks;
            let mut raw = Vec::new();
            for b in 0..blocks {
                let size = word(at + 24 + 8 * b);
                let mut z = flate2::read::ZlibDecoder::new(&bytes[pos..pos + size]);
                let before = raw.len();
                z.read_to_end(&mut raw).unwrap();
                let want = if b + 1 == blocks && last > 0 {
                    last
                } else {
                    block
                };
                assert_eq!(raw.len() - before, want, "block {b} of {}", attr("Name"));
                pos += size;
            }
            out.push((attr("Name"), raw));
        }
        out
    }

    fn f64s(b: &[u8]) -> Vec<f64> {
        b.chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn i32s(b: &[u8]) -> Vec<i32> {
        b.chunks(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    #[test]
    fn the_arrays_decode_to_the_network_and_its_displacements() {
        // big enough for several blocks per array
        let net = cubic_box([20.0, 10.0, 10.0], 0.5);
        let (n, m) = (net.nodes(), net.springs.len());
        let u: Vec<f64> = (0..3 * n).map(|i| 1e-3 * (i as f64).sin()).collect();
        let fixed: Vec<bool> = (0..3 * n).map(|i| i % 5 == 0).collect();
        let removed: Vec<bool> = (0..m).map(|s| s % 3 == 0).collect();
        let kept: Vec<usize> = (0..m).filter(|&s| !removed[s]).collect();
        for kind in [Kind::UnstructuredGrid, Kind::PolyData] {
            let mut file = std::io::Cursor::new(Vec::new());
            write(&mut file, kind, &net, &u, &fixed, &removed, &[], &[]).unwrap();
            let arrays = decode(file.get_ref());
            let get = |name: &str| &arrays.iter().find(|(a, _)| a == name).unwrap().1;
            let points = f64s(get("Points"));
            assert!(8 * kept.len() > 2 * BLOCK, "several blocks");
            for v in 0..n {
                for c in 0..3 {
                    assert_eq!(points[3 * v + c], net.pos[v][c] + u[3 * v + c]);
                }
            }
            assert_eq!(f64s(get("displacement")), u);
            let constrained: Vec<bool> = get("constrained").iter().map(|&b| b == 1).collect();
            assert_eq!(constrained, fixed);
            let conn = i32s(get("connectivity"));
            let index: Vec<u32> = get("spring")
                .chunks(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            assert_eq!(index.len(), kept.len());
            for (c, &s) in kept.iter().enumerate() {
                assert_eq!(index[c] as usize, s);
                assert_eq!(conn[2 * c] as u32, net.springs.i[s]);
                assert_eq!(conn[2 * c + 1] as u32, net.springs.j[s]);
            }
            assert_eq!(i32s(get("offsets")).last(), Some(&(2 * kept.len() as i32)));
            let strain = f64s(get("strain"));
            let s = kept[7];
            let len = crate::artifacts::spring_length(&net, &u, s);
            assert_eq!(strain[7], len / net.springs.rest[s] - 1.0);
            assert_eq!(
                arrays.iter().any(|(a, _)| a == "types"),
                kind == Kind::UnstructuredGrid
            );
        }
    }

    #[test]
    fn a_network_with_every_spring_removed_still_decodes() {
        let net = cubic_box([3.0, 3.0, 3.0], 1.0);
        let u = vec![0.0; 3 * net.nodes()];
        let removed = vec![true; net.springs.len()];
        let mut file = std::io::Cursor::new(Vec::new());
        write(
            &mut file,
            Kind::UnstructuredGrid,
            &net,
            &u,
            &[],
            &removed,
            &[],
            &[],
        )
        .unwrap();
        let text = String::from_utf8_lossy(file.get_ref()).into_owned();
        assert!(text.contains("NumberOfCells=\"0\""), "{text}");
        let arrays = decode(file.get_ref());
        assert_eq!(arrays.len(), 9);
        assert!(arrays
            .iter()
            .filter(
                |(a, _)| ["connectivity", "offsets", "types", "spring", "strain"]
                    .contains(&a.as_str())
            )
            .all(|(_, raw)| raw.is_empty()));
        assert_eq!(
            arrays.iter().find(|(a, _)| a == "Points").unwrap().1.len(),
            24 * net.nodes()
        );
    }
}
