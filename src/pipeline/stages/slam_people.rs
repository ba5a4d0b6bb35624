//! The people SLAM leaves out of tracking (see gs-slam's `mask`): the boxes the drone sent
//! with the frame, and the 2D stage's newest confirmed tracks, shifted by their velocity to
//! this frame, when they are at most `max_age` frames away from it. The stages run side by
//! side, so which 2D result is newest depends on timing; a session without the 2D stage or
//! drone boxes tracks on every pixel, as before.

use crate::pipeline::stage::StageContext;
use gs_core::BBox;

/// The boxes of people in frame `seq`.
pub fn people_in(seq: u64, ctx: &StageContext, max_age: u64) -> Vec<BBox> {
    let mut boxes: Vec<BBox> = ctx.external.iter().map(|d| d.bbox).collect();
    let Some(board) = &ctx.slam else {
        return boxes;
    };
    let snap = board.snapshot();
    if snap.tracks_seq == 0 || snap.tracks_seq.abs_diff(seq) > max_age {
        return boxes;
    }
    // Frames from the tracks' frame to this one (negative: the tracks are newer).
    let dt = seq as f64 - snap.tracks_seq as f64;
    boxes.extend(snap.live.tracks.iter().map(|t| BBox {
        x: t.left as f64 + t.vx as f64 * dt,
        y: t.top as f64 + t.vy as f64 * dt,
        w: t.width as f64,
        h: t.height as f64,
    }));
    boxes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::live::{LiveBoard, LiveParts};
    use crate::pipeline::stage::{LiveResults, SessionInfo};
    use crate::proto;
    use std::sync::Arc;

    fn session() -> Arc<SessionInfo> {
        Arc::new(SessionInfo {
            id: "people".into(),
            drone_id: "d".into(),
            intrinsics: gs_core::Intrinsics {
                fx: 500.0,
                fy: 500.0,
                cx: 319.5,
                cy: 239.5,
                width: 640,
                height: 480,
                distortion: None,
            },
            depth_scale: 1000.0,
            frame_rate: 30.0,
            pipelines: Vec::new(),
            store_frames: false,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
        })
    }

    fn ctx_with_tracks_at(seq: u64) -> StageContext {
        let board = LiveBoard::default();
        let live = LiveResults {
            tracks: vec![proto::Track2D {
                id: 1,
                left: 100.0,
                top: 50.0,
                width: 40.0,
                height: 120.0,
                vx: 2.0,
                vy: 0.0,
            }],
            ..Default::default()
        };
        board.update(seq, LiveParts::TRACKS, &live);
        let mut ctx = StageContext::new(session());
        ctx.slam = Some(Arc::new(board));
        ctx
    }

    #[test]
    fn recent_tracks_are_moved_to_the_frame_and_old_ones_dropped() {
        let ctx = ctx_with_tracks_at(10);
        let b = people_in(13, &ctx, 15);
        assert_eq!(b.len(), 1);
        // Three frames on at 2 px a frame.
        assert!((b[0].x - 106.0).abs() < 1e-9 && (b[0].w - 40.0).abs() < 1e-9);
        // A frame older than the tracks: moved back.
        assert!((people_in(8, &ctx, 15)[0].x - 96.0).abs() < 1e-9);
        assert!(people_in(26, &ctx, 15).is_empty());
        // No board (outside a running session): only the drone's own boxes.
        let mut bare = StageContext::new(session());
        bare.external = vec![gs_core::Detection2D {
            bbox: BBox {
                x: 1.0,
                y: 2.0,
                w: 3.0,
                h: 4.0,
            },
            score: 1.0,
            source: "external".into(),
        }];
        assert_eq!(people_in(1, &bare, 15).len(), 1);
    }
}
