//! Frame sources for `replay`: a TUM RGB-D folder and the keyframe-folder layout of
//! ../shared/data/tum-fr3-cabinet-keyframes. Images are sent as the files are (JPEG/PNG
//! bytes), never re-encoded.
//!
//! HOOK: `--video FILE` (OpenCV videoio) becomes another `FrameSource` here.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

/// Largest colour/depth timestamp gap accepted when associating TUM frames, seconds.
pub const TUM_MAX_ASSOC_DT: f64 = 0.020;
/// The keyframe layout's camera (TUM fr3): fx, fy, cx, cy.
pub const FR3_INTRINSICS: [f64; 4] = [535.4, 539.2, 320.1, 247.6];
/// TUM depth units per metre.
pub const TUM_DEPTH_SCALE: f32 = 5000.0;

/// One frame's files and capture time.
#[derive(Debug, Clone)]
pub struct SourceFrame {
    /// Capture time, nanoseconds.
    pub timestamp_ns: i64,
    /// Colour file (JPEG or PNG).
    pub color: PathBuf,
    /// Registered 16-bit depth PNG, if any.
    pub depth: Option<PathBuf>,
}

/// Something `replay` can stream.
pub trait FrameSource {
    /// What the data set says its camera is (fx, fy, cx, cy), if it says.
    fn intrinsics(&self) -> Option<[f64; 4]>;
    /// Depth units per metre, if the data set says.
    fn depth_scale(&self) -> Option<f32>;
    /// True when the timestamps are a real recording rate (TUM) rather than keyframe times.
    fn has_rate(&self) -> bool;
    /// The frames, in order.
    fn frames(&self) -> &[SourceFrame];
}

/// A TUM RGB-D folder: rgb.txt + depth.txt associated by nearest timestamp.
pub struct TumFolder {
    frames: Vec<SourceFrame>,
}

/// The keyframe layout: raw_imgs/NNNN_rgb_raw.jpg, depth_imgs/NNNN_depth_raw.png, line N of
/// truth_cam_poses.txt gives frame N's timestamp.
pub struct KeyframeFolder {
    frames: Vec<SourceFrame>,
}

/// Parses decimal seconds ("1341841278.8427") into exact nanoseconds.
pub fn parse_ts_ns(s: &str) -> Option<i64> {
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    if frac.len() > 9 || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let secs: i64 = int.parse().ok()?;
    let frac_ns: i64 = if frac.is_empty() {
        0
    } else {
        format!("{frac:0<9}").parse().ok()?
    };
    secs.checked_mul(1_000_000_000)?.checked_add(frac_ns)
}

/// Reads a TUM list file: "timestamp path" lines, '#' comments.
fn read_list(path: &Path) -> anyhow::Result<Vec<(i64, String)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let (Some(t), Some(f)) = (it.next(), it.next()) else {
            bail!("{}:{}: expected 'timestamp file'", path.display(), i + 1);
        };
        let t = parse_ts_ns(t)
            .with_context(|| format!("{}:{}: bad timestamp {t:?}", path.display(), i + 1))?;
        out.push((t, f.to_string()));
    }
    Ok(out)
}

/// Pairs each colour entry with the nearest depth entry within `max_dt` seconds.
pub fn associate(
    rgb: &[(i64, String)],
    depth: &[(i64, String)],
    max_dt: f64,
) -> Vec<(i64, String, Option<String>)> {
    let max_ns = (max_dt * 1e9) as i64;
    let mut sorted: Vec<&(i64, String)> = depth.iter().collect();
    sorted.sort_by_key(|d| d.0);
    rgb.iter()
        .map(|(t, f)| {
            let i = sorted.partition_point(|d| d.0 < *t);
            let best = [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|j| sorted.get(j))
                .min_by_key(|d| (d.0 - t).abs())
                .filter(|d| (d.0 - t).abs() <= max_ns)
                .map(|d| d.1.clone());
            (*t, f.clone(), best)
        })
        .collect()
}

