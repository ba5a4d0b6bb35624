//! One proposal per person: the head is the highest point, the height must be a person's.

use super::config::ProposalConfig;
use super::ground::Plane;
use super::voxel::VoxelGrid;
use gs_core::{BBox, DepthImage, Intrinsics};
use nalgebra::{Point3, Vector3};

/// A person candidate from the depth geometry alone.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposal {
    /// Its voxels (indices into the frame's grid).
    pub voxels: Vec<u32>,
    /// Head centre (mean of the top `head_size` metres), camera frame.
    pub head: Vector3<f64>,
    /// Highest point, camera frame.
    pub top: Vector3<f64>,
    /// Centroid of all its points, camera frame.
    pub centroid: Vector3<f64>,
    /// The head dropped onto the floor, camera frame.
    pub foot: Vector3<f64>,
    /// Height of the top above the floor, metres.
    pub height: f64,
    /// Footprint width on the floor (largest extent), metres.
    pub width: f64,
    /// The person in the colour image.
    pub bbox: BBox,
    /// The head in the colour image.
    pub head_box: BBox,
}

/// Builds the proposal of one (sub)cluster, or `None` when it is not person-sized or does
/// not project into the image.
pub fn make_proposal(
    voxels: &[u32],
    grid: &VoxelGrid,
    heights: &[f64],
    ground_xy: &[(f64, f64)],
    plane: &Plane,
    intrinsics: &Intrinsics,
    cfg: &ProposalConfig,
) -> Option<Proposal> {
    if voxels.len() < cfg.min_voxels {
        return None;
    }
    let top_i = *voxels
        .iter()
        .max_by(|a, b| heights[**a as usize].total_cmp(&heights[**b as usize]))?;
    let height = heights[top_i as usize] + grid.size as f64 / 2.0;
    if height < cfg.min_height || height > cfg.max_height {
        return None;
    }
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
    for &i in voxels {
        let (x, y) = ground_xy[i as usize];
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let width = (hi.0 - lo.0).max(hi.1 - lo.1) + grid.size as f64;
    if width < cfg.min_width || width > cfg.max_width {
        return None;
    }
    let pos = |i: u32| grid.voxels[i as usize].centroid.cast::<f64>();
    if !stands_on_legs(voxels, heights, ground_xy, top_i, height, cfg) {
        return None;
    }
    let mut weight = 0.0;
    let mut centroid = Vector3::zeros();
    for &i in voxels {
        let w = grid.voxels[i as usize].count as f64;
        centroid += pos(i) * w;
        weight += w;
    }
    centroid /= weight;
    let head_floor = height - cfg.head_size;
    let head_pts: Vec<Vector3<f64>> = voxels
        .iter()
        .filter(|&&i| heights[i as usize] >= head_floor)
        .map(|&i| pos(i))
        .collect();
    let head = head_pts.iter().sum::<Vector3<f64>>() / head_pts.len().max(1) as f64;
    let top = pos(top_i);
    if head_cut_off(&head_pts, intrinsics, cfg) {
        return None;
    }
    let foot = plane.project(&head);
    // The image box spans the projected voxels and the foot point (legs may be cut off).
    let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut extend = |p: &Vector3<f64>| {
        if let Some(px) = intrinsics.project(&Point3::from(*p)) {
            u0 = u0.min(px.x);
            v0 = v0.min(px.y);
            u1 = u1.max(px.x);
            v1 = v1.max(px.y);
        }
    };
    for &i in voxels {
        extend(&pos(i));
    }
    extend(&foot);
    let (w, h) = (intrinsics.width as f64, intrinsics.height as f64);
    let (cu0, cv0, cu1, cv1) = (u0.max(0.0), v0.max(0.0), u1.min(w - 1.0), v1.min(h - 1.0));
    if cu1 <= cu0 || cv1 <= cv0 {
        return None;
    }
    let bbox = BBox::new(cu0, cv0, cu1 - cu0, cv1 - cv0);
    let head_box = project_head(&head, cfg.head_size, intrinsics)?;
    Some(Proposal {
        voxels: voxels.to_vec(),
        head,
        top,
        centroid,
        foot,
        height,
        width,
        bbox,
        head_box,
    })
}

/// False when the proposal's lower body, where it is seen, is only a pole: a person's legs
/// and hips span at least a thigh's width across the view (0.15 m even side on), a coat
/// stand's or floor lamp's pole one voxel. A lower body not seen (occluded, out of view)
/// proves nothing.
fn stands_on_legs(
    voxels: &[u32],
    heights: &[f64],
    ground_xy: &[(f64, f64)],
    top_i: u32,
    height: f64,
    cfg: &ProposalConfig,
) -> bool {
    let (lo, hi) = (cfg.leg_band[0] * height, cfg.leg_band[1] * height);
    // Across the view: perpendicular to the floor direction from the camera (at the floor
    // origin of the plane basis) to the top; depth noise spreads points along the view.
    let (hx, hy) = ground_xy[top_i as usize];
    let norm = (hx * hx + hy * hy).sqrt().max(f64::EPSILON);
    let across = (-hy / norm, hx / norm);
    let (mut n, mut a0, mut a1) = (0usize, f64::MAX, f64::MIN);
    for &i in voxels {
        let h = heights[i as usize];
        if h < lo || h > hi {
            continue;
        }
        let (x, y) = ground_xy[i as usize];
        let a = x * across.0 + y * across.1;
        a0 = a0.min(a);
        a1 = a1.max(a);
        n += 1;
    }
    n < cfg.min_leg_voxels || a1 - a0 >= cfg.min_leg_width
}

/// True when a head point lies on the image's top edge: the object goes on above the view,
/// so its highest point seen is where the view ends (a shelf, a wall piece, a door frame
/// cut by a tilted or rolled camera slopes there and looks like a head), not a head.
fn head_cut_off(head_pts: &[Vector3<f64>], k: &Intrinsics, cfg: &ProposalConfig) -> bool {
    head_pts.iter().any(|p| {
        k.project(&Point3::from(*p))
            .is_some_and(|px| px.y < cfg.top_border_px)
    })
}

/// True when the proposal floats (its lowest point well above the floor) and the sensor
/// sees past the place below it where a person's legs would stand: a coat stand's coats on
/// a thin pole behind them, a lamp shade. A person's legs hidden by something nearer (a
/// chair, a table) or below the image prove nothing and keep the proposal.
pub fn floats_over_free_space(
    voxels: &[u32],
    grid: &VoxelGrid,
    heights: &[f64],
    plane: &Plane,
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    cfg: &ProposalConfig,
) -> bool {
    let lowest = voxels
        .iter()
        .map(|&i| heights[i as usize])
        .fold(f64::MAX, f64::min);
    if lowest <= cfg.max_float {
        return false;
    }
    // The bottom of the proposal (its voxels within one probe step of the lowest).
    let (mut base, mut n) = (Vector3::zeros(), 0.0);
    for &i in voxels {
        if heights[i as usize] <= lowest + cfg.probe_step {
            base += grid.voxels[i as usize].centroid.cast::<f64>();
            n += 1.0;
        }
    }
    if n == 0.0 {
        return false;
    }
    let foot = plane.project(&(base / n));
    let Some(across) = plane.n.cross(&foot).try_normalize(f64::EPSILON) else {
        return false;
    };
    let (mut free, mut blocked) = (0usize, 0usize);
    let mut h = cfg.probe_from;
    while h < lowest - cfg.probe_step {
        for k in [-1.0, 0.0, 1.0] {
            let q = foot + plane.n * h + across * (k * cfg.probe_half_width);
            let Some(px) = intrinsics.project(&Point3::from(q)) else {
                continue;
            };
            // Outside the image (legs below the view) is unknown, not free.
            let (u, v) = (px.x.floor(), px.y.floor());
            if u < 0.0 || v < 0.0 || u >= depth.width as f64 || v >= depth.height as f64 {
                continue;
            }
            let seen = depth.metres(u as u32, v as u32);
            match seen {
                Some(m) if (m as f64) > q.z + cfg.see_through_margin => free += 1,
                Some(_) => blocked += 1,
                None => {}
            }
        }
        h += cfg.probe_step;
    }
    free + blocked >= cfg.min_probes && free as f64 >= cfg.min_free_share * (free + blocked) as f64
}

/// The square image box of a head of side `size` metres centred at `head`.
fn project_head(head: &Vector3<f64>, size: f64, k: &Intrinsics) -> Option<BBox> {
    let c = k.project(&Point3::from(*head))?;
    let side = k.fy * size / head.z;
    Some(BBox::new(c.x - side / 2.0, c.y - side / 2.0, side, side))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::people3d::cloud::CloudPoint;

    fn setup(height: f32) -> (VoxelGrid, Vec<f64>, Vec<(f64, f64)>, Plane) {
        // Camera 1.5 m above a level floor, looking along +z; a 0.4 m wide person at z = 3.
        let plane = Plane::from_coeffs([0.0, -1.0, 0.0, 1.5]).expect("plane");
        let mut pts = Vec::new();
        let mut h = 0.0;
        while h < height {
            let mut x = -0.2;
            while x <= 0.2 {
                pts.push(CloudPoint {
                    p: Vector3::new(x, 1.5 - h, 3.0),
                    rgb: [0; 3],
                });
                x += 0.02;
            }
            h += 0.02;
        }
        let grid = VoxelGrid::build(&pts, 0.06);
        let heights: Vec<f64> = grid
            .voxels
            .iter()
            .map(|v| plane.height_f32(&v.centroid))
            .collect();
        let xy: Vec<(f64, f64)> = grid
            .voxels
            .iter()
            .map(|v| (v.centroid.x as f64, v.centroid.z as f64))
            .collect();
        (grid, heights, xy, plane)
    }

    #[test]
    fn person_sized_cluster_gives_head_height_and_box() {
        let (grid, heights, xy, plane) = setup(1.75);
        let all: Vec<u32> = (0..grid.voxels.len() as u32).collect();
        let k = Intrinsics::kinect();
        let p = make_proposal(
            &all,
            &grid,
            &heights,
            &xy,
            &plane,
            &k,
            &ProposalConfig::default(),
        )
        .expect("a person");
        assert!((p.height - 1.75).abs() < 0.06, "height {}", p.height);
        assert!(
            (p.head.y - (1.5 - 1.62)).abs() < 0.06,
            "head y {}",
            p.head.y
        );
        assert!((p.foot.y - 1.5).abs() < 1e-9);
        // The top (y = -0.25 m at z = 3 m) projects to v ~ 196; the feet (v ~ 502) are
        // below the image, so the box is clipped at its last row.
        assert!((p.bbox.y - 196.0).abs() < 8.0, "box {:?}", p.bbox);
        assert!(
            (p.bbox.y + p.bbox.h - 479.0).abs() < 1e-9,
            "box {:?}",
            p.bbox
        );
        assert!(
            (p.bbox.w - 0.4 * 525.0 / 3.0).abs() < 10.0,
            "box {:?}",
            p.bbox
        );
        assert!(p.head_box.w > 30.0 && p.head_box.w < 60.0);
    }

    #[test]
    fn too_short_or_too_tall_is_no_person() {
        let k = Intrinsics::kinect();
        for h in [1.0, 2.5] {
            let (grid, heights, xy, plane) = setup(h);
            let all: Vec<u32> = (0..grid.voxels.len() as u32).collect();
            assert!(
                make_proposal(
                    &all,
                    &grid,
                    &heights,
                    &xy,
                    &plane,
                    &k,
                    &ProposalConfig::default()
                )
                .is_none(),
                "height {h}"
            );
        }
    }
}
