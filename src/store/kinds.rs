//! The closed sets of names the store keeps as text and the API shows (track kinds, states,
//! edge kinds, tracking states, job kinds): one enum each, with its stored name, its serde
//! name and its OpenAPI schema all from one list.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// An enum whose every variant has one stored / JSON name: `as_str`, `parse` (the stored
/// text back; an unknown name in the database is an internal error naming the column), `ALL`.
macro_rules! named_enum {
    ($(#[$doc:meta])* $name:ident, $what:literal { $($(#[$vdoc:meta])* $variant:ident = $text:tt,)+ }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
        pub enum $name {
            $($(#[$vdoc])* #[serde(rename = $text)] $variant,)+
        }

        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant,)+];

            /// The stored and JSON name.
            pub fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }

            /// The value of a stored name.
            pub fn parse(s: &str) -> crate::Result<Self> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|v| v.as_str() == s)
                    .ok_or_else(|| {
                        crate::Error::Internal(format!(concat!("unknown ", $what, " {:?} in the database"), s))
                    })
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }
    };
}

named_enum! {
    /// The life-cycle state of a session.
    SessionStatus, "session status" {
        /// Frames may be streamed.
        Open = "open",
        /// Closed by the drone.
        Closed = "closed",
        /// The stream ended without a close (e.g. lost link or a server restart).
        Interrupted = "interrupted",
    }
}

named_enum! {
    /// A job's life-cycle state.
    JobStatus, "job status" {
        /// Accepted, not started.
        Queued = "queued",
        /// Running.
        Running = "running",
        /// Finished; `result` holds what it made.
        Done = "done",
        /// Failed; `error` says why.
        Failed = "failed",
    }
}

named_enum! {
    /// The kind of a track (and of a detection).
    TrackKind, "track kind" {
        /// Image-plane (2D) tracks.
        TwoD = "2d",
        /// Camera- and map-frame (3D) tracks.
        ThreeD = "3d",
    }
}

named_enum! {
    /// A track's life-cycle status (its summary row).
    TrackStatus, "track status" {
        /// Seen, not yet confirmed as a person (never served as a live person).
        Tentative = "tentative",
        /// Confirmed as a person.
        Confirmed = "confirmed",
        /// Confirmed, and its detection is lost for now (predicted).
        Lost = "lost",
        /// Ended.
        Deleted = "deleted",
    }
}

named_enum! {
    /// A track's state in one frame.
    TrackState, "track state" {
        /// Matched a detection in this frame.
        Visible = "visible",
        /// 2D: no detection this frame, the box is the tracker's prediction.
        Predicted = "predicted",
        /// Seen, not (yet) confirmed as a person in this frame.
        Tentative = "tentative",
        /// 2D: a gap closed later by re-detection (the box is interpolated).
        Bridged = "bridged",
        /// 3D: not seen this frame, expected behind something.
        Occluded = "occluded",
        /// Not seen for a while.
        Lost = "lost",
        /// Ended.
        Deleted = "deleted",
    }
}

named_enum! {
    /// A pose-graph edge's kind.
    EdgeKind, "edge kind" {
        /// Between consecutive keyframes (tracking).
        Odometry = "odometry",
        /// A loop closure.
        Loop = "loop",
    }
}

named_enum! {
    /// SLAM's tracking state of a frame.
    TrackingState, "tracking state" {
        /// The first frame: the map starts here.
        Initializing = "initializing",
        /// Tracked against the map.
        Ok = "ok",
        /// Found again after being lost.
        Relocalized = "relocalized",
        /// Not tracked.
        Lost = "lost",
    }
}

named_enum! {
    /// What a job does.
    JobKind, "job kind" {
        /// Pose-graph optimisation over the stored edges from the latest poses: a new map
        /// version.
        Reoptimize = "reoptimize",
        /// Rebuilds the map products (PLY, PCD, occupancy) of the latest map version.
        RebuildMap = "rebuild_map",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_serde_and_parsed_names_agree() {
        for k in TrackState::ALL {
            let json = serde_json::to_value(k).expect("serialise");
            assert_eq!(json, k.as_str());
            assert_eq!(TrackState::parse(k.as_str()).expect("parse"), *k);
            let back: TrackState = serde_json::from_value(json).expect("deserialise");
            assert_eq!(back, *k);
        }
        assert_eq!(serde_json::to_value(TrackKind::TwoD).expect("json"), "2d");
        assert_eq!(JobKind::RebuildMap.to_string(), "rebuild_map");
    }

    #[test]
    fn an_unknown_stored_name_is_an_error_naming_it() {
        let e = TrackStatus::parse("zombie").expect_err("unknown");
        assert!(e.to_string().contains("track status \"zombie\""), "{e}");
    }
}
