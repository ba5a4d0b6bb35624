//! Map products: the keyframes' clouds fused at their optimised poses (PLY / PCD bytes) and a
//! 2D occupancy grid of obstacles in the drone's height band (PNG bytes).

use crate::cloud::voxel_downsample;
use crate::config::MapConfig;
use crate::keyframes::KeyFrames;
use crate::{Result, SlamError};
use nalgebra::{Point3, Vector3};
use std::fmt::Write;

/// Grey levels of the occupancy PNG.
const OCCUPIED: u8 = 0;
const FREE: u8 = 255;
const UNKNOWN: u8 = 128;
/// Cells of margin around the map's extent.
const GRID_MARGIN: i64 = 2;
/// The grid never grows beyond this many cells per side (bounds memory on bad poses).
const MAX_GRID_SIDE: i64 = 4096;

/// A coloured world-frame point cloud.
#[derive(Debug, Clone, Default)]
pub struct ColoredCloud {
    /// Points, metres, world frame.
    pub points: Vec<Point3<f64>>,
    /// RGB per point.
    pub colors: Vec<[u8; 3]>,
}

/// Fuses every keyframe's cloud at its pose into one voxel grid.
pub fn fuse_keyframes(keyframes: &KeyFrames, cfg: &MapConfig) -> ColoredCloud {
    let (mut pts, mut cols) = (Vec::new(), Vec::new());
    for kf in keyframes.iter() {
        pts.extend(kf.cloud.points.iter().map(|p| kf.pose * p));
        cols.extend_from_slice(&kf.cloud.colors);
    }
    let (points, colors) = voxel_downsample(&pts, &cols, cfg.voxel);
    ColoredCloud { points, colors }
}

/// ASCII PLY with per-vertex colour.
pub fn to_ply(c: &ColoredCloud) -> Vec<u8> {
    let mut s = String::new();
    let _ = write!(
        s,
        "ply\nformat ascii 1.0\ncomment groundstation SLAM map\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        c.points.len()
    );
    for (p, col) in c.points.iter().zip(&c.colors) {
        let _ = writeln!(
            s,
            "{:.4} {:.4} {:.4} {} {} {}",
            p.x, p.y, p.z, col[0], col[1], col[2]
        );
    }
    s.into_bytes()
}

/// ASCII PCD v0.7 with packed `rgb` (PCL convention).
pub fn to_pcd(c: &ColoredCloud) -> Vec<u8> {
    let n = c.points.len();
    let mut s = String::new();
    let _ = write!(
        s,
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n"
    );
    for (p, col) in c.points.iter().zip(&c.colors) {
        let rgb = ((col[0] as u32) << 16) | ((col[1] as u32) << 8) | col[2] as u32;
        let _ = writeln!(s, "{:.4} {:.4} {:.4} {rgb}", p.x, p.y, p.z);
    }
    s.into_bytes()
}

/// A top-down occupancy grid: obstacles in the height band, free cells carved by rays from
/// the keyframe positions, the rest unknown.
#[derive(Debug, Clone)]
pub struct OccupancyGrid {
    /// Cells along the first horizontal axis.
    pub width: u32,
    /// Cells along the second horizontal axis.
    pub height: u32,
    /// Cell edge, metres.
    pub cell: f64,
    /// Grey value per cell (0 occupied, 255 free, 128 unknown), row-major.
    pub cells: Vec<u8>,
    /// World direction of the columns (unit); with `y_axis`, where world points land: cell
    /// (col, row) of p is (floor(p·x_axis / cell) − origin[0], floor(p·y_axis / cell) − origin[1]).
    pub x_axis: [f64; 3],
    /// World direction of the rows (unit).
    pub y_axis: [f64; 3],
    /// Cell index along each axis of the top-left cell.
    pub origin: [i64; 2],
}

fn horizontal_axes(up: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = (seed - up * up.dot(&seed)).normalize();
    (a, up.cross(&a))
}

