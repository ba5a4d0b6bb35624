//! `groundstation replay --video FILE`: a video file as a colour-only drone (seq 1 = the first
//! frame, so seq is the MOTChallenge frame number).

use super::drone::{self, Pacing};
use super::{parse_intrinsics, ReplayArgs};
use crate::pipeline::PipelineKind;
use crate::proto::{self, Encoding};
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use opencv::videoio::{VideoCapture, CAP_ANY, CAP_PROP_FPS};
use opencv::{imgcodecs, videoio};
use std::path::Path;

/// Frame rate assumed when the container does not state one.
const FALLBACK_FPS: f64 = 10.0;
/// JPEG quality of the streamed frames.
const JPEG_QUALITY: i32 = 90;
/// Nanoseconds per second.
const NS_PER_S: f64 = 1e9;
/// Horizontal field of view assumed without --intrinsics (a common drone camera), degrees.
const DEFAULT_HFOV_DEG: f64 = 60.0;

/// The video's frames as JPEGs, with its size and frame rate (decoded up front so that a resent
/// frame after a reconnect is the same bytes).
struct EncodedVideo {
    width: u32,
    height: u32,
    fps: f64,
    jpegs: Vec<Vec<u8>>,
}

fn decode(path: &Path) -> anyhow::Result<EncodedVideo> {
    let name = path.to_str().context("video path is not UTF-8")?;
    let mut cap = VideoCapture::from_file(name, CAP_ANY)?;
    if !cap.is_opened()? {
        bail!("OpenCV cannot open {name}");
    }
    let fps = match cap.get(CAP_PROP_FPS)? {
        f if f.is_finite() && f > 0.0 => f,
        _ => FALLBACK_FPS,
    };
    let params = Vector::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, JPEG_QUALITY]);
    let (mut frame, mut jpegs, mut size) = (Mat::default(), Vec::new(), (0, 0));
    while cap.read(&mut frame)? && !frame.empty() {
        let mut buf = Vector::<u8>::new();
        if !imgcodecs::imencode(".jpg", &frame, &mut buf, &params)? {
            bail!("JPEG encoding of frame {} failed", jpegs.len() + 1);
        }
        size = (frame.cols(), frame.rows());
        jpegs.push(buf.to_vec());
    }
    let _ = videoio::VideoCaptureTrait::release(&mut cap);
    Ok(EncodedVideo {
        width: u32::try_from(size.0).context("frame width")?,
        height: u32::try_from(size.1).context("frame height")?,
        fps,
        jpegs,
    })
}

/// Streams `video` as a colour-only session.
pub fn run(args: &ReplayArgs, video: &Path) -> anyhow::Result<()> {
    let v = decode(video)?;
    if v.jpegs.is_empty() {
        bail!("{} has no frames", video.display());
    }
    let (w, h) = (v.width, v.height);
    let [fx, fy, cx, cy] = match &args.intrinsics {
        Some(s) => parse_intrinsics(s)?,
        None => {
            let f = f64::from(w) / 2.0 / (DEFAULT_HFOV_DEG.to_radians() / 2.0).tan();
            [f, f, f64::from(w) / 2.0, f64::from(h) / 2.0]
        }
    };
    let fps = args.fps.unwrap_or(v.fps);
    let depth_scale = args.depth_scale.unwrap_or(super::source::TUM_DEPTH_SCALE);
    let open = super::open_request(
        args,
        [fx, fy, cx, cy],
        (w, h),
        depth_scale,
        fps,
        vec![PipelineKind::Mtdt2d],
    )?;
    let pacing = if args.fast {
        Pacing::Fast
    } else {
        Pacing::Fps(fps)
    };
    let n = v.jpegs.len() as u64;
    let pb = ProgressBar::new(n);
    pb.set_style(
        ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} frames {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let make = |i: u64| -> anyhow::Result<proto::Frame> {
        let data = v
            .jpegs
            .get(i as usize)
            .context("frame index out of range")?;
        Ok(proto::Frame {
            timestamp_ns: (i as f64 * NS_PER_S / fps) as i64,
            color: Some(proto::Image {
                encoding: Encoding::Jpeg as i32,
                width: w,
                height: h,
                data: data.clone(),
            }),
            ..Default::default()
        })
    };
    let rt = tokio::runtime::Runtime::new()?;
    rt.block_on(async {
        let (session, tally) = drone::fly(&args.target(), open, n, make, pacing, &pb).await?;
        pb.finish_and_clear();
        println!("session {session}");
        println!(
            "acks: stored {} duplicate {} dropped {} rejected {} (reconnects {})",
            tally.stored, tally.duplicate, tally.dropped, tally.rejected, tally.reconnects
        );
        if !args.no_close {
            drone::close(&args.target(), &session).await?;
        }
        anyhow::Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, Size, CV_8UC3};
    use opencv::videoio::VideoWriter;

    #[test]
    fn decodes_every_frame_in_order_with_size_and_rate() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("clip.avi");
        let fourcc = VideoWriter::fourcc('M', 'J', 'P', 'G').expect("fourcc");
        let mut w = VideoWriter::new(
            path.to_str().expect("path"),
            fourcc,
            7.0,
            Size::new(64, 48),
            true,
        )
        .expect("writer");
        for i in 0..12 {
            let img =
                Mat::new_rows_cols_with_default(48, 64, CV_8UC3, Scalar::all(f64::from(i * 20)))
                    .expect("mat");
            w.write(&img).expect("write");
        }
        drop(w);
        let v = decode(&path).expect("decode");
        assert_eq!((v.width, v.height, v.jpegs.len()), (64, 48, 12));
        assert!((v.fps - 7.0).abs() < 1e-6, "fps {}", v.fps);
        // Frame order is kept: brightness rises with the index.
        let mean = |j: &Vec<u8>| {
            let m = imgcodecs::imdecode(&Vector::from_slice(j), imgcodecs::IMREAD_GRAYSCALE)
                .expect("jpeg");
            opencv::core::mean(&m, &opencv::core::no_array()).expect("mean")[0]
        };
        assert!(v.jpegs.windows(2).all(|p| mean(&p[0]) < mean(&p[1])));
    }
}
