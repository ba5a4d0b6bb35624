//! The operator REST API (axum, /api/v1), its OpenAPI 3.1 spec (utoipa), Swagger UI at /docs,
//! health, readiness, metrics and live events.
//!
//! Mounting it (the `serve` command): build an [`ApiState`] over the service's `Store` and
//! `EventBus`, then either `serve_http(addr, state, shutdown)` (binds, spawns, returns the bound
//! address and a handle to await) or merge `router(state)` into a server of your own.

pub mod access;
mod dashboard;
pub mod events;
pub mod finds;
mod health;
pub mod occupancy_frame;
pub mod octomap;
mod query;
pub mod sessions;
pub mod slam;
pub mod slam_jobs;
pub mod slam_map;
pub mod tracks;

pub use events::{Event, EventBus};
pub use query::ApiQuery;

use crate::service::products::ProductCache;
use crate::store::Store;
use axum::Router;
use serde::Serialize;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use tower_http::compression::CompressionLayer;
use tower_http::trace::TraceLayer;
use utoipa::{OpenApi, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_swagger_ui::SwaggerUi;

/// Where the spec is served.
pub const OPENAPI_PATH: &str = "/api/v1/openapi.json";
/// Where Swagger UI is served.
pub const DOCS_PATH: &str = "/docs";

/// What the handlers share. Cheap to clone.
#[derive(Debug, Clone)]
pub struct ApiState {
    /// The database.
    pub store: Store,
    /// Live events (frames, tracks, poses) for SSE subscribers.
    pub events: EventBus,
    /// Map products of open sessions, built once per map state.
    pub products: Arc<ProductCache<slam_map::VersionedProducts>>,
    /// The bounded job runner.
    pub jobs: Arc<crate::service::jobs::JobRunner>,
    /// Who may call (tokens); shared with gRPC.
    pub auth: Arc<crate::service::auth::Auth>,
    /// Which routes are open without a token.
    pub access: access::Access,
    /// Browser-facing settings (CORS).
    pub http: crate::config::HttpConfig,
    /// The search map's finds.
    pub search: Arc<crate::service::search_map::SearchMap>,
}

impl ApiState {
    /// State over a store with a fresh event bus and product cache, and no authentication
    /// (tests and embedding; `serve` builds its state from the session core with tokens on).
    pub fn new(store: Store) -> Self {
        let jobs = crate::service::jobs::JobRunner::new(
            store.clone(),
            crate::config::JobsConfig::default().concurrency,
            std::time::Duration::from_millis(
                crate::config::JobsConfig::default().shutdown_grace_ms,
            ),
            // No live sessions without the service.
            Arc::new(|_: &str| false),
        );
        let events = EventBus::default();
        Self {
            search: Arc::new(crate::service::search_map::SearchMap::new(
                store.clone(),
                events.clone(),
            )),
            store,
            events,
            products: Arc::default(),
            jobs: Arc::new(jobs),
            auth: Arc::new(crate::service::auth::Auth::insecure()),
            access: access::Access::default(),
            http: crate::config::HttpConfig::default(),
        }
    }
}

/// The error body every failing endpoint returns.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorBody {
    /// The error.
    pub error: ErrorDetail,
}

/// The error's code and message.
#[derive(Debug, Serialize, ToSchema)]
pub struct ErrorDetail {
    /// Stable machine-readable code: invalid_argument, not_found, unavailable, internal, ...
    pub code: String,
    /// What went wrong, for people (names the parameter for a malformed query).
    pub message: String,
    /// For an internal error: the id under which the server logged the details.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_id: Option<String>,
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "groundstation",
        description = "Operator API of the groundstation service for search-and-rescue drones: \
                       sessions, frames, live events, health and metrics."
    ),
    tags(
        (name = "sessions", description = "Drone sessions and what they stored"),
        (name = "tracks", description = "2D and 3D people tracks of a session"),
        (name = "slam", description = "SLAM trajectory, keyframes, maps and map jobs of a session"),
        (name = "finds", description = "The SAR map: finds of every drone, flight paths, live events of the search"),
        (name = "health", description = "Liveness, readiness and Prometheus metrics"),
    ),
    components(schemas(
        ErrorBody,
        ErrorDetail,
        events::TrackEvent,
        events::FrameEvent,
        events::SessionEvent,
        events::MapEvent,
        events::StageFailedEvent,
        crate::pipeline::events::SightingEvent,
        events::FindEvent,
        events::EventBody
    )),
    modifiers(&BearerScheme),
    security(("bearer" = []))
)]
struct ApiDoc;

/// The `bearer` security scheme: `Authorization: Bearer <token>` (`groundstation token create`).
struct BearerScheme;

impl utoipa::Modify for BearerScheme {
    fn modify(&self, doc: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
        let scheme = Http::builder()
            .scheme(HttpAuthScheme::Bearer)
            .description(Some(
                "A token from `groundstation token create --role operator|admin` (reads need \
                 operator or admin, jobs need admin). /healthz and /readyz are open.",
            ))
            .build();
        doc.components
            .get_or_insert_with(Default::default)
            .add_security_scheme("bearer", SecurityScheme::Http(scheme));
    }
}

