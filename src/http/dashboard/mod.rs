//! The dashboard in the browser, served by the binary (no front-end build, no
//! CDN): `pages.rs` the HTML shells, the examples and the assets
//! (`assets/app.js`, vanilla JS with EventSource; `assets/style.css`;
//! `assets/view.js`, the 3D view of a scene's `view` artifact, an ES module
//! on three.js vendored in `assets/vendor/three/`);
//! `results.rs` a job's results as an HTML fragment; `plots.rs` each scene's
//! SVG plot. The shells hold no data and are open to anyone; what fills them
//! comes from the API and the fragment, behind the token like every endpoint.

pub mod pages;
pub mod plots;
pub mod results;

use axum::routing::get;
use axum::Router;

use crate::http::AppState;

/// The dashboard's routes (not part of the OpenAPI document: pages for
/// people, not an API).
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(pages::jobs))
        .route("/ui/jobs/{id}", get(pages::job))
        .route("/ui/sweeps/{id}", get(pages::sweep))
        .route("/ui/submit", get(pages::submit))
        .route("/ui/examples.json", get(pages::examples))
        .route("/ui/assets/{name}", get(pages::asset))
        .route("/ui/fragments/jobs/{id}", get(results::fragment))
}

/// Whether `path` is a shell, an asset or the examples: no job data, so no
/// token (a browser cannot send one when it navigates).
pub fn is_open(path: &str) -> bool {
    let one_segment = |prefix: &str| {
        path.strip_prefix(prefix)
            .is_some_and(|rest| !rest.is_empty() && !rest.contains('/'))
    };
    matches!(path, "/" | "/ui/submit" | "/ui/examples.json")
        || one_segment("/ui/jobs/")
        || one_segment("/ui/sweeps/")
        || one_segment("/ui/assets/")
}
