//! Gmsh MSH 4.1 files, ASCII and binary: the `$Nodes` (any tags, mapped to
//! 0-based ids in tag order) and the `$Elements` of type 4 (4-node
//! tetrahedra), 11 (10-node tetrahedra, read as their 4 corners, with a
//! note) and 5 (8-node hexahedra); elements of other types (points, lines,
//! the boundary's triangles) are skipped and counted. Other sections are
//! skipped. MSH 2.x is refused with the reason.
//!
//! Written by hand: the `mshio` crate (0.4.2, the one MSH 4.1 reader) is
//! built on nom 5, whose `count` reserves the count a file claims before
//! reading it (a hostile file asks for any allocation), and nom 5 pulls in
//! lexical-core 0.7 (RUSTSEC-2023-0086). The format is small: one reader
//! of its numbers for ASCII and one for binary, the sections' logic shared.

use super::meshfile::{claimed, finite, Cells};
use super::*;
use crate::error::{Error, Result};
use crate::geometry::Vec3;

/// Nodes per element of Gmsh's element types (its `GmshDefines.h`): a
/// binary file's skipped elements are read past by these counts.
fn nodes_per_element(t: i64) -> Option<usize> {
    Some(match t {
        1 => 2,
        2 => 3,
        3 => 4,
        4 => 4,
        5 => 8,
        6 => 6,
        7 => 5,
        8 => 3,
        9 => 6,
        10 => 9,
        11 => 10,
        12 => 27,
        13 => 18,
        14 => 14,
        15 => 1,
        16 => 8,
        17 => 20,
        18 => 15,
        19 => 13,
        20 => 9,
        21 => 10,
        22 => 12,
        23 => 15,
        24 => 15,
        25 => 21,
        26 => 4,
        27 => 5,
        28 => 6,
        29 => 20,
        30 => 35,
        31 => 56,
        92 => 64,
        93 => 125,
        _ => return None,
    })
}

fn type_name(t: i64) -> String {
    match t {
        1 => "lines (type 1)".into(),
        2 => "triangles (type 2)".into(),
        3 => "quadrangles (type 3)".into(),
        6 => "prisms (type 6)".into(),
        7 => "pyramids (type 7)".into(),
        8 => "3-node lines (type 8)".into(),
        9 => "6-node triangles (type 9)".into(),
        15 => "points (type 15)".into(),
        t => format!("elements of type {t}"),
    }
}

/// The numbers of a section, ASCII or binary.
trait Numbers {
    /// A size_t (tags, counts).
    fn size(&mut self) -> Result<u64>;
    /// An int (dimensions, entity tags, types, flags).
    fn int(&mut self) -> Result<i64>;
    fn float(&mut self) -> Result<f64>;
    /// Where the reader is, for an error: `line 12` or `byte 4096`.
    fn at(&self) -> String;
    /// Can `values` more numbers (of `bytes` bytes in binary) be in what
    /// is left? Checked before a block's arrays are allocated.
    fn room(&self, values: u64, bytes: u64) -> bool;
    /// Is what is left of the section blank?
    fn blank(&self) -> bool;
}

struct Ascii<'a> {
    s: &'a [u8],
    i: usize,
    line: usize,
    field: &'a str,
}

impl<'a> Ascii<'a> {
    fn token(&mut self) -> Result<&'a [u8]> {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            if self.s[self.i] == b'\n' {
                self.line += 1;
            }
            self.i += 1;
        }
        let start = self.i;
        while self.i < self.s.len() && !self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
        if start == self.i {
            return Err(Error::invalid(
                self.field,
                format!("the MSH file ends early, at line {}: truncated", self.line),
            ));
        }
        Ok(&self.s[start..self.i])
    }

    fn parse<T: std::str::FromStr>(&mut self, what: &str) -> Result<T> {
        let t = self.token()?;
        std::str::from_utf8(t)
            .ok()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| {
                Error::invalid(
                    self.field,
                    format!(
                        "line {} of the MSH file: {:?} is not {what}",
                        self.line,
                        String::from_utf8_lossy(&t[..t.len().min(40)])
                    ),
                )
            })
    }
}

