//! SLAM storage: frames' reference keyframes, map versions (optimised keyframe poses), the
//! trajectory and cached map products.

use super::rows::KeyframeMetaRow;
use super::BeginWrite;
use super::{from_json, on_pool, to_i64, to_u64, Blob, KeyframeMeta, KeyframePose, Store};
use chrono::{DateTime, Utc};

/// Inserts a map version with `$poses` (`&[KeyframePose]`) inside the open transaction `$tx`
/// and points the keyframes at it; evaluates to the new version (i64).
macro_rules! insert_map_version {
    ($tx:ident, $session:expr, $source:expr, $at:expr, $poses:expr) => {{
        let session: &str = $session;
        let poses: &[$crate::store::KeyframePose] = $poses;
        let version: i64 = sqlx::query_scalar(
            "INSERT INTO map_versions (session_id, source, created_at) VALUES ($1, $2, $3) \
             RETURNING id",
        )
        .bind(session)
        .bind($source)
        .bind($at)
        .fetch_one(&mut *$tx)
        .await?;
        for p in poses {
            let kf = $crate::store::to_i64(p.kf_id, "kf_id")?;
            sqlx::query(
                "INSERT INTO keyframe_poses (session_id, version, kf_id, pose) \
                 VALUES ($1, $2, $3, $4)",
            )
            .bind(session)
            .bind(version)
            .bind(kf)
            .bind($crate::store::to_json(&p.pose)?)
            .execute(&mut *$tx)
            .await?;
            sqlx::query(
                "UPDATE keyframes SET map_version = $1 WHERE session_id = $2 AND kf_id = $3",
            )
            .bind(version)
            .bind(session)
            .bind(kf)
            .execute(&mut *$tx)
            .await?;
        }
        version
    }};
}
pub(crate) use insert_map_version;

/// Inserts `$f.outputs.slam` of the frame `$seq` inside the open transaction `$tx`; expanded
/// by `insert_outputs` after the keyframe so a map version can point at it.
macro_rules! insert_slam_outputs {
    ($tx:ident, $f:expr, $seq:expr) => {{
        let f: &$crate::store::FrameRecord = $f;
        let slam = &f.outputs.slam;
        if let Some(r) = &slam.reference {
            sqlx::query(
                "INSERT INTO frame_refs (session_id, seq, kf_id, relative) VALUES ($1, $2, $3, $4)",
            )
            .bind(&f.session_id)
            .bind($seq)
            .bind($crate::store::to_i64(r.kf_id, "kf_id")?)
            .bind($crate::store::to_json(&r.relative)?)
            .execute(&mut *$tx)
            .await?;
        }
        for k in &slam.keyframe_features {
            sqlx::query("UPDATE keyframes SET features = $1 WHERE session_id = $2 AND kf_id = $3")
                .bind(&k.features)
                .bind(&f.session_id)
                .bind($crate::store::to_i64(k.kf_id, "kf_id")?)
                .execute(&mut *$tx)
                .await?;
        }
        if !slam.map_update.is_empty() {
            $crate::store::slam::insert_map_version!(
                $tx,
                &f.session_id,
                "backend",
                f.received_at,
                &slam.map_update
            );
        }
    }};
}
pub(crate) use insert_slam_outputs;

/// One frame of the stored trajectory, as tracked.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRow {
    /// Sequence number.
    pub seq: u64,
    /// Capture time, nanoseconds.
    pub timestamp_ns: i64,
    /// T_world_cam at tracking time, TUM order; None when lost.
    pub pose: Option<[f64; 7]>,
    /// Tracking state.
    pub tracking_state: super::TrackingState,
    /// Reference keyframe and T_kf_cam, when stored.
    pub reference: Option<(u64, [f64; 7])>,
}

/// The size of a session's map now (the numbers of a "map" event).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapSummary {
    /// Newest map version (0 before the first optimisation).
    pub version: u64,
    /// Stored keyframes.
    pub keyframes: u64,
    /// Stored loop-closure edges.
    pub loops: u64,
}

/// A keyframe's images at its latest pose (what the map is built from).
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeImages {
    /// Keyframe id.
    pub kf_id: u64,
    /// The frame it was made from.
    pub seq: u64,
    /// Latest T_world_cam, TUM order.
    pub pose: [f64; 7],
    /// Colour, JPEG.
    pub color_jpeg: Vec<u8>,
    /// Depth, 16-bit PNG.
    pub depth_png: Vec<u8>,
}

#[derive(sqlx::FromRow)]
struct TrajectoryDbRow {
    seq: i64,
    timestamp_ns: i64,
    pose: Option<String>,
    tracking_state: String,
    kf_id: Option<i64>,
    relative: Option<String>,
}

#[derive(sqlx::FromRow)]
struct KeyframeImagesRow {
    kf_id: i64,
    seq: i64,
    pose: String,
    color_jpeg: Vec<u8>,
    depth_png: Vec<u8>,
}

/// Latest pose of each keyframe: the pose of the version it points at, else its own (a macro
/// so `concat!` keeps the SQL a static string).
macro_rules! latest_keyframes {
    () => {
        " FROM keyframes k LEFT JOIN keyframe_poses p ON p.session_id = k.session_id \
         AND p.kf_id = k.kf_id AND p.version = k.map_version WHERE k.session_id = $1 \
         ORDER BY k.kf_id"
    };
}

