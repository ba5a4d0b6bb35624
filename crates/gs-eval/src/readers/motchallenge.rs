//! MOTChallenge text: `frame, id, left, top, width, height, conf, x, y, z` (comma or space
//! separated; py-motmetrics' `load_motchallenge`). Frames are 1-based; boxes in pixels.

use super::text::{data_lines, integral, numbers, read_text};
use crate::{EvalError, Result};
use gs_core::BBox;
use std::fmt::Write;
use std::path::Path;

/// Columns a MOTChallenge row needs (frame, id and the box).
const MIN_FIELDS: usize = 6;
/// Value written for unused columns.
const UNUSED: f64 = -1.0;

/// One row of a MOTChallenge file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotRow {
    /// Frame number (1-based in MOTChallenge).
    pub frame: i64,
    /// Object or track id (-1 for anonymous detections).
    pub id: i64,
    /// The box: left, top, width, height in pixels.
    pub bbox: BBox,
    /// Confidence; in ground truth the "consider" flag (0 = ignore). 1 when the column is absent.
    pub confidence: f64,
    /// Columns 8-10 (world x, y, z in MOT15; class, visibility in MOT16); -1 when absent.
    pub extra: [f64; 3],
}

/// Parses MOTChallenge text; `path` only names the source in errors.
pub fn parse_mot(text: &str, path: &Path) -> Result<Vec<MotRow>> {
    data_lines(text)
        .map(|(line, fields)| {
            let v = numbers(&fields, MIN_FIELDS, path, line)?;
            let bbox = BBox::new(v[2], v[3], v[4], v[5]);
            if ![bbox.x, bbox.y, bbox.w, bbox.h]
                .iter()
                .all(|f| f.is_finite())
            {
                return Err(EvalError::parse(path, line, "non-finite box"));
            }
            let col = |k: usize, default: f64| v.get(k).copied().unwrap_or(default);
            Ok(MotRow {
                frame: integral(v[0], "frame", path, line)?,
                id: integral(v[1], "id", path, line)?,
                bbox,
                confidence: col(6, 1.0),
                extra: [col(7, UNUSED), col(8, UNUSED), col(9, UNUSED)],
            })
        })
        .collect()
}

/// Reads a MOTChallenge file.
pub fn read_mot(path: &Path) -> Result<Vec<MotRow>> {
    parse_mot(&read_text(path)?, path)
}

/// Formats rows as MOTChallenge text, one `frame,id,left,top,width,height,conf,x,y,z` per line.
pub fn format_mot(rows: &[MotRow]) -> String {
    let mut out = String::with_capacity(rows.len() * 48);
    for r in rows {
        // Writing into a String cannot fail.
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            r.frame,
            r.id,
            r.bbox.x,
            r.bbox.y,
            r.bbox.w,
            r.bbox.h,
            r.confidence,
            r.extra[0],
            r.extra[1],
            r.extra[2]
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_comma_and_space_separated_rows_and_round_trips() {
        let text = "1,3,10.5,20,30,40,1,-1,-1,-1\n\n2 4 1 2 3 4 0.5\n";
        let rows = parse_mot(text, Path::new("t")).expect("valid");
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].frame, rows[0].id), (1, 3));
        assert_eq!(rows[0].bbox, BBox::new(10.5, 20.0, 30.0, 40.0));
        assert_eq!(rows[1].confidence, 0.5);
        assert_eq!(rows[1].extra, [-1.0; 3]);
        let back = parse_mot(&format_mot(&rows), Path::new("t")).expect("valid");
        assert_eq!(back, rows);
    }

    #[test]
    fn rejects_short_or_non_numeric_rows() {
        let err = parse_mot("1,2,3\n", Path::new("f.txt")).expect_err("short");
        assert!(err.to_string().contains("f.txt:1"), "{err}");
        assert!(parse_mot("1,2,a,4,5,6,1\n", Path::new("f")).is_err());
        assert!(parse_mot("1.5,2,3,4,5,6,1\n", Path::new("f")).is_err());
    }
}
