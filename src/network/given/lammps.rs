//! Reading a LAMMPS data file (`read_data`'s format, plain or gzipped) as a
//! given network: atoms are nodes, harmonic bonds springs and, in 2D,
//! harmonic angles angular springs.
//!
//! What is read:
//! - the header: `N atoms`, `bonds`, `angles` (and the other counts, for
//!   the sections skipped), `atom types`, `bond types`, `angle types`, the
//!   box (`xlo xhi`, `ylo yhi`, `zlo zhi`, `xy xz yz`). The counts meet the
//!   limits before any section is read: atoms `max_nodes`, bonds
//!   `max_springs`, angles twice `max_springs` (a 2D node has at most as
//!   many angles as bonds), types the same as their items; and no section
//!   may have more lines than its count, so nothing is allocated past them.
//! - `Atoms`: `id type x y z` (atomic), `id mol type x y z` (bond, angle,
//!   molecular), `id type q x y z` (charge), `id mol type q x y z` (full),
//!   each optionally followed by three image flags (an atom with non-zero
//!   flags is unwrapped, x + ix lx ..., so a molecule cut by a periodic
//!   box is whole again, and the result's notes say so). The style is the
//!   section's comment (`Atoms # full`, as LAMMPS's `write_data` writes it)
//!   when there is one, else the column count (5 or 8 atomic, 6 or 9
//!   molecular, 7 or 10 full). Atom ids are any positive integers in any
//!   order: the nodes are the atoms in the order of their ids (node 0 the
//!   least id), and a repeated id is refused.
//! - `Masses` (`type mass`): each node's mass its type's; without the
//!   section the masses are absent (the default, `material.density` V/N).
//! - `Bonds` (`id type i j`), `Bond Coeffs` (`type K r0`, bond_style
//!   harmonic, E = K (r - r0)^2): k = 2K, rest length r0. Bonds and angles
//!   are taken in the order of their ids (msm writes them in its springs'
//!   order, ids 1, 2, ...).
//! - `Angles` (`id type a c b`, c the vertex) and `Angle Coeffs` (`type K
//!   theta0`, angle_style harmonic, E = K (theta - theta0)^2, theta0 in
//!   degrees): beta = 2K. msm's rest angles are signed (counter-clockwise
//!   from a to b, `solve/angle.rs`) and LAMMPS's are not: the rest angle is
//!   theta0 with the sign of the angle as the atoms make it. Degrees do not
//!   carry radians to the bit, so msm's writer adds the exact signed rest
//!   angle in radians as a comment, `1 0.1 6e1 # theta0_rad
//!   1.0471975511965976`, which this reader prefers (LAMMPS ignores it);
//!   it must agree with theta0 to 1e-9 rad.
//!
//! 2D: LAMMPS has no 2D data file; `dimension 2` is the input script's.
//! A file is read as 2D when every atom has z = 0 and either it has angles
//! or its z box is thin: no thicker than the wider of its x and y boxes
//! (msm writes a z box of 1.1 around z = 0 and pads x and y by more than
//! that; a 2D file's z box is commonly -0.5 to 0.5). Any other file is 3D
//! (a 3D network in one plane is then refused for its volume, or floppy).
//!
//! Refused, naming `network.file`, the line and its text: an unreadable
//! line, a header line msm does not know, a section with more or fewer
//! lines than its count, a repeated atom, bond or angle id, a bond or angle
//! naming an atom the Atoms section does not have, a type past the
//! header's types, a style other than harmonic (bonds, angles) or than the
//! atom styles above, named in the section's comment; a bond or angle type
//! without coefficients (or no `Bond Coeffs` at all: the types named), an
//! atom type without a mass when `Masses` is given, angles in a 3D file.
//! Skipped, with their line counts in the result's notes: `Velocities`,
//! `Pair Coeffs`, `PairIJ Coeffs`, `Dihedrals`, `Impropers`, their
//! coefficients and the class2 cross terms, the type label sections and
//! the bodies' sections (`Ellipsoids`, `Lines`, `Triangles`, `Bodies`).
//!
//! Written by hand: the format is lines of numbers under section names, and
//! no crate reads it (the `lammps` bindings need the C++ library).

