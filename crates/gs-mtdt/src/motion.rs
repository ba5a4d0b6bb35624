//! Motion detector (thesis Ch. 4): Gaussian-mixture background subtraction, morphology,
//! hole filling and connected components with area, centroid and box.

use crate::{MtdtError, Result};
use gs_core::BBox;
use opencv::core::{Mat, Point, Ptr, Scalar, Size, Vector, BORDER_CONSTANT, CV_32S};
use opencv::imgproc;
use opencv::prelude::*;
use opencv::video::{self, BackgroundSubtractorMOG2};
use serde::{Deserialize, Serialize};

/// MOG2's label of a pixel it believes is shadow.
const MOG2_SHADOW_LABEL: f64 = 127.0;
/// Foreground label written into the binary mask.
const FG: f64 = 255.0;
/// MOG2's default variance threshold (squared Mahalanobis distance to a component).
const MOG2_VAR_THRESHOLD: f64 = 16.0;
/// Let MOG2 choose its learning rate from the history length.
const AUTO_LEARNING_RATE: f64 = -1.0;

/// Parameters of the motion detector; `Default` is the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MotionConfig {
    /// Gaussians per pixel.
    pub n_gaussians: i32,
    /// Training frames (MOG2 history).
    pub history: i32,
    /// Minimum weight fraction of the background components.
    pub background_ratio: f64,
    /// Opening kernel side (removes speckle).
    pub open_kernel: i32,
    /// Closing kernel side (joins a person's parts).
    pub close_kernel: i32,
    /// Minimum blob area in full-resolution pixels.
    pub min_area: f64,
    /// Mark shadows and drop them from the foreground (not in the thesis).
    pub detect_shadows: bool,
    /// Scale the frame is processed at (1 = full resolution; kernels and area follow it).
    pub scale: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            n_gaussians: 3,
            history: 40,
            background_ratio: 0.7,
            open_kernel: 3,
            close_kernel: 15,
            min_area: 400.0,
            detect_shadows: false,
            scale: 1.0,
        }
    }
}

/// A connected foreground region in full-resolution pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Bounding box.
    pub bbox: BBox,
    /// Centroid of its pixels.
    pub centroid: (f64, f64),
    /// Pixel count (full-resolution pixels).
    pub area: f64,
}

/// GMM background subtraction followed by blob extraction.
pub struct MotionDetector {
    cfg: MotionConfig,
    mog: Ptr<BackgroundSubtractorMOG2>,
    open_k: Mat,
    close_k: Mat,
    mask: Mat,
}

fn odd_at_least_one(v: f64) -> i32 {
    let k = v.round().max(1.0) as i32;
    if k % 2 == 0 {
        k + 1
    } else {
        k
    }
}

