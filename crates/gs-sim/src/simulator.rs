//! The simulator: validates a config once, then renders any frame by index, deterministically.

use crate::config::{Posture, SimConfig};
use crate::error::SimError;
use crate::person::Body;
use crate::render::{render_view, PersonStats};
use crate::scene::Scene;
use gs_core::{BBox, ColorImage, DepthImage, Pose, RgbdFrame};
use nalgebra::{Point3, Vector3};
use std::f64::consts::{FRAC_1_SQRT_2, SQRT_2, TAU};

/// One period of a gimbal's slow attitude drift, seconds.
const ATTITUDE_DRIFT_PERIOD_S: f64 = 20.0;

/// Ground truth of one person in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonTruth {
    /// The person's id (`PersonSpec::id`).
    pub id: u64,
    /// Standing, sitting or lying (`PersonSpec::posture`).
    pub posture: Posture,
    /// Where a search team should go: the body's centre on the ground (z = 0), world frame,
    /// metres; the floor point under a standing or walking person, the middle of the
    /// footprint of a sitting or lying one.
    pub ground_world: [f64; 3],
    /// Centre of the head, world frame, metres.
    pub head_world: [f64; 3],
    /// Centre of the head, camera frame (x right, y down, z forward), metres.
    pub head_cam: [f64; 3],
    /// The unit direction the face looks to, world (the heading; up for a person lying on
    /// their back).
    pub face_world: [f64; 3],
    /// Projected extent of the whole body clipped to the image; `None` when no pixel of
    /// the person is visible.
    pub bbox: Option<BBox>,
    /// Visible pixels / pixels of the whole projected body (occlusion by other people,
    /// furniture and the image border lower it); 0 when out of view.
    pub visibility: f64,
}

/// One rendered frame with its exact ground truth.
#[derive(Debug, Clone)]
pub struct SimFrame {
    /// Colour + depth; `seq = index + 1`, `timestamp_ns` from the frame rate, no pose hint.
    pub frame: RgbdFrame,
    /// Camera pose `T_world_cam`.
    pub pose: Pose,
    /// Every configured person (also those out of view, with `bbox: None`).
    pub people: Vec<PersonTruth>,
    /// The floor in the camera frame: `a x + b y + c z + d = 0`, unit normal pointing up.
    pub ground_plane_cam: [f64; 4],
}

/// A configured simulation; `render` is pure and may be called from several threads.
#[derive(Debug, Clone)]
pub struct Simulator {
    cfg: SimConfig,
    scene: Scene,
}

fn invalid(msg: impl Into<String>) -> SimError {
    SimError::InvalidConfig(msg.into())
}

/// Range of plausible body heights, metres.
const HEIGHT_RANGE: (f64, f64) = (0.5, 2.5);

fn validate(cfg: &SimConfig) -> Result<(), SimError> {
    cfg.intrinsics.validate()?;
    if !(cfg.depth_scale.is_finite() && cfg.depth_scale > 0.0) {
        return Err(invalid(format!(
            "depth_scale must be > 0, got {}",
            cfg.depth_scale
        )));
    }
    if !(cfg.fps.is_finite() && cfg.fps > 0.0) {
        return Err(invalid(format!("fps must be > 0, got {}", cfg.fps)));
    }
    if cfg.frames == 0 {
        return Err(invalid("frames must be at least 1"));
    }
    let n = &cfg.noise;
    let finite = [
        n.sigma_coeff,
        n.min_range,
        n.max_range,
        n.grazing_deg,
        n.dropout,
    ];
    if finite.iter().any(|v| !v.is_finite() || *v < 0.0) || n.min_range >= n.max_range {
        return Err(invalid(format!(
            "depth noise values must be >= 0 and min < max: {n:?}"
        )));
    }
    if n.dropout > 1.0 || !(cfg.color_noise.is_finite() && cfg.color_noise >= 0.0) {
        return Err(invalid("dropout must be in [0, 1] and color_noise >= 0"));
    }
    if cfg.room.size.iter().any(|s| !s.is_finite() || *s <= 0.0) {
        return Err(invalid(format!(
            "room size must be positive: {:?}",
            cfg.room.size
        )));
    }
    for p in &cfg.people {
        if !(p.height >= HEIGHT_RANGE.0 && p.height <= HEIGHT_RANGE.1) {
            return Err(invalid(format!("person {}: height {} m", p.id, p.height)));
        }
        if !(p.speed.is_finite() && p.speed >= 0.0 && p.start_offset.is_finite()) {
            return Err(invalid(format!("person {}: speed/start_offset", p.id)));
        }
        if p.waypoints.is_empty() || p.waypoints.iter().flatten().any(|v| !v.is_finite()) {
            return Err(invalid(format!("person {}: needs finite waypoints", p.id)));
        }
    }
    Ok(())
}