impl Numbers for Ascii<'_> {
    fn size(&mut self) -> Result<u64> {
        self.parse("a non-negative integer")
    }
    fn int(&mut self) -> Result<i64> {
        self.parse("an integer")
    }
    fn float(&mut self) -> Result<f64> {
        self.parse("a number")
    }
    fn at(&self) -> String {
        format!("line {}", self.line)
    }
    fn room(&self, values: u64, _bytes: u64) -> bool {
        // a number and its separator at least
        values.saturating_mul(2) <= (self.s.len() - self.i) as u64 + 1
    }
    fn blank(&self) -> bool {
        self.s[self.i..].iter().all(u8::is_ascii_whitespace)
    }
}

struct Binary<'a> {
    s: &'a [u8],
    i: usize,
    /// The file's offset of `s[0]`.
    base: usize,
    size_t: usize,
    little: bool,
    field: &'a str,
}

impl Binary<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N]> {
        let Some(b) = self.s.get(self.i..self.i + N) else {
            return Err(Error::invalid(
                self.field,
                format!(
                    "the binary MSH file ends early, at byte {}: truncated",
                    self.base + self.s.len()
                ),
            ));
        };
        self.i += N;
        let mut a: [u8; N] = b.try_into().expect("N bytes");
        if !self.little {
            a.reverse();
        }
        Ok(a)
    }
}

impl Numbers for Binary<'_> {
    fn size(&mut self) -> Result<u64> {
        Ok(if self.size_t == 8 {
            u64::from_le_bytes(self.take::<8>()?)
        } else {
            u32::from_le_bytes(self.take::<4>()?) as u64
        })
    }
    fn int(&mut self) -> Result<i64> {
        Ok(i32::from_le_bytes(self.take::<4>()?) as i64)
    }
    fn float(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take::<8>()?))
    }
    fn at(&self) -> String {
        format!("byte {}", self.base + self.i)
    }
    fn room(&self, _values: u64, bytes: u64) -> bool {
        bytes <= (self.s.len() - self.i) as u64
    }
    fn blank(&self) -> bool {
        self.s[self.i..].iter().all(u8::is_ascii_whitespace)
    }
}

