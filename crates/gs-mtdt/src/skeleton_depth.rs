//! Keypoints lifted to 3D with the frame's depth: each keypoint's camera-frame position from
//! the depth around it. Joints sit near the silhouette's edge, where a pixel may already be
//! background, so the nearer of the window's measurements are taken (a low quantile).

use crate::skeleton::Skeleton;
use gs_core::{DepthImage, Intrinsics};
use serde::{Deserialize, Serialize};

/// Parameters of the lift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LiftConfig {
    /// Half-size of the depth window around a keypoint, pixels.
    pub window: u32,
    /// Depth beyond this is not trusted, metres.
    pub max_depth_m: f64,
    /// The window's depth taken: this quantile of its measurements (near end: the person is
    /// in front of what lies behind them).
    pub near_quantile: f64,
}

impl Default for LiftConfig {
    fn default() -> Self {
        Self {
            window: 6,
            max_depth_m: 10.0,
            near_quantile: 0.05,
        }
    }
}

/// Fills each keypoint's `xyz` where the depth (registered to the colour image, same size)
/// has measurements around it; returns how many were lifted.
pub fn lift(sk: &mut Skeleton, depth: &DepthImage, k: &Intrinsics, cfg: &LiftConfig) -> usize {
    let mut lifted = 0;
    for kp in &mut sk.keypoints {
        kp.xyz = near_depth(depth, kp.x, kp.y, cfg).map(|z| {
            let p = k.back_project(kp.x, kp.y, z);
            [p.x, p.y, p.z]
        });
        lifted += usize::from(kp.xyz.is_some());
    }
    lifted
}

/// The near quantile of the valid depths in the window around (x, y), metres.
fn near_depth(depth: &DepthImage, x: f64, y: f64, cfg: &LiftConfig) -> Option<f64> {
    if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
        return None;
    }
    let (cx, cy) = (x as u32, y as u32);
    if cx >= depth.width || cy >= depth.height {
        return None;
    }
    let r = cfg.window;
    let mut zs: Vec<f64> = Vec::new();
    for v in cy.saturating_sub(r)..=(cy + r).min(depth.height - 1) {
        for u in cx.saturating_sub(r)..=(cx + r).min(depth.width - 1) {
            if let Some(z) = depth.metres(u, v) {
                let z = f64::from(z);
                if z.is_finite() && z > 0.0 && z <= cfg.max_depth_m {
                    zs.push(z);
                }
            }
        }
    }
    if zs.is_empty() {
        return None;
    }
    zs.sort_by(f64::total_cmp);
    Some(zs[(zs.len() as f64 * cfg.near_quantile) as usize])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Keypoint, Turn};

    fn one(x: f64, y: f64) -> Skeleton {
        Skeleton {
            keypoints: vec![Keypoint {
                name: "neck".into(),
                x,
                y,
                xyz: None,
                confidence: 0.9,
            }],
            turn: Turn::None,
            bbox: gs_core::BBox::new(0.0, 0.0, 400.0, 400.0),
        }
    }

    #[test]
    fn a_keypoint_on_a_person_before_a_wall_takes_the_persons_depth() {
        let k = Intrinsics::kinect();
        let (w, h) = (k.width, k.height);
        // A wall at 4 m; a person at 2 m covering x < 322 (the keypoint at 321 is on the edge).
        let data: Vec<u16> = (0..w * h)
            .map(|i| if i % w < 322 { 2000 } else { 4000 })
            .collect();
        let depth = DepthImage::new(w, h, data, 1000.0).expect("depth");
        let mut sk = one(321.0, 240.0);
        assert_eq!(lift(&mut sk, &depth, &k, &LiftConfig::default()), 1);
        let p = sk.keypoints[0].xyz.expect("lifted");
        let want = k.back_project(321.0, 240.0, 2.0);
        assert!((p[2] - 2.0).abs() < 1e-9, "{p:?}");
        assert!((p[0] - want.x).abs() < 1e-9 && (p[1] - want.y).abs() < 1e-9);
    }

    #[test]
    fn no_depth_or_a_keypoint_off_the_image_stays_2d() {
        let k = Intrinsics::kinect();
        let depth = DepthImage::new(
            k.width,
            k.height,
            vec![0; (k.width * k.height) as usize],
            1000.0,
        )
        .expect("depth");
        let mut sk = one(100.0, 100.0);
        assert_eq!(lift(&mut sk, &depth, &k, &LiftConfig::default()), 0);
        let mut off = one(-5.0, f64::NAN);
        assert_eq!(lift(&mut off, &depth, &k, &LiftConfig::default()), 0);
        assert!(off.keypoints[0].xyz.is_none());
    }
}
