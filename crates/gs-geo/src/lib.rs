//! Geo-referencing for the SAR map: WGS84 fixes to and from a local East-North-Up frame, a
//! session's local map (SLAM or odometry) aligned to its GPS track, person sightings merged
//! into finds across drones, and the formats SAR planning tools import (GeoJSON, KML, GPX).
//! Pure maths and text; no I/O.

pub mod align;
mod disagree;
pub mod enu;
pub mod error;
pub mod export;
pub mod finds;
pub mod ground;
mod shift;
pub mod track;
mod trail;

pub use align::{AlignConfig, AlignKind, Alignment, GpsAligner};
pub use enu::EnuFrame;
pub use error::GeoError;
pub use finds::{confirmed, Find, FindChange, FindMerger, MergeConfig, Sighting};
pub use ground::{cut_off_below, ground_pixel, intersect_ground, GroundConfig, GroundHit};
pub use track::{GpsTrack, TrackConfig};
