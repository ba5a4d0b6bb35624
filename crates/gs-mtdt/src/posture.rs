//! Standing, sitting or lying, from a skeleton's torso and thighs: a lying person's torso is
//! far from vertical; a sitting person's thighs are far from vertical, or foreshortened to a
//! stub when they point at the camera. Vertical is gravity's up when it is known in the
//! camera frame (with the keypoints' 3D positions), else the image's vertical (a camera held
//! upright; a drone looking straight down needs the 3D path).

use crate::skeleton::Skeleton;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A person's posture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Posture {
    /// Upright on their legs.
    Standing,
    /// Torso upright, thighs not.
    Sitting,
    /// Torso near horizontal.
    Lying,
    /// Too little of the body was found to tell.
    Unknown,
}

impl Posture {
    /// The stored and served name.
    pub fn as_str(self) -> &'static str {
        match self {
            Posture::Standing => "standing",
            Posture::Sitting => "sitting",
            Posture::Lying => "lying",
            Posture::Unknown => "unknown",
        }
    }

    /// The posture of a stored name.
    pub fn parse(s: &str) -> Option<Self> {
        [
            Posture::Standing,
            Posture::Sitting,
            Posture::Lying,
            Posture::Unknown,
        ]
        .into_iter()
        .find(|p| p.as_str() == s)
    }
}

/// Thresholds of the posture rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PostureConfig {
    /// A torso further than this from vertical is lying, degrees.
    pub lying_torso_deg: f64,
    /// Thighs further than this from vertical are sitting, degrees.
    pub sitting_thigh_deg: f64,
    /// Thighs shorter than this fraction of the torso point at the camera: sitting.
    pub short_thigh: f64,
    /// Hip-to-ankle shorter than this fraction of the torso (no knee found): sitting.
    pub short_leg: f64,
    /// No legs found and the hips within this fraction of the box's height from its bottom:
    /// sitting.
    pub sitting_hip_margin: f64,
}

impl Default for PostureConfig {
    fn default() -> Self {
        Self {
            lying_torso_deg: 55.0,
            sitting_thigh_deg: 50.0,
            short_thigh: 0.45,
            short_leg: 0.9,
            sitting_hip_margin: 0.25,
        }
    }
}

/// The posture of a skeleton. With `up` (gravity's up in the camera frame) and 3D keypoints
/// the rules run in 3D; otherwise in the image, where down is +y.
pub fn classify(sk: &Skeleton, up: Option<Vector3<f64>>, cfg: &PostureConfig) -> Posture {
    let three_d = up.and_then(|u| u.try_normalize(1e-9)).filter(|_| {
        ["neck", "right_hip", "left_hip"]
            .iter()
            .any(|n| sk.get(n).is_some_and(|k| k.xyz.is_some()))
    });
    let point = |name: &str| -> Option<Vector3<f64>> {
        let k = sk.get(name)?;
        match three_d {
            Some(_) => k.xyz.map(Vector3::from),
            None => Some(Vector3::new(k.x, k.y, 0.0)),
        }
    };
    // "Down" in the space the points are in.
    let down = match three_d {
        Some(u) => -u,
        None => Vector3::new(0.0, 1.0, 0.0),
    };
    let mid = |a: &str, b: &str| match (point(a), point(b)) {
        (Some(p), Some(q)) => Some((p + q) * 0.5),
        (p, q) => p.or(q),
    };
    let Some(neck) = point("neck").or_else(|| mid("right_shoulder", "left_shoulder")) else {
        // No upper body (cut off by the frame's edge, hidden): the thighs alone tell.
        return match (mid("right_hip", "left_hip"), mid("right_knee", "left_knee")) {
            (Some(hip), Some(knee)) if angle_deg(&(knee - hip), &down) > cfg.sitting_thigh_deg => {
                Posture::Sitting
            }
            (Some(_), Some(_)) => Posture::Standing,
            _ => Posture::Unknown,
        };
    };
    let Some(hip) = mid("right_hip", "left_hip") else {
        // No hips (a lying person's legs are often lost): the head-to-neck axis still tells
        // lying from upright, not sitting from standing.
        return match head_centre(&point) {
            Some(head) if angle_deg(&(neck - head), &down) > cfg.lying_torso_deg => Posture::Lying,
            _ => Posture::Unknown,
        };
    };
    let torso = hip - neck;
    let torso_len = torso.norm();
    if torso_len < 1e-9 {
        return Posture::Unknown;
    }
    if angle_deg(&torso, &down) > cfg.lying_torso_deg {
        return Posture::Lying;
    }
    if let Some(knee) = mid("right_knee", "left_knee") {
        let thigh = knee - hip;
        let sitting = thigh.norm() < cfg.short_thigh * torso_len
            || angle_deg(&thigh, &down) > cfg.sitting_thigh_deg;
        return if sitting {
            Posture::Sitting
        } else {
            Posture::Standing
        };
    }
    match mid("right_ankle", "left_ankle") {
        Some(ankle) if (ankle - hip).norm() < cfg.short_leg * torso_len => Posture::Sitting,
        Some(_) => Posture::Standing,
        // No legs found: hips at the bottom of the person's box have nothing below them, a
        // person sitting on the ground with legs stretched forward (the network rarely finds
        // such legs). A standing person whose legs are hidden looks the same: a known limit.
        None => {
            let hip_y = sk
                .keypoints
                .iter()
                .filter(|k| k.name.ends_with("_hip"))
                .map(|k| k.y)
                .fold(f64::NAN, f64::max);
            let b = &sk.bbox;
            if b.h > 0.0 && (b.y + b.h - hip_y) < cfg.sitting_hip_margin * b.h {
                Posture::Sitting
            } else {
                Posture::Unknown
            }
        }
    }
}

