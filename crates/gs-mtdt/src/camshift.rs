//! Hue-histogram CAMShift (thesis Ch. 3): a person's hue histogram is back-projected on the
//! frame and OpenCV's CAMShift moves the window to the mode of that colour probability.

use crate::Result;
use opencv::core::{self, Mat, Rect, Scalar, TermCriteria, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use opencv::video;
use serde::{Deserialize, Serialize};

/// OpenCV's 8-bit hue range (degrees / 2).
const HUE_RANGE: f32 = 180.0;
/// Largest 8-bit value (upper bound of the saturation / value mask).
const BYTE_MAX: f64 = 255.0;
/// Back-projection maximum (histograms are scaled to 0..255).
const BACKPROJECT_MAX: f64 = 255.0;

/// CAMShift parameters (hue histogram and mean-shift stopping rule).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CamShiftConfig {
    /// Hue bins of the model.
    pub hue_bins: i32,
    /// Pixels less saturated than this carry no reliable hue and are ignored.
    pub min_saturation: f64,
    /// Pixels darker than this carry no reliable hue and are ignored.
    pub min_value: f64,
    /// Mean-shift iterations at most.
    pub max_iterations: i32,
    /// Mean-shift stops when the window moves less than this, pixels.
    pub epsilon: f64,
}

impl Default for CamShiftConfig {
    fn default() -> Self {
        Self {
            hue_bins: 16,
            min_saturation: 60.0,
            min_value: 32.0,
            max_iterations: 10,
            epsilon: 1.0,
        }
    }
}

/// A target's hue histogram (scaled to 0..255 for back-projection).
pub struct HueModel {
    hist: Mat,
}

/// Builds hue models and follows them with CAMShift on HSV frames.
pub struct CamShift {
    cfg: CamShiftConfig,
}

impl CamShift {
    /// A tracker with `cfg`.
    pub fn new(cfg: CamShiftConfig) -> Self {
        Self { cfg }
    }

    /// The configuration in use.
    pub fn config(&self) -> &CamShiftConfig {
        &self.cfg
    }

    /// Mask of the pixels whose hue is meaningful.
    fn hue_mask(&self, hsv: &Mat) -> Result<Mat> {
        let mut mask = Mat::default();
        core::in_range(
            hsv,
            &Scalar::new(0.0, self.cfg.min_saturation, self.cfg.min_value, 0.0),
            &Scalar::new(f64::from(HUE_RANGE), BYTE_MAX, BYTE_MAX, 0.0),
            &mut mask,
        )?;
        Ok(mask)
    }

    /// The hue model of `window` in an HSV frame; `None` when the window is outside the
    /// frame or holds no coloured pixel.
    pub fn model(&self, hsv: &Mat, window: Rect) -> Result<Option<HueModel>> {
        let Some(window) = inside(window, hsv) else {
            return Ok(None);
        };
        let roi = Mat::roi(hsv, window)?.try_clone()?;
        let mask = self.hue_mask(&roi)?;
        if core::count_non_zero(&mask)? == 0 {
            return Ok(None);
        }
        let mut images: Vector<Mat> = Vector::new();
        images.push(roi);
        let mut hist = Mat::default();
        imgproc::calc_hist(
            &images,
            &Vector::from_slice(&[0]),
            &mask,
            &mut hist,
            &Vector::from_slice(&[self.cfg.hue_bins.max(1)]),
            &Vector::from_slice(&[0.0, HUE_RANGE]),
            false,
        )?;
        let mut scaled = Mat::default();
        core::normalize(
            &hist,
            &mut scaled,
            0.0,
            BACKPROJECT_MAX,
            core::NORM_MINMAX,
            -1,
            &core::no_array(),
        )?;
        Ok(Some(HueModel { hist: scaled }))
    }

