//! The artifact formats (what a job names in its `"artifacts"`,
//! `crate::job::spec::Artifacts`), their file names and content types, and an
//! upper bound of each file's size for admission's estimate.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// One artifact format. `summary` is the small files a scene has (profile CSV,
/// drying top view SVG and broken-spring CSV); every other format is a file
/// the size of the network.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, ToSchema,
)]
#[schema(description = "An artifact format")]
pub enum Format {
    #[serde(rename = "summary")]
    Summary,
    #[serde(rename = "vtu")]
    Vtu,
    #[serde(rename = "vtp")]
    Vtp,
    #[serde(rename = "vtk")]
    Vtk,
    #[serde(rename = "npz")]
    Npz,
    #[serde(rename = "json")]
    Json,
    #[serde(rename = "lammps")]
    Lammps,
    #[serde(rename = "lammps.gz")]
    LammpsGz,
    #[serde(rename = "view")]
    View,
}

/// The JSON artifact is for networks up to this many nodes; bigger ones ask
/// for `npz`, which holds the same arrays in a sixth of the space.
pub const JSON_MAX_NODES: f64 = 50_000.0;

/// The spring count the byte bounds take for a network with `springs`
/// springs and `angles` angular springs: an angle (three ids and two
/// numbers, or four ids and a type) writes at most what two springs write.
pub fn bound_springs(springs: f64, angles: f64) -> f64 {
    springs + 2.0 * angles
}

impl Format {
    pub const ALL: [Format; 9] = [
        Format::Summary,
        Format::Vtu,
        Format::Vtp,
        Format::Vtk,
        Format::Npz,
        Format::Json,
        Format::Lammps,
        Format::LammpsGz,
        Format::View,
    ];

    /// What a job writes when it does not say.
    pub const DEFAULT: [Format; 1] = [Format::Summary];

    pub fn name(self) -> &'static str {
        match self {
            Format::Summary => "summary",
            Format::Vtu => "vtu",
            Format::Vtp => "vtp",
            Format::Vtk => "vtk",
            Format::Npz => "npz",
            Format::Json => "json",
            Format::Lammps => "lammps",
            Format::LammpsGz => "lammps.gz",
            Format::View => "view",
        }
    }

    /// The file's name for scene `index` (summaries name their own files).
    pub fn file_name(self, index: usize) -> String {
        format!("scene-{index}.{}", self.name())
    }

    /// The content type of a file of this format.
    pub fn content_type(self) -> &'static str {
        match self {
            Format::Summary => "text/csv; charset=utf-8",
            // VTK XML with appended raw binary data is not well-formed XML,
            // and has no registered media type
            Format::Vtu | Format::Vtp => "application/octet-stream",
            Format::Vtk | Format::Lammps => "text/plain; charset=utf-8",
            Format::Npz => "application/zip",
            Format::Json => "application/json",
            Format::LammpsGz => "application/gzip",
            Format::View => VIEW_CONTENT_TYPE,
        }
    }

    /// At most how many bytes the file takes for a network of `n` nodes and
    /// `m` springs in `d` dimensions (summaries: see the scene's estimate);
    /// an angular spring counts as two springs ([`bound_springs`]).
    /// Compressed formats count at their uncompressed size (deflate never
    /// grows data by more than 0.1%): the bound must hold whatever the data.
    pub fn max_bytes(self, n: f64, m: f64, d: f64) -> f64 {
        // a number in `{:e}` form with its separator: "-1.2345678901234567e-100 "
        const NUM: f64 = 25.0;
        // a node or spring id with its separator
        const ID: f64 = 11.0;
        let deflated = |raw: f64| raw * 1.001 + 64.0 * 1024.0;
        match self {
            Format::Summary => 0.0,
            // points, displacement (3 x f64), constrained (3 x u8); per
            // spring: connectivity and offset (i64 at worst), type, index,
            // force and strain
            Format::Vtu | Format::Vtp => deflated(n * 51.0 + m * (24.0 + 1.0 + 4.0 + 16.0)),
            Format::Vtk => 512.0 + n * 6.0 * NUM + m * (2.0 + 2.0 * ID + 2.0 * NUM),
            // positions, displacements (d x f8), constraints (d x bool),
            // masses (f8); springs (2 x u4), constants, rest lengths (f8),
            // removed (bool)
            Format::Npz => deflated(4096.0 + n * (17.0 * d + 8.0) + m * 25.0),
            // positions and displacements, constrained rows, masses; spring
            // rows and removed ids
            Format::Json => {
                512.0
                    + n * (d * (2.0 * NUM + 2.0 * ID) + NUM + 1.0)
                    + m * (3.0 * ID + 2.0 * NUM + 4.0)
            }
            // the header; per node position, displacement (3 x f32),
            // stress (f32) and, in a subset, its network id (u32); per spring its ends (2 x u32), strain, force and
            // broken step (f32); at most the view's budget of springs, and
            // of nodes their ends (the frames: `view_frames_bytes`)
            Format::View => {
                let most = crate::artifacts::view::MAX_SPRINGS as f64;
                let n = if m <= most { n } else { n.min(2.0 * most) };
                let m = m.min(most);
                crate::artifacts::view::MAX_HEADER + n * 32.0 + m * 20.0
            }
            // atoms; bonds; a bond type per spring at worst
            Format::Lammps | Format::LammpsGz => {
                let raw = 1024.0 + n * (3.0 * ID + 3.0 * NUM) + m * (5.0 * ID + 2.0 * NUM);
                if self == Format::LammpsGz {
                    deflated(raw)
                } else {
                    raw
                }
            }
        }
    }
}

/// The view's media type: binary, not yet compressed, so that the router
/// gzips it for a client that accepts it.
pub const VIEW_CONTENT_TYPE: &str = "application/vnd.msm.view";

/// The view's frames (a mode shape each, f32 x 3 per node) beyond
/// [`Format::max_bytes`], for `frames` of them on `n` nodes.
pub fn view_frames_bytes(n: f64, frames: f64) -> f64 {
    n * 12.0 * frames
}

/// The format names, for messages.
pub fn names() -> String {
    Format::ALL.map(Format::name).join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde() {
        for f in Format::ALL {
            let text = serde_json::to_string(&f).unwrap();
            assert_eq!(text, format!("\"{}\"", f.name()));
            assert_eq!(serde_json::from_str::<Format>(&text).unwrap(), f);
        }
    }
}
