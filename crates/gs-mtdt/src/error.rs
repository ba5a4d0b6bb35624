//! The crate's one error type, shared by the 2D and 3D pipelines.

/// Result with the crate error.
pub type Result<T, E = MtdtError> = std::result::Result<T, E>;

/// Everything detection and tracking can fail with.
#[derive(Debug, thiserror::Error)]
pub enum MtdtError {
    /// An OpenCV call failed.
    #[error("opencv: {0}")]
    OpenCv(String),
    /// A configuration value is out of range or a model file is missing.
    #[error("config: {0}")]
    Config(String),
    /// A model file is missing, unreadable, corrupt or refused by OpenCV.
    #[error("model {}: {reason}; fetch it with `{fetch}`", path.display())]
    Model {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        reason: String,
        /// The command that fetches it.
        fetch: String,
    },
    /// The input (frame, detections, matrix) is malformed.
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

impl From<opencv::Error> for MtdtError {
    fn from(e: opencv::Error) -> Self {
        MtdtError::OpenCv(e.to_string())
    }
}

impl From<gs_core::CoreError> for MtdtError {
    fn from(e: gs_core::CoreError) -> Self {
        MtdtError::InvalidInput(e.to_string())
    }
}
