//! Coarse-to-fine RGB-D image pyramid (intensity, depth and their gradients) for dense
//! photometric + geometric alignment.

use crate::config::DenseConfig;
use crate::{Result, SlamError};
use gs_core::{ColorImage, DepthImage, Intrinsics};

/// ITU-R BT.601 luma weights; intensity is scaled to [0, 1].
const LUMA: [f32; 3] = [0.299 / 255.0, 0.587 / 255.0, 0.114 / 255.0];
/// Levels smaller than this per side are not built.
const MIN_SIDE: usize = 8;

/// When two neighbouring depths belong to one surface: they differ by at most `floor`
/// metres, or by what a surface slanted up to the configured angle spans between them (it
/// grows with depth and with the pixel's size, so coarse levels and far, grazing floors,
/// which a drone's tilted camera sees most, are not taken for edges).
#[derive(Debug, Clone, Copy)]
pub struct DepthJump {
    /// Jump always allowed, metres.
    pub floor: f32,
    /// Jump allowed per metre of depth between neighbours one pixel apart.
    pub per_metre: f32,
    /// Jump allowed on top for the sensor's noise, per square metre of depth (axial noise
    /// grows with z^2: far ground's neighbours differ by noise alone).
    pub noise_per_m2: f32,
}

impl DepthJump {
    /// The test for neighbours one pixel apart on a level of focal length `fx`.
    pub fn new(cfg: &DenseConfig, fx: f64) -> Self {
        let slope = cfg.max_surface_slant_deg.to_radians().tan();
        let per_metre = if fx > 0.0 && slope.is_finite() {
            (slope / fx) as f32
        } else {
            0.0
        };
        Self {
            floor: cfg.max_depth_jump as f32,
            per_metre,
            noise_per_m2: cfg.depth_jump_noise as f32,
        }
    }

    /// A test that allows `floor` metres whatever the depth.
    pub fn fixed(floor: f32) -> Self {
        Self {
            floor,
            per_metre: 0.0,
            noise_per_m2: 0.0,
        }
    }

    /// True when depths `lo <= hi` can be one surface.
    #[inline]
    pub fn allows(&self, lo: f32, hi: f32) -> bool {
        hi - lo <= self.floor.max(self.per_metre * hi) + self.noise_per_m2 * hi * hi
    }
}

/// One pyramid level: pinhole intrinsics and row-major images.
#[derive(Debug, Clone)]
pub struct Level {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Focal lengths and principal point at this level.
    pub k: [f64; 4],
    /// Intensity in [0, 1].
    pub gray: Vec<f32>,
    /// Depth in metres, 0 where invalid.
    pub depth: Vec<f32>,
    /// Intensity gradient along x and y (per pixel).
    pub grad: Vec<[f32; 2]>,
    /// Depth gradient along x and y (metres per pixel); NaN across invalid or jumping depth.
    pub dgrad: Vec<[f32; 2]>,
}

/// An RGB-D frame as an image pyramid; level 0 is the full resolution.
#[derive(Debug, Clone)]
pub struct Pyramid {
    /// Finest first.
    pub levels: Vec<Level>,
}

impl Level {
    fn empty(width: usize, height: usize, k: [f64; 4]) -> Self {
        Self {
            width,
            height,
            k,
            gray: Vec::new(),
            depth: Vec::new(),
            grad: Vec::new(),
            dgrad: Vec::new(),
        }
    }

    /// True when the level holds images (levels finer than the aligned ones are freed).
    pub fn is_usable(&self) -> bool {
        !self.dgrad.is_empty() && self.dgrad.len() == self.width * self.height
    }

    /// Bilinear sample of intensity, depth and both gradients at (x, y); `None` outside the
    /// image, on invalid depth, or when the four depths are not one surface (`jump`).
    #[inline]
    pub fn sample(&self, x: f64, y: f64, jump: DepthJump) -> Option<Sample> {
        // Compared as floats before the cast: a projection through extreme intrinsics is huge
        // or NaN, and `as usize` would saturate it into an index that overflows.
        let inside =
            x >= 0.0 && y >= 0.0 && x + 1.0 < self.width as f64 && y + 1.0 < self.height as f64;
        if !inside || !self.is_usable() {
            return None;
        }
        let (x0, y0) = (x as usize, y as usize);
        let (ax, ay) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let i = y0 * self.width + x0;
        let idx = [i, i + 1, i + self.width, i + self.width + 1];
        let w = [
            (1.0 - ax) * (1.0 - ay),
            ax * (1.0 - ay),
            (1.0 - ax) * ay,
            ax * ay,
        ];
        let (mut dmin, mut dmax) = (f32::MAX, 0.0f32);
        let mut s = Sample::default();
        for (&j, &wj) in idx.iter().zip(&w) {
            let d = self.depth[j];
            let dg = self.dgrad[j];
            if d <= 0.0 || dg[0].is_nan() {
                return None;
            }
            dmin = dmin.min(d);
            dmax = dmax.max(d);
            s.gray += wj * self.gray[j];
            s.depth += wj * d;
            s.grad[0] += wj * self.grad[j][0];
            s.grad[1] += wj * self.grad[j][1];
            s.dgrad[0] += wj * dg[0];
            s.dgrad[1] += wj * dg[1];
        }
        jump.allows(dmin, dmax).then_some(s)
    }
}

