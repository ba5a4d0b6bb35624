//! Tests of the search map's merging.

use super::*;

/// Sightings join finds at once (no hold), as the first tests expect.
fn at_once() -> MergeConfig {
    MergeConfig {
        hold_s: 0.0,
        ..MergeConfig::default()
    }
}

fn sighting(session: &str, track: u64, t: f64, x: f64, y: f64, sigma: f64) -> Sighting {
    Sighting {
        session_id: session.into(),
        drone_id: format!("drone-{session}"),
        track_id: track,
        seq: (t * 10.0) as u64,
        t_s: t,
        enu: Vector3::new(x, y, 0.0),
        sigma_m: sigma,
        confidence: 0.9,
    }
}

#[test]
fn two_drones_seeing_one_person_make_one_find_with_both_drones() {
    let mut m = FindMerger::new(at_once(), 1);
    assert_eq!(
        m.add(sighting("a", 1, 0.0, 10.0, 5.0, 0.5)),
        vec![FindChange::New(1)]
    );
    assert_eq!(
        m.add(sighting("b", 7, 2.0, 10.6, 5.3, 0.5)),
        vec![FindChange::Updated(1)]
    );
    let f = m.get(1).expect("find");
    assert_eq!(f.drones.len(), 2);
    assert_eq!(f.sightings, 2);
    assert!(
        (f.sigma_m - 0.5).abs() < 1e-9,
        "no better than its best sighting"
    );
}

#[test]
fn two_people_three_metres_apart_stay_two_even_when_uncertain() {
    let mut m = FindMerger::new(at_once(), 1);
    m.add(sighting("a", 1, 0.0, 0.0, 0.0, 1.0));
    assert_eq!(
        m.add(sighting("b", 2, 0.5, 3.0, 0.0, 1.0)),
        vec![FindChange::New(2)]
    );
    // Seen by one camera in one frame: two people even 1 m apart.
    m.add(sighting("a", 1, 0.2, 0.0, 0.0, 1.0));
    m.add(sighting("a", 3, 0.2, 0.8, 0.0, 0.3));
    assert_eq!(m.finds().count(), 3);
    // Far too uncertain to merge with anyone.
    assert_eq!(
        m.add(sighting("c", 1, 1.0, 0.2, 0.0, 9.0)),
        vec![FindChange::New(4)]
    );
}

#[test]
fn a_walker_is_followed_and_finds_that_meet_are_merged() {
    let mut m = FindMerger::new(at_once(), 1);
    for i in 0..20 {
        m.add(sighting("a", 1, i as f64, i as f64, 0.0, 0.5));
    }
    let f = m.get(1).expect("find");
    assert!(
        (f.enu.x - 19.0).abs() < 1.0,
        "follows the walker: {}",
        f.enu.x
    );
    // Another drone's track starts 2.5 m away (a new find), then converges onto it.
    m.add(sighting("b", 4, 20.0, 21.5, 0.0, 0.3));
    assert_eq!(m.finds().count(), 2);
    let changes = m.add(sighting("b", 4, 21.0, 19.5, 0.0, 0.3));
    assert_eq!(changes, vec![FindChange::Merged { into: 1, from: 2 }]);
    assert_eq!(m.get(1).map(|f| f.drones.len()), Some(2));
    assert_eq!(
        m.add(sighting("b", 4, 22.0, 19.6, 0.0, 0.3)),
        vec![FindChange::Updated(1)]
    );
}

/// A deterministic stand-in for GNSS noise: a fixed pseudo-random sequence in [-1, 1].
fn wobble(i: usize) -> f64 {
    ((i as f64 * 12.9898).sin() * 43_758.545_3).fract() * 2.0 - 1.0
}

