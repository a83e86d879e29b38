//! The library's rooms and what each may depend on, read from the sources:
//! for every folder (or top-level file) of `src/`, the `crate::` modules its
//! code names; and the physics core names no async runtime and no HTTP.
//! Test code (`#[cfg(test)]` modules, `tests.rs`, `tests/`) is left out: a
//! test may build its case with whatever helps. ARCHITECTURE.md states the
//! same rules in words.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Each room of `src/` and the other rooms its code may name (`crate::x`).
const RULES: &[(&str, &[&str])] = &[
    ("error", &[]),
    ("geometry", &["error"]),
    ("control", &["error"]),
    ("network", &["control", "error", "geometry"]),
    ("theory", &["control", "error", "geometry", "network"]),
    (
        "solve",
        &["control", "error", "geometry", "network", "theory"],
    ),
    (
        "artifacts",
        &["control", "error", "geometry", "network", "plot"],
    ),
    (
        "scenes",
        &[
            "artifacts",
            "control",
            "error",
            "geometry",
            "network",
            "solve",
            "theory",
        ],
    ),
    (
        "job",
        &[
            "artifacts",
            "control",
            "error",
            "geometry",
            "network",
            "scenes",
            "solve",
            "theory",
        ],
    ),
    (
        "pipeline",
        &[
            "artifacts",
            "control",
            "error",
            "geometry",
            "job",
            "network",
            "scenes",
            "solve",
            "theory",
        ],
    ),
    ("plot", &[]),
    (
        "client",
        &["client", "control", "error", "job", "pipeline", "scenes"],
    ),
    (
        "service",
        &[
            "artifacts",
            "control",
            "error",
            "geometry",
            "job",
            "network",
            "pipeline",
            "scenes",
            "service",
            "solve",
        ],
    ),
    (
        "http",
        &[
            "artifacts",
            "control",
            "error",
            "geometry",
            "http",
            "job",
            "network",
            "pipeline",
            "scenes",
            "plot",
            "service",
        ],
    ),
    ("testing", &["client"]),
];

/// The rooms that are the physics core: a plain library, no async, no HTTP.
const CORE: &[&str] = &[
    "error",
    "geometry",
    "control",
    "network",
    "theory",
    "solve",
    "artifacts",
    "scenes",
    "job",
    "pipeline",
    "plot",
];

/// Names of the async runtime and HTTP stacks the core must not use.
const SERVICE_CRATES: &[&str] = &[
    "tokio", "axum", "hyper", "tower", "reqwest", "rusqlite", "postgres",
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`, test files left out.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if name != "tests" {
                files(&path, out);
            }
        } else if name.ends_with(".rs") && name != "tests.rs" {
            out.push(path);
        }
    }
}

/// A file's code: comments dropped, and nothing from its first
/// `#[cfg(test)]` on (test modules close the files that have one).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]") {
        Some(at) => &text[..at],
        None => &text[..],
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(at) => &l[..at],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The crate's top-level modules a piece of code names: `crate::x::...`,
/// and each `x` of `crate::{x, y::z}`.
fn crate_modules(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (at, _) in code.match_indices("crate::") {
        let rest = &code[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 0;
            let mut start = true;
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => start = true,
                    c if start && !c.is_whitespace() => {
                        start = false;
                        out.insert(ident(&group[i..]).to_string());
                    }
                    _ => {}
                }
            }
        } else {
            out.insert(ident(rest).to_string());
        }
    }
    out.retain(|m| !m.is_empty() && m != "self");
    out
}

/// The room of a file: its folder under `src/`, or its own name.
fn room(path: &Path) -> String {
    let rel = path.strip_prefix(src()).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

#[test]
fn every_room_names_only_the_rooms_its_rule_allows() {
    let mut all = Vec::new();
    files(&src(), &mut all);
    let mut broken = Vec::new();
    let mut seen = BTreeSet::new();
    for path in &all {
        let room = room(path);
        // the binary's own modules and the crate root are not rooms
        if ["main", "lib", "cli"].contains(&room.as_str()) {
            continue;
        }
        let Some((_, allowed)) = RULES.iter().find(|(r, _)| *r == room) else {
            panic!("{}: the room `{room}` has no rule here", path.display());
        };
        seen.insert(room.clone());
        for m in crate_modules(&code(path)) {
            if m != room && !allowed.contains(&m.as_str()) {
                broken.push(format!("{}: crate::{m}", path.display()));
            }
        }
    }
    assert!(
        broken.is_empty(),
        "names outside its rule:\n{}",
        broken.join("\n")
    );
    // every rule is of a room that exists
    for (r, _) in RULES {
        assert!(seen.contains(*r), "no room `{r}` in src/");
    }
}

#[test]
fn the_physics_core_names_no_async_runtime_and_no_http() {
    let mut all = Vec::new();
    files(&src(), &mut all);
    let mut broken = Vec::new();
    for path in all.iter().filter(|p| CORE.contains(&room(p).as_str())) {
        let code = code(path);
        for name in SERVICE_CRATES {
            for (at, _) in code.match_indices(name) {
                let before = code[..at].chars().next_back();
                let word = ident(&code[at..]);
                // the crate's name as a word, as a path (`tokio::`) or in `use`
                if word == *name
                    && !before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
                    && code[at + name.len()..].starts_with("::")
                {
                    broken.push(format!("{}: {name}", path.display()));
                }
            }
        }
        for keyword in ["async fn", ".await"] {
            if code.contains(keyword) {
                broken.push(format!("{}: {keyword}", path.display()));
            }
        }
    }
    assert!(broken.is_empty(), "the core uses:\n{}", broken.join("\n"));
}

#[test]
fn the_reader_of_imports_sees_paths_and_groups() {
    let got = crate_modules(
        "use crate::job::plan::Plan;\nuse crate::{error::Result, scenes::{a, b}};\nlet x = crate::theory::born::f();",
    );
    let want: BTreeSet<String> = ["error", "job", "scenes", "theory"]
        .map(String::from)
        .into();
    assert_eq!(got, want);
    assert_eq!(room(&src().join("job/spec/scenes.rs")), "job");
    assert_eq!(room(&src().join("geometry.rs")), "geometry");
    assert!(code(&src().join("job/plan.rs")).contains("crate::"));
}

/// The report writer (`msm validate`, docs/validation.md) is the binary's own
/// module (`src/cli/validate.rs`, feature `report`): the library, with any
/// features or none, declares no module for it.
#[test]
fn the_library_has_no_report_writer() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let modules: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';'))
        .collect();
    assert!(!modules.is_empty());
    for m in &modules {
        assert!(
            RULES.iter().any(|(room, _)| room == m),
            "the library's module `{m}` has no rule"
        );
        assert!(
            !["validation", "validate", "report", "cli"].contains(m),
            "{m}"
        );
    }
    assert!(!src().join("validation").exists());
    assert!(src().join("cli/validate.rs").exists());
    let main = std::fs::read_to_string(src().join("main.rs")).unwrap();
    assert!(
        main.contains("mod cli"),
        "the binary declares its own cli modules"
    );
}
