//! TUM trajectory text: `timestamp tx ty tz qx qy qz qw` per line, '#' comments, spaces or tabs
//! (a trailing tab is fine). Poses are T_world_cam.

use super::text::{data_lines, numbers, read_text, write_text};
use crate::{EvalError, Result};
use gs_core::pose::{pose_from_tum, pose_to_tum};
use gs_core::Pose;
use std::fmt::Write;
use std::path::Path;

/// Fields of a TUM trajectory line.
const TUM_FIELDS: usize = 8;

/// A pose with its timestamp (seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPose {
    /// Timestamp, seconds.
    pub timestamp: f64,
    /// T_world_cam.
    pub pose: Pose,
}

impl StampedPose {
    /// The tracked poses of a SLAM trajectory (`(timestamp ns, pose or lost)`), lost ones left
    /// out.
    pub fn tracked(trajectory: impl IntoIterator<Item = (i64, Option<Pose>)>) -> Vec<Self> {
        trajectory
            .into_iter()
            .filter_map(|(t, p)| {
                p.map(|pose| Self {
                    timestamp: t as f64 * 1e-9,
                    pose,
                })
            })
            .collect()
    }
}

/// Parses TUM trajectory text; `path` only names the source in errors.
pub fn parse_tum(text: &str, path: &Path) -> Result<Vec<StampedPose>> {
    data_lines(text)
        .map(|(line, fields)| {
            let v = numbers(&fields, TUM_FIELDS, path, line)?;
            let pose = pose_from_tum([v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]])
                .map_err(|e| EvalError::parse(path, line, e.to_string()))?;
            if !v[0].is_finite() {
                return Err(EvalError::parse(path, line, "non-finite timestamp"));
            }
            Ok(StampedPose {
                timestamp: v[0],
                pose,
            })
        })
        .collect()
}

/// Reads a TUM trajectory file.
pub fn read_tum(path: &Path) -> Result<Vec<StampedPose>> {
    parse_tum(&read_text(path)?, path)
}

/// Formats poses as TUM text (full precision; timestamps with 6 decimals as the TUM tools).
pub fn format_tum(poses: &[StampedPose]) -> String {
    let mut out = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for p in poses {
        let v = pose_to_tum(&p.pose);
        // Writing into a String cannot fail.
        let _ = writeln!(
            out,
            "{:.6} {} {} {} {} {} {} {}",
            p.timestamp, v[0], v[1], v[2], v[3], v[4], v[5], v[6]
        );
    }
    out
}

/// Writes poses as a TUM trajectory file.
pub fn write_tum(path: &Path, poses: &[StampedPose]) -> Result<()> {
    write_text(path, &format_tum(poses))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_tabs_comments_and_round_trips() {
        let text = "# comment\n1.5\t1\t2\t3\t0\t0\t0\t1\t\n2.25 0 0 0 0 0 0.7071068 0.7071068\n";
        let poses = parse_tum(text, Path::new("t")).expect("valid");
        assert_eq!(poses.len(), 2);
        assert_eq!(poses[0].timestamp, 1.5);
        assert_eq!(poses[0].pose.translation.vector.x, 1.0);
        assert!((poses[1].pose.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        let back = parse_tum(&format_tum(&poses), Path::new("t")).expect("valid");
        assert_eq!(back.len(), 2);
        assert!((back[1].pose.to_matrix() - poses[1].pose.to_matrix()).norm() < 1e-12);
        assert!(parse_tum("1 2 3\n", Path::new("t")).is_err());
    }
}
