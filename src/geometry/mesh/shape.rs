//! A mesh as a [`Shape`](crate::geometry::Shape): the reference a plan
//! stores (the file, the input id it came from, the transform, the content's
//! SHA-256 and the triangle count admission saw), never the triangles, and
//! the checked mesh itself once loaded. Admission loads it from the file;
//! a run loads it again (`load`), verifies the digest and checks it again.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::error::{MeshError, Problem};
use super::{read_path, Mesh, MeshSummary, Transform};

#[derive(Clone, Serialize, Deserialize)]
pub struct MeshShape {
    /// The file read (absolute: the uploaded input's file, or the job's
    /// `file` resolved relative to the job file).
    pub path: PathBuf,
    /// The input id (`sha256:<hex>`) the job named, if it named one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<String>,
    pub transform: Transform,
    /// SHA-256 of the file's content, lowercase hex.
    pub sha256: String,
    /// The mesh as admitted (after the transform).
    pub summary: MeshSummary,
    #[serde(skip)]
    loaded: Arc<OnceLock<Arc<Mesh>>>,
}

impl PartialEq for MeshShape {
    fn eq(&self, other: &MeshShape) -> bool {
        (
            &self.path,
            &self.input,
            &self.transform,
            &self.sha256,
            &self.summary,
        ) == (
            &other.path,
            &other.input,
            &other.transform,
            &other.sha256,
            &other.summary,
        )
    }
}

impl std::fmt::Debug for MeshShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshShape")
            .field("path", &self.path)
            .field("input", &self.input)
            .field("transform", &self.transform)
            .field("sha256", &self.sha256)
            .field("loaded", &self.loaded.get().is_some())
            .finish()
    }
}

/// SHA-256 of a file, streamed.
pub fn file_sha256(path: &Path) -> Result<String, MeshError> {
    let mut file = std::fs::File::open(path).map_err(|e| {
        MeshError::new(
            Problem::Io,
            format!("cannot read the mesh file {}: {e}", path.display()),
        )
    })?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = std::io::Read::read(&mut file, &mut buf)
            .map_err(|e| MeshError::new(Problem::Io, format!("cannot read the mesh file: {e}")))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

impl MeshShape {
    /// Read, check and place the mesh in `path` (admission).
    pub fn open(
        path: &Path,
        input: Option<String>,
        transform: Transform,
        max_triangles: usize,
    ) -> Result<MeshShape, MeshError> {
        let sha256 = file_sha256(path)?;
        let mesh = placed(path, &transform, max_triangles)?;
        let shape = MeshShape {
            path: path.to_path_buf(),
            input,
            transform,
            sha256,
            summary: mesh.summary(),
            loaded: Arc::new(OnceLock::new()),
        };
        let _ = shape.loaded.set(Arc::new(mesh));
        Ok(shape)
    }

    /// A mesh built in code (tests, benchmarks): no file behind it.
    pub fn from_mesh(mesh: Mesh) -> MeshShape {
        let shape = MeshShape {
            path: PathBuf::new(),
            input: None,
            transform: Transform::default(),
            sha256: String::new(),
            summary: mesh.summary(),
            loaded: Arc::new(OnceLock::new()),
        };
        let _ = shape.loaded.set(Arc::new(mesh));
        shape
    }

    /// Load the mesh of a stored plan (a run): the file must still hold the
    /// content admitted, and passes the check again.
    pub fn load(&self) -> Result<Arc<Mesh>, MeshError> {
        if let Some(m) = self.loaded.get() {
            return Ok(m.clone());
        }
        let sha = file_sha256(&self.path)?;
        if sha != self.sha256 {
            return Err(MeshError::new(
                Problem::Changed,
                format!(
                    "the mesh file {} changed since the job was admitted (sha256 {sha}, admitted {})",
                    self.path.display(),
                    self.sha256
                ),
            ));
        }
        let mesh = Arc::new(placed(&self.path, &self.transform, self.summary.triangles)?);
        let _ = self.loaded.set(mesh);
        Ok(self.loaded.get().expect("set above").clone())
    }

    /// The loaded mesh. Every plan's shape is loaded before a network is
    /// built (admission, and `pipeline::run` for a stored plan), so a miss is
    /// a bug.
    pub fn mesh(&self) -> &Mesh {
        self.loaded
            .get()
            .expect("a mesh shape is loaded (MeshShape::load) before it is queried")
    }
}

fn placed(path: &Path, t: &Transform, max_triangles: usize) -> Result<Mesh, MeshError> {
    let mesh = read_path(path, None, max_triangles)?;
    if t.is_identity() {
        Ok(mesh)
    } else {
        mesh.transformed(t, max_triangles)
    }
}