/// Interpolated values at a sub-pixel position.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sample {
    /// Intensity.
    pub gray: f32,
    /// Depth, metres.
    pub depth: f32,
    /// Intensity gradient.
    pub grad: [f32; 2],
    /// Depth gradient.
    pub dgrad: [f32; 2],
}

/// Gradients of a level (only when `needed`; stepping-stone levels skip them).
fn gradients(
    gray: &[f32],
    depth: &[f32],
    w: usize,
    h: usize,
    jump: DepthJump,
    needed: bool,
) -> Level {
    let n = if needed { w * h } else { 0 };
    let mut grad = vec![[0.0f32; 2]; n];
    let mut dgrad = vec![[f32::NAN; 2]; n];
    for y in 1..if needed { h.saturating_sub(1) } else { 0 } {
        for x in 1..w.saturating_sub(1) {
            let i = y * w + x;
            grad[i] = [
                0.5 * (gray[i + 1] - gray[i - 1]),
                0.5 * (gray[i + w] - gray[i - w]),
            ];
            let n = [depth[i - 1], depth[i + 1], depth[i - w], depth[i + w]];
            let d = depth[i];
            if d > 0.0
                && n.iter()
                    .all(|&v| v > 0.0 && jump.allows(v.min(d), v.max(d)))
            {
                dgrad[i] = [0.5 * (n[1] - n[0]), 0.5 * (n[3] - n[2])];
            }
        }
    }
    Level {
        width: w,
        height: h,
        k: [0.0; 4],
        gray: gray.to_vec(),
        depth: depth.to_vec(),
        grad,
        dgrad,
    }
}

/// Halves an image: 2x2 mean of intensity; depth averaged over valid pixels that agree.
fn downsample(l: &Level, jump: DepthJump) -> (Vec<f32>, Vec<f32>, usize, usize) {
    let (w, h) = (l.width / 2, l.height / 2);
    let mut gray = vec![0.0; w * h];
    let mut depth = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = 2 * y * l.width + 2 * x;
            let idx = [i, i + 1, i + l.width, i + l.width + 1];
            gray[y * w + x] = idx.iter().map(|&j| l.gray[j]).sum::<f32>() * 0.25;
            let (mut lo, mut hi, mut sum, mut n) = (f32::MAX, 0.0f32, 0.0f32, 0u32);
            for &j in &idx {
                let d = l.depth[j];
                if d > 0.0 {
                    lo = lo.min(d);
                    hi = hi.max(d);
                    sum += d;
                    n += 1;
                }
            }
            if n > 0 && jump.allows(lo, hi) {
                depth[y * w + x] = sum / n as f32;
            }
        }
    }
    (gray, depth, w, h)
}

