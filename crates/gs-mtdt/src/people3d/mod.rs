//! 3D people detection and tracking from RGB-D (thesis Ch. 5): ground plane, clusters,
//! head subclusters, multi-cue Bayesian fusion and 3D tracks with recovery.

pub mod appearance;
pub mod chain;
pub mod cloud;
pub mod cluster;
pub mod config;
pub mod cues;
pub mod detector;
pub mod fit;
pub mod fusion;
pub mod ground;
pub mod low;
pub mod proposal;
pub mod same_person;
pub mod subcluster;
pub mod tracker3d;
pub mod voxel;
pub mod voxel_index;

pub use chain::People3d;
pub use config::People3dConfig;
pub use detector::{FrameDetections, PeopleDetector, PersonDetection};
pub use ground::Plane;
pub use tracker3d::{Measurement3d, TrackState3d, TrackStatus, Tracker3d, Visibility};
