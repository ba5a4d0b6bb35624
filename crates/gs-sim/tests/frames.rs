//! Determinism, texture richness, config validation and the TUM folder writer.

use gs_sim::{write_tum, SimConfig, SimError, Simulator};

fn small(mut cfg: SimConfig, frames: usize) -> SimConfig {
    cfg = cfg.scaled(0.5);
    cfg.frames = frames;
    cfg
}

#[test]
fn same_seed_same_bytes_other_seed_other_noise() {
    let cfg = small(SimConfig::demo(), 20);
    let a = Simulator::new(cfg.clone()).expect("sim");
    let b = Simulator::new(cfg.clone()).expect("sim");
    let (fa, fb) = (a.render(7).expect("a"), b.render(7).expect("b"));
    assert_eq!(fa.frame.color.data, fb.frame.color.data);
    assert_eq!(fa.frame.depth, fb.frame.depth);
    assert_eq!(fa.people, fb.people);
    // Rendering out of order changes nothing.
    let _ = a.render(3).expect("other frame");
    assert_eq!(
        a.render(7).expect("again").frame.color.data,
        fa.frame.color.data
    );
    let c = Simulator::new(SimConfig {
        seed: cfg.seed + 1,
        ..cfg
    })
    .expect("sim");
    let fc = c.render(7).expect("c");
    assert_ne!(fa.frame.depth, fc.frame.depth);
    assert_eq!(fa.pose, fc.pose);
    assert_eq!(fa.frame.seq, 8);
    assert_eq!(
        fa.frame.timestamp_ns - a.render(6).expect("6").frame.timestamp_ns,
        33_333_333
    );
}

/// Peaks of the Shi-Tomasi corner measure (smaller eigenvalue of the 5x5 structure tensor)
/// above `min_eig`, one per 3x3 neighbourhood.
fn corners(gray: &[f64], w: usize, h: usize, min_eig: f64) -> usize {
    let mut gxx = vec![0.0; w * h];
    let mut gyy = vec![0.0; w * h];
    let mut gxy = vec![0.0; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let gx = (gray[i + 1] - gray[i - 1]) / 2.0;
            let gy = (gray[i + w] - gray[i - w]) / 2.0;
            (gxx[i], gyy[i], gxy[i]) = (gx * gx, gy * gy, gx * gy);
        }
    }
    let mut score = vec![0.0; w * h];
    for y in 3..h - 3 {
        for x in 3..w - 3 {
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            for dy in 0..5 {
                for dx in 0..5 {
                    let j = (y + dy - 2) * w + x + dx - 2;
                    (a, b, c) = (a + gxx[j], b + gyy[j], c + gxy[j]);
                }
            }
            let tr = (a + b) / 2.0;
            score[y * w + x] = tr - (((a - b) / 2.0).powi(2) + c * c).sqrt();
        }
    }
    let mut n = 0;
    for y in 4..h - 4 {
        for x in 4..w - 4 {
            let s = score[y * w + x];
            let peak = (0..9).all(|k| {
                let j = (y + k / 3 - 1) * w + x + k % 3 - 1;
                score[j] <= s
            });
            if s > min_eig && peak {
                n += 1;
            }
        }
    }
    n
}

fn gray(f: &gs_sim::SimFrame) -> Vec<f64> {
    f.frame
        .color
        .data
        .chunks_exact(3)
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect()
}

/// A corner: gradients of at least ~10 grey levels per pixel both ways over the window.
const MIN_EIG: f64 = 25.0 * 100.0;

#[test]
fn wall_views_are_rich_in_corners() {
    let sim = Simulator::new(SimConfig::loop_flight()).expect("sim");
    let (w, h) = (640, 480);
    let mut least = usize::MAX;
    for i in (0..sim.len()).step_by(45) {
        let f = sim.render(i).expect("frame");
        let n = corners(&gray(&f), w, h, MIN_EIG);
        eprintln!("frame {i}: {n} corners");
        least = least.min(n);
    }
    assert!(least >= 300, "every loop view has corners (fewest {least})");
    // The measure itself is not trivially satisfied: a flat image has none.
    assert_eq!(corners(&vec![128.0; w * h], w, h, MIN_EIG), 0);
}

#[test]
fn bad_configs_and_indices_are_refused() {
    let ok = SimConfig::demo();
    let cases = [
        SimConfig {
            fps: 0.0,
            ..ok.clone()
        },
        SimConfig {
            frames: 0,
            ..ok.clone()
        },
        SimConfig {
            depth_scale: f32::NAN,
            ..ok.clone()
        },
        {
            let mut c = ok.clone();
            c.people[0].height = 3.0;
            c
        },
        {
            let mut c = ok.clone();
            c.people[0].waypoints.clear();
            c
        },
        {
            let mut c = ok.clone();
            c.intrinsics.fx = -1.0;
            c
        },
    ];
    for c in cases {
        assert!(Simulator::new(c).is_err());
    }
    let sim = Simulator::new(small(ok, 2)).expect("sim");
    assert!(matches!(
        sim.render(2),
        Err(SimError::IndexOutOfRange { index: 2, len: 2 })
    ));
}

fn data_lines(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .expect("readable")
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(str::to_owned)
        .collect()
}

#[test]
fn write_tum_round_trip() {
    let cfg = small(SimConfig::people_crossing(), 4);
    let sim = Simulator::new(cfg.clone()).expect("sim");
    let dir = tempfile::tempdir().expect("tempdir");
    let mut calls = Vec::new();
    write_tum(&sim, dir.path(), |done, total| calls.push((done, total))).expect("written");
    assert_eq!(calls.last(), Some(&(4, 4)));
    let rgb = data_lines(&dir.path().join("rgb.txt"));
    let depth = data_lines(&dir.path().join("depth.txt"));
    let gt = data_lines(&dir.path().join("groundtruth.txt"));
    let people = data_lines(&dir.path().join("people.txt"));
    assert_eq!((rgb.len(), depth.len(), gt.len()), (4, 4, 4));
    assert_eq!(people.len(), 4 * cfg.people.len());
    for (i, line) in gt.iter().enumerate() {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().expect("number"))
            .collect();
        assert_eq!(v.len(), 8);
        let p = sim.pose(i).translation.vector;
        assert!((v[1] - p.x).abs() < 1e-6 && (v[3] - p.z).abs() < 1e-6);
        let stamp = line.split_whitespace().next().expect("stamp");
        assert!(rgb[i].starts_with(stamp) && depth[i].starts_with(stamp));
    }
    for line in &people {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().expect("number"))
            .collect();
        assert_eq!(v.len(), 11);
        assert!((0.0..=1.0).contains(&v[10]));
    }
    // 16-bit depth survives the PNG.
    let f = sim.render(2).expect("frame");
    let name = depth[2].split_whitespace().nth(1).expect("file");
    let img = image::open(dir.path().join(name))
        .expect("png")
        .into_luma16();
    assert_eq!(img.into_raw(), f.frame.depth.expect("depth").data);
    let name = rgb[2].split_whitespace().nth(1).expect("file");
    let img = image::open(dir.path().join(name)).expect("png").into_rgb8();
    assert_eq!(img.into_raw(), f.frame.color.data);
    let intr = data_lines(&dir.path().join("intrinsics.txt"));
    let v: Vec<f64> = intr[0]
        .split_whitespace()
        .map(|x| x.parse().expect("number"))
        .collect();
    assert_eq!(v, vec![262.5, 262.5, 159.5, 119.5, 320.0, 240.0, 5000.0]);
}
