//! Tests of the 3D people stage (mtdt3d.rs).

use super::*;
use crate::pipeline::stages::slam_convert::proto_pose;
use gs_sim::{SimConfig, Simulator};
use std::sync::Arc;

/// A 30 fps session over `sim`'s camera running `pipelines`.
fn session_of(sim: &Simulator, pipelines: Vec<PipelineKind>) -> Arc<SessionInfo> {
    Arc::new(SessionInfo {
        id: "s".into(),
        drone_id: "d".into(),
        intrinsics: sim.config().intrinsics.clone(),
        depth_scale: sim.config().depth_scale,
        frame_rate: 30.0,
        pipelines,
        store_frames: false,
        detector_2d: None,
        wait_for_perception: false,
        gps_sigma_m: None,
    })
}

#[test]
fn stores_3d_detections_and_tracks_and_sends_live_people() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let session = session_of(&sim, vec![PipelineKind::Mtdt3d]);
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    assert!(stage.needs_depth());
    let mut last = StageContext::new(session.clone());
    for i in 60..70 {
        let f = sim.render(i).expect("render");
        let mut ctx = StageContext::new(session.clone());
        stage.process(&f.frame, &mut ctx).expect("process");
        assert!(ctx
            .outputs
            .detections
            .iter()
            .all(|d| d.kind == TrackKind::ThreeD));
        last = ctx;
    }
    let truth = sim.render(69).expect("render").people;
    assert!(!last.outputs.detections.is_empty());
    assert!(!last.live.people.is_empty());
    for p in &last.live.people {
        let head = Vector3::new(p.x, p.y, p.z);
        let near = truth
            .iter()
            .any(|t| (Vector3::from(t.head_cam) - head).norm() < 0.3);
        assert!(near, "live person {} at {head:?} matches no one", p.id);
    }
    let st = &last.outputs.track_states;
    assert!(st
        .iter()
        .all(|s| s.kind == TrackKind::ThreeD && s.head.is_some() && s.velocity.len() == 3));
    assert!(
        st.iter().all(|s| s.head_map.is_none()),
        "no SLAM pose, no map frame"
    );
}

/// A long flight's per-track memory stays the size of its live tracks: once the people
/// have left (frames with no depth) and the tracker dropped them, their spans are gone.
#[test]
fn tracks_that_ended_leave_nothing_behind() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let session = session_of(&sim, vec![PipelineKind::Mtdt3d]);
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    let remove_after = People3dConfig::default().tracker.remove_after as usize;
    for i in 60..70 {
        let f = sim.render(i).expect("render");
        stage
            .process(&f.frame, &mut StageContext::new(session.clone()))
            .expect("process");
    }
    assert!(!stage.spans.is_empty(), "people tracked");
    let mut empty = sim.render(70).expect("render").frame;
    for i in 0..remove_after + 5 {
        empty.seq = 71 + i as u64;
        if let Some(d) = empty.depth.as_mut() {
            d.data.fill(0);
        }
        stage
            .process(&empty, &mut StageContext::new(session.clone()))
            .expect("process");
    }
    assert!(stage.spans.is_empty(), "{} spans kept", stage.spans.len());
    assert!(stage.postures.is_empty());
}

/// A busy stage that tracks one frame in three still reports walkers' speed per second: the
/// frames it skipped are counted from the capture times (without, 3x).
#[test]
fn frames_the_stage_skipped_pass_on_the_streams_clock() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let session = session_of(&sim, vec![PipelineKind::Mtdt3d]);
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    let mut last = StageContext::new(session.clone());
    let mut at = 0;
    for i in (30..150).step_by(3) {
        let f = sim.render(i).expect("render");
        last = StageContext::new(session.clone());
        stage.process(&f.frame, &mut last).expect("process");
        at = i;
    }
    let (now, before) = (
        sim.render(at).expect("render"),
        sim.render(at - 3).expect("render"),
    );
    let dt = 3.0 / sim.config().fps;
    let mut checked = 0;
    let states = last.outputs.track_states.iter();
    for s in states.filter(|s| !s.predicted && s.backfill_seq.is_none()) {
        let (Some(h), &[vx, vy, vz]) = (s.head, s.velocity.as_slice()) else {
            continue;
        };
        let head = Vector3::new(h[0], h[1], h[2]);
        let Some(p) = now
            .people
            .iter()
            .find(|p| (Vector3::from(p.head_cam) - head).norm() < 0.3)
        else {
            continue;
        };
        let Some(q) = before.people.iter().find(|q| q.id == p.id) else {
            continue;
        };
        let truth = (Vector3::from(p.head_cam) - Vector3::from(q.head_cam)) / dt;
        let err = (Vector3::new(vx, vy, vz) - truth).norm();
        assert!(
            err < 0.4,
            "person {}: velocity {:?} against {truth:?}",
            p.id,
            s.velocity
        );
        checked += 1;
    }
    assert!(checked >= 2, "{checked} walkers checked");
}

