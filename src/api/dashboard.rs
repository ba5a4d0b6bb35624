//! The operators' web dashboard: static assets compiled into the binary, served at `/` (the
//! sessions page) and `/map` (the SAR map). Nothing comes from a CDN: Leaflet is vendored
//! (dashboard/vendor/README.md), so the pages work on a ground station without internet.

use crate::config::HttpConfig;
use axum::http::header;
use axum::response::{Html, IntoResponse};
use axum::routing::get;
use axum::Router;

const INDEX_HTML: &str = include_str!("dashboard/index.html");
const MAP_HTML: &str = include_str!("dashboard/map.html");

/// The static assets under /dashboard/: path, media type, contents. All are open without a
/// token (they hold no data; the pages ask for one before any API call).
pub const ASSETS: [(&str, &str, &str); 7] = [
    ("/dashboard/app.js", JS, include_str!("dashboard/app.js")),
    ("/dashboard/auth.js", JS, include_str!("dashboard/auth.js")),
    ("/dashboard/map.js", JS, include_str!("dashboard/map.js")),
    (
        "/dashboard/style.css",
        CSS,
        include_str!("dashboard/style.css"),
    ),
    (
        "/dashboard/vendor/leaflet.js",
        JS,
        include_str!("dashboard/vendor/leaflet.js"),
    ),
    (
        "/dashboard/vendor/leaflet.css",
        CSS,
        include_str!("dashboard/vendor/leaflet.css"),
    ),
    ("/dashboard/map-config.json", "application/json", ""),
];
const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";

/// Routes for the dashboard pages and their assets; the map page's settings come from `http`.
pub fn router<S: Clone + Send + Sync + 'static>(http: &HttpConfig) -> Router<S> {
    let map_config = serde_json::json!({
        "tiles": http.map_tiles,
        "attribution": http.map_attribution,
    })
    .to_string();
    let mut r = Router::new()
        .route("/", get(|| async { Html(INDEX_HTML) }))
        .route("/map", get(|| async { Html(MAP_HTML) }));
    for (path, mime, body) in ASSETS {
        let body = if body.is_empty() {
            map_config.clone()
        } else {
            body.to_owned()
        };
        r = r.route(
            path,
            get(move || async move { ([(header::CONTENT_TYPE, mime)], body).into_response() }),
        );
    }
    r
}
