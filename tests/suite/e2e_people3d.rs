//! End to end over the real binary: the simulator's people-crossing sequence streamed with
//! PIPELINE_MTDT_3D; the 3D tracks read back over REST match the simulator's exact ground
//! truth (heads in the camera frame), with few identity switches.

use crate::e2e_support::*;
use groundstation::ingest::synth::encode_rgbd;
use groundstation::proto::{self, AckStatus};
use gs_sim::{SimConfig, Simulator};
use nalgebra::Vector3;
use serde_json::Value;
use std::collections::{BTreeMap, HashMap};

/// Frames streamed: four seconds of the crossing sequence, three people walking, two of
/// them passing in front of each other (short enough for a debug build).
const FRAMES: usize = 120;
/// Session queue that holds the whole sequence.
const QUEUE_LEN: &str = "256";
/// Ground-truth people less visible than this are not expected to be tracked.
const MIN_VISIBILITY: f64 = 0.5;
/// A track state matches a person when its head is this close, metres.
const MATCH_DISTANCE: f64 = 0.3;
/// Frames a new person may take before a validated track reports them.
const GRACE_FRAMES: usize = 10;
/// Fraction of a person's expected frames a single track must cover.
const MIN_COVERAGE: f64 = 0.8;
/// Identity switches allowed over the sequence (the target).
const MAX_SWITCHES: usize = 2;
/// Fraction of visible track states that must lie on a real person.
const MIN_PRECISION: f64 = 0.9;

/// One ground-truth person in one frame: id, head (camera frame) and visibility.
type TruePerson = (u64, Vector3<f64>, f64);
/// Per frame (seq), the ground-truth people.
type Truth = BTreeMap<u64, Vec<TruePerson>>;

