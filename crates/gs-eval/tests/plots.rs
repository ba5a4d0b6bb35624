//! The plot functions write readable PNGs of the requested size with the data drawn in.

use gs_eval::plots::{
    plot_track_positions, plot_tracks3d_topdown, plot_trajectory_topdown, Plane, Track3d,
    TrackSeries,
};
use nalgebra::{Point3, Vector3};
use std::path::PathBuf;

/// Where plots go: $GS_EVAL_PLOT_DIR to keep them for a look, else a temporary folder.
fn out_dir() -> (Option<tempfile::TempDir>, PathBuf) {
    match std::env::var_os("GS_EVAL_PLOT_DIR") {
        Some(d) => (None, PathBuf::from(d)),
        None => {
            let t = tempfile::tempdir().expect("tempdir");
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}

/// Pixels whose colour is close to pure red (the estimate's colour).
fn red_pixels(img: &image::RgbImage) -> usize {
    img.pixels()
        .filter(|p| p[0] > 200 && p[1] < 60 && p[2] < 60)
        .count()
}

fn non_grey_pixels(img: &image::RgbImage) -> usize {
    img.pixels()
        .filter(|p| {
            let (mx, mn) = (p.0.iter().max().copied(), p.0.iter().min().copied());
            matches!((mx, mn), (Some(a), Some(b)) if a - b > 60)
        })
        .count()
}

#[test]
fn trajectory_plot_draws_estimate_and_ground_truth() {
    let (_keep, dir) = out_dir();
    let path = dir.join("traj.png");
    let gt: Vec<Vector3<f64>> = (0..100)
        .map(|i| {
            let a = i as f64 * 0.0628;
            Vector3::new(a.cos(), a.sin(), 0.01 * a)
        })
        .collect();
    let est: Vec<Vector3<f64>> = gt.iter().map(|p| p * 1.05).collect();
    assert_eq!(Plane::auto(&gt), Plane::XY);
    plot_trajectory_topdown(&path, &gt, &est, Plane::XY, "circle").expect("plot written");
    let img = image::open(&path).expect("valid PNG").to_rgb8();
    assert_eq!(img.dimensions(), (1000, 1000));
    assert!(red_pixels(&img) > 1000, "estimate not drawn");
}

#[test]
fn track_position_and_3d_track_plots_are_written() {
    let (_keep, dir) = out_dir();
    let tracks: Vec<TrackSeries> = (0..5)
        .map(|id| TrackSeries {
            id,
            points: (0..50)
                .map(|f| (f as f64, 10.0 * id as f64 + f as f64, 100.0 - f as f64))
                .collect(),
        })
        .collect();
    let p2 = dir.join("positions.png");
    plot_track_positions(&p2, &tracks, "positions").expect("plot written");
    let img = image::open(&p2).expect("valid PNG").to_rgb8();
    assert_eq!(img.dimensions(), (1200, 900));
    assert!(non_grey_pixels(&img) > 500, "tracks not drawn");

    let walk = |id: i64, dx: f64| Track3d {
        id,
        points: (0..30)
            .map(|f| Point3::new(dx + 0.05 * f as f64, -1.6, 3.0 + 0.02 * f as f64))
            .collect(),
    };
    let p3 = dir.join("people.png");
    plot_tracks3d_topdown(
        &p3,
        &[walk(1, 0.0), walk(2, 1.0)],
        &[walk(7, 0.05)],
        Plane::XZ,
        "people",
    )
    .expect("plot written");
    let img = image::open(&p3).expect("valid PNG").to_rgb8();
    assert!(non_grey_pixels(&img) > 200, "tracks not drawn");
    // An unwritable path is an error, not a panic.
    assert!(plot_track_positions(&dir.join("no/such/dir.png"), &tracks, "x").is_err());
}
