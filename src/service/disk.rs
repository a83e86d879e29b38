//! The disks the service writes to: the one under the artifacts directory
//! and, for the embedded store, the one under the data directory (`msm.db`).
//! Their state is probed when asked (one `statvfs` and one `access` per
//! directory: no file is written), never cached, so it is always the present
//! one. What follows from it:
//! - admission refuses a job whose artifact estimate exceeds the free space
//!   under the artifacts directory minus the reserve (`--min-free-mib`): a
//!   [`Shortfall`], answered 507 `storage_full`;
//! - /health has the disk as a component ([`Disk::component`]): `degraded`
//!   below the reserve (nearly full: it still serves), `unhealthy` when a
//!   directory cannot be written or its disk is full (under [`FULL_BYTES`]);
//! - /metrics has the free bytes as a gauge ([`Disk::metrics`]).

use std::io;
use std::path::{Path, PathBuf};

use serde::Serialize;
use utoipa::ToSchema;

use crate::error::Storage;

/// Below this many free bytes a disk is full: not even the store's next
/// transaction (a few pages of the write-ahead log) surely fits.
pub const FULL_BYTES: u64 = 1 << 20;

/// The reserve of `msm serve` unless `--min-free-mib` says otherwise.
pub const DEFAULT_RESERVE_MIB: u64 = 512;

/// The directories whose disks the service writes to, and the reserve.
#[derive(Debug, Clone)]
pub struct Disk {
    artifacts: PathBuf,
    /// The embedded store's data directory; none for a shared store.
    data: Option<PathBuf>,
    /// Bytes admission keeps free under the artifacts directory.
    reserve: u64,
}

/// One directory's disk, as probed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Space {
    /// Bytes an unprivileged writer may still use (`f_bavail`).
    pub free: u64,
    /// Why the directory cannot be written, if it cannot.
    pub unwritable: Option<Storage>,
}

/// A job whose artifacts would not fit: the estimate, the free space under
/// the artifacts directory, and the reserve kept free.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shortfall {
    pub needed_bytes: u64,
    pub free_bytes: u64,
    pub reserve_bytes: u64,
}

impl Shortfall {
    pub fn message(&self) -> String {
        format!(
            "the job's artifacts need up to {} bytes ({}); the disk under the artifacts directory has {} bytes free ({}), of which {} bytes ({}) are kept in reserve (--min-free-mib); free some space (delete finished jobs) or ask for fewer artifacts",
            self.needed_bytes,
            mib(self.needed_bytes),
            self.free_bytes,
            mib(self.free_bytes),
            self.reserve_bytes,
            mib(self.reserve_bytes)
        )
    }
}

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
}

/// Why a job cannot be admitted on this disk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refused {
    /// Its artifacts would not fit (507 `storage_full`).
    Short(Shortfall),
    /// It writes artifacts and the artifacts directory cannot be written
    /// (503 `storage_unavailable`).
    Unwritable(Storage),
}

/// The disk's component of /health.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, ToSchema)]
pub struct Component {
    /// `ok`; `degraded`: free space below the reserve (the instance still
    /// serves); `unhealthy`: a directory cannot be written or its disk is
    /// full (jobs that write cannot run).
    #[schema(schema_with = component_status)]
    pub status: &'static str,
    /// The fewest free bytes on the disks of the artifacts and data
    /// directories; null when they could not be probed.
    #[schema(minimum = 0)]
    pub free_bytes: Option<u64>,
    /// The reserve admission keeps free (`--min-free-mib`).
    #[schema(minimum = 0)]
    pub reserve_bytes: u64,
    /// What is wrong, when not `ok`.
    pub problem: Option<String>,
}

fn component_status() -> utoipa::openapi::schema::Object {
    crate::job::schema::string_enum(
        &["ok", "degraded", "unhealthy"],
        None,
        "`degraded` below the reserve, `unhealthy` when a directory cannot be written or its disk is full",
    )
}

impl Component {
    /// The disk as one of /health's component checks.
    pub fn check(&self) -> crate::service::health::Check {
        use crate::service::health::{Check, Level};
        let level = match self.status {
            "unhealthy" => Level::Unhealthy,
            "degraded" => Level::Degraded,
            _ => Level::Ok,
        };
        Check {
            component: "disk",
            level,
            problem: self.problem.clone(),
        }
    }
}

impl Disk {
    /// The disk under `artifacts`, with no reserve and no data directory
    /// (what tests and the library's callers start from).
    pub fn new(artifacts: impl Into<PathBuf>) -> Disk {
        Disk {
            artifacts: artifacts.into(),
            data: None,
            reserve: 0,
        }
    }

