//! Who may call which HTTP route: bearer tokens by role (via [`crate::service::auth`]), JSON-only
//! bodies on state-changing calls, and CORS from an allow-list only.
//!
//! Health and readiness are open (load balancers, `groundstation` scripts); the dashboard's
//! static assets are open (they hold no data; the page asks for a token); `/docs` and the spec
//! and `/metrics` follow [`crate::config::AuthConfig`]; everything else needs a token, an
//! operator's or an admin's to read, an admin's to change anything.

use super::ApiState;
use crate::config::{AuthConfig, HttpConfig};
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tower_http::cors::{AllowOrigin, CorsLayer};

/// What a path needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    /// Nothing: health, readiness, the dashboard's assets.
    Open,
    /// The API description: open when `public_docs`.
    Docs,
    /// Prometheus metrics: open when `public_metrics`.
    Metrics,
    /// Data and actions: a token.
    Api,
}

fn classify(path: &str) -> Class {
    match path {
        "/healthz" | "/readyz" | "/" | "/map" => Class::Open,
        p if super::dashboard::ASSETS.iter().any(|(a, _, _)| *a == p) => Class::Open,
        "/metrics" => Class::Metrics,
        super::OPENAPI_PATH => Class::Docs,
        p if p == super::DOCS_PATH || p.starts_with("/docs/") => Class::Docs,
        _ => Class::Api,
    }
}

/// Whether a method only reads.
fn reads(m: &Method) -> bool {
    matches!(*m, Method::GET | Method::HEAD | Method::OPTIONS)
}

/// Whether the request carries a body (what a cross-site page could smuggle a command in).
fn has_body(req: &Request) -> bool {
    let h = req.headers();
    h.contains_key(header::TRANSFER_ENCODING)
        || h.get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<u64>().ok())
            .is_some_and(|n| n > 0)
}

/// A body that is JSON (`application/json`, any parameters).
fn is_json(req: &Request) -> bool {
    req.headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|t| t.trim().eq_ignore_ascii_case("application/json"))
}

/// The middleware: refuses with the JSON error body (401, 403, 415) or passes the request on.
pub async fn guard(State(state): State<ApiState>, req: Request, next: Next) -> Response {
    // Read what the check needs first: the request itself is not held across an await.
    let class = classify(req.uri().path());
    let reading = reads(req.method());
    // A body must be JSON; without one the router answers (405 for a method it lacks, 400
    // from a handler that needs a body).
    let json = !has_body(&req) || is_json(&req);
    let header = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned);
    match check(&state, class, reading, json, header.as_deref()).await {
        Ok(()) => next.run(req).await,
        Err(r) => r,
    }
}

async fn check(
    state: &ApiState,
    class: Class,
    reading: bool,
    json: bool,
    header: Option<&str>,
) -> Result<(), Response> {
    let open = match class {
        Class::Open => true,
        Class::Docs => state.access.public_docs,
        Class::Metrics => state.access.public_metrics,
        Class::Api => false,
    };
    if !json {
        // A cross-site form or `text/plain` fetch cannot send JSON without a CORS preflight,
        // which the allow-list refuses: so no other web page can start a job.
        return Err(unsupported_media_type());
    }
    if open {
        return Ok(());
    }
    let who = state
        .auth
        .authenticate(header)
        .await
        .map_err(IntoResponse::into_response)?;
    let allowed = if reading {
        who.may_read()
    } else {
        who.may_admin()
    };
    allowed.map_err(IntoResponse::into_response)
}

fn unsupported_media_type() -> Response {
    let body = serde_json::json!({"error": {
        "code": "unsupported_media_type",
        "message": "state-changing requests take an application/json body",
    }});
    (StatusCode::UNSUPPORTED_MEDIA_TYPE, axum::Json(body)).into_response()
}

/// The CORS layer: none of it unless origins are allowed in the config.
pub fn cors(http: &HttpConfig) -> Option<CorsLayer> {
    let origins: Vec<HeaderValue> = http
        .cors_origins
        .iter()
        .filter_map(|o| HeaderValue::from_str(o).ok())
        .collect();
    if origins.is_empty() {
        return None;
    }
    Some(
        CorsLayer::new()
            .allow_origin(AllowOrigin::list(origins))
            .allow_methods([Method::GET, Method::HEAD, Method::POST, Method::OPTIONS])
            .allow_headers([header::AUTHORIZATION, header::CONTENT_TYPE]),
    )
}

/// What the access layer reads of the config.
#[derive(Debug, Clone)]
pub struct Access {
    /// /docs and the spec without a token.
    pub public_docs: bool,
    /// /metrics without a token.
    pub public_metrics: bool,
}

impl From<&AuthConfig> for Access {
    fn from(a: &AuthConfig) -> Self {
        Self {
            public_docs: a.public_docs,
            public_metrics: a.public_metrics,
        }
    }
}

impl Default for Access {
    fn default() -> Self {
        Self::from(&AuthConfig::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_classified_by_what_they_hold() {
        assert_eq!(classify("/healthz"), Class::Open);
        assert_eq!(classify("/dashboard/app.js"), Class::Open);
        assert_eq!(classify("/metrics"), Class::Metrics);
        assert_eq!(classify("/docs/"), Class::Docs);
        assert_eq!(classify("/api/v1/openapi.json"), Class::Docs);
        assert_eq!(classify("/api/v1/sessions"), Class::Api);
        assert_eq!(classify("/dashboard/other"), Class::Api);
        assert_eq!(classify("/docsx"), Class::Api);
    }
}
