//! Evaluation for groundstation: CLEAR MOT and IDF1 (2D boxes as py-motmetrics' MOTChallenge
//! evaluation, 3D head positions), ATE and RPE as evo computes them, dataset readers and plots.
//!
//! Pure: plain data in, plain data out; the only I/O is reading or writing files the caller names.

pub mod assign;
pub mod error;
pub mod idf1;
pub mod mot;
pub mod mot2d;
pub mod mot3d;
pub mod plots;
pub mod readers;
pub mod stats;
pub mod trajectory;

pub use error::EvalError;
pub use mot::{MotAccumulator, MotMetrics};
pub use mot2d::{evaluate_mot_challenge, Mot2dConfig};
pub use mot3d::{evaluate_mot3d, Mot3dConfig, Point3Row};
pub use trajectory::{evaluate_trajectory, TrajectoryConfig, TrajectoryMetrics};

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, EvalError>;