/// The stage runs exactly what `eval people3d` measures: the same frames through the
/// stage and through gs-mtdt's `People3d` chain give the same validated tracks.
#[test]
fn the_stage_and_the_eval_chain_give_the_same_tracks() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let session = Arc::new(SessionInfo {
        id: "s".into(),
        drone_id: "d".into(),
        intrinsics: sim.config().intrinsics.clone(),
        depth_scale: sim.config().depth_scale,
        frame_rate: sim.config().fps as f32,
        pipelines: vec![PipelineKind::Mtdt3d],
        store_frames: false,
        detector_2d: None,
        wait_for_perception: false,
        gps_sigma_m: None,
    });
    let mut cfg = People3dConfig::default();
    cfg.tracker.frame_rate = sim.config().fps;
    let mut chain = People3d::new(cfg).expect("chain");
    chain.set_pose_net(low_people_net());
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    let mut compared = 0;
    for i in 40..70 {
        let f = sim.render(i).expect("render").frame;
        let mut ctx = StageContext::new(session.clone());
        stage.process(&f, &mut ctx).expect("stage");
        let depth = f.depth.as_ref().expect("depth");
        let (_, tracks) = chain
            .process(depth, Some(&f.color), &session.intrinsics)
            .expect("chain");
        let want: Vec<(u64, [f64; 3])> = tracks
            .iter()
            .filter(|t| t.status == TrackStatus::Validated)
            .map(|t| (t.id.0, arr(&t.head)))
            .collect();
        let got: Vec<(u64, [f64; 3])> = ctx
            .outputs
            .track_states
            .iter()
            .map(|s| (s.track_id, s.head.expect("head")))
            .collect();
        assert_eq!(got, want, "frame {i}");
        compared += got.len();
    }
    assert!(compared > 0, "no validated track to compare");
}

#[test]
fn heads_are_given_in_the_map_frame_when_slam_set_the_pose() {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let session = session_of(&sim, vec![PipelineKind::Slam, PipelineKind::Mtdt3d]);
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    let mut last = None;
    for i in 60..70 {
        let f = sim.render(i).expect("render");
        let mut ctx = StageContext::new(session.clone());
        // A map whose origin is not the camera's: the simulator's exact pose, then
        // shifted and turned, so an identity mistake cannot pass.
        let shift = Isometry3::from_parts(
            Translation3::new(4.0, -2.0, 0.5),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.2),
        );
        let pose = shift * f.pose;
        ctx.live.pose = Some(proto_pose(&pose));
        stage.process(&f.frame, &mut ctx).expect("process");
        for s in &ctx.outputs.track_states {
            let head = Vector3::from(s.head.expect("head"));
            let map = Vector3::from(s.head_map.expect("head_map with a pose"));
            let want = (pose * Point3::from(head)).coords;
            assert!((map - want).norm() < 1e-9, "{map:?} vs {want:?}");
        }
        last = Some((ctx, shift, f.people));
    }
    let (ctx, shift, truth) = last.expect("frames");
    assert!(!ctx.live.people.is_empty());
    for p in &ctx.live.people {
        let h = p.head_map.as_ref().expect("live head_map");
        let map = Vector3::new(h.tx, h.ty, h.tz);
        // Each live person sits on a true person's head in the (shifted) world frame.
        let near = truth.iter().any(|t| {
            let world = (shift * Point3::from(Vector3::from(t.head_world))).coords;
            (world - map).norm() < 0.3
        });
        assert!(near, "live person {} at {map:?} is on no one", p.id);
    }
}