use std::io::BufRead;

use super::read::{check_counts, check_limits};
use super::*;
use crate::error::{Error, Result};

/// The atom styles read: the columns before x (after the id) and whether
/// there is a molecule id and a charge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AtomStyle {
    /// id type x y z
    Atomic,
    /// id type q x y z
    Charge,
    /// id mol type x y z (bond, angle, molecular)
    Molecular,
    /// id mol type q x y z
    Full,
}

impl AtomStyle {
    fn named(name: &str) -> Option<AtomStyle> {
        Some(match name {
            "atomic" => AtomStyle::Atomic,
            "charge" => AtomStyle::Charge,
            "bond" | "angle" | "molecular" => AtomStyle::Molecular,
            "full" => AtomStyle::Full,
            _ => return None,
        })
    }

    /// From the column count, without a style comment (charge is never
    /// guessed: 6 columns are molecular).
    fn of_columns(n: usize) -> Option<AtomStyle> {
        Some(match n {
            5 | 8 => AtomStyle::Atomic,
            6 | 9 => AtomStyle::Molecular,
            7 | 10 => AtomStyle::Full,
            _ => return None,
        })
    }

    /// Columns without image flags; the type's and x's columns.
    fn layout(self) -> (usize, usize, usize) {
        match self {
            AtomStyle::Atomic => (5, 1, 2),
            AtomStyle::Charge => (6, 1, 3),
            AtomStyle::Molecular => (6, 2, 3),
            AtomStyle::Full => (7, 2, 4),
        }
    }
}

/// A harmonic coefficient line: K, the rest value, and msm's exact rest
/// angle in radians when its comment has one.
#[derive(Debug, Clone, Copy)]
struct Coeff {
    k: f64,
    rest: f64,
    rad: Option<f64>,
}

/// The reader's state between lines.
struct Reader<'a> {
    field: &'a str,
    h: Header,
    style: Option<AtomStyle>,
    /// Atoms as read: id, position, type, line.
    ids: Vec<u64>,
    pos: Vec<Vec3>,
    atom_type: Vec<u32>,
    atom_line: Vec<u64>,
    /// Atoms with non-zero image flags.
    unwrapped: u64,
    /// Sorted atom ids, each with its index in the file's order; `dense`
    /// when they are exactly 1..=n.
    sorted: Vec<(u64, u32)>,
    dense: bool,
    /// The node (0-based, in id order) of each atom in the file's order.
    node_of: Vec<u32>,
    masses: Option<Vec<Option<f64>>>,
    bond_coeffs: Option<Vec<Option<Coeff>>>,
    angle_coeffs: Option<Vec<Option<Coeff>>>,
    /// Bonds as read: id, type, nodes.
    bond_ids: Vec<u64>,
    bond_type: Vec<u32>,
    bonds: Vec<[u64; 2]>,
    angle_ids: Vec<u64>,
    angle_type: Vec<u32>,
    angles: Vec<[u64; 3]>,
    /// Skipped sections: name and lines.
    skipped: Vec<(&'static str, u64)>,
    seen: Vec<&'static str>,
}

/// `line N: msg: `text``, the text cut to 80 characters.
fn at(field: &str, line: u64, text: &str, msg: impl std::fmt::Display) -> Error {
    let text = text.trim();
    let shown: String = text.chars().take(80).collect();
    let more = if shown.len() < text.len() { "..." } else { "" };
    Error::invalid(
        field,
        format!("line {line} of the LAMMPS data file: {msg}: `{shown}{more}`"),
    )
}

fn number(tok: &str) -> Option<f64> {
    tok.parse::<f64>().ok()
}

/// A 1-based id or type: a positive integer.
fn positive(tok: &str) -> Option<u64> {
    tok.parse::<u64>().ok().filter(|&v| v > 0)
}

