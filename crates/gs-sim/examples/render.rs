//! Renders a few frames of a preset as PNGs to look at.
//!
//! `cargo run -p gs-sim --example render -- [people_crossing|loop_flight|demo|field_search|field_holdout|aerial|aerial_b|aerial_c|aerial_c_high|postures_a|postures_b] [OUT_DIR] [i,j,k]`

use gs_sim::{SimConfig, Simulator};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let preset = args.get(1).map(String::as_str).unwrap_or("people_crossing");
    let out = PathBuf::from(
        args.get(2)
            .map(String::as_str)
            .unwrap_or("/tmp/gs-sim-render"),
    );
    let cfg = match preset {
        "loop_flight" => SimConfig::loop_flight(),
        "demo" => SimConfig::demo(),
        "field_search" => SimConfig::field_search(),
        "field_holdout" => SimConfig::field_holdout(),
        "aerial" => SimConfig::aerial(),
        "aerial_b" => SimConfig::aerial_b(),
        "aerial_c" => SimConfig::aerial_c(),
        "aerial_c_high" => SimConfig::aerial_c_second_drone(),
        "postures_a" => SimConfig::postures_a(),
        "postures_b" => SimConfig::postures_b(),
        _ => SimConfig::people_crossing(),
    };
    let sim = Simulator::new(cfg)?;
    let frames: Vec<usize> = match args.get(3) {
        Some(s) => s.split(',').filter_map(|x| x.parse().ok()).collect(),
        None => vec![0, sim.len() / 3, 2 * sim.len() / 3, sim.len() - 1],
    };
    std::fs::create_dir_all(&out)?;
    for i in frames {
        let start = Instant::now();
        let f = sim.render(i)?;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let c = &f.frame.color;
        let path = out.join(format!("{preset}_{i:04}.png"));
        image::save_buffer(
            &path,
            &c.data,
            c.width,
            c.height,
            image::ExtendedColorType::Rgb8,
        )?;
        // Depth as 8-bit for viewing: 0-8 m.
        if let Some(d) = &f.frame.depth {
            let g: Vec<u8> = d
                .data
                .iter()
                .map(|&v| (v as f32 / d.scale * 32.0).min(255.0) as u8)
                .collect();
            let dp = out.join(format!("{preset}_{i:04}_depth.png"));
            image::save_buffer(&dp, &g, d.width, d.height, image::ExtendedColorType::L8)?;
        }
        println!("{} rendered in {ms:.1} ms", path.display());
        for p in &f.people {
            println!(
                "  person {} head_cam {:?} bbox {:?} vis {:.2}",
                p.id, p.head_cam, p.bbox, p.visibility
            );
        }
    }
    Ok(())
}
