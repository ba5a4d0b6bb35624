//! Ground truth checks: depth, heads and boxes, visibility, the floor plane, the loop.

use gs_sim::{DepthNoise, PersonSpec, SimConfig, Simulator, Trajectory};
use nalgebra::Point3;

/// A camera at 1.5 m in an empty room facing the +x wall (x = 4) from `x`.
fn wall_view(x: f64, noise: DepthNoise) -> SimConfig {
    let mut cfg = SimConfig::people_crossing().scaled(0.5);
    cfg.people.clear();
    cfg.room.furniture = false;
    cfg.noise = noise;
    cfg.frames = 2;
    cfg.trajectory = Trajectory::Static {
        position: [x, 0.0, 1.5],
        look_at: [4.0, 0.0, 1.5],
    };
    cfg
}

fn center_depths(f: &gs_sim::SimFrame, half: u32) -> Vec<f64> {
    let d = f.frame.depth.as_ref().expect("depth");
    let (cx, cy) = (d.width / 2, d.height / 2);
    let mut out = Vec::new();
    for y in cy - half..=cy + half {
        for x in cx - half..=cx + half {
            if let Some(m) = d.metres(x, y) {
                out.push(m as f64);
            }
        }
    }
    out
}

#[test]
fn wall_depth_matches_distance_within_noise_model() {
    let exact = Simulator::new(wall_view(1.0, DepthNoise::none())).expect("sim");
    let f = exact.render(0).expect("frame");
    for z in center_depths(&f, 2) {
        assert!((z - 3.0).abs() <= 1.0 / 5000.0, "exact depth {z}");
    }
    let noise = DepthNoise::default();
    let noisy = Simulator::new(wall_view(-1.0, noise.clone())).expect("sim");
    let zs = center_depths(&noisy.render(0).expect("frame"), 10);
    let sigma = noise.sigma_coeff * 25.0;
    assert!(
        zs.len() > 400,
        "most centre pixels have depth ({})",
        zs.len()
    );
    let mean = zs.iter().sum::<f64>() / zs.len() as f64;
    let std = (zs.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / zs.len() as f64).sqrt();
    assert!(
        (mean - 5.0).abs() < 3.0 * sigma / (zs.len() as f64).sqrt() + 1e-3,
        "mean {mean}"
    );
    assert!(
        std > 0.6 * sigma && std < 1.4 * sigma,
        "std {std} vs model {sigma}"
    );
}

#[test]
fn far_and_grazing_depth_is_missing() {
    // The far wall is 7.9 m away, beyond a 5 m sensor range.
    let short = DepthNoise {
        max_range: 5.0,
        ..DepthNoise::default()
    };
    let sim = Simulator::new(wall_view(-3.9, short)).expect("sim");
    let d = sim.render(0).expect("frame").frame.depth.expect("depth");
    let missing = d.data.iter().filter(|&&v| v == 0).count() as f64 / d.data.len() as f64;
    assert!(missing > 0.3, "far pixels are missing ({missing})");
    let near = Simulator::new(wall_view(1.0, DepthNoise::default())).expect("sim");
    let d = near.render(0).expect("frame").frame.depth.expect("depth");
    let missing = d.data.iter().filter(|&&v| v == 0).count() as f64 / d.data.len() as f64;
    assert!(
        missing < 0.03,
        "a near wall has nearly full depth ({missing})"
    );
}

fn chroma(c: [f64; 3]) -> [f64; 2] {
    let s = (c[0] + c[1] + c[2]).max(1.0);
    [c[0] / s, c[1] / s]
}

