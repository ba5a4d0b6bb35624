//! Frames on both backends: batched idempotent commits, duplicates, ranges, blobs.

use crate::store_support::{frame, new_session};
use groundstation::store::{CommitOutcome, FrameQuery, Store, TrackingState};

const ALL: FrameQuery = FrameQuery {
    from_seq: None,
    to_seq: None,
    limit: 1000,
};

async fn commit_and_duplicates(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    assert_eq!(store.max_stored_seq("s").await.expect("max"), None);
    let out = store
        .commit_frames(&[frame("s", 1), frame("s", 2), frame("s", 3)])
        .await
        .expect("commit");
    assert_eq!(out, vec![CommitOutcome::Inserted; 3]);
    // A resend of 2 and 3 plus a new 4, and 4 again inside the same batch.
    let mut changed = frame("s", 2);
    changed.width = 320;
    let out = store
        .commit_frames(&[changed, frame("s", 3), frame("s", 4), frame("s", 4)])
        .await
        .expect("commit");
    use CommitOutcome::*;
    assert_eq!(out, vec![Duplicate, Duplicate, Inserted, Duplicate]);
    let frames = store.list_frames("s", &ALL).await.expect("list");
    assert_eq!(
        frames.iter().map(|f| f.seq).collect::<Vec<_>>(),
        [1, 2, 3, 4]
    );
    assert_eq!(
        frames[1].width, 640,
        "a duplicate never overwrites the stored frame"
    );
    let s = store.get_session("s").await.expect("get").expect("present");
    assert_eq!(s.frames_stored, 4);
    assert!(store.frame_exists("s", 4).await.expect("exists"));
    assert!(!store.frame_exists("s", 5).await.expect("exists"));
    assert_eq!(store.max_stored_seq("s").await.expect("max"), Some(4));
    assert!(store.commit_frames(&[]).await.expect("empty").is_empty());
}
on_both!(commit_and_duplicates);

async fn batch_spanning_sessions(store: Store) {
    store
        .create_session(&new_session("a", "d", 0))
        .await
        .expect("create");
    store
        .create_session(&new_session("b", "d", 1))
        .await
        .expect("create");
    let out = store
        .commit_frames(&[frame("a", 1), frame("b", 1), frame("a", 2)])
        .await
        .expect("commit");
    assert_eq!(out, vec![CommitOutcome::Inserted; 3]);
    assert_eq!(
        store
            .get_session("a")
            .await
            .expect("get")
            .expect("a")
            .frames_stored,
        2
    );
    assert_eq!(
        store
            .get_session("b")
            .await
            .expect("get")
            .expect("b")
            .frames_stored,
        1
    );
}
on_both!(batch_spanning_sessions);

async fn failed_batch_writes_nothing(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    // The second frame names no session: the foreign key fails and the whole batch rolls back.
    let r = store
        .commit_frames(&[frame("s", 1), frame("ghost", 1)])
        .await;
    assert!(r.is_err());
    assert!(store.list_frames("s", &ALL).await.expect("list").is_empty());
    assert_eq!(
        store
            .get_session("s")
            .await
            .expect("get")
            .expect("s")
            .frames_stored,
        0
    );
}
on_both!(failed_batch_writes_nothing);

async fn ranges_limits_and_blobs(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    let mut batch: Vec<_> = (1..=20).map(|i| frame("s", i)).collect();
    batch[4].color = None; // seq 5 without colour blob
    batch[5].depth = Some(groundstation::store::Blob {
        mime: "image/png".into(),
        data: vec![1, 2, 3],
    });
    batch[5].outputs.pose = Some([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]);
    batch[5].outputs.tracking_state = Some(TrackingState::Ok);
    store.commit_frames(&batch).await.expect("commit");
    let q = |from, to, limit| FrameQuery {
        from_seq: from,
        to_seq: to,
        limit,
    };
    let seqs =
        |v: Vec<groundstation::store::FrameMeta>| v.iter().map(|f| f.seq).collect::<Vec<_>>();
    assert_eq!(
        seqs(
            store
                .list_frames("s", &q(Some(5), Some(8), 100))
                .await
                .expect("l")
        ),
        [5, 6, 7, 8]
    );
    assert_eq!(
        seqs(
            store
                .list_frames("s", &q(Some(18), None, 100))
                .await
                .expect("l")
        ),
        [18, 19, 20]
    );
    assert_eq!(
        seqs(
            store
                .list_frames("s", &q(None, Some(3), 100))
                .await
                .expect("l")
        ),
        [1, 2, 3]
    );
    assert_eq!(
        seqs(
            store
                .list_frames("s", &q(Some(3), None, 2))
                .await
                .expect("l")
        ),
        [3, 4]
    );
    assert!(store
        .list_frames("s", &q(Some(30), None, 10))
        .await
        .expect("l")
        .is_empty());
    assert!(store
        .list_frames("other", &ALL)
        .await
        .expect("l")
        .is_empty());

    let f = store
        .list_frames("s", &q(Some(5), Some(6), 10))
        .await
        .expect("l");
    assert!(!f[0].has_color_blob && !f[0].has_depth_blob);
    assert!(f[1].has_color_blob && f[1].has_depth_blob);
    assert_eq!(f[1].pose, Some([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]));
    assert_eq!(f[1].tracking_state, Some(TrackingState::Ok));
    assert_eq!(f[1].timestamp_ns, batch[5].timestamp_ns);
    assert_eq!(f[1].received_at, batch[5].received_at);
    assert_eq!((f[1].width, f[1].height, f[1].has_depth), (640, 480, true));

    let depth = store
        .get_frame_blob("s", 6, "depth")
        .await
        .expect("blob")
        .expect("present");
    assert_eq!(
        (depth.mime.as_str(), depth.data.as_slice()),
        ("image/png", &[1u8, 2, 3][..])
    );
    assert_eq!(
        store
            .get_frame_blob("s", 6, "color")
            .await
            .expect("blob")
            .expect("present")
            .data,
        batch[5].color.as_ref().expect("c").data
    );
    assert!(store
        .get_frame_blob("s", 5, "color")
        .await
        .expect("blob")
        .is_none());
}
on_both!(ranges_limits_and_blobs);

async fn seq_over_i64_is_refused(store: Store) {
    store
        .create_session(&new_session("s", "d", 0))
        .await
        .expect("create");
    let r = store.commit_frames(&[frame("s", u64::MAX)]).await;
    assert!(
        matches!(r, Err(groundstation::Error::InvalidArgument(_))),
        "{r:?}"
    );
}
on_both!(seq_over_i64_is_refused);
