//! The error type of gs-sim.

use std::path::PathBuf;

/// What can go wrong configuring the simulator, rendering or writing a sequence.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A configuration value that cannot describe a simulation.
    #[error("invalid simulator config: {0}")]
    InvalidConfig(String),
    /// A frame index past the end of the sequence.
    #[error("frame index {index} out of range (sequence has {len} frames)")]
    IndexOutOfRange {
        /// The requested index.
        index: usize,
        /// The number of frames.
        len: usize,
    },
    /// A core type refused the rendered data.
    #[error(transparent)]
    Core(#[from] gs_core::CoreError),
    /// Writing a file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Encoding an image failed.
    #[error("cannot encode {path}: {message}")]
    Encode {
        /// The image file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
}