/// Two people 3 m apart seen by two drones at 30 fps, every sighting off by up to 2 m
/// (GNSS), each drone's tracks starting at its own time: how many finds hold both.
fn merged_pairs(cfg: &MergeConfig) -> usize {
    let mut merged = 0;
    for trial in 0..40 {
        let mut m = FindMerger::new(cfg.clone(), 1);
        let mut k = trial * 1000;
        for i in 0..90 {
            let t = i as f64 / 30.0;
            for (sess, start) in [("a", 0), ("b", 10 + trial % 30)] {
                if i < start {
                    continue;
                }
                for (track, x) in [(1, 0.0), (2, 3.0)] {
                    k += 2;
                    let (dx, dy) = (2.0 * wobble(k), 2.0 * wobble(k + 1));
                    m.add(sighting(sess, track, t, x + dx, dy, 1.6));
                }
            }
        }
        merged += usize::from(m.finds().any(|f| {
            let tracks: BTreeSet<u64> = f.tracks.iter().map(|t| t.1).collect();
            tracks.len() > 1
        }));
    }
    merged
}

#[test]
fn noisy_sightings_of_two_people_three_metres_apart_never_make_one_find() {
    assert_eq!(merged_pairs(&MergeConfig::default()), 0);
    // Joining a track by its first sighting and merging finds at the gate does merge them.
    let eager = MergeConfig {
        hold_s: 0.0,
        max_absorb_m: 2.0,
        ..MergeConfig::default()
    };
    assert!(merged_pairs(&eager) > 0);
    // A held track is still one find per person, with both drones.
    let mut m = FindMerger::new(MergeConfig::default(), 1);
    for i in 0..60 {
        let t = i as f64 / 30.0;
        m.add(sighting("a", 1, t, 10.0 + wobble(i), 5.0, 1.5));
        m.add(sighting("b", 9, t, 10.5 + wobble(i + 100), 5.2, 1.5));
    }
    assert_eq!(m.finds().count(), 1);
    assert_eq!(m.finds().next().map(|f| f.drones.len()), Some(2));
}

/// The find holding `track` of `session`.
fn find_of<'a>(m: &'a FindMerger, session: &str, track: u64) -> Option<&'a Find> {
    m.finds()
        .find(|f| f.tracks.iter().any(|t| t.0 == session && t.1 == track))
}

#[test]
fn a_walker_that_joined_a_person_out_of_view_leaves_when_the_camera_sees_both() {
    let mut m = FindMerger::new(MergeConfig::default(), 1);
    let lying = (0.0, 2.0);
    let walker = |t: f64| (1.2 * (t - 6.0), 0.5);
    let mut k = 0;
    let mut noisy = |x: f64, y: f64| {
        k += 2;
        (x + 0.3 * wobble(k), y + 0.3 * wobble(k + 1))
    };
    for i in 0..360 {
        let t = i as f64 / 30.0;
        // Drone a sees the lying person, loses them from view for 5 s, then sees them again.
        if !(3.0..8.0).contains(&t) {
            let (x, y) = noisy(lying.0, lying.1);
            m.add(sighting("a", 1, t, x, y, 1.5));
        }
        // A walker comes into its view 1.5 m from them at t = 6 and walks off.
        if t >= 6.0 {
            let (x, y) = walker(t);
            let (x, y) = noisy(x, y);
            m.add(sighting("a", 2, t, x, y, 1.5));
        }
        // Drone b sees the lying person all along.
        let (x, y) = noisy(lying.0, lying.1);
        m.add(sighting("b", 7, t, x, y, 1.5));
    }
    let person = find_of(&m, "a", 1).expect("the lying person's find");
    let other = find_of(&m, "a", 2).expect("the walker's find");
    assert_ne!(person.id, other.id, "two people, two finds");
    assert!(
        find_of(&m, "b", 7).is_some_and(|f| f.id == person.id),
        "drone b's track stays with the lying person"
    );
    let off = |f: &Find, (x, y): (f64, f64)| (f.enu.x - x).hypot(f.enu.y - y);
    assert!(off(person, lying) < 0.5, "{:?}", person.enu);
    assert!(off(other, walker(11.97)) < 1.0, "{:?}", other.enu);
    assert_eq!(other.drones, BTreeSet::from(["drone-a".to_string()]));
}

