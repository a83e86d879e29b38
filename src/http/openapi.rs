//! The service's OpenAPI 3.1 document, generated from the code: the operations
//! from the handlers' `#[utoipa::path]` annotations, registered together with
//! their routes (`utoipa_axum::routes!`, so no route is left out of the
//! document), the bodies from `responses.rs`, the job from its types
//! (`crate::job::schema`, with the server's limits as maxima). `msm openapi`
//! prints it; the server serves it at `/openapi.json` and `/openapi.yaml`.

use std::sync::Arc;

use axum::http::header;
use axum::response::IntoResponse;
use axum::Extension;
use serde_json::Value;
use utoipa::openapi::security::{ApiKey, ApiKeyValue, HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::openapi::{RefOr, Response, ResponseBuilder};
use utoipa::{Modify, OpenApi, ToResponse};
use utoipa_axum::router::OpenApiRouter;

use crate::http::responses::ErrorResponse;
use crate::http::AppState;
use crate::job::Limits;

/// The document's text, rendered once when the router is built (it reaches
/// the two handlers as an `Extension`).
#[derive(Debug, Clone)]
pub struct Documents {
    pub json: String,
    pub yaml: String,
}

impl Documents {
    pub fn render(doc: &Value) -> Documents {
        Documents {
            json: to_json(doc),
            yaml: to_yaml(doc),
        }
    }
}

/// Pretty JSON with a final newline (the committed `api/openapi.json`).
pub fn to_json(doc: &Value) -> String {
    let mut s = serde_json::to_string_pretty(doc).expect("the document is JSON");
    s.push('\n');
    s
}

/// The same document as YAML.
pub fn to_yaml(doc: &Value) -> String {
    let api: utoipa::openapi::OpenApi =
        serde_json::from_value(doc.clone()).expect("the document is an OpenAPI document");
    api.to_yaml().expect("the document is YAML")
}

const DESCRIPTION: &str = "Physically calibrated mass-spring models as a job service. \
Submit a job (`POST /jobs`, the `Job` schema below; the msm repository's guide \
api/job-format.md explains each field and scene), follow its events over \
server-sent events, read its result. Units: lengths a0, spring \
constants k0, moduli k0/a0 (3D) or k0 (2D). Every error is `{\"error\": {\"code\", \"message\", \
\"field\"?, ...}}`. When the server has a token (`--token` or `MSM_TOKEN`), every endpoint but \
/health, /metrics and this document needs `Authorization: Bearer <token>` (the event stream \
also takes `?token=`); without one, no endpoint needs it, and this document \
states no security requirement. `GET /jobs/{id}`, `GET /jobs` and `GET /sweeps/{id}` carry \
an `ETag`: send it back as `If-None-Match` to get `304` while nothing changed. The \
dashboard's pages (`/`, `/ui/...`) are for browsers and not part of this document.";

#[derive(OpenApi)]
#[openapi(
    info(title = "msm job service", description = DESCRIPTION,
        license(name = "MIT", identifier = "MIT")),
    components(
        schemas(ErrorResponse),
        responses(Unauthorized, NotFound, NotModified, Timeout, StoreUnavailable, Internal)
    ),
    modifiers(&Security),
    security(("bearer" = [])),
    tags(
        (name = "jobs", description = "Submit, follow, read, cancel and delete jobs"),
        (name = "inputs", description = "Upload a mesh once (content-addressed, checked) and name it in many jobs as `shape.input`"),
        (name = "sweeps", description = "A job template with fields varied: child jobs on the same queue, a collected table"),
        (name = "service", description = "Health, metrics and this document")
    )
)]
struct ApiDoc;

/// The bearer token, and its query form for the event stream.
struct Security;

impl Modify for Security {
    fn modify(&self, api: &mut utoipa::openapi::OpenApi) {
        let components = api.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "The server's token (`--token` or `MSM_TOKEN`); not needed when it has none",
                    ))
                    .build(),
            ),
        );
        components.add_security_scheme(
            "query_token",
            SecurityScheme::ApiKey(ApiKey::Query(ApiKeyValue::with_description(
                "token",
                "The bearer token as `?token=`, for EventSource clients that cannot set headers (the event stream only)",
            ))),
        );
    }
}

