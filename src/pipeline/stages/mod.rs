//! The stage registry: builds the stages of a session's pipelines list.
//!
//! HOOK for the perception engineers: add `pub mod mtdt2d;` (or mtdt3d, slam) below and
//! return your stage from the matching arm of [`build_stage`]. A pipeline whose stage is not
//! registered yet is simply not run (its frames are still stored).

pub mod geo_locate;
pub mod ground_locate;
pub mod map_frame;
pub mod mtdt2d;
pub mod mtdt3d;
pub mod sighting_join;
pub mod slam;
pub mod slam_codec;
pub(crate) mod slam_convert;
pub(crate) mod slam_people;

use crate::pipeline::stage::{SessionInfo, Stage, StageError, StageOptions};
use crate::pipeline::PipelineKind;

/// Builds the stage of one pipeline for `session`; `Ok(None)` while it does not exist yet.
pub fn build_stage(
    kind: PipelineKind,
    session: &SessionInfo,
    opts: StageOptions,
) -> Result<Option<Box<dyn Stage>>, StageError> {
    let _ = session;
    Ok(match kind {
        // mtdt2d: Some(Box::new(mtdt2d::Mtdt2dStage::new(session)?))
        PipelineKind::Mtdt2d => Some(Box::new(mtdt2d::Mtdt2dStage::new(session)?)),
        // mtdt3d: Some(Box::new(mtdt3d::Mtdt3dStage::new(session)?))
        PipelineKind::Mtdt3d => Some(Box::new(mtdt3d::Mtdt3dStage::new(session)?)),
        // slam: Some(Box::new(slam::SlamStage::new(session)?))
        PipelineKind::Slam => Some(Box::new(slam::SlamStage::with_options(session, opts)?)),
    })
}

/// Builds every registered stage of the session, in run order (SLAM first).
pub fn build_stages(session: &SessionInfo) -> Result<Vec<Box<dyn Stage>>, StageError> {
    let mut kinds = session.pipelines.clone();
    kinds.sort();
    let mut out = Vec::new();
    for k in kinds {
        if let Some(s) = build_stage(k, session, StageOptions::default())? {
            out.push(s);
        }
    }
    Ok(out)
}
