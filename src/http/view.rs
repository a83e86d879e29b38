//! `GET /jobs/{id}/scenes/{n}/view`: a scene's 3D view (the `view` artifact,
//! `crate::artifacts::view`), as the dashboard reads it: tagged with an
//! `ETag` (`304` while the file is the same), gzip-compressed when the client
//! accepts it (the router's compression layer: the view's media type is not
//! one it skips). A scene that kept no view is a `404` saying how to keep it.

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;

use crate::artifacts::format::VIEW_CONTENT_TYPE;
use crate::artifacts::Format;
use crate::http::error::ApiError;
use crate::http::jobs::require_job;
use crate::http::responses::{Binary, ErrorResponse};
use crate::http::AppState;

/// The largest view file served: the byte bound of the view's budget of
/// springs, with room for a modes scene's frames.
const MAX_BYTES: u64 = 256 << 20;

/// The 3D view of scene `n`: the undeformed network (f32 positions, u32
/// spring pairs), its displacement and the scene's fields (spring strain and
/// force, node stress, drying's broken steps, the modes' shapes as frames),
/// in the `view` artifact's binary layout (api/artifacts.md: the magic
/// `MSMVIEW1`, a u32 length, a JSON header naming each array's offset and
/// type and each field's unit and colour-bar ticks, then the arrays). Kept by
/// default for networks of at most 200 000 springs; a bigger one keeps its
/// surface layer when the job asks for `"view"` in its artifacts.
#[utoipa::path(get, path = "/jobs/{id}/scenes/{n}/view", operation_id = "get_scene_view", tag = "jobs",
    params(crate::http::openapi::JobId,
        ("n" = usize, Path, description = "The scene's index in the job's `scenes`"),
        ("If-None-Match" = Option<String>, Header, description = "An `ETag` from an earlier answer")),
    responses(
        (status = 200, description = "The view (gzip-compressed on the way when the client sends \
            `Accept-Encoding: gzip`)",
            headers(("ETag" = String, description = "A weak tag of the view's bytes")),
            content((Binary = "application/vnd.msm.view"))),
        (status = 304, response = crate::http::openapi::NotModified),
        (status = 401, response = crate::http::openapi::Unauthorized),
        (status = 404, description = "No such job, or the scene kept no view (`not_found`; the \
            message says how to keep one: `\"artifacts\": [\"summary\", \"view\"]`)", body = ErrorResponse),
        (status = 408, response = crate::http::openapi::Timeout),
        (status = 500, response = crate::http::openapi::Internal),
        (status = 503, response = crate::http::openapi::StoreUnavailable),
    ))]
pub async fn view(
    State(st): State<AppState>,
    Path((id, n)): Path<(String, String)>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    // a segment that is not a scene index names no scene: 404, as an index
    // past the job's scenes
    let n: usize = n.parse().map_err(|_| {
        ApiError::NotFound(format!(
            "no scene {n:?}: a scene is named by its index in `scenes`"
        ))
    })?;
    let plain = !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_".contains(c));
    if !plain {
        return Err(ApiError::NotFound(format!("no job with id {id}")));
    }
    require_job(&st, &id).await?;
    let path = st.artifacts.join(&id).join(Format::View.file_name(n));
    let size = match tokio::fs::metadata(&path).await {
        Ok(m) if m.is_file() => m.len(),
        _ => return Err(no_view(&id, n)),
    };
    if size > MAX_BYTES {
        return Err(ApiError::Internal(format!(
            "the view of scene {n} of job {id} has {size} bytes, over {MAX_BYTES}"
        )));
    }
    let bytes = match tokio::fs::read(&path).await {
        Ok(b) => b,
        // deleted with its job in between
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(no_view(&id, n)),
        Err(e) => return Err(ApiError::Internal(format!("reading the view: {e}"))),
    };
    Ok(crate::http::cache::tagged(
        &headers,
        bytes,
        VIEW_CONTENT_TYPE,
    ))
}

/// The 404 of a scene without a kept view, and how to keep one.
fn no_view(id: &str, n: usize) -> ApiError {
    ApiError::NotFound(format!(
        "scene {n} of job {id} kept no 3D view (it does not exist, has not finished, solves no \
         network state, or its job asked for other artifacts): run the job again with \"view\" \
         in its artifacts, e.g. \"artifacts\": [\"summary\", \"view\"]"
    ))
}
