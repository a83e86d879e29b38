//! The dashboard's pages: shells that hold no data (the script fills them
//! from the API with the visitor's token), so they are served to anyone; the
//! shipped examples the submit form starts from.

use axum::extract::Path;
use axum::http::header;
use axum::response::{Html, IntoResponse, Response};
use maud::{html, Markup, DOCTYPE};

use crate::service::store::Status;

/// The job examples shipped in `api/examples/`, built into the binary.
pub const EXAMPLES: &[(&str, &str)] = &[
    (
        "cantilever.json",
        include_str!("../../../api/examples/cantilever.json"),
    ),
    (
        "bar-s18.json",
        include_str!("../../../api/examples/bar-s18.json"),
    ),
    (
        "uniaxial-s18.json",
        include_str!("../../../api/examples/uniaxial-s18.json"),
    ),
    (
        "uniaxial-s18-corrected.json",
        include_str!("../../../api/examples/uniaxial-s18-corrected.json"),
    ),
    (
        "bar-s14-corner.json",
        include_str!("../../../api/examples/bar-s14-corner.json"),
    ),
    (
        "point-force.json",
        include_str!("../../../api/examples/point-force.json"),
    ),
    (
        "kirkwood.json",
        include_str!("../../../api/examples/kirkwood.json"),
    ),
    (
        "drying-cubic.json",
        include_str!("../../../api/examples/drying-cubic.json"),
    ),
    (
        "drying-random.json",
        include_str!("../../../api/examples/drying-random.json"),
    ),
    (
        "cantilever-random.json",
        include_str!("../../../api/examples/cantilever-random.json"),
    ),
    (
        "cantilever-accuracy.json",
        include_str!("../../../api/examples/cantilever-accuracy.json"),
    ),
    (
        "modes.json",
        include_str!("../../../api/examples/modes.json"),
    ),
    (
        "dynamic.json",
        include_str!("../../../api/examples/dynamic.json"),
    ),
    (
        "random-set-a.json",
        include_str!("../../../api/examples/random-set-a.json"),
    ),
    (
        "uniaxial-random-set-b.json",
        include_str!("../../../api/examples/uniaxial-random-set-b.json"),
    ),
    (
        "uniaxial-random-ensemble.json",
        include_str!("../../../api/examples/uniaxial-random-ensemble.json"),
    ),
    (
        "sphere-random.json",
        include_str!("../../../api/examples/sphere-random.json"),
    ),
    (
        "homogenize-random.json",
        include_str!("../../../api/examples/homogenize-random.json"),
    ),
    (
        "triangular.json",
        include_str!("../../../api/examples/triangular.json"),
    ),
    (
        "sheet-kirkwood.json",
        include_str!("../../../api/examples/sheet-kirkwood.json"),
    ),
    (
        "strip-random-2d.json",
        include_str!("../../../api/examples/strip-random-2d.json"),
    ),
    (
        "load-bracket.json",
        include_str!("../../../api/examples/load-bracket.json"),
    ),
    // its shape names a local file: the form asks for the file, uploads it
    // and names it as `shape.input`
    (
        "load-l-bracket.json",
        include_str!("../../../api/examples/load-l-bracket.json"),
    ),
    // a network given inline (the given-file-*.json examples name a network
    // file, which msm run reads and the service does not take: not offered)
    (
        "given-inline.json",
        include_str!("../../../api/examples/given-inline.json"),
    ),
    // a tet mesh inline, calibrated per edge by Van Gelder's formula
    (
        "given-van-gelder.json",
        include_str!("../../../api/examples/given-van-gelder.json"),
    ),
    (
        "sweeps/e-against-s.json",
        include_str!("../../../api/examples/sweeps/e-against-s.json"),
    ),
];

/// `GET /ui/examples.json`: `[{name, kind: job|sweep, body}]`, the
/// `$schema` key left out.
pub async fn examples() -> Response {
    let list: Vec<serde_json::Value> = EXAMPLES
        .iter()
        .filter_map(|(name, text)| {
            let mut body: serde_json::Value = serde_json::from_str(text).ok()?;
            body.as_object_mut()?.shift_remove("$schema");
            let kind = if body.get("template").is_some() {
                "sweep"
            } else {
                "job"
            };
            Some(serde_json::json!({"name": name, "kind": kind, "body": body}))
        })
        .collect();
    (
        [(header::CACHE_CONTROL, crate::http::cache::REVALIDATE)],
        axum::Json(list),
    )
        .into_response()
}