impl Store {
    /// Every frame SLAM ran on, in seq order, with its tracked pose and reference keyframe.
    pub async fn trajectory(&self, session_id: &str) -> crate::Result<Vec<TrajectoryRow>> {
        let rows: Vec<TrajectoryDbRow> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT f.seq, f.timestamp_ns, f.pose, f.tracking_state, r.kf_id, r.relative \
                 FROM frames f LEFT JOIN frame_refs r ON r.session_id = f.session_id \
                 AND r.seq = f.seq WHERE f.session_id = $1 AND f.tracking_state IS NOT NULL \
                 ORDER BY f.seq",
            )
            .bind(session_id)
            .fetch_all(pool)
            .await?
        });
        rows.into_iter()
            .map(|r| {
                let reference = match (r.kf_id, r.relative) {
                    (Some(k), Some(rel)) => {
                        Some((to_u64(k, "kf_id")?, from_json(&rel, "relative")?))
                    }
                    _ => None,
                };
                Ok(TrajectoryRow {
                    seq: to_u64(r.seq, "seq")?,
                    timestamp_ns: r.timestamp_ns,
                    pose: r
                        .pose
                        .as_deref()
                        .map(|p| from_json(p, "pose"))
                        .transpose()?,
                    tracking_state: super::TrackingState::parse(&r.tracking_state)?,
                    reference,
                })
            })
            .collect()
    }

    /// The session's keyframes at their latest poses, by id.
    pub async fn latest_keyframes(&self, session_id: &str) -> crate::Result<Vec<KeyframeMeta>> {
        const SQL: &str = concat!(
            "SELECT k.kf_id, k.seq, k.map_version, COALESCE(p.pose, k.pose) AS pose",
            latest_keyframes!()
        );
        let rows: Vec<KeyframeMetaRow> = on_pool!(self, |pool| {
            sqlx::query_as(SQL).bind(session_id).fetch_all(pool).await?
        });
        rows.into_iter().map(KeyframeMetaRow::into_meta).collect()
    }

    /// The session's keyframes with their images at their latest poses, by id.
    pub async fn keyframe_images(&self, session_id: &str) -> crate::Result<Vec<KeyframeImages>> {
        const SQL: &str = concat!(
            "SELECT k.kf_id, k.seq, COALESCE(p.pose, k.pose) AS pose, k.color_jpeg, k.depth_png",
            latest_keyframes!()
        );
        let rows: Vec<KeyframeImagesRow> = on_pool!(self, |pool| {
            sqlx::query_as(SQL).bind(session_id).fetch_all(pool).await?
        });
        rows.into_iter()
            .map(|r| {
                Ok(KeyframeImages {
                    kf_id: to_u64(r.kf_id, "kf_id")?,
                    seq: to_u64(r.seq, "seq")?,
                    pose: from_json(&r.pose, "pose")?,
                    color_jpeg: r.color_jpeg,
                    depth_png: r.depth_png,
                })
            })
            .collect()
    }

    /// The session's newest map version (0 before the first optimisation).
    pub async fn latest_map_version(&self, session_id: &str) -> crate::Result<u64> {
        let v: Option<i64> = on_pool!(self, |pool| {
            sqlx::query_scalar("SELECT MAX(id) FROM map_versions WHERE session_id = $1")
                .bind(session_id)
                .fetch_one(pool)
                .await?
        });
        v.map(|v| to_u64(v, "map version"))
            .transpose()
            .map(Option::unwrap_or_default)
    }

    /// The session's newest map version with its keyframe and loop-edge counts.
    pub async fn map_summary(&self, session_id: &str) -> crate::Result<MapSummary> {
        let (keyframes, loops): (i64, i64) = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT (SELECT COUNT(*) FROM keyframes WHERE session_id = $1), \
                 (SELECT COUNT(*) FROM pose_graph_edges WHERE session_id = $1 AND kind = 'loop')",
            )
            .bind(session_id)
            .fetch_one(pool)
            .await?
        });
        Ok(MapSummary {
            version: self.latest_map_version(session_id).await?,
            keyframes: to_u64(keyframes, "keyframe count")?,
            loops: to_u64(loops, "loop count")?,
        })
    }

    /// Stores `poses` as a new map version of the session (a job's optimisation); returns it.
    pub async fn insert_map_version(
        &self,
        session_id: &str,
        poses: &[KeyframePose],
        at: DateTime<Utc>,
    ) -> crate::Result<u64> {
        let v: i64 = on_pool!(self, |pool| {
            let mut tx = pool.begin_write().await?;
            let v = insert_map_version!(tx, session_id, "job", at, poses);
            tx.commit().await?;
            v
        });
        to_u64(v, "map version")
    }

    /// A cached map product ("ply", "pcd", "occupancy") of one map version.
    pub async fn get_map_product(
        &self,
        session_id: &str,
        version: u64,
        format: &str,
    ) -> crate::Result<Option<Blob>> {
        let version = to_i64(version, "map version")?;
        let row: Option<(String, Vec<u8>)> = on_pool!(self, |pool| {
            sqlx::query_as(
                "SELECT mime, data FROM maps WHERE session_id = $1 AND version = $2 \
                 AND format = $3",
            )
            .bind(session_id)
            .bind(version)
            .bind(format)
            .fetch_optional(pool)
            .await?
        });
        Ok(row.map(|(mime, data)| Blob { mime, data }))
    }

    /// Caches (or replaces) a map product of one map version.
    pub async fn put_map_product(
        &self,
        session_id: &str,
        version: u64,
        format: &str,
        blob: &Blob,
        at: DateTime<Utc>,
    ) -> crate::Result<()> {
        let version = to_i64(version, "map version")?;
        on_pool!(self, |pool| {
            sqlx::query(
                "INSERT INTO maps (session_id, version, created_at, format, mime, data) \
                 VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (session_id, version, format) \
                 DO UPDATE SET created_at = excluded.created_at, mime = excluded.mime, \
                 data = excluded.data",
            )
            .bind(session_id)
            .bind(version)
            .bind(at)
            .bind(format)
            .bind(&blob.mime)
            .bind(&blob.data)
            .execute(pool)
            .await?;
        });
        Ok(())
    }
}
