//! The simulator's people ground truth, `people.txt`: one line per visible person and frame,
//! `timestamp frame_index id head_x head_y head_z box_left box_top box_w box_h visibility`
//! ('#' comments; head centre in metres in the world frame, as crates/gs-sim/README.md
//! says; box in pixels; visibility in [0, 1]).

use super::text::{data_lines, integral, numbers, read_text};
use crate::mot3d::Point3Row;
use crate::Result;
use gs_core::BBox;
use nalgebra::Point3;
use std::path::Path;

/// Fields of a people.txt line.
const PEOPLE_FIELDS: usize = 11;

/// One person in one frame of the simulator's ground truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonRow {
    /// Capture time, seconds.
    pub timestamp: f64,
    /// Frame index in the sequence.
    pub frame: i64,
    /// Person id.
    pub id: i64,
    /// Head centre, metres, world frame (the simulator writes world coordinates).
    pub head: Point3<f64>,
    /// Box in the colour image, pixels.
    pub bbox: BBox,
    /// Visible fraction of the person, 0..1.
    pub visibility: f64,
}

impl PersonRow {
    /// The row as a 3D MOT ground-truth entry.
    pub fn to_point3(&self) -> Point3Row {
        Point3Row {
            frame: self.frame,
            id: self.id,
            head: self.head,
        }
    }
}

/// Parses people.txt text; `path` only names the source in errors.
pub fn parse_people(text: &str, path: &Path) -> Result<Vec<PersonRow>> {
    data_lines(text)
        .map(|(line, fields)| {
            let v = numbers(&fields, PEOPLE_FIELDS, path, line)?;
            Ok(PersonRow {
                timestamp: v[0],
                frame: integral(v[1], "frame_index", path, line)?,
                id: integral(v[2], "id", path, line)?,
                head: Point3::new(v[3], v[4], v[5]),
                bbox: BBox::new(v[6], v[7], v[8], v[9]),
                visibility: v[10],
            })
        })
        .collect()
}

/// Reads a people.txt file.
pub fn read_people(path: &Path) -> Result<Vec<PersonRow>> {
    parse_people(&read_text(path)?, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_people_rows() {
        let text =
            "# timestamp frame id hx hy hz l t w h vis\n0.1 3 7 0.5 -1.2 4.0 10 20 30 90 0.75\n";
        let rows = parse_people(text, Path::new("p")).expect("valid");
        assert_eq!(rows.len(), 1);
        let r = rows[0];
        assert_eq!((r.frame, r.id, r.visibility), (3, 7, 0.75));
        assert_eq!(r.to_point3().head, Point3::new(0.5, -1.2, 4.0));
        assert_eq!(r.bbox.h, 90.0);
        assert!(parse_people("0.1 3 7 0.5\n", Path::new("p")).is_err());
    }
}
