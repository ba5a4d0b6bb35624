//! Conversions between gs-slam's values and what the SLAM stage stores and acks: tracking
//! states, edges, poses in TUM order (renormalised), and the tolerances of storing a pose.

use crate::proto;
use crate::store::{EdgeKind as StoredEdge, EdgeRecord, TrackingState as StoredTracking};
use gs_core::pose::pose_to_tum;
use gs_core::Pose;
use gs_slam::pose_graph::{Edge, EdgeKind};
use gs_slam::TrackingState;

/// A keyframe pose that moved less than this since it was last stored is not stored again.
const POSE_EPS_M: f64 = 1e-4;
/// See [`POSE_EPS_M`], radians.
const POSE_EPS_RAD: f64 = 1e-4;

/// The stored and the acked tracking state of gs-slam's.
pub fn tracking_states(s: TrackingState) -> (StoredTracking, proto::TrackingState) {
    match s {
        TrackingState::Initialised => (
            StoredTracking::Initializing,
            proto::TrackingState::TrackingInitializing,
        ),
        TrackingState::Tracking => (StoredTracking::Ok, proto::TrackingState::TrackingOk),
        TrackingState::Relocalised => (
            StoredTracking::Relocalized,
            proto::TrackingState::TrackingRelocalized,
        ),
        TrackingState::Lost => (StoredTracking::Lost, proto::TrackingState::TrackingLost),
    }
}

/// The stored edge kind of gs-slam's.
pub fn stored_edge_kind(k: EdgeKind) -> StoredEdge {
    match k {
        EdgeKind::Odometry => StoredEdge::Odometry,
        EdgeKind::Loop => StoredEdge::Loop,
    }
}

/// gs-slam's edge kind of a stored one.
pub fn edge_kind_of(k: StoredEdge) -> EdgeKind {
    match k {
        StoredEdge::Odometry => EdgeKind::Odometry,
        StoredEdge::Loop => EdgeKind::Loop,
    }
}

pub(super) fn edge_record(e: &Edge, ids: &[(Pose, u64)]) -> Option<EdgeRecord> {
    if !finite(&e.measurement) || e.information.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(EdgeRecord {
        from_kf: ids.get(e.from)?.1,
        to_kf: ids.get(e.to)?.1,
        kind: stored_edge_kind(e.kind),
        relative: tum(&e.measurement),
        // nalgebra is column-major; the information matrix is symmetric, but store rows anyway.
        information: e.information.transpose().iter().copied().collect(),
    })
}

/// A pose as the protocol sends it (T_world_cam).
pub(crate) fn proto_pose(p: &Pose) -> proto::Pose {
    let [tx, ty, tz, qx, qy, qz, qw] = tum(p);
    proto::Pose {
        tx,
        ty,
        tz,
        qx,
        qy,
        qz,
        qw,
    }
}

/// A pose in TUM order with its quaternion renormalised (optimised poses drift off unit
/// length by about 1e-6, which a reader that renormalises would see as a different pose).
pub fn tum(p: &Pose) -> [f64; 7] {
    let mut p = *p;
    p.rotation.renormalize();
    pose_to_tum(&p)
}

/// True when every component of the pose is finite (a diverged estimate is never stored).
pub use gs_slam::threaded::finite;

/// True when `b` differs from `a` by more than the storage tolerance.
pub fn pose_moved(a: &Pose, b: &Pose) -> bool {
    let d = a.inverse() * b;
    d.translation.vector.norm() > POSE_EPS_M || d.rotation.angle() > POSE_EPS_RAD
}