    /// Also watch the embedded store's data directory.
    pub fn with_data(mut self, data: impl Into<PathBuf>) -> Disk {
        self.data = Some(data.into());
        self
    }

    /// Keep `bytes` free under the artifacts directory.
    pub fn with_reserve(mut self, bytes: u64) -> Disk {
        self.reserve = bytes;
        self
    }

    pub fn reserve(&self) -> u64 {
        self.reserve
    }

    /// The watched directories by name: `artifacts`, then `data`.
    fn dirs(&self) -> impl Iterator<Item = (&'static str, &Path)> {
        std::iter::once(("artifacts", self.artifacts.as_path()))
            .chain(self.data.as_deref().map(|d| ("data", d)))
    }

    /// Whether a job whose artifacts take up to `needed` bytes may be
    /// admitted: a job that writes nothing always may; one that writes needs
    /// a writable artifacts directory and `needed` bytes free beyond the
    /// reserve. A disk that cannot be probed refuses nothing (the write
    /// itself then says what is wrong).
    pub fn admit(&self, needed: f64) -> Result<(), Refused> {
        // an estimate is finite and at least 0 (admission checked it)
        let needed = needed.max(0.0).ceil() as u64;
        if needed == 0 {
            return Ok(());
        }
        let Ok(space) = probe(&self.artifacts) else {
            return Ok(());
        };
        if let Some(why) = space.unwritable {
            return Err(Refused::Unwritable(why));
        }
        if needed > space.free.saturating_sub(self.reserve) {
            return Err(Refused::Short(Shortfall {
                needed_bytes: needed,
                free_bytes: space.free,
                reserve_bytes: self.reserve,
            }));
        }
        Ok(())
    }

    /// The free bytes under the artifacts directory, if it can be probed.
    pub fn free_bytes(&self) -> Option<u64> {
        probe(&self.artifacts).ok().map(|s| s.free)
    }

    /// The disk's component of /health, probed now. Directories are named by
    /// their role, never by their path (/health needs no token).
    pub fn component(&self) -> Component {
        let mut free: Option<u64> = None;
        let (mut worst, mut problem) = (0, None);
        let mut note = |level: u8, what: String| {
            if level > worst {
                worst = level;
                problem = Some(what);
            }
        };
        for (name, dir) in self.dirs() {
            match probe(dir) {
                Err(e) => note(2, format!("the {name} directory cannot be probed: {e}")),
                Ok(space) => {
                    free = Some(free.map_or(space.free, |f| f.min(space.free)));
                    if let Some(why) = space.unwritable {
                        let reason = match why {
                            Storage::Full => "its disk is full",
                            Storage::Unavailable => "read-only or not permitted",
                        };
                        note(
                            2,
                            format!("the {name} directory cannot be written ({reason})"),
                        );
                    } else if space.free < FULL_BYTES {
                        note(
                            2,
                            format!(
                                "the disk of the {name} directory is full: {} bytes free",
                                space.free
                            ),
                        );
                    } else if space.free < self.reserve {
                        note(
                            1,
                            format!(
                                "the disk of the {name} directory is nearly full: {} free, below the reserve of {} (--min-free-mib)",
                                mib(space.free),
                                mib(self.reserve)
                            ),
                        );
                    }
                }
            }
        }
        Component {
            status: ["ok", "degraded", "unhealthy"][worst as usize],
            free_bytes: free,
            reserve_bytes: self.reserve,
            problem,
        }
    }

    /// The Prometheus lines of the disks: `msm_disk_free_bytes` by
    /// directory, and `msm_disk_reserve_bytes`.
    pub fn metrics(&self) -> String {
        let mut out = String::from(
            "# HELP msm_disk_free_bytes Bytes free on the disk of a directory the service writes to.\n# TYPE msm_disk_free_bytes gauge\n",
        );
        for (name, dir) in self.dirs() {
            if let Ok(space) = probe(dir) {
                out.push_str(&format!(
                    "msm_disk_free_bytes{{dir=\"{name}\"}} {}\n",
                    space.free
                ));
            }
        }
        out.push_str(
            "# HELP msm_disk_reserve_bytes Bytes admission keeps free under the artifacts directory (--min-free-mib).\n# TYPE msm_disk_reserve_bytes gauge\n",
        );
        out.push_str(&format!("msm_disk_reserve_bytes {}\n", self.reserve));
        out
    }
}

/// The disk of `dir`, or of its nearest existing ancestor when it does not
/// exist yet (the artifacts directory is made by the first job that writes).
pub fn probe(dir: &Path) -> io::Result<Space> {
    let mut at = dir;
    while !at.exists() {
        match at.parent() {
            Some(p) if !p.as_os_str().is_empty() => at = p,
            _ => {
                at = Path::new(".");
                break;
            }
        }
    }
    sys::probe(at)
}

