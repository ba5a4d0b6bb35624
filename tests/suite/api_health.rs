//! Health, readiness, metrics, docs and the landing page.

use crate::store_support;

use crate::store_support::serve;
use groundstation::store::Store;
use reqwest::StatusCode;

async fn health_ready_metrics_docs(store: Store) {
    let backend = store.backend();
    let (base, _) = serve(store.clone()).await;
    let r = reqwest::get(format!("{base}/healthz"))
        .await
        .expect("healthz");
    assert_eq!(r.status(), StatusCode::OK);
    let r: serde_json::Value = reqwest::get(format!("{base}/readyz"))
        .await
        .expect("readyz")
        .json()
        .await
        .expect("json");
    assert_eq!(r["status"], "ok");
    assert_eq!(r["backend"], backend);

    groundstation::metrics::frame_status("stored");
    groundstation::metrics::queue_depth("metrics-session", 3);
    groundstation::metrics::stage_latency("decode", 0.004);
    groundstation::metrics::commit_latency(backend, 0.002);
    let r = reqwest::get(format!("{base}/metrics"))
        .await
        .expect("metrics");
    assert_eq!(r.status(), StatusCode::OK);
    assert!(r.headers()["content-type"]
        .to_str()
        .expect("ct")
        .starts_with("text/plain"));
    let text = r.text().await.expect("text");
    for name in [
        "groundstation_frames_total{status=\"stored\"}",
        "groundstation_session_queue_depth{session=\"metrics-session\"} 3",
        "groundstation_stage_latency_seconds_bucket{stage=\"decode\"",
        "groundstation_store_commit_seconds_count",
    ] {
        assert!(text.contains(name), "/metrics lacks {name}:\n{text}");
    }

    let r = reqwest::get(format!("{base}/docs/")).await.expect("docs");
    assert_eq!(r.status(), StatusCode::OK);
    assert!(
        r.text().await.expect("html").contains("swagger"),
        "Swagger UI page"
    );
    let spec: serde_json::Value = reqwest::get(format!("{base}/api/v1/openapi.json"))
        .await
        .expect("spec")
        .json()
        .await
        .expect("json");
    assert!(spec["openapi"]
        .as_str()
        .expect("version")
        .starts_with("3.1"));
    assert!(spec["paths"]["/api/v1/sessions/{id}"].is_object());
    let html = reqwest::get(format!("{base}/"))
        .await
        .expect("index")
        .text()
        .await
        .expect("html");
    assert!(html.contains("/dashboard/app.js") && html.contains("/docs"));
}
on_both!(health_ready_metrics_docs);

#[tokio::test]
async fn readyz_fails_when_the_database_is_gone() {
    let (store, _dir) = store_support::sqlite_store().await;
    let (base, _) = serve(store.clone()).await;
    store.close().await;
    let r = reqwest::get(format!("{base}/readyz"))
        .await
        .expect("readyz");
    assert_eq!(r.status(), StatusCode::SERVICE_UNAVAILABLE);
    let body: serde_json::Value = r.json().await.expect("json");
    assert_eq!(body["error"]["code"], "unavailable");
}
