//! The error type of gs-geo.

/// What can go wrong geo-referencing.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeoError {
    /// A fix or position that is not a place on Earth.
    #[error("invalid position: {0}")]
    InvalidPosition(String),
}
