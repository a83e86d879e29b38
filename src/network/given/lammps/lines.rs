//! A LAMMPS data file's lines, numbered, each bounded in length.

use std::io::BufRead;

use crate::error::{Error, Result};

/// The longest line read (bytes): LAMMPS's own lines are short; a longer
/// one is refused rather than buffered.
pub(super) const MAX_LINE: u64 = 1 << 16;

/// The lines of the file, numbered from 1, each at most [`MAX_LINE`] bytes.
pub(super) struct Lines<R> {
    pub(super) r: R,
    pub(super) number: u64,
    pub(super) buf: Vec<u8>,
}

impl<R: BufRead> Lines<R> {
    /// The next line (its number, its text without its end), or `None` at
    /// the end of the file.
    pub(super) fn next(&mut self, field: &str) -> Result<Option<(u64, &str)>> {
        self.buf.clear();
        let got = std::io::Read::take(self.r.by_ref(), MAX_LINE + 1)
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| {
                Error::invalid(
                    field,
                    format!(
                        "cannot read the LAMMPS data file after line {}: {e}",
                        self.number
                    ),
                )
            })?;
        if got == 0 {
            return Ok(None);
        }
        self.number += 1;
        if self.buf.len() as u64 > MAX_LINE {
            return Err(Error::invalid(
                field,
                format!(
                    "line {} of the LAMMPS data file is longer than {MAX_LINE} bytes",
                    self.number
                ),
            ));
        }
        while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
            self.buf.pop();
        }
        let n = self.number;
        std::str::from_utf8(&self.buf)
            .map(|l| Some((n, l)))
            .map_err(|_| {
                Error::invalid(
                    field,
                    format!(
                        "line {} of the LAMMPS data file is not text (UTF-8)",
                        self.number
                    ),
                )
            })
    }
}
