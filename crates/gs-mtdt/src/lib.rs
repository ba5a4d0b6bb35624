//! Multi-target detection and tracking of people (thesis Ch. 3-5): motion and person
//! detectors, constant-velocity Kalman filters, Hungarian assignment and track management.
//! Pure algorithms: plain data and config in, plain data out.

pub mod appearance;
pub mod assign;
pub mod camera_motion;
pub mod camshift;
pub mod cascade;
pub mod error;
pub mod flow;
pub mod frame_gap;
pub mod head_pose;
pub mod hog;
pub mod kalman;
pub mod learned;
pub mod motion;
pub mod mtdt2d;
pub mod people3d;
pub mod posture;
pub mod reid;
pub mod report;
pub mod skeleton;
pub mod skeleton_depth;
pub mod tracker2d;
pub mod upper_body;
pub mod weak;

pub use assign::{assign, Assignment};
pub use error::{MtdtError, Result};
pub use mtdt2d::{DetectorKind, FrameResult, Mtdt2d, Mtdt2dConfig};
pub use tracker2d::{
    TrackEvent, TrackEventKind, TrackState, Tracker2d, TrackerConfig, REFERENCE_FPS,
};
