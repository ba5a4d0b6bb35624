//! Cheap box propagation between detector frames: corners inside each box are followed from
//! the previous frame with pyramidal Lucas-Kanade optical flow (checked forwards and
//! backwards), and the box moves by their median displacement and scales by the median
//! change of their spread.

use crate::Result;
use gs_core::BBox;
use opencv::core::{self, Mat, Point2f, Rect, Size, TermCriteria, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use opencv::video;
use serde::{Deserialize, Serialize};

/// Source label of propagated boxes.
pub const SOURCE: &str = "flow";

/// Optical-flow parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FlowConfig {
    /// Corners followed per box at most.
    pub max_corners: i32,
    /// Corner quality relative to the box's best corner.
    pub quality: f64,
    /// Minimum distance between corners, pixels.
    pub min_distance: f64,
    /// Lucas-Kanade window, pixels.
    pub window: i32,
    /// Pyramid levels above the image.
    pub levels: i32,
    /// Lucas-Kanade iterations at most.
    pub iterations: i32,
    /// Forward-backward error above which a corner is dropped, pixels.
    pub max_fb_error: f32,
    /// Fewer surviving corners than this: the box is not propagated.
    pub min_points: usize,
    /// Bounds of the per-frame scale change.
    pub scale_range: (f64, f64),
}

impl Default for FlowConfig {
    fn default() -> Self {
        Self {
            max_corners: 40,
            quality: 0.01,
            min_distance: 3.0,
            window: 15,
            levels: 2,
            iterations: 20,
            max_fb_error: 1.0,
            min_points: 5,
            scale_range: (0.9, 1.1),
        }
    }
}

/// Follows boxes from one frame to the next.
pub struct BoxFlow {
    cfg: FlowConfig,
    prev: Mat,
}

impl BoxFlow {
    /// A propagator with no previous frame.
    pub fn new(cfg: FlowConfig) -> Self {
        Self {
            cfg,
            prev: Mat::default(),
        }
    }

    /// Takes the next BGR frame: returns where each of `boxes` (in the previous frame) is now,
    /// `None` for a box that cannot be followed (no previous frame, too few corners).
    pub fn advance(&mut self, bgr: &Mat, boxes: &[BBox]) -> Result<Vec<Option<BBox>>> {
        let mut gray = Mat::default();
        imgproc::cvt_color_def(bgr, &mut gray, imgproc::COLOR_BGR2GRAY)?;
        let out = if self.prev.empty() || self.prev.size()? != gray.size()? {
            vec![None; boxes.len()]
        } else {
            boxes
                .iter()
                .map(|b| self.follow(&gray, b))
                .collect::<Result<_>>()?
        };
        self.prev = gray;
        Ok(out)
    }

    fn follow(&self, gray: &Mat, b: &BBox) -> Result<Option<BBox>> {
        let full = Rect::new(0, 0, gray.cols(), gray.rows());
        let r = Rect::new(b.x as i32, b.y as i32, b.w.ceil() as i32, b.h.ceil() as i32) & full;
        if r.width < 2 || r.height < 2 {
            return Ok(None);
        }
        let mut local = Vector::<Point2f>::new();
        let c = &self.cfg;
        imgproc::good_features_to_track(
            &Mat::roi(&self.prev, r)?,
            &mut local,
            c.max_corners,
            c.quality,
            c.min_distance,
            &core::no_array(),
            3,
            false,
            0.04,
        )?;
        let (ox, oy) = (r.x as f32, r.y as f32);
        let pts: Vector<Point2f> = local
            .iter()
            .map(|p| Point2f::new(p.x + ox, p.y + oy))
            .collect();
        if pts.len() < c.min_points {
            return Ok(None);
        }
        let fwd = self.lk(&self.prev, gray, &pts)?;
        let back_in: Vector<Point2f> = fwd.iter().map(|(p, _)| *p).collect();
        let back = self.lk(gray, &self.prev, &back_in)?;
        let pairs: Vec<(Point2f, Point2f)> = pts
            .iter()
            .zip(fwd.iter().zip(back.iter()))
            .filter(|(p0, ((_, ok_f), (pb, ok_b)))| {
                *ok_f && *ok_b && dist(*p0, *pb) <= c.max_fb_error
            })
            .map(|(p0, ((p1, _), _))| (p0, *p1))
            .collect();
        if pairs.len() < c.min_points {
            return Ok(None);
        }
        let dx = median(pairs.iter().map(|(a, b)| f64::from(b.x - a.x)).collect());
        let dy = median(pairs.iter().map(|(a, b)| f64::from(b.y - a.y)).collect());
        let mut ratios = Vec::new();
        for (i, (a0, a1)) in pairs.iter().enumerate() {
            for (b0, b1) in &pairs[i + 1..] {
                let d0 = dist(*a0, *b0);
                if d0 > 1.0 {
                    ratios.push(f64::from(dist(*a1, *b1) / d0));
                }
            }
        }
        let s = if ratios.is_empty() {
            1.0
        } else {
            median(ratios).clamp(c.scale_range.0, c.scale_range.1)
        };
        let (cx, cy) = b.center();
        let (w, h) = (b.w * s, b.h * s);
        Ok(Some(BBox::new(cx + dx - w / 2.0, cy + dy - h / 2.0, w, h)))
    }

