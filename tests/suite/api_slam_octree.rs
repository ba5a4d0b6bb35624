//! `map.bt` read back by Debian's octomap-tools (`bt2vrml`, OctoMap's own reader): the tree's
//! node count matches its header, occupied leaves lie on the map's points, most points lie in
//! an occupied leaf, and the cameras sit in no occupied leaf.

use reqwest::StatusCode;
use serde_json::Value;
use std::collections::HashSet;

/// The default leaf edge (gs-slam OctreeConfig), metres.
const LEAF: f64 = 0.05;
/// Slack for a point on a leaf's face, metres (the PLY's 2 cm voxels).
const SLACK: f64 = 0.03;

/// Occupied leaves as bt2vrml writes them: (centre, edge).
fn leaves(wrl: &str) -> Vec<([f64; 3], f64)> {
    let mut out = Vec::new();
    let mut centre = None;
    for l in wrl.lines() {
        if let Some(t) = l.trim().strip_prefix("Transform { translation ") {
            let v: Vec<f64> = t
                .split_whitespace()
                .map(|x| x.parse().expect("number"))
                .collect();
            centre = Some([v[0], v[1], v[2]]);
        } else if let Some(i) = l.find("Box { size ") {
            let edge: f64 = l[i + 11..]
                .split_whitespace()
                .next()
                .expect("size")
                .parse()
                .expect("number");
            out.push((centre.take().expect("a translation first"), edge));
        }
    }
    out
}

fn ply_points(ply: &str) -> Vec<[f64; 3]> {
    let body = &ply[ply.find("end_header\n").expect("end") + 11..];
    body.lines()
        .map(|l| {
            let v: Vec<f64> = l
                .split_whitespace()
                .take(3)
                .map(|x| x.parse().expect("number"))
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

fn cell(p: &[f64; 3]) -> [i64; 3] {
    p.map(|x| (x / LEAF).floor() as i64)
}

fn inside(p: &[f64; 3], (c, edge): &([f64; 3], f64), slack: f64) -> bool {
    (0..3).all(|i| (p[i] - c[i]).abs() <= edge / 2.0 + slack)
}

/// Runs bt2vrml on the tree; None when octomap-tools is not installed.
fn read_back(bt: &[u8]) -> Option<Vec<([f64; 3], f64)>> {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("map.bt");
    std::fs::write(&path, bt).expect("write");
    let out = match std::process::Command::new("bt2vrml").arg(&path).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("note: bt2vrml not runnable ({e}; apt-get install octomap-tools), skipping");
            return None;
        }
    };
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && !err.contains("ERROR"),
        "bt2vrml: {err}"
    );
    let wrl = std::fs::read_to_string(dir.path().join("map.bt.wrl")).expect("wrl");
    Some(leaves(&wrl))
}

/// Checks `map.bt` (default and coarser leaves, bad resolutions) against the PLY and cameras.
pub async fn check_octree(s: &str, ply: &str, kfs: &[Value]) {
    let r = reqwest::get(format!("{s}/map.bt")).await.expect("request");
    assert_eq!(r.status(), StatusCode::OK);
    assert_eq!(r.headers()["content-type"], "application/octet-stream");
    let bt = r.bytes().await.expect("bytes");
    assert!(bt.starts_with(b"# Octomap OcTree binary file\nid OcTree\n"));
    let Some(occupied) = read_back(&bt) else {
        return;
    };
    assert!(!occupied.is_empty(), "no occupied leaf");
    let points = ply_points(ply);
    let cells: HashSet<[i64; 3]> = points.iter().map(cell).collect();
    // An occupied leaf of edge e holds a map point: search the cells it covers.
    let on_points = occupied
        .iter()
        .filter(|(c, e)| {
            let r = (e / 2.0 / LEAF).ceil() as i64 + 1;
            let k = cell(c);
            (-r..=r).any(|dx| {
                (-r..=r)
                    .any(|dy| (-r..=r).any(|dz| cells.contains(&[k[0] + dx, k[1] + dy, k[2] + dz])))
            })
        })
        .count();
    assert!(
        on_points * 100 >= occupied.len() * 95,
        "{on_points} of {} leaves on points",
        occupied.len()
    );
    let by_cell: HashSet<[i64; 3]> = occupied
        .iter()
        .filter(|(_, e)| *e <= LEAF * 1.01)
        .map(|(c, _)| cell(c))
        .collect();
    let big: Vec<&([f64; 3], f64)> = occupied.iter().filter(|(_, e)| *e > LEAF * 1.01).collect();
    let covered = points
        .iter()
        .filter(|p| {
            let k = cell(p);
            (-1..=1).any(|dx| {
                (-1..=1).any(|dy| {
                    (-1..=1).any(|dz| by_cell.contains(&[k[0] + dx, k[1] + dy, k[2] + dz]))
                })
            }) || big.iter().any(|l| inside(p, l, SLACK))
        })
        .count();
    assert!(
        covered * 100 >= points.len() * 70,
        "{covered} of {} points in occupied leaves",
        points.len()
    );
    for k in kfs {
        let p = [0, 1, 2].map(|i| k["pose"][i].as_f64().expect("position"));
        assert!(
            !occupied.iter().any(|l| inside(&p, l, 0.0)),
            "camera of {k} in an occupied leaf"
        );
    }

    let coarse = reqwest::get(format!("{s}/map.bt?resolution=0.2"))
        .await
        .expect("request");
    assert_eq!(coarse.status(), StatusCode::OK);
    let coarse = coarse.bytes().await.expect("bytes");
    assert!(String::from_utf8_lossy(&coarse[..80.min(coarse.len())]).contains("\nres 0.2\n"));
    let fewer = read_back(&coarse).expect("bt2vrml ran before");
    assert!(
        !fewer.is_empty() && fewer.len() < occupied.len(),
        "{} vs {}",
        fewer.len(),
        occupied.len()
    );
    for bad in ["resolution=0", "resolution=2", "resolution=x", "res=0.1"] {
        let r = reqwest::get(format!("{s}/map.bt?{bad}"))
            .await
            .expect("request");
        assert_eq!(r.status(), StatusCode::BAD_REQUEST, "{bad}");
    }
}