#[test]
fn finds_one_camera_saw_apart_never_merge_through_another_drone() {
    let mut m = FindMerger::new(at_once(), 1);
    // Drone a sees two people 2.5 m apart at once; drone b sees the first of them.
    m.add(sighting("a", 1, 0.0, 0.0, 0.0, 0.3));
    m.add(sighting("a", 2, 0.0, 2.5, 0.0, 0.3));
    m.add(sighting("b", 5, 0.1, 0.1, 0.0, 0.3));
    assert_eq!(m.finds().count(), 2);
    // Drone b's sightings drift onto the second person's find (a bad GNSS minute): its find
    // comes within the merge distance of the other, but drone a saw them apart.
    for i in 0..30 {
        let t = 0.2 + i as f64 * 0.03;
        m.add(sighting("b", 5, t, 2.4, 0.0, 0.3));
    }
    assert_eq!(m.finds().count(), 2, "drone a saw two people");
}

#[test]
fn a_track_restarted_after_a_miss_joins_its_predecessors_find() {
    let mut m = FindMerger::new(MergeConfig::default(), 1);
    // Drone a's track 1 loses the person at t = 2 s; its tracker starts track 2 on them two
    // frames later (a 2D tracker confirming a track anew).
    for (track, frames) in [(1, 0..60), (2, 61..120)] {
        for i in frames {
            let x = 4.0 + 0.2 * wobble(i);
            m.add(sighting("a", track, i as f64 / 30.0, x, 1.0, 1.5));
        }
    }
    assert_eq!(m.finds().count(), 1, "one person");
    assert_eq!(m.finds().next().map(|f| f.tracks.len()), Some(2));
    // A third track overlapping track 2 in time is someone else, even on the same spot.
    for i in 100..130 {
        m.add(sighting("a", 3, i as f64 / 30.0, 4.5, 1.0, 1.5));
    }
    assert_eq!(m.finds().count(), 2, "two people in one frame");
}

/// Drone a sees three people (two of them 3 m apart) for two seconds; from the second second
/// drone b sees them too, all 2.2 m east of where they are (its GNSS error). Which of a's
/// tracks ends up in one find with each of b's.
fn joined_with_a_common_offset(cfg: MergeConfig) -> Vec<(u64, u64)> {
    let people = [(0.0, 0.0), (3.0, 0.0), (-4.0, 6.0)];
    let mut m = FindMerger::new(cfg, 1);
    for i in 0..60 {
        let t = i as f64 / 30.0;
        for (k, (x, y)) in people.iter().enumerate() {
            m.add(sighting("a", k as u64 + 1, t, *x, *y, 1.6));
            if t >= 1.0 {
                m.add(sighting("b", k as u64 + 11, t, x + 2.2, *y, 1.6));
            }
        }
    }
    m.flush_due(10.0);
    (1..=3)
        .filter_map(|a| {
            let f = find_of(&m, "a", a)?;
            let b = f.tracks.iter().find(|t| t.0 == "b")?.1;
            Some((a, b))
        })
        .collect()
}

#[test]
fn a_drone_whose_fixes_are_off_joins_each_person_to_their_own_find() {
    let shifted = MergeConfig {
        join_by_shift: true,
        ..MergeConfig::default()
    };
    assert_eq!(
        joined_with_a_common_offset(shifted),
        vec![(1, 11), (2, 12), (3, 13)]
    );
    // Joined where its sightings lie (the default), b's view of the western of the two lands
    // on the eastern one's find.
    let unshifted = joined_with_a_common_offset(MergeConfig::default());
    assert!(unshifted.contains(&(2, 11)), "{unshifted:?}");
}

