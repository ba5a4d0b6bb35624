//! The error type of gs-core.

/// What can go wrong building core values from outside data.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoreError {
    /// Camera intrinsics that cannot describe a camera.
    #[error("invalid intrinsics: {0}")]
    InvalidIntrinsics(String),
    /// An image whose buffer does not match its declared size.
    #[error("invalid image: {0}")]
    InvalidImage(String),
    /// A pose that is not a rigid transform (NaN, zero quaternion).
    #[error("invalid pose: {0}")]
    InvalidPose(String),
    /// A GNSS fix outside the Earth (latitude, longitude or altitude out of range, NaN).
    #[error("invalid gps fix: {0}")]
    InvalidGeo(String),
    /// A camera attitude or height above ground that is NaN or out of range.
    #[error("invalid attitude: {0}")]
    InvalidAttitude(String),
    /// A conversion to or from OpenCV failed.
    #[error("opencv: {0}")]
    OpenCv(String),
}
