//! The `msm` binary's own modules (not the library's: `src/main.rs` declares
//! them): progress display, `msm submit` and the report writer (`msm
//! validate`, feature `report`).

pub mod progress;
#[cfg(feature = "client")]
pub mod submit;
#[cfg(feature = "report")]
pub mod validate;

use std::io::Read;

/// A job's text from a file, or from standard input for `-`.
pub fn read_job(path: &str) -> std::io::Result<String> {
    if path == "-" {
        let mut s = String::new();
        std::io::stdin().read_to_string(&mut s)?;
        Ok(s)
    } else {
        std::fs::read_to_string(path)
    }
}
