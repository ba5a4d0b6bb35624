//! Where a 3D person is on Earth: the session's ENU frame is anchored at its first GNSS fix,
//! and its local map (SLAM's pose of the frame, else the drone's pose hint) is aligned to its
//! GPS track by gs-geo. Without a local pose a person is placed at the drone's fix, uncertain
//! by their distance from it.

use gs_core::GeoFix;
use gs_geo::{AlignConfig, AlignKind, EnuFrame, GpsAligner};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::Serialize;

/// A person's place on Earth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Located {
    /// Latitude, WGS84 degrees.
    pub lat: f64,
    /// Longitude, WGS84 degrees.
    pub lon: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub alt: f64,
    /// Horizontal standard deviation, metres.
    pub sigma_m: f64,
}

/// The geo-referencing state of one session.
#[derive(Debug, Clone)]
pub struct GeoLocator {
    gps_sigma_m: f64,
    frame: Option<EnuFrame>,
    aligner: GpsAligner,
    /// The current frame's fix in the session's ENU frame, if it carried one.
    fix_now: Option<Vector3<f64>>,
}

impl GeoLocator {
    /// A locator with the alignment parameters `cfg`.
    pub fn new(cfg: AlignConfig) -> Self {
        Self {
            gps_sigma_m: cfg.gps_sigma_m,
            frame: None,
            aligner: GpsAligner::new(cfg),
            fix_now: None,
        }
    }

    /// Takes a frame's fix and its local camera pose (T_local_cam) into the alignment.
    pub fn observe(&mut self, gps: Option<&GeoFix>, pose: Option<&Isometry3<f64>>) {
        self.fix_now = None;
        let Some(fix) = gps else {
            return;
        };
        let enu = self
            .frame
            .get_or_insert_with(|| EnuFrame::new(*fix))
            .to_enu(fix);
        self.fix_now = Some(enu);
        if let Some(p) = pose {
            self.aligner.push(p.translation.vector, enu);
        }
    }

    /// The local map is aligned to the GPS track (rotation fitted): people seen with a local
    /// pose are placed where they are, not at the drone.
    pub fn fitted(&self) -> bool {
        self.aligner
            .current()
            .is_some_and(|a| a.kind == AlignKind::Fitted)
    }

    /// Where the person whose head is at `head_cam` (camera frame, metres) on the frame last
    /// observed is, given that frame's local pose; `None` before the session's first fix.
    pub fn locate(
        &self,
        head_cam: &Vector3<f64>,
        pose: Option<&Isometry3<f64>>,
    ) -> Option<Located> {
        let frame = self.frame.as_ref()?;
        let (enu, sigma_m) = match (pose, self.aligner.current()) {
            (Some(p), Some(al)) => {
                al.locate(&(p * Point3::from(*head_cam)).coords, &p.translation.vector)
            }
            _ => (self.fix_now?, self.gps_sigma_m + head_cam.norm()),
        };
        let g = frame.to_geo(&enu)?;
        Some(Located {
            lat: g.lat,
            lon: g.lon,
            alt: g.alt,
            sigma_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn a_pose_hinted_flight_places_a_person_where_they_are() {
        let origin = GeoFix::new(46.5, 7.9, 1000.0).expect("fix");
        let enu = EnuFrame::new(origin);
        // The odometry world is ENU turned by 30 degrees about up and shifted.
        let world_to_enu = Isometry3::from_parts(
            Translation3::new(5.0, -3.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
        );
        let mut loc = GeoLocator::new(AlignConfig::default());
        let person_enu = Vector3::new(12.0, 8.0, 1.7);
        let mut last = None;
        for i in 0..100 {
            let a = i as f64 * 0.06;
            let cam_world = Isometry3::from_parts(
                Translation3::new(10.0 * a.cos(), 10.0 * a.sin(), 20.0),
                UnitQuaternion::from_euler_angles(2.5, 0.0, a),
            );
            let cam_enu = world_to_enu * cam_world;
            let fix = enu.to_geo(&cam_enu.translation.vector).expect("on Earth");
            loc.observe(Some(&fix), Some(&cam_world));
            let head_cam = cam_enu.inverse() * Point3::from(person_enu);
            last = loc.locate(&head_cam.coords, Some(&cam_world));
        }
        let l = last.expect("located");
        let got = enu.to_enu(&GeoFix::new(l.lat, l.lon, l.alt).expect("fix"));
        assert!((got - person_enu).norm() < 0.01, "{got} vs {person_enu}");
        assert!(l.sigma_m < 1.0);
        // A frame without pose: at the drone, as uncertain as the person is far.
        loc.observe(Some(&origin), None);
        let coarse = loc
            .locate(&Vector3::new(0.0, 0.0, 15.0), None)
            .expect("coarse");
        assert!(coarse.sigma_m >= 15.0);
        assert!(GeoLocator::new(AlignConfig::default())
            .locate(&Vector3::zeros(), None)
            .is_none());
    }
}
