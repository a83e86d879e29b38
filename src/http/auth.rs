//! Bearer-token access control. With a token configured, every request but
//! `/health` and `/metrics` must carry `Authorization: Bearer <token>`; the event
//! stream also takes `?token=<token>`, since a browser's EventSource cannot set
//! headers. Tokens are compared in constant time.

use std::sync::Arc;

use axum::extract::{Query, Request, State};
use axum::http::{header, Method};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::http::error::ApiError;

/// The shared secret clients present.
#[derive(Clone)]
pub struct Token(Arc<[u8]>);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(<hidden>)")
    }
}

impl Token {
    /// A token from its text: 16 to 4096 visible ASCII characters (no spaces),
    /// so that it fits an `Authorization` header as is.
    pub fn new(text: &str) -> Result<Token, String> {
        if !(16..=4096).contains(&text.len()) {
            return Err(format!(
                "the token must have 16 to 4096 characters; it has {}",
                text.len()
            ));
        }
        if !text.bytes().all(|b| b.is_ascii_graphic()) {
            return Err("the token must be visible ASCII characters without spaces".into());
        }
        Ok(Token(text.as_bytes().into()))
    }

    /// Constant-time equality: the time taken depends on the lengths only.
    pub fn matches(&self, presented: &[u8]) -> bool {
        let want = &self.0;
        let mut diff = (want.len() != presented.len()) as u8;
        for (i, &w) in want.iter().enumerate() {
            let p = presented.get(i).copied().unwrap_or(!w);
            diff |= std::hint::black_box(w ^ p);
        }
        diff == 0
    }
}

/// Endpoints anyone may call: a load balancer's probe, the scraper, and the
/// API's own description.
fn is_open(path: &str) -> bool {
    matches!(
        path,
        "/health" | "/metrics" | "/openapi.json" | "/openapi.yaml"
    )
}

/// `GET /jobs/{id}/events` and `GET /sweeps/{id}/events`, the endpoints that
/// also take `?token=`.
fn is_event_stream(method: &Method, path: &str) -> bool {
    method == Method::GET
        && path
            .strip_prefix("/jobs/")
            .or_else(|| path.strip_prefix("/sweeps/"))
            .and_then(|rest| rest.strip_suffix("/events"))
            .is_some_and(|id| !id.is_empty() && !id.contains('/'))
}

fn bearer(req: &Request) -> Option<Vec<u8>> {
    let value = req.headers().get(header::AUTHORIZATION)?.as_bytes();
    let (scheme, rest) = value.split_at(value.iter().position(|&b| b == b' ')?);
    scheme
        .eq_ignore_ascii_case(b"bearer")
        .then(|| rest.trim_ascii().to_vec())
}

fn query_token(req: &Request) -> Option<Vec<u8>> {
    #[derive(serde::Deserialize)]
    struct Q {
        token: Option<String>,
    }
    Query::<Q>::try_from_uri(req.uri())
        .ok()?
        .0
        .token
        .map(String::into_bytes)
}

/// The middleware: passes the request on, or answers 401.
pub async fn require(State(token): State<Token>, req: Request, next: Next) -> Response {
    if is_open(req.uri().path())
        || (req.method() == Method::GET && crate::http::dashboard::is_open(req.uri().path()))
    {
        return next.run(req).await;
    }
    let presented = bearer(&req).or_else(|| {
        is_event_stream(req.method(), req.uri().path())
            .then(|| query_token(&req))
            .flatten()
    });
    match presented {
        Some(t) if token.matches(&t) => next.run(req).await,
        Some(_) => ApiError::Unauthorized { presented: true }.into_response(),
        None => ApiError::Unauthorized { presented: false }.into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_match_only_themselves() {
        let t = Token::new("0123456789abcdef").unwrap();
        assert!(t.matches(b"0123456789abcdef"));
        assert!(!t.matches(b"0123456789abcdeF"));
        assert!(!t.matches(b"0123456789abcde"));
        assert!(!t.matches(b"0123456789abcdef0"));
        assert!(!t.matches(b""));
        assert!(Token::new("short").is_err());
        assert!(Token::new("0123456789 abcdef").is_err());
    }

    #[test]
    fn only_the_event_stream_takes_a_query_token() {
        assert!(is_event_stream(&Method::GET, "/jobs/abc/events"));
        assert!(!is_event_stream(&Method::POST, "/jobs/abc/events"));
        assert!(!is_event_stream(&Method::GET, "/jobs/abc"));
        assert!(!is_event_stream(&Method::GET, "/jobs//events"));
        assert!(!is_event_stream(&Method::GET, "/jobs/a/b/events"));
    }
}
