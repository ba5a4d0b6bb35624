//! Where a colour-only drone's people are on Earth (no depth, so no 3D head): the ray through
//! the person's ground point in the image meets the ground at the camera's height above it.
//! The camera's orientation comes from the frame's gimbal attitude, else from its pose hint
//! once the drone's odometry is aligned to its GPS track; its position is the GNSS track
//! (filtered, predicted to the frame's time). Without a height above ground or an orientation
//! the person is not placed: the 2D stage still tracks them.

use super::geo_locate::Located;
use gs_core::{GeoFix, Intrinsics, RgbdFrame};
use gs_geo::{
    cut_off_below, ground_pixel, intersect_ground, AlignConfig, AlignKind, EnuFrame, GpsAligner,
    GpsTrack, GroundConfig, TrackConfig,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// A height above ground older than this (the barometer's last report) is not used, seconds.
pub const MAX_HEIGHT_AGE_S: f64 = 2.0;

/// The ground-placement state of one colour-only session.
#[derive(Debug, Clone)]
pub struct GroundLocator {
    cfg: GroundConfig,
    intrinsics: Intrinsics,
    gps_sigma_m: f64,
    frame: Option<EnuFrame>,
    track: GpsTrack,
    aligner: GpsAligner,
    /// The newest height above ground and its time, seconds.
    height: Option<(f64, f64)>,
    /// The current frame's camera in ENU and the ground's height there.
    camera: Option<(Isometry3<f64>, f64)>,
}

fn seconds(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

impl GroundLocator {
    /// A locator for a camera `intrinsics`, a receiver of `gps_sigma_m` (`None`: default).
    pub fn new(intrinsics: Intrinsics, gps_sigma_m: Option<f64>) -> Self {
        let align = gps_sigma_m.map_or_else(AlignConfig::default, AlignConfig::for_gps_sigma);
        let sigma = align.gps_sigma_m;
        Self {
            cfg: GroundConfig::default(),
            intrinsics,
            gps_sigma_m: sigma,
            frame: None,
            track: GpsTrack::new(TrackConfig {
                gps_sigma_m: sigma,
                ..TrackConfig::default()
            }),
            aligner: GpsAligner::new(align),
            height: None,
            camera: None,
        }
    }

    /// Takes the frame's fix, height and attitude (or pose hint) and settles where its camera
    /// is; `false` when people on it cannot be placed.
    pub fn observe(&mut self, f: &RgbdFrame) -> bool {
        let t = seconds(f.timestamp_ns);
        if let Some(fix) = &f.gps {
            let enu = self
                .frame
                .get_or_insert_with(|| EnuFrame::new(*fix))
                .to_enu(fix);
            self.track.push(t, enu);
            if let Some(p) = &f.pose_hint {
                self.aligner.push(p.translation.vector, enu);
            }
        }
        if let Some(h) = f.height_agl {
            self.height = Some((t, h.0));
        }
        self.camera = self.camera_at(f, t);
        self.camera.is_some()
    }

    fn camera_at(&self, f: &RgbdFrame, t: f64) -> Option<(Isometry3<f64>, f64)> {
        let (ht, h) = self.height?;
        if (t - ht).abs() > MAX_HEIGHT_AGE_S {
            return None;
        }
        let (position, rotation) = match (&f.attitude, &f.pose_hint) {
            (Some(a), _) => (self.track.at(t)?, a.rotation_enu()),
            (None, Some(p)) => {
                // The odometry's camera in ENU through the fitted alignment (its rotation
                // taken from where it sends the camera's axes).
                let al = self
                    .aligner
                    .current()
                    .filter(|a| a.kind == AlignKind::Fitted)?;
                let c = al.apply(&p.translation.vector);
                let axis = |v: Vector3<f64>| al.apply(&(p * Point3::from(v)).coords) - c;
                let m = nalgebra::Matrix3::from_columns(&[
                    axis(Vector3::x()),
                    axis(Vector3::y()),
                    axis(Vector3::z()),
                ]);
                let r = UnitQuaternion::from_matrix(&m);
                (c, r)
            }
            (None, None) => return None,
        };
        let cam = Isometry3::from_parts(Translation3::from(position), rotation);
        Some((cam, position.z - h))
    }

    /// Where the person in `bbox` (left, top, width, height) on the frame last observed is.
    pub fn locate(&self, bbox: &[f64; 4]) -> Option<Located> {
        let (cam, ground_z) = self.camera.as_ref()?;
        if cut_off_below(bbox, f64::from(self.intrinsics.height), &self.cfg) {
            return None;
        }
        let (u, v) = ground_pixel(bbox);
        let (x, y) = self.intrinsics.normalize(u, v);
        let focal = self.intrinsics.fx.max(self.intrinsics.fy);
        let hit = intersect_ground(
            cam,
            *ground_z,
            &Vector3::new(x, y, 1.0),
            self.gps_sigma_m,
            focal,
            &self.cfg,
        )?;
        let g: GeoFix = self.frame.as_ref()?.to_geo(&hit.enu)?;
        Some(Located {
            lat: g.lat,
            lon: g.lon,
            alt: g.alt,
            sigma_m: hit.sigma_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gs_core::{CameraAttitude, ColorImage, HeightAgl};

    fn frame(seq: u64, cam: &Isometry3<f64>, enu: &EnuFrame) -> RgbdFrame {
        RgbdFrame {
            seq,
            timestamp_ns: seq as i64 * 33_333_333,
            color: ColorImage::new(4, 4, vec![0; 48]).expect("image"),
            depth: None,
            pose_hint: None,
            gps: enu.to_geo(&cam.translation.vector),
            attitude: Some(CameraAttitude::from_rotation_enu(&cam.rotation)),
            height_agl: HeightAgl::new(cam.translation.vector.z).ok(),
        }
    }

    #[test]
    fn a_person_seen_from_25_m_is_placed_where_they_stand() {
        let k = Intrinsics::kinect();
        let enu = EnuFrame::new(GeoFix::new(46.6, 7.9, 600.0).expect("fix"));
        let person = Vector3::new(6.0, 20.0, 0.0);
        let mut loc = GroundLocator::new(k.clone(), Some(0.5));
        let mut last = None;
        for seq in 1..=30 {
            // Flying east at 6 m/s, 25 m up, looking north-ish and down.
            let at = Vector3::new(0.2 * seq as f64, 0.0, 25.0);
            let r = CameraAttitude::new(10.0, -50.0, 2.0)
                .expect("attitude")
                .rotation_enu();
            let cam = Isometry3::from_parts(Translation3::from(at), r);
            assert!(loc.observe(&frame(seq, &cam, &enu)));
            let feet = k
                .project(&(cam.inverse() * Point3::from(person)))
                .expect("in view");
            // A standing person's box: 1.7 m tall above the feet, a third as wide.
            let head = k
                .project(&(cam.inverse() * Point3::from(person + Vector3::z() * 1.7)))
                .expect("in view");
            let h = feet.y - head.y;
            let w = h / 3.0;
            last = loc.locate(&[feet.x - w / 2.0, feet.y - h + w / 2.0, w, h]);
        }
        let l = last.expect("placed");
        // A box cut off by the image's bottom edge is not placed: its feet are out of view.
        let h = f64::from(k.height);
        assert!(loc.locate(&[300.0, h - 40.0, 12.0, 40.0]).is_none());
        assert!(loc.locate(&[300.0, h - 60.0, 12.0, 40.0]).is_some());
        let got = enu.to_enu(&GeoFix::new(l.lat, l.lon, l.alt).expect("fix"));
        assert!((got - person).xy().norm() < 0.05, "{got} vs {person}");
        assert!(l.sigma_m > 0.5 && l.sigma_m < 3.0, "{}", l.sigma_m);
        // Without a height above ground the person is not placed.
        let mut blind = GroundLocator::new(k, None);
        let cam = Isometry3::translation(0.0, 0.0, 25.0);
        let mut f = frame(1, &cam, &enu);
        f.height_agl = None;
        assert!(!blind.observe(&f));
        assert!(blind.locate(&[0.0, 0.0, 10.0, 30.0]).is_none());
    }
}
