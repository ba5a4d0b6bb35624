//! Deterministic procedural texture building blocks: hashing, value noise, patterns.

/// Colour as linear-ish RGB in 0..255.
pub type Rgb = [f64; 3];

/// A 32-bit integer hash of three integers and a seed (deterministic across platforms).
pub fn hash3(x: i64, y: i64, z: i64, seed: u64) -> u32 {
    let mut h = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((x as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add((y as u64).wrapping_mul(0x94D0_49BB_1331_11EB))
        .wrapping_add((z as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
    h ^= h >> 31;
    h = h.wrapping_mul(0x7FB5_D329_728E_A185);
    h ^= h >> 27;
    h = h.wrapping_mul(0x81DA_DEF4_BC2D_D44D);
    (h >> 33) as u32
}

/// A hash mapped to [0, 1).
pub fn hash01(x: i64, y: i64, z: i64, seed: u64) -> f64 {
    hash3(x, y, z, seed) as f64 / (1u64 << 31) as f64
}

fn smooth(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// Floor as an integer without a libm call (no SSE4.1 `roundsd` on baseline x86-64).
#[inline]
pub fn fast_floor(x: f64) -> i64 {
    let i = x as i64;
    i - ((x < i as f64) as i64)
}

/// Fractional part in [0, 1) (like `rem_euclid(1.0)`, without a libm call).
#[inline]
pub fn frac(x: f64) -> f64 {
    x - fast_floor(x) as f64
}

/// 2D value noise in [0, 1) on the integer lattice, smoothly interpolated.
pub fn value_noise(x: f64, y: f64, seed: u64) -> f64 {
    let (xi, yi) = (fast_floor(x), fast_floor(y));
    let (xf, yf) = (xi as f64, yi as f64);
    let (tx, ty) = (smooth(x - xf), smooth(y - yf));
    let a = hash01(xi, yi, 0, seed);
    let b = hash01(xi + 1, yi, 0, seed);
    let c = hash01(xi, yi + 1, 0, seed);
    let d = hash01(xi + 1, yi + 1, 0, seed);
    let top = a + (b - a) * tx;
    let bot = c + (d - c) * tx;
    top + (bot - top) * ty
}

/// Octaves of the multi-octave noise (fractal Brownian motion).
pub const FBM_OCTAVES: u32 = 3;

/// Multi-octave value noise in [0, 1): `octaves` doublings of frequency, halving amplitude.
pub fn fbm(x: f64, y: f64, seed: u64, octaves: u32) -> f64 {
    let (mut sum, mut amp, mut freq, mut norm) = (0.0, 1.0, 1.0, 0.0);
    for o in 0..octaves {
        sum += amp * value_noise(x * freq, y * freq, seed.wrapping_add(o as u64));
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    sum / norm
}

/// `c` scaled by `k`.
pub fn scale(c: Rgb, k: f64) -> Rgb {
    [c[0] * k, c[1] * k, c[2] * k]
}

/// Linear blend from `a` (s = 0) to `b` (s = 1).
pub fn mix(a: Rgb, b: Rgb, s: f64) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * s,
        a[1] + (b[1] - a[1]) * s,
        a[2] + (b[2] - a[2]) * s,
    ]
}

/// Saturated colours for posters, books and boxes.
pub const PALETTE: [Rgb; 12] = [
    [200.0, 40.0, 40.0],
    [30.0, 70.0, 170.0],
    [240.0, 200.0, 40.0],
    [30.0, 140.0, 70.0],
    [20.0, 20.0, 25.0],
    [240.0, 240.0, 235.0],
    [230.0, 120.0, 30.0],
    [120.0, 50.0, 140.0],
    [90.0, 180.0, 210.0],
    [150.0, 90.0, 50.0],
    [220.0, 120.0, 160.0],
    [110.0, 110.0, 110.0],
];

/// A palette colour picked by a hash.
pub fn palette(h: u32) -> Rgb {
    PALETTE[h as usize % PALETTE.len()]
}

/// Kinds of picture on a poster; each has strong corners or edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pattern {
    /// Two-colour checkerboard.
    Checker,
    /// Coloured rectangles separated by black lines.
    Mondrian,
    /// Concentric rings.
    Rings,
    /// Lines of dark "words" on paper.
    Text,
    /// A grid of coloured dots.
    Dots,
    /// Sky, hills and a sun.
    Landscape,
}

/// All patterns, for picking by hash.
pub const PATTERNS: [Pattern; 6] = [
    Pattern::Checker,
    Pattern::Mondrian,
    Pattern::Rings,
    Pattern::Text,
    Pattern::Dots,
    Pattern::Landscape,
];

/// Colour of `pattern` at poster coordinates (x, y) in metres from its top-left corner
/// (y downwards), poster size `w` x `h`, variant `seed`.
pub fn pattern_color(pattern: Pattern, x: f64, y: f64, w: f64, h: f64, seed: u64) -> Rgb {
    let hs = |i: i64, j: i64| hash3(i, j, 7, seed);
    match pattern {
        Pattern::Checker => {
            let cell = 0.06 + 0.08 * hash01(0, 0, 1, seed);
            let (i, j) = (fast_floor(x / cell), fast_floor(y / cell));
            if (i + j) % 2 == 0 {
                palette(hs(0, 0))
            } else {
                palette(hs(1, 0).wrapping_add(1))
            }
        }
        Pattern::Mondrian => {
            let (cw, ch) = (w / 4.0, h / 3.0);
            let (i, j) = (fast_floor(x / cw), fast_floor(y / ch));
            let (fx, fy) = (x - i as f64 * cw, y - j as f64 * ch);
            const LINE: f64 = 0.015;
            if fx < LINE || fy < LINE {
                [15.0, 15.0, 15.0]
            } else if hs(i, j) % 3 == 0 {
                [235.0, 232.0, 225.0]
            } else {
                palette(hs(i + 10, j))
            }
        }
        Pattern::Rings => {
            let r = ((x - w / 2.0).powi(2) + (y - h / 2.0).powi(2)).sqrt();
            let k = fast_floor(r / 0.05);
            palette(hs(k % 3, 0))
        }
        Pattern::Text => {
            const LINE_H: f64 = 0.045;
            const WORD: f64 = 0.03;
            let line = fast_floor(y / LINE_H);
            let in_ink = (y - line as f64 * LINE_H) > LINE_H * 0.45;
            let word = fast_floor(x / WORD);
            let margin = x < 0.04 || x > w - 0.04 || y < 0.05;
            if in_ink && !margin && hs(word, line) % 4 != 0 {
                [30.0, 30.0, 40.0]
            } else {
                [238.0, 236.0, 228.0]
            }
        }
        Pattern::Dots => {
            const CELL: f64 = 0.09;
            let (i, j) = (fast_floor(x / CELL), fast_floor(y / CELL));
            let (fx, fy) = (x / CELL - i as f64 - 0.5, y / CELL - j as f64 - 0.5);
            if fx * fx + fy * fy < 0.12 {
                palette(hs(i, j))
            } else {
                [245.0, 240.0, 225.0]
            }
        }
        Pattern::Landscape => {
            let horizon = h * (0.55 + 0.15 * (fbm(x * 4.0, 0.0, seed, 2) - 0.5));
            let (sx, sy) = (w * 0.7, h * 0.25);
            if (x - sx).powi(2) + (y - sy).powi(2) < 0.006 {
                [250.0, 210.0, 60.0]
            } else if y < horizon {
                mix([90.0, 150.0, 220.0], [200.0, 225.0, 245.0], y / horizon)
            } else {
                let g = fbm(x * 12.0, y * 12.0, seed, 2);
                mix([40.0, 110.0, 40.0], [110.0, 90.0, 50.0], g)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_and_deterministic() {
        for i in 0..200 {
            let (x, y) = (i as f64 * 0.37, i as f64 * 0.11);
            let v = fbm(x, y, 3, FBM_OCTAVES);
            assert!((0.0..1.0).contains(&v));
            assert_eq!(v, fbm(x, y, 3, FBM_OCTAVES));
        }
        assert_ne!(hash3(1, 2, 3, 4), hash3(1, 2, 3, 5));
    }
}
