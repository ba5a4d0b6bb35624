//! Store commit throughput: frames per second committed with a VGA JPEG colour blob and a 16-bit
//! PNG depth blob each, in batches, as the ingest writer does.
//!
//! cargo run --example bench_store -- [DATABASE_URL] [FRAMES] [BATCH]
//! (DATABASE_URL default: a temporary SQLite file; postgres://... creates a fresh database.)

use chrono::Utc;
use groundstation::store::{Blob, FrameRecord, NewSession, StageOutputs, Store};
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};
use std::time::Instant;

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const JPEG_QUALITY: u8 = 90;
/// Depth units per metre (TUM).
const DEPTH_SCALE: f32 = 5000.0;
const DEFAULT_FRAMES: u64 = 600;
const DEFAULT_BATCH: usize = 8;

/// A textured colour image and a noisy slanted depth image, encoded as a drone sends them.
fn encoded_frame(seed: u32) -> anyhow::Result<(Vec<u8>, Vec<u8>)> {
    let mut rgb = Vec::with_capacity((WIDTH * HEIGHT * 3) as usize);
    let mut depth = Vec::with_capacity((WIDTH * HEIGHT * 2) as usize);
    let mut state = seed.wrapping_mul(2_654_435_761).max(1);
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            // xorshift noise on top of a pattern, so the JPEG is not trivially small.
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let n = (state & 0x1f) as u8;
            let checker = if ((x / 32) + (y / 32)) % 2 == 0 {
                180
            } else {
                60
            };
            rgb.extend_from_slice(&[checker + n, (x % 256) as u8, (y % 256) as u8 ^ n]);
            let metres = 1.5 + 2.0 * f64::from(y) / f64::from(HEIGHT) + f64::from(n) * 0.001;
            let d = (metres * f64::from(DEPTH_SCALE)) as u16;
            depth.extend_from_slice(&d.to_be_bytes());
        }
    }
    let mut jpeg = Vec::new();
    JpegEncoder::new_with_quality(&mut jpeg, JPEG_QUALITY).write_image(
        &rgb,
        WIDTH,
        HEIGHT,
        ExtendedColorType::Rgb8,
    )?;
    let mut png = Vec::new();
    PngEncoder::new(&mut png).write_image(&depth, WIDTH, HEIGHT, ExtendedColorType::L16)?;
    Ok((jpeg, png))
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tmp = tempfile::tempdir()?;
    let url = match args.first() {
        Some(u) if u.starts_with("postgres") => {
            groundstation::store::admin::create_test_database(u).await?
        }
        Some(u) if !u.is_empty() => u.clone(),
        _ => tmp.path().join("bench.db").display().to_string(),
    };
    let frames: u64 = args
        .get(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(DEFAULT_FRAMES);
    let batch: usize = args
        .get(2)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(DEFAULT_BATCH)
        .max(1);

    let store = Store::connect(&url).await?;
    let session = uuid::Uuid::new_v4().to_string();
    store
        .create_session(&NewSession {
            id: session.clone(),
            drone_id: "bench".into(),
            intrinsics: gs_core::Intrinsics::kinect(),
            depth_scale: DEPTH_SCALE,
            frame_rate: 30.0,
            pipelines: Vec::new(),
            store_frames: true,
            detector_2d: None,
            wait_for_perception: false,
            gps_sigma_m: None,
            mavlink_system_id: None,
            camera_pitch_deg: None,
            started_at: Utc::now(),
        })
        .await?;
    // A few distinct images, reused, so encoding stays out of the timed loop.
    let images: Vec<_> = (0..4).map(encoded_frame).collect::<anyhow::Result<_>>()?;
    let jpeg_bytes = images.iter().map(|(j, _)| j.len()).sum::<usize>() / images.len();
    let png_bytes = images.iter().map(|(_, p)| p.len()).sum::<usize>() / images.len();
    let bytes_per_frame = jpeg_bytes + png_bytes;

    let bar = indicatif::ProgressBar::new(frames);
    let start = Instant::now();
    let mut seq = 1u64;
    while seq <= frames {
        let recs: Vec<FrameRecord> = (seq..=(seq + batch as u64 - 1).min(frames))
            .map(|s| {
                let (jpeg, png) = &images[(s % images.len() as u64) as usize];
                FrameRecord {
                    session_id: session.clone(),
                    seq: s,
                    timestamp_ns: s as i64 * 33_333_333,
                    received_at: Utc::now(),
                    width: WIDTH,
                    height: HEIGHT,
                    has_depth: true,
                    gps: None,
                    color: Some(Blob {
                        mime: "image/jpeg".into(),
                        data: jpeg.clone(),
                    }),
                    depth: Some(Blob {
                        mime: "image/png".into(),
                        data: png.clone(),
                    }),
                    outputs: StageOutputs::default(),
                }
            })
            .collect();
        let n = recs.len() as u64;
        store.commit_frames(&recs).await?;
        bar.inc(n);
        seq += n;
    }
    let secs = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let stored = store
        .get_session(&session)
        .await?
        .map_or(0, |s| s.frames_stored);
    println!(
        "{{\"backend\":\"{}\",\"frames\":{stored},\"batch\":{batch},\"jpeg_bytes\":{jpeg_bytes},\"png_bytes\":{png_bytes},\
         \"seconds\":{secs:.3},\"frames_per_second\":{:.1},\"mib_per_second\":{:.1}}}",
        store.backend(),
        stored as f64 / secs,
        (stored as f64 * bytes_per_frame as f64) / secs / (1024.0 * 1024.0),
    );
    Ok(())
}
