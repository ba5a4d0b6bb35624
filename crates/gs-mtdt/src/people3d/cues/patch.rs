//! Small image patches cut from the colour frame for the OpenCV cues, so no cue converts
//! the whole 640x480 frame.

use crate::Result;
use gs_core::{BBox, ColorImage};
use opencv::core::Mat;
use opencv::prelude::*;

/// Bilinearly resamples `rect` of `img` (borders replicated) into an `out_w` x `out_h` BGR
/// `Mat` (OpenCV's channel order).
pub fn crop_resize_bgr(img: &ColorImage, rect: &BBox, out_w: i32, out_h: i32) -> Result<Mat> {
    let (ow, oh) = (out_w.max(1) as usize, out_h.max(1) as usize);
    let (iw, ih) = (img.width as usize, img.height as usize);
    let mut buf = vec![0u8; ow * oh * 3];
    let sx = rect.w / ow as f64;
    let sy = rect.h / oh as f64;
    let max_x = (iw - 1) as f64;
    let max_y = (ih - 1) as f64;
    for r in 0..oh {
        let y = (rect.y + (r as f64 + 0.5) * sy - 0.5).clamp(0.0, max_y);
        let (y0, fy) = (y.floor() as usize, (y - y.floor()) as f32);
        let y1 = (y0 + 1).min(ih - 1);
        for c in 0..ow {
            let x = (rect.x + (c as f64 + 0.5) * sx - 0.5).clamp(0.0, max_x);
            let (x0, fx) = (x.floor() as usize, (x - x.floor()) as f32);
            let x1 = (x0 + 1).min(iw - 1);
            let at = |xx: usize, yy: usize, ch: usize| img.data[(yy * iw + xx) * 3 + ch] as f32;
            let o = (r * ow + c) * 3;
            for ch in 0..3 {
                let top = at(x0, y0, ch) * (1.0 - fx) + at(x1, y0, ch) * fx;
                let bot = at(x0, y1, ch) * (1.0 - fx) + at(x1, y1, ch) * fx;
                // RGB in, BGR out.
                buf[o + 2 - ch] = (top * (1.0 - fy) + bot * fy).round() as u8;
            }
        }
    }
    let flat = Mat::from_slice(&buf)?;
    let m = flat.reshape(3, oh as i32)?;
    Ok(m.try_clone()?)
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
