//! Pairwise dense alignment of consecutive cabinet keyframes against ground truth (diagnostics).

use gs_core::{ColorImage, DepthImage, Intrinsics, Pose};
use gs_eval::readers::read_rgbd_folder;
use gs_slam::config::DenseConfig;
use gs_slam::dense::align;
use gs_slam::pyramid::Pyramid;
use std::path::PathBuf;

fn main() {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/work/shared/data/tum-fr3-cabinet-keyframes"));
    let gap: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let seq = read_rgbd_folder(&dir).expect("dataset");
    let k = Intrinsics {
        fx: 535.4,
        fy: 539.2,
        cx: 320.1,
        cy: 247.6,
        width: 640,
        height: 480,
        distortion: None,
    };
    let mut cfg = DenseConfig::default();
    if let Ok(v) = std::env::var("FINEST") {
        cfg.finest_level = v.parse().expect("n");
    }
    if let Ok(v) = std::env::var("STRIDE") {
        cfg.finest_stride = v.parse().expect("n");
    }
    if let Ok(v) = std::env::var("WI") {
        cfg.intensity_weight = v.parse().expect("n");
    }
    let scfg = gs_slam::SlamConfig::default();
    let mut fx = gs_slam::features::FeatureExtractor::new(&scfg.features).expect("fx");
    let mut feats = Vec::new();
    let pyr: Vec<Pyramid> = seq
        .frames
        .iter()
        .map(|f| {
            let rgb = image::open(&f.rgb).expect("rgb").into_rgb8();
            let d = image::open(&f.depth).expect("depth").into_luma16();
            let (w, h) = rgb.dimensions();
            let c = ColorImage::new(w, h, rgb.into_raw()).expect("c");
            let dd = DepthImage::new(w, h, d.into_raw(), seq.depth_scale as f32).expect("d");
            feats.push(fx.extract(&c, &dd, &k).expect("feat"));
            Pyramid::new(&c, &dd, &k, &cfg).expect("pyr")
        })
        .collect();
    let t0 = std::time::Instant::now();
    let (mut st, mut sr) = (0.0, 0.0);
    for i in gap..pyr.len() {
        let gt: Pose =
            seq.frames[i - gap].gt_pose.expect("gt").inverse() * seq.frames[i].gt_pose.expect("gt");
        let (s, d) = gs_slam::matching::matched_points(&feats[i], &feats[i - gap], &scfg.features)
            .expect("m");
        let rs = gs_slam::rigid::ransac(&s, &d, &scfg.ransac).ok();
        if let Some(f) = &rs {
            let e = f.pose.inverse() * gt;
            let a = align(&pyr[i], &pyr[i - gap], &f.pose, &cfg);
            print!(
                "    ransac {} inl: err {:.4} m {:.3} deg",
                f.inliers.len(),
                e.translation.vector.norm(),
                e.rotation.angle().to_degrees()
            );
            if let Ok(r) = a {
                let e = r.pose.inverse() * gt;
                println!(
                    " -> dense {:.4} m {:.3} deg inl {:.2} ri {:.3} rd {:.4}",
                    e.translation.vector.norm(),
                    e.rotation.angle().to_degrees(),
                    r.inlier_ratio,
                    r.intensity_rmse,
                    r.depth_rmse
                );
            } else {
                println!(" dense failed");
            }
        }
        match align(&pyr[i], &pyr[i - gap], &Pose::identity(), &cfg) {
            Ok(r) => {
                let e = r.pose.inverse() * gt;
                let (et, er) = (e.translation.vector.norm(), e.rotation.angle().to_degrees());
                st += et * et;
                sr += er * er;
                println!("{i:3} gt {:.3} m {:.2} deg | err {:.4} m {:.3} deg | inl {:.2} ri {:.3} rd {:.4}", gt.translation.vector.norm(), gt.rotation.angle().to_degrees(), et, er, r.inlier_ratio, r.intensity_rmse, r.depth_rmse);
            }
            Err(e) => println!("{i:3} failed: {e}"),
        }
    }
    let n = (pyr.len() - gap) as f64;
    println!(
        "rms err {:.4} m {:.3} deg; {:.1} ms/pair",
        (st / n).sqrt(),
        (sr / n).sqrt(),
        t0.elapsed().as_secs_f64() * 1e3 / n
    );
}
