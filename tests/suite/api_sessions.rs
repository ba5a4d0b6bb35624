//! The REST API over a real store on both backends, through a real HTTP client.

use crate::store_support::{frame, new_session, serve};
use groundstation::store::{CountDelta, Store};
use reqwest::StatusCode;
use serde_json::Value;

async fn get(url: &str) -> (StatusCode, Value) {
    let r = reqwest::get(url).await.expect("request");
    let status = r.status();
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_owned();
    assert!(
        ct.starts_with("application/json"),
        "{url}: content-type {ct:?}"
    );
    (status, r.json().await.expect("json body"))
}

/// Asserts a JSON error with `code` whose message mentions `needle`.
fn assert_error(body: &Value, code: &str, needle: &str) {
    assert_eq!(body["error"]["code"], code, "{body}");
    let msg = body["error"]["message"].as_str().expect("message");
    assert!(
        msg.contains(needle),
        "message {msg:?} should mention {needle:?}"
    );
}

async fn sessions_list_and_detail(store: Store) {
    for (id, start) in [("s-old", 0), ("s-mid", 10), ("s-new", 20)] {
        store
            .create_session(&new_session(id, "drone-7", start))
            .await
            .expect("create");
    }
    store
        .commit_frames(&[frame("s-mid", 1), frame("s-mid", 2)])
        .await
        .expect("commit");
    store
        .add_counts(
            "s-mid",
            &CountDelta {
                received: 4,
                duplicate: 1,
                dropped: 0,
                rejected: 1,
            },
        )
        .await
        .expect("counts");
    let (base, _) = serve(store).await;

    let (st, body) = get(&format!("{base}/api/v1/sessions")).await;
    assert_eq!(st, StatusCode::OK);
    let ids: Vec<_> = body["sessions"]
        .as_array()
        .expect("list")
        .iter()
        .map(|s| s["id"].as_str().expect("id"))
        .collect();
    assert_eq!(ids, ["s-new", "s-mid", "s-old"]);
    assert_eq!(body["total"], 3);

    let (_, page) = get(&format!("{base}/api/v1/sessions?limit=1&offset=1")).await;
    assert_eq!(page["sessions"][0]["id"], "s-mid");
    assert_eq!(
        (page["limit"].as_u64(), page["offset"].as_u64()),
        (Some(1), Some(1))
    );

    let (st, s) = get(&format!("{base}/api/v1/sessions/s-mid")).await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(s["id"], "s-mid");
    assert_eq!(s["drone_id"], "drone-7");
    assert_eq!(s["status"], "open");
    assert_eq!(s["ended_at"], Value::Null);
    assert!(s["started_at"]
        .as_str()
        .expect("started_at")
        .starts_with("2025-12-14T"));
    assert_eq!(s["intrinsics"]["fx"], 525.0);
    assert_eq!(s["intrinsics"]["width"], 640);
    assert_eq!(s["depth_scale"], 5000.0);
    assert_eq!(s["pipelines"], serde_json::json!(["mtdt2d", "slam"]));
    let counts: Vec<_> = [
        "frames_received",
        "frames_stored",
        "frames_duplicate",
        "frames_dropped",
        "frames_rejected",
    ]
    .iter()
    .map(|k| s[k].as_u64().expect(k))
    .collect();
    assert_eq!(counts, [4, 2, 1, 0, 1]);

    let (st, e) = get(&format!("{base}/api/v1/sessions/unknown")).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    assert_error(&e, "not_found", "unknown");
}
on_both!(sessions_list_and_detail);

async fn frames_range_and_paging(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    store
        .commit_frames(&(1..=12).map(|i| frame("s", i)).collect::<Vec<_>>())
        .await
        .expect("commit");
    let (base, _) = serve(store).await;
    let seqs = |b: &Value| {
        b["frames"]
            .as_array()
            .expect("frames")
            .iter()
            .map(|f| f["seq"].as_u64().expect("seq"))
            .collect::<Vec<_>>()
    };

    let (st, b) = get(&format!(
        "{base}/api/v1/sessions/s/frames?from_seq=3&to_seq=6"
    ))
    .await;
    assert_eq!(st, StatusCode::OK);
    assert_eq!(seqs(&b), [3, 4, 5, 6]);
    assert_eq!(b["next_from_seq"], Value::Null);
    assert_eq!(b["frames"][0]["width"], 640);
    assert_eq!(b["frames"][0]["has_color_blob"], true);

    let (_, b) = get(&format!("{base}/api/v1/sessions/s/frames?limit=5")).await;
    assert_eq!(seqs(&b), [1, 2, 3, 4, 5]);
    assert_eq!(b["next_from_seq"], 6);
    let (_, b) = get(&format!(
        "{base}/api/v1/sessions/s/frames?limit=5&from_seq=11"
    ))
    .await;
    assert_eq!(seqs(&b), [11, 12]);
    assert_eq!(b["next_from_seq"], Value::Null);

    let (st, e) = get(&format!("{base}/api/v1/sessions/nope/frames")).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    assert_error(&e, "not_found", "nope");
}
on_both!(frames_range_and_paging);

async fn malformed_queries_are_json_400(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    let (base, _) = serve(store).await;
    let cases = [
        ("/api/v1/sessions?limit=abc", "limit"),
        ("/api/v1/sessions?limit=0", "limit"),
        ("/api/v1/sessions?limit=100000", "limit"),
        ("/api/v1/sessions?offset=-3", "offset"),
        ("/api/v1/sessions?bogus=1", "bogus"),
        ("/api/v1/sessions/s/frames?from_seq=-1", "from_seq"),
        ("/api/v1/sessions/s/frames?to_seq=x", "to_seq"),
        ("/api/v1/sessions/s/frames?limit=1000000", "limit"),
        ("/api/v1/sessions?offset=2147483648", "offset"),
        ("/api/v1/sessions/s/tracks?kind=4d", "kind"),
        ("/api/v1/sessions/s/tracks?kind=", "kind"),
        ("/api/v1/sessions/s/trajectory?format=xml", "format"),
    ];
    for (path, param) in cases {
        let (st, e) = get(&format!("{base}{path}")).await;
        assert_eq!(st, StatusCode::BAD_REQUEST, "{path}: {e}");
        assert_error(&e, "invalid_argument", param);
    }
    // An empty range is an empty page, not an error (the spec cannot forbid from > to).
    let (st, page) = get(&format!(
        "{base}/api/v1/sessions/s/frames?from_seq=9&to_seq=2"
    ))
    .await;
    assert_eq!(st, StatusCode::OK, "{page}");
    assert_eq!(page["frames"], serde_json::json!([]));
    let (st, e) = get(&format!("{base}/api/v1/no-such-thing")).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    assert_error(&e, "not_found", "/api/v1/no-such-thing");
}
on_both!(malformed_queries_are_json_400);