/// "1, 2, 3 and 4 more".
fn list(items: &[u64]) -> String {
    let shown: Vec<String> = items.iter().take(8).map(u64::to_string).collect();
    let rest = items.len().saturating_sub(8);
    if rest > 0 {
        format!("{} and {rest} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// A LAMMPS data file (the module's doc says what is read and refused):
/// the header's counts against `max_nodes` and `max_springs` before any
/// section is read.
pub fn read_lammps(
    r: impl BufRead,
    field: &str,
    max_nodes: u64,
    max_springs: u64,
) -> Result<GivenData> {
    let mut lines = Lines {
        r,
        number: 0,
        buf: Vec::new(),
    };
    if lines.next(field)?.is_none() {
        return Err(Error::invalid(field, "the network file is empty"));
    }
    let mut h = Header {
        lo: [-0.5; 3],
        hi: [0.5; 3],
        ..Header::default()
    };
    // the header, up to the first section
    let mut section: Option<(&'static str, Count, String, u64)> = None;
    while let Some((ln, line)) = lines.next(field)? {
        let (content, comment) = split_comment(line);
        if content.is_empty() {
            continue;
        }
        if let Some((name, count)) = section_of(content) {
            section = Some((name, count, comment.to_string(), ln));
            break;
        }
        header_line(&mut h, content).ok_or_else(|| {
            at(
                field,
                ln,
                line,
                "not a LAMMPS data header line (`N atoms`, `N bonds`, `N atom types`, `xlo xhi`, ...) nor a section name",
            )
        })?;
    }
    let Some(atoms) = h.atoms else {
        return Err(Error::invalid(
            field,
            "the network file is neither msm's JSON nor an npz, and as a LAMMPS data file it has no `N atoms` header line",
        ));
    };
    check_counts(field, atoms, h.bonds, max_nodes, max_springs)?;
    let max_angles = max_springs.saturating_mul(2);
    check_limits(
        field,
        &[
            ("angles", h.angles, max_angles, "twice max_springs"),
            ("atom types", h.atom_types, max_nodes, "max_nodes"),
            ("bond types", h.bond_types, max_springs, "max_springs"),
            (
                "angle types",
                h.angle_types,
                max_angles,
                "twice max_springs",
            ),
        ],
    )?;
    let mut rd = Reader {
        field,
        style: None,
        ids: Vec::with_capacity(atoms as usize),
        pos: Vec::with_capacity(atoms as usize),
        atom_type: Vec::with_capacity(atoms as usize),
        atom_line: Vec::with_capacity(atoms as usize),
        unwrapped: 0,
        sorted: Vec::new(),
        dense: false,
        node_of: Vec::new(),
        masses: None,
        bond_coeffs: None,
        angle_coeffs: None,
        bond_ids: Vec::new(),
        bond_type: Vec::new(),
        bonds: Vec::new(),
        angle_ids: Vec::new(),
        angle_type: Vec::new(),
        angles: Vec::new(),
        skipped: Vec::new(),
        seen: Vec::new(),
        h,
    };
    // the sections
    while let Some((name, count, comment, start)) = section.take() {
        rd.open(name, &comment, start)?;
        let want = rd.h.count(count);
        let mut lines_in = 0u64;
        while let Some((ln, line)) = lines.next(field)? {
            let (content, comment) = split_comment(line);
            if content.is_empty() {
                continue;
            }
            if content.starts_with(|c: char| c.is_ascii_alphabetic()) {
                let Some((next, c)) = section_of(content) else {
                    return Err(at(
                        field,
                        ln,
                        line,
                        "not a LAMMPS data section name (Atoms, Masses, Bonds, Bond Coeffs, ...) nor a line of numbers",
                    ));
                };
                section = Some((next, c, comment.to_string(), ln));
                break;
            }
            lines_in += 1;
            if want.is_some_and(|w| lines_in > w) {
                return Err(at(
                    field,
                    ln,
                    line,
                    format!(
                        "the {name} section (line {start}) has more lines than the header's {}",
                        want.unwrap_or(0)
                    ),
                ));
            }
            rd.line(name, ln, line, content, comment)?;
        }
        rd.close(name, start, want, lines_in)?;
    }
    rd.finish()
}

impl Reader<'_> {
    fn refuse(&self, message: String) -> Error {
        Error::invalid(self.field, message)
    }

    /// A section begins (its name's line `start`, its comment).
    fn open(&mut self, name: &'static str, comment: &str, start: u64) -> Result<()> {
        if self.seen.contains(&name) {
            return Err(self.refuse(format!(
                "line {start} of the LAMMPS data file: a second {name} section"
            )));
        }
        self.seen.push(name);
        let style = comment.split_whitespace().next().unwrap_or("");
        match name {
            "Atoms" if !style.is_empty() => {
                self.style = Some(AtomStyle::named(style).ok_or_else(|| {
                    self.refuse(format!(
                        "line {start} of the LAMMPS data file: atom_style {style} is not read (msm reads atomic, bond, angle, molecular, charge and full)"
                    ))
                })?);
            }
            "Bonds" | "Angles" if !self.seen.contains(&"Atoms") => {
                return Err(self.refuse(format!(
                    "line {start} of the LAMMPS data file: the {name} section comes before Atoms (LAMMPS reads Atoms first)"
                )));
            }
            "Bond Coeffs" | "Angle Coeffs"
                if !style.is_empty() && style != "harmonic" && style != "hybrid" =>
            {
                let kind = if name == "Bond Coeffs" {
                    "bond"
                } else {
                    "angle"
                };
                return Err(self.refuse(format!(
                    "line {start} of the LAMMPS data file: {kind}_style {style}: msm reads harmonic {kind}s only (E = K (r - r0)^2, K (theta - theta0)^2)"
                )));
            }
            _ => {}
        }
        fn types<T: Clone>(n: u64) -> Option<Vec<Option<T>>> {
            Some(vec![None; n as usize + 1])
        }
        match name {
            "Masses" => self.masses = types(self.h.atom_types),
            "Bond Coeffs" => self.bond_coeffs = types(self.h.bond_types),
            "Angle Coeffs" => self.angle_coeffs = types(self.h.angle_types),
            "Bonds" => {
                let m = self.h.bonds as usize;
                self.bond_ids.reserve_exact(m);
                self.bond_type.reserve_exact(m);
                self.bonds.reserve_exact(m);
            }
            "Angles" => {
                let p = self.h.angles as usize;
                self.angle_ids.reserve_exact(p);
                self.angle_type.reserve_exact(p);
                self.angles.reserve_exact(p);
            }
            _ => {}
        }
        Ok(())
    }

    /// A section ends after `lines` lines.
    fn close(
        &mut self,
        name: &'static str,
        start: u64,
        want: Option<u64>,
        lines: u64,
    ) -> Result<()> {
        let read = matches!(
            name,
            "Atoms" | "Masses" | "Bonds" | "Bond Coeffs" | "Angles" | "Angle Coeffs"
        );
        if !read {
            self.skipped.push((name, lines));
            return Ok(());
        }
        if let Some(w) = want {
            // the type sections may leave types out: the types used are
            // checked at the end, naming those without a line
            let per_type = matches!(name, "Masses" | "Bond Coeffs" | "Angle Coeffs");
            if lines < w && !per_type {
                return Err(self.refuse(format!(
                    "the {name} section (line {start} of the LAMMPS data file) has {lines} lines, and the header says {w}"
                )));
            }
        }
        if name == "Atoms" {
            self.index_atoms()?;
        }
        Ok(())
    }

    /// The atoms in the order of their ids: the node of each, and the map
    /// from ids.
    fn index_atoms(&mut self) -> Result<()> {
        let n = self.ids.len();
        let mut sorted: Vec<(u64, u32)> = (0..n).map(|v| (self.ids[v], v as u32)).collect();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0].0 == w[1].0) {
            let (a, b) = (w[0].1 as usize, w[1].1 as usize);
            return Err(self.refuse(format!(
                "atom id {} appears twice in the LAMMPS data file (lines {} and {}): each atom has its own id",
                w[0].0, self.atom_line[a], self.atom_line[b]
            )));
        }
        self.dense = sorted
            .iter()
            .enumerate()
            .all(|(k, &(id, _))| id == k as u64 + 1);
        self.node_of = vec![0; n];
        for (k, &(_, v)) in sorted.iter().enumerate() {
            self.node_of[v as usize] = k as u32;
        }
        self.sorted = sorted;
        Ok(())
    }

    /// The node of atom `id`, if there is one.
    fn node(&self, id: u64) -> Option<u64> {
        if self.dense {
            (id >= 1 && id <= self.sorted.len() as u64).then(|| id - 1)
        } else {
            self.sorted
                .binary_search_by_key(&id, |&(i, _)| i)
                .ok()
                .map(|k| k as u64)
        }
    }

    fn line(
        &mut self,
        name: &str,
        ln: u64,
        line: &str,
        content: &str,
        comment: &str,
    ) -> Result<()> {
        let field = self.field;
        let bad = |msg: String| at(field, ln, line, msg);
        let t: Vec<&str> = content.split_whitespace().collect();
        let ty = |tok: &str, types: u64, what: &str| -> Result<u32> {
            positive(tok)
                .filter(|&v| v <= types)
                .map(|v| v as u32)
                .ok_or_else(|| {
                    bad(format!(
                        "the {what} type {tok:?} is not one of the header's {types} {what} types (1 to {types})"
                    ))
                })
        };
        match name {
            "Atoms" => {
                let style = match self.style {
                    Some(s) => s,
                    None => {
                        let s = AtomStyle::of_columns(t.len()).ok_or_else(|| {
                            bad(format!(
                                "an atom of {} values: msm reads `id type x y z` (atomic), `id mol type x y z` (bond, angle, molecular) and `id mol type q x y z` (full), each with or without 3 image flags; name another style after the section (`Atoms # charge`)",
                                t.len()
                            ))
                        })?;
                        self.style = Some(s);
                        s
                    }
                };
                let (cols, ct, cx) = style.layout();
                if t.len() != cols && t.len() != cols + 3 {
                    return Err(bad(format!(
                        "an atom of {} values, and atom_style {style:?} has {cols} ({} with image flags)",
                        t.len(),
                        cols + 3
                    )));
                }
                let id = positive(t[0])
                    .ok_or_else(|| bad("the atom id is not a positive integer".into()))?;
                let typ = ty(t[ct], self.h.atom_types, "atom")?;
                let mut p = [0.0; 3];
                for c in 0..3 {
                    p[c] = number(t[cx + c]).ok_or_else(|| {
                        bad(format!(
                            "the {} coordinate is not a number",
                            ["x", "y", "z"][c]
                        ))
                    })?;
                }
                if t.len() == cols + 3 {
                    let mut img = [0i64; 3];
                    for c in 0..3 {
                        img[c] = t[cols + c]
                            .parse()
                            .map_err(|_| bad("the image flags are not integers".into()))?;
                    }
                    if img != [0; 3] {
                        self.unwrap(&mut p, img);
                        self.unwrapped += 1;
                    }
                }
                self.ids.push(id);
                self.pos.push(p);
                self.atom_type.push(typ);
                self.atom_line.push(ln);
            }
            "Masses" => {
                let (types, masses) = (self.h.atom_types, self.masses.as_mut());
                if t.len() != 2 {
                    return Err(bad("a mass line is `type mass`".into()));
                }
                let typ = ty(t[0], types, "atom")? as usize;
                let m = number(t[1])
                    .filter(|m| m.is_finite() && *m > 0.0)
                    .ok_or_else(|| bad("the mass is not a positive number".into()))?;
                let slot = &mut masses.expect("opened")[typ];
                if slot.is_some() {
                    return Err(bad(format!("a second mass for atom type {typ}")));
                }
                *slot = Some(m);
            }
            "Bond Coeffs" | "Angle Coeffs" => {
                let bond = name == "Bond Coeffs";
                let (types, what) = if bond {
                    (self.h.bond_types, "bond")
                } else {
                    (self.h.angle_types, "angle")
                };
                let mut t = t;
                // hybrid: `type harmonic K r0`
                if t.len() == 4 && t[1].starts_with(|c: char| c.is_ascii_alphabetic()) {
                    if t[1] != "harmonic" {
                        return Err(bad(format!(
                            "{what}_style {}: msm reads harmonic {what}s only",
                            t[1]
                        )));
                    }
                    t.remove(1);
                }
                if t.len() != 3 {
                    return Err(bad(format!(
                        "a {what} coefficient line of {} values: msm reads harmonic {what}s, `type K {}`",
                        t.len(),
                        if bond { "r0" } else { "theta0" }
                    )));
                }
                let typ = ty(t[0], types, what)? as usize;
                let k = number(t[1])
                    .filter(|k| k.is_finite() && if bond { *k > 0.0 } else { *k >= 0.0 })
                    .ok_or_else(|| {
                        bad(format!(
                            "K is not a {} number",
                            if bond { "positive" } else { "non-negative" }
                        ))
                    })?;
                let rest = number(t[2])
                    .filter(|r| r.is_finite() && if bond { *r > 0.0 } else { true })
                    .ok_or_else(|| {
                        bad(format!(
                            "{} is not a {}number",
                            if bond { "r0" } else { "theta0" },
                            if bond { "positive " } else { "" }
                        ))
                    })?;
                let rad = if bond {
                    None
                } else {
                    theta0_rad(comment, rest).map_err(bad)?
                };
                let slot = if bond {
                    &mut self.bond_coeffs.as_mut().expect("opened")[typ]
                } else {
                    &mut self.angle_coeffs.as_mut().expect("opened")[typ]
                };
                if slot.is_some() {
                    return Err(bad(format!("a second line for {what} type {typ}")));
                }
                *slot = Some(Coeff { k, rest, rad });
            }
            "Bonds" | "Angles" => {
                let bond = name == "Bonds";
                let (ends, types, what) = if bond {
                    (2, self.h.bond_types, "bond")
                } else {
                    (3, self.h.angle_types, "angle")
                };
                if t.len() != 2 + ends {
                    return Err(bad(format!(
                        "a {what} line is `id type {}`",
                        if bond { "i j" } else { "a c b" }
                    )));
                }
                let id = positive(t[0])
                    .ok_or_else(|| bad(format!("the {what} id is not a positive integer")))?;
                let typ = ty(t[1], types, what)?;
                let mut v = [0u64; 3];
                for e in 0..ends {
                    let atom = positive(t[2 + e])
                        .ok_or_else(|| bad("an atom id is not a positive integer".into()))?;
                    v[e] = self.node(atom).ok_or_else(|| {
                        bad(format!(
                            "{what} {id} names atom {atom}, which the Atoms section does not have"
                        ))
                    })?;
                }
                if bond {
                    self.bond_ids.push(id);
                    self.bond_type.push(typ);
                    self.bonds.push([v[0], v[1]]);
                } else {
                    self.angle_ids.push(id);
                    self.angle_type.push(typ);
                    self.angles.push(v);
                }
            }
            // skipped sections: counted only
            _ => {}
        }
        Ok(())
    }

    /// An atom moved back by its image flags (LAMMPS's unmap: x + ix lx +
    /// iy xy + iz xz, y + iy ly + iz yz, z + iz lz).
    fn unwrap(&self, p: &mut Vec3, img: [i64; 3]) {
        let h = &self.h;
        let l = [h.hi[0] - h.lo[0], h.hi[1] - h.lo[1], h.hi[2] - h.lo[2]];
        let [xy, xz, yz] = h.tilt;
        let [ix, iy, iz] = img.map(|i| i as f64);
        p[0] += ix * l[0] + iy * xy + iz * xz;
        p[1] += iy * l[1] + iz * yz;
        p[2] += iz * l[2];
    }

    /// The network's data, with every cross-section check.
    fn finish(self) -> Result<GivenData> {
        let atoms = self.h.atoms.unwrap_or(0);
        for (name, count, what) in [
            ("Atoms", atoms, "atoms"),
            ("Bonds", self.h.bonds, "bonds"),
            ("Angles", self.h.angles, "angles"),
        ] {
            if count > 0 && !self.seen.contains(&name) {
                return Err(self.refuse(format!(
                    "the LAMMPS data file's header says {count} {what}, and it has no {name} section"
                )));
            }
        }
        let n = self.ids.len();
        let z0 = self.pos.iter().all(|p| p[2] == 0.0);
        let ext = |c: usize| self.h.hi[c] - self.h.lo[c];
        let dim = if z0 && (!self.angles.is_empty() || ext(2) <= ext(0).max(ext(1))) {
            2
        } else {
            3
        };
        if dim == 3 && !self.angles.is_empty() {
            return Err(self.refuse(
                "the LAMMPS data file has angles and atoms off z = 0: angular springs are for 2D networks (every atom at z = 0)".into(),
            ));
        }
        // nodes in the order of their ids
        let mut pos = vec![[0.0; 3]; n];
        let mut node_type = vec![0u32; n];
        for v in 0..n {
            pos[self.node_of[v] as usize] = self.pos[v];
            node_type[self.node_of[v] as usize] = self.atom_type[v];
        }
        let masses = match &self.masses {
            None => None,
            Some(per_type) => {
                let mut missing: Vec<u64> = node_type
                    .iter()
                    .filter(|&&t| per_type[t as usize].is_none())
                    .map(|&t| t as u64)
                    .collect();
                missing.sort_unstable();
                missing.dedup();
                if !missing.is_empty() {
                    return Err(self.refuse(format!(
                        "the LAMMPS data file's Masses section has no mass for atom type {} (of its atoms)",
                        list(&missing)
                    )));
                }
                Some(
                    node_type
                        .iter()
                        .map(|&t| per_type[t as usize].unwrap_or(0.0))
                        .collect(),
                )
            }
        };
        let field = self.field;
        let bond_order = order(&self.bond_ids, "bond", field)?;
        let angle_order = order(&self.angle_ids, "angle", field)?;
        let coeffs = |what: &str,
                      section: &str,
                      table: &Option<Vec<Option<Coeff>>>,
                      types: &[u32],
                      ids: &[u64]|
         -> Result<Vec<Coeff>> {
            let mut missing: Vec<u64> = types
                .iter()
                .filter(|&&t| table.as_ref().is_none_or(|c| c[t as usize].is_none()))
                .map(|&t| t as u64)
                .collect();
            missing.sort_unstable();
            missing.dedup();
            if let Some(&first) = missing.first() {
                let with = types.iter().filter(|&&t| t as u64 == first).count();
                let id = ids[types.iter().position(|&t| t as u64 == first).unwrap_or(0)];
                let why = if table.is_none() {
                    format!("the LAMMPS data file has no {section} section")
                } else {
                    format!("the LAMMPS data file's {section} section has no line for {what} type {first}")
                };
                return Err(Error::invalid(
                    field,
                    format!(
                        "{why}: msm needs the harmonic K and rest value of {what} types {} ({with} {what}s of type {first}, the first {what} {id}); coefficients set in an input script ({what}_coeff) are not read: write them as a {section} section",
                        list(&missing)
                    ),
                ));
            }
            let table = table.as_ref().map(Vec::as_slice).unwrap_or_default();
            Ok(table
                .iter()
                .map(|c| {
                    c.unwrap_or(Coeff {
                        k: 0.0,
                        rest: 0.0,
                        rad: None,
                    })
                })
                .collect())
        };
        let bc = coeffs(
            "bond",
            "Bond Coeffs",
            &self.bond_coeffs,
            &self.bond_type,
            &self.bond_ids,
        )?;
        let ac = coeffs(
            "angle",
            "Angle Coeffs",
            &self.angle_coeffs,
            &self.angle_type,
            &self.angle_ids,
        )?;
        let m = self.bonds.len();
        let mut springs = Vec::with_capacity(m);
        let mut k = Vec::with_capacity(m);
        let mut rest = Vec::with_capacity(m);
        for s in bond_order.unwrap_or_else(|| (0..m).collect()) {
            let c = bc[self.bond_type[s] as usize];
            springs.push(self.bonds[s]);
            k.push(2.0 * c.k);
            rest.push(c.rest);
        }
        let p = self.angles.len();
        let mut angles = Vec::with_capacity(p);
        let mut beta = Vec::with_capacity(p);
        let mut rest_angles = Vec::with_capacity(p);
        for t in angle_order.unwrap_or_else(|| (0..p).collect()) {
            let c = ac[self.angle_type[t] as usize];
            let [a, v, b] = self.angles[t];
            angles.push([a, v, b]);
            beta.push(2.0 * c.k);
            rest_angles.push(match c.rad {
                Some(r) => r,
                None => {
                    let r = c.rest.to_radians();
                    let made = angle_at(&pos[a as usize], &pos[v as usize], &pos[b as usize]);
                    if made < 0.0 {
                        -r
                    } else {
                        r
                    }
                }
            });
        }
        let mut notes = Vec::new();
        let skipped: Vec<String> = self
            .skipped
            .iter()
            .map(|(name, lines)| format!("{name} ({lines} lines)"))
            .collect();
        if !skipped.is_empty() {
            notes.push(format!(
                "LAMMPS data: sections not read, skipped: {}",
                skipped.join(", ")
            ));
        }
        if self.h.dihedrals + self.h.impropers > 0 {
            notes.push(format!(
                "LAMMPS data: {} dihedrals and {} impropers not read (msm has bonds and, in 2D, angles)",
                self.h.dihedrals, self.h.impropers
            ));
        }
        if self.unwrapped > 0 {
            notes.push(format!(
                "LAMMPS data: {} atoms with non-zero image flags unwrapped by them (x + ix lx, ...)",
                self.unwrapped
            ));
        }
        if dim == 2 {
            for q in &mut pos {
                q[2] = 0.0;
            }
        }
        let has_angles = p > 0;
        Ok(GivenData {
            dim,
            pos,
            springs,
            spring_constants: Some(k),
            rest_lengths: Some(rest),
            masses,
            angles,
            angle_constants: has_angles.then_some(beta),
            rest_angles: has_angles.then_some(rest_angles),
            notes,
            ..GivenData::default()
        })
    }
}

/// msm's exact rest angle from an Angle Coeffs comment (`theta0_rad
/// <value>`), checked against theta0 (degrees).
fn theta0_rad(comment: &str, degrees: f64) -> std::result::Result<Option<f64>, String> {
    let mut words = comment.split_whitespace();
    while let Some(w) = words.next() {
        if w == "theta0_rad" {
            let v = words
                .next()
                .and_then(number)
                .filter(|v| v.is_finite())
                .ok_or("the theta0_rad comment has no number after it")?;
            if (v.abs() - degrees.to_radians()).abs() > 1e-9 {
                return Err(format!(
                    "theta0 {degrees} degrees and its comment's theta0_rad {v} disagree"
                ));
            }
            return Ok(Some(v));
        }
    }
    Ok(None)
}

/// The order of items by their ids (`None`: already in order), a repeated
/// id refused.
fn order(ids: &[u64], what: &str, field: &str) -> Result<Option<Vec<usize>>> {
    if ids.windows(2).all(|w| w[0] < w[1]) {
        return Ok(None);
    }
    let mut o: Vec<usize> = (0..ids.len()).collect();
    o.sort_unstable_by_key(|&s| ids[s]);
    if let Some(w) = o.windows(2).find(|w| ids[w[0]] == ids[w[1]]) {
        return Err(Error::invalid(
            field,
            format!(
                "{what} id {} appears twice in the LAMMPS data file: each {what} has its own id",
                ids[w[0]]
            ),
        ));
    }
    Ok(Some(o))
}

mod header;
mod lines;

use header::{header_line, section_of, split_comment, Count, Header};
use lines::Lines;

#[cfg(test)]
mod tests;
