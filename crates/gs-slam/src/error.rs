//! The one error type of gs-slam.

use thiserror::Error;

/// Everything that can go wrong inside the SLAM crate.
#[derive(Debug, Error)]
pub enum SlamError {
    /// An OpenCV call failed.
    #[error("opencv: {0}")]
    OpenCv(#[from] opencv::Error),
    /// A gs-core conversion failed.
    #[error("core: {0}")]
    Core(#[from] gs_core::CoreError),
    /// A point set cannot determine a rigid transform (too few or collinear points).
    #[error("degenerate point set: {0}")]
    Degenerate(String),
    /// Not enough data to do the job (points, matches, keyframes).
    #[error("not enough data: {0}")]
    NotEnough(String),
    /// The input does not describe a usable frame or request.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The kd-tree could not be built.
    #[error("kd-tree: {0}")]
    KdTree(String),
    /// Encoding a map product (PNG) failed.
    #[error("encoding: {0}")]
    Encode(String),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, SlamError>;
