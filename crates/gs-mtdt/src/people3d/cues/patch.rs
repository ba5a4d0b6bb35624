//! Small image patches cut from the colour frame for the OpenCV cues, so no cue converts
//! the whole 640x480 frame.

use crate::{MtdtError, Result};
use gs_core::{BBox, ColorImage};
use opencv::core::Mat;
use opencv::prelude::*;

/// Bilinearly resamples `rect` of `img` (borders replicated) into an `out_w` x `out_h` BGR
/// `Mat` (OpenCV's channel order).
pub fn crop_resize_bgr(img: &ColorImage, rect: &BBox, out_w: i32, out_h: i32) -> Result<Mat> {
    let (ow, oh) = (out_w.max(1) as usize, out_h.max(1) as usize);
    let (iw, ih) = (img.width as usize, img.height as usize);
    if iw == 0 || ih == 0 {
        return Err(MtdtError::InvalidInput("empty colour image".into()));
    }
    // Source columns and weights are the same for every row: look them up once.
    let cols: Vec<(usize, usize, f32)> = (0..ow)
        .map(|c| tap(rect.x + (c as f64 + 0.5) * rect.w / ow as f64 - 0.5, iw))
        .collect();
    let mut buf = vec![0u8; ow * oh * 3];
    for (r, out_row) in buf.chunks_exact_mut(ow * 3).enumerate() {
        let (y0, y1, fy) = tap(rect.y + (r as f64 + 0.5) * rect.h / oh as f64 - 0.5, ih);
        let (row0, row1) = (&img.data[y0 * iw * 3..], &img.data[y1 * iw * 3..]);
        for (px, &(x0, x1, fx)) in out_row.chunks_exact_mut(3).zip(&cols) {
            for ch in 0..3 {
                let (a, b) = (row0[x0 * 3 + ch] as f32, row0[x1 * 3 + ch] as f32);
                let (c, d) = (row1[x0 * 3 + ch] as f32, row1[x1 * 3 + ch] as f32);
                let top = a + (b - a) * fx;
                let bot = c + (d - c) * fx;
                // RGB in, BGR out; +0.5 then truncation rounds (the values are >= 0).
                px[2 - ch] = (top + (bot - top) * fy + 0.5) as u8;
            }
        }
    }
    let flat = Mat::from_slice(&buf)?;
    let m = flat.reshape(3, oh as i32)?;
    Ok(m.try_clone()?)
}

/// The two source samples around coordinate `x` (clamped to `[0, n)`, i.e. borders
/// replicated) and the weight of the second.
fn tap(x: f64, n: usize) -> (usize, usize, f32) {
    let x = x.clamp(0.0, (n - 1) as f64);
    let x0 = x.floor();
    let i0 = x0 as usize;
    (i0, (i0 + 1).min(n - 1), (x - x0) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_keeps_colour_and_swaps_to_bgr() {
        let mut data = vec![0u8; 20 * 10 * 3];
        for px in data.chunks_exact_mut(3).skip(10 * 10) {
            px.copy_from_slice(&[200, 100, 50]);
        }
        let img = ColorImage::new(20, 10, data).expect("img");
        let m = crop_resize_bgr(&img, &BBox::new(0.0, 5.0, 20.0, 5.0), 4, 2).expect("patch");
        assert_eq!((m.cols(), m.rows()), (4, 2));
        let b = m.data_bytes().expect("bytes");
        assert_eq!(&b[0..3], &[50, 100, 200]);
    }
}
