//! PNG plots (plotters, bitmap backend) from plain data: box positions over time per track,
//! top-down trajectories (estimate against ground truth) and top-down 3D people tracks.

pub mod topdown;
pub mod track_positions;

pub use topdown::{plot_tracks3d_topdown, plot_trajectory_topdown, Plane, Track3d};
pub use track_positions::{plot_track_positions, series_from_mot, TrackSeries};

use crate::EvalError;
use std::path::Path;

/// Caption font size, pixels.
const CAPTION_FONT: u32 = 24;
/// Axis label font size, pixels.
const LABEL_FONT: u32 = 16;
/// Room for axis labels, pixels.
const LABEL_AREA: u32 = 50;
/// Fraction of the data range added on each side.
const RANGE_PAD: f64 = 0.05;
/// Outer margin, pixels.
const MARGIN: u32 = 12;

/// Maps any plotters error to this crate's error, naming the output file.
fn plot_err(path: &Path, e: impl std::fmt::Display) -> EvalError {
    EvalError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// A [lo, hi] range covering `values` with a margin; a unit range around a single value.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { (hi - lo) * RANGE_PAD } else { 0.5 };
    (lo - pad, hi + pad)
}
