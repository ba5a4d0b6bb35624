//! The demo's second drone: a colour-only drone circling 25 m up over the aerial search field
//! (gs-sim `aerial`), placed beside the first flight on Earth. It sends what such a drone has:
//! JPEG frames, GNSS fixes, its gimbal's attitude, its barometer's height and its onboard
//! detector's boxes; the service places the people it sees on the SAR map.

use super::replay::drone::{self, Pacing};
use crate::proto;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

/// Where the aerial field is: 120 m east of the first flight's origin.
const EAST_OF_FIRST_M: f64 = 120.0;
/// Frames flown by default (10 s, a third of the orbit).
pub const DEFAULT_FRAMES: usize = 300;

/// Flies the aerial drone into the service at `url`; returns its session id.
pub async fn fly(
    url: &drone::Target,
    origin: gs_core::GeoFix,
    frames: usize,
    scale: f64,
) -> anyhow::Result<String> {
    let at = gs_geo::EnuFrame::new(origin)
        .to_geo(&nalgebra::Vector3::new(EAST_OF_FIRST_M, 0.0, 0.0))
        .context("placing the aerial field")?;
    let mut cfg = gs_sim::SimConfig::aerial()
        .scaled(scale)
        .with_geo(gs_sim::aerial_geo(at));
    cfg.frames = cfg.frames.min(frames.max(1));
    let n = cfg.frames;
    // The orbit's speed is set by the whole preset: render its first `n` frames.
    let sim = gs_sim::Simulator::new(gs_sim::SimConfig {
        frames: gs_sim::SimConfig::aerial().frames,
        ..cfg.clone()
    })
    .context("building the aerial flight")?;
    let onboard = gs_sim::OnboardDetector::default();
    let open = proto::OpenSessionRequest {
        drone_id: "sim-aerial".into(),
        intrinsics: Some(crate::ingest::synth::proto_intrinsics(&cfg.intrinsics)),
        depth_scale: cfg.depth_scale,
        frame_rate: cfg.fps as f32,
        pipelines: vec![proto::Pipeline::Mtdt2d as i32],
        store_frames: Some(true),
        wait_for_perception: Some(true),
        ..Default::default()
    };
    let pb = ProgressBar::new(n as u64);
    pb.set_style(
        ProgressStyle::with_template("flying the aerial drone {bar:40} {pos}/{len} frames")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let make = |i: u64| -> anyhow::Result<proto::Frame> {
        let mut f = sim
            .render(i as usize)
            .map_err(|e| anyhow::anyhow!("rendering aerial frame {i}: {e}"))?;
        Ok(crate::ingest::synth::colour_only_frame(
            &mut f, &onboard, i as usize,
        ))
    };
    let flown = drone::fly(url, open, n as u64, make, Pacing::Fast, &pb).await;
    pb.finish_and_clear();
    let (session, _) = flown?;
    drone::close(url, &session).await?;
    Ok(session)
}