impl Simulator {
    /// Checks the config and builds the static scene.
    pub fn new(cfg: SimConfig) -> Result<Self, SimError> {
        validate(&cfg)?;
        let scene = Scene::new(&cfg.room);
        Ok(Self { cfg, scene })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.cfg.frames
    }

    /// Always false (a simulator has at least one frame).
    pub fn is_empty(&self) -> bool {
        self.cfg.frames == 0
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Time of frame `index` since frame 0, seconds.
    pub fn time_s(&self, index: usize) -> f64 {
        index as f64 / self.cfg.fps
    }

    /// Timestamp of frame `index`, nanoseconds.
    pub fn timestamp_ns(&self, index: usize) -> i64 {
        self.cfg.start_time_ns + (self.time_s(index) * 1e9).round() as i64
    }

    /// Camera pose `T_world_cam` of frame `index` (cheap: no rendering).
    pub fn pose(&self, index: usize) -> Pose {
        self.cfg
            .trajectory
            .pose(self.time_s(index), self.cfg.duration_s())
    }

    /// The GNSS fix of frame `index` at camera pose `pose`: the true position plus seeded
    /// noise, on every `geo.every`-th frame.
    fn gps(&self, index: usize, pose: &Pose) -> Option<gs_core::GeoFix> {
        let g = self.cfg.geo.as_ref()?;
        if !index.is_multiple_of(g.every.max(1)) {
            return None;
        }
        // Its own stream (seed + 1) so depth and colour noise stay as they were.
        let mut rng = crate::noise::NoiseRng::for_frame(self.cfg.seed.wrapping_add(1), index);
        let noise = Vector3::new(rng.gauss(), rng.gauss(), rng.gauss()) * g.sigma_m;
        gs_geo::EnuFrame::new(g.origin).to_geo(&(pose.translation.vector + noise))
    }

    /// The gimbal's attitude of frame `index`: the true one plus a slow drift and jitter.
    fn attitude(&self, index: usize, pose: &Pose) -> Option<gs_core::CameraAttitude> {
        let sigma = self.cfg.geo.as_ref()?.attitude_sigma_deg?;
        let truth = gs_core::CameraAttitude::from_rotation_enu(&pose.rotation);
        // Its own stream (seed + 2); the drift's phase per axis is fixed by the seed.
        let mut rng = crate::noise::NoiseRng::for_frame(self.cfg.seed.wrapping_add(2), index);
        let mut phase = crate::noise::NoiseRng::for_frame(self.cfg.seed.wrapping_add(3), 0);
        let t = self.time_s(index);
        let mut err = || {
            let drift = (TAU * t / ATTITUDE_DRIFT_PERIOD_S + TAU * phase.uniform()).sin();
            sigma * FRAC_1_SQRT_2 * (drift * SQRT_2 + rng.gauss())
        };
        let (dy, dp, dr) = (err(), err(), err());
        gs_core::CameraAttitude::new(
            (truth.yaw_deg + dy).rem_euclid(360.0),
            (truth.pitch_deg + dp).clamp(-90.0, 90.0),
            (truth.roll_deg + dr + 180.0).rem_euclid(360.0) - 180.0,
        )
        .ok()
    }

    /// The barometer's height above the ground of frame `index` (ground z = 0).
    fn height_agl(&self, index: usize, pose: &Pose) -> Option<gs_core::HeightAgl> {
        let sigma = self.cfg.geo.as_ref()?.agl_sigma_m?;
        let mut rng = crate::noise::NoiseRng::for_frame(self.cfg.seed.wrapping_add(4), index);
        gs_core::HeightAgl::new(pose.translation.vector.z + sigma * rng.gauss()).ok()
    }

    /// Renders frame `index`: the same index always gives the same bytes.
    pub fn render(&self, index: usize) -> Result<SimFrame, SimError> {
        if index >= self.cfg.frames {
            return Err(SimError::IndexOutOfRange {
                index,
                len: self.cfg.frames,
            });
        }
        let t = self.time_s(index);
        let pose = self.pose(index);
        let bodies: Vec<Body> = self.cfg.people.iter().map(|p| Body::at(p, t)).collect();
        let out = render_view(&self.cfg, &self.scene, &bodies, &pose, index);
        let k = &self.cfg.intrinsics;
        let color = ColorImage::new(k.width, k.height, out.color)?;
        let depth = DepthImage::new(k.width, k.height, out.depth, self.cfg.depth_scale)?;
        let people = bodies
            .iter()
            .zip(&out.stats)
            .map(|(b, s)| truth(b, s, &pose, k.width, k.height))
            .collect();
        let frame = RgbdFrame {
            seq: index as u64 + 1,
            timestamp_ns: self.timestamp_ns(index),
            color,
            depth: Some(depth),
            pose_hint: self.cfg.geo.as_ref().filter(|g| g.pose_hint).map(|_| pose),
            gps: self.gps(index, &pose),
            attitude: self.attitude(index, &pose),
            height_agl: self.height_agl(index, &pose),
        };
        Ok(SimFrame {
            frame,
            pose,
            people,
            ground_plane_cam: ground_plane_cam(&pose),
        })
    }
}

/// The world floor z = 0 expressed in the camera frame, normal up.
pub fn ground_plane_cam(pose: &Pose) -> [f64; 4] {
    let n = pose.rotation.inverse() * Vector3::z();
    // Camera centre is at signed height t.z above the floor.
    [n.x, n.y, n.z, pose.translation.vector.z]
}

fn truth(b: &Body, s: &PersonStats, pose: &Pose, w: u32, h: u32) -> PersonTruth {
    let hw = b.head_world();
    let gw = b.ground_world();
    let hc = pose.inverse_transform_point(&Point3::from(hw));
    let visibility = if s.total_px > 0 {
        s.visible_px as f64 / s.total_px as f64
    } else {
        0.0
    };
    let bbox = (s.visible_px > 0).then(|| {
        let x0 = s.min_u.max(0) as f64;
        let y0 = s.min_v.max(0) as f64;
        let x1 = (s.max_u + 1).min(w as i64) as f64;
        let y1 = (s.max_v + 1).min(h as i64) as f64;
        BBox::new(x0, y0, x1 - x0, y1 - y0)
    });
    PersonTruth {
        id: b.id,
        posture: b.posture,
        ground_world: [gw.x, gw.y, gw.z],
        head_world: [hw.x, hw.y, hw.z],
        head_cam: [hc.x, hc.y, hc.z],
        face_world: {
            let f = b.face_world();
            [f.x, f.y, f.z]
        },
        bbox,
        visibility,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn standing_sitting_and_lying_people_are_seen_from_above() {
        let sim = Simulator::new(SimConfig::postures_from_above().scaled(0.5)).expect("sim");
        let f = sim.render(0).expect("frame");
        let k = &sim.config().intrinsics;
        for p in &f.people {
            let b = p.bbox.as_ref().expect("in view");
            assert!(p.visibility > 0.5, "{p:?}");
            // The head projects into the box and matches its world position.
            let px = k.project(&Point3::from(p.head_cam)).expect("in front");
            assert!(
                px.x >= b.x && px.x <= b.x + b.w && px.y >= b.y && px.y <= b.y + b.h,
                "{p:?} head at {px:?}"
            );
            let hw = f.pose.transform_point(&Point3::from(p.head_cam));
            assert!((hw.coords - Vector3::from(p.head_world)).norm() < 1e-9);
            assert_eq!(p.ground_world[2], 0.0);
        }
        let find = |posture| {
            f.people
                .iter()
                .find(|p| p.posture == posture)
                .expect("configured")
        };
        let (standing, lying) = (find(Posture::Standing), find(Posture::Lying));
        let (sb, lb) = (standing.bbox.expect("seen"), lying.bbox.expect("seen"));
        // Looking straight down, image u is world x: the lying person's heading. A standing
        // person's box is their shoulders and, off the nadir, their side in perspective.
        assert!(
            lb.w > 1.6 * sb.w.max(sb.h) && lb.w > 2.0 * lb.h,
            "lying {lb:?}, standing {sb:?}"
        );
        assert!(find(Posture::Sitting).head_world[2] < standing.head_world[2] * 0.6);
        assert!(lying.head_world[2] < 0.35);
        let again = sim.render(0).expect("frame");
        assert_eq!(f.frame.color.data, again.frame.color.data);
        assert_eq!(f.people, again.people);
    }
}