/// The pages' content security policy: nothing from elsewhere, no inline
/// script, no framing, forms posted nowhere else.
const CSP: &str =
    "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; script-src 'self'; \
object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// Whether `id` can be a job's or sweep's id (the characters the service's
/// ids and the artifact paths use): the shells echo nothing else, so a
/// crafted path cannot make the page's script call another endpoint.
fn plain_id(id: &str) -> bool {
    (1..=64).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

fn no_such(what: &str, id: &str) -> Response {
    crate::http::error::ApiError::NotFound(format!("no {what} with id {id}")).into_response()
}

fn layout(title: &str, page: &str, id: Option<&str>, main: Markup) -> Response {
    let doc = html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                meta name="viewport" content="width=device-width, initial-scale=1";
                title { (title) " · msm" }
                link rel="stylesheet" href={ "/ui/assets/style.css?v=" (version(STYLE)) };
                script src={ "/ui/assets/app.js?v=" (version(SCRIPT)) } defer {}
            }
            body data-page=(page) data-id=[id] {
                a.skip href="#main" { "Skip to content" }
                header.top {
                    a.brand href="/" { "msm" }
                    nav aria-label="Main" {
                        a href="/" { "Jobs" }
                        a href="/ui/submit" { "Submit a job" }
                        a href="/openapi.json" { "API" }
                    }
                    form #token-form hidden {
                        label for="token" { "This server needs its token" }
                        input #token type="password" autocomplete="current-password" required;
                        button type="submit" { "Use token" }
                    }
                }
                main #main tabindex="-1" { (main) }
            }
        }
    };
    (
        [
            (header::CACHE_CONTROL, "no-cache"),
            (header::CONTENT_SECURITY_POLICY, CSP),
        ],
        Html(doc.into_string()),
    )
        .into_response()
}

/// `GET /`: the job list.
pub async fn jobs() -> Response {
    let statuses = [
        Status::Queued,
        Status::Running,
        Status::Succeeded,
        Status::Failed,
        Status::Canceled,
    ];
    layout(
        "Jobs",
        "jobs",
        None,
        html! {
            h1 { "Jobs" }
            form #filters role="search" {
                fieldset {
                    legend { "Status" }
                    @for s in statuses {
                        label.check {
                            input type="checkbox" name="status" value=(s.as_str()) checked;
                            " " (s.as_str())
                        }
                    }
                }
                label for="name-prefix" { "Name starts with" }
                input #name-prefix type="search" name="name_prefix";
            }
            p #list-status role="status" aria-live="polite" { "Loading…" }
            table #jobs {
                caption.visually-hidden { "Jobs, newest first" }
                thead { tr {
                    th scope="col" { "Name" }
                    th scope="col" { "Status" }
                    th scope="col" { "Age" }
                    th scope="col" { "Progress" }
                    th scope="col" { "Duration" }
                } }
                tbody {}
            }
            form #open-sweep {
                label for="sweep-id" { "Open a sweep by id" }
                input #sweep-id type="text" required;
                button type="submit" { "Open" }
            }
        },
    )
}

/// `GET /ui/jobs/{id}`: one job, live.
pub async fn job(Path(id): Path<String>) -> Response {
    if !plain_id(&id) {
        return no_such("job", &id);
    }
    layout(
        "Job",
        "job",
        Some(&id),
        html! {
            h1 #title { "Job " code { (id) } }
            dl #facts.facts {}
            section.live aria-label="Progress" {
                p {
                    label for="overall" { "Overall" }
                    " "
                    progress #overall max="1" value="0" {}
                    " " span #overall-text { "0 %" }
                }
                p #stage-line hidden { "Stage: " strong #stage { "–" } " " span #eta {} }
                table #stages hidden {
                    caption { "Stages" }
                    thead { tr { th scope="col" { "stage" } th scope="col" { "time" } th scope="col" { "done" } } }
                    tbody {}
                }
            }
            p.actions {
                button #cancel type="button" { "Cancel job" }
                " "
                button #delete type="button" { "Delete job" }
            }
            p #message role="status" aria-live="polite" {}
            section #view3d aria-label="3D view" hidden {}
            div #results {}
            script type="module" src={ "/ui/assets/view.js?v=" (version(VIEW)) } {}
        },
    )
}