impl TumFolder {
    /// Opens `dir` (needs rgb.txt; depth.txt optional: a colour-only recording).
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        let rgb = read_list(&dir.join("rgb.txt"))?;
        let depth = if dir.join("depth.txt").exists() {
            read_list(&dir.join("depth.txt"))?
        } else {
            Vec::new()
        };
        let frames = associate(&rgb, &depth, TUM_MAX_ASSOC_DT)
            .into_iter()
            .map(|(t, c, d)| SourceFrame {
                timestamp_ns: t,
                color: dir.join(c),
                depth: d.map(|d| dir.join(d)),
            })
            .collect();
        Ok(Self { frames })
    }
}

impl FrameSource for TumFolder {
    fn intrinsics(&self) -> Option<[f64; 4]> {
        None
    }
    fn depth_scale(&self) -> Option<f32> {
        Some(TUM_DEPTH_SCALE)
    }
    fn has_rate(&self) -> bool {
        true
    }
    fn frames(&self) -> &[SourceFrame] {
        &self.frames
    }
}

impl KeyframeFolder {
    /// Opens `dir`.
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        let poses = dir.join("truth_cam_poses.txt");
        let text = std::fs::read_to_string(&poses)
            .with_context(|| format!("reading {}", poses.display()))?;
        let mut frames = Vec::new();
        for (n, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
            let t = line
                .split_whitespace()
                .next()
                .and_then(parse_ts_ns)
                .with_context(|| format!("{}:{}: bad timestamp", poses.display(), n + 1))?;
            let color = dir.join("raw_imgs").join(format!("{n:04}_rgb_raw.jpg"));
            if !color.exists() {
                bail!("{} is missing", color.display());
            }
            let depth = dir.join("depth_imgs").join(format!("{n:04}_depth_raw.png"));
            frames.push(SourceFrame {
                timestamp_ns: t,
                color,
                depth: depth.exists().then_some(depth),
            });
        }
        Ok(Self { frames })
    }
}

impl FrameSource for KeyframeFolder {
    fn intrinsics(&self) -> Option<[f64; 4]> {
        Some(FR3_INTRINSICS)
    }
    fn depth_scale(&self) -> Option<f32> {
        Some(TUM_DEPTH_SCALE)
    }
    fn has_rate(&self) -> bool {
        false
    }
    fn frames(&self) -> &[SourceFrame] {
        &self.frames
    }
}

/// Opens whichever layout `dir` has.
pub fn open(dir: &Path) -> anyhow::Result<Box<dyn FrameSource>> {
    if dir.join("rgb.txt").exists() {
        Ok(Box::new(TumFolder::open(dir)?))
    } else if dir.join("truth_cam_poses.txt").exists() {
        Ok(Box::new(KeyframeFolder::open(dir)?))
    } else {
        bail!(
            "{} is neither a TUM folder (rgb.txt) nor a keyframe folder (truth_cam_poses.txt)",
            dir.display()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn association_takes_the_nearest_depth_within_20_ms() {
        let ms = |m: i64| m * 1_000_000;
        let rgb = vec![
            (ms(1000), "a".into()),
            (ms(1100), "b".into()),
            (ms(2000), "c".into()),
        ];
        let depth = vec![
            (ms(1015), "d1".into()),
            (ms(1090), "d2".into()),
            (ms(1105), "d3".into()),
            (ms(2500), "far".into()),
        ];
        let a = associate(&rgb, &depth, TUM_MAX_ASSOC_DT);
        assert_eq!(a[0].2.as_deref(), Some("d1"));
        assert_eq!(a[1].2.as_deref(), Some("d3"));
        assert_eq!(a[2].2, None);
        assert_eq!(
            parse_ts_ns("1341841279.5107"),
            Some(1_341_841_279_510_700_000)
        );
        assert_eq!(parse_ts_ns("12"), Some(12_000_000_000));
        assert_eq!(parse_ts_ns("1.x"), None);
    }

    #[test]
    fn keyframe_folder_reads_the_shared_data() {
        let dir = super::super::shared_data().join("tum-fr3-cabinet-keyframes");
        if !dir.exists() {
            eprintln!("note: {} absent, skipping", dir.display());
            return;
        }
        let s = open(&dir).expect("open");
        assert_eq!(s.frames().len(), 58);
        assert_eq!(s.frames()[1].timestamp_ns, 1_341_841_279_510_700_000);
        assert!(s.frames().iter().all(|f| f.depth.is_some()));
        assert_eq!(s.intrinsics(), Some(FR3_INTRINSICS));
    }
}