    /// Lucas-Kanade from `a` to `b`: each point's new position and whether it was found.
    fn lk(&self, a: &Mat, b: &Mat, pts: &Vector<Point2f>) -> Result<Vec<(Point2f, bool)>> {
        let c = &self.cfg;
        let (mut next, mut status, mut err) = (
            Vector::<Point2f>::new(),
            Vector::<u8>::new(),
            Vector::<f32>::new(),
        );
        let criteria = TermCriteria::new(
            core::TermCriteria_COUNT + core::TermCriteria_EPS,
            c.iterations,
            0.03,
        )?;
        video::calc_optical_flow_pyr_lk(
            a,
            b,
            pts,
            &mut next,
            &mut status,
            &mut err,
            Size::new(c.window, c.window),
            c.levels,
            criteria,
            0,
            1e-4,
        )?;
        Ok(next
            .iter()
            .zip(status.iter())
            .map(|(p, s)| (p, s != 0))
            .collect())
    }
}

fn dist(a: Point2f, b: Point2f) -> f32 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Point, Scalar, CV_8UC3};

    /// A textured frame: a grid of small squares offset by (ox, oy).
    fn frame(ox: i32, oy: i32) -> Mat {
        let mut m =
            Mat::new_rows_cols_with_default(240, 320, CV_8UC3, Scalar::all(40.0)).expect("mat");
        for i in 0..12 {
            for j in 0..8 {
                let p = Point::new(100 + ox + i * 7 + (j % 3), 60 + oy + j * 13 + (i % 4));
                let r = Rect::new(p.x, p.y, 4, 5);
                let v = 120.0 + f64::from((i * 31 + j * 17) % 120);
                imgproc::rectangle(&mut m, r, Scalar::all(v), -1, imgproc::LINE_8, 0)
                    .expect("draw");
            }
        }
        m
    }

    #[test]
    fn a_box_follows_its_texture() {
        let mut f = BoxFlow::new(FlowConfig::default());
        let b = BBox::new(95.0, 55.0, 95.0, 115.0);
        assert_eq!(f.advance(&frame(0, 0), &[b]).expect("first"), vec![None]);
        let moved = f.advance(&frame(4, -3), &[b]).expect("second")[0].expect("followed");
        assert!((moved.x - (b.x + 4.0)).abs() < 1.0, "{moved:?}");
        assert!((moved.y - (b.y - 3.0)).abs() < 1.0, "{moved:?}");
        assert!((moved.w - b.w).abs() < 2.0, "{moved:?}");
        // A box over flat background has nothing to follow.
        let flat = BBox::new(250.0, 180.0, 40.0, 40.0);
        assert_eq!(
            f.advance(&frame(4, -3), &[flat]).expect("third"),
            vec![None]
        );
    }
}
