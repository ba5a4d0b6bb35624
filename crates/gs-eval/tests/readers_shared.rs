//! Readers on the real files in ../shared/data (skipped with a note when absent).

mod common;

use gs_eval::readers::{read_mot, read_rgbd_folder, read_tum};

#[test]
fn reads_the_cabinet_keyframe_layout() {
    let Some(dir) = common::shared_data("tum-fr3-cabinet-keyframes") else {
        return;
    };
    let seq = read_rgbd_folder(&dir).expect("keyframe layout");
    assert_eq!(seq.frames.len(), 58);
    assert_eq!(seq.depth_scale, 5000.0);
    let first = &seq.frames[0];
    assert!((first.timestamp - 1341841278.8427).abs() < 1e-3);
    assert!(first.rgb.ends_with("raw_imgs/0000_rgb_raw.jpg"));
    assert!(seq.frames[57]
        .depth
        .ends_with("depth_imgs/0057_depth_raw.png"));
    // Consecutive keyframes are 0.009-0.227 m apart (data README).
    for w in seq.frames.windows(2) {
        let (a, b) = (w[0].gt_pose.expect("pose"), w[1].gt_pose.expect("pose"));
        let d = (a.translation.vector - b.translation.vector).norm();
        assert!((0.005..0.25).contains(&d), "step {d}");
    }
}

#[test]
fn reads_pets09_and_the_tum_trajectories() {
    if let Some(dir) = common::shared_data("pets09-s2l1") {
        let gt = read_mot(&dir.join("gt/gt.txt")).expect("gt");
        assert_eq!(gt.len(), 4650);
        assert_eq!(gt.iter().filter(|r| r.confidence == 0.0).count(), 174);
        let det = read_mot(&dir.join("det/det.txt")).expect("det");
        assert_eq!(det.len(), 4359);
        assert!(det.iter().all(|r| r.id == -1));
    }
    if let Some(dir) = common::shared_data("evo-reference") {
        assert_eq!(
            read_tum(&dir.join("freiburg1_xyz-groundtruth.txt"))
                .expect("gt")
                .len(),
            3000
        );
        assert_eq!(
            read_tum(&dir.join("freiburg1_xyz-rgbdslam.txt"))
                .expect("est")
                .len(),
            788
        );
    }
}