impl MotionDetector {
    /// A detector with a fresh background model.
    pub fn new(cfg: MotionConfig) -> Result<Self> {
        if !(cfg.scale > 0.0 && cfg.scale <= 1.0) || cfg.history < 1 || cfg.n_gaussians < 1 {
            return Err(MtdtError::Config(format!(
                "motion config out of range: {cfg:?}"
            )));
        }
        let mut mog = video::create_background_subtractor_mog2(
            cfg.history,
            MOG2_VAR_THRESHOLD,
            cfg.detect_shadows,
        )?;
        mog.set_n_mixtures(cfg.n_gaussians)?;
        mog.set_background_ratio(cfg.background_ratio)?;
        let kernel = |side: i32| {
            let k = odd_at_least_one(side as f64 * cfg.scale);
            imgproc::get_structuring_element(
                imgproc::MORPH_ELLIPSE,
                Size::new(k, k),
                Point::new(-1, -1),
            )
        };
        Ok(Self {
            open_k: kernel(cfg.open_kernel)?,
            close_k: kernel(cfg.close_kernel)?,
            cfg,
            mog,
            mask: Mat::default(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &MotionConfig {
        &self.cfg
    }

    /// The last cleaned binary foreground mask (at the processing scale).
    pub fn mask(&self) -> &Mat {
        &self.mask
    }

    /// Updates the background with a BGR frame and returns its foreground blobs.
    pub fn detect(&mut self, bgr: &Mat) -> Result<Vec<Blob>> {
        let s = self.cfg.scale;
        let small;
        let input = if s < 1.0 {
            let mut m = Mat::default();
            imgproc::resize(bgr, &mut m, Size::new(0, 0), s, s, imgproc::INTER_AREA)?;
            small = m;
            &small
        } else {
            bgr
        };
        let mut raw = Mat::default();
        video::BackgroundSubtractorMOG2Trait::apply(
            &mut self.mog,
            input,
            &mut raw,
            AUTO_LEARNING_RATE,
        )?;
        // Shadows (127) become background: only confident foreground (255) stays.
        let mut fg = Mat::default();
        opencv::core::compare(
            &raw,
            &Scalar::all(MOG2_SHADOW_LABEL),
            &mut fg,
            opencv::core::CMP_GT,
        )?;
        let mut opened = Mat::default();
        let border = imgproc::morphology_default_border_value()?;
        imgproc::morphology_ex(
            &fg,
            &mut opened,
            imgproc::MORPH_OPEN,
            &self.open_k,
            Point::new(-1, -1),
            1,
            BORDER_CONSTANT,
            border,
        )?;
        let mut closed = Mat::default();
        imgproc::morphology_ex(
            &opened,
            &mut closed,
            imgproc::MORPH_CLOSE,
            &self.close_k,
            Point::new(-1, -1),
            1,
            BORDER_CONSTANT,
            border,
        )?;
        fill_holes(&mut closed)?;
        let blobs = blobs_of(&closed, s, self.cfg.min_area)?;
        self.mask = closed;
        Ok(blobs)
    }
}

/// Fills every hole of a binary mask by redrawing its outer contours filled.
fn fill_holes(mask: &mut Mat) -> Result<()> {
    let mut contours: Vector<Vector<Point>> = Vector::new();
    imgproc::find_contours(
        mask,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_SIMPLE,
        Point::new(0, 0),
    )?;
    imgproc::draw_contours(
        mask,
        &contours,
        -1,
        Scalar::all(FG),
        imgproc::FILLED,
        imgproc::LINE_8,
        &opencv::core::no_array(),
        i32::MAX,
        Point::new(0, 0),
    )?;
    Ok(())
}

/// Connected components of `mask` (at `scale`) with at least `min_area` full-res pixels.
fn blobs_of(mask: &Mat, scale: f64, min_area: f64) -> Result<Vec<Blob>> {
    let mut labels = Mat::default();
    let mut stats = Mat::default();
    let mut centroids = Mat::default();
    let n = imgproc::connected_components_with_stats(
        mask,
        &mut labels,
        &mut stats,
        &mut centroids,
        8,
        CV_32S,
    )?;
    let area_scale = 1.0 / (scale * scale);
    let mut out = Vec::new();
    // Label 0 is the background.
    for i in 1..n {
        let stat = |c: i32| stats.at_2d::<i32>(i, c).map(|v| *v as f64);
        let area = stat(imgproc::CC_STAT_AREA)? * area_scale;
        if area < min_area {
            continue;
        }
        let bbox = BBox::new(
            stat(imgproc::CC_STAT_LEFT)? / scale,
            stat(imgproc::CC_STAT_TOP)? / scale,
            stat(imgproc::CC_STAT_WIDTH)? / scale,
            stat(imgproc::CC_STAT_HEIGHT)? / scale,
        );
        let cx = *centroids.at_2d::<f64>(i, 0)? / scale;
        let cy = *centroids.at_2d::<f64>(i, 1)? / scale;
        out.push(Blob {
            bbox,
            centroid: (cx, cy),
            area,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Rect, CV_8UC3};

    /// A static noisy background with filled rectangles drawn at `rects`.
    fn frame(rects: &[Rect], seed: u64) -> Mat {
        let (w, h) = (320, 240);
        let mut s = seed;
        let mut data = vec![0u8; w * h * 3];
        for (i, px) in data.iter_mut().enumerate() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = ((s >> 60) as i32) - 8; // +-8 grey levels
            let base = 90 + ((i / 3) % w) as i32 / 8; // a gentle gradient
            *px = (base + noise).clamp(0, 255) as u8;
        }
        let flat = Mat::from_slice(&data).expect("mat");
        let mut m = flat
            .reshape(3, h as i32)
            .expect("reshape")
            .try_clone()
            .expect("clone");
        assert_eq!(m.typ(), CV_8UC3);
        for r in rects {
            imgproc::rectangle(
                &mut m,
                *r,
                Scalar::new(230.0, 40.0, 200.0, 0.0),
                imgproc::FILLED,
                imgproc::LINE_8,
                0,
            )
            .expect("draw");
        }
        m
    }

    #[test]
    fn finds_moving_rectangles_with_right_centroids_and_min_area() {
        let mut det = MotionDetector::new(MotionConfig::default()).expect("detector");
        for i in 0..40 {
            det.detect(&frame(&[], i)).expect("train");
        }
        let mut last = Vec::new();
        for t in 0..5 {
            let big = Rect::new(40 + 4 * t, 60, 30, 60); // 1800 px
            let other = Rect::new(200, 100 + 3 * t, 40, 40); // 1600 px
            let tiny = Rect::new(150, 200, 12, 12); // 144 px < 400
            last = det
                .detect(&frame(&[big, other, tiny], 100 + t as u64))
                .expect("detect");
        }
        assert_eq!(last.len(), 2, "{last:?}");
        let mut c: Vec<_> = last.iter().map(|b| b.centroid).collect();
        c.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Last frame: big at x 56..86, y 60..120; other at x 200..240, y 112..152.
        assert!(
            (c[0].0 - 70.5).abs() < 2.0 && (c[0].1 - 89.5).abs() < 2.0,
            "{c:?}"
        );
        assert!(
            (c[1].0 - 219.5).abs() < 2.0 && (c[1].1 - 131.5).abs() < 2.0,
            "{c:?}"
        );
        assert!(last.iter().all(|b| b.area >= 400.0));
    }

    #[test]
    fn half_scale_reports_full_resolution_geometry() {
        let cfg = MotionConfig {
            scale: 0.5,
            ..MotionConfig::default()
        };
        let mut det = MotionDetector::new(cfg).expect("detector");
        for i in 0..40 {
            det.detect(&frame(&[], i)).expect("train");
        }
        let blobs = det
            .detect(&frame(&[Rect::new(100, 80, 40, 80)], 77))
            .expect("detect");
        assert_eq!(blobs.len(), 1, "{blobs:?}");
        let b = blobs[0];
        assert!(
            (b.centroid.0 - 120.0).abs() < 3.0 && (b.centroid.1 - 120.0).abs() < 3.0,
            "{b:?}"
        );
        assert!((b.area - 3200.0).abs() < 400.0, "{b:?}");
    }

    #[test]
    fn rejects_bad_config() {
        assert!(MotionDetector::new(MotionConfig {
            scale: 0.0,
            ..MotionConfig::default()
        })
        .is_err());
    }
}
