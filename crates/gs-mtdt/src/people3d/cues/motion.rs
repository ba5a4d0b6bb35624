//! 3D motion cue: voxel change detection at 3 cm between consecutive frames. A proposal's
//! points that fall in voxels empty in the previous frame have moved.

use crate::people3d::config::MotionConfig;
use crate::people3d::voxel::{key_of, KeyMap};
use nalgebra::Vector3;

/// Keeps the previous frame's occupied fine voxels (of the proposals only: nothing else is
/// ever asked about).
#[derive(Debug, Clone)]
pub struct MotionCue {
    cfg: MotionConfig,
    prev: Option<KeyMap<()>>,
}

impl MotionCue {
    /// No previous frame yet.
    pub fn new(cfg: MotionConfig) -> Self {
        Self { cfg, prev: None }
    }

    /// Forgets the previous frame (e.g. after a camera jump).
    pub fn reset(&mut self) {
        self.prev = None;
    }

    /// Per proposal (its raw points), the fraction of points in newly occupied voxels;
    /// `None` on the first frame. Then remembers this frame.
    pub fn changed_fractions(&mut self, proposals: &[Vec<Vector3<f32>>]) -> Vec<Option<f64>> {
        let inv = (1.0 / self.cfg.voxel) as f32;
        let mut now: KeyMap<()> = KeyMap::default();
        let out = proposals
            .iter()
            .map(|pts| {
                let mut keys: KeyMap<()> = KeyMap::default();
                for p in pts {
                    keys.insert(key_of(p, inv), ());
                }
                let frac = self.prev.as_ref().map(|prev| {
                    let changed = keys.keys().filter(|k| !prev.contains_key(*k)).count();
                    changed as f64 / keys.len().max(1) as f64
                });
                now.extend(keys);
                frac
            })
            .collect();
        self.prev = Some(now);
        out
    }

    /// The cue's l in [0, 1]: motion is evidence, standing still is none against.
    pub fn likelihood(&self, fraction: Option<f64>) -> Option<f64> {
        fraction.map(|f| (f / self.cfg.full_fraction.max(f64::EPSILON)).min(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slab(x0: f32) -> Vec<Vector3<f32>> {
        (0..400)
            .map(|i| Vector3::new(x0 + (i % 20) as f32 * 0.01, (i / 20) as f32 * 0.05, 3.0))
            .collect()
    }

    #[test]
    fn moving_points_count_and_static_ones_do_not() {
        let mut cue = MotionCue::new(MotionConfig::default());
        let first = cue.changed_fractions(&[slab(0.0), slab(2.0)]);
        assert_eq!(first, vec![None, None]);
        // The first object moves 0.2 m, the second stays.
        let second = cue.changed_fractions(&[slab(0.2), slab(2.0)]);
        let moved = second[0].expect("seen");
        let still = second[1].expect("seen");
        assert!(moved > 0.5, "moved {moved}");
        assert!(still < 0.01, "still {still}");
        assert_eq!(cue.likelihood(Some(moved)), Some(1.0));
        assert_eq!(cue.likelihood(None), None);
    }
}
