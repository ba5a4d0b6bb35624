//! One search map across drones: person sightings (a session's track at a place and time, in
//! the search's ENU frame) merged into finds. A track stays with its find; a new track joins
//! the nearest find within the gate (the same person seen again, or by another drone) unless
//! that find is being seen at the same moment by another track of the same session (two
//! people in one camera are two people), or that track goes on lying metres from another
//! drone's track of it (a start-up offset joined two people). Positions are filtered per find (a
//! constant-position Kalman filter whose process noise is walking speed), so a walker's find
//! follows them; a sighting that comes late (another drone's stream lags) is weighed by how far
//! the person may have walked since and compared with where its find was then.

use crate::disagree::Disagreements;
use crate::shift::{drone_shift, ShiftRule};
use crate::trail::Trail;
use nalgebra::{Vector2, Vector3};
use std::collections::{BTreeSet, HashMap};

/// Over this long (seconds) a person's walk is taken as straight: the filter's position
/// variance grows by (walk speed)^2 x dt x this per sighting gap dt.
const WALK_MEMORY_S: f64 = 1.0;

/// Parameters of the merging (deserialisable, absent fields default, so a bench can try one
/// rule changed).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    /// Two tracks of one session whose spans (first to last sighting) overlap, or come
    /// within this many seconds of it, are two people; one that starts after the other's last
    /// sighting may be the same person found again (a 2D track restarted after a miss).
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
    /// Join a new track where its sightings lie once shifted by its drone's current offset
    /// from the map, voted for by everyone that drone sees at the moment (crate::shift).
    pub join_by_shift: bool,
    /// The largest offset a drone may have from the map, metres (two receivers' errors).
    pub shift_max_m: f64,
    /// A drone's sighting lies on a find when within this of it once shifted, metres.
    pub shift_inlier_m: f64,
    /// A drone sees now what it saw within this long, seconds (one GNSS error holds ~1 s).
    pub shift_age_s: f64,
    /// How far back a find's past positions are kept, seconds: a drone whose stream lags
    /// (a slow link, a replay) is compared with where the people were when it saw them.
    pub trail_s: f64,
    /// A find's past positions are kept at least this far apart, seconds.
    pub trail_step_s: f64,
    /// A find has walked on from a past position once this far from it, metres (closer, its
    /// filtered position now is the better estimate of where it was).
    pub walked_on_m: f64,
    /// Two drones' sightings within this long of each other were taken at once, seconds.
    pub together_s: f64,
    /// Two drones' tracks of one find seen at once for this long (seconds) are compared...
    pub disagree_after_s: f64,
    /// ...and are two people if on average farther apart than this, metres (beyond the gate:
    /// what a start-up offset joined, not what a drone's error swings).
    pub disagree_m: f64,
    /// A find one drone saw fewer times than this is tentative (a glimpse: a person-height
    /// crate a few frames long, or the first frames of a person); two drones, or this many
    /// sightings, confirm it.
    pub confirm_sightings: u64,
}

