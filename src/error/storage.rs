//! Which failures are the disk's: a write refused for lack of space
//! (`storage_full`: ENOSPC, EDQUOT, SQLite's SQLITE_FULL) or by a directory
//! that cannot be written (`storage_unavailable`: EROFS, EACCES, EPERM,
//! SQLite's SQLITE_READONLY). A job that meets one ends with that code instead
//! of `failed`, whatever stage it was in, so a client can tell "free some space"
//! from "the job is wrong".

use std::io;

/// How the disk refused a write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// No space left: on the device (ENOSPC) or in the quota (EDQUOT).
    Full,
    /// The directory cannot be written: a read-only file system (EROFS) or
    /// no permission (EACCES, EPERM).
    Unavailable,
}

impl Storage {
    /// The error code a job or a refused request reports.
    pub fn code(self) -> &'static str {
        match self {
            Storage::Full => "storage_full",
            Storage::Unavailable => "storage_unavailable",
        }
    }

    /// The disk's part in an I/O error, if it is the disk's. The kinds are
    /// std's portable names for the errnos above (`StorageFull` is ENOSPC,
    /// `QuotaExceeded` EDQUOT, `ReadOnlyFilesystem` EROFS, `PermissionDenied`
    /// EACCES and EPERM). An error wrapped in another (`io::Error::other` of a
    /// zip or other writer's error holding an `io::Error`) is looked into.
    pub fn of(e: &io::Error) -> Option<Storage> {
        match e.kind() {
            io::ErrorKind::StorageFull | io::ErrorKind::QuotaExceeded => Some(Storage::Full),
            io::ErrorKind::ReadOnlyFilesystem | io::ErrorKind::PermissionDenied => {
                Some(Storage::Unavailable)
            }
            _ => {
                let mut inner = e.get_ref().map(|i| i as &(dyn std::error::Error + 'static));
                while let Some(i) = inner {
                    if let Some(io) = i.downcast_ref::<io::Error>() {
                        return Storage::of(io);
                    }
                    inner = i.source();
                }
                None
            }
        }
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn errno(n: i32) -> io::Error {
        io::Error::from_raw_os_error(n)
    }

    #[test]
    fn no_space_and_a_full_quota_are_storage_full() {
        assert_eq!(Storage::of(&errno(libc::ENOSPC)), Some(Storage::Full));
        assert_eq!(Storage::of(&errno(libc::EDQUOT)), Some(Storage::Full));
        assert_eq!(Storage::Full.code(), "storage_full");
    }

    #[test]
    fn a_read_only_or_forbidden_directory_is_storage_unavailable() {
        for n in [libc::EROFS, libc::EACCES, libc::EPERM] {
            assert_eq!(Storage::of(&errno(n)), Some(Storage::Unavailable), "{n}");
        }
        assert_eq!(Storage::Unavailable.code(), "storage_unavailable");
    }

    #[test]
    fn other_errors_are_not_the_disks() {
        for n in [libc::EIO, libc::ENOENT, libc::EINVAL, libc::EBADF] {
            assert_eq!(Storage::of(&errno(n)), None, "{n}");
        }
        assert_eq!(Storage::of(&io::Error::other("stopped")), None);
    }

    #[test]
    fn a_wrapped_errno_keeps_its_meaning() {
        // what create() makes of create_dir_all's error: the kind kept
        let e = errno(libc::EROFS);
        let named = io::Error::new(e.kind(), format!("cannot create the directory: {e}"));
        assert_eq!(Storage::of(&named), Some(Storage::Unavailable));
        // what npz makes of a zip error: the io::Error inside another
        let zipped = io::Error::other(zip::result::ZipError::Io(errno(libc::ENOSPC)));
        assert_eq!(Storage::of(&zipped), Some(Storage::Full));
        let plain = io::Error::other(errno(libc::EDQUOT));
        assert_eq!(Storage::of(&plain), Some(Storage::Full));
    }
}
