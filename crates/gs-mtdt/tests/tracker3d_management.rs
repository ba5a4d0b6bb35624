//! The 3D tracker's track management: validation, following a walker, recovery after a
//! full occlusion, removal, places shown not to be people, occlusion from the viewpoint.

use gs_core::TrackId;
use gs_mtdt::people3d::appearance::Appearance;
use gs_mtdt::people3d::config::Tracker3dConfig;
use gs_mtdt::people3d::tracker3d::{Measurement3d, TrackStatus, Tracker3d, Visibility};
use nalgebra::Vector3;

fn look(rgb: [u8; 3]) -> Appearance {
    Appearance::from_colours(std::iter::once((&rgb, 1.0)))
}

fn meas(x: f64, z: f64, app: &Appearance) -> Measurement3d {
    Measurement3d {
        head: Vector3::new(x, -0.3, z),
        appearance: app.clone(),
        confidence: 0.9,
    }
}

#[test]
fn new_tracks_validate_and_follow_a_walker() {
    let red = look([200, 30, 30]);
    let mut t = Tracker3d::new(Tracker3dConfig::default());
    let mut last = Vec::new();
    for k in 0..30 {
        // 1.2 m/s across at 30 fps.
        last = t.update(&[meas(-1.0 + 0.04 * k as f64, 3.0, &red)]);
        if k == 0 {
            assert_eq!(last[0].status, TrackStatus::New);
        }
    }
    assert_eq!(last.len(), 1);
    let s = &last[0];
    assert_eq!(s.status, TrackStatus::Validated);
    assert_eq!(s.id, TrackId(1));
    assert!((s.head.x - (-1.0 + 0.04 * 29.0)).abs() < 0.05);
    assert!((s.velocity.x - 1.2).abs() < 0.15, "vx {}", s.velocity.x);
    assert!(s.existence > 0.9);
}

#[test]
fn recovers_the_id_after_a_full_occlusion() {
    let (red, blue) = (look([200, 30, 30]), look([30, 30, 200]));
    let mut t = Tracker3d::new(Tracker3dConfig::default());
    // Blue stands at x = 0, z = 2; red walks behind it at z = 4, hidden for 25 frames,
    // and comes out 0.5 m away from where constant velocity would put it.
    let mut red_id = None;
    let mut blue_id = None;
    for k in 0..80 {
        let mut dets = vec![meas(0.0, 2.0, &blue)];
        let x = -1.6 + 0.04 * k as f64;
        let hidden = (30..55).contains(&k);
        if !hidden {
            let detour = if k >= 55 { 0.5 } else { 0.0 };
            dets.push(meas(x, 4.0 + detour, &red));
        }
        let out = t.update(&dets);
        if k == 20 {
            red_id = out.iter().find(|s| s.detection == Some(1)).map(|s| s.id);
            blue_id = out.iter().find(|s| s.detection == Some(0)).map(|s| s.id);
        }
        if k == 40 {
            let red_state = out.iter().find(|s| Some(s.id) == red_id).expect("kept");
            assert_eq!(red_state.visibility, Visibility::Occluded);
        }
        if k > 56 {
            let red_now = out
                .iter()
                .find(|s| s.detection == Some(1))
                .expect("red seen");
            assert_eq!(Some(red_now.id), red_id, "frame {k}");
            let blue_now = out.iter().find(|s| s.detection == Some(0)).expect("blue");
            assert_eq!(Some(blue_now.id), blue_id);
        }
    }
    assert!(red_id.is_some() && red_id != blue_id);
}

#[test]
fn a_different_person_does_not_take_a_lost_id_and_old_tracks_are_removed() {
    let (red, green) = (look([200, 30, 30]), look([30, 200, 30]));
    let cfg = Tracker3dConfig {
        remove_after: 10,
        ..Tracker3dConfig::default()
    };
    let mut t = Tracker3d::new(cfg);
    for _ in 0..10 {
        t.update(&[meas(0.0, 3.0, &red)]);
    }
    // Red leaves; green appears 1 m away.
    let out = t.update(&[meas(1.0, 3.0, &green)]);
    let green_id = out
        .iter()
        .find(|s| s.detection == Some(0))
        .expect("green")
        .id;
    assert_ne!(green_id, TrackId(1));
    for _ in 0..12 {
        t.update(&[meas(1.0, 3.0, &green)]);
    }
    let out = t.update(&[meas(1.0, 3.0, &green)]);
    assert!(out.iter().all(|s| s.id != TrackId(1)), "red never removed");
}

#[test]
fn a_track_where_a_non_person_was_just_seen_stays_tentative() {
    let red = look([200, 30, 30]);
    let cfg = Tracker3dConfig::default();
    let memory = cfg.non_person_memory as usize;
    let mut t = Tracker3d::new(cfg);
    let stand = Vector3::new(0.0, -0.3, 3.0);
    // The detector rejects the stand for a while, then (its base hidden) reports it.
    for _ in 0..5 {
        t.update_with_non_people(&[], &[stand]);
    }
    let mut out = Vec::new();
    for _ in 0..memory {
        out = t.update(&[meas(0.0, 3.0, &red)]);
        assert!(out
            .iter()
            .all(|s| !s.confirmed && s.status == TrackStatus::New));
    }
    // Once the sighting is older than the memory, a detection there can validate.
    for _ in 0..5 {
        out = t.update(&[meas(0.0, 3.0, &red)]);
    }
    assert!(out.iter().any(|s| s.confirmed), "{out:?}");
}

#[test]
fn occlusion_is_judged_from_the_viewpoint() {
    let (red, blue) = (look([200, 30, 30]), look([30, 30, 200]));
    let mut t = Tracker3d::new(Tracker3dConfig::default());
    // World frame: the camera stands at x = 5 looking back along -x; blue at x = 3
    // hides red at x = 1 (seen from the origin red would be the nearer one, not hidden).
    t.set_viewpoint(Vector3::new(5.0, -0.3, 0.0));
    let at = |x: f64, app: &Appearance| Measurement3d {
        head: Vector3::new(x, -0.3, 0.0),
        appearance: app.clone(),
        confidence: 0.9,
    };
    for _ in 0..5 {
        t.update(&[at(3.0, &blue), at(1.0, &red)]);
    }
    let out = t.update(&[at(3.0, &blue)]);
    let red_state = out
        .iter()
        .find(|s| s.detection.is_none())
        .expect("red kept");
    assert_eq!(red_state.visibility, Visibility::Occluded);
    assert!(!red_state.confirmed);
}

#[test]
fn spurious_single_detections_never_validate() {
    let red = look([200, 30, 30]);
    let mut t = Tracker3d::new(Tracker3dConfig::default());
    t.update(&[meas(0.0, 3.0, &red)]);
    for _ in 0..5 {
        let out = t.update(&[]);
        assert!(out.iter().all(|s| s.status == TrackStatus::New));
    }
    assert!(t.update(&[]).is_empty());
}
