//! Sessions on both backends: create, get, list newest first with paging, close, counters.

use crate::store_support;

use crate::store_support::{at, new_session};
use groundstation::store::{CountDelta, SessionStatus, Store};

async fn create_get_and_counters(store: Store) {
    assert!(store.get_session("nope").await.expect("get").is_none());
    let s = new_session("s-1", "drone-a", 0);
    let created = store.create_session(&s).await.expect("create");
    assert_eq!(created.id, "s-1");
    assert_eq!(created.drone_id, "drone-a");
    assert_eq!(created.status, SessionStatus::Open);
    assert_eq!(created.started_at, at(0));
    assert_eq!(created.ended_at, None);
    assert_eq!(created.intrinsics, gs_core::Intrinsics::kinect());
    assert_eq!(created.depth_scale, 5000.0);
    assert_eq!(created.frame_rate, 30.0);
    assert_eq!(
        created.pipelines,
        vec![
            groundstation::pipeline::PipelineKind::Mtdt2d,
            groundstation::pipeline::PipelineKind::Slam
        ]
    );
    assert!(created.store_frames);
    assert_eq!(created.frames_received + created.frames_stored, 0);

    let again = store.create_session(&s).await;
    assert!(
        matches!(again, Err(groundstation::Error::AlreadyExists(_))),
        "{again:?}"
    );

    let d = CountDelta {
        received: 5,
        duplicate: 2,
        dropped: 1,
        rejected: 3,
    };
    store.add_counts("s-1", &d).await.expect("counts");
    store
        .add_counts(
            "s-1",
            &CountDelta {
                received: 1,
                ..Default::default()
            },
        )
        .await
        .expect("counts");
    let got = store
        .get_session("s-1")
        .await
        .expect("get")
        .expect("present");
    assert_eq!(
        (
            got.frames_received,
            got.frames_duplicate,
            got.frames_dropped,
            got.frames_rejected
        ),
        (6, 2, 1, 3)
    );
    let missing = store.add_counts("nope", &d).await;
    assert!(
        matches!(missing, Err(groundstation::Error::NotFound(_))),
        "{missing:?}"
    );

    store
        .set_session_status("s-1", SessionStatus::Interrupted)
        .await
        .expect("status");
    assert_eq!(
        store
            .get_session("s-1")
            .await
            .expect("get")
            .expect("present")
            .status,
        SessionStatus::Interrupted
    );
    store.close_session("s-1", at(60)).await.expect("close");
    let closed = store
        .get_session("s-1")
        .await
        .expect("get")
        .expect("present");
    assert_eq!(closed.status, SessionStatus::Closed);
    assert_eq!(closed.ended_at, Some(at(60)));
    assert!(matches!(
        store.close_session("nope", at(1)).await,
        Err(groundstation::Error::NotFound(_))
    ));
}
on_both!(create_get_and_counters);

async fn list_newest_first_paginated(store: Store) {
    // Created out of order; also two sessions in the same second, fractional parts differ.
    for (id, start) in [("b", 20), ("a", 10), ("d", 40), ("c", 30), ("e", 50)] {
        store
            .create_session(&new_session(id, "drone", start))
            .await
            .expect("create");
    }
    let ids = |v: Vec<groundstation::store::SessionRecord>| {
        v.into_iter().map(|s| s.id).collect::<Vec<_>>()
    };
    assert_eq!(
        ids(store.list_sessions(10, 0).await.expect("list")),
        ["e", "d", "c", "b", "a"]
    );
    assert_eq!(
        ids(store.list_sessions(2, 0).await.expect("list")),
        ["e", "d"]
    );
    assert_eq!(
        ids(store.list_sessions(2, 2).await.expect("list")),
        ["c", "b"]
    );
    assert_eq!(ids(store.list_sessions(2, 4).await.expect("list")), ["a"]);
    assert!(store.list_sessions(2, 6).await.expect("list").is_empty());
    assert_eq!(store.count_sessions().await.expect("count"), 5);
}
on_both!(list_newest_first_paginated);

async fn rejects_bad_intrinsics(store: Store) {
    let mut s = new_session("bad", "drone", 0);
    s.intrinsics.fx = f64::NAN;
    let r = store.create_session(&s).await;
    assert!(
        matches!(r, Err(groundstation::Error::InvalidArgument(_))),
        "{r:?}"
    );
    assert!(store.get_session("bad").await.expect("get").is_none());
}
on_both!(rejects_bad_intrinsics);

async fn ping_and_backend(store: Store) {
    store.ping().await.expect("ping");
    assert!(["sqlite", "postgres"].contains(&store.backend()));
}
on_both!(ping_and_backend);

#[tokio::test]
async fn memory_and_url_forms_open() {
    let mem = Store::connect("sqlite::memory:").await.expect("memory");
    mem.create_session(&new_session("m", "d", 0))
        .await
        .expect("create");
    assert_eq!(
        mem.list_sessions(10, 0).await.expect("list").len(),
        1,
        "one shared memory database"
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let url = format!("sqlite://{}?mode=rwc", dir.path().join("u.db").display());
    let s = Store::connect(&url).await.expect("url form");
    assert_eq!(s.backend(), "sqlite");
}

#[tokio::test]
async fn sqlite_file_survives_reopen() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("gs.db");
    let path = path.to_str().expect("utf-8");
    {
        let store = Store::connect(path).await.expect("open");
        store
            .create_session(&new_session("keep", "drone", 0))
            .await
            .expect("create");
        let out = store
            .commit_frames(&[
                store_support::frame("keep", 1),
                store_support::frame("keep", 2),
            ])
            .await
            .expect("commit");
        assert_eq!(out.len(), 2);
        store.close().await;
    }
    let store = Store::connect(path)
        .await
        .expect("reopen (migrations already applied)");
    let s = store
        .get_session("keep")
        .await
        .expect("get")
        .expect("still there");
    assert_eq!(s.frames_stored, 2);
    assert_eq!(store.max_stored_seq("keep").await.expect("max"), Some(2));
    let wal: String = {
        // WAL mode is what makes an acked commit durable without blocking readers.
        let url = format!("sqlite://{path}");
        use sqlx::Connection;
        let mut c = sqlx::SqliteConnection::connect(&url)
            .await
            .expect("raw connect");
        sqlx::query_scalar("PRAGMA journal_mode")
            .fetch_one(&mut c)
            .await
            .expect("pragma")
    };
    assert_eq!(wal, "wal");
}
