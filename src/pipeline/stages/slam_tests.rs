//! The SLAM stage on the simulator: poses against the exact ones, keyframes with decodable
//! images and features, backend edges and map versions.

use super::*;
use crate::pipeline::stages::slam_codec::{decode_color, decode_depth, decode_features};
use crate::pipeline::PipelineKind;
use crate::store::EdgeKind;
use gs_sim::{SimConfig, Simulator};
use std::sync::Arc;
use std::time::Duration;

/// Frames of the loop flight the test tracks (an arc of about 30 degrees).
const FRAMES: usize = 40;
/// Image scale (320x240: a debug build tracks it in seconds).
const SCALE: f64 = 0.5;
/// Position error bound against the simulator, metres.
const MAX_ERROR_M: f64 = 0.05;
/// How long the backend may take per keyframe in a debug build.
const BACKEND_WAIT: Duration = Duration::from_secs(60);

fn session(sim: &Simulator) -> Arc<SessionInfo> {
    Arc::new(SessionInfo {
        id: "slam-test".into(),
        drone_id: "d".into(),
        intrinsics: sim.config().intrinsics.clone(),
        depth_scale: sim.config().depth_scale,
        frame_rate: 30.0,
        pipelines: vec![PipelineKind::Slam],
        store_frames: false,
        detector_2d: None,
        wait_for_perception: false,
        gps_sigma_m: None,
    })
}

#[test]
fn tracks_the_simulator_and_stores_keyframes_edges_and_map_versions() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let info = session(&sim);
    let mut stage = SlamStage::new(&info).expect("stage");
    assert!(stage.needs_depth());
    let first = sim.pose(0);
    let (mut keyframes, mut edges, mut versions) = (Vec::new(), Vec::new(), 0);
    let mut features = Vec::new();
    for i in 0..FRAMES {
        let f = sim.render(i).expect("render");
        let mut ctx = StageContext::new(info.clone());
        stage.process(&f.frame, &mut ctx).expect("process");
        let pose = ctx.outputs.pose.expect("tracked, never lost on this arc");
        let live = ctx.live.pose.expect("live pose");
        assert_eq!([live.tx, live.ty, live.tz], [pose[0], pose[1], pose[2]]);
        let truth = (first.inverse() * f.pose).translation.vector;
        let err = (nalgebra::Vector3::new(pose[0], pose[1], pose[2]) - truth).norm();
        assert!(err < MAX_ERROR_M, "frame {i}: {err:.3} m from the truth");
        let want = if i == 0 { "initializing" } else { "ok" };
        assert_eq!(
            ctx.outputs.tracking_state.map(|t| t.as_str()),
            Some(want),
            "frame {i}"
        );
        assert!(ctx.outputs.slam.reference.is_some());
        assert_eq!(ctx.live.keyframe, ctx.outputs.keyframe.is_some());
        if let Some(k) = &ctx.outputs.keyframe {
            assert_eq!(k.kf_id, f.frame.seq, "keyframe ids are their frames' seqs");
        }
        keyframes.extend(ctx.outputs.keyframe);
        features.extend(ctx.outputs.slam.keyframe_features);
        edges.extend(ctx.outputs.edges);
        versions += usize::from(!ctx.outputs.slam.map_update.is_empty());
        // Waiting keyframes are those made and not mapped: never more than were made.
        assert!(stage.waiting() <= keyframes.len() as u64, "frame {i}");
    }
    let mut ctx = StageContext::new(info.clone());
    assert!(stage.finish(&mut ctx, BACKEND_WAIT).expect("finish"));
    features.extend(ctx.outputs.slam.keyframe_features);
    edges.extend(ctx.outputs.edges);
    versions += usize::from(!ctx.outputs.slam.map_update.is_empty());
    assert!(keyframes.len() >= 2, "{} keyframes", keyframes.len());
    // Keyframe ids are the seqs of their frames.
    assert!(keyframes.windows(2).all(|w| w[0].kf_id < w[1].kf_id));
    let kf = &keyframes[1];
    let color = decode_color(&kf.color_jpeg).expect("jpeg");
    assert_eq!(
        (color.width, color.height),
        (info.intrinsics.width, info.intrinsics.height)
    );
    let depth = decode_depth(&kf.depth_png, info.depth_scale).expect("png");
    assert_eq!(depth.width, info.intrinsics.width);
    // SIFT stays off the frame path: the rows go without features, the backend's come after,
    // once per keyframe.
    assert!(keyframes.iter().all(|k| k.features.is_empty()));
    let ids: Vec<u64> = features.iter().map(|f| f.kf_id).collect();
    let kf_ids: Vec<u64> = keyframes.iter().map(|k| k.kf_id).collect();
    assert_eq!(ids, kf_ids, "features for each keyframe, in order");
    let feats = decode_features(&features[1].features).expect("features");
    assert!(!feats.points.is_empty());
    // Every keyframe after the first is tied to an earlier one by odometry.
    for to in keyframes.iter().skip(1).map(|k| k.kf_id) {
        assert!(
            edges
                .iter()
                .any(|e| e.to_kf == to && e.from_kf < to && e.kind == EdgeKind::Odometry),
            "no odometry edge into keyframe {to}: {edges:?}"
        );
    }
    assert!(edges.iter().all(|e| e.information.len() == 36));
    assert!(versions >= 1, "the backend's optimisation was never stored");
    assert_eq!(stage.waiting(), 0, "finish maps every keyframe");
}

