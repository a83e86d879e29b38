//! A LAMMPS data file's header: its counts and box, and the sections the
//! counts size (`lammps.rs` reads the sections).

use super::number;

/// The sections of a data file (LAMMPS `read_data`), and the header count
/// each has as many lines as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Count {
    Atoms,
    AtomTypes,
    AtomTypePairs,
    Bonds,
    BondTypes,
    Angles,
    AngleTypes,
    Dihedrals,
    DihedralTypes,
    Impropers,
    ImproperTypes,
    /// Bodies and the like: lines not counted by one header count.
    Unknown,
}

pub(super) const SECTIONS: &[(&str, Count)] = &[
    ("Atoms", Count::Atoms),
    ("Velocities", Count::Atoms),
    ("Masses", Count::AtomTypes),
    ("Bonds", Count::Bonds),
    ("Angles", Count::Angles),
    ("Dihedrals", Count::Dihedrals),
    ("Impropers", Count::Impropers),
    ("Pair Coeffs", Count::AtomTypes),
    ("PairIJ Coeffs", Count::AtomTypePairs),
    ("Bond Coeffs", Count::BondTypes),
    ("Angle Coeffs", Count::AngleTypes),
    ("Dihedral Coeffs", Count::DihedralTypes),
    ("Improper Coeffs", Count::ImproperTypes),
    ("BondBond Coeffs", Count::AngleTypes),
    ("BondAngle Coeffs", Count::AngleTypes),
    ("MiddleBondTorsion Coeffs", Count::DihedralTypes),
    ("EndBondTorsion Coeffs", Count::DihedralTypes),
    ("AngleTorsion Coeffs", Count::DihedralTypes),
    ("AngleAngleTorsion Coeffs", Count::DihedralTypes),
    ("BondBond13 Coeffs", Count::DihedralTypes),
    ("AngleAngle Coeffs", Count::ImproperTypes),
    ("Atom Type Labels", Count::AtomTypes),
    ("Bond Type Labels", Count::BondTypes),
    ("Angle Type Labels", Count::AngleTypes),
    ("Dihedral Type Labels", Count::DihedralTypes),
    ("Improper Type Labels", Count::ImproperTypes),
    ("Ellipsoids", Count::Unknown),
    ("Lines", Count::Unknown),
    ("Triangles", Count::Unknown),
    ("Bodies", Count::Unknown),
];

/// The header's counts and box.
#[derive(Debug, Default)]
pub(super) struct Header {
    pub(super) atoms: Option<u64>,
    pub(super) bonds: u64,
    pub(super) angles: u64,
    pub(super) dihedrals: u64,
    pub(super) impropers: u64,
    pub(super) atom_types: u64,
    pub(super) bond_types: u64,
    pub(super) angle_types: u64,
    pub(super) dihedral_types: u64,
    pub(super) improper_types: u64,
    pub(super) lo: [f64; 3],
    pub(super) hi: [f64; 3],
    /// xy, xz, yz.
    pub(super) tilt: [f64; 3],
}

impl Header {
    pub(super) fn count(&self, c: Count) -> Option<u64> {
        Some(match c {
            Count::Atoms => self.atoms.unwrap_or(0),
            Count::AtomTypes => self.atom_types,
            Count::AtomTypePairs => self.atom_types * (self.atom_types + 1) / 2,
            Count::Bonds => self.bonds,
            Count::BondTypes => self.bond_types,
            Count::Angles => self.angles,
            Count::AngleTypes => self.angle_types,
            Count::Dihedrals => self.dihedrals,
            Count::DihedralTypes => self.dihedral_types,
            Count::Impropers => self.impropers,
            Count::ImproperTypes => self.improper_types,
            Count::Unknown => return None,
        })
    }
}

/// The line's content and its comment (after `#`), both trimmed.
pub(super) fn split_comment(line: &str) -> (&str, &str) {
    match line.split_once('#') {
        Some((a, b)) => (a.trim(), b.trim()),
        None => (line.trim(), ""),
    }
}

/// The section a line names, if it names one (words separated by any
/// whitespace).
pub(super) fn section_of(content: &str) -> Option<(&'static str, Count)> {
    let words: Vec<&str> = content.split_whitespace().collect();
    SECTIONS
        .iter()
        .find(|(name, _)| name.split(' ').eq(words.iter().copied()))
        .copied()
}

/// One header line into `h`; `None` when it is not one.
pub(super) fn header_line(h: &mut Header, content: &str) -> Option<()> {
    let t: Vec<&str> = content.split_whitespace().collect();
    let words = t[1..].join(" ");
    let int = || t[0].parse::<u64>().ok();
    match words.as_str() {
        "atoms" => h.atoms = Some(int()?),
        "bonds" => h.bonds = int()?,
        "angles" => h.angles = int()?,
        "dihedrals" => h.dihedrals = int()?,
        "impropers" => h.impropers = int()?,
        "atom types" => h.atom_types = int()?,
        "bond types" => h.bond_types = int()?,
        "angle types" => h.angle_types = int()?,
        "dihedral types" => h.dihedral_types = int()?,
        "improper types" => h.improper_types = int()?,
        "ellipsoids"
        | "lines"
        | "triangles"
        | "bodies"
        | "extra bond per atom"
        | "extra angle per atom"
        | "extra dihedral per atom"
        | "extra improper per atom"
        | "extra special per atom" => {
            int()?;
        }
        _ => {
            let axes = [("xlo xhi", 0), ("ylo yhi", 1), ("zlo zhi", 2)];
            if t.len() == 4 {
                let (_, c) = axes.iter().find(|(w, _)| *w == t[2..].join(" "))?;
                h.lo[*c] = number(t[0])?;
                h.hi[*c] = number(t[1])?;
            } else if t.len() == 6 && t[3..].join(" ") == "xy xz yz" {
                for c in 0..3 {
                    h.tilt[c] = number(t[c])?;
                }
            } else {
                return None;
            }
        }
    }
    Some(())
}
