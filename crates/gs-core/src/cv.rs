//! Conversions between core images and OpenCV `Mat` (feature `opencv`).

use crate::{ColorImage, CoreError, DepthImage};
use opencv::core::{Mat, CV_16UC1, CV_8UC3};
use opencv::prelude::*;

fn cv_err(e: opencv::Error) -> CoreError {
    CoreError::OpenCv(e.to_string())
}

/// Copies an RGB image into a BGR `Mat` (OpenCV's channel order).
pub fn color_to_bgr_mat(img: &ColorImage) -> Result<Mat, CoreError> {
    let mut bgr = Vec::with_capacity(img.data.len());
    for px in img.data.chunks_exact(3) {
        bgr.extend_from_slice(&[px[2], px[1], px[0]]);
    }
    let flat = Mat::from_slice(&bgr).map_err(cv_err)?;
    let m = flat.reshape(3, img.height as i32).map_err(cv_err)?;
    m.try_clone().map_err(cv_err)
}

/// Copies a BGR `Mat` (CV_8UC3) into an RGB image.
pub fn bgr_mat_to_color(m: &Mat) -> Result<ColorImage, CoreError> {
    if m.typ() != CV_8UC3 {
        return Err(CoreError::OpenCv(format!(
            "expected CV_8UC3, got type {}",
            m.typ()
        )));
    }
    let m = if m.is_continuous() {
        m.clone()
    } else {
        m.try_clone().map_err(cv_err)?
    };
    let bytes = m.data_bytes().map_err(cv_err)?;
    let mut rgb = Vec::with_capacity(bytes.len());
    for px in bytes.chunks_exact(3) {
        rgb.extend_from_slice(&[px[2], px[1], px[0]]);
    }
    ColorImage::new(m.cols() as u32, m.rows() as u32, rgb)
}

/// Copies a depth image into a CV_16UC1 `Mat` of raw units.
pub fn depth_to_mat(d: &DepthImage) -> Result<Mat, CoreError> {
    let flat = Mat::from_slice(&d.data).map_err(cv_err)?;
    let m = flat.reshape(1, d.height as i32).map_err(cv_err)?;
    let out = m.try_clone().map_err(cv_err)?;
    debug_assert_eq!(out.typ(), CV_16UC1);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn color_round_trip_swaps_channels() {
        let img = ColorImage::new(2, 1, vec![10, 20, 30, 40, 50, 60]).expect("size");
        let m = color_to_bgr_mat(&img).expect("mat");
        assert_eq!(m.rows(), 1);
        assert_eq!(m.cols(), 2);
        assert_eq!(m.data_bytes().expect("bytes")[0], 30);
        assert_eq!(bgr_mat_to_color(&m).expect("back"), img);
    }
}
