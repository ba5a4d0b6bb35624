//! Head-based subclustering: people standing shoulder to shoulder form one Euclidean
//! cluster; each head (a local height maximum on the floor plane) takes the points nearest
//! to it.

use super::config::SubclusterConfig;
use super::voxel::KeyMap;

/// Splits one cluster (voxel indices) by its heads. `ground_xy` are the voxels' coordinates
/// on the floor plane, `heights` their heights above it; heads must reach `min_head_height`.
pub fn split_by_heads(
    cluster: &[u32],
    ground_xy: &[(f64, f64)],
    heights: &[f64],
    min_head_height: f64,
    cfg: &SubclusterConfig,
) -> Vec<Vec<u32>> {
    let inv = 1.0 / cfg.cell;
    // Height map on the floor: cell -> (max height, position of that voxel).
    let mut cells: KeyMap<(f64, (f64, f64))> = KeyMap::default();
    for &i in cluster {
        let (x, y) = ground_xy[i as usize];
        let key = cell_key(x, y, inv);
        let h = heights[i as usize];
        let e = cells.entry(key).or_insert((f64::MIN, (x, y)));
        if h > e.0 {
            *e = (h, (x, y));
        }
    }
    let r = (cfg.head_radius * inv).ceil() as i32;
    let r2 = r * r;
    // A head is a local maximum of the height map: no cell within `head_radius` (a disc,
    // so that a neighbour's head just outside it does not suppress this one) is higher.
    let mut heads: Vec<(f64, (f64, f64))> = cells
        .iter()
        .filter(|(_, (h, _))| *h >= min_head_height)
        .filter(|(k, (h, _))| {
            (-r..=r).all(|dx| {
                (-r..=r).all(|dy| {
                    dx * dx + dy * dy > r2
                        || cells
                            .get(&[k[0] + dx, k[1] + dy, 0])
                            .is_none_or(|(o, _)| o <= h)
                })
            })
        })
        .filter(|(k, (h, _))| prominent(&cells, k, *h, r, cfg))
        .map(|(_, v)| *v)
        .collect();
    // Highest first; a lower maximum is another person's head only when it is far enough
    // from every kept head and the height map dips between them (a neck and shoulders, or a
    // gap): two maxima on one head, or a shoulder below its own head, do not dip.
    heads.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1 .0.total_cmp(&b.1 .0)));
    let mut kept: Vec<(f64, (f64, f64))> = Vec::new();
    let d2min = cfg.min_head_distance * cfg.min_head_distance;
    for (h, p) in heads {
        let separate = kept.iter().all(|(hq, q)| {
            let d2 = (p.0 - q.0).powi(2) + (p.1 - q.1).powi(2);
            d2 >= d2min && saddle_drop(&cells, p, *q, h.min(*hq), inv) >= cfg.min_saddle_drop
        });
        if separate {
            kept.push((h, p));
        }
    }
    let mut kept: Vec<(f64, f64)> = kept.into_iter().map(|(_, p)| p).collect();
    match kept.len() {
        0 => return Vec::new(),
        1 => return vec![cluster.to_vec()],
        _ => {}
    }
    // Centre each head on its top points: the maximum cell can sit on the head's rim.
    let r2 = cfg.head_radius * cfg.head_radius;
    for q in kept.iter_mut() {
        let top = cluster
            .iter()
            .filter(|&&i| {
                let (x, y) = ground_xy[i as usize];
                (x - q.0).powi(2) + (y - q.1).powi(2) <= r2
            })
            .map(|&i| heights[i as usize])
            .fold(f64::MIN, f64::max);
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for &i in cluster {
            let (x, y) = ground_xy[i as usize];
            if (x - q.0).powi(2) + (y - q.1).powi(2) <= r2
                && heights[i as usize] >= top - cfg.head_top
            {
                sx += x;
                sy += y;
                n += 1.0;
            }
        }
        if n > 0.0 {
            *q = (sx / n, sy / n);
        }
    }
    let mut out = vec![Vec::new(); kept.len()];
    for &i in cluster {
        let (x, y) = ground_xy[i as usize];
        let nearest = kept
            .iter()
            .enumerate()
            .map(|(j, q)| (j, (x - q.0).powi(2) + (y - q.1).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(j, _)| j)
            .unwrap_or(0);
        out[nearest].push(i);
    }
    out
}

/// The height-map cell of a floor point.
fn cell_key(x: f64, y: f64, inv: f64) -> [i32; 3] {
    [(x * inv).floor() as i32, (y * inv).floor() as i32, 0]
}

/// How far the height map falls below `level` on the way from `a` to `b` (the lowest cell
/// on the segment; a missing cell is a gap, i.e. an unbounded drop).
fn saddle_drop(
    cells: &KeyMap<(f64, (f64, f64))>,
    a: (f64, f64),
    b: (f64, f64),
    level: f64,
    inv: f64,
) -> f64 {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    // Half-cell steps visit every cell the segment crosses (up to corner cuts).
    let steps = (2.0 * len * inv).ceil().max(1.0) as usize;
    let mut lowest = level;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        match cells.get(&cell_key(x, y, inv)) {
            Some((h, _)) => lowest = lowest.min(*h),
            None => return f64::INFINITY,
        }
    }
    level - lowest
}

