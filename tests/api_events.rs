//! Server-Sent Events: a session's subscriber gets its events and no other session's.

mod store_support;

use futures::StreamExt;
use groundstation::store::Store;
use std::time::Duration;
use store_support::{new_session, serve};

/// Generous bound on waiting for the server side of the subscription (not a timing target).
const WAIT: Duration = Duration::from_secs(20);

async fn events_are_filtered_by_session(store: Store) {
    store
        .create_session(&new_session("mine", "d", 0))
        .await
        .expect("create");
    store
        .create_session(&new_session("other", "d", 1))
        .await
        .expect("create");
    let (base, state) = serve(store).await;

    let r = reqwest::get(format!("{base}/api/v1/sessions/nope/events"))
        .await
        .expect("request");
    assert_eq!(r.status(), reqwest::StatusCode::NOT_FOUND);

    let r = reqwest::get(format!("{base}/api/v1/sessions/mine/events"))
        .await
        .expect("request");
    assert_eq!(r.status(), reqwest::StatusCode::OK);
    assert!(r.headers()["content-type"]
        .to_str()
        .expect("ct")
        .starts_with("text/event-stream"));
    tokio::time::timeout(WAIT, async {
        while state.events.subscribers() == 0 {
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    })
    .await
    .expect("subscribed");

    state
        .events
        .emit("other", "frame", serde_json::json!({"seq": 99}));
    state.events.emit(
        "mine",
        "track",
        serde_json::json!({"track_id": 3, "seq": 1}),
    );
    state
        .events
        .emit("mine", "frame", serde_json::json!({"seq": 2}));

    let mut body = String::new();
    let mut stream = r.bytes_stream();
    tokio::time::timeout(WAIT, async {
        while body.matches("\n\n").count() < 2 || !body.contains("\"seq\":2") {
            let chunk = stream.next().await.expect("stream open").expect("chunk");
            body.push_str(&String::from_utf8_lossy(&chunk));
        }
    })
    .await
    .expect("events arrive");
    assert!(body.contains("event: track"), "{body}");
    assert!(body.contains("\"track_id\":3"), "{body}");
    assert!(body.contains("event: frame"), "{body}");
    assert!(
        !body.contains("\"seq\":99"),
        "another session's event leaked: {body}"
    );
    assert!(
        body.find("event: track") < body.find("event: frame"),
        "in order: {body}"
    );
}
on_both!(events_are_filtered_by_session);