#[test]
fn a_drone_whose_stream_lags_joins_a_walker_where_they_were_and_does_not_drag_them_back() {
    // A walker going east at 1.2 m/s for 20 s; drone A's sightings come as they are taken,
    // drone B's (the same walker) 8 s late, dated by their frames.
    let walker = |t: f64| 1.2 * t;
    let lag = 8.0;
    let mut m = FindMerger::new(MergeConfig::default(), 1);
    for i in 0..=600 {
        let t = i as f64 / 30.0;
        m.add(sighting(
            "a",
            1,
            t,
            walker(t) + 0.3 * wobble(i),
            0.3 * wobble(i + 7),
            1.5,
        ));
        let tb = t - lag;
        if tb >= 0.0 {
            let j = i + 1000;
            m.add(sighting(
                "b",
                4,
                tb,
                walker(tb) + 0.3 * wobble(j),
                0.3 * wobble(j + 7),
                1.5,
            ));
        }
    }
    m.flush_due(30.0);
    let finds: Vec<&Find> = m.finds().collect();
    assert_eq!(finds.len(), 1, "{finds:#?}");
    assert_eq!(finds[0].drones.len(), 2);
    // Where the walker is now, not where drone B last saw them 8 s (9.6 m) back.
    let dx = finds[0].enu.x - walker(20.0);
    assert!(dx.abs() < 1.0, "the find is {dx} m from the walker");
}

#[test]
fn two_drones_tracks_joined_across_a_pair_at_start_up_part_once_seen_apart_long_enough() {
    // Two people 3 m apart. Drone B's first half second is 3 m west (its GNSS filter has one
    // fix), so its track of the eastern person joins the western one's find; then B is right.
    let people = [(1, 0.0), (2, 3.0)];
    let run = |cfg: MergeConfig| {
        let mut m = FindMerger::new(cfg, 1);
        for i in 0..(20 * 30) {
            let t = i as f64 / 30.0;
            for (track, x) in people {
                m.add(sighting(
                    "a",
                    track,
                    t,
                    x + 0.4 * wobble(4 * i + track as usize),
                    0.0,
                    1.5,
                ));
            }
            if i >= 15 {
                let off = if t < 1.0 { -3.0 } else { 0.0 };
                for (track, x) in people {
                    let w = 0.4 * wobble(4 * i + 2 + track as usize);
                    m.add(sighting("b", 10 + track, t, x + off + w, 0.0, 1.5));
                }
            }
        }
        m.flush_due(30.0);
        let mut joined: Vec<Vec<(String, u64)>> = m
            .finds()
            .map(|f| {
                let mut v: Vec<(String, u64)> =
                    f.tracks.iter().map(|t| (t.0.clone(), t.1)).collect();
                v.sort();
                v
            })
            .collect();
        joined.sort();
        joined
    };
    let both = |a: u64, b: u64| vec![("a".to_string(), a), ("b".to_string(), b)];
    let parted = run(MergeConfig::default());
    assert!(parted.contains(&both(1, 11)), "{parted:?}");
    assert!(parted.contains(&both(2, 12)), "{parted:?}");
    // Without the rule B's eastern track stays with the western person.
    let stuck = run(MergeConfig {
        disagree_m: f64::INFINITY,
        ..MergeConfig::default()
    });
    assert!(
        stuck
            .iter()
            .any(|f| f.contains(&("a".to_string(), 1)) && f.contains(&("b".to_string(), 12))),
        "{stuck:?}"
    );
}

#[test]
fn a_glimpse_of_one_drone_is_tentative_until_seen_often_or_by_a_second_drone() {
    let cfg = at_once();
    let mut m = FindMerger::new(cfg.clone(), 1);
    let n = cfg.confirm_sightings;
    for i in 0..n - 1 {
        m.add(sighting("a", 1, i as f64 * 0.1, 4.0, 4.0, 0.5));
    }
    let f = m.get(1).expect("find");
    assert_eq!(f.sightings, n - 1);
    assert!(!f.confirmed(&cfg), "one drone, {} sightings", n - 1);
    m.add(sighting("a", 1, 1.0, 4.0, 4.0, 0.5));
    assert!(m.get(1).expect("find").confirmed(&cfg));
    // One sighting of a second drone confirms a glimpse.
    m.add(sighting("a", 2, 2.0, -6.0, 0.0, 0.5));
    let two = m.get(2).expect("second find");
    assert!(!two.confirmed(&cfg));
    m.add(sighting("b", 9, 2.1, -6.2, 0.1, 0.5));
    let two = m.get(2).expect("second find");
    assert_eq!(two.drones.len(), 2);
    assert!(two.confirmed(&cfg));
}
