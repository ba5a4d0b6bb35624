//! Core types shared by every groundstation crate: frames, the camera model, poses,
//! detections and ids. Pure data and maths; no I/O.

pub mod attitude;
pub mod camera;
#[cfg(feature = "opencv")]
pub mod cv;
pub mod detection;
pub mod error;
pub mod geo;
#[cfg(any(test, feature = "proptest"))]
pub mod hostile;
pub mod ids;
pub mod image;
pub mod pose;
pub mod thread;

pub use attitude::{CameraAttitude, HeightAgl};
pub use camera::{Distortion, Intrinsics};
pub use detection::{BBox, Detection2D};
pub use error::CoreError;
pub use geo::GeoFix;
pub use ids::{KeyFrameId, TrackId};
pub use image::{ColorImage, DepthImage, RgbdFrame};
pub use pose::Pose;
pub use thread::thread_nice;
