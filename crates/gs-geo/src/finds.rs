//! One search map across drones: person sightings (a session's track at a place and time, in
//! the search's ENU frame) merged into finds. A track stays with its find; a new track joins
//! the nearest find within the gate (the same person seen again, or by another drone) unless
//! that find is being seen at the same moment by another track of the same session (two
//! people in one camera are two people). Positions are filtered per find (a constant-position
//! Kalman filter whose process noise is walking speed), so a walker's find follows them.

use nalgebra::Vector3;
use std::collections::{BTreeSet, HashMap};

/// Over this long (seconds) a person's walk is taken as straight: the filter's position
/// variance grows by (walk speed)^2 x dt x this per sighting gap dt.
const WALK_MEMORY_S: f64 = 1.0;

/// Parameters of the merging.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeConfig {
    /// Largest horizontal distance (metres) at which two sightings can be one person: people
    /// 3 m apart must stay two.
    pub max_gate_m: f64,
    /// Gate in standard deviations of the two positions' combined uncertainty (below
    /// `max_gate_m`).
    pub gate_sigmas: f64,
    /// A sighting this uncertain (metres) never merges into another find: it would swallow
    /// its neighbours.
    pub max_merge_sigma_m: f64,
    /// A find not seen for this long (seconds) takes no new tracks.
    pub window_s: f64,
    /// Two tracks of one session seen within this many seconds are two people.
    pub concurrent_s: f64,
    /// How fast (m/s) a person may walk between sightings: the filter's process noise.
    pub walk_speed_mps: f64,
    /// A new track's sightings are held this long (seconds) and joined to a find by their
    /// mean: one sighting is metres off (a GNSS fix), and joined alone it may put a person
    /// standing 3 m from another into that one's find.
    pub hold_s: f64,
    /// Two finds whose filtered positions come this close (metres, and within the gate) are
    /// one person: closer than the gate, since a filtered position still wanders.
    pub max_absorb_m: f64,
}

impl Default for MergeConfig {
    fn default() -> Self {
        Self {
            max_gate_m: 2.0,
            gate_sigmas: 3.0,
            max_merge_sigma_m: 3.0,
            window_s: 300.0,
            concurrent_s: 1.0,
            walk_speed_mps: 1.5,
            hold_s: 0.5,
            max_absorb_m: 1.5,
        }
    }
}

/// One observation of a person.
#[derive(Debug, Clone, PartialEq)]
pub struct Sighting {
    /// The session (one drone's flight).
    pub session_id: String,
    /// The drone.
    pub drone_id: String,
    /// The session's track of the person.
    pub track_id: u64,
    /// The frame.
    pub seq: u64,
    /// When, seconds on a clock shared by all drones (the server's receive time).
    pub t_s: f64,
    /// Where, in the search's ENU frame, metres.
    pub enu: Vector3<f64>,
    /// Horizontal standard deviation of `enu`, metres.
    pub sigma_m: f64,
    /// The detector's confidence.
    pub confidence: f64,
}

/// A person on the search map.
#[derive(Debug, Clone, PartialEq)]
pub struct Find {
    /// Search-wide id.
    pub id: u64,
    /// Filtered position, search ENU, metres.
    pub enu: Vector3<f64>,
    /// Horizontal standard deviation of `enu`, metres: never below the best single
    /// sighting's (sightings of one drone share its alignment error, so averaging them does
    /// not shrink it).
    pub sigma_m: f64,
    /// The best single sighting's standard deviation, metres.
    pub best_sigma_m: f64,
    /// Variance of the filtered position from its sightings' own noise, square metres (not
    /// floored: the filter averages what varies from sighting to sighting, while `sigma_m`
    /// also keeps what they share).
    pub filter_var: f64,
    /// First and last sighting, seconds.
    pub first_s: f64,
    /// Last sighting, seconds.
    pub last_s: f64,
    /// Sightings merged in.
    pub sightings: u64,
    /// The drones that saw it.
    pub drones: BTreeSet<String>,
    /// The (session, track) pairs that are this person, with when each was last seen.
    pub tracks: Vec<(String, u64, f64)>,
    /// Highest confidence of its sightings.
    pub confidence: f64,
    /// The newest sighting (for its image crop).
    pub latest: Sighting,
}

/// What a sighting did to the map.
#[derive(Debug, Clone, PartialEq)]
pub enum FindChange {
    /// A new find.
    New(u64),
    /// An existing find moved or gained a sighting.
    Updated(u64),
    /// Find `from` turned out to be `into` (its tracks now belong there; `from` is gone).
    Merged {
        /// The find that remains.
        into: u64,
        /// The find that was absorbed.
        from: u64,
    },
}

