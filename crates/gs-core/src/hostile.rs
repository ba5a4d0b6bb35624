//! Proptest strategies for hostile input (feature `proptest`): any image size from 1x1,
//! odd widths, degenerate and random colour and depth, and any finite intrinsics. The
//! algorithm crates feed these through their entry points and check that nothing panics.

use crate::{BBox, ColorImage, DepthImage, Detection2D, Distortion, Intrinsics, RgbdFrame};
use proptest::prelude::*;

/// How a colour image is filled.
#[derive(Debug, Clone, Copy)]
pub enum ColorFill {
    /// All zero.
    Black,
    /// All 255.
    White,
    /// Independent random bytes.
    Noise,
    /// Vertical bars (strong gradients along x only).
    Bars,
}

/// How a depth image is filled.
#[derive(Debug, Clone, Copy)]
pub enum DepthFill {
    /// No measurement anywhere.
    Zero,
    /// Every pixel at `u16::MAX`.
    Max,
    /// One value everywhere.
    Constant(u16),
    /// Independent random values over the whole `u16` range.
    Noise,
    /// A smooth slanted surface with holes (plausible Kinect-like depth).
    Slope,
}

/// One generated frame: size, fills, the seed of its random content and the depth scale.
#[derive(Debug, Clone, Copy)]
pub struct FrameSpec {
    /// Width, pixels (at least 1).
    pub width: u32,
    /// Height, pixels (at least 1).
    pub height: u32,
    /// Colour content.
    pub color: ColorFill,
    /// Depth content.
    pub depth: DepthFill,
    /// Seed of the random content.
    pub seed: u64,
    /// Depth units per metre.
    pub scale: f32,
}

/// SplitMix64: a tiny deterministic generator, so that big images cost no shrinking.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl FrameSpec {
    /// The colour image.
    pub fn color_image(&self) -> ColorImage {
        let n = self.width as usize * self.height as usize;
        let mut s = self.seed;
        let data = match self.color {
            ColorFill::Black => vec![0; n * 3],
            ColorFill::White => vec![u8::MAX; n * 3],
            ColorFill::Noise => (0..n * 3).map(|_| splitmix(&mut s) as u8).collect(),
            ColorFill::Bars => (0..n)
                .flat_map(|i| {
                    let v = if (i % self.width as usize / 3).is_multiple_of(2) {
                        30
                    } else {
                        220
                    };
                    [v, v, v]
                })
                .collect(),
        };
        ColorImage {
            width: self.width,
            height: self.height,
            data,
        }
    }

    /// The depth image.
    pub fn depth_image(&self) -> DepthImage {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut s = self.seed ^ 0xD3;
        let data = match self.depth {
            DepthFill::Zero => vec![0; w * h],
            DepthFill::Max => vec![u16::MAX; w * h],
            DepthFill::Constant(v) => vec![v; w * h],
            DepthFill::Noise => (0..w * h).map(|_| splitmix(&mut s) as u16).collect(),
            DepthFill::Slope => (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as f64, (i / w) as f64);
                    let hole = splitmix(&mut s).is_multiple_of(16);
                    let metres = 1.0 + 2.0 * x / w as f64 + y / h as f64;
                    if hole {
                        0
                    } else {
                        (metres * f64::from(self.scale)).min(f64::from(u16::MAX)) as u16
                    }
                })
                .collect(),
        };
        DepthImage {
            width: self.width,
            height: self.height,
            data,
            scale: self.scale,
        }
    }

    /// The RGB-D frame with sequence number `seq`.
    pub fn frame(&self, seq: u64) -> RgbdFrame {
        RgbdFrame {
            seq,
            timestamp_ns: seq as i64 * 33_000_000,
            color: self.color_image(),
            depth: Some(self.depth_image()),
            pose_hint: None,
            gps: None,
            attitude: None,
            height_agl: None,
        }
    }
}

/// Image sizes from 1x1: mostly small, some thin strips, some up to 700x500.
pub fn size() -> BoxedStrategy<(u32, u32)> {
    prop_oneof![
        4 => (1u32..=48, 1u32..=48),
        2 => (1u32..=700, 1u32..=4),
        2 => (1u32..=4, 1u32..=500),
        2 => (1u32..=700, 1u32..=500),
    ]
    .boxed()
}

/// Colour fills.
pub fn color_fill() -> BoxedStrategy<ColorFill> {
    prop_oneof![
        Just(ColorFill::Black),
        Just(ColorFill::White),
        Just(ColorFill::Noise),
        Just(ColorFill::Bars),
    ]
    .boxed()
}

/// Depth fills, all-zero and all-max included.
pub fn depth_fill() -> BoxedStrategy<DepthFill> {
    prop_oneof![
        1 => Just(DepthFill::Zero),
        1 => Just(DepthFill::Max),
        1 => any::<u16>().prop_map(DepthFill::Constant),
        1 => Just(DepthFill::Noise),
        2 => Just(DepthFill::Slope),
    ]
    .boxed()
}

