//! Head location and orientation (thesis Tables 4-3 and 4-4) from a skeleton's face keypoints
//! lifted to 3D: the face looks from between the ears to the nose (from one ear when only one
//! is seen; across the ears, or the eyes, when the nose or the ears are missing), the head's
//! centre is between the ears or a head's radius behind the face. Yaw is measured about
//! gravity's up against the direction to the camera, pitch from the horizontal.

use crate::skeleton::Skeleton;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Parameters of the head pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HeadPoseConfig {
    /// Distance from the face's surface to the head's centre, metres.
    pub head_radius_m: f64,
    /// Seen from one ear, ear-to-nose leans this far toward that ear's side from the face's
    /// direction: atan(ear's offset to the side / nose's offset forward), degrees.
    pub one_ear_lean_deg: f64,
    /// The nose sits below the ears' line on a level head: the angle of ears-to-nose below
    /// the horizontal when the head is level, degrees (added to the measured pitch; 13 is
    /// the mean pitch error on gs-sim's postures_a, the tuning family).
    pub nose_below_ears_deg: f64,
}

impl Default for HeadPoseConfig {
    fn default() -> Self {
        Self {
            head_radius_m: 0.09,
            // Ears 7.5 cm to the side of the head's centre, the nose 10 cm ahead of it.
            one_ear_lean_deg: 36.87,
            nose_below_ears_deg: 13.0,
        }
    }
}

/// Where a head is and where its face looks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadPose {
    /// Head centre, camera frame, metres.
    pub position: [f64; 3],
    /// Unit direction the face looks to, camera frame.
    pub facing: [f64; 3],
    /// 0 facing the camera, positive turned toward the image's right, +-180 the back of the
    /// head to the camera, degrees; absent for a face looking straight up or down.
    pub yaw_deg: Option<f64>,
    /// Elevation of the face's direction, degrees (+90 face up); absent when only the ears'
    /// or eyes' line was seen (it has no elevation).
    pub pitch_deg: Option<f64>,
}

/// The head pose of a lifted skeleton, `up` gravity's up in the camera frame; `None` without
/// enough of the face in 3D.
pub fn head_pose(sk: &Skeleton, up: Vector3<f64>, cfg: &HeadPoseConfig) -> Option<HeadPose> {
    let u = up.try_normalize(1e-9)?;
    let p = |name: &str| sk.get(name).and_then(|k| k.xyz).map(Vector3::from);
    let (nose, re, le) = (p("nose"), p("right_ear"), p("left_ear"));
    let ears_mid = match (re, le) {
        (Some(r), Some(l)) => Some((r + l) * 0.5),
        _ => None,
    };
    // The face direction, and whether it has an elevation of its own.
    let lean = cfg.one_ear_lean_deg.to_radians();
    let (facing, has_pitch) = match (nose, ears_mid, re, le) {
        (Some(n), Some(m), _, _) => (n - m, true),
        // Ear-to-nose leans toward the seen ear's side: turned back about up (the person's
        // left is counter-clockwise about up from their facing).
        (Some(n), None, Some(r), None) => (turn(&(n - r), &u, -lean), true),
        (Some(n), None, None, Some(l)) => (turn(&(n - l), &u, lean), true),
        (None, Some(_), _, _) => (across(le?, re?, &u), false),
        _ => (across(p("left_eye")?, p("right_eye")?, &u), false),
    };
    let f = facing.try_normalize(1e-9)?;
    let position = match ears_mid {
        Some(m) => m,
        None => {
            let face: Vec<Vector3<f64>> = ["nose", "right_eye", "left_eye"]
                .iter()
                .filter_map(|n| p(n))
                .collect();
            let seen = if face.is_empty() {
                vec![re.or(le)?]
            } else {
                face
            };
            seen.iter().sum::<Vector3<f64>>() / seen.len() as f64 - f * cfg.head_radius_m
        }
    };
    let pitch_deg =
        has_pitch.then(|| f.dot(&u).clamp(-1.0, 1.0).asin().to_degrees() + cfg.nose_below_ears_deg);
    Some(HeadPose {
        position: position.into(),
        facing: f.into(),
        yaw_deg: yaw_deg(&position, &f, &u),
        pitch_deg,
    })
}

/// `v` turned by `angle` (radians, counter-clockwise) about the unit axis `axis`.
fn turn(v: &Vector3<f64>, axis: &Vector3<f64>, angle: f64) -> Vector3<f64> {
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), angle) * v
}

/// The face's direction from a left-right pair: perpendicular to the pair, level, forward.
fn across(left: Vector3<f64>, right: Vector3<f64>, up: &Vector3<f64>) -> Vector3<f64> {
    // Facing f with up u puts the person's left at u x f, so f = (left - right) x u.
    (left - right).cross(up)
}