#[test]
fn a_stopped_backend_counts_its_keyframes_lost() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let info = session(&sim);
    let mut stage = SlamStage::new(&info).expect("stage");
    let lost = || lost_total(crate::metrics::LOST_BACKEND_STOPPED);
    let before = lost();
    // The backend thread ends on its next keyframe once the stage asks it to stop.
    stage.slam.stop_backend();
    let mut made = 0u64;
    for i in 0..FRAMES {
        let f = sim.render(i).expect("render");
        let mut ctx = StageContext::new(info.clone());
        stage.process(&f.frame, &mut ctx).expect("process");
        made += u64::from(ctx.live.keyframe);
    }
    let mut ctx = StageContext::new(info.clone());
    assert!(!stage.finish(&mut ctx, BACKEND_WAIT).expect("finish"));
    assert!(made >= 2, "{made} keyframes");
    assert_eq!(stage.waiting(), 0, "a stopped backend has nothing waiting");
    // Other tests of this binary may lose keyframes too: at least ours are counted.
    assert!(
        lost() - before >= made,
        "lost {} of {made}",
        lost() - before
    );
}

/// The lost-keyframes counter for `reason`, read from the /metrics text.
fn lost_total(reason: &str) -> u64 {
    let key = format!(
        "{}{{reason=\"{reason}\"}} ",
        crate::metrics::SLAM_KEYFRAMES_LOST
    );
    crate::metrics::render()
        .lines()
        .find_map(|l| l.strip_prefix(key.as_str()))
        .and_then(|v| v.trim().parse().ok())
        .expect("lost counter present")
}

/// Tracking error at the end of the first `frames` frames of the validation arc (people walk
/// 1-3 m from the camera), with the people's true boxes sent as the drone's own detections.
fn arc_error(frames: usize, leave_out_people: bool) -> f64 {
    let sim = Simulator::new(SimConfig::validation_arc().scaled(SCALE)).expect("sim");
    let info = session(&sim);
    let opts = StageOptions {
        slam_leave_out_people: leave_out_people,
    };
    let mut stage = SlamStage::with_options(&info, opts).expect("stage");
    let first = sim.pose(0);
    let mut err = f64::INFINITY;
    for i in 0..frames {
        let f = sim.render(i).expect("render");
        let mut ctx = StageContext::new(info.clone());
        ctx.external = f
            .people
            .iter()
            .filter_map(|p| p.bbox)
            .map(|bbox| gs_core::Detection2D {
                bbox,
                score: 1.0,
                source: "external".into(),
            })
            .collect();
        stage.process(&f.frame, &mut ctx).expect("process");
        err = ctx.outputs.pose.map_or(f64::INFINITY, |p| {
            let truth = (first.inverse() * f.pose).translation.vector;
            (nalgebra::Vector3::new(p[0], p[1], p[2]) - truth).norm()
        });
    }
    err
}

#[test]
fn people_the_drone_boxed_are_left_out_of_tracking_when_configured() {
    // By frame 60 tracking has followed a walker across the view.
    let frames = 60;
    let with = arc_error(frames, true);
    let without = arc_error(frames, false);
    eprintln!(
        "validation arc after {frames} frames: {with:.3} m leaving people out, {without:.3} m not"
    );
    assert!(with < MAX_ERROR_M, "{with:.3} m leaving people out");
    assert!(without > 2.0 * with, "{without:.3} m not leaving them out");
}