/// A line of the file from byte `i`: (the line without its end, the next
/// line's start).
fn line_at(s: &[u8], i: usize) -> (&[u8], usize) {
    let end = s[i..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(s.len(), |e| i + e);
    let mut l = &s[i..end];
    if l.last() == Some(&b'\r') {
        l = &l[..l.len() - 1];
    }
    (l, (end + 1).min(s.len()))
}

fn find(s: &[u8], from: usize, what: &[u8]) -> Option<usize> {
    s.get(from..)?
        .windows(what.len())
        .position(|w| w == what)
        .map(|p| from + p)
}

/// A Gmsh MSH 4.1 file, ASCII or binary (the format from its
/// `$MeshFormat`), read into nodes, cells and the springs on their edges.
pub fn read_msh(s: &[u8], field: &str, max_nodes: u64, max_springs: u64) -> Result<GivenData> {
    let (pos, cells) = read_cells(s, field, max_nodes, max_springs)?;
    cells.data(field, pos, max_springs)
}

/// The nodes and cells of an MSH file (its springs not yet made).
pub(super) fn read_cells(
    s: &[u8],
    field: &str,
    max_nodes: u64,
    max_springs: u64,
) -> Result<(Vec<Vec3>, Cells)> {
    let bad = |m: String| Error::invalid(field, m);
    let lines_before = |i: usize| s[..i].iter().filter(|&&b| b == b'\n').count() + 1;
    let (first, mut i) = line_at(s, 0);
    if first.trim_ascii() != b"$MeshFormat" {
        return Err(bad("the MSH file does not begin with $MeshFormat".into()));
    }
    let (fmt, next) = line_at(s, i);
    i = next;
    let fmt = String::from_utf8_lossy(fmt);
    let words: Vec<&str> = fmt.split_ascii_whitespace().collect();
    let version = words.first().copied().unwrap_or("");
    if version.starts_with("2.") || version.starts_with("3.") {
        return Err(bad(format!(
            "the MSH file is version {version}, and msm reads MSH 4.1: save it as 4.1 (gmsh -format msh41, or Mesh.MshFileVersion = 4.1)"
        )));
    }
    if version != "4.1" || words.len() != 3 {
        return Err(bad(format!(
            "line 2 of the MSH file: {fmt:?} is not \"4.1 <0|1> <8|4>\" (version, ASCII or binary, size of size_t)"
        )));
    }
    let binary = match words[1] {
        "0" => false,
        "1" => true,
        w => {
            return Err(bad(format!(
                "line 2 of the MSH file: file type {w:?} is 0 (ASCII) or 1 (binary)"
            )))
        }
    };
    let size_t = match words[2] {
        "8" => 8,
        "4" => 4,
        w => {
            return Err(bad(format!(
                "line 2 of the MSH file: data size {w:?} is 8 or 4"
            )))
        }
    };
    let mut little = true;
    if binary {
        let Some(one) = s.get(i..i + 4) else {
            return Err(bad(
                "the binary MSH file ends in its $MeshFormat: truncated".into(),
            ));
        };
        little = match one {
            [1, 0, 0, 0] => true,
            [0, 0, 0, 1] => false,
            _ => return Err(bad("the binary MSH file's $MeshFormat has no 1 (the byte order mark) after its format line".into())),
        };
        i += 4;
        // the newline after the mark
        i = line_at(s, i).1;
    }
    let (end, next) = line_at(s, i);
    if end.trim_ascii() != b"$EndMeshFormat" {
        return Err(bad(
            "the MSH file's $MeshFormat has more than its format line: no $EndMeshFormat after it"
                .into(),
        ));
    }
    i = next;
    let mut pos: Option<(Vec<Vec3>, NodeIds)> = None;
    let mut cells: Option<Cells> = None;
    while i < s.len() {
        let (l, next) = line_at(s, i);
        let name = l.trim_ascii();
        if name.is_empty() {
            i = next;
            continue;
        }
        if name.first() != Some(&b'$') {
            return Err(bad(format!(
                "line {} of the MSH file: {:?} is not a section ($Name)",
                lines_before(i),
                String::from_utf8_lossy(&name[..name.len().min(40)])
            )));
        }
        let name = String::from_utf8_lossy(&name[1..]).into_owned();
        let end = format!("$End{name}");
        let Some(stop) = find(s, next, end.as_bytes()) else {
            return Err(bad(format!(
                "the MSH file's ${name} (line {}) has no {end}: truncated",
                lines_before(i)
            )));
        };
        let body = &s[next..stop];
        match name.as_str() {
            "Nodes" | "Elements" => {
                let mut ascii;
                let mut bin;
                let r: &mut dyn Numbers = if binary {
                    bin = Binary {
                        s: body,
                        i: 0,
                        base: next,
                        size_t,
                        little,
                        field,
                    };
                    &mut bin
                } else {
                    ascii = Ascii {
                        s: body,
                        i: 0,
                        line: lines_before(next),
                        field,
                    };
                    &mut ascii
                };
                if name == "Nodes" {
                    if pos.is_some() {
                        return Err(bad("the MSH file has two $Nodes sections".into()));
                    }
                    pos = Some(nodes(r, field, size_t, max_nodes)?);
                } else {
                    let Some((_, ids)) = &pos else {
                        return Err(bad("the MSH file's $Elements come before its $Nodes".into()));
                    };
                    if cells.is_some() {
                        return Err(bad("the MSH file has two $Elements sections".into()));
                    }
                    cells = Some(elements(r, field, size_t, ids, max_springs)?);
                }
                if !r.blank() {
                    return Err(bad(format!(
                        "{} of the MSH file: ${name} holds more than its counts claim",
                        r.at()
                    )));
                }
            }
            _ => {}
        }
        i = line_at(s, stop).1;
    }
    let Some((pos, _)) = pos else {
        return Err(bad("the MSH file has no $Nodes".into()));
    };
    let Some(cells) = cells else {
        return Err(bad("the MSH file has no $Elements".into()));
    };
    Ok((pos, cells))
}

/// Node tags to 0-based ids (tag order): a dense table when the tags are
/// about as many as the nodes, else a binary search in the sorted tags.
enum NodeIds {
    Dense { min: u64, id: Vec<u32> },
    Sorted(Vec<u64>),
}

impl NodeIds {
    fn get(&self, tag: u64) -> Option<u64> {
        match self {
            NodeIds::Dense { min, id } => {
                let k = tag.checked_sub(*min)?;
                let v = *id.get(usize::try_from(k).ok()?)?;
                (v != u32::MAX).then_some(v as u64)
            }
            NodeIds::Sorted(tags) => tags.binary_search(&tag).ok().map(|v| v as u64),
        }
    }
}

fn nodes(
    r: &mut dyn Numbers,
    field: &str,
    size_t: usize,
    max_nodes: u64,
) -> Result<(Vec<Vec3>, NodeIds)> {
    let bad = |m: String| Error::invalid(field, m);
    let blocks = r.size()?;
    let count = r.size()?;
    let _min_tag = r.size()?;
    let _max_tag = r.size()?;
    claimed(field, "nodes", count, max_nodes, 0)?;
    let sz = size_t as u64;
    if !r.room(count.saturating_mul(4), count.saturating_mul(sz + 24)) {
        return Err(bad(format!(
            "the MSH file's $Nodes claims {count} nodes, more than its section holds: truncated"
        )));
    }
    let n = count as usize;
    let mut tags: Vec<u64> = Vec::with_capacity(n);
    let mut pos: Vec<Vec3> = Vec::with_capacity(n);
    for b in 0..blocks {
        let dim = r.int()?;
        let _entity = r.int()?;
        let parametric = r.int()?;
        let m = r.size()?;
        let at = r.at();
        if tags.len() as u64 + m > count {
            return Err(bad(format!(
                "{at} of the MSH file: node block {b} has {m} nodes, past the {count} its $Nodes claims"
            )));
        }
        let per = 3 + if parametric != 0 {
            dim.clamp(0, 3) as u64
        } else {
            0
        };
        if !r.room(m.saturating_mul(1 + per), m.saturating_mul(sz + 8 * per)) {
            return Err(bad(format!(
                "{at} of the MSH file: node block {b} claims {m} nodes, more than the section holds: truncated"
            )));
        }
        for _ in 0..m {
            tags.push(r.size()?);
        }
        let start = pos.len();
        for k in 0..m as usize {
            let p = [r.float()?, r.float()?, r.float()?];
            for _ in 3..per {
                r.float()?;
            }
            let tag = tags[start + k];
            pos.push(finite(field, p, || {
                format!("{} of the MSH file, node tag {tag}", r.at())
            })?);
        }
    }
    if tags.len() as u64 != count {
        return Err(bad(format!(
            "the MSH file's $Nodes claims {count} nodes and its blocks hold {}",
            tags.len()
        )));
    }
    // 0-based ids in tag order
    if !tags.windows(2).all(|w| w[0] < w[1]) {
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_unstable_by_key(|&v| tags[v as usize]);
        if let Some(w) = order
            .windows(2)
            .find(|w| tags[w[0] as usize] == tags[w[1] as usize])
        {
            return Err(bad(format!(
                "the MSH file's $Nodes gives node tag {} twice",
                tags[w[0] as usize]
            )));
        }
        pos = order.iter().map(|&v| pos[v as usize]).collect();
        tags = order.iter().map(|&v| tags[v as usize]).collect();
    }
    let ids = match (tags.first(), tags.last()) {
        (Some(&lo), Some(&hi)) if hi - lo < 4 * n as u64 + 1024 => {
            let mut id = vec![u32::MAX; (hi - lo + 1) as usize];
            for (v, &t) in tags.iter().enumerate() {
                id[(t - lo) as usize] = v as u32;
            }
            NodeIds::Dense { min: lo, id }
        }
        _ => NodeIds::Sorted(tags),
    };
    Ok((pos, ids))
}

fn elements(
    r: &mut dyn Numbers,
    field: &str,
    size_t: usize,
    ids: &NodeIds,
    max_springs: u64,
) -> Result<Cells> {
    let bad = |m: String| Error::invalid(field, m);
    let blocks = r.size()?;
    let count = r.size()?;
    let _min_tag = r.size()?;
    let _max_tag = r.size()?;
    let sz = size_t as u64;
    let mut cells = Cells::default();
    let mut seen = 0u64;
    let mut tet10 = 0u64;
    for b in 0..blocks {
        let _dim = r.int()?;
        let _entity = r.int()?;
        let kind = r.int()?;
        let m = r.size()?;
        let at = r.at();
        seen = seen.saturating_add(m);
        if seen > count {
            return Err(bad(format!(
                "{at} of the MSH file: element block {b} has {m} elements, past the {count} its $Elements claims"
            )));
        }
        let Some(per) = nodes_per_element(kind) else {
            return Err(bad(format!(
                "{at} of the MSH file: element block {b} has elements of type {kind}, which is not a Gmsh element type msm knows"
            )));
        };
        let per = per as u64;
        if !r.room(m.saturating_mul(1 + per), m.saturating_mul(sz * (1 + per))) {
            return Err(bad(format!(
                "{at} of the MSH file: element block {b} claims {m} elements, more than the section holds: truncated"
            )));
        }
        let keep = matches!(kind, 4 | 11 | 5);
        if keep {
            cells.reserve(field, m, max_springs)?;
        } else {
            cells.skip(type_name(kind), m);
        }
        if kind == 5 {
            cells.hexes.reserve(m as usize);
        } else if keep {
            cells.tets.reserve(m as usize);
        }
        let mut corner = [0u64; 8];
        for _ in 0..m {
            let tag = r.size()?;
            for c in 0..per as usize {
                let t = r.size()?;
                if keep && c < 8 {
                    corner[c] = match ids.get(t) {
                        Some(v) => v,
                        None => {
                            return Err(bad(format!(
                                "{} of the MSH file: element {tag} names node tag {t}, which is not in $Nodes",
                                r.at()
                            )))
                        }
                    };
                }
            }
            match kind {
                4 | 11 => cells
                    .tets
                    .push([corner[0], corner[1], corner[2], corner[3]]),
                5 => cells.hexes.push(corner),
                _ => {}
            }
        }
        if kind == 11 {
            tet10 += m;
        }
    }
    if seen != count {
        return Err(bad(format!(
            "the MSH file's $Elements claims {count} elements and its blocks hold {seen}"
        )));
    }
    if tet10 > 0 {
        cells.notes.push(format!(
            "{tet10} 10-node tetrahedra (type 11) read as their 4 corners: their mid-edge nodes are nodes without springs (floppy)"
        ));
    }
    Ok(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";

    /// A unit cube of five tetrahedra, tags 10..17, a boundary triangle and
    /// a point element to skip.
    fn cube() -> String {
        let mut s = String::from(HEAD);
        s += "$Entities\n0 0 0 1\n1 0 0 0 1 1 1 0 0\n$EndEntities\n";
        s += "$Nodes\n1 8 10 17\n3 1 0 8\n";
        for v in 0..8 {
            s += &format!("{}\n", 17 - v);
        }
        for v in 0..8 {
            let v = 7 - v;
            s += &format!("{} {} {}\n", v & 1, v >> 1 & 1, v >> 2 & 1);
        }
        s += "$EndNodes\n$Elements\n3 7 1 7\n0 1 15 1\n1 10\n2 1 2 1\n2 10 11 12\n3 1 4 5\n";
        for (e, t) in [
            [1, 2, 4, 7],
            [0, 1, 2, 4],
            [3, 1, 2, 7],
            [5, 1, 4, 7],
            [6, 2, 4, 7],
        ]
        .iter()
        .enumerate()
        {
            s += &format!(
                "{} {} {} {} {}\n",
                e + 3,
                t[0] + 10,
                t[1] + 10,
                t[2] + 10,
                t[3] + 10
            );
        }
        s += "$EndElements\n";
        s
    }

    fn read(s: &str) -> Result<GivenData> {
        read_msh(s.as_bytes(), "network.file", 100, 1000)
    }

    fn refused(s: &str) -> String {
        match read(s) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("read"),
        }
    }

    #[test]
    fn a_cube_reads_its_tetrahedra_in_tag_order_and_skips_the_rest() {
        let d = read(&cube()).unwrap();
        assert_eq!(d.pos.len(), 8);
        assert_eq!(d.pos[3], [1.0, 1.0, 0.0]);
        assert_eq!(d.tets[0], [1, 2, 4, 7]);
        assert_eq!(d.springs.len(), 18);
        assert_eq!(d.skipped_cells["points (type 15)"], 1);
        assert_eq!(d.skipped_cells["triangles (type 2)"], 1);
        assert!((d.cells_volume().unwrap() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bad_msh_files_are_refused_with_where() {
        let c = cube();
        let m = refused(&c.replace("4.1 0 8", "2.2 0 8"));
        assert!(m.contains("version 2.2") && m.contains("msh41"), "{m}");
        let m = refused(&c.replace("1 8 10 17", "1 800 10 17"));
        assert!(m.contains("limit of 100") && m.contains("max_nodes"), "{m}");
        let m = refused(&c.replace("3 1 0 8", "3 1 0 9"));
        assert!(m.contains("past the 8"), "{m}");
        // an element naming a node tag that is not there
        let m = refused(&c.replace("3 11 12 14 17", "3 11 12 14 99"));
        assert!(
            m.contains("element 3 names node tag 99") && m.contains("line"),
            "{m}"
        );
        let m = refused(&c.replace("0 1 1\n", "0 x 1\n"));
        assert!(
            m.contains("line") && m.contains("\"x\" is not a number"),
            "{m}"
        );
        let m = refused(&c.replace("1 1 1\n", "1 nan 1\n"));
        assert!(
            m.contains("not a finite number") && m.contains("node tag 17"),
            "{m}"
        );
        let m = refused(&c[..c.find("$EndElements").unwrap()]);
        assert!(m.contains("no $EndElements: truncated"), "{m}");
        let m = refused(&c.replace("$EndElements", "7 10 11 12 13\n$EndElements"));
        assert!(m.contains("holds more than its counts claim"), "{m}");
        let m = read_msh(c.as_bytes(), "network.file", 100, 3)
            .unwrap_err()
            .to_string();
        assert!(m.contains("max_springs"), "{m}");
        let m = refused(&c.replace("2 1 2 1\n2 10 11 12\n", "2 1 99 1\n2 10 11 12\n"));
        assert!(m.contains("type 99"), "{m}");
        let boundary = &c[..c.find("$Elements").unwrap()];
        let m = refused(&format!(
            "{boundary}$Elements\n1 1 1 1\n2 1 2 1\n1 10 11 12\n$EndElements\n"
        ));
        assert!(
            m.contains("no tetrahedra") && m.contains("1 triangles"),
            "{m}"
        );
    }

    #[test]
    fn binary_and_ascii_read_the_same() {
        let a = read(&cube()).unwrap();
        let mut b: Vec<u8> = b"$MeshFormat\n4.1 1 8\n".to_vec();
        b.extend(1i32.to_le_bytes());
        b.extend(b"\n$EndMeshFormat\n$Nodes\n");
        let z = |b: &mut Vec<u8>, x: u64| b.extend(x.to_le_bytes());
        let i = |b: &mut Vec<u8>, x: i32| b.extend(x.to_le_bytes());
        for x in [1, 8, 0, 7] {
            z(&mut b, x);
        }
        i(&mut b, 3);
        i(&mut b, 1);
        i(&mut b, 0);
        z(&mut b, 8);
        for v in 0..8 {
            z(&mut b, v);
        }
        for p in &a.pos {
            for &x in p {
                b.extend(x.to_le_bytes());
            }
        }
        b.extend(b"\n$EndNodes\n$Elements\n");
        for x in [1, 5, 1, 5] {
            z(&mut b, x);
        }
        i(&mut b, 3);
        i(&mut b, 1);
        i(&mut b, 4);
        z(&mut b, 5);
        for (e, t) in a.tets.iter().enumerate() {
            z(&mut b, e as u64 + 1);
            for &v in t {
                z(&mut b, v);
            }
        }
        b.extend(b"\n$EndElements\n");
        let d = read_msh(&b, "network.file", 100, 1000).unwrap();
        assert_eq!(
            d,
            GivenData {
                skipped_cells: Default::default(),
                ..a
            }
        );
        let m = read_msh(&b[..b.len() - 60], "network.file", 100, 1000)
            .unwrap_err()
            .to_string();
        assert!(m.contains("truncated"), "{m}");
    }
}
