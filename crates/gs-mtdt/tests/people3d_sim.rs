//! The 3D people detector and tracker on the simulator's rendered RGB-D frames, against
//! its exact ground truth.

use gs_eval::mot3d::{evaluate_mot3d, Mot3dConfig, Point3Row};
use gs_mtdt::people3d::{People3d, People3dConfig, PeopleDetector, Plane, TrackStatus, Visibility};
use gs_sim::{SimConfig, Simulator};
use nalgebra::{Point3, Vector3};

/// Ground-truth people less visible than this are not expected to be detected.
const MIN_VISIBILITY: f64 = 0.5;

#[test]
fn detects_people_and_the_floor_in_simulated_frames() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let k = sim.config().intrinsics.clone();
    let mut det = PeopleDetector::new(People3dConfig::default()).expect("detector");
    let (mut expected, mut found, mut reported, mut correct) = (0, 0, 0, 0);
    let mut err_sum = 0.0;
    for index in (0..sim.len()).step_by(25) {
        let f = sim.render(index).expect("render");
        let depth = f.frame.depth.as_ref().expect("depth");
        let out = det.detect(depth, Some(&f.frame.color), &k).expect("detect");
        let ground = out.ground.expect("floor");
        let truth = Plane::from_coeffs(f.ground_plane_cam).expect("plane");
        assert!(ground.angle_to(&truth).to_degrees() < 2.0, "frame {index}");
        assert!((ground.d - truth.d).abs() < 0.05, "frame {index}");
        let visible: Vec<Vector3<f64>> = f
            .people
            .iter()
            .filter(|p| p.visibility >= MIN_VISIBILITY)
            .map(|p| Vector3::from(p.head_cam))
            .collect();
        expected += visible.len();
        reported += out.people.len();
        for p in &out.people {
            let all: Vec<Vector3<f64>> =
                f.people.iter().map(|t| Vector3::from(t.head_cam)).collect();
            if all.iter().any(|t| (t - p.head).norm() < 0.5) {
                correct += 1;
            }
        }
        for t in &visible {
            if let Some(d) = out
                .people
                .iter()
                .map(|p| (p.head - t).norm())
                .min_by(|a, b| a.total_cmp(b))
                .filter(|d| *d < 0.5)
            {
                found += 1;
                err_sum += d;
            }
        }
        eprintln!(
            "frame {index}: {} visible, {} detected: {:?}",
            visible.len(),
            out.people.len(),
            out.people
                .iter()
                .map(|p| (p.head, p.confidence, p.cues.named()))
                .collect::<Vec<_>>()
        );
    }
    let recall = found as f64 / expected as f64;
    let precision = correct as f64 / reported.max(1) as f64;
    let mean_err = err_sum / found.max(1) as f64;
    eprintln!("recall {recall:.3} precision {precision:.3} head error {mean_err:.3} m");
    assert!(recall >= 0.85, "recall {recall}");
    assert!(precision >= 0.9, "precision {precision}");
    assert!(mean_err < 0.15, "head error {mean_err}");
}

#[test]
fn tracks_people_crossing_with_few_id_switches() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let k = sim.config().intrinsics.clone();
    let mut mtdt = People3d::new(People3dConfig::default()).expect("mtdt");
    let (mut gt, mut hyp) = (Vec::new(), Vec::new());
    let frames = 150;
    for index in 0..frames {
        let f = sim.render(index).expect("render");
        let depth = f.frame.depth.as_ref().expect("depth");
        let (_, tracks) = mtdt.process(depth, Some(&f.frame.color), &k).expect("mtdt");
        for t in tracks {
            if t.status == TrackStatus::Validated && t.visibility == Visibility::Visible {
                hyp.push(Point3Row {
                    frame: index as i64,
                    id: t.id.0 as i64,
                    head: Point3::from(t.head),
                });
            }
        }
        for p in f.people.iter().filter(|p| p.visibility >= MIN_VISIBILITY) {
            gt.push(Point3Row {
                frame: index as i64,
                id: p.id as i64,
                head: Point3::from(p.head_cam),
            });
        }
    }
    let m = evaluate_mot3d(&gt, &hyp, &Mot3dConfig::default()).expect("metrics");
    eprintln!("{m:?}");
    assert!(m.mota >= 0.8, "MOTA {}", m.mota);
    assert!(m.id_switches <= 2, "switches {}", m.id_switches);
    assert!(m.motp <= 0.15, "MOTP {}", m.motp);
}