/// The sequence's frames as the drone sends them, its truth, and its camera. Rendered on
/// every core: the ray caster is most of this test's time.
fn render() -> (Vec<proto::Frame>, Truth, SimConfig) {
    let sim = Simulator::new(SimConfig::people_crossing()).expect("sim");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut rendered: Vec<(usize, proto::Frame, Vec<TruePerson>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| {
                let sim = &sim;
                scope.spawn(move || {
                    (t..FRAMES)
                        .step_by(threads)
                        .map(|i| {
                            let f = sim.render(i).expect("render");
                            let mut frame = f.frame;
                            frame.seq = i as u64 + 1;
                            let people = f
                                .people
                                .iter()
                                .map(|p| (p.id, Vector3::from(p.head_cam), p.visibility))
                                .collect();
                            (i, encode_rgbd(&frame), people)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().expect("render thread"))
            .collect()
    });
    rendered.sort_by_key(|r| r.0);
    let truth = rendered
        .iter()
        .map(|(i, _, p)| (*i as u64 + 1, p.clone()))
        .collect();
    let frames = rendered.into_iter().map(|(_, f, _)| f).collect();
    (frames, truth, sim.config().clone())
}

fn vec3(v: &Value) -> Option<Vector3<f64>> {
    let a = v.as_array()?;
    Some(Vector3::new(
        a.first()?.as_f64()?,
        a.get(1)?.as_f64()?,
        a.get(2)?.as_f64()?,
    ))
}

/// Every visible 3D track state over REST: seq -> [(track id, head)].
async fn visible_states(srv: &Server, id: &str) -> BTreeMap<u64, Vec<(u64, Vector3<f64>)>> {
    let list = srv
        .get_json(&format!("/api/v1/sessions/{id}/tracks?kind=3d"))
        .await;
    let tracks = list["tracks"].as_array().expect("tracks");
    assert!(!tracks.is_empty(), "no 3D tracks: {list}");
    let mut out: BTreeMap<u64, Vec<(u64, Vector3<f64>)>> = BTreeMap::new();
    for t in tracks {
        assert_eq!(t["kind"], "3d");
        let tid = t["track_id"].as_u64().expect("track_id");
        let d = srv
            .get_json(&format!("/api/v1/sessions/{id}/tracks/{tid}"))
            .await;
        assert_eq!(d["track"]["track_id"], tid);
        for s in d["states"].as_array().expect("states") {
            let seq = s["seq"].as_u64().expect("seq");
            assert!((1..=FRAMES as u64).contains(&seq), "seq {seq}");
            let head = vec3(&s["head"]).expect("head [x, y, z]");
            assert_eq!(s["velocity"].as_array().map(Vec::len), Some(3), "{s}");
            assert!(s["head_map"].is_null(), "no SLAM in this session: {s}");
            let state = s["state"].as_str().expect("state");
            assert!(
                matches!(state, "visible" | "occluded" | "lost"),
                "state {state}"
            );
            if state == "visible" {
                out.entry(seq).or_default().push((tid, head));
            }
        }
    }
    out
}

/// The outcome of matching the states against the truth.
#[derive(Debug, Default)]
struct Score {
    /// Per person: frames expected, and matched frames per track id.
    people: HashMap<u64, (usize, HashMap<u64, usize>)>,
    /// Identity switches (a person's matched track changes).
    switches: usize,
    /// Visible states near any person / all visible states.
    on_person: usize,
    states: usize,
    /// Head errors of the matches, metres.
    errors: Vec<f64>,
}

fn score(truth: &Truth, states: &BTreeMap<u64, Vec<(u64, Vector3<f64>)>>) -> Score {
    let mut s = Score::default();
    let mut first_seen: HashMap<u64, u64> = HashMap::new();
    let mut last_track: HashMap<u64, u64> = HashMap::new();
    let none = Vec::new();
    for (&seq, people) in truth {
        let here = states.get(&seq).unwrap_or(&none);
        for (_, head) in here {
            s.states += 1;
            if people
                .iter()
                .any(|(_, h, _)| (h - head).norm() < MATCH_DISTANCE)
            {
                s.on_person += 1;
            }
        }
        for (pid, h, _) in people.iter().filter(|p| p.2 >= MIN_VISIBILITY) {
            let since = *first_seen.entry(*pid).or_insert(seq);
            let best = here
                .iter()
                .map(|(tid, head)| (*tid, (h - head).norm()))
                .filter(|(_, d)| *d < MATCH_DISTANCE)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let entry = s.people.entry(*pid).or_default();
            if seq >= since + GRACE_FRAMES as u64 {
                entry.0 += 1;
            }
            if let Some((tid, d)) = best {
                *entry.1.entry(tid).or_default() += 1;
                s.errors.push(d);
                if last_track.insert(*pid, tid).is_some_and(|old| old != tid) {
                    s.switches += 1;
                }
            }
        }
    }
    s
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn streamed_people_are_tracked_in_3d_and_rest_matches_the_truth() {
    let t0 = std::time::Instant::now();
    let (frames, truth, cam) = render();
    eprintln!("rendered {FRAMES} frames in {:?}", t0.elapsed());
    for db in databases("e2e_people3d").await {
        // The whole sequence is sent at once, faster than a debug build runs the stage: a
        // queue that holds it keeps every frame (dropping under load is tested elsewhere).
        let srv = Server::start(&db.url, &[("GS_QUEUE_LEN", QUEUE_LEN)]);
        let mut c = srv.client().await;
        let id = open_sim(&mut c, &cam, proto::Pipeline::Mtdt3d).await;
        let batch = for_session(&frames, &id);
        let t1 = std::time::Instant::now();
        let acks = stream(&mut c, batch).await.expect("stream");
        eprintln!("{}: streamed in {:?}", db.backend, t1.elapsed());
        assert_eq!(acks.len(), FRAMES, "{}", db.backend);
        let bad: Vec<_> = acks
            .iter()
            .filter(|a| a.status != AckStatus::AckStored as i32)
            .map(|a| (a.seq, a.status, a.reason.clone()))
            .collect();
        assert!(bad.is_empty(), "not stored: {bad:?}");
        // Live people in the acks (the newest of the 3D stage, of frame `people_seq`) lie on
        // real people too.
        let live: Vec<(u64, Vector3<f64>)> = acks
            .iter()
            .filter(|a| a.people_seq > 0)
            .flat_map(|a| {
                a.people
                    .iter()
                    .map(move |p| (a.people_seq, Vector3::new(p.x, p.y, p.z)))
            })
            .collect();
        assert!(live.len() > FRAMES, "few live people: {}", live.len());
        let near = live
            .iter()
            .filter(|(seq, h)| {
                truth[seq]
                    .iter()
                    .any(|(_, t, _)| (t - h).norm() < MATCH_DISTANCE * 2.0)
            })
            .count();
        assert!(
            near as f64 >= MIN_PRECISION * live.len() as f64,
            "{near} of {} live people near a person",
            live.len()
        );

        wait_processed(&srv, &id, "mtdt3d", FRAMES as u64).await;
        let states = visible_states(&srv, &id).await;
        let s = score(&truth, &states);
        eprintln!(
            "{}: switches {}, precision {}/{}, mean head error {:.3} m, people {:?}",
            db.backend,
            s.switches,
            s.on_person,
            s.states,
            s.errors.iter().sum::<f64>() / s.errors.len().max(1) as f64,
            s.people
        );
        assert!(s.people.len() >= 3, "people seen: {:?}", s.people.keys());
        for (pid, (expected, by_track)) in &s.people {
            let best = by_track.values().copied().max().unwrap_or(0);
            assert!(
                best as f64 >= MIN_COVERAGE * *expected as f64,
                "person {pid}: best track covers {best} of {expected} frames ({by_track:?})"
            );
        }
        assert!(
            s.switches <= MAX_SWITCHES,
            "{} identity switches",
            s.switches
        );
        assert!(
            s.on_person as f64 >= MIN_PRECISION * s.states as f64,
            "{} of {} visible states on a person",
            s.on_person,
            s.states
        );
        let mean = s.errors.iter().sum::<f64>() / s.errors.len().max(1) as f64;
        assert!(mean < 0.15, "mean head error {mean} m");
    }
}
