//! Keypoints and descriptors (ORB or SIFT via OpenCV features2d) with their depth.

use crate::config::{FeatureConfig, FeatureKind};
use crate::Result;
use gs_core::{ColorImage, DepthImage, Intrinsics};
use nalgebra::{Point2, Point3};
use opencv::core::{Mat, Ptr, Vector, CV_32F, CV_8U};
use opencv::features2d::{Feature2D, ORB_ScoreType, ORB, SIFT};
use opencv::prelude::*;

/// ORB pyramid: scale step and levels (OpenCV defaults).
const ORB_SCALE: f32 = 1.2;
const ORB_LEVELS: i32 = 8;
/// ORB border and patch size, FAST threshold (OpenCV defaults).
const ORB_EDGE: i32 = 31;
const ORB_FAST: i32 = 20;
/// SIFT: layers per octave, contrast and edge thresholds, sigma (Lowe / OpenCV defaults, with a
/// lower contrast threshold for low-texture indoor scenes).
const SIFT_LAYERS: i32 = 3;
const SIFT_CONTRAST: f64 = 0.02;
const SIFT_EDGE: f64 = 10.0;
const SIFT_SIGMA: f64 = 1.6;

/// Descriptor rows as plain data (so keyframes stay `Send + Sync` and storable).
#[derive(Debug, Clone, PartialEq)]
pub enum Descriptors {
    /// Binary descriptors, `cols` bytes per row (ORB).
    Binary {
        /// Bytes per descriptor.
        cols: usize,
        /// Row-major bytes.
        data: Vec<u8>,
    },
    /// Float descriptors, `cols` floats per row (SIFT).
    Float {
        /// Floats per descriptor.
        cols: usize,
        /// Row-major floats.
        data: Vec<f32>,
    },
}

impl Descriptors {
    /// Number of descriptors.
    pub fn len(&self) -> usize {
        match self {
            Self::Binary { cols, data } => data.len() / (*cols).max(1),
            Self::Float { cols, data } => data.len() / (*cols).max(1),
        }
    }

    /// True without descriptors.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// As an OpenCV matrix (one row per descriptor).
    pub fn to_mat(&self) -> Result<Mat> {
        let n = self.len() as i32;
        Ok(match self {
            Self::Binary { data, .. } => Mat::from_slice(data)?.reshape(1, n)?.try_clone()?,
            Self::Float { data, .. } => Mat::from_slice(data)?.reshape(1, n)?.try_clone()?,
        })
    }

    /// Appends the rows of `other` (same kind) to `self`.
    pub fn extend(&mut self, other: &Descriptors) {
        match (self, other) {
            (Self::Binary { data, .. }, Self::Binary { data: o, .. }) => data.extend_from_slice(o),
            (Self::Float { data, .. }, Self::Float { data: o, .. }) => data.extend_from_slice(o),
            _ => {}
        }
    }

    /// An empty set of the same kind and width.
    pub fn empty_like(&self) -> Self {
        match self {
            Self::Binary { cols, .. } => Self::Binary {
                cols: *cols,
                data: Vec::new(),
            },
            Self::Float { cols, .. } => Self::Float {
                cols: *cols,
                data: Vec::new(),
            },
        }
    }
}

/// Features of one frame: only those with valid depth are kept.
#[derive(Debug, Clone)]
pub struct Features {
    /// Pixel positions.
    pub keypoints: Vec<Point2<f32>>,
    /// Camera-frame 3D points, metres.
    pub points: Vec<Point3<f64>>,
    /// One descriptor per keypoint.
    pub descriptors: Descriptors,
}

/// A configured OpenCV detector + descriptor.
pub struct FeatureExtractor {
    detector: Ptr<Feature2D>,
    cfg: FeatureConfig,
}

impl FeatureExtractor {
    /// Creates the detector named in `cfg`.
    pub fn new(cfg: &FeatureConfig) -> Result<Self> {
        let detector: Ptr<Feature2D> = match cfg.kind {
            FeatureKind::Orb => ORB::create(
                cfg.max_features,
                ORB_SCALE,
                ORB_LEVELS,
                ORB_EDGE,
                0,
                2,
                ORB_ScoreType::HARRIS_SCORE,
                ORB_EDGE,
                ORB_FAST,
            )?
            .into(),
            FeatureKind::Sift => SIFT::create(
                cfg.max_features,
                SIFT_LAYERS,
                SIFT_CONTRAST,
                SIFT_EDGE,
                SIFT_SIGMA,
            )?
            .into(),
        };
        Ok(Self {
            detector,
            cfg: cfg.clone(),
        })
    }

    /// Detects, describes and lifts features to 3D with the registered depth.
    pub fn extract(
        &mut self,
        color: &ColorImage,
        depth: &DepthImage,
        k: &Intrinsics,
    ) -> Result<Features> {
        let bgr = gs_core::cv::color_to_bgr_mat(color)?;
        let mut grey = Mat::default();
        opencv::imgproc::cvt_color_def(&bgr, &mut grey, opencv::imgproc::COLOR_BGR2GRAY)?;
        let f = self.cfg.downscale.max(1);
        if f > 1 {
            let mut small = Mat::default();
            let inv = 1.0 / f as f64;
            opencv::imgproc::resize(
                &grey,
                &mut small,
                opencv::core::Size::default(),
                inv,
                inv,
                opencv::imgproc::INTER_AREA,
            )?;
            grey = small;
        }
        let mut kps = Vector::<opencv::core::KeyPoint>::new();
        let mut desc = Mat::default();
        self.detector
            .detect_and_compute_def(&grey, &Mat::default(), &mut kps, &mut desc)?;
        // Pixel centres: x_full = (x_small + 0.5) * f - 0.5.
        let up = |x: f32| (x + 0.5) * f as f32 - 0.5;
        let cols = desc.cols().max(0) as usize;
        let mut keypoints = Vec::new();
        let mut points = Vec::new();
        let mut bin = Vec::new();
        let mut flt = Vec::new();
        let is_float = desc.depth() == CV_32F;
        for (i, kp) in kps.iter().enumerate() {
            let pt = kp.pt();
            let pt = opencv::core::Point2f::new(up(pt.x), up(pt.y));
            let (u, v) = (pt.x.round() as i64, pt.y.round() as i64);
            if u < 0 || v < 0 || u >= depth.width as i64 || v >= depth.height as i64 {
                continue;
            }
            let Some(z) = depth.metres(u as u32, v as u32) else {
                continue;
            };
            let z = z as f64;
            if z < self.cfg.min_depth || z > self.cfg.max_depth {
                continue;
            }
            keypoints.push(Point2::new(pt.x, pt.y));
            points.push(k.back_project(pt.x as f64, pt.y as f64, z));
            if is_float {
                flt.extend_from_slice(desc.at_row::<f32>(i as i32)?);
            } else if desc.depth() == CV_8U {
                bin.extend_from_slice(desc.at_row::<u8>(i as i32)?);
            }
        }
        let descriptors = if is_float {
            Descriptors::Float { cols, data: flt }
        } else {
            Descriptors::Binary { cols, data: bin }
        };
        Ok(Features {
            keypoints,
            points,
            descriptors,
        })
    }
}