/// Issue 13's moving drone: a person standing still while the camera arcs around keeps
/// one id and one place when the stage tracks in the drone's world, which is its
/// odometry (pose hints) without SLAM and SLAM's poses, arriving `slam_lag` frames after
/// the 3D stage saw the frame, with it.
fn still_person_keeps_one_id(slam_lag: Option<u64>) {
    let sim = Simulator::new(SimConfig::validation_arc()).expect("sim");
    let pipelines = match slam_lag {
        Some(_) => vec![PipelineKind::Slam, PipelineKind::Mtdt3d],
        None => vec![PipelineKind::Mtdt3d],
    };
    let session = session_of(&sim, pipelines);
    let board = Arc::new(crate::pipeline::live::LiveBoard::default());
    // Person 3 of validation_arc stands still at (0.8, 1.4).
    const STILL: u64 = 3;
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    let mut ids = std::collections::BTreeMap::<u64, usize>::new();
    let mut places = Vec::new();
    let (mut late, mut states) = (0, 0);
    let frames: Vec<_> = (0..sim.len()).step_by(2).collect();
    let mut poses = std::collections::HashMap::new();
    for (n, &i) in frames.iter().enumerate() {
        let mut f = sim.render(i).expect("render");
        f.frame.seq = i as u64 + 1;
        poses.insert(f.frame.seq, f.pose);
        let mut ctx = StageContext::new(session.clone());
        match slam_lag {
            None => f.frame.pose_hint = Some(f.pose),
            Some(lag) => {
                // SLAM's pose of the frame `lag` frames back arrives now.
                if let Some(&j) = n.checked_sub(lag as usize).and_then(|k| frames.get(k)) {
                    let live = crate::pipeline::stage::LiveResults {
                        pose: Some(proto_pose(&poses[&(j as u64 + 1)])),
                        ..Default::default()
                    };
                    board.update(j as u64 + 1, crate::pipeline::live::LiveParts::POSE, &live);
                }
                ctx.slam = Some(board.clone());
            }
        }
        let truth = f
            .people
            .iter()
            .find(|p| p.id == STILL && p.visibility > 0.5)
            .map(|t| Vector3::from(t.head_world));
        stage.process(&f.frame, &mut ctx).expect("process");
        for s in ctx.outputs.track_states.iter().filter(|s| !s.predicted) {
            let seq = s.backfill_seq.unwrap_or(f.frame.seq);
            late += usize::from(s.backfill_seq.is_some());
            states += 1;
            let map = Vector3::from(s.head_map.expect("head_map"));
            let head = Vector3::from(s.head.expect("head"));
            // head stays in the camera frame, head_map is its place in the world, each
            // with the pose of the state's own frame.
            let want = (poses[&seq] * Point3::from(head)).coords;
            assert!((map - want).norm() < 1e-6, "{map:?} vs {want:?}");
            if let Some(at) = truth {
                if (map - at).xy().norm() < 0.3 {
                    *ids.entry(s.track_id).or_default() += 1;
                    places.push(map);
                }
            }
        }
    }
    if let Some(lag) = slam_lag {
        // Every state came `lag` frames after its frame, stored against its own frame.
        assert!(lag == 0 || late == states, "{late} of {states} states late");
    }
    let seen: usize = ids.values().sum();
    assert!(seen >= 40, "the still person was tracked on {seen} frames");
    let (main, n) = ids.iter().max_by_key(|(_, n)| **n).expect("tracked");
    assert!(
        *n * 10 >= seen * 9,
        "one id ({main}) on {n} of {seen} frames: {ids:?}"
    );
    let mean = places.iter().sum::<Vector3<f64>>() / places.len() as f64;
    let spread = places
        .iter()
        .map(|p| (p - mean).xy().norm())
        .fold(0.0, f64::max);
    assert!(spread < 0.2, "the still person's head_map moved {spread} m");
}

#[test]
fn a_person_standing_still_keeps_one_id_and_place_while_the_drone_flies() {
    still_person_keeps_one_id(None);
}

/// With SLAM the frame waits for SLAM's pose (here 3 frames late) and is tracked in the
/// map frame, its states stored against their own frame.
#[test]
fn with_slam_people_are_tracked_in_the_map_once_slams_pose_of_their_frame_comes() {
    still_person_keeps_one_id(Some(3));
}

/// Issue 13 item 5 / issue 12 item 5: people sitting on the ground and lying, too low for the
/// standing-height filter, are stored as 3D tracks with their posture when the pose network
/// finds a body in them, and their sightings carry it (postures_a, a panning camera, with
/// the drone's odometry as the tracking frame; twice through its 2 s loop).
#[test]
fn sitting_and_lying_people_are_kept_by_the_3d_stage_with_their_posture() {
    let sim = Simulator::new(SimConfig::postures_a()).expect("sim");
    let session = session_of(&sim, vec![PipelineKind::Mtdt3d]);
    let mut stage = Mtdt3dStage::new(&session).expect("stage");
    assert!(
        stage.chain.detector.low_checks() == 0,
        "no check before a frame"
    );
    let mut found: std::collections::BTreeMap<u64, (String, usize)> = Default::default();
    for pass in 0..2u64 {
        for i in 0..sim.len() {
            let mut f = sim.render(i).expect("render");
            f.frame.seq = pass * sim.len() as u64 + i as u64 + 1;
            f.frame.timestamp_ns = f.frame.seq as i64 * 33_333_333;
            f.frame.pose_hint = Some(f.pose);
            let mut ctx = StageContext::new(session.clone());
            stage.process(&f.frame, &mut ctx).expect("process");
            if pass == 0 {
                continue;
            }
            for s in ctx
                .outputs
                .track_states
                .iter()
                .filter(|s| s.state == TrackState::Visible)
            {
                let (Some(head), Some(posture)) = (s.head, s.posture) else {
                    continue;
                };
                let world = (f.pose * Point3::from(Vector3::from(head))).coords;
                // The true person whose head it is (within 0.5 m).
                let Some(t) = f
                    .people
                    .iter()
                    .find(|t| (Vector3::from(t.head_world) - world).norm() < 0.5)
                else {
                    continue;
                };
                let truth = format!("{:?}", t.posture).to_lowercase();
                if posture.as_str() == truth {
                    found.entry(t.id).or_insert((truth, 0)).1 += 1;
                }
            }
        }
    }
    let on = |p: &str| found.values().filter(|(q, n)| q == p && *n >= 20).count();
    assert!(
        stage.chain.detector.low_checks() > 0,
        "the pose network never ran"
    );
    // postures_a has two people sitting and two lying.
    assert_eq!(
        on("lying"),
        2,
        "lying people labelled so on >= 20 frames: {found:?}"
    );
    assert_eq!(on("sitting"), 2, "sitting people labelled so: {found:?}");
    assert!(
        on("standing") >= 1,
        "standing people labelled so: {found:?}"
    );
}