impl Pyramid {
    /// Builds `cfg.levels` levels from a registered colour and depth image.
    pub fn new(
        color: &ColorImage,
        depth: &DepthImage,
        k: &Intrinsics,
        cfg: &DenseConfig,
    ) -> Result<Self> {
        let (w, h) = (k.width as usize, k.height as usize);
        if color.width != k.width
            || color.height != k.height
            || depth.width != k.width
            || depth.height != k.height
        {
            return Err(SlamError::InvalidInput(format!(
                "colour {}x{} / depth {}x{} vs intrinsics {}x{}",
                color.width, color.height, depth.width, depth.height, k.width, k.height
            )));
        }
        // The fields are public: a buffer shorter than its size would be indexed past its end.
        if color.data.len() != w * h * 3 || depth.data.len() != w * h {
            return Err(SlamError::InvalidInput(format!(
                "{w}x{h} frame with {} colour bytes and {} depth values",
                color.data.len(),
                depth.data.len()
            )));
        }
        let gray: Vec<f32> = color
            .data
            .chunks_exact(3)
            .map(|c| LUMA[0] * c[0] as f32 + LUMA[1] * c[1] as f32 + LUMA[2] * c[2] as f32)
            .collect();
        let inv = 1.0 / depth.scale;
        let (lo, hi) = (cfg.min_depth as f32, cfg.max_depth as f32);
        let dm: Vec<f32> = depth
            .data
            .iter()
            .map(|&d| {
                let z = d as f32 * inv;
                if z >= lo && z <= hi {
                    z
                } else {
                    0.0
                }
            })
            .collect();
        let mut first = gradients(
            &gray,
            &dm,
            w,
            h,
            DepthJump::new(cfg, k.fx),
            cfg.finest_level == 0,
        );
        first.k = [k.fx, k.fy, k.cx, k.cy];
        let mut levels = vec![first];
        while levels.len() < cfg.levels.max(1) {
            let prev = &levels[levels.len() - 1];
            if prev.width < MIN_SIDE || prev.height < MIN_SIDE {
                break;
            }
            // The 2x2 block spans one pixel of the finer level; gradients span one of this.
            let (g, d, w2, h2) = downsample(prev, DepthJump::new(cfg, prev.k[0]));
            let jump = DepthJump::new(cfg, prev.k[0] * 0.5);
            let mut l = gradients(&g, &d, w2, h2, jump, levels.len() >= cfg.finest_level);
            // Pixel centres: x_half = (x + 0.5) / 2 - 0.5.
            let pk = prev.k;
            l.k = [
                pk[0] * 0.5,
                pk[1] * 0.5,
                (pk[2] + 0.5) * 0.5 - 0.5,
                (pk[3] + 0.5) * 0.5 - 0.5,
            ];
            levels.push(l);
        }
        // Too small an image for the configured finest level: alignment would have no level
        // with images to work on.
        if levels.len() <= cfg.finest_level {
            return Err(SlamError::InvalidInput(format!(
                "a {w}x{h} image has {} pyramid levels, the dense finest level is {}",
                levels.len(),
                cfg.finest_level
            )));
        }
        // Levels finer than the finest aligned one are only stepping stones: free them.
        for l in levels.iter_mut().take(cfg.finest_level) {
            *l = Level::empty(l.width, l.height, l.k);
        }
        Ok(Self { levels })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grazing_floor_is_one_surface_on_coarse_levels_and_a_step_is_not() {
        let cfg = DenseConfig::default();
        // Level 3 of a 525 px focal length: neighbours 1/65.6 rad apart. A floor 4 m away
        // seen 71 deg from facing it (a camera 1.35 m up) spans ~0.18 m between them.
        let coarse = DepthJump::new(&cfg, 525.0 / 8.0);
        let z = 4.0f32;
        let floor_step = z * (1.0 / 65.625) * 71f32.to_radians().tan();
        assert!(coarse.allows(z, z + floor_step));
        // A person 1 m in front of the wall behind is an edge at any level.
        assert!(!coarse.allows(z - 1.0, z));
        // Full resolution near the camera: only the fixed floor applies.
        let fine = DepthJump::new(&cfg, 525.0);
        assert!(fine.allows(1.0, 1.0 + 0.9 * cfg.max_depth_jump as f32));
        assert!(!fine.allows(1.0, 1.2));
        // The fixed test ignores depth.
        assert!(!DepthJump::fixed(0.07).allows(z, z + floor_step));
    }

    #[test]
    fn the_noise_term_widens_the_test_with_the_square_of_depth() {
        let cfg = DenseConfig {
            depth_jump_noise: 0.005,
            ..DenseConfig::default()
        };
        let off = DepthJump::new(&DenseConfig::default(), 525.0);
        let on = DepthJump::new(&cfg, 525.0);
        // At 4 m: 0.08 m on top of the 0.07 m floor (and the slant's 0.03 m).
        assert!(!off.allows(4.0, 4.12));
        assert!(on.allows(4.0, 4.12));
        assert!(!on.allows(4.0, 4.2));
        // At 1 m it adds half a centimetre.
        assert!(!on.allows(1.0, 1.08));
    }

    #[test]
    fn a_slant_of_zero_or_a_broken_focal_length_keeps_the_fixed_test() {
        let mut cfg = DenseConfig {
            max_surface_slant_deg: 0.0,
            ..DenseConfig::default()
        };
        assert_eq!(DepthJump::new(&cfg, 65.0).per_metre, 0.0);
        cfg.max_surface_slant_deg = 90.0;
        assert_eq!(DepthJump::new(&cfg, 0.0).per_metre, 0.0);
        assert_eq!(DepthJump::new(&cfg, f64::NAN).per_metre, 0.0);
    }
}