/// Yaw of `facing` against the direction from `head` to the camera, about `up`.
pub fn yaw_deg(head: &Vector3<f64>, facing: &Vector3<f64>, up: &Vector3<f64>) -> Option<f64> {
    let level = |v: Vector3<f64>| (v - up * v.dot(up)).try_normalize(1e-9);
    let to_camera = level(-head)?;
    let h = level(*facing)?;
    Some(
        to_camera
            .cross(&h)
            .dot(up)
            .atan2(to_camera.dot(&h))
            .to_degrees(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Keypoint, Turn};

    fn lifted(points: &[(&str, [f64; 3])]) -> Skeleton {
        Skeleton {
            keypoints: points
                .iter()
                .map(|(name, xyz)| Keypoint {
                    name: (*name).into(),
                    x: 0.0,
                    y: 0.0,
                    xyz: Some(*xyz),
                    confidence: 0.8,
                })
                .collect(),
            turn: Turn::None,
            bbox: gs_core::BBox::new(0.0, 0.0, 10.0, 10.0),
        }
    }

    /// Camera frame: x right, y down, z forward; up = -y.
    const UP: Vector3<f64> = Vector3::new(0.0, -1.0, 0.0);

    #[test]
    fn a_face_toward_the_camera_has_yaw_0_and_one_turned_right_has_yaw_90() {
        let cfg = HeadPoseConfig::default();
        // Head 3 m ahead, facing the camera: the person's left ear is on the image's right.
        let front = lifted(&[
            ("nose", [0.0, 0.0, 2.9]),
            ("right_ear", [-0.08, 0.0, 3.0]),
            ("left_ear", [0.08, 0.0, 3.0]),
        ]);
        let cfg = HeadPoseConfig {
            nose_below_ears_deg: 0.0,
            ..cfg
        };
        let h = head_pose(&front, UP, &cfg).expect("pose");
        assert!(h.yaw_deg.expect("yaw").abs() < 1e-6, "{h:?}");
        assert!(h.pitch_deg.expect("pitch").abs() < 1e-6);
        assert!((h.position[2] - 3.0).abs() < 1e-9);
        // Turned to face the image's right (+x), in profile: the right ear toward the
        // camera, 7.5 cm from the head's centre; the nose 10 cm ahead of it.
        let right = lifted(&[("nose", [0.1, 0.0, 3.0]), ("right_ear", [0.0, 0.0, 2.925])]);
        let h = head_pose(&right, UP, &cfg).expect("pose");
        assert!((h.yaw_deg.expect("yaw") - 90.0).abs() < 0.5, "{h:?}");
        assert!((h.facing[0] - 1.0).abs() < 1e-6, "{h:?}");
        // The back of the head: ears only, left ear now on the image's left.
        let back = lifted(&[
            ("right_ear", [0.08, 0.0, 3.0]),
            ("left_ear", [-0.08, 0.0, 3.0]),
        ]);
        let h = head_pose(&back, UP, &cfg).expect("pose");
        assert!(
            (h.yaw_deg.expect("yaw").abs() - 180.0).abs() < 1e-6,
            "{h:?}"
        );
        assert!(h.pitch_deg.is_none());
    }

    #[test]
    fn a_face_looking_up_has_pitch_90_and_the_centre_lies_behind_the_face() {
        let cfg = HeadPoseConfig::default();
        let up = lifted(&[("nose", [0.0, -0.1, 3.0]), ("right_eye", [0.0, -0.1, 3.0])]);
        // A nose and one eye: neither an ear to look from nor a pair to look across.
        assert!(head_pose(&up, UP, &cfg).is_none());
        let lying = lifted(&[
            ("nose", [0.0, -0.1, 3.0]),
            ("right_ear", [-0.08, 0.0, 3.0]),
            ("left_ear", [0.08, 0.0, 3.0]),
        ]);
        let h = head_pose(&lying, UP, &cfg).expect("pose");
        let want = 90.0 + cfg.nose_below_ears_deg;
        assert!((h.pitch_deg.expect("pitch") - want).abs() < 1e-6, "{h:?}");
        assert!(h.yaw_deg.is_none(), "a face looking up has no yaw");
        let one_ear = lifted(&[("nose", [0.0, 0.0, 2.9]), ("right_eye", [-0.03, 0.0, 2.92])]);
        assert!(head_pose(&one_ear, UP, &cfg).is_none(), "no pair, no ear");
        let eyes = lifted(&[
            ("nose", [0.0, 0.0, 2.9]),
            ("right_eye", [-0.03, 0.0, 2.92]),
            ("left_eye", [0.03, 0.0, 2.92]),
            ("right_ear", [-0.08, 0.0, 3.0]),
        ]);
        let h = head_pose(&eyes, UP, &cfg).expect("pose");
        // Centre a radius behind the face's points (nose and eyes at ~2.913 m).
        assert!(
            (h.position[2] - (2.913 + cfg.head_radius_m)).abs() < 0.03,
            "{h:?}"
        );
    }
}