fn error_response(description: &str) -> RefOr<Response> {
    ResponseBuilder::new()
        .description(description)
        .content(
            "application/json",
            utoipa::openapi::ContentBuilder::new()
                .schema(Some(utoipa::openapi::Ref::from_schema_name(
                    "ErrorResponse",
                )))
                .build(),
        )
        .build()
        .into()
}

/// 401: no valid bearer token.
pub struct Unauthorized;

impl<'r> ToResponse<'r> for Unauthorized {
    fn response() -> (&'r str, RefOr<Response>) {
        let RefOr::T(mut r) = error_response(
            "No valid bearer token (`unauthorized`); only when the server has a token",
        ) else {
            unreachable!()
        };
        r.headers.insert(
            "WWW-Authenticate".into(),
            utoipa::openapi::HeaderBuilder::new()
                .schema(Some(utoipa::openapi::schema::Object::with_type(
                    utoipa::openapi::Type::String,
                )))
                .description(Some("`Bearer realm=\"msm\"`"))
                .build()
                .into(),
        );
        ("Unauthorized", r.into())
    }
}

/// 404: no such job.
pub struct NotFound;

impl<'r> ToResponse<'r> for NotFound {
    fn response() -> (&'r str, RefOr<Response>) {
        ("NotFound", error_response("No such job (`not_found`)"))
    }
}

/// The path parameter of every `/jobs/{id}` operation.
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
#[allow(dead_code)] // read by axum's `Path<String>`; here for the document
pub struct JobId {
    /// The job's id
    id: String,
}

/// 304: the representation the request's `If-None-Match` names is current.
pub struct NotModified;

impl<'r> ToResponse<'r> for NotModified {
    fn response() -> (&'r str, RefOr<Response>) {
        let r = ResponseBuilder::new()
            .description("Not modified: `If-None-Match` names the current `ETag`; no body")
            .header(
                "ETag",
                utoipa::openapi::HeaderBuilder::new()
                    .schema(Some(utoipa::openapi::schema::Object::with_type(
                        utoipa::openapi::Type::String,
                    )))
                    .description(Some("The current tag"))
                    .build(),
            )
            .build();
        ("NotModified", r.into())
    }
}

/// The conditional request header of the polled endpoints.
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Header)]
#[allow(dead_code)] // read from the headers; here for the document
pub struct IfNoneMatch {
    /// `ETag`s this client has (`W/"..."`, comma-separated, or `*`): the
    /// answer is `304` without a body when one is current
    #[param(rename = "If-None-Match")]
    if_none_match: Option<String>,
}

/// 408: the request took longer than the request timeout.
pub struct Timeout;

impl<'r> ToResponse<'r> for Timeout {
    fn response() -> (&'r str, RefOr<Response>) {
        (
            "Timeout",
            error_response(
                "The request took longer than `--request-timeout-seconds` (`request_timeout`)",
            ),
        )
    }
}

/// 503: the job store cannot be reached now.
pub struct StoreUnavailable;

impl<'r> ToResponse<'r> for StoreUnavailable {
    fn response() -> (&'r str, RefOr<Response>) {
        let RefOr::T(mut r) = error_response(
            "The job store cannot be reached now (`store_unavailable`): retry after `Retry-After` seconds",
        ) else {
            unreachable!()
        };
        r.headers.insert(
            "Retry-After".into(),
            utoipa::openapi::HeaderBuilder::new()
                .schema(Some(utoipa::openapi::schema::Object::with_type(
                    utoipa::openapi::Type::Integer,
                )))
                .description(Some("Seconds to wait before retrying"))
                .build()
                .into(),
        );
        ("StoreUnavailable", r.into())
    }
}

/// 500: a server-side failure, logged under the request id.
pub struct Internal;

impl<'r> ToResponse<'r> for Internal {
    fn response() -> (&'r str, RefOr<Response>) {
        (
            "Internal",
            error_response(
                "A server-side failure (`internal`): the detail is in the server log under `request_id`",
            ),
        )
    }
}