    /// Moves `window` to where the model's colour is in this HSV frame; `None` when the
    /// colour is not found around it.
    pub fn follow(&self, hsv: &Mat, model: &HueModel, window: Rect) -> Result<Option<Rect>> {
        let Some(mut window) = inside(window, hsv) else {
            return Ok(None);
        };
        let mut images: Vector<Mat> = Vector::new();
        images.push(hsv.try_clone()?);
        let mut prob = Mat::default();
        imgproc::calc_back_project(
            &images,
            &Vector::from_slice(&[0]),
            &model.hist,
            &mut prob,
            &Vector::from_slice(&[0.0, HUE_RANGE]),
            1.0,
        )?;
        let mask = self.hue_mask(hsv)?;
        let mut masked = Mat::default();
        core::bitwise_and(&prob, &mask, &mut masked, &core::no_array())?;
        if core::count_non_zero(&Mat::roi(&masked, window)?)? == 0 {
            return Ok(None);
        }
        let criteria = TermCriteria::new(
            core::TermCriteria_COUNT + core::TermCriteria_EPS,
            self.cfg.max_iterations,
            self.cfg.epsilon,
        )?;
        video::cam_shift(&masked, &mut window, criteria)?;
        Ok(inside(window, hsv))
    }
}

/// `r` clipped to the image, `None` when nothing is left.
fn inside(r: Rect, img: &Mat) -> Option<Rect> {
    let c = r & Rect::new(0, 0, img.cols(), img.rows());
    (c.width > 0 && c.height > 0).then_some(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Point, CV_8UC3};

    /// A grey BGR frame with a red disc and a blue disc; returned as HSV.
    fn frame(red: Point, blue: Point) -> Mat {
        let mut m =
            Mat::new_rows_cols_with_default(240, 320, CV_8UC3, Scalar::all(100.0)).expect("mat");
        for (c, bgr) in [(red, (20.0, 20.0, 220.0)), (blue, (220.0, 40.0, 20.0))] {
            imgproc::circle(
                &mut m,
                c,
                15,
                Scalar::new(bgr.0, bgr.1, bgr.2, 0.0),
                imgproc::FILLED,
                imgproc::LINE_8,
                0,
            )
            .expect("draw");
        }
        let mut hsv = Mat::default();
        imgproc::cvt_color_def(&m, &mut hsv, imgproc::COLOR_BGR2HSV).expect("hsv");
        hsv
    }

    #[test]
    fn follows_a_moving_coloured_blob_and_ignores_the_other_colour() {
        let cs = CamShift::new(CamShiftConfig::default());
        let start = Point::new(60, 120);
        let blue = Point::new(200, 120);
        let first = frame(start, blue);
        let model = cs
            .model(&first, Rect::new(45, 105, 30, 30))
            .expect("model")
            .expect("red pixels");
        let mut window = Rect::new(45, 105, 30, 30);
        let mut centre = start;
        for t in 1..=20 {
            // 4 px a frame to the right and 1 down, towards the blue disc's row.
            centre = Point::new(start.x + 4 * t, start.y + t);
            let hsv = frame(centre, blue);
            window = cs
                .follow(&hsv, &model, window)
                .expect("camshift")
                .expect("found");
        }
        let (cx, cy) = (
            window.x as f64 + window.width as f64 / 2.0,
            window.y as f64 + window.height as f64 / 2.0,
        );
        assert!(
            (cx - centre.x as f64).abs() < 3.0 && (cy - centre.y as f64).abs() < 3.0,
            "window {window:?}, disc at {centre:?}"
        );
        assert!(window.width < 50, "{window:?} spread onto the blue disc");
    }

    #[test]
    fn grey_window_has_no_model_and_lost_colour_is_not_found() {
        let cs = CamShift::new(CamShiftConfig::default());
        let hsv = frame(Point::new(60, 120), Point::new(200, 120));
        assert!(cs
            .model(&hsv, Rect::new(100, 10, 30, 30))
            .expect("model")
            .is_none());
        let model = cs
            .model(&hsv, Rect::new(45, 105, 30, 30))
            .expect("model")
            .expect("red");
        let far = cs
            .follow(&hsv, &model, Rect::new(250, 10, 30, 30))
            .expect("camshift");
        assert!(far.is_none());
        assert!(cs
            .model(&hsv, Rect::new(400, 400, 10, 10))
            .expect("model")
            .is_none());
    }
}
