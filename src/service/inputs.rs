//! Uploaded inputs on disk: each content is one file, `<artifacts>/inputs/<hex>`
//! (the [`crate::job::inputs::InputDir`] admission reads), shared by the
//! instances of a shared store as the artifacts are. An upload is written to
//! a file of its own in that directory and renamed to its content's name only
//! once it arrived whole and its mesh passed the check, so a reader never
//! sees a partial content, and an upload cut off halfway leaves nothing.

use std::io;
use std::path::{Path, PathBuf};

use crate::job::inputs::digest;

/// The inputs' directory under the artifacts directory.
pub fn dir(artifacts: &Path) -> PathBuf {
    artifacts.join("inputs")
}

/// The start of an upload's file name (never a content's: those are hex).
const PARTIAL: &str = ".upload-";

/// An upload on its way: a file of its own, removed when this is dropped
/// (the request ended, was cut off or refused) unless it was [`kept`].
///
/// [`kept`]: Upload::keep
pub struct Upload {
    path: PathBuf,
    kept: bool,
}

impl Upload {
    /// A new, empty upload file in `dir` (created if missing).
    pub fn create(dir: &Path) -> io::Result<(Upload, std::fs::File)> {
        std::fs::create_dir_all(dir)?;
        let path = dir.join(format!("{PARTIAL}{}", uuid::Uuid::now_v7().simple()));
        let file = std::fs::File::create_new(&path)?;
        Ok((Upload { path, kept: false }, file))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Make it the content `hex` (a rename within the directory: atomic,
    /// and the same content uploaded twice at once ends as one file).
    pub fn keep(mut self, hex: &str) -> io::Result<PathBuf> {
        let to = self.path.with_file_name(hex);
        std::fs::rename(&self.path, &to)?;
        self.kept = true;
        Ok(to)
    }
}

impl Drop for Upload {
    fn drop(&mut self) {
        if !self.kept {
            if let Err(e) = std::fs::remove_file(&self.path) {
                if e.kind() != io::ErrorKind::NotFound {
                    tracing::warn!(path = %self.path.display(), "cannot remove an upload: {e}");
                }
            }
        }
    }
}

/// Remove input `id`'s content (gone already is fine).
pub fn remove(dir: &Path, id: &str) {
    let Some(hex) = digest(id) else { return };
    if let Err(e) = std::fs::remove_file(dir.join(hex)) {
        if e.kind() != io::ErrorKind::NotFound {
            tracing::warn!(input = id, "cannot remove an input: {e}");
        }
    }
}

/// Remove the upload files older than `age` that a process stopped under
/// (a dropped request removes its own): what retention sweeps. Returns how
/// many went.
pub fn sweep_partial(dir: &Path, age: std::time::Duration) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|a| a > age);
        if old
            && e.file_name().to_string_lossy().starts_with(PARTIAL)
            && std::fs::remove_file(e.path()).is_ok()
        {
            n += 1;
        }
    }
    n
}

/// The lowercase hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    bytes.iter().fold(String::with_capacity(64), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::inputs::{InputDir, Inputs};
    use std::io::Write;

    #[test]
    fn an_upload_is_removed_unless_kept_and_kept_under_its_content() {
        let dir = std::env::temp_dir().join(format!("msm-uploads-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (up, mut f) = Upload::create(&dir).unwrap();
        f.write_all(b"half").unwrap();
        let partial = up.path().to_path_buf();
        assert!(partial.is_file());
        drop(up);
        assert!(!partial.exists(), "a dropped upload leaves nothing");
        let (up, mut f) = Upload::create(&dir).unwrap();
        f.write_all(b"whole").unwrap();
        let hexed = "ab".repeat(32);
        let kept = up.keep(&hexed).unwrap();
        assert_eq!(std::fs::read(&kept).unwrap(), b"whole");
        let id = format!("sha256:{hexed}");
        let inputs = InputDir::new(&dir);
        assert_eq!(inputs.path(&id), Some(kept.clone()));
        remove(&dir, &id);
        assert_eq!(inputs.path(&id), None);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn digests_are_lowercase_hex() {
        assert_eq!(hex(&[0, 15, 160, 255]), "000fa0ff");
    }
}
