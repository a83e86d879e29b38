//! Where a job's named inputs live: an uploaded file is named by its content,
//! `"sha256:<64 lowercase hex digits>"`, and admission asks an [`Inputs`] for
//! the local path of that content. The service keeps them in one directory
//! (`<artifacts dir>/inputs/<hex>`, shared by every instance on the shared
//! store); `msm run` has none (a job there names a local `file` instead).

use std::path::{Path, PathBuf};

/// The prefix of every input id.
pub const ID_PREFIX: &str = "sha256:";

/// The hex digest of an input id, when `id` is one (`sha256:` and 64
/// lowercase hex digits).
pub fn digest(id: &str) -> Option<&str> {
    let hex = id.strip_prefix(ID_PREFIX)?;
    (hex.len() == 64
        && hex
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)))
    .then_some(hex)
}

/// Resolves input ids to local files.
pub trait Inputs: Send + Sync {
    /// The file holding the input `id`, or None when there is no such input.
    fn path(&self, id: &str) -> Option<PathBuf>;
}

/// No inputs at all (`msm run`, tests): every id is unknown.
pub struct NoInputs;

impl Inputs for NoInputs {
    fn path(&self, _id: &str) -> Option<PathBuf> {
        None
    }
}

/// Inputs kept as `<dir>/<hex>`, one file per content.
pub struct InputDir {
    dir: PathBuf,
}

impl InputDir {
    pub fn new(dir: impl Into<PathBuf>) -> InputDir {
        InputDir { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

impl Inputs for InputDir {
    fn path(&self, id: &str) -> Option<PathBuf> {
        let path = self.dir.join(digest(id)?);
        path.is_file().then_some(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_sha256_and_64_lowercase_hex_digits() {
        let hex = "ab".repeat(32);
        assert_eq!(digest(&format!("sha256:{hex}")), Some(hex.as_str()));
        assert_eq!(digest(&hex), None);
        assert_eq!(digest(&format!("sha256:{}", "AB".repeat(32))), None);
        assert_eq!(digest(&format!("sha256:{}", "ab".repeat(31))), None);
        assert_eq!(digest("sha256:../../etc/passwd"), None);
    }

    #[test]
    fn a_directory_resolves_only_the_contents_it_holds() {
        let dir = std::env::temp_dir().join(format!("msm-inputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let hex = "0f".repeat(32);
        std::fs::write(dir.join(&hex), b"solid x\nendsolid x\n").unwrap();
        let inputs = InputDir::new(&dir);
        assert_eq!(inputs.path(&format!("sha256:{hex}")), Some(dir.join(&hex)));
        assert_eq!(inputs.path(&format!("sha256:{}", "1f".repeat(32))), None);
        assert_eq!(NoInputs.path(&format!("sha256:{hex}")), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