impl Default for MergeConfig {
    fn default() -> Self {
        Self {
            max_gate_m: 2.0,
            gate_sigmas: 3.0,
            max_merge_sigma_m: 3.0,
            window_s: 300.0,
            concurrent_s: 0.0,
            walk_speed_mps: 1.5,
            hold_s: 0.5,
            max_absorb_m: 1.5,
            // Tried, off: on the development flights two drones' first tracks of a pair 3 m
            // apart still cross-joined (docs/BENCHMARKS.md, session 25).
            join_by_shift: false,
            shift_max_m: 4.0,
            shift_inlier_m: 1.0,
            shift_age_s: 0.5,
            trail_s: 30.0,
            trail_step_s: 0.2,
            walked_on_m: 2.0,
            together_s: 0.1,
            disagree_after_s: 10.0,
            disagree_m: 2.5,
            confirm_sightings: 10,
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
    /// When, seconds on a clock shared by all drones (its frame's time on the server's clock).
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

impl Find {
    /// Seen often enough, or by two drones, to be more than a glimpse (`confirm_sightings`).
    pub fn confirmed(&self, cfg: &MergeConfig) -> bool {
        confirmed(self.sightings, self.drones.len(), cfg)
    }
}

/// Whether a find of `sightings` by `drones` drones is confirmed under `cfg`.
pub fn confirmed(sightings: u64, drones: usize, cfg: &MergeConfig) -> bool {
    sightings >= cfg.confirm_sightings || drones >= 2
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
    /// Each session's drone (a find's drones are those of its tracks).
    drone_of: HashMap<String, String>,
    /// When each track was first seen (tracks of finds restored after a restart are not).
    started: HashMap<(String, u64), f64>,
    /// Where and when each track was last seen (uncorrected), for its drone's offset.
    last_seen: HashMap<(String, u64), (f64, Vector2<f64>)>,
    /// Each find's filtered position over the last `trail_s`, oldest first (time, position).
    trails: HashMap<u64, Trail>,
    /// Each track's sightings over the last `trail_s` (to compare two drones' at one moment).
    track_trails: HashMap<(String, u64), Trail>,
    /// How far apart two drones' tracks of one find were seen.
    disagreements: Disagreements,
    /// The finds each track was found not to be (it does not join them again).
    vetoed: HashMap<(String, u64), BTreeSet<u64>>,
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
            drone_of: HashMap::new(),
            started: HashMap::new(),
            last_seen: HashMap::new(),
            trails: HashMap::new(),
            track_trails: HashMap::new(),
            disagreements: Disagreements::default(),
            vetoed: HashMap::new(),
            next_id: first_id.max(1),
        }
    }

    /// Puts back a find stored earlier (its tracks keep their find); ids continue after it.
    pub fn restore(&mut self, f: Find) {
        for (sess, track, _) in &f.tracks {
            self.of_track.insert((sess.clone(), *track), f.id);
        }
        self.next_id = self.next_id.max(f.id + 1);
        self.trails.insert(f.id, Trail::starting(f.last_s, f.enu));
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

    /// The merging rules it runs with.
    pub fn config(&self) -> &MergeConfig {
        &self.cfg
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
        let own = s.session_id.clone();
        let key = (s.session_id.clone(), s.track_id);
        self.drone_of
            .entry(s.session_id.clone())
            .or_insert_with(|| s.drone_id.clone());
        let start = self.started.entry(key.clone()).or_insert(s.t_s);
        *start = start.min(s.t_s);
        self.seen(&s);
        let mut changes = Vec::new();
        if self.of_track.contains_key(&key) {
            changes.extend(self.add_known(s));
        } else {
            self.held.entry(key).or_default().push(s);
        }
        // This session's tracks held long enough (this one, or one no longer seen) are joined
        // now; another drone's clock may lag this one's (a replay streams faster), so its
        // held tracks wait for its own time.
        changes.extend(self.join_due(|sess| if sess == own { now } else { f64::NEG_INFINITY }));
        changes
    }

    /// Joins every held track whose first sighting is `hold_s` older than `now_s` (call it
    /// now and then: a track seen for less than the hold gets no later sighting to do it).
    pub fn flush_due(&mut self, now_s: f64) -> Vec<FindChange> {
        self.flush_due_by(|_| now_s)
    }

    /// Joins every held track whose first sighting is `hold_s` older than its session's
    /// present, `now_of(session)` (drones' clocks may run apart: a replay runs ahead), and
    /// forgets what was kept of tracks no longer seen.
    pub fn flush_due_by(&mut self, now_of: impl Fn(&str) -> f64) -> Vec<FindChange> {
        let changes = self.join_due(&now_of);
        let keep = self.cfg.shift_age_s;
        self.last_seen.retain(|k, (t, _)| now_of(&k.0) - *t <= keep);
        let keep = self.cfg.trail_s;
        self.track_trails
            .retain(|k, t| t.newest_s().is_some_and(|n| now_of(&k.0) - n <= keep));
        let live = &self.track_trails;
        self.disagreements.retain_live(|k| live.contains_key(k));
        changes
    }

    /// Joins every held track whose first sighting is `hold_s` older than `now_of(session)`.
    fn join_due(&mut self, now_of: impl Fn(&str) -> f64) -> Vec<FindChange> {
        let hold = self.cfg.hold_s;
        let mut due: Vec<(String, u64)> = self
            .held
            .iter()
            .filter(|(k, v)| v.first().is_some_and(|f| now_of(&k.0) - f.t_s >= hold))
            .map(|(k, _)| k.clone())
            .collect();
        // One session's tracks after another's (not the map's hash order): when two drones'
        // first tracks fall due together, the second drone's offset is then voted for against
        // all of the first one's finds, not the one or two made so far.
        due.sort();
        let mut changes = Vec::new();
        for k in due {
            changes.extend(self.join_held(k));
        }
        changes
    }

    /// The offset of `key`'s drone from the map at `t_s`, voted for by where its tracks seen
    /// then (and `at`, the held track's mean) lie against the finds; zero when it cannot tell.
    fn shift_of(&self, key: &(String, u64), at: Vector2<f64>, t_s: f64) -> Vector2<f64> {
        if !self.cfg.join_by_shift {
            return Vector2::zeros();
        }
        let age = self.cfg.shift_age_s;
        let seen: Vec<Vector2<f64>> = self
            .last_seen
            .iter()
            .filter(|(k, (t, _))| k.0 == key.0 && k.1 != key.1 && (t_s - t).abs() <= age)
            .map(|(_, (_, p))| *p)
            .chain(std::iter::once(at))
            .collect();
        // Only finds a shift within the bound can lay a sighting on: the vote's cost then
        // grows with the people around the drone, not with the whole search's finds.
        let reach = self.cfg.shift_max_m + self.cfg.shift_inlier_m;
        let finds: Vec<Vector2<f64>> = self
            .finds
            .values()
            .filter(|f| (t_s - f.last_s).abs() <= self.cfg.window_s)
            .map(|f| f.enu.xy())
            .filter(|f| seen.iter().any(|p| (f - p).norm() <= reach))
            .collect();
        let rule = ShiftRule {
            max_m: self.cfg.shift_max_m,
            inlier_m: self.cfg.shift_inlier_m,
        };
        drone_shift(&seen, &finds, &rule).unwrap_or_else(Vector2::zeros)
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
        // Where its drone's offset from the map puts it.
        let d = self.shift_of(&key, mean.enu.xy(), mean.t_s);
        let probe = Sighting {
            enu: mean.enu + Vector3::new(d.x, d.y, 0.0),
            ..mean
        };
        let mut changes = Vec::new();
        let mut rest = held.into_iter();
        match self.nearest(&probe, None) {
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
        // One camera seeing two of a find's tracks at once sees two people: the track that
        // joined the find later was someone else (a walker passing a person out of view,
        // with a GNSS fix's error on top), and leaves it to be joined afresh.
        let other = self
            .finds
            .get(&id)
            .and_then(|f| self.concurrent_track(f, &s));
        if let Some(other) = other {
            let later_is_mine = self.joined_later(id, &key, &other);
            if later_is_mine {
                self.detach(id, &key);
                self.held.entry(key).or_default().push(s);
                return vec![FindChange::Updated(id)];
            }
            self.detach(id, &other);
        }
        // Two drones' tracks that go on disagreeing by more than a drone's error are two
        // people: the one that joined later leaves, and does not join that find again.
        if let Some(other) = self.disagreeing_track(id, &s) {
            let later_is_mine = self.joined_later(id, &key, &other);
            let leaving = if later_is_mine { key.clone() } else { other };
            self.vetoed.entry(leaving.clone()).or_default().insert(id);
            self.disagreements.forget(&leaving);
            self.detach(id, &leaving);
            if later_is_mine {
                self.held.entry(key).or_default().push(s);
                return vec![FindChange::Updated(id)];
            }
        }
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
                let (Some(a), Some(b)) = (m.finds.get(&id), m.finds.get(&o)) else {
                    return false;
                };
                // Where both were when the one seen longer ago was last seen.
                let t = a.last_s.min(b.last_s);
                horizontal(&m.at_time(a, t), &m.at_time(b, t)) <= m.cfg.max_absorb_m
            };
            if let Some(other) = self
                .nearest(&probe, Some(id))
                .filter(|o| close(self, *o) && !self.seen_apart(id, *o))
            {
                let (into, from) = (id.min(other), id.max(other));
                self.absorb(into, from);
                changes = vec![FindChange::Merged { into, from }];
            }
        }
        changes
    }

    /// Whether track `a` joined find `id` after track `b`.
    fn joined_later(&self, id: u64, a: &(String, u64), b: &(String, u64)) -> bool {
        self.finds.get(&id).is_some_and(|f| {
            let at = |k: &(String, u64)| f.tracks.iter().position(|t| t.0 == k.0 && t.1 == k.1);
            at(a) > at(b)
        })
    }

    /// Where and when `s`'s track was seen.
    fn seen(&mut self, s: &Sighting) {
        let key = (s.session_id.clone(), s.track_id);
        let (keep, step) = (self.cfg.trail_s, self.cfg.together_s);
        let trail = self.track_trails.entry(key.clone()).or_default();
        if trail.newest_s().is_none_or(|t| s.t_s >= t) {
            trail.record(s.t_s, s.enu, keep, step);
        }
        // Only the offset vote reads where tracks were last seen.
        if self.cfg.join_by_shift {
            let seen = self.last_seen.entry(key).or_insert((s.t_s, s.enu.xy()));
            if s.t_s >= seen.0 {
                *seen = (s.t_s, s.enu.xy());
            }
        }
    }

    /// Another drone's track in find `id` that, seen at the same moments as `s`'s track for
    /// `disagree_after_s`, lay on average farther than `disagree_m` from it.
    fn disagreeing_track(&mut self, id: u64, s: &Sighting) -> Option<(String, u64)> {
        let key = (s.session_id.clone(), s.track_id);
        let f = self.finds.get(&id)?;
        let mut out = None;
        for (sess, track, _) in f.tracks.iter().filter(|t| t.0 != s.session_id) {
            let other = (sess.clone(), *track);
            // Where the other drone saw it at this moment (its stream may lag or lead).
            let Some(at) = self
                .track_trails
                .get(&other)
                .and_then(|t| t.near(s.t_s, self.cfg.together_s))
            else {
                continue;
            };
            let (apart, span) = self
                .disagreements
                .record(&key, s.enu.xy(), &other, at.xy(), s.t_s);
            if span >= self.cfg.disagree_after_s && apart > self.cfg.disagree_m {
                out = Some(other);
            }
        }
        out
    }

    /// Another track of `s`'s session in find `f` seen at the same time as `s`'s track.
    fn concurrent_track(&self, f: &Find, s: &Sighting) -> Option<(String, u64)> {
        f.tracks.iter().find_map(|(sess, track, t)| {
            (*sess == s.session_id && self.at_once(sess, (s.track_id, s.t_s), (*track, *t)))
                .then(|| (sess.clone(), *track))
        })
    }

    /// Whether two tracks of `session`, each given with when it was last seen, were seen at
    /// the same time: their spans from first to last sighting overlap (within
    /// `concurrent_s`). A track whose start is unknown (restored) spans its last sighting.
    fn at_once(&self, session: &str, a: (u64, f64), b: (u64, f64)) -> bool {
        if a.0 == b.0 {
            return false;
        }
        let start = |(track, last): (u64, f64)| {
            self.started
                .get(&(session.to_string(), track))
                .copied()
                .unwrap_or(last)
        };
        let tol = self.cfg.concurrent_s;
        start(a) <= b.1 + tol && start(b) <= a.1 + tol
    }

    /// Whether one camera saw a track of find `a` and another of find `b` at about the same
    /// time: then they are two people, however close their positions came.
    fn seen_apart(&self, a: u64, b: u64) -> bool {
        let (Some(fa), Some(fb)) = (self.finds.get(&a), self.finds.get(&b)) else {
            return false;
        };
        fa.tracks.iter().any(|(sa, ta, at)| {
            fb.tracks
                .iter()
                .any(|(sb, tb, bt)| sa == sb && self.at_once(sa, (*ta, *at), (*tb, *bt)))
        })
    }

    /// Takes a track out of find `id` (it was someone else); the find keeps the position its
    /// sightings gave it, which its own tracks' next sightings correct.
    fn detach(&mut self, id: u64, key: &(String, u64)) {
        self.of_track.remove(key);
        let Some(f) = self.finds.get_mut(&id) else {
            return;
        };
        f.tracks.retain(|(s, t, _)| !(*s == key.0 && *t == key.1));
        // A find restored after a restart may hold sessions not seen since: keep its drones.
        let known: Option<BTreeSet<String>> = f
            .tracks
            .iter()
            .map(|(s, _, _)| self.drone_of.get(s).cloned())
            .collect();
        if let Some(d) = known {
            f.drones = d;
        }
    }

    fn create(&mut self, key: (String, u64), s: Sighting) -> FindChange {
        let id = self.next_id;
        self.next_id += 1;
        self.of_track.insert(key.clone(), id);
        self.trails.insert(id, Trail::starting(s.t_s, s.enu));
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
            // Another track of this session seen at the same time is another person.
            .filter(|f| self.concurrent_track(f, s).is_none())
            .filter(|f| {
                let vetoed = self.vetoed.get(&(s.session_id.clone(), s.track_id));
                !vetoed.is_some_and(|v| v.contains(&f.id))
            })
            .map(|f| (f.id, horizontal(&self.at_time(f, s.t_s), &s.enu), f.sigma_m))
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
        let dt = s.t_s - f.last_s;
        // A person may set off at walking speed any moment: over a second they go that far,
        // whether the drones saw them once or thirty times in it.
        let walked = |dt: f64| walk.powi(2) * dt * WALK_MEMORY_S.max(dt);
        let prior = f.filter_var + walked(dt.max(0.0));
        // A sighting older than the find's newest (another drone's, come late) tells where
        // the person was then: as a measure of where they are now it is off by as far as
        // they may have walked since.
        let meas = s.sigma_m.powi(2).max(f64::EPSILON) + walked((-dt).max(0.0));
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
        let (t, at) = (f.last_s, f.enu);
        let (keep, step) = (self.cfg.trail_s, self.cfg.trail_step_s);
        self.trails.entry(id).or_default().record(t, at, keep, step);
    }

    /// Where find `f` was at `t_s`: for a time before its newest sighting, the kept position
    /// nearest that time if the person has walked on from there since; else its position now
    /// (then a better estimate of a person standing than the filter's guess at the time).
    fn at_time(&self, f: &Find, t_s: f64) -> Vector3<f64> {
        if t_s >= f.last_s - self.cfg.trail_step_s || t_s < f.first_s {
            return f.enu;
        }
        self.trails
            .get(&f.id)
            .and_then(|t| t.nearest(t_s))
            .filter(|then| horizontal(then, &f.enu) > self.cfg.walked_on_m)
            .unwrap_or(f.enu)
    }

    fn absorb(&mut self, into: u64, from: u64) {
        let Some(gone) = self.finds.remove(&from) else {
            return;
        };
        if let Some(t) = self.trails.remove(&from) {
            self.trails.entry(into).or_default().absorb(t);
        }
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
#[path = "finds_tests.rs"]
mod tests;