/// Documents what the access layer does to every route: an operation that needs a token can
/// answer 401 and 403, one that takes a body 415 (run after the routes are collected).
fn document_access(doc: &mut utoipa::openapi::OpenApi) {
    let error = |what: &str| {
        utoipa::openapi::ResponseBuilder::new()
            .description(what)
            .content(
                "application/json",
                utoipa::openapi::ContentBuilder::new()
                    .schema(Some(utoipa::openapi::Ref::from_schema_name("ErrorBody")))
                    .build(),
            )
            .build()
    };
    for item in doc.paths.paths.values_mut() {
        let ops = [
            item.get.as_mut(),
            item.post.as_mut(),
            item.put.as_mut(),
            item.delete.as_mut(),
        ];
        for op in ops.into_iter().flatten() {
            let open = op.security.as_ref().is_some_and(|s| {
                s.iter()
                    .all(|r| serde_json::to_value(r).is_ok_and(|v| v == serde_json::json!({})))
            });
            if !open {
                op.responses
                    .responses
                    .entry("401".into())
                    .or_insert_with(|| error("No token, or an unknown or revoked one").into());
                op.responses
                    .responses
                    .entry("403".into())
                    .or_insert_with(|| error("The token's role may not do this").into());
            }
            if op.request_body.is_some() {
                op.responses
                    .responses
                    .entry("415".into())
                    .or_insert_with(|| error("The body is not application/json").into());
            }
        }
    }
}

/// The documented routes; the spec is collected from them, so code and spec cannot disagree.
fn api_routes() -> OpenApiRouter<ApiState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(sessions::list_sessions))
        .routes(routes!(sessions::get_session))
        .routes(routes!(sessions::list_frames))
        .routes(routes!(events::session_events))
        .routes(routes!(tracks::list_tracks))
        .routes(routes!(tracks::get_track))
        .routes(routes!(tracks::list_skeletons))
        .routes(routes!(tracks::tracks_csv))
        .routes(routes!(slam::get_trajectory))
        .routes(routes!(slam::list_keyframes))
        .routes(routes!(slam::keyframe_color))
        .routes(routes!(slam::keyframe_depth))
        .routes(routes!(slam::map_ply))
        .routes(routes!(slam::map_pcd))
        .routes(routes!(octomap::map_bt))
        .routes(routes!(slam::map_occupancy))
        .routes(routes!(slam::map_occupancy_frame))
        .routes(routes!(slam_jobs::create_job))
        .routes(routes!(slam_jobs::get_job))
        .routes(routes!(finds::list_finds))
        .routes(routes!(finds::finds_geojson))
        .routes(routes!(finds::finds_kml))
        .routes(routes!(finds::find_crop))
        .routes(routes!(finds::path_geojson))
        .routes(routes!(finds::path_gpx))
        .routes(routes!(events::all_events))
        .routes(routes!(health::healthz))
        .routes(routes!(health::readyz))
        .routes(routes!(health::metrics))
}

/// The OpenAPI 3.1 spec of the API, generated from the handlers.
pub fn openapi() -> utoipa::openapi::OpenApi {
    let mut doc = api_routes().into_openapi();
    document_access(&mut doc);
    doc
}

/// The spec as the pretty JSON committed in openapi/openapi.json (with a final newline).
pub fn openapi_json() -> crate::Result<String> {
    let mut s = openapi()
        .to_pretty_json()
        .map_err(|e| crate::Error::Internal(format!("encoding the OpenAPI spec: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// Unknown paths answer the JSON 404 like every other error.
async fn no_route(uri: axum::http::Uri) -> crate::Error {
    crate::Error::NotFound(format!("no route {}", uri.path()))
}

/// The whole HTTP surface: /api/v1, /healthz, /readyz, /metrics, /docs, the spec and `/`.
pub fn router(state: ApiState) -> Router {
    let (api, mut spec) = api_routes().split_for_parts();
    document_access(&mut spec);
    let cors = access::cors(&state.http);
    let app = api
        .merge(dashboard::router(&state.http))
        .merge(SwaggerUi::new(DOCS_PATH).url(OPENAPI_PATH, spec))
        .fallback(no_route)
        // The default predicate leaves text/event-stream uncompressed, so SSE is not buffered.
        .layer(CompressionLayer::new())
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            access::guard,
        ));
    // Outside the guard: a browser's preflight carries no token.
    let app = match cors {
        Some(c) => app.layer(c),
        None => app,
    };
    app.layer(TraceLayer::new_for_http()).with_state(state)
}

/// A running HTTP server.
#[derive(Debug)]
pub struct HttpServer {
    /// The bound address (the real port when 0 was asked for).
    pub addr: SocketAddr,
    handle: tokio::task::JoinHandle<std::io::Result<()>>,
}

impl HttpServer {
    /// Waits until the server stopped (after the shutdown future resolved and connections ended).
    pub async fn wait(self) -> crate::Result<()> {
        self.handle
            .await
            .map_err(|e| crate::Error::Internal(format!("http server task: {e}")))??;
        Ok(())
    }
}

/// Binds `addr`, serves `router(state)` on a spawned task until `shutdown` resolves, and
/// returns at once with the bound address.
pub async fn serve_http(
    addr: SocketAddr,
    state: ApiState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> crate::Result<HttpServer> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let addr = listener.local_addr()?;
    let app = router(state);
    let handle = tokio::spawn(async move {
        axum::serve(listener, app)
            .with_graceful_shutdown(shutdown)
            .await
    });
    tracing::info!(%addr, "HTTP API listening");
    Ok(HttpServer { addr, handle })
}
