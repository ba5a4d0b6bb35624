//! Simulated RGB-D drone flight through a textured indoor room with walking people.
//!
//! Ray-cast colour (RGB8) and depth (u16, Kinect-like noise) with exact ground truth:
//! camera pose, each person's head position and 2D box with visibility, and the floor
//! plane. World frame: z up, floor z = 0; camera frame: x right, y down, z forward (TUM).
//! See README.md for the file formats `write_tum` produces.

pub mod config;
pub mod error;
pub mod geometry;
pub mod noise;
pub mod onboard;
pub mod person;
mod posture;
pub mod presets;
mod presets_aerial;
mod presets_aerial_holdout;
mod presets_field;
mod presets_field_holdout;
mod presets_holdout;
mod presets_postures;
mod presets_tuned_flights;
pub mod render;
pub mod scene;
pub mod simulator;
pub mod texture;
pub mod trajectory;
pub mod tum;

pub use config::{
    Appearance, BlockSpec, ClothPattern, DepthNoise, GeoSpec, Light, PersonSpec, Posture, RoomSpec,
    SimConfig,
};
pub use error::SimError;
pub use onboard::OnboardDetector;
pub use presets_aerial::aerial_geo;
pub use scene::BlockKind;
pub use simulator::{PersonTruth, SimFrame, Simulator};
pub use trajectory::Trajectory;
pub use tum::{write_tum, write_tum_prefix};
