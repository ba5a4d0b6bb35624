//! `groundstation detect-people`: the 3D people detector on one RGB-D frame, as JSON.

use anyhow::{bail, Context};
use clap::Args;
use gs_core::{ColorImage, DepthImage, Intrinsics};
use gs_mtdt::people3d::{FrameDetections, People3dConfig, PeopleDetector, Plane};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Arguments of `detect-people`.
#[derive(Debug, Args)]
pub struct DetectPeopleArgs {
    /// Colour image (PNG or JPEG), registered to the depth image.
    #[arg(long)]
    pub color: PathBuf,
    /// Depth image, 16-bit PNG.
    #[arg(long)]
    pub depth: PathBuf,
    /// Depth units per metre (5000 for TUM, 1000 for millimetres).
    #[arg(long)]
    pub depth_scale: f32,
    /// Camera intrinsics fx,fy,cx,cy in pixels.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true
    )]
    pub intrinsics: Vec<f64>,
    /// Floor plane a,b,c,d (camera frame); estimated by RANSAC when absent.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub ground: Option<Vec<f64>>,
}

/// Runs the detector and prints one JSON object.
pub fn run(a: DetectPeopleArgs) -> anyhow::Result<()> {
    let color = read_color(&a.color)?;
    let depth = read_depth(&a.depth, a.depth_scale)?;
    let [fx, fy, cx, cy] = <[f64; 4]>::try_from(a.intrinsics.as_slice())
        .map_err(|_| anyhow::anyhow!("--intrinsics needs fx,fy,cx,cy"))?;
    let intrinsics = Intrinsics {
        fx,
        fy,
        cx,
        cy,
        width: depth.width,
        height: depth.height,
        distortion: None,
    };
    intrinsics.validate()?;
    let mut cfg = People3dConfig::default();
    // One frame, printed for a person to read: every cue's value, not only those the
    // decision needed.
    cfg.fusion.lazy = false;
    let mut det = PeopleDetector::new(cfg)?;
    if let Some(g) = &a.ground {
        let c = <[f64; 4]>::try_from(g.as_slice())
            .map_err(|_| anyhow::anyhow!("--ground needs a,b,c,d"))?;
        let plane = Plane::from_coeffs(c).context("--ground is not a plane")?;
        det.set_fixed_ground(Some(plane));
    }
    let out = det.detect(&depth, Some(&color), &intrinsics)?;
    println!("{}", serde_json::to_string_pretty(&to_json(&out))?);
    Ok(())
}

/// The contract's JSON: `ground` and `people` with head, centroid, height, box, confidence, cues.
pub fn to_json(out: &FrameDetections) -> Value {
    let people: Vec<Value> = out
        .people
        .iter()
        .map(|p| {
            let cues: serde_json::Map<String, Value> = p
                .cues
                .named()
                .into_iter()
                .map(|(k, v)| (k.to_string(), json!(v)))
                .collect();
            json!({
                "head": [p.head.x, p.head.y, p.head.z],
                "centroid": [p.centroid.x, p.centroid.y, p.centroid.z],
                "height": p.height,
                "box": [p.bbox.x, p.bbox.y, p.bbox.w, p.bbox.h],
                "confidence": p.confidence,
                "cues": cues,
            })
        })
        .collect();
    json!({
        "ground": out.ground.map(|g| g.coeffs().to_vec()),
        "people": people,
    })
}

/// An 8-bit colour image read from a file (PNG or JPEG).
pub fn read_color(path: &Path) -> anyhow::Result<ColorImage> {
    let img = image::open(path)
        .with_context(|| format!("reading colour image {}", path.display()))?
        .to_rgb8();
    let (w, h) = img.dimensions();
    Ok(ColorImage::new(w, h, img.into_raw())?)
}

/// A 16-bit depth PNG read from a file, in metres (`scale` units a metre).
pub fn read_depth(path: &Path, scale: f32) -> anyhow::Result<DepthImage> {
    let img =
        image::open(path).with_context(|| format!("reading depth image {}", path.display()))?;
    let image::DynamicImage::ImageLuma16(d) = img else {
        bail!("{} is not a 16-bit single-channel PNG", path.display());
    };
    let (w, h) = d.dimensions();
    Ok(DepthImage::new(w, h, d.into_raw(), scale)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_has_the_contract_fields() {
        let sim = gs_sim::Simulator::new(gs_sim::SimConfig::people_crossing()).expect("sim");
        let f = sim.render(100).expect("render");
        let mut det = PeopleDetector::new(People3dConfig::default()).expect("detector");
        let depth = f.frame.depth.as_ref().expect("depth");
        let out = det
            .detect(depth, Some(&f.frame.color), &sim.config().intrinsics)
            .expect("detect");
        let v = to_json(&out);
        assert_eq!(v["ground"].as_array().map(|a| a.len()), Some(4));
        let people = v["people"].as_array().expect("people");
        assert!(!people.is_empty());
        for p in people {
            for key in ["head", "centroid"] {
                assert_eq!(p[key].as_array().map(|a| a.len()), Some(3), "{key}");
            }
            assert_eq!(p["box"].as_array().map(|a| a.len()), Some(4));
            assert!(p["height"]
                .as_f64()
                .is_some_and(|h| (1.3..=2.3).contains(&h)));
            assert!(p["confidence"]
                .as_f64()
                .is_some_and(|c| c > 0.0 && c <= 1.0));
            assert!(p["cues"]["shape"].is_number());
        }
    }
}
