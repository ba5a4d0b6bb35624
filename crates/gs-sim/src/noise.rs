//! Seeded sensor noise: the Kinect depth model and colour noise.

use crate::config::DepthNoise;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Fast seeded noise source; one stream per frame so frames render independently.
pub struct NoiseRng {
    rng: ChaCha8Rng,
}

/// Standard deviation of a sum of four uniforms on [-0.5, 0.5] is sqrt(4/12).
const IRWIN_HALL_4_STD: f64 = 0.577_350_269_189_625_8;

impl NoiseRng {
    /// The stream of frame `index` under `seed`.
    pub fn for_frame(seed: u64, index: usize) -> Self {
        let s = seed
            ^ (index as u64)
                .wrapping_add(1)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15);
        Self {
            rng: ChaCha8Rng::seed_from_u64(s),
        }
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.rng.next_u32() >> 8) as f64 / (1u32 << 24) as f64
    }

    /// Four approximately standard normals from two random words (8-bit uniforms; for colour).
    pub fn gauss4_coarse(&mut self) -> [f64; 4] {
        let (a, b) = (self.rng.next_u64(), self.rng.next_u64());
        let mut out = [0.0; 4];
        for (k, o) in out.iter_mut().enumerate() {
            let word = if k < 2 {
                a >> (32 * k)
            } else {
                b >> (32 * (k - 2))
            };
            let s: f64 = (0..4)
                .map(|j| ((word >> (8 * j)) & 0xFF) as f64 / 256.0 - 0.5 + 0.5 / 256.0)
                .sum();
            *o = s / IRWIN_HALL_4_STD;
        }
        out
    }

    /// Approximately standard normal (sum of four uniforms: cheap, bounded at 3.5 sigma).
    pub fn gauss(&mut self) -> f64 {
        let r = self.rng.next_u64();
        let mut s = 0.0;
        for k in 0..4 {
            s += ((r >> (16 * k)) & 0xFFFF) as f64 / 65536.0 - 0.5;
        }
        s / IRWIN_HALL_4_STD
    }
}

/// Axial standard deviation of the depth at `z` metres.
pub fn depth_sigma(noise: &DepthNoise, z: f64) -> f64 {
    noise.sigma_coeff * z * z
}

/// The raw depth value measured for true depth `z` (metres) on a surface seen at incidence
/// cosine `cos_inc`; 0 where the sensor gives nothing. `min_cos` is the cosine of
/// `noise.grazing_deg` (computed once per frame by the caller).
pub fn measure_depth(
    noise: &DepthNoise,
    scale: f32,
    z: f64,
    cos_inc: f64,
    min_cos: f64,
    rng: &mut NoiseRng,
) -> u16 {
    if !(z >= noise.min_range && z <= noise.max_range) {
        return 0;
    }
    if cos_inc < min_cos {
        return 0;
    }
    if noise.dropout > 0.0 && rng.uniform() < noise.dropout {
        return 0;
    }
    let zn = if noise.sigma_coeff > 0.0 {
        z + depth_sigma(noise, z) * rng.gauss()
    } else {
        z
    };
    // Positive values: truncation after +0.5 rounds.
    let v = (zn * scale as f64 + 0.5).trunc();
    if v <= 0.0 {
        0
    } else {
        v.min(u16::MAX as f64) as u16
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_has_unit_variance() {
        let mut r = NoiseRng::for_frame(1, 0);
        let n = 20000;
        let xs: Vec<f64> = (0..n).map(|_| r.gauss()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
    }

    #[test]
    fn depth_limits_apply() {
        let n = DepthNoise::default();
        let c = n.grazing_deg.to_radians().cos();
        let mut r = NoiseRng::for_frame(1, 0);
        assert_eq!(measure_depth(&n, 5000.0, 9.0, 1.0, c, &mut r), 0);
        assert_eq!(measure_depth(&n, 5000.0, 2.0, 0.05, c, &mut r), 0);
        let exact = DepthNoise::none();
        assert_eq!(measure_depth(&exact, 5000.0, 2.0, 1.0, 0.0, &mut r), 10000);
        let g = r.gauss4_coarse();
        assert!(g.iter().all(|x| x.abs() < 3.5) && g.iter().any(|x| *x != g[0]));
    }
}