/// statvfs(3) and access(2) through `libc` (already a dependency): two calls,
/// for which the tree has no safe wrapper (nix, rustix, fs4 are not in it).
#[cfg(unix)]
mod sys {
    use std::ffi::CString;
    use std::io;
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;

    use super::Space;
    use crate::error::Storage;

    pub fn probe(dir: &Path) -> io::Result<Space> {
        let path = CString::new(dir.as_os_str().as_bytes())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL in the path"))?;
        let mut st = std::mem::MaybeUninit::<libc::statvfs>::zeroed();
        // SAFETY: `path` is NUL-terminated and outlives the call; `st` is a
        // buffer of the type statvfs fills, read only when it succeeded.
        if unsafe { libc::statvfs(path.as_ptr(), st.as_mut_ptr()) } != 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: statvfs returned 0, so it filled `st`.
        let st = unsafe { st.assume_init() };
        // the field types differ between platforms (u32 or u64)
        #[allow(clippy::unnecessary_cast)]
        let free = (st.f_bavail as u64).saturating_mul(st.f_frsize as u64);
        // access(2) answers for this process (root writes where the mode
        // bits say no, never on a read-only file system)
        // SAFETY: `path` is NUL-terminated and outlives the call.
        let unwritable = if unsafe { libc::access(path.as_ptr(), libc::W_OK) } == 0 {
            None
        } else {
            Some(Storage::of(&io::Error::last_os_error()).unwrap_or(Storage::Unavailable))
        };
        Ok(Space { free, unwritable })
    }
}

#[cfg(not(unix))]
mod sys {
    use std::io;
    use std::path::Path;

    use super::Space;

    pub fn probe(_dir: &Path) -> io::Result<Space> {
        Err(io::Error::new(
            io::ErrorKind::Unsupported,
            "free space is probed on Unix only",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("msm-disk-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_missing_directory_is_probed_on_its_nearest_ancestor() {
        let d = scratch("missing");
        let here = probe(&d).unwrap();
        let below = probe(&d.join("not/yet/made")).unwrap();
        assert_eq!(below.unwritable, None);
        // the same disk: the same free space, give or take other writers
        assert!(below.free.abs_diff(here.free) < 64 << 20);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn admission_keeps_the_reserve_free() {
        let d = scratch("admit");
        let free = probe(&d).unwrap().free;
        assert!(free > 16 << 20, "the test needs some free space");
        // no reserve: what is free fits, more does not
        let disk = Disk::new(&d);
        assert_eq!(disk.admit(1.0), Ok(()));
        let Err(Refused::Short(s)) = disk.admit(free as f64 * 2.0) else {
            panic!("twice the free space was admitted")
        };
        assert_eq!((s.needed_bytes, s.reserve_bytes), (2 * free, 0));
        assert!(s.free_bytes >= free / 2 && s.free_bytes <= 2 * free);
        let m = s.message();
        assert!(
            m.contains(&s.needed_bytes.to_string()) && m.contains("--min-free-mib"),
            "{m}"
        );
        // a reserve of all the free space: any artifact is too many, and a
        // job without artifacts is still admitted
        let disk = Disk::new(&d).with_reserve(free * 4);
        assert!(matches!(disk.admit(1.0), Err(Refused::Short(_))));
        assert_eq!(disk.admit(0.0), Ok(()));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn health_is_degraded_below_the_reserve_and_ok_above() {
        let d = scratch("health");
        let ok = Disk::new(&d).with_data(&d).component();
        assert_eq!((ok.status, ok.problem.as_deref()), ("ok", None), "{ok:?}");
        assert!(ok.free_bytes.unwrap() > FULL_BYTES);
        let low = Disk::new(&d).with_reserve(u64::MAX).component();
        assert_eq!(low.status, "degraded", "{low:?}");
        let problem = low.problem.unwrap();
        assert!(
            problem.contains("nearly full") && problem.contains("artifacts"),
            "{problem}"
        );
        // no path in what /health says
        assert!(!problem.contains(d.to_str().unwrap()), "{problem}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn metrics_give_the_free_bytes_of_each_directory() {
        let d = scratch("metrics");
        let text = Disk::new(&d).with_data(&d).with_reserve(7).metrics();
        assert!(
            text.contains("msm_disk_free_bytes{dir=\"artifacts\"} "),
            "{text}"
        );
        assert!(
            text.contains("msm_disk_free_bytes{dir=\"data\"} "),
            "{text}"
        );
        assert!(text.contains("msm_disk_reserve_bytes 7\n"), "{text}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