/// The routes of the API with their operations: `(bounded, own_timing)`.
/// The first group is bounded as a whole by the request timeout (the caller
/// layers it); the second times itself (POST /jobs and POST /inputs their
/// bodies only, the event stream not at all).
pub fn routes() -> (OpenApiRouter<AppState>, OpenApiRouter<AppState>) {
    use crate::http::{inputs, jobs, sse, sweeps};
    use utoipa_axum::routes;
    let bounded = OpenApiRouter::new()
        .routes(routes!(jobs::list))
        .routes(routes!(jobs::get, jobs::delete))
        .routes(routes!(jobs::cancel))
        .routes(routes!(sweeps::get, sweeps::delete))
        .routes(routes!(sweeps::cancel))
        .routes(routes!(sweeps::table))
        .routes(routes!(sweeps::plot))
        .routes(routes!(crate::http::artifacts::artifact))
        .routes(routes!(crate::http::view::view))
        .routes(routes!(crate::http::spec::spec))
        .routes(routes!(inputs::get, inputs::head, inputs::delete))
        .routes(routes!(inputs::content))
        .routes(routes!(crate::http::health::health))
        .routes(routes!(crate::http::metrics))
        .routes(routes!(openapi_json))
        .routes(routes!(openapi_yaml));
    let own_timing = OpenApiRouter::new()
        .routes(routes!(jobs::create))
        .routes(routes!(inputs::upload))
        .routes(routes!(sse::events))
        .routes(routes!(sweeps::create))
        .routes(routes!(sweeps::events));
    (bounded, own_timing)
}

/// Join the two route groups into the router and the finished document.
pub fn assemble(
    bounded: OpenApiRouter<AppState>,
    own_timing: OpenApiRouter<AppState>,
    limits: &Limits,
) -> (axum::Router<AppState>, Value) {
    let (router, api) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(bounded)
        .merge(own_timing)
        .split_for_parts();
    let mut doc = serde_json::to_value(&api).expect("the document is JSON");
    let schemas = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
        .expect("the document has component schemas");
    schemas.extend(crate::job::schema::components_json(limits));
    never_null_parameters(&mut doc);
    (router, doc)
}

/// A header or query parameter is text: absent or a value, never JSON null
/// (utoipa types an `Option` parameter as `[T, "null"]`).
fn never_null_parameters(doc: &mut Value) {
    let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) else {
        return;
    };
    for op in paths.values_mut().filter_map(Value::as_object_mut) {
        for params in op
            .values_mut()
            .filter_map(|o| o.get_mut("parameters"))
            .filter_map(Value::as_array_mut)
        {
            for p in params {
                if let Some(Value::Array(types)) = p.pointer_mut("/schema/type") {
                    types.retain(|t| t != "null");
                    if types.len() == 1 {
                        let t = types[0].clone();
                        p["schema"]["type"] = t;
                    }
                }
            }
        }
    }
}

/// The document of a server with these limits, with or without a token
/// (`msm openapi [--with-token]`).
pub fn document(limits: &Limits, token: bool) -> Value {
    let (bounded, own_timing) = routes();
    for_server(assemble(bounded, own_timing, limits).1, token)
}

/// The assembled document as a server with or without a token serves it.
pub fn for_server(mut doc: Value, token: bool) -> Value {
    if !token {
        without_security(&mut doc);
    }
    doc
}

/// A server without a token asks for no credentials: its document states no
/// security requirement (the schemes stay described, and so do the 401s a
/// server with a token answers).
fn without_security(doc: &mut Value) {
    if let Some(o) = doc.as_object_mut() {
        o.remove("security");
    }
    if let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) {
        for item in paths.values_mut().filter_map(Value::as_object_mut) {
            for op in item.values_mut().filter_map(Value::as_object_mut) {
                op.remove("security");
            }
        }
    }
}

/// This document, as JSON.
#[utoipa::path(get, path = "/openapi.json", operation_id = "openapi_json", tag = "service",
    security(()),
    responses(
        (status = 200, description = "The OpenAPI 3.1 document", content_type = "application/json", body = Object),
        (status = 408, response = Timeout),
        (status = 500, response = Internal),
    ))]
pub async fn openapi_json(Extension(docs): Extension<Arc<Documents>>) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, crate::http::cache::REVALIDATE),
        ],
        docs.json.clone(),
    )
}

/// This document, as YAML.
#[utoipa::path(get, path = "/openapi.yaml", operation_id = "openapi_yaml", tag = "service",
    security(()),
    responses(
        (status = 200, description = "The OpenAPI 3.1 document", content_type = "application/yaml", body = Object),
        (status = 408, response = Timeout),
        (status = 500, response = Internal),
    ))]
pub async fn openapi_yaml(Extension(docs): Extension<Arc<Documents>>) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, "application/yaml"),
            (header::CACHE_CONTROL, crate::http::cache::REVALIDATE),
        ],
        docs.yaml.clone(),
    )
}