/// The mean of the face's keypoints found (nose, eyes, ears).
fn head_centre(point: &impl Fn(&str) -> Option<Vector3<f64>>) -> Option<Vector3<f64>> {
    let parts: Vec<Vector3<f64>> = ["nose", "right_eye", "left_eye", "right_ear", "left_ear"]
        .iter()
        .filter_map(|n| point(n))
        .collect();
    (!parts.is_empty()).then(|| parts.iter().sum::<Vector3<f64>>() / parts.len() as f64)
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let c = a.dot(b) / (a.norm() * b.norm());
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Keypoint, Turn};

    fn sk(points: &[(&str, f64, f64)]) -> Skeleton {
        Skeleton {
            keypoints: points
                .iter()
                .map(|&(name, x, y)| Keypoint {
                    name: name.into(),
                    x,
                    y,
                    xyz: None,
                    confidence: 0.8,
                })
                .collect(),
            turn: Turn::None,
            bbox: gs_core::BBox::new(0.0, 0.0, 400.0, 400.0),
        }
    }

    const CFG: PostureConfig = PostureConfig {
        lying_torso_deg: 55.0,
        sitting_thigh_deg: 50.0,
        short_thigh: 0.45,
        short_leg: 0.9,
        sitting_hip_margin: 0.25,
    };

    #[test]
    fn upright_legs_stand_and_bent_or_foreshortened_thighs_sit() {
        let standing = sk(&[
            ("neck", 100.0, 100.0),
            ("right_hip", 95.0, 160.0),
            ("left_hip", 105.0, 160.0),
            ("right_knee", 95.0, 210.0),
            ("left_knee", 106.0, 212.0),
        ]);
        assert_eq!(classify(&standing, None, &CFG), Posture::Standing);
        // Side view: thighs horizontal.
        let side = sk(&[
            ("neck", 100.0, 100.0),
            ("right_hip", 100.0, 160.0),
            ("right_knee", 150.0, 165.0),
            ("right_ankle", 150.0, 215.0),
        ]);
        assert_eq!(classify(&side, None, &CFG), Posture::Sitting);
        // Front view: thighs point at the camera, a stub in the image.
        let front = sk(&[
            ("neck", 100.0, 100.0),
            ("right_hip", 95.0, 160.0),
            ("left_hip", 105.0, 160.0),
            ("right_knee", 94.0, 175.0),
            ("left_knee", 107.0, 176.0),
        ]);
        assert_eq!(classify(&front, None, &CFG), Posture::Sitting);
        // Only ankles, close under the hips: legs folded.
        let folded = sk(&[
            ("neck", 100.0, 100.0),
            ("left_hip", 100.0, 160.0),
            ("left_ankle", 102.0, 190.0),
        ]);
        assert_eq!(classify(&folded, None, &CFG), Posture::Sitting);
    }

    #[test]
    fn a_horizontal_torso_lies_and_a_torso_alone_is_unknown() {
        let lying = sk(&[
            ("neck", 100.0, 100.0),
            ("right_hip", 160.0, 104.0),
            ("right_knee", 210.0, 106.0),
        ]);
        assert_eq!(classify(&lying, None, &CFG), Posture::Lying);
        // Hips lost: the head beside the neck still says lying; above it, nothing.
        let head_only = sk(&[
            ("nose", 60.0, 102.0),
            ("left_eye", 62.0, 98.0),
            ("neck", 100.0, 100.0),
        ]);
        assert_eq!(classify(&head_only, None, &CFG), Posture::Lying);
        let upright_head = sk(&[("nose", 100.0, 80.0), ("neck", 100.0, 100.0)]);
        assert_eq!(classify(&upright_head, None, &CFG), Posture::Unknown);
        let torso = sk(&[("neck", 100.0, 100.0), ("right_hip", 100.0, 160.0)]);
        assert_eq!(classify(&torso, None, &CFG), Posture::Unknown);
        let head = sk(&[("nose", 100.0, 100.0), ("neck", 100.0, 110.0)]);
        assert_eq!(classify(&head, None, &CFG), Posture::Unknown);
    }

    #[test]
    fn with_gravity_a_person_seen_from_above_lies_by_their_3d_torso() {
        // A camera looking straight down (up = -z, toward the camera): in the image the
        // torso runs top to bottom, as a standing person's would.
        let mut from_above = sk(&[
            ("neck", 100.0, 100.0),
            ("right_hip", 100.0, 160.0),
            ("right_knee", 100.0, 210.0),
        ]);
        for (k, y) in from_above.keypoints.iter_mut().zip([0.0, 0.55, 1.0]) {
            k.xyz = Some([0.0, y, 10.0]);
        }
        assert_eq!(classify(&from_above, None, &CFG), Posture::Standing);
        let up = Vector3::new(0.0, 0.0, -1.0);
        assert_eq!(classify(&from_above, Some(up), &CFG), Posture::Lying);
        // The same camera over a standing person: the torso runs along the view ray.
        for (k, z) in from_above.keypoints.iter_mut().zip([8.5, 9.05, 9.5]) {
            k.xyz = Some([0.0, 0.0, z]);
        }
        assert_eq!(classify(&from_above, Some(up), &CFG), Posture::Standing);
    }

    #[test]
    fn names_round_trip() {
        for p in [
            Posture::Standing,
            Posture::Sitting,
            Posture::Lying,
            Posture::Unknown,
        ] {
            assert_eq!(Posture::parse(p.as_str()), Some(p));
        }
        assert_eq!(Posture::parse("kneeling"), None);
    }
}