/// `GET /ui/sweeps/{id}`: a sweep's table and plot.
pub async fn sweep(Path(id): Path<String>) -> Response {
    if !plain_id(&id) {
        return no_such("sweep", &id);
    }
    layout(
        "Sweep",
        "sweep",
        Some(&id),
        html! {
            h1 #title { "Sweep " code { (id) } }
            p #sweep-status role="status" aria-live="polite" { "Loading…" }
            form #plot-form {
                label for="plot-y" { "Plot" }
                select #plot-y {}
                label for="plot-x" { "against" }
                select #plot-x {}
            }
            figure #sweep-plot.plot {}
            p.actions { button #cancel type="button" { "Cancel sweep" } " " a #csv href={ "/sweeps/" (id) "/table.csv" } data-download="table.csv" { "Download the table (CSV)" } }
            table #sweep-table { caption { "Children" } thead {} tbody {} }
        },
    )
}

/// `GET /ui/submit`: the form, from an example.
pub async fn submit() -> Response {
    layout(
        "Submit a job",
        "submit",
        None,
        html! {
            h1 { "Submit a job" }
            form #job-form novalidate {
                p {
                    label for="example" { "Start from an example" }
                    " "
                    select #example {}
                }
                p {
                    label for="mesh-file" { "Or your own object: a mesh file (STL, OBJ, PLY, glTF), uploaded and named as " code { "shape.input" } }
                    " "
                    input #mesh-file type="file" accept=".stl,.obj,.ply,.gltf,.glb,model/*,application/octet-stream" {}
                    " "
                    span #mesh-status role="status" {}
                }
                div #form-error.error-box role="alert" tabindex="-1" hidden {}
                fieldset #fields { legend { "Fields" } }
                details #json-details {
                    summary { "Edit as JSON (every field the format has)" }
                    label for="json" { "The job as JSON" }
                    textarea #json rows="18" spellcheck="false" {}
                    div #json-error.field-error role="alert" {}
                }
                p { button #submit type="submit" { "Submit" } }
            }
        },
    )
}

const SCRIPT: &str = include_str!("assets/app.js");
const STYLE: &str = include_str!("assets/style.css");
/// The 3D view (an ES module) and three.js, vendored (`assets/vendor/three/`,
/// its README gives the version and how to update it).
const VIEW: &str = include_str!("assets/view.js");
const THREE: &[u8] = include_bytes!("assets/vendor/three/three.module.min.js");

/// An asset's version for its URL (`?v=`): a digest of its text, so that a
/// browser keeps it for an hour yet fetches a new build's at once.
fn version(asset: &str) -> String {
    crate::http::cache::etag(asset.as_bytes())
        .chars()
        .filter(char::is_ascii_hexdigit)
        .take(12)
        .collect()
}

/// The dashboard's scripts (its own, the 3D view's, three.js) and style.
pub async fn asset(Path(name): Path<String>) -> Response {
    let (body, ctype): (&[u8], _) = match name.as_str() {
        "app.js" => (SCRIPT.as_bytes(), "text/javascript; charset=utf-8"),
        "style.css" => (STYLE.as_bytes(), "text/css; charset=utf-8"),
        "view.js" => (VIEW.as_bytes(), "text/javascript; charset=utf-8"),
        "three.module.min.js" => (THREE, "text/javascript; charset=utf-8"),
        _ => {
            return crate::http::error::ApiError::NotFound(format!("no asset {name}"))
                .into_response()
        }
    };
    (
        [
            (header::CONTENT_TYPE, ctype),
            (header::CACHE_CONTROL, crate::http::cache::ASSET),
        ],
        body,
    )
        .into_response()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_example_is_offered() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/api/examples");
        let mut on_disk: Vec<String> = Vec::new();
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            // meshes/ and networks/ hold the files examples name, not jobs
            if p.is_dir() && e.file_name() != "meshes" && e.file_name() != "networks" {
                for f in std::fs::read_dir(&p).unwrap().flatten() {
                    on_disk.push(format!(
                        "{}/{}",
                        e.file_name().to_string_lossy(),
                        f.file_name().to_string_lossy()
                    ));
                }
            } else if p.extension().is_some_and(|x| x == "json") {
                // a given network's file is for msm run only
                let text = std::fs::read_to_string(&p).unwrap();
                let job: serde_json::Value = serde_json::from_str(&text).unwrap();
                if job["network"]["file"].is_string() {
                    continue;
                }
                on_disk.push(e.file_name().to_string_lossy().into_owned());
            }
        }
        on_disk.sort();
        let mut offered: Vec<String> = EXAMPLES.iter().map(|(n, _)| n.to_string()).collect();
        offered.sort();
        assert_eq!(offered, on_disk);
    }
}