/// Positive finite depth scales, from tiny to huge.
pub fn depth_scale() -> BoxedStrategy<f32> {
    prop_oneof![
        Just(5000.0f32),
        Just(1000.0f32),
        Just(f32::MIN_POSITIVE),
        Just(f32::MAX),
        1e-3f32..1e6,
    ]
    .boxed()
}

/// Frames of any size.
pub fn frame_spec() -> BoxedStrategy<FrameSpec> {
    (
        size(),
        color_fill(),
        depth_fill(),
        any::<u64>(),
        depth_scale(),
    )
        .prop_map(|((width, height), color, depth, seed, scale)| FrameSpec {
            width,
            height,
            color,
            depth,
            seed,
            scale,
        })
        .boxed()
}

/// The same size as `spec` with other content (a later frame of the same session).
pub fn next_frame(spec: FrameSpec) -> BoxedStrategy<FrameSpec> {
    (color_fill(), depth_fill(), any::<u64>())
        .prop_map(move |(color, depth, seed)| FrameSpec {
            color,
            depth,
            seed,
            ..spec
        })
        .boxed()
}

/// Any finite value, extremes first.
pub fn finite() -> BoxedStrategy<f64> {
    prop_oneof![
        Just(0.0),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(1e300),
        Just(-1e300),
        Just(f64::MIN_POSITIVE),
        -1e4f64..1e4,
        proptest::num::f64::NORMAL,
    ]
    .boxed()
}

/// Positive finite focal lengths, extremes included.
pub fn focal() -> BoxedStrategy<f64> {
    prop_oneof![
        1 => Just(f64::MIN_POSITIVE),
        1 => Just(1e-300),
        1 => Just(f64::MAX),
        1 => Just(1e300),
        1 => 0.1f64..5.0,
        2 => 50.0f64..2000.0,
        1 => proptest::num::f64::POSITIVE | proptest::num::f64::NORMAL,
    ]
    .boxed()
}

/// A principal point coordinate for an image side of `n` pixels: inside it or anywhere finite.
fn centre(n: u32) -> BoxedStrategy<f64> {
    prop_oneof![2 => 0.0..=f64::from(n), 1 => finite()].boxed()
}

/// Finite intrinsics for a `width` x `height` image, ordinary and extreme.
pub fn intrinsics(width: u32, height: u32) -> BoxedStrategy<Intrinsics> {
    let dist = proptest::option::of(proptest::array::uniform5(prop_oneof![
        3 => -1.0f64..1.0,
        1 => finite(),
    ]));
    (focal(), focal(), centre(width), centre(height), dist)
        .prop_map(move |(fx, fy, cx, cy, d)| Intrinsics {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
            distortion: d.map(|[k1, k2, k3, k4, k5]| Distortion { k1, k2, k3, k4, k5 }),
        })
        .boxed()
}

/// Boxes anywhere, of any size, NaN and infinity included.
pub fn bbox() -> BoxedStrategy<BBox> {
    let v = prop_oneof![
        4 => -50.0f64..800.0,
        1 => finite(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ];
    (v.clone(), v.clone(), v.clone(), v)
        .prop_map(|(x, y, w, h)| BBox::new(x, y, w, h))
        .boxed()
}

/// Up to `max` drone-supplied detections with random boxes and scores.
pub fn detections(max: usize) -> BoxedStrategy<Vec<Detection2D>> {
    let score = prop_oneof![3 => 0.0f64..1.0, 1 => finite(), 1 => Just(f64::NAN)];
    proptest::collection::vec(
        (bbox(), score).prop_map(|(bbox, score)| Detection2D {
            bbox,
            score,
            source: "external".into(),
        }),
        0..=max,
    )
    .boxed()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    fn sized_intrinsics() -> impl Strategy<Value = Intrinsics> {
        size().prop_flat_map(|(w, h)| intrinsics(w, h))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        /// The camera model takes any finite intrinsics and points without panicking.
        #[test]
        fn camera_model_never_panics(
            k in sized_intrinsics(),
            p in (finite(), finite(), finite()),
            s in finite(),
        ) {
            let _ = k.validate();
            let px = k.project(&Point3::new(p.0, p.1, p.2));
            let _ = k.back_project(p.0, p.1, p.2);
            let _ = px.map(|q| k.contains(&q));
            let _ = k.scaled(s);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

        /// Generated frames are well-formed: the buffers match their sizes.
        #[test]
        fn generated_frames_are_consistent(spec in frame_spec()) {
            let c = spec.color_image();
            let d = spec.depth_image();
            prop_assert!(ColorImage::new(c.width, c.height, c.data).is_ok());
            prop_assert!(DepthImage::new(d.width, d.height, d.data, d.scale).is_ok());
        }
    }
}
