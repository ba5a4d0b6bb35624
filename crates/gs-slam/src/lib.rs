//! Keyframe-based RGB-D visual SLAM (thesis Ch. 6): features with depth, RANSAC + Umeyama,
//! generalised ICP, frame-to-model tracking, loop closure, SE(3) pose-graph optimisation and
//! map products. Pure: plain data in, plain data out.

pub mod backend;
pub mod block_sparse;
pub mod cloud;
pub mod config;
pub mod dense;
pub mod error;
pub mod features;
pub mod frontend;
pub mod icp;
pub mod keyframes;
pub mod loop_closure;
pub mod map;
pub mod mask;
pub mod matching;
pub mod motion;
pub mod octree;
pub mod places;
pub mod pose_graph;
pub mod pyramid;
pub mod rigid;
pub mod system;
pub mod threaded;

pub use config::SlamConfig;
pub use error::{Result, SlamError};
pub use frontend::{TrackOutput, TrackingState};
pub use system::Slam;
pub use threaded::{BackendSync, ThreadedSlam};
