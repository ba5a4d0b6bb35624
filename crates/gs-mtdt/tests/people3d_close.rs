//! Issue 13: people standing close are split by their heads, and a person-height object is
//! never served as a person (simulator test scenes, static or slowly arcing camera).

mod support;

use gs_mtdt::people3d::{People3d, People3dConfig};
use gs_sim::{SimConfig, Simulator};
use nalgebra::{Point3, Vector3};
use support::sim3d::{frames_with_exact_people, render_frames};

/// Share of frames that must show exactly the people standing there.
const MIN_EXACT_SHARE: f64 = 0.95;

#[test]
fn two_people_0_30_m_apart_are_two_people() {
    let (good, n) =
        frames_with_exact_people(SimConfig::close_pair(0.30), People3dConfig::default());
    eprintln!("close pair 0.30 m: {good} of {n} frames with exactly two people");
    assert!(good as f64 >= MIN_EXACT_SHARE * n as f64, "{good} of {n}");
}

#[test]
fn a_group_of_three_is_three_people() {
    let (good, n) =
        frames_with_exact_people(SimConfig::group_of_three(), People3dConfig::default());
    eprintln!("group of three: {good} of {n} frames with exactly three people");
    assert!(good as f64 >= MIN_EXACT_SHARE * n as f64, "{good} of {n}");
}

#[test]
fn a_coat_stand_is_never_confirmed_as_a_person() {
    /// A served person this close (horizontally) to the stand is the stand.
    const NEAR_M: f64 = 0.4;
    let sim_cfg = SimConfig::coat_stand_scene();
    // The stand is the scene's first block group: its pole's centre on the floor.
    let stand = sim_cfg
        .room
        .blocks
        .get(1)
        .map(|b| {
            Vector3::new(
                (b.min[0] + b.max[0]) / 2.0,
                (b.min[1] + b.max[1]) / 2.0,
                0.0,
            )
        })
        .expect("stand");
    let sim = Simulator::new(sim_cfg).expect("sim");
    let k = sim.config().intrinsics.clone();
    let mut mtdt = People3d::new(People3dConfig::default()).expect("chain");
    let (mut on_stand, mut person_frames, mut n) = (0, 0, 0);
    render_frames(&sim, sim.len(), |_, f| {
        let depth = f.frame.depth.as_ref().expect("depth");
        let (_, tracks) = mtdt
            .process(depth, Some(&f.frame.color), &k)
            .expect("chain");
        let walker = Vector3::from(f.people[0].head_world);
        for t in tracks.iter().filter(|t| t.confirmed) {
            let w = (f.pose * Point3::from(t.head)).coords;
            let flat = |v: Vector3<f64>| Vector3::new(v.x, v.y, 0.0);
            if (flat(w) - stand).norm() < NEAR_M {
                on_stand += 1;
                eprintln!("frame {n}: track {} served on the stand at {w:?}", t.id.0);
            } else if (w - walker).norm() < 0.5 {
                person_frames += 1;
            }
        }
        n += 1;
    });
    eprintln!("coat stand: {on_stand} served on the stand, walker served in {person_frames} of {n} frames");
    assert_eq!(on_stand, 0);
    // Not vacuous: the walker passing the stand is served.
    assert!(
        person_frames >= n / 2,
        "walker served in {person_frames} of {n}"
    );
}
