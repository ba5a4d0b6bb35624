//! Depth head-and-shoulder template: the proposal's top 0.57 m seen side-on (lateral to the
//! viewing ray, against height) should be a narrow head on wide shoulders.

use crate::people3d::config::ShapeConfig;

/// Normalised cross-correlation in [-1, 1] between the occupancy of the proposal's top
/// band and the template. `lateral` and `depth_below_top` are per point: the offset across
/// the viewing direction from the head, and how far below the top it is (metres).
/// `None` when the band holds too few cells to say anything.
pub fn head_shoulder_score(points: &[(f64, f64)], cfg: &ShapeConfig) -> Option<f64> {
    let rows = ((cfg.head_height + cfg.shoulder_height) / cfg.cell).round() as usize;
    // Half-width of the grid: shoulders plus two cells of margin on each side.
    let half_cols = (cfg.shoulder_width / 2.0 / cfg.cell).ceil() as i64 + 2;
    let cols = (2 * half_cols) as usize;
    let mut occ = vec![0.0f64; rows * cols];
    for &(lat, below) in points {
        if below < 0.0 {
            continue;
        }
        let r = (below / cfg.cell) as usize;
        let c = (lat / cfg.cell).floor() as i64 + half_cols;
        if r < rows && (0..cols as i64).contains(&c) {
            occ[r * cols + c as usize] = 1.0;
        }
    }
    let head_rows = (cfg.head_height / cfg.cell).round() as usize;
    let template: Vec<f64> = (0..rows * cols)
        .map(|i| {
            let (r, c) = (i / cols, i % cols);
            let centre = (c as f64 - half_cols as f64 + 0.5) * cfg.cell;
            let half = if r < head_rows {
                cfg.head_width / 2.0
            } else {
                cfg.shoulder_width / 2.0
            };
            if centre.abs() <= half {
                1.0
            } else {
                -1.0
            }
        })
        .collect();
    if occ.iter().sum::<f64>() < rows as f64 {
        return None;
    }
    ncc(&occ, &template)
}

fn ncc(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut num, mut da, mut db) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        num += (x - ma) * (y - mb);
        da += (x - ma).powi(2);
        db += (y - mb).powi(2);
    }
    let den = (da * db).sqrt();
    (den > 0.0).then(|| num / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points filling a profile whose half-width at depth `below` is `half(below)`.
    fn profile(half: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
        let mut v = Vec::new();
        let mut below = 0.0;
        while below < 0.6 {
            let h = half(below);
            let mut x = -h;
            while x <= h {
                v.push((x, below));
                x += 0.02;
            }
            below += 0.02;
        }
        v
    }

    #[test]
    fn head_on_shoulders_beats_a_box_and_a_pole() {
        let cfg = ShapeConfig::default();
        let person = head_shoulder_score(&profile(|b| if b < 0.27 { 0.11 } else { 0.24 }), &cfg)
            .expect("person");
        let boxy = head_shoulder_score(&profile(|_| 0.3), &cfg).expect("box");
        let pole = head_shoulder_score(&profile(|_| 0.05), &cfg).expect("pole");
        assert!(person > 0.7, "person {person}");
        assert!(person > boxy + 0.3, "person {person} box {boxy}");
        assert!(person > pole + 0.3, "person {person} pole {pole}");
        assert_eq!(head_shoulder_score(&[(0.0, 0.0)], &cfg), None);
    }
}
