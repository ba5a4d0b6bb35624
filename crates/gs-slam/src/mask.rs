//! Leaving people out of tracking. A person who walks moves against the scene, and near the
//! camera their depth outweighs the walls (depth residuals weigh 1/z^4, the sensor's noise),
//! so dense tracking follows them: on the validation arc the camera estimate drifted at a
//! walker's speed. The boxes the person detectors found carry no depth for SLAM, so neither
//! tracking nor the keyframes (their clouds and features: the map) see the people.

use gs_core::{BBox, RgbdFrame};

/// A copy of `frame` whose depth is cleared inside each box, widened by `margin` times its
/// width and height on every side. Boxes that are not finite or miss the image are ignored
/// (they come from drones and other stages).
pub fn without_people(frame: &RgbdFrame, boxes: &[BBox], margin: f64) -> RgbdFrame {
    let mut out = frame.clone();
    let Some(depth) = out.depth.as_mut() else {
        return out;
    };
    let (w, h) = (depth.width as usize, depth.height as usize);
    if depth.data.len() != w * h {
        return out;
    }
    let margin = if margin.is_finite() {
        margin.max(0.0)
    } else {
        0.0
    };
    for b in boxes {
        if ![b.x, b.y, b.w, b.h].iter().all(|v| v.is_finite()) || b.w <= 0.0 || b.h <= 0.0 {
            continue;
        }
        let (mx, my) = (margin * b.w, margin * b.h);
        // Clamped as floats first: `as usize` of a negative or huge value saturates.
        let x0 = (b.x - mx).clamp(0.0, w as f64) as usize;
        let x1 = (b.x + b.w + mx).clamp(0.0, w as f64) as usize;
        let y0 = (b.y - my).clamp(0.0, h as f64) as usize;
        let y1 = (b.y + b.h + my).clamp(0.0, h as f64) as usize;
        for row in depth.data.chunks_exact_mut(w).take(y1).skip(y0) {
            row[x0..x1.max(x0)].fill(0);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::{ColorImage, DepthImage};

    fn frame() -> RgbdFrame {
        RgbdFrame {
            seq: 1,
            timestamp_ns: 0,
            color: ColorImage::new(8, 6, vec![0; 8 * 6 * 3]).expect("colour"),
            depth: Some(DepthImage::new(8, 6, vec![1000; 48], 1000.0).expect("depth")),
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        }
    }

    fn zeros(f: &RgbdFrame) -> usize {
        f.depth
            .as_ref()
            .map_or(0, |d| d.data.iter().filter(|&&v| v == 0).count())
    }

    #[test]
    fn a_box_and_its_margin_lose_their_depth_and_nothing_else() {
        let b = BBox {
            x: 2.0,
            y: 1.0,
            w: 2.0,
            h: 2.0,
        };
        assert_eq!(zeros(&without_people(&frame(), &[b], 0.0)), 4);
        // Half a box on each side: columns 1..5, rows 0..4.
        assert_eq!(zeros(&without_people(&frame(), &[b], 0.5)), 16);
        assert_eq!(zeros(&without_people(&frame(), &[], 0.5)), 0);
    }

    #[test]
    fn boxes_outside_or_broken_change_nothing_and_never_panic() {
        let bad = [
            BBox {
                x: f64::NAN,
                y: 0.0,
                w: 3.0,
                h: 3.0,
            },
            BBox {
                x: -1e300,
                y: -5.0,
                w: 1e300,
                h: 1.0,
            },
            BBox {
                x: 100.0,
                y: 100.0,
                w: 5.0,
                h: 5.0,
            },
            BBox {
                x: 1.0,
                y: 1.0,
                w: -2.0,
                h: 2.0,
            },
        ];
        assert_eq!(zeros(&without_people(&frame(), &bad, f64::INFINITY)), 0);
        // A box larger than the image clears it all.
        let all = BBox {
            x: -10.0,
            y: -10.0,
            w: 100.0,
            h: 100.0,
        };
        assert_eq!(zeros(&without_people(&frame(), &[all], 0.1)), 48);
    }
}
