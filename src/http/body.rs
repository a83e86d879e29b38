//! The body of `POST /jobs`: its media type, and reading it within the request
//! timeout and the size limit (the timeout covers the reading only, so a job
//! is either refused before admission or admitted and answered).

use axum::body::Body;
use axum::http::{header, HeaderMap};
use futures_util::StreamExt;

use crate::http::error::ApiError;
use crate::http::AppState;

/// 415 unless the request says `Content-Type: application/json`.
pub fn require_json(headers: &HeaderMap) -> Result<(), ApiError> {
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned());
    if content_type.as_deref().is_some_and(is_json) {
        Ok(())
    } else {
        Err(ApiError::UnsupportedMediaType(content_type))
    }
}

/// Is this `Content-Type` JSON? `application/json`, any case, with at most a
/// UTF-8 charset parameter.
fn is_json(content_type: &str) -> bool {
    let mut parts = content_type.split(';').map(str::trim);
    let essence = parts.next().unwrap_or("");
    essence.eq_ignore_ascii_case("application/json")
        && parts.all(|p| match p.split_once('=') {
            Some((k, v)) if k.trim().eq_ignore_ascii_case("charset") => {
                v.trim().trim_matches('"').eq_ignore_ascii_case("utf-8")
            }
            _ => p.is_empty(),
        })
}

/// Read the whole body within the request timeout and the size limit.
pub async fn read(body: Body, st: &AppState) -> Result<Vec<u8>, ApiError> {
    let read = async {
        let mut out = Vec::new();
        let mut chunks = body.into_data_stream();
        while let Some(chunk) = chunks.next().await {
            let chunk =
                chunk.map_err(|e| ApiError::BadRequest(format!("cannot read the body: {e}")))?;
            if out.len() + chunk.len() > st.max_body {
                return Err(ApiError::TooLarge(st.max_body));
            }
            out.extend_from_slice(&chunk);
        }
        Ok(out)
    };
    timed(st, "the request body", read).await
}

/// `read` (of `what`, a body) within the request timeout, else 408.
pub async fn timed<T>(
    st: &AppState,
    what: &str,
    read: impl std::future::Future<Output = Result<T, ApiError>>,
) -> Result<T, ApiError> {
    tokio::time::timeout(st.request_timeout, read)
        .await
        .map_err(|_| {
            ApiError::Timeout(format!(
                "{what} did not arrive within {} s; nothing was stored",
                st.request_timeout.as_secs_f64()
            ))
        })?
}

#[cfg(test)]
mod tests {
    use super::is_json;

    #[test]
    fn json_media_types() {
        for ok in [
            "application/json",
            "Application/JSON",
            "application/json; charset=utf-8",
            "application/json;charset=\"UTF-8\"",
        ] {
            assert!(is_json(ok), "{ok}");
        }
        for bad in [
            "",
            "text/plain",
            "application/jsonp",
            "application/x-www-form-urlencoded",
            "multipart/form-data; boundary=x",
            "application/json; charset=latin1",
            "application/json; x=y",
        ] {
            assert!(!is_json(bad), "{bad}");
        }
    }
}
