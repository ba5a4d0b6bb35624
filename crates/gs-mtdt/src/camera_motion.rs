//! Whether the camera is still: the median motion of corners over the whole (downscaled)
//! frame between consecutive frames, by the same Lucas-Kanade flow that follows boxes. A
//! still background dominates the corners even with people walking, so the median stays near
//! zero; a moving camera moves them all. Background subtraction assumes a still camera; the
//! `Auto` detector uses it only while this says so.

use crate::flow::{BoxFlow, FlowConfig};
use crate::tracker2d::ImageMotion;
use crate::Result;
use gs_core::BBox;
use opencv::core::{Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Camera-motion parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CameraMotionConfig {
    /// Width of the image the corners are followed in, pixels (its height keeps the aspect).
    pub width: i32,
    /// Corners followed over the whole frame.
    pub corners: i32,
    /// Frames over which the camera's drift is summed (about the background model's memory).
    pub window: usize,
    /// The camera comes to rest when it drifted at most this over the whole window,
    /// full-resolution pixels. Measured: PETS09's mast camera drifts ~0.05 px per 10 frames
    /// (per-frame median 0.005 px), the simulator's slowest flight ~1.8 px.
    pub rest_drift_px: f64,
    /// ... and counts as moving again beyond this drift over the window, or this motion in
    /// one frame (hysteresis, so a camera at rest does not flap).
    pub move_drift_px: f64,
}

impl Default for CameraMotionConfig {
    fn default() -> Self {
        Self {
            width: 320,
            corners: 100,
            window: 10,
            rest_drift_px: 0.5,
            move_drift_px: 1.0,
        }
    }
}

/// Follows the camera's motion frame to frame.
pub struct CameraMotion {
    cfg: CameraMotionConfig,
    flow: BoxFlow,
    /// The last `window` frames' shifts (full-resolution pixels).
    shifts: VecDeque<(f64, f64, f64)>,
    still: bool,
    /// The last frame's motion of the image (full resolution), when measured.
    last: Option<ImageMotion>,
}

impl CameraMotion {
    /// A camera that counts as moving until a window of frames at rest was seen.
    pub fn new(cfg: CameraMotionConfig) -> Self {
        let flow = BoxFlow::new(FlowConfig {
            max_corners: cfg.corners,
            ..FlowConfig::default()
        });
        Self {
            cfg,
            flow,
            shifts: VecDeque::new(),
            still: false,
            last: None,
        }
    }

    /// Takes the next BGR frame; true while the camera is at rest.
    pub fn update(&mut self, bgr: &Mat) -> Result<bool> {
        let (w, h) = (bgr.cols(), bgr.rows());
        if w <= 0 || h <= 0 {
            self.moving();
            return Ok(false);
        }
        let width = self.cfg.width.clamp(8, w.max(8));
        let height = ((f64::from(h) * f64::from(width) / f64::from(w)).round() as i32).max(8);
        let mut small = Mat::default();
        imgproc::resize(
            bgr,
            &mut small,
            Size::new(width, height),
            0.0,
            0.0,
            imgproc::INTER_AREA,
        )?;
        let whole = BBox::new(0.0, 0.0, f64::from(width), f64::from(height));
        let to_full = f64::from(w) / f64::from(width);
        let moved = self
            .flow
            .advance(&small, &[whole])?
            .first()
            .copied()
            .flatten();
        self.last = moved
            .map(|b| ImageMotion {
                centre: (f64::from(w) / 2.0, f64::from(h) / 2.0),
                dx: (b.x + b.w / 2.0 - whole.w / 2.0) * to_full,
                dy: (b.y + b.h / 2.0 - whole.h / 2.0) * to_full,
                scale: b.w / whole.w,
            })
            .filter(|m| {
                m.dx.is_finite() && m.dy.is_finite() && m.scale.is_finite() && m.scale > 0.0
            });
        // The shift of the frame's centre, and how far its edge moved with the zoom.
        let half = f64::from(w.max(h)) / 2.0;
        let shift = self
            .last
            .map(|m| (m.dx, m.dy, (m.scale - 1.0).abs() * half));
        let Some(s) = shift else {
            // No corners to follow: nothing says the camera is at rest.
            self.moving();
            return Ok(false);
        };
        if self.shifts.len() == self.cfg.window.max(1) {
            self.shifts.pop_front();
        }
        self.shifts.push_back(s);
        let (dx, dy, grow) = self
            .shifts
            .iter()
            .fold((0.0, 0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1, a.2 + s.2));
        let drift = dx.hypot(dy).max(grow.abs());
        let step = s.0.hypot(s.1).max(s.2);
        if self.still {
            if drift > self.cfg.move_drift_px || step > self.cfg.move_drift_px {
                self.moving();
            }
        } else if self.shifts.len() >= self.cfg.window.max(1) && drift <= self.cfg.rest_drift_px {
            self.still = true;
        }
        Ok(self.still)
    }

    /// How the image moved since the last frame (None: not measured).
    pub fn last_motion(&self) -> Option<ImageMotion> {
        self.last
    }

    /// The camera moves: the window starts again.
    fn moving(&mut self) {
        self.still = false;
        self.shifts.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{self, Rect, Scalar};

    /// A 320x240 frame of scattered blocks shifted right by `dx` pixels, with a white block at
    /// `block_x` (a person walking on a still background).
    fn frame(dx: i32, block_x: i32) -> Mat {
        let mut m = Mat::new_rows_cols_with_default(240, 320, core::CV_8UC3, Scalar::all(40.0))
            .expect("mat");
        for i in 0..80 {
            let (x, y) = ((i * 53) % 300 + dx, (i * 97) % 220);
            let side = 8 + (i * 7) % 14;
            let v = f64::from((i * 71) % 200 + 55);
            imgproc::rectangle(
                &mut m,
                Rect::new(x, y, side, side),
                Scalar::new(v, 255.0 - v, v / 2.0, 0.0),
                -1,
                imgproc::LINE_8,
                0,
            )
            .expect("texture");
        }
        imgproc::rectangle(
            &mut m,
            Rect::new(block_x, 80, 30, 80),
            Scalar::all(255.0),
            -1,
            imgproc::LINE_8,
            0,
        )
        .expect("block");
        m
    }

    #[test]
    fn a_still_camera_with_a_walker_settles_and_a_pan_does_not() {
        let cfg = CameraMotionConfig::default();
        let mut still = CameraMotion::new(cfg.clone());
        let seen: Vec<bool> = (0..16)
            .map(|i| still.update(&frame(0, 40 + 6 * i)).expect("update"))
            .collect();
        // The first frame has nothing to compare with; a full window of rest follows.
        let settle = cfg.window;
        assert!(seen[..settle].iter().all(|s| !s), "{seen:?}");
        assert!(seen[settle..].iter().all(|s| *s), "{seen:?}");
        let mut pan = CameraMotion::new(cfg);
        let panned: Vec<bool> = (0..16)
            .map(|i| pan.update(&frame(4 * i, 100)).expect("update"))
            .collect();
        assert!(panned.iter().all(|s| !s), "{panned:?}");
    }
}