#[test]
fn heads_project_into_boxes_onto_person_pixels() {
    let cfg = SimConfig::people_crossing().scaled(0.5);
    let sim = Simulator::new(cfg.clone()).expect("sim");
    let k = &cfg.intrinsics;
    let mut checked = 0;
    for i in (0..sim.len()).step_by(20) {
        let f = sim.render(i).expect("frame");
        let d = f.frame.depth.as_ref().expect("depth");
        for p in &f.people {
            let Some(b) = p.bbox else { continue };
            assert!(
                b.x >= 0.0
                    && b.y >= 0.0
                    && b.x + b.w <= k.width as f64
                    && b.y + b.h <= k.height as f64
            );
            assert!(p.visibility > 0.0 && p.visibility <= 1.0);
            let hc = Point3::new(p.head_cam[0], p.head_cam[1], p.head_cam[2]);
            let back = f.pose.inverse_transform_point(&Point3::from(p.head_world));
            assert!((back - hc).norm() < 1e-9);
            let Some(px) = k.project(&hc) else { continue };
            if !k.contains(&px) || p.visibility < 0.9 {
                continue;
            }
            assert!(
                px.x >= b.x && px.x <= b.x + b.w && px.y >= b.y && px.y <= b.y + b.h,
                "head {px:?} in {b:?}"
            );
            let (u, v) = (px.x.round() as u32, px.y.round() as u32);
            // The head surface is about one head radius in front of its centre.
            let z = d.metres(u, v).expect("depth on the head") as f64;
            assert!(
                z < hc.z + 0.02 && z > hc.z - 0.2,
                "depth {z} at head centre {}",
                hc.z
            );
            let spec = cfg.people.iter().find(|s| s.id == p.id).expect("spec");
            let q = f.frame.color.pixel(u, v);
            let c = [q[0] as f64, q[1] as f64, q[2] as f64];
            let f64s = |a: [u8; 3]| [a[0] as f64, a[1] as f64, a[2] as f64];
            let (skin, hair) = (f64s(spec.appearance.skin), f64s(spec.appearance.hair));
            let dark = |a: [f64; 3], lim: f64| a.iter().sum::<f64>() < lim;
            // Skin, hair, or a pixel on the hair line between them (chromaticity segment).
            let (s0, s1, g) = (chroma(skin), chroma(hair), chroma(c));
            let seg = [s1[0] - s0[0], s1[1] - s0[1]];
            let len2 = (seg[0] * seg[0] + seg[1] * seg[1]).max(1e-12);
            let k = (((g[0] - s0[0]) * seg[0] + (g[1] - s0[1]) * seg[1]) / len2).clamp(0.0, 1.0);
            let dist =
                ((g[0] - s0[0] - k * seg[0]).powi(2) + (g[1] - s0[1] - k * seg[1]).powi(2)).sqrt();
            // Dark pixels (dark hair, eyes, brows) have unreliable chromaticity.
            let on_head = dist < 0.04 || (dark(c, 120.0) && dark(hair, 150.0));
            assert!(
                on_head,
                "pixel {c:?} at head of {} (chroma distance {dist})",
                p.id
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "enough visible heads checked ({checked})");
}

fn standing(id: u64, x: f64, y: f64) -> PersonSpec {
    PersonSpec {
        id,
        height: 1.75,
        speed: 0.0,
        waypoints: vec![[x, y]],
        start_offset: 0.0,
        looped: false,
        appearance: Default::default(),
        build: 1.0,
        posture: Default::default(),
    }
}

#[test]
fn occlusion_and_border_lower_visibility() {
    let mut cfg = wall_view(-3.0, DepthNoise::default());
    cfg.people = vec![
        standing(1, 1.0, 0.0),
        standing(2, 2.5, 0.05),
        standing(3, 1.0, -2.4),
    ];
    let f = Simulator::new(cfg).expect("sim").render(0).expect("frame");
    let vis: Vec<f64> = f.people.iter().map(|p| p.visibility).collect();
    assert!(vis[0] > 0.99, "front person fully visible: {vis:?}");
    assert!(
        vis[1] > 0.0 && vis[1] < 0.6,
        "person behind is mostly hidden: {vis:?}"
    );
    assert!(
        vis[2] > 0.05 && vis[2] < 0.95,
        "person at the border is cut: {vis:?}"
    );
    let b = f.people[2].bbox.expect("box");
    assert!(
        b.x + b.w >= 159.0,
        "border box touches the right edge: {b:?}"
    );
}

#[test]
fn ground_plane_matches_back_projected_floor() {
    let mut cfg = wall_view(-1.0, DepthNoise::default());
    cfg.trajectory = Trajectory::Pan {
        position: [-1.0, 0.5, 1.4],
        look_at: [2.0, 0.0, 0.2],
        amplitude_deg: 20.0,
        period_s: 2.0,
    };
    cfg.frames = 40;
    let sim = Simulator::new(cfg.clone()).expect("sim");
    let k = &cfg.intrinsics;
    for i in [0, 15] {
        let f = sim.render(i).expect("frame");
        let g = f.ground_plane_cam;
        assert!((g[0] * g[0] + g[1] * g[1] + g[2] * g[2] - 1.0).abs() < 1e-9);
        assert!(g[1] < 0.0, "up is -y for a level camera");
        let d = f.frame.depth.as_ref().expect("depth");
        let (mut n, mut within) = (0, 0);
        for v in (d.height * 3 / 4)..d.height {
            for u in 0..d.width {
                let Some(z) = d.metres(u, v) else { continue };
                let p = k.back_project(u as f64, v as f64, z as f64);
                let r = g[0] * p.x + g[1] * p.y + g[2] * p.z + g[3];
                let sigma = cfg.noise.sigma_coeff * (z as f64).powi(2) + 1.0 / 5000.0;
                n += 1;
                if r.abs() < 3.5 * sigma {
                    within += 1;
                }
            }
        }
        assert!(
            n > 1000 && within as f64 > 0.97 * n as f64,
            "frame {i}: {within}/{n} floor pixels on the plane"
        );
    }
}

#[test]
fn loop_flight_ends_at_its_start_and_moves_smoothly() {
    let sim = Simulator::new(SimConfig::loop_flight()).expect("sim");
    let (a, b) = (sim.pose(0), sim.pose(sim.len() - 1));
    assert!((a.to_matrix() - b.to_matrix()).norm() < 1e-9);
    let dt = 1.0 / sim.config().fps;
    let mut far = 0.0f64;
    for i in 1..sim.len() {
        let (p, q) = (sim.pose(i - 1), sim.pose(i));
        let v = (q.translation.vector - p.translation.vector).norm() / dt;
        let w = (p.rotation.inverse() * q.rotation).angle().to_degrees() / dt;
        assert!(v <= 0.55 && w <= 30.0, "frame {i}: {v} m/s, {w} deg/s");
        far = far.max((q.translation.vector - a.translation.vector).norm());
        let z = q.translation.vector.z;
        assert!((1.2..=1.6).contains(&z), "height {z}");
    }
    assert!(far > 1.5, "the loop goes somewhere ({far} m)");
}

#[test]
fn presets_move_smoothly() {
    for cfg in [SimConfig::people_crossing(), SimConfig::demo()] {
        let sim = Simulator::new(cfg).expect("sim");
        let dt = 1.0 / sim.config().fps;
        for i in 1..sim.len() {
            let (p, q) = (sim.pose(i - 1), sim.pose(i));
            let v = (q.translation.vector - p.translation.vector).norm() / dt;
            let w = (p.rotation.inverse() * q.rotation).angle().to_degrees() / dt;
            assert!(v <= 0.55 && w <= 30.0, "frame {i}: {v} m/s, {w} deg/s");
        }
    }
}

#[test]
fn holdout_family_shows_every_person_and_moves_the_camera() {
    for (name, cfg) in SimConfig::holdout_family() {
        let ids: Vec<u64> = cfg.people.iter().map(|p| p.id).collect();
        let sim = Simulator::new(cfg).expect("sim");
        let mut seen: std::collections::HashMap<u64, usize> = Default::default();
        for i in (0..sim.len()).step_by(15) {
            for p in sim.render(i).expect("frame").people {
                if p.visibility >= 0.3 {
                    *seen.entry(p.id).or_default() += 1;
                }
            }
        }
        for id in ids {
            // Every person is expected by the scorer in a good share of the sequence.
            assert!(
                seen.get(&id).copied().unwrap_or(0) >= 4,
                "{name}: person {id} {seen:?}"
            );
        }
        let (a, b) = (sim.pose(0), sim.pose(sim.len() / 2));
        let moved = (b.translation.vector - a.translation.vector).norm()
            + (a.rotation.inverse() * b.rotation).angle();
        assert!(moved > 0.3, "{name}: the camera moves ({moved})");
    }
}
