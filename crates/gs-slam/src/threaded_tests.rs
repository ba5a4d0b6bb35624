//! The threaded system against the synchronous one and the simulator's truth; the keyframe
//! backpressure; a backend that stops.

use super::*;
use crate::frontend::Frontend;
use crate::system::Slam;
use gs_sim::{SimConfig, Simulator};

/// Frames of the loop flight (an arc of about 30 degrees).
const FRAMES: usize = 36;
/// Half resolution: a debug build tracks it in seconds.
const SCALE: f64 = 0.5;
/// Position error bound against the simulator, metres.
const MAX_ERROR_M: f64 = 0.05;

fn flight() -> (Simulator, Vec<RgbdFrame>, Vec<Pose>) {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let first = sim.pose(0).inverse();
    let (frames, truth) = (0..FRAMES)
        .map(|i| {
            let f = sim.render(i).expect("render");
            (f.frame, first * f.pose)
        })
        .unzip();
    (sim, frames, truth)
}

fn threaded(sim: &Simulator, cfg: &SlamConfig, sync: BackendSync) -> ThreadedSlam {
    ThreadedSlam::new(cfg, &sim.config().intrinsics, sync, "gs-slam-test".into())
        .expect("slam")
        .record_trajectory()
}

fn max_error(traj: &[(i64, Option<Pose>)], truth: &[Pose]) -> f64 {
    traj.iter()
        .zip(truth)
        .map(|((_, p), t)| {
            let p = p.expect("tracked on this arc");
            (p.translation.vector - t.translation.vector).norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn lockstep_gives_the_synchronous_systems_trajectory_and_map() {
    let (sim, frames, truth) = flight();
    let cfg = SlamConfig::default();
    let mut sync = Slam::new(&cfg, &sim.config().intrinsics).expect("slam");
    let mut ours = threaded(&sim, &cfg, BackendSync::Lockstep);
    let mut edges = 0;
    for f in &frames {
        sync.process(f).expect("sync");
        let step = ours.track(f).expect("threaded");
        assert!(step.errors.is_empty(), "{:?}", step.errors);
        // Lockstep: a keyframe is mapped within its own frame's call.
        assert_eq!(ours.waiting(), 0);
        edges += step.updates.iter().map(|u| u.edges.len()).sum::<usize>();
    }
    let (a, b) = (sync.trajectory(), ours.trajectory());
    assert_eq!(a.len(), b.len());
    for ((ta, pa), (tb, pb)) in a.iter().zip(&b) {
        assert_eq!(ta, tb);
        let (pa, pb) = (pa.expect("sync tracked"), pb.expect("threaded tracked"));
        assert!(
            (pa.translation.vector - pb.translation.vector).norm() < 1e-9
                && pa.rotation.angle_to(&pb.rotation) < 1e-9,
            "frame at {ta}: {pa:?} vs {pb:?}"
        );
    }
    assert!(max_error(&b, &truth) < MAX_ERROR_M);
    let (drained, backend) = ours.finish(None).expect("finish");
    assert_eq!(drained.missing, 0);
    let backend = backend.expect("the backend is handed back");
    assert_eq!(backend.keyframes().len(), sync.backend().keyframes().len());
    assert_eq!(backend.edges().len(), sync.backend().edges().len());
    assert_eq!(
        edges,
        backend.edges().len(),
        "every edge came back in an update"
    );
}

/// Keyframes the frontend makes over the flight at a fixed pressure.
fn keyframes_at(sim: &Simulator, frames: &[RgbdFrame], p: KeyframePressure) -> usize {
    let mut fe = Frontend::new(&SlamConfig::default(), &sim.config().intrinsics).expect("fe");
    fe.set_keyframe_pressure(p);
    frames
        .iter()
        .filter(|f| fe.track(f).expect("track").new_keyframe.is_some())
        .count()
}

#[test]
fn a_busy_backend_gets_fewer_keyframes_and_a_full_queue_fewer_still() {
    let (sim, frames, _) = flight();
    let idle = keyframes_at(&sim, &frames, KeyframePressure::Idle);
    let busy = keyframes_at(&sim, &frames, KeyframePressure::Busy);
    let full = keyframes_at(&sim, &frames, KeyframePressure::Full);
    assert!(idle >= 4, "{idle} keyframes while idle");
    assert!(busy < idle, "busy {busy}, idle {idle}");
    assert!(busy >= 2, "busy still makes keyframes: {busy}");
    assert!(full <= busy, "full {full}, busy {busy}");
    // Those tracking needs (overlap lost) are still made: without them it would track ever
    // further from its reference.
    assert!(full >= 2, "full {full}");
}

#[test]
fn free_running_keeps_the_queue_bounded_and_tracks_every_frame() {
    let (sim, frames, truth) = flight();
    let mut cfg = SlamConfig::default();
    cfg.threading.keyframe_queue = 2;
    cfg.threading.busy_from = 1;
    let mut ours = threaded(&sim, &cfg, BackendSync::Free);
    let mut made = 0u64;
    for f in &frames {
        let step = ours.track(f).expect("track");
        made += u64::from(step.out.new_keyframe.is_some());
        // Queued, one being mapped, and the one handed over during this frame.
        assert!(
            ours.waiting() <= 2 + 2,
            "{} keyframes waiting",
            ours.waiting()
        );
    }
    assert!(max_error(&ours.trajectory(), &truth) < MAX_ERROR_M);
    let (drained, backend) = ours.finish(None).expect("finish");
    assert_eq!(drained.missing, 0);
    assert_eq!(
        backend.expect("backend").keyframes().len() as u64,
        made,
        "every keyframe made was mapped"
    );
}

#[test]
fn a_stopped_backend_loses_keyframes_not_frames() {
    let (sim, frames, truth) = flight();
    let mut ours = threaded(&sim, &SlamConfig::default(), BackendSync::Free);
    ours.stop_backend();
    let (mut made, mut lost) = (0u64, 0u64);
    for f in &frames {
        let step = ours.track(f).expect("track");
        made += u64::from(step.out.new_keyframe.is_some());
        lost += step.lost;
    }
    assert!(made >= 2, "{made} keyframes");
    assert!(ours.backend_gone());
    assert!(max_error(&ours.trajectory(), &truth) < MAX_ERROR_M);
    let (drained, backend) = ours.finish(Some(Duration::from_secs(1))).expect("finish");
    assert!(backend.is_none());
    assert_eq!(
        lost + drained.missing,
        made,
        "each keyframe counted lost once"
    );
}

#[test]
fn a_backend_in_a_hurry_maps_three_keyframes_in_four_without_features() {
    let (sim, frames, _) = flight();
    let cfg = SlamConfig::default();
    let mut fe = Frontend::new(&cfg, &sim.config().intrinsics).expect("fe");
    let mut backend = crate::backend::Backend::new(&cfg);
    let mut with_features = Vec::new();
    for f in &frames {
        let Some(kf) = fe.track(f).expect("track").new_keyframe else {
            continue;
        };
        let deferred = kf.pending.is_some();
        let up = backend.add_keyframe_in(kf, true).expect("mapped");
        let (_, features) = up.features.clone().expect("the frontend hears either way");
        with_features.push(!features.descriptors.is_empty());
        assert!(deferred, "the frontend defers every keyframe's features");
        let first = with_features.len() == 1;
        assert!(first || !up.edges.is_empty(), "odometry edges all the same");
        fe.apply_update(&up).expect("apply");
    }
    assert!(
        with_features.len() >= 5,
        "{} keyframes",
        with_features.len()
    );
    let every = cfg.threading.busy_features_every;
    for (i, has) in with_features.iter().enumerate() {
        assert_eq!(*has, i % every == 0, "keyframe {i}: {with_features:?}");
    }
    // Bare keyframes keep no images in either copy: memory stays bounded on long flights.
    assert!(backend.keyframes().iter().all(|k| k.pending.is_none()));
    assert!(fe.keyframes().iter().all(|k| k.pending.is_none()));
}
