//! Keyframe features are left off the frame path: the frontend hands the backend a keyframe
//! without them, the backend extracts them on its thread and the frontend takes them back.

use gs_sim::{SimConfig, Simulator};
use gs_slam::backend::Backend;
use gs_slam::frontend::Frontend;
use gs_slam::SlamConfig;

#[test]
fn the_backend_extracts_deferred_keyframe_features_and_the_frontend_gets_them() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(0.5)).expect("sim");
    let cfg = SlamConfig::default();
    assert!(cfg.frontend.defer_keyframe_features);
    let mut fe = Frontend::new(&cfg, &sim.config().intrinsics).expect("frontend");
    let mut be = Backend::new(&cfg);
    let out = fe
        .track(&sim.render(0).expect("render").frame)
        .expect("track");
    let kf = out.new_keyframe.expect("the first frame is a keyframe");
    let id = kf.id;
    assert!(
        kf.pending.is_some(),
        "features were extracted on the frame path"
    );
    assert!(kf.features.descriptors.is_empty());
    let up = be.add_keyframe(kf).expect("backend");
    let (fid, f) = up
        .features
        .clone()
        .expect("the backend extracted the features");
    assert_eq!(fid, id);
    assert!(f.descriptors.len() > 50, "{} features", f.descriptors.len());
    assert_eq!(f.points.len(), f.descriptors.len());
    let mapped = be.keyframes().get(id).expect("mapped keyframe");
    assert!(mapped.pending.is_none());
    fe.apply_update(&up).expect("apply");
    let own = fe.keyframes().get(id).expect("frontend keyframe");
    assert!(own.pending.is_none());
    assert_eq!(own.features.descriptors.len(), f.descriptors.len());

    // With deferral off the frontend extracts them itself, as before.
    let mut eager = cfg.clone();
    eager.frontend.defer_keyframe_features = false;
    let mut fe = Frontend::new(&eager, &sim.config().intrinsics).expect("frontend");
    let out = fe
        .track(&sim.render(0).expect("render").frame)
        .expect("track");
    let kf = out.new_keyframe.expect("keyframe");
    assert!(kf.pending.is_none());
    assert_eq!(kf.features.descriptors.len(), f.descriptors.len());
}
