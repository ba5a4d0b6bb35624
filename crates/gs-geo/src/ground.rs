//! Where a person seen by a colour-only camera is: the ray through the person's ground point
//! in the image, turned into ENU by the camera's attitude, meets the ground plane at the
//! camera's height above ground. Its horizontal uncertainty follows from the GNSS fix, the
//! attitude's and the height's errors and the ray's angle to the ground: a ray that grazes
//! the ground puts the person far and very uncertain, so rays too flat are refused.

use nalgebra::{Isometry3, Vector3};

/// Errors of the inputs and limits of the intersection.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundConfig {
    /// Standard deviation of the camera's attitude (each axis), degrees: a consumer gimbal's
    /// heading is good to a degree or two.
    pub attitude_sigma_deg: f64,
    /// Standard deviation of the height above ground, metres (barometer drift and uneven
    /// ground).
    pub height_sigma_m: f64,
    /// Standard deviation of the ground point in the image, pixels (the box's bottom edge).
    pub pixel_sigma_px: f64,
    /// Rays less steep than this below the horizon are not intersected, degrees.
    pub min_depression_deg: f64,
    /// Ground points farther than this from the camera are not placed, metres.
    pub max_range_m: f64,
    /// A box whose bottom lies this close to the image's bottom edge (pixels; the ground
    /// point's own noise) is cut off by it: the feet are out of view, the ray through the
    /// box's bottom misses them by metres, and the person is not placed from it.
    pub edge_margin_px: f64,
}

impl Default for GroundConfig {
    fn default() -> Self {
        Self {
            attitude_sigma_deg: 1.5,
            height_sigma_m: 1.0,
            pixel_sigma_px: 3.0,
            min_depression_deg: 8.0,
            max_range_m: 300.0,
            edge_margin_px: 3.0,
        }
    }
}

/// Whether the box (left, top, width, height) in an image `height_px` tall is cut off by the
/// image's bottom edge, so its bottom is not the person's.
pub fn cut_off_below(bbox: &[f64; 4], height_px: f64, cfg: &GroundConfig) -> bool {
    bbox[1] + bbox[3] >= height_px - cfg.edge_margin_px
}

/// A ground point placed from a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundHit {
    /// The point, ENU metres (on the ground plane).
    pub enu: Vector3<f64>,
    /// Horizontal standard deviation, metres.
    pub sigma_m: f64,
    /// Horizontal distance from the camera, metres.
    pub distance_m: f64,
}

/// Intersects the ray `ray_cam` (camera optical frame, any length) of the camera at
/// `cam_enu` (T_enu_cam) with the ground plane `z = ground_z`; `gps_sigma_m` is the camera
/// position's horizontal error and `focal_px` the camera's focal length (pixel error to
/// angle). `None` when the ray does not go down steeply enough or lands too far.
pub fn intersect_ground(
    cam_enu: &Isometry3<f64>,
    ground_z: f64,
    ray_cam: &Vector3<f64>,
    gps_sigma_m: f64,
    focal_px: f64,
    cfg: &GroundConfig,
) -> Option<GroundHit> {
    let d = (cam_enu.rotation * ray_cam).try_normalize(1e-12)?;
    let height = cam_enu.translation.vector.z - ground_z;
    let depression = (-d.z).clamp(-1.0, 1.0).asin();
    if !(height > 0.0 && depression >= cfg.min_depression_deg.to_radians()) {
        return None;
    }
    let slant = height / depression.sin();
    let enu = cam_enu.translation.vector + d * slant;
    let distance = (enu - cam_enu.translation.vector).xy().norm();
    if !(distance.is_finite() && slant <= cfg.max_range_m) {
        return None;
    }
    // Angular error of the ray: the attitude's and the pixel's.
    let angle = (cfg.attitude_sigma_deg.to_radians().powi(2)
        + (cfg.pixel_sigma_px / focal_px.max(1.0)).powi(2))
    .sqrt();
    // Along the ray's heading the distance h / tan(theta) moves by h / sin^2(theta) per
    // radian; across it the point moves by the slant range per radian; the height's error
    // scales the distance.
    let along = height / depression.sin().powi(2) * angle;
    let across = slant * angle;
    let from_height = distance / height * cfg.height_sigma_m;
    let per_axis = ((along.powi(2) + across.powi(2)) / 2.0 + from_height.powi(2) / 2.0).sqrt();
    Some(GroundHit {
        enu: Vector3::new(enu.x, enu.y, ground_z),
        sigma_m: (gps_sigma_m.powi(2) + per_axis.powi(2)).sqrt(),
        distance_m: distance,
    })
}