/// A head stands out: most cells in the ring just outside it (shoulders, or another
/// person's shoulders) are clearly lower. Flat tops (shelves, cabinets, cut walls) are not.
fn prominent(
    cells: &KeyMap<(f64, (f64, f64))>,
    k: &[i32; 3],
    h: f64,
    r: i32,
    cfg: &SubclusterConfig,
) -> bool {
    let outer = r * cfg.ring_factor.max(1);
    let (mut ring, mut lower) = (0usize, 0usize);
    for dx in -outer..=outer {
        for dy in -outer..=outer {
            let d2 = dx * dx + dy * dy;
            if d2 <= r * r || d2 > outer * outer {
                continue;
            }
            if let Some((o, _)) = cells.get(&[k[0] + dx, k[1] + dy, 0]) {
                ring += 1;
                if *o < h - cfg.min_prominence {
                    lower += 1;
                }
            }
        }
    }
    ring > 0 && lower as f64 >= cfg.min_lower_fraction * ring as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person of `height` at floor position `c`: a 0.46 m wide body, a 0.2 m wide head.
    fn person(c: (f64, f64), height: f64, xy: &mut Vec<(f64, f64)>, h: &mut Vec<f64>) {
        let mut z = 0.0;
        while z < height {
            let half = if z > height - 0.25 { 0.1 } else { 0.23 };
            let mut x = -half;
            while x <= half {
                xy.push((c.0 + x, c.1));
                h.push(z);
                x += 0.06;
            }
            z += 0.06;
        }
    }

    #[test]
    fn two_people_shoulder_to_shoulder_split_into_two() {
        let (mut xy, mut h) = (Vec::new(), Vec::new());
        person((0.0, 3.0), 1.8, &mut xy, &mut h);
        let first = xy.len();
        // Shoulders touch: centres 0.48 m apart.
        person((0.48, 3.0), 1.7, &mut xy, &mut h);
        let all: Vec<u32> = (0..xy.len() as u32).collect();
        let parts = split_by_heads(&all, &xy, &h, 1.3, &SubclusterConfig::default());
        assert_eq!(parts.len(), 2);
        // Each part holds (almost only) one person's points.
        for p in &parts {
            let from_first = p.iter().filter(|&&i| (i as usize) < first).count();
            let purity = from_first.max(p.len() - from_first) as f64 / p.len() as f64;
            assert!(purity > 0.9, "purity {purity}");
        }
    }

    /// Splits `people` (centre, height) and checks one pure part per person.
    fn split_people(people: &[((f64, f64), f64)]) -> Vec<Vec<u32>> {
        let (mut xy, mut h) = (Vec::new(), Vec::new());
        let mut owner = Vec::new();
        for (k, (c, height)) in people.iter().enumerate() {
            person(*c, *height, &mut xy, &mut h);
            owner.resize(xy.len(), k);
        }
        let all: Vec<u32> = (0..xy.len() as u32).collect();
        let parts = split_by_heads(&all, &xy, &h, 1.3, &SubclusterConfig::default());
        for p in &parts {
            let mut count = vec![0usize; people.len()];
            for &i in p {
                count[owner[i as usize]] += 1;
            }
            let best = count.iter().copied().max().unwrap_or(0);
            // Bodies 0.46 m wide overlap at these distances: the points of the overlap go
            // to either head, so purity is measured with that allowance.
            let purity = best as f64 / p.len() as f64;
            assert!(purity > 0.75, "purity {purity}");
        }
        parts
    }

    #[test]
    fn two_people_0_30_m_apart_split_into_two() {
        let parts = split_people(&[((0.0, 3.0), 1.76), ((0.30, 3.0), 1.70)]);
        assert_eq!(parts.len(), 2);
    }

    #[test]
    fn a_group_of_three_splits_into_three() {
        let parts = split_people(&[
            ((0.0, 3.0), 1.72),
            ((0.32, 3.0), 1.68),
            ((0.16, 3.35), 1.85),
        ]);
        assert_eq!(parts.len(), 3);
    }

    #[test]
    fn one_person_stays_whole_and_low_objects_have_no_head() {
        let (mut xy, mut h) = (Vec::new(), Vec::new());
        person((0.0, 3.0), 1.75, &mut xy, &mut h);
        let all: Vec<u32> = (0..xy.len() as u32).collect();
        let parts = split_by_heads(&all, &xy, &h, 1.3, &SubclusterConfig::default());
        assert_eq!(parts.len(), 1);
        assert_eq!(parts[0].len(), all.len());
        let low = split_by_heads(&all, &xy, &h, 2.0, &SubclusterConfig::default());
        assert!(low.is_empty());
    }

    #[test]
    fn a_flat_topped_shelf_has_no_head() {
        let (mut xy, mut h) = (Vec::new(), Vec::new());
        // A 0.6 x 0.4 m cabinet, 1.8 m tall: every top cell is as high as its neighbours.
        for i in 0..10 {
            for j in 0..7 {
                let mut z = 0.0;
                while z < 1.8 {
                    xy.push((i as f64 * 0.06, 3.0 + j as f64 * 0.06));
                    h.push(z);
                    z += 0.06;
                }
            }
        }
        let all: Vec<u32> = (0..xy.len() as u32).collect();
        assert!(split_by_heads(&all, &xy, &h, 1.3, &SubclusterConfig::default()).is_empty());
    }
}
