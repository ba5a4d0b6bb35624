//! The HTTP side of `serve`: mounts the operator API (src/api) on the HTTP address.

use crate::service::Sessions;

/// The HTTP application for `sessions`.
pub fn router(sessions: Sessions) -> axum::Router {
    crate::api::router(crate::api::ApiState {
        store: sessions.store().clone(),
        events: sessions.events().clone(),
        products: std::sync::Arc::clone(sessions.products()),
        jobs: std::sync::Arc::clone(sessions.jobs()),
        auth: std::sync::Arc::clone(sessions.auth()),
        access: (&sessions.config().auth).into(),
        http: sessions.config().http.clone(),
        search: std::sync::Arc::clone(sessions.search()),
    })
}
