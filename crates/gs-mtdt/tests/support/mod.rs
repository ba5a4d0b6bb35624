//! Shared helpers of the integration tests.

#[allow(dead_code)]
pub mod low3d;
#[allow(dead_code)]
pub mod pets;
#[allow(dead_code)]
pub mod postures;
#[allow(dead_code)]
pub mod sim3d;

/// The pose network from `models/` (or `GS_MODELS_DIR`); a missing model fails the test with
/// the command that fetches it.
#[allow(dead_code)]
pub fn pose_net() -> gs_mtdt::skeleton::PoseNet {
    use gs_mtdt::skeleton::{PoseNet, SkeletonConfig, MODEL_FILE};
    let model = std::env::var_os("GS_MODELS_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models")
        })
        .join(MODEL_FILE);
    PoseNet::new(SkeletonConfig {
        model,
        ..SkeletonConfig::default()
    })
    .unwrap_or_else(|e| panic!("{e}"))
}
