//! A scene's small files, written by default (format `summary`): the profile
//! as CSV (`scene-N-profile.csv`) and the scene's own further files (drying:
//! `scene-N-top.svg`, `scene-N-broken.csv`). Their size does not grow with
//! the network's volume.

use std::borrow::Cow;
use std::io::Write;

use super::Fields;

/// The summary files of scene `index`: (name, contents).
pub fn files(index: usize, f: &Fields) -> Vec<(String, Cow<'_, str>)> {
    let mut out = Vec::new();
    if let Some((header, rows)) = &f.profile {
        let mut text = header.join(",");
        text.push('\n');
        for r in rows {
            let cells: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        }
        out.push((format!("scene-{index}-profile.csv"), Cow::Owned(text)));
    }
    for (suffix, contents) in &f.files {
        out.push((
            format!("scene-{index}-{suffix}"),
            Cow::Borrowed(contents.as_str()),
        ));
    }
    out
}

pub fn write(mut w: impl Write, contents: &str) -> std::io::Result<()> {
    w.write_all(contents.as_bytes())?;
    w.flush()
}