/// The search map's finds and which track belongs to which.
#[derive(Debug, Clone)]
pub struct FindMerger {
    cfg: MergeConfig,
    finds: HashMap<u64, Find>,
    of_track: HashMap<(String, u64), u64>,
    /// New tracks' sightings not yet joined to a find, oldest first.
    held: HashMap<(String, u64), Vec<Sighting>>,
    next_id: u64,
}

fn horizontal(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

impl FindMerger {
    /// An empty map whose first find gets id `first_id` (continue after stored ones).
    pub fn new(cfg: MergeConfig, first_id: u64) -> Self {
        Self {
            cfg,
            finds: HashMap::new(),
            of_track: HashMap::new(),
            held: HashMap::new(),
            next_id: first_id.max(1),
        }
    }

    /// Puts back a find stored earlier (its tracks keep their find); ids continue after it.
    pub fn restore(&mut self, f: Find) {
        for (sess, track, _) in &f.tracks {
            self.of_track.insert((sess.clone(), *track), f.id);
        }
        self.next_id = self.next_id.max(f.id + 1);
        self.finds.insert(f.id, f);
    }

    /// A new track of `session` whose sightings are still held.
    pub fn is_held(&self, session: &str, track: u64) -> bool {
        self.held.contains_key(&(session.to_string(), track))
    }

    /// Every find, by id.
    pub fn finds(&self) -> impl Iterator<Item = &Find> {
        self.finds.values()
    }

    /// One find.
    pub fn get(&self, id: u64) -> Option<&Find> {
        self.finds.get(&id)
    }

    /// Adds a sighting; returns what changed (none while a new track is held, else one or
    /// more changes).
    pub fn add(&mut self, s: Sighting) -> Vec<FindChange> {
        if !s.enu.iter().all(|v| v.is_finite()) || !s.sigma_m.is_finite() {
            return Vec::new();
        }
        let now = s.t_s;
        let key = (s.session_id.clone(), s.track_id);
        let mut changes = Vec::new();
        if self.of_track.contains_key(&key) {
            changes.extend(self.add_known(s));
        } else {
            self.held.entry(key).or_default().push(s);
        }
        // Tracks held long enough (this one, or one no longer seen) are joined now.
        changes.extend(self.flush_due(now));
        changes
    }

    /// Joins every held track whose first sighting is `hold_s` older than `now_s` (call it
    /// now and then: a track seen for less than the hold gets no later sighting to do it).
    pub fn flush_due(&mut self, now_s: f64) -> Vec<FindChange> {
        let due: Vec<(String, u64)> = self
            .held
            .iter()
            .filter(|(_, v)| v.first().is_some_and(|f| now_s - f.t_s >= self.cfg.hold_s))
            .map(|(k, _)| k.clone())
            .collect();
        let mut changes = Vec::new();
        for k in due {
            changes.extend(self.join_held(k));
        }
        changes
    }

    /// Joins a held track to the find nearest its sightings' mean (or a new one), then
    /// adds each of them.
    fn join_held(&mut self, key: (String, u64)) -> Vec<FindChange> {
        let Some(held) = self.held.remove(&key) else {
            return Vec::new();
        };
        let Some(last) = held.last().cloned() else {
            return Vec::new();
        };
        let n = held.len() as f64;
        let mean = Sighting {
            enu: held.iter().map(|h| h.enu).sum::<Vector3<f64>>() / n,
            sigma_m: held.iter().map(|h| h.sigma_m).sum::<f64>() / n,
            ..last
        };
        let mut changes = Vec::new();
        let mut rest = held.into_iter();
        match self.nearest(&mean, None) {
            Some(id) => {
                self.of_track.insert(key, id);
            }
            None => {
                let Some(first) = rest.next() else {
                    return changes;
                };
                changes.push(self.create(key, first));
            }
        }
        for s in rest {
            changes.extend(self.add_known(s));
        }
        changes
    }

    /// Adds a sighting of a track that has its find.
    fn add_known(&mut self, s: Sighting) -> Vec<FindChange> {
        let key = (s.session_id.clone(), s.track_id);
        let Some(id) = self.of_track.get(&key).copied() else {
            return Vec::new();
        };
        self.update(id, s);
        let mut changes = vec![FindChange::Updated(id)];
        // Two finds that a filtered position brought together are one person.
        if let Some(f) = self.finds.get(&id).map(|f| f.latest.clone()) {
            let probe = Sighting {
                enu: self.finds[&id].enu,
                sigma_m: self.finds[&id].sigma_m,
                ..f
            };
            let close = |m: &Self, o: u64| {
                m.finds
                    .get(&o)
                    .is_some_and(|g| horizontal(&g.enu, &probe.enu) <= m.cfg.max_absorb_m)
            };
            if let Some(other) = self.nearest(&probe, Some(id)).filter(|o| close(self, *o)) {
                let (into, from) = (id.min(other), id.max(other));
                self.absorb(into, from);
                changes = vec![FindChange::Merged { into, from }];
            }
        }
        changes
    }

    fn create(&mut self, key: (String, u64), s: Sighting) -> FindChange {
        let id = self.next_id;
        self.next_id += 1;
        self.of_track.insert(key.clone(), id);
        self.finds.insert(
            id,
            Find {
                id,
                enu: s.enu,
                sigma_m: s.sigma_m,
                best_sigma_m: s.sigma_m,
                filter_var: s.sigma_m.powi(2),
                first_s: s.t_s,
                last_s: s.t_s,
                sightings: 1,
                drones: BTreeSet::from([s.drone_id.clone()]),
                tracks: vec![(key.0, key.1, s.t_s)],
                confidence: s.confidence,
                latest: s,
            },
        );
        FindChange::New(id)
    }

    /// The nearest find `s` may join, other than `except`.
    fn nearest(&self, s: &Sighting, except: Option<u64>) -> Option<u64> {
        if s.sigma_m > self.cfg.max_merge_sigma_m {
            return None;
        }
        self.finds
            .values()
            .filter(|f| Some(f.id) != except && f.sigma_m <= self.cfg.max_merge_sigma_m)
            .filter(|f| (s.t_s - f.last_s).abs() <= self.cfg.window_s)
            .filter(|f| {
                // Another track of this session seen at the same moment is another person.
                !f.tracks.iter().any(|(sess, track, t)| {
                    *sess == s.session_id
                        && *track != s.track_id
                        && (s.t_s - t).abs() <= self.cfg.concurrent_s
                })
            })
            .map(|f| (f.id, horizontal(&f.enu, &s.enu), f.sigma_m))
            .filter(|(_, d, sigma)| {
                let gate = self.cfg.gate_sigmas * sigma.hypot(s.sigma_m);
                *d <= gate.min(self.cfg.max_gate_m)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(id, _, _)| id)
    }

    fn update(&mut self, id: u64, s: Sighting) {
        let walk = self.cfg.walk_speed_mps;
        let Some(f) = self.finds.get_mut(&id) else {
            return;
        };
        let dt = (s.t_s - f.last_s).max(0.0);
        // A person may set off at walking speed any moment: over a second they go that far,
        // whether the drones saw them once or thirty times in it.
        let prior = f.filter_var + walk.powi(2) * dt * WALK_MEMORY_S.max(dt);
        let meas = s.sigma_m.powi(2).max(f64::EPSILON);
        let gain = prior / (prior + meas);
        f.enu += (s.enu - f.enu) * gain;
        f.best_sigma_m = f.best_sigma_m.min(s.sigma_m);
        f.filter_var = prior * meas / (prior + meas);
        f.sigma_m = f.filter_var.sqrt().max(f.best_sigma_m);
        f.first_s = f.first_s.min(s.t_s);
        f.last_s = f.last_s.max(s.t_s);
        f.sightings += 1;
        f.drones.insert(s.drone_id.clone());
        f.confidence = f.confidence.max(s.confidence);
        match f
            .tracks
            .iter_mut()
            .find(|(sess, track, _)| *sess == s.session_id && *track == s.track_id)
        {
            Some(t) => t.2 = t.2.max(s.t_s),
            None => f.tracks.push((s.session_id.clone(), s.track_id, s.t_s)),
        }
        if s.t_s >= f.latest.t_s {
            f.latest = s;
        }
    }

    fn absorb(&mut self, into: u64, from: u64) {
        let Some(gone) = self.finds.remove(&from) else {
            return;
        };
        for (sess, track, _) in &gone.tracks {
            self.of_track.insert((sess.clone(), *track), into);
        }
        let Some(f) = self.finds.get_mut(&into) else {
            return;
        };
        let (wa, wb) = (
            1.0 / f.filter_var.max(f64::EPSILON),
            1.0 / gone.filter_var.max(f64::EPSILON),
        );
        f.enu = (f.enu * wa + gone.enu * wb) / (wa + wb);
        f.best_sigma_m = f.best_sigma_m.min(gone.best_sigma_m);
        f.filter_var = 1.0 / (wa + wb);
        f.sigma_m = f.filter_var.sqrt().max(f.best_sigma_m);
        f.first_s = f.first_s.min(gone.first_s);
        f.last_s = f.last_s.max(gone.last_s);
        f.sightings += gone.sightings;
        f.drones.extend(gone.drones);
        f.tracks.extend(gone.tracks);
        f.confidence = f.confidence.max(gone.confidence);
        if gone.latest.t_s > f.latest.t_s {
            f.latest = gone.latest;
        }
    }
}

#[cfg(test)]
mod tests {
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
        // Seen by one camera at once: two people even 1 m apart.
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
}
