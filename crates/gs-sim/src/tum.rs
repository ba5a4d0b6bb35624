//! Writing a simulated sequence as a TUM RGB-D folder plus people and intrinsics files.

use crate::error::SimError;
use crate::simulator::Simulator;
use gs_core::pose::pose_to_tum;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn create(path: PathBuf) -> Result<(BufWriter<File>, PathBuf), SimError> {
    let f = File::create(&path).map_err(io(&path))?;
    Ok((BufWriter::new(f), path))
}

/// TUM file-name timestamp: seconds with six decimals.
pub fn tum_stamp(ns: i64) -> String {
    format!(
        "{}.{:06}",
        ns.div_euclid(1_000_000_000),
        ns.rem_euclid(1_000_000_000) / 1000
    )
}

/// Writes every frame of `sim` under `dir` (created if needed): rgb/, depth/, rgb.txt,
/// depth.txt, groundtruth.txt, people.txt, intrinsics.txt; `progress(done, total)` after
/// each frame. Formats: see the crate README.
pub fn write_tum(
    sim: &Simulator,
    dir: &Path,
    progress: impl FnMut(usize, usize),
) -> Result<(), SimError> {
    write_tum_prefix(sim, sim.len(), dir, progress)
}

/// [`write_tum`] for the first `frames` frames only (the trajectory stays the whole
/// sequence's: a shorter `SimConfig::frames` would fly the same path faster).
pub fn write_tum_prefix(
    sim: &Simulator,
    frames: usize,
    dir: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<(), SimError> {
    let (rgb_dir, depth_dir) = (dir.join("rgb"), dir.join("depth"));
    fs::create_dir_all(&rgb_dir).map_err(io(&rgb_dir))?;
    fs::create_dir_all(&depth_dir).map_err(io(&depth_dir))?;
    let (mut rgb_txt, rgb_p) = create(dir.join("rgb.txt"))?;
    let (mut depth_txt, depth_p) = create(dir.join("depth.txt"))?;
    let (mut gt_txt, gt_p) = create(dir.join("groundtruth.txt"))?;
    let (mut people_txt, people_p) = create(dir.join("people.txt"))?;
    writeln!(
        rgb_txt,
        "# color images\n# simulated by gs-sim\n# timestamp filename"
    )
    .map_err(io(&rgb_p))?;
    writeln!(
        depth_txt,
        "# depth maps\n# simulated by gs-sim\n# timestamp filename"
    )
    .map_err(io(&depth_p))?;
    writeln!(gt_txt, "# ground truth trajectory (T_world_cam, world z up)\n# simulated by gs-sim\n# timestamp tx ty tz qx qy qz qw")
        .map_err(io(&gt_p))?;
    writeln!(
        people_txt,
        "# people ground truth, one line per person per frame; head = head centre, world frame (z up), metres\n\
         # box in pixels (whole body clipped to the image), -1 when not visible; visibility in [0, 1]\n\
         # timestamp frame_index id head_x head_y head_z box_left box_top box_w box_h visibility"
    )
    .map_err(io(&people_p))?;
    let total = frames.min(sim.len());
    for i in 0..total {
        let f = sim.render(i)?;
        let stamp = tum_stamp(f.frame.timestamp_ns);
        let rgb_path = rgb_dir.join(format!("{stamp}.png"));
        let c = &f.frame.color;
        image::save_buffer(
            &rgb_path,
            &c.data,
            c.width,
            c.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| SimError::Encode {
            path: rgb_path.clone(),
            message: e.to_string(),
        })?;
        if let Some(d) = &f.frame.depth {
            let depth_path = depth_dir.join(format!("{stamp}.png"));
            let buf = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(
                d.width,
                d.height,
                d.data.clone(),
            )
            .ok_or_else(|| SimError::Encode {
                path: depth_path.clone(),
                message: "buffer size".into(),
            })?;
            buf.save(&depth_path).map_err(|e| SimError::Encode {
                path: depth_path.clone(),
                message: e.to_string(),
            })?;
            writeln!(depth_txt, "{stamp} depth/{stamp}.png").map_err(io(&depth_p))?;
        }
        writeln!(rgb_txt, "{stamp} rgb/{stamp}.png").map_err(io(&rgb_p))?;
        let p = pose_to_tum(&f.pose);
        writeln!(
            gt_txt,
            "{stamp} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}",
            p[0], p[1], p[2], p[3], p[4], p[5], p[6]
        )
        .map_err(io(&gt_p))?;
        for t in &f.people {
            let b = t.bbox.map_or([-1.0; 4], |b| [b.x, b.y, b.w, b.h]);
            let h = t.head_world;
            writeln!(
                people_txt,
                "{stamp} {i} {} {:.6} {:.6} {:.6} {} {} {} {} {:.4}",
                t.id, h[0], h[1], h[2], b[0], b[1], b[2], b[3], t.visibility
            )
            .map_err(io(&people_p))?;
        }
        progress(i + 1, total);
    }
    for (mut wtr, p) in [
        (rgb_txt, rgb_p),
        (depth_txt, depth_p),
        (gt_txt, gt_p),
        (people_txt, people_p),
    ] {
        wtr.flush().map_err(io(&p))?;
    }
    let k = &sim.config().intrinsics;
    let ip = dir.join("intrinsics.txt");
    let line = format!(
        "# fx fy cx cy width height depth_scale\n{} {} {} {} {} {} {}\n",
        k.fx,
        k.fy,
        k.cx,
        k.cy,
        k.width,
        k.height,
        sim.config().depth_scale
    );
    fs::write(&ip, line).map_err(io(&ip))?;
    Ok(())
}
