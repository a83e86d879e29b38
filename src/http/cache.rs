//! What makes polling cheap: an `ETag` on the JSON a dashboard polls, an
//! `If-None-Match` that matches it answered `304 Not Modified` with no body,
//! and a `Cache-Control` fitting each endpoint (the router gives every
//! response that set none `no-store`).

use std::hash::Hasher;

use axum::extract::Request;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// State that changes at any moment (jobs, lists, sweeps): a cache keeps it
/// but asks each time, with its `ETag`.
pub const REVALIDATE: &str = "no-cache";
/// Never kept: errors, health, metrics, event streams, answers to writes.
pub const NEVER: &str = "no-store";
/// A finished job's artifact: fixed once written (the same job and seed give
/// the same file), but deleted with its job, and private to the token holder.
pub const ARTIFACT: &str = "private, max-age=300";
/// The dashboard's script and style, built into the binary: the same for the
/// server's lifetime.
pub const ASSET: &str = "public, max-age=3600";

/// A weak entity tag of a representation's bytes (weak: the same JSON may
/// travel gzipped or not). Two 64-bit SipHash digests with distinct keys
/// (`std`'s hasher, keyed by a prefix): collisions are not a concern at 128
/// bits, and the tag is the same on every instance of one build.
pub fn etag(bytes: &[u8]) -> String {
    let digest = |key: u8| {
        #[allow(deprecated)] // SipHasher: the fixed-key hash, stable for a build
        let mut h = std::hash::SipHasher::new_with_keys(0x6d736d, key as u64);
        h.write(bytes);
        h.finish()
    };
    format!("W/\"{:016x}{:016x}\"", digest(1), digest(2))
}

/// Whether the request's `If-None-Match` names `tag` (weak comparison, as GET
/// uses; `*` matches any current representation).
pub fn not_modified(req: &HeaderMap, tag: &str) -> bool {
    let opaque = |t: &str| t.trim().trim_start_matches("W/").to_string();
    let want = opaque(tag);
    req.get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|t| t.trim() == "*" || opaque(t) == want)
}

/// `200` with the JSON of `value`, its `ETag` and `Cache-Control: no-cache`;
/// `304` with the same headers and no body when the request already has it.
pub fn json(req: &HeaderMap, value: &impl Serialize) -> Response {
    let body = serde_json::to_vec(value).expect("response bodies serialise");
    tagged(req, body, "application/json")
}

/// [`json`] tagged by `tagged`, the body's JSON less what changes without
/// changing its meaning (a weak tag). `body` turns those bytes into the
/// answer (or hands them back as they are), and runs only for a `200`.
pub fn json_tagged_by(
    req: &HeaderMap,
    tagged: Vec<u8>,
    body: impl FnOnce(Vec<u8>) -> Vec<u8>,
) -> Response {
    let tag = etag(&tagged);
    respond(req, tag, "application/json", || body(tagged))
}

/// [`json`] for a body already rendered, of any type.
pub fn tagged(req: &HeaderMap, body: Vec<u8>, content_type: &'static str) -> Response {
    let tag = etag(&body);
    respond(req, tag, content_type, || body)
}

fn respond(
    req: &HeaderMap,
    tag: String,
    content_type: &'static str,
    body: impl FnOnce() -> Vec<u8>,
) -> Response {
    let mut headers = HeaderMap::new();
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static(REVALIDATE));
    headers.insert(
        header::ETAG,
        HeaderValue::from_str(&tag).expect("a tag is hex in quotes"),
    );
    if not_modified(req, &tag) {
        return (StatusCode::NOT_MODIFIED, headers).into_response();
    }
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    (StatusCode::OK, headers, body()).into_response()
}

/// Give every response that set no `Cache-Control` `no-store`: an error, a
/// write's answer or a live figure is never served from a cache.
pub async fn default_no_store(req: Request, next: Next) -> Response {
    let mut resp = next.run(req).await;
    resp.headers_mut()
        .entry(header::CACHE_CONTROL)
        .or_insert(HeaderValue::from_static(NEVER));
    resp
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(inm: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::IF_NONE_MATCH, HeaderValue::from_str(inm).unwrap());
        h
    }

    #[test]
    fn a_tag_depends_on_every_byte_and_matches_weakly() {
        let a = etag(b"{\"a\":1}");
        assert_eq!(a, etag(b"{\"a\":1}"));
        assert_ne!(a, etag(b"{\"a\":2}"));
        assert!(a.starts_with("W/\"") && a.len() == 36);
        assert!(not_modified(&with(&a), &a));
        assert!(not_modified(&with(a.trim_start_matches("W/")), &a));
        assert!(not_modified(&with(&format!("\"x\", {a}")), &a));
        assert!(not_modified(&with("*"), &a));
        assert!(!not_modified(&with("\"x\""), &a));
        assert!(!not_modified(&HeaderMap::new(), &a));
    }

    #[test]
    fn a_matching_request_gets_304_without_a_body() {
        let v = serde_json::json!({"x": [1, 2, 3]});
        let first = json(&HeaderMap::new(), &v);
        assert_eq!(first.status(), StatusCode::OK);
        let tag = first.headers()[header::ETAG].to_str().unwrap().to_string();
        assert_eq!(first.headers()[header::CACHE_CONTROL], REVALIDATE);
        let again = json(&with(&tag), &v);
        assert_eq!(again.status(), StatusCode::NOT_MODIFIED);
        assert_eq!(again.headers()[header::ETAG], tag.as_str());
        assert!(again.headers().get(header::CONTENT_TYPE).is_none());
    }
}
