//! 2D boxes and detections in image coordinates (pixels).

use serde::{Deserialize, Serialize};

/// An axis-aligned box: left, top, width, height in pixels (JSON `{x, y, w, h}`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "BBoxForm")]
pub struct BBox {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

/// The JSON forms a box is read from: `{x, y, w, h}` (the one it is written in) and `[x, y,
/// w, h]` (kept readable for records stored before boxes had one shape).
#[derive(Deserialize)]
#[serde(untagged)]
enum BBoxForm {
    Fields { x: f64, y: f64, w: f64, h: f64 },
    Array([f64; 4]),
}

impl From<BBoxForm> for BBox {
    fn from(f: BBoxForm) -> Self {
        match f {
            BBoxForm::Fields { x, y, w, h } | BBoxForm::Array([x, y, w, h]) => Self { x, y, w, h },
        }
    }
}

impl BBox {
    /// A box from left, top, width, height.
    pub fn new(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { x, y, w, h }
    }

    /// Area in square pixels (0 for degenerate boxes).
    pub fn area(&self) -> f64 {
        self.w.max(0.0) * self.h.max(0.0)
    }

    /// Centre point.
    pub fn center(&self) -> (f64, f64) {
        (self.x + self.w / 2.0, self.y + self.h / 2.0)
    }

    /// Intersection over union with another box.
    pub fn iou(&self, o: &BBox) -> f64 {
        let ix = (self.x + self.w).min(o.x + o.w) - self.x.max(o.x);
        let iy = (self.y + self.h).min(o.y + o.h) - self.y.max(o.y);
        if ix <= 0.0 || iy <= 0.0 {
            return 0.0;
        }
        let inter = ix * iy;
        let union = self.area() + o.area() - inter;
        if union <= 0.0 {
            0.0
        } else {
            inter / union
        }
    }

    /// True when every field is finite and the size is positive.
    pub fn is_valid(&self) -> bool {
        [self.x, self.y, self.w, self.h]
            .iter()
            .all(|v| v.is_finite())
            && self.w > 0.0
            && self.h > 0.0
    }
}

/// A detection in the colour image, with where it came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection2D {
    /// The box.
    pub bbox: BBox,
    /// Detector confidence (detector-specific scale; higher is more certain).
    pub score: f64,
    /// Which detector produced it (e.g. "motion", "hog", "cascade", "external").
    pub source: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_is_written_as_fields_and_read_from_fields_or_an_array() {
        let b = BBox::new(1.0, 2.0, 3.0, 4.0);
        let json = serde_json::to_value(b).expect("json");
        assert_eq!(
            json,
            serde_json::json!({"x": 1.0, "y": 2.0, "w": 3.0, "h": 4.0})
        );
        assert_eq!(serde_json::from_value::<BBox>(json).expect("fields"), b);
        let old = serde_json::json!([1.0, 2.0, 3.0, 4.0]);
        assert_eq!(serde_json::from_value::<BBox>(old).expect("array"), b);
        assert!(serde_json::from_value::<BBox>(serde_json::json!([1.0, 2.0])).is_err());
    }

    #[test]
    fn iou_of_identical_and_disjoint_boxes() {
        let a = BBox::new(0.0, 0.0, 10.0, 10.0);
        assert!((a.iou(&a) - 1.0).abs() < 1e-12);
        assert_eq!(a.iou(&BBox::new(20.0, 0.0, 5.0, 5.0)), 0.0);
        let b = BBox::new(5.0, 0.0, 10.0, 10.0);
        assert!((a.iou(&b) - 50.0 / 150.0).abs() < 1e-12);
    }
}
