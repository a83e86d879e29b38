//! Why a mesh is refused: a [`Problem`] (stable, for tests and clients) and
//! a message with counts and the first offender's position. At admission it
//! becomes an invalid job with field `shape`; the upload endpoint answers it
//! as it stands.

use std::fmt;

/// The kind of a mesh's defect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// Not a file of a format msm reads, or cut short.
    Format,
    /// Could not be read from disk.
    Io,
    /// More triangles than the limit (`--max-triangles`).
    TooManyTriangles,
    /// Too few triangles to close a volume.
    TooFew,
    /// A NaN or infinite coordinate.
    NonFinite,
    /// Triangles of (nearly) no area.
    Degenerate,
    /// Edges of one triangle only.
    OpenEdges,
    /// Edges of three or more triangles.
    NonManifold,
    /// Neighbours disagree on orientation and no flip of whole components
    /// mends it (a Moebius strip, a Klein bottle).
    Orientation,
    /// Triangles that cross or overlap one another.
    SelfIntersecting,
    /// A closed surface that encloses no volume.
    ZeroVolume,
    /// A face group named in the job that the mesh does not have.
    UnknownGroup,
    /// The file's content is not the one the job was admitted with.
    Changed,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MeshError {
    pub problem: Problem,
    pub message: String,
}

impl MeshError {
    pub fn new(problem: Problem, message: impl Into<String>) -> MeshError {
        MeshError {
            problem,
            message: message.into(),
        }
    }

    pub fn format(message: impl Into<String>) -> MeshError {
        MeshError::new(Problem::Format, message)
    }
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for MeshError {}

/// At admission: an invalid job, field `shape`.
impl From<MeshError> for crate::error::Error {
    fn from(e: MeshError) -> crate::error::Error {
        crate::error::Error::invalid("shape", e.message)
    }
}

/// A position for messages: `[x, y, z]`, each to 6 decimals without
/// trailing zeros.
pub(crate) fn at(p: &[f64; 3]) -> String {
    let f = |x: f64| {
        let s = format!("{x:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".to_string()
        } else {
            s.to_string()
        }
    };
    format!("[{}, {}, {}]", f(p[0]), f(p[1]), f(p[2]))
}