/// Builds the occupancy grid of a fused map seen from the keyframes.
pub fn occupancy(
    map: &ColoredCloud,
    keyframes: &KeyFrames,
    cfg: &MapConfig,
) -> Result<OccupancyGrid> {
    let up = Vector3::from(cfg.up);
    if up.norm() < f64::EPSILON || cfg.cell <= 0.0 {
        return Err(SlamError::InvalidInput(
            "map up vector or cell size is zero".into(),
        ));
    }
    let up = up.normalize();
    let (ax, ay) = horizontal_axes(&up);
    let cams: Vec<Vector3<f64>> = keyframes
        .iter()
        .map(|k| k.pose.translation.vector)
        .collect();
    if cams.is_empty() {
        return Err(SlamError::NotEnough("no keyframes".into()));
    }
    let h = cams.iter().map(|c| c.dot(&up)).sum::<f64>() / cams.len() as f64;
    let obstacles: Vec<&Point3<f64>> = map
        .points
        .iter()
        .filter(|p| {
            let z = p.coords.dot(&up);
            z >= h - cfg.band_below && z <= h + cfg.band_above
        })
        .collect();
    let to_cell = |v: &Vector3<f64>| {
        (
            (v.dot(&ax) / cfg.cell).floor() as i64,
            (v.dot(&ay) / cfg.cell).floor() as i64,
        )
    };
    let all: Vec<(i64, i64)> = obstacles
        .iter()
        .map(|p| to_cell(&p.coords))
        .chain(cams.iter().map(to_cell))
        .collect();
    let (min_x, max_x) = (
        all.iter().map(|c| c.0).min().unwrap_or(0) - GRID_MARGIN,
        all.iter().map(|c| c.0).max().unwrap_or(0) + GRID_MARGIN,
    );
    let (min_y, max_y) = (
        all.iter().map(|c| c.1).min().unwrap_or(0) - GRID_MARGIN,
        all.iter().map(|c| c.1).max().unwrap_or(0) + GRID_MARGIN,
    );
    let (w, hgt) = (max_x - min_x + 1, max_y - min_y + 1);
    if w > MAX_GRID_SIDE || hgt > MAX_GRID_SIDE {
        return Err(SlamError::InvalidInput(format!(
            "occupancy grid would be {w}x{hgt} cells"
        )));
    }
    let mut cells = vec![UNKNOWN; (w * hgt) as usize];
    let idx = |x: i64, y: i64| ((y - min_y) * w + (x - min_x)) as usize;
    // Carve free space along rays from each keyframe to the obstacles it could see.
    for kf in keyframes.iter() {
        let c = to_cell(&kf.pose.translation.vector);
        for p in kf.cloud.points.iter().map(|p| kf.pose * p) {
            let z = p.coords.dot(&up);
            if z < h - cfg.band_below || z > h + cfg.band_above {
                continue;
            }
            let e = to_cell(&p.coords);
            let steps = (e.0 - c.0).abs().max((e.1 - c.1).abs()).max(1);
            for s in 0..steps {
                let x = c.0 + (e.0 - c.0) * s / steps;
                let y = c.1 + (e.1 - c.1) * s / steps;
                if cells[idx(x, y)] == UNKNOWN {
                    cells[idx(x, y)] = FREE;
                }
            }
        }
    }
    for p in obstacles {
        let (x, y) = to_cell(&p.coords);
        cells[idx(x, y)] = OCCUPIED;
    }
    Ok(OccupancyGrid {
        width: w as u32,
        height: hgt as u32,
        cell: cfg.cell,
        cells,
        x_axis: ax.into(),
        y_axis: ay.into(),
        origin: [min_x, min_y],
    })
}

impl OccupancyGrid {
    /// The grid as an 8-bit grey PNG.
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let img = image::GrayImage::from_raw(self.width, self.height, self.cells.clone())
            .ok_or_else(|| SlamError::Encode("grid size mismatch".into()))?;
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png)
            .map_err(|e| SlamError::Encode(e.to_string()))?;
        Ok(out.into_inner())
    }
}