/// The image point taken as where a person touches the ground, from their box (left, top,
/// width, height): half the box's narrow side above its bottom edge, in the middle. For a
/// standing person that is just above the feet, for a person lying seen from above about the
/// middle of the body.
pub fn ground_pixel(bbox: &[f64; 4]) -> (f64, f64) {
    let [x, y, w, h] = *bbox;
    (x + w / 2.0, y + h - w.min(h) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::CameraAttitude;
    use nalgebra::Translation3;

    fn camera(at: Vector3<f64>, yaw: f64, pitch: f64) -> Isometry3<f64> {
        let r = CameraAttitude::new(yaw, pitch, 0.0)
            .expect("attitude")
            .rotation_enu();
        Isometry3::from_parts(Translation3::from(at), r)
    }

    #[test]
    fn a_ray_meets_the_ground_where_the_person_stands() {
        let cfg = GroundConfig::default();
        // 25 m up, looking north 45 degrees down: the optical axis meets the ground 25 m north.
        let cam = camera(Vector3::new(10.0, 0.0, 125.0), 0.0, -45.0);
        let hit = intersect_ground(&cam, 100.0, &Vector3::z(), 1.5, 1000.0, &cfg).expect("hit");
        assert!(
            (hit.enu - Vector3::new(10.0, 25.0, 100.0)).norm() < 1e-9,
            "{hit:?}"
        );
        assert!((hit.distance_m - 25.0).abs() < 1e-9);
        // 1.5 deg of attitude at 45 degrees and 35 m slant: about a metre each way, plus GNSS.
        assert!(hit.sigma_m > 1.5 && hit.sigma_m < 2.5, "{}", hit.sigma_m);
        // A person 5 m east of the centre of the view, from their pixel.
        let person = Vector3::new(15.0, 25.0, 100.0);
        let ray = cam.inverse() * nalgebra::Point3::from(person);
        let hit = intersect_ground(&cam, 100.0, &ray.coords, 1.5, 1000.0, &cfg).expect("hit");
        assert!((hit.enu - person).norm() < 1e-9);
        // Straight down: right below, with little more than the GNSS error.
        let down = camera(Vector3::new(0.0, 0.0, 20.0), 90.0, -90.0);
        let hit = intersect_ground(&down, 0.0, &Vector3::z(), 1.5, 1000.0, &cfg).expect("hit");
        assert!(hit.enu.xy().norm() < 1e-9 && hit.sigma_m < 2.0, "{hit:?}");
    }

    #[test]
    fn flat_rays_and_cameras_below_the_ground_are_refused_and_steep_ones_are_surer() {
        let cfg = GroundConfig::default();
        let level = camera(Vector3::new(0.0, 0.0, 20.0), 0.0, 0.0);
        assert!(intersect_ground(&level, 0.0, &Vector3::z(), 1.5, 1000.0, &cfg).is_none());
        let grazing = camera(Vector3::new(0.0, 0.0, 20.0), 0.0, -5.0);
        assert!(intersect_ground(&grazing, 0.0, &Vector3::z(), 1.5, 1000.0, &cfg).is_none());
        let below = camera(Vector3::new(0.0, 0.0, -2.0), 0.0, -60.0);
        assert!(intersect_ground(&below, 0.0, &Vector3::z(), 1.5, 1000.0, &cfg).is_none());
        let s = |pitch| {
            intersect_ground(
                &camera(Vector3::new(0.0, 0.0, 30.0), 0.0, pitch),
                0.0,
                &Vector3::z(),
                1.5,
                1000.0,
                &cfg,
            )
            .expect("hit")
            .sigma_m
        };
        assert!(s(-20.0) > s(-45.0) && s(-45.0) > s(-80.0));
        assert!(intersect_ground(&level, 0.0, &Vector3::zeros(), 1.5, 1000.0, &cfg).is_none());
    }

    #[test]
    fn the_ground_point_is_the_feet_of_a_standing_box_and_the_middle_of_a_lying_one() {
        assert_eq!(ground_pixel(&[100.0, 50.0, 20.0, 60.0]), (110.0, 100.0));
        assert_eq!(ground_pixel(&[100.0, 50.0, 60.0, 20.0]), (130.0, 60.0));
    }
}
