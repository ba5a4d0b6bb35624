//! `groundstation bench finds`: where the SAR map puts the people of a search. One or two
//! simulated drones (GNSS with noise, RGB-D; SLAM or the drones' odometry as the local map;
//! or, on the aerial scenes, colour-only drones 20-30 m up sending their gimbal's attitude,
//! their height above ground and their onboard detector's boxes) fly the same scene at once
//! through the real service over gRPC; every find is then
//! scored against the simulator's ground truth: horizontal position error, people found,
//! people split over several finds, finds holding two people, finds that are no one, and how
//! long after the confirming frame a find appeared.

use super::bench_finds_dump::Received;
use anyhow::Context;
use groundstation::cli::replay::drone::{self, Pacing};
use groundstation::cli::serve;
use groundstation::config::Config;
use groundstation::pipeline::events::{EventBody, FindChangeKind};
use groundstation::proto;
use groundstation::store::TrackKind;
use groundstation::store::{FindRecord, Store};
use gs_core::GeoFix;
use gs_geo::EnuFrame;
use gs_sim::{GeoSpec, SimConfig, Simulator};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use nalgebra::Vector3;
use serde_json::json;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Where the simulated search is on Earth.
const ORIGIN: GeoFix = GeoFix {
    lat: 46.6863,
    lon: 7.8632,
    alt: 620.0,
};
/// A track's state is this person's when its head is this close (metres, camera frame).
const TRACK_MATCH_M: f64 = 0.5;
/// A 2D track's state is this person's when its box overlaps theirs this much (IoU).
const TRACK_MATCH_IOU: f64 = 0.3;
/// A track is "of several people" when more than this share of its states matched others.
const MIXED_SHARE: f64 = 0.1;
/// `--seed` steps the scene's seeds by this (a drone's own step is 1000).
const SEED_STRIDE: u64 = 7919;
/// The search map is idle once no find changed for this long.
const SETTLE: Duration = Duration::from_secs(2);
/// Longest wait for the search map after the flights.
const SETTLE_MAX: Duration = Duration::from_secs(30);

/// Flags of `bench finds`.
#[derive(Debug, Clone, clap::Args)]
pub struct FindsBench {
    /// Scene: field_search (open-air yard, two depth drones' laps; the default), field_holdout
    /// (another yard, the depth drones' hold-out, only ever scored), aerial / aerial_b
    /// (colour-only drones 20-30 m up; development), aerial_c (colour-only drones 10 m and 40
    /// m up; read since session 19, so development too), aerial_d (colour-only, 22 m and 27 m:
    /// the hold-out, only ever scored), or a single-drone preset (validation_arc,
    /// validation_group, demo_flight).
    #[arg(long, default_value = "field_search")]
    pub scene: String,
    /// Drones flying the scene at once (1 or 2; the second flies its own path).
    #[arg(long, default_value_t = 2)]
    pub drones: usize,
    /// GNSS horizontal standard deviation, metres (a fix every 3rd frame).
    #[arg(long, default_value_t = 1.5)]
    pub gps_sigma_m: f64,
    /// Pipelines: `slam,mtdt3d` (SLAM is the local map) or `mtdt3d` (the drone's odometry
    /// is, sent as the pose hint); the aerial scenes always run `mtdt2d` on the drones' boxes.
    #[arg(long, default_value = "slam,mtdt3d")]
    pub pipelines: String,
    /// Frames per drone: the first N of the flight (default: all).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Image scale (1 = 640x480).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Database (default: a fresh SQLite file in a temporary folder).
    #[arg(long)]
    pub database_url: Option<String>,
    /// Fly as drones do, at the scene's frame rate with acks that do not wait for perception
    /// (stages skip what they cannot keep up with), instead of as fast as every stage takes
    /// every frame.
    #[arg(long)]
    pub live: bool,
    /// Colour-only scenes: send no onboard detector's boxes, so the server's own 2D detector
    /// (the session's default) has to find the people in the images.
    #[arg(long)]
    pub server_detector: bool,
    /// Another draw of the scene's noise (GNSS fixes, the onboard detector's boxes): 0 is
    /// the scene as published; each other value is one more independent trial of it.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep the run's sightings (as the search map received them) and each track's person in
    /// this folder, for `--remerge`.
    #[arg(long)]
    pub dump: Option<std::path::PathBuf>,
    /// Fly nothing: merge the sightings a `--dump` kept in this folder again (under
    /// `--merge-config`) and print the merging figures.
    #[arg(long)]
    pub remerge: Option<std::path::PathBuf>,
    /// With `--remerge`: merging rules changed from the defaults, as JSON (e.g.
    /// '{"disagree_m": 2.0}'; fields of gs_geo::MergeConfig).
    #[arg(long)]
    pub merge_config: Option<String>,
}

/// When each find first appeared, and the (session, seq) of the frame that made it.
pub(super) type Births = HashMap<u64, (chrono::DateTime<chrono::Utc>, String, u64)>;

/// Ground truth of one person in one frame.
#[derive(Debug, Clone)]
struct Seen {
    id: u64,
    /// Head, world (= ENU).
    head: Vector3<f64>,
    /// Head, camera frame.
    head_cam: Vector3<f64>,
    /// The body's centre on the ground, world.
    ground: Vector3<f64>,
    /// Box in the image, if visible.
    bbox: Option<gs_core::BBox>,
}

/// Ground truth of one frame.
type Truth = Vec<Seen>;

/// One drone's flight, rendered.
pub(super) struct Flight {
    drone_id: String,
    frames: Vec<proto::Frame>,
    truth: Vec<Truth>,
}

fn scene(name: &str, drone: usize) -> anyhow::Result<SimConfig> {
    Ok(match (name, drone) {
        ("field_search", 0) => SimConfig::field_search(),
        ("field_search", _) => SimConfig::field_search_second_drone(),
        ("field_holdout", 0) => SimConfig::field_holdout(),
        ("field_holdout", _) => SimConfig::field_holdout_second_drone(),
        ("validation_arc", _) => SimConfig::validation_arc(),
        ("validation_group", _) => SimConfig::validation_group(),
        ("demo_flight", _) => SimConfig::demo_flight(),
        ("aerial", 0) => SimConfig::aerial(),
        ("aerial", _) => SimConfig::aerial_second_drone(),
        ("aerial_b", 0) => SimConfig::aerial_b(),
        ("aerial_b", _) => SimConfig::aerial_b_second_drone(),
        ("aerial_c", 0) => SimConfig::aerial_c(),
        ("aerial_c", _) => SimConfig::aerial_c_second_drone(),
        ("aerial_d", 0) => SimConfig::aerial_d(),
        ("aerial_d", _) => SimConfig::aerial_d_second_drone(),
        _ => anyhow::bail!(
            "unknown scene {name} (field_search, field_holdout, aerial, aerial_b, aerial_c, aerial_d, validation_arc, \
             validation_group, demo_flight)"
        ),
    })
}

/// The aerial scenes' drones have no depth camera.
fn colour_only(scene: &str) -> bool {
    scene.starts_with("aerial")
}

fn render(a: &FindsBench, drone: usize, slam: bool, mp: &MultiProgress) -> anyhow::Result<Flight> {
    let geo = if colour_only(&a.scene) {
        GeoSpec {
            sigma_m: a.gps_sigma_m,
            ..gs_sim::aerial_geo(ORIGIN)
        }
    } else {
        GeoSpec {
            sigma_m: a.gps_sigma_m,
            // With SLAM the drone sends no odometry: the local map is SLAM's own.
            pose_hint: !slam,
            ..GeoSpec::at(ORIGIN)
        }
    };
    let mut cfg = scene(&a.scene, drone)?.scaled(a.scale).with_geo(geo);
    if drone > 0 {
        cfg.seed += 1000 * drone as u64;
    }
    // Apart from the drones' 1000s.
    cfg.seed += SEED_STRIDE * a.seed;
    let sim = Simulator::new(cfg).context("building the simulated flight")?;
    // The first frames of the flight (a shorter sequence would fly the same path faster).
    let n = a.frames.unwrap_or(sim.len()).min(sim.len());
    let pb = mp.add(ProgressBar::new(n as u64));
    pb.set_style(
        ProgressStyle::with_template("rendering drone {msg} {bar:30} {pos}/{len}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_message(drone.to_string());
    let (mut frames, mut truth) = (Vec::new(), Vec::new());
    let onboard = gs_sim::OnboardDetector {
        seed: 0x0b0a + drone as u64 + SEED_STRIDE * a.seed,
        ..Default::default()
    };
    for i in 0..n {
        let mut f = sim
            .render(i)
            .map_err(|e| anyhow::anyhow!("rendering frame {i}: {e}"))?;
        truth.push(
            f.people
                .iter()
                .map(|p| Seen {
                    id: p.id,
                    head: Vector3::from(p.head_world),
                    head_cam: Vector3::from(p.head_cam),
                    ground: Vector3::from(p.ground_world),
                    bbox: p.bbox,
                })
                .collect(),
        );
        frames.push(if colour_only(&a.scene) {
            let mut frame = groundstation::ingest::synth::colour_only_frame(&mut f, &onboard, i);
            if a.server_detector {
                frame.detections.clear();
            }
            frame
        } else {
            groundstation::ingest::synth::encode_rgbd(&f.frame)
        });
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(Flight {
        drone_id: format!("drone-{}", (b'a' + drone as u8) as char),
        frames,
        truth,
    })
}

/// Which person each of a session's tracks is (3D: the person its states' heads are nearest
/// to; 2D: whose box its boxes overlap most; by majority); tracks matching no one are absent.
async fn track_people(
    store: &Store,
    session: &str,
    truth: &[Truth],
    kind: TrackKind,
) -> anyhow::Result<HashMap<u64, Votes>> {
    let states = store.list_session_track_states(session, kind).await?;
    let mut votes: HashMap<u64, Votes> = HashMap::new();
    for s in states.iter().filter(|s| !s.state.predicted) {
        let Some(t) = s.seq.checked_sub(1).and_then(|i| truth.get(i as usize)) else {
            continue;
        };
        let near = match (s.state.head, s.state.bbox) {
            (Some(h), _) => {
                let h = Vector3::from(h);
                t.iter()
                    .map(|p| (p.id, (p.head_cam - h).norm()))
                    .filter(|(_, d)| *d < TRACK_MATCH_M)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
            }
            (None, Some(b)) => t
                .iter()
                .filter_map(|p| Some((p.id, -p.bbox?.iou(&b))))
                .filter(|(_, d)| -*d >= TRACK_MATCH_IOU)
                .min_by(|a, b| a.1.total_cmp(&b.1)),
            (None, None) => None,
        };
        if let Some((id, _)) = near {
            *votes
                .entry(s.state.track_id)
                .or_default()
                .entry(id)
                .or_default() += 1;
        }
    }
    Ok(votes)
}

/// How many of a track's states matched each person.
pub(super) type Votes = BTreeMap<u64, usize>;

/// For each person in several finds: those finds' tracks (session, track, last seen) and
/// sighting counts, to tell a split track from two drones never joined.
fn split_detail(
    finds: &[FindRecord],
    finds_of: &BTreeMap<u64, usize>,
    people_of: &HashMap<(String, u64), u64>,
) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for (p, _) in finds_of.iter().filter(|(_, n)| **n > 1) {
        let of_p: Vec<_> = finds
            .iter()
            .filter(|f| {
                f.tracks
                    .iter()
                    .any(|(s, t, _)| people_of.get(&(s.clone(), *t)) == Some(p))
            })
            .map(|f| json!({"id": f.id, "sightings": f.sightings, "first": f.first_seen_at, "last": f.last_seen_at, "tracks": f.tracks}))
            .collect();
        out.insert(p.to_string(), serde_json::Value::Array(of_p));
    }
    serde_json::Value::Object(out)
}

/// The person most of a track's states matched.
fn majority(v: &Votes) -> Option<u64> {
    v.iter().max_by_key(|(_, n)| **n).map(|(id, _)| *id)
}

/// A track whose states matched more than one person: the share of its minority people.
fn mixed_share(v: &Votes) -> f64 {
    let total: usize = v.values().sum();
    let top = v.values().copied().max().unwrap_or(0);
    (total - top) as f64 / total.max(1) as f64
}

/// Waits until the search map has taken every sighting (no find changed for `SETTLE`).
async fn settled_finds(store: &Store) -> anyhow::Result<Vec<FindRecord>> {
    let t0 = tokio::time::Instant::now();
    let mut last = store.load_finds().await?;
    let mut since = tokio::time::Instant::now();
    while t0.elapsed() < SETTLE_MAX {
        tokio::time::sleep(Duration::from_millis(250)).await;
        let now = store.load_finds().await?;
        if now != last {
            last = now;
            since = tokio::time::Instant::now();
        } else if since.elapsed() >= SETTLE {
            break;
        }
    }
    Ok(last)
}

/// Runs `bench finds`.
pub fn run(a: FindsBench) -> anyhow::Result<()> {
    serve::init_tracing();
    if let Some(dir) = &a.remerge {
        let cfg: gs_geo::MergeConfig = match &a.merge_config {
            Some(j) => serde_json::from_str(j).context("--merge-config")?,
            None => gs_geo::MergeConfig::default(),
        };
        let report = super::bench_finds_dump::remerge(dir, cfg)?;
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    anyhow::ensure!(
        a.merge_config.is_none(),
        "--merge-config goes with --remerge (a flight runs the service's own rules)"
    );
    anyhow::ensure!((1..=2).contains(&a.drones), "--drones is 1 or 2");
    let kinds = groundstation::pipeline::PipelineKind::parse_list(&a.pipelines)
        .map_err(|e| anyhow::anyhow!("--pipelines: {e}"))?;
    let slam = kinds.contains(&groundstation::pipeline::PipelineKind::Slam);
    let (pipelines, track_kind): (Vec<i32>, TrackKind) = if colour_only(&a.scene) {
        (vec![proto::Pipeline::Mtdt2d as i32], TrackKind::TwoD)
    } else {
        (
            kinds.iter().map(|k| k.to_proto() as i32).collect(),
            TrackKind::ThreeD,
        )
    };
    let tmp =
        std::env::temp_dir().join(format!("gs-bench-finds-{}", uuid::Uuid::new_v4().simple()));
    std::fs::create_dir_all(&tmp)?;
    let mut cfg = Config::load(None)?;
    cfg.grpc_addr = "127.0.0.1:0".into();
    cfg.http_addr = "127.0.0.1:0".into();
    cfg.auth.enabled = false;
    cfg.database_url = a
        .database_url
        .clone()
        .unwrap_or_else(|| format!("sqlite://{}/finds.db", tmp.display()));
    let mp = MultiProgress::new();
    let flights: Vec<Flight> = (0..a.drones)
        .map(|d| render(&a, d, slam, &mp))
        .collect::<anyhow::Result<_>>()?;
    let base = scene(&a.scene, 0)?.scaled(a.scale);
    let rt = tokio::runtime::Runtime::new()?;
    let report = rt.block_on(async {
        let server = serve::start(cfg).await?;
        let url = drone::Target::new(&format!("http://{}", server.grpc_addr), None);
        // Find events as they come: when each find first appeared.
        let mut rx = server.sessions.events().subscribe();
        let born: Arc<Mutex<Births>> = Arc::default();
        let sink = Arc::clone(&born);
        let kept: Arc<Mutex<Vec<Received>>> = Arc::default();
        let keep = a.dump.is_some().then(|| Arc::clone(&kept));
        let listener = tokio::spawn(async move {
            while let Ok(e) = rx.recv().await {
                let f = match e.body {
                    EventBody::Find(f) => f,
                    EventBody::Sighting(s) => {
                        if let Some(k) = &keep {
                            let now_s = chrono::Utc::now().timestamp_micros() as f64 * 1e-6;
                            k.lock().unwrap_or_else(|p| p.into_inner()).push(Received {
                                session_id: e.session_id,
                                now_s,
                                sighting: s,
                            });
                        }
                        continue;
                    }
                    _ => continue,
                };
                if f.change != FindChangeKind::New {
                    continue;
                }
                let (id, seq, sess) = (f.find.id, f.find.latest.seq, f.find.latest.session_id);
                let mut g = sink.lock().unwrap_or_else(|p| p.into_inner());
                g.entry(id).or_insert((chrono::Utc::now(), sess, seq));
            }
        });
        let mut runs = Vec::new();
        for f in &flights {
            let open = proto::OpenSessionRequest {
                drone_id: f.drone_id.clone(),
                intrinsics: Some(groundstation::ingest::synth::proto_intrinsics(
                    &base.intrinsics,
                )),
                depth_scale: base.depth_scale,
                frame_rate: base.fps as f32,
                pipelines: pipelines.clone(),
                // Replayed: as fast as the service takes it, every stage sees every frame.
                wait_for_perception: Some(!a.live),
                gps_sigma_m: Some(a.gps_sigma_m),
                ..Default::default()
            };
            let pb = mp.add(ProgressBar::new(f.frames.len() as u64));
            pb.set_style(
                ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} frames {per_sec}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            pb.set_message(f.drone_id.clone());
            let (url, frames) = (url.clone(), f.frames.clone());
            let pacing = if a.live {
                Pacing::Fps(base.fps)
            } else {
                Pacing::Fast
            };
            runs.push(tokio::spawn(async move {
                let n = frames.len() as u64;
                let make = |i: u64| -> anyhow::Result<proto::Frame> {
                    frames
                        .get(i as usize)
                        .cloned()
                        .ok_or_else(|| anyhow::anyhow!("no frame {i}"))
                };
                let r = drone::fly(&url, open, n, make, pacing, &pb).await;
                pb.finish_and_clear();
                let (session, _) = r?;
                drone::close(&url, &session).await?;
                anyhow::Ok(session)
            }));
        }
        let mut sessions = Vec::new();
        for r in runs {
            sessions.push(r.await??);
        }
        let store = server.sessions.store().clone();
        let finds = settled_finds(&store).await?;
        listener.abort();
        let mut votes_of: HashMap<(String, u64), Votes> = HashMap::new();
        let mut received: HashMap<(String, u64), chrono::DateTime<chrono::Utc>> = HashMap::new();
        for (s, f) in sessions.iter().zip(&flights) {
            for (track, votes) in track_people(&store, s, &f.truth, track_kind).await? {
                votes_of.insert((s.clone(), track), votes);
            }
            let q = groundstation::store::FrameQuery {
                from_seq: None,
                to_seq: None,
                limit: u32::MAX,
            };
            for m in store.list_frames(s, &q).await? {
                received.insert((s.clone(), m.seq), m.received_at);
            }
        }
        let born = born.lock().unwrap_or_else(|p| p.into_inner()).clone();
        if let Some(dir) = &a.dump {
            let kept = kept.lock().unwrap_or_else(|p| p.into_inner());
            super::bench_finds_dump::write(dir, &kept, &votes_of, &sessions, colour_only(&a.scene))
                .with_context(|| format!("--dump {}", dir.display()))?;
        }
        // What each stage of each drone processed and skipped (live flights skip).
        let mut stages = serde_json::Map::new();
        for s in &sessions {
            let r = serde_json::to_value(store.get_session(s).await?)?;
            stages.insert(
                s.clone(),
                json!({"frames_processed": r["frames_processed"], "frames_skipped": r["frames_skipped"]}),
            );
        }
        server.shutdown().await;
        let truth_of: HashMap<&str, &Flight> = sessions
            .iter()
            .map(String::as_str)
            .zip(flights.iter())
            .collect();
        let at_ground = colour_only(&a.scene);
        let mut report = score(
            &finds, &votes_of, &truth_of, &born, &received, &sessions, at_ground,
        );
        report["stages"] = serde_json::Value::Object(stages);
        anyhow::Ok(report)
    })?;
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}

/// The figures of one run.
pub(super) fn score(
    finds: &[FindRecord],
    votes_of: &HashMap<(String, u64), Votes>,
    flights: &HashMap<&str, &Flight>,
    born: &Births,
    received: &HashMap<(String, u64), chrono::DateTime<chrono::Utc>>,
    sessions: &[String],
    at_ground: bool,
) -> serde_json::Value {
    let people_of: HashMap<(String, u64), u64> = votes_of
        .iter()
        .filter_map(|(k, v)| Some((k.clone(), majority(v)?)))
        .collect();
    let enu = EnuFrame::new(ORIGIN);
    let mut errors = Vec::new();
    // Finds of two people, with each track's votes: a track that switched people, or two
    // clean tracks that the merging joined?
    let mut mixed_finds = Vec::new();
    let mut per_find = Vec::new();
    let mut nobody = Vec::new();
    let mut confirmed_errors = Vec::new();
    // Per person, the confirmed finds they are in (absent: only tentative ones, or none).
    let mut confirmed_finds_of: BTreeMap<u64, usize> = BTreeMap::new();
    let mut no_one_confirmed = 0;
    let (mut no_one, mut two_people) = (0, 0);
    let mut finds_of: BTreeMap<u64, usize> = BTreeMap::new();
    // Per person: the drones whose tracks of them are in one find.
    let mut joint: BTreeMap<u64, Vec<BTreeSet<String>>> = BTreeMap::new();
    for f in finds {
        let people: BTreeSet<u64> = f
            .tracks
            .iter()
            .filter_map(|(s, t, _)| people_of.get(&(s.clone(), *t)).copied())
            .collect();
        match people.len() {
            0 => {
                no_one += 1;
                no_one_confirmed += usize::from(f.confirmed);
                // Where a find of no one lies, to tell furniture from a track gone astray.
                let at = GeoFix::new(f.lat, f.lon, f.alt).map(|g| enu.to_enu(&g));
                let (e, n) = at.map_or((f64::NAN, f64::NAN), |v| (v.x, v.y));
                nobody.push(json!({
                    "id": f.id, "east_m": e, "north_m": n, "sigma_m": f.sigma_m,
                    "sightings": f.sightings, "drones": f.drones, "tracks": f.tracks.len(),
                    "confirmed": f.confirmed,
                }));
            }
            1 => {}
            _ => {
                two_people += 1;
                let tracks: Vec<_> = f
                    .tracks
                    .iter()
                    .map(|(s, t, _)| {
                        let v = votes_of.get(&(s.clone(), *t));
                        json!({"session": s, "track": t, "votes": v})
                    })
                    .collect();
                mixed_finds.push(json!({"id": f.id, "people": people, "tracks": tracks}));
            }
        }
        for p in &people {
            if f.confirmed {
                *confirmed_finds_of.entry(*p).or_default() += 1;
            }
            *finds_of.entry(*p).or_default() += 1;
            let sessions: BTreeSet<String> = f
                .tracks
                .iter()
                .filter(|(s, t, _)| people_of.get(&(s.clone(), *t)) == Some(p))
                .map(|(s, _, _)| s.clone())
                .collect();
            joint.entry(*p).or_default().push(sessions);
        }
        // The error against the person of the find's newest sighting, at that frame.
        let person = people_of.get(&(f.latest.session_id.clone(), f.latest.track_id));
        let truth = flights
            .get(f.latest.session_id.as_str())
            .and_then(|fl| fl.truth.get(f.latest.seq.checked_sub(1)? as usize));
        let (Some(p), Some(t), Ok(fix)) = (person, truth, GeoFix::new(f.lat, f.lon, f.alt)) else {
            continue;
        };
        // A colour-only drone places a person's body on the ground; a 3D one their head.
        if let Some(w) =
            t.iter()
                .find(|s| s.id == *p)
                .map(|s| if at_ground { s.ground } else { s.head })
        {
            let at = enu.to_enu(&fix);
            let e = (at.x - w.x).hypot(at.y - w.y);
            errors.push(e);
            if f.confirmed {
                confirmed_errors.push(e);
            }
            per_find.push(json!({
                "id": f.id, "person": p, "people": people, "error_m": e, "sigma_m": f.sigma_m,
                "sightings": f.sightings, "drones": f.drones, "confirmed": f.confirmed,
            }));
        }
    }
    // None (null) when no find was scored: an empty sum is -0.0, not a measured error.
    let rms_of = |v: &[f64]| {
        (!v.is_empty()).then(|| (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt())
    };
    let rms = rms_of(&errors);
    let max_error = errors.iter().copied().reduce(f64::max);
    // People that two drones tracked: in one find with both drones' tracks?
    let mut both = 0;
    let mut both_one_find = 0;
    for (p, groups) in &joint {
        let all: BTreeSet<&String> = groups.iter().flatten().collect();
        if all.len() < 2 {
            continue;
        }
        both += 1;
        if finds_of.get(p) == Some(&1) && groups.iter().any(|g| g.len() >= 2) {
            both_one_find += 1;
        }
    }
    let mut latency: Vec<f64> = born
        .values()
        .filter_map(|(at, s, seq)| {
            received
                .get(&(s.clone(), *seq))
                .map(|r| (*at - *r).num_microseconds().unwrap_or(0) as f64 * 1e-6)
        })
        .collect();
    latency.sort_by(f64::total_cmp);
    let q = |v: &[f64], x: f64| -> f64 {
        if v.is_empty() {
            return f64::NAN;
        }
        v[((v.len() - 1) as f64 * x).round() as usize]
    };
    let people: BTreeSet<u64> = flights
        .values()
        .flat_map(|f| f.truth.iter().flatten().map(|s| s.id))
        .collect();
    json!({
        "sessions": sessions,
        "finds": finds.len(),
        "people_in_scene": people.len(),
        "people_found": finds_of.len(),
        "people_in_several_finds": finds_of.values().filter(|n| **n > 1).count(),
        "finds_of_two_people": two_people,
        "finds_of_no_one": no_one,
        "horizontal_error_rms_m": rms,
        "horizontal_error_max_m": max_error,
        "scored_finds": errors.len(),
        "people_seen_by_both_drones": both,
        "of_them_in_one_find": both_one_find,
        "find_latency_s": {"p50": q(&latency, 0.5), "max": q(&latency, 1.0), "n": latency.len()},
        "per_find": per_find,
        "tracks_of_several_people": votes_of
            .iter()
            .filter(|(_, v)| mixed_share(v) > MIXED_SHARE)
            .map(|((s, t), v)| json!({"session": s, "track": t, "votes": v}))
            .collect::<Vec<_>>(),
        "finds_of_two_people_detail": mixed_finds,
        "finds_of_no_one_detail": nobody,
        "confirmed_finds": finds.iter().filter(|f| f.confirmed).count(),
        "confirmed_finds_of_no_one": no_one_confirmed,
        "people_in_a_confirmed_find": confirmed_finds_of.len(),
        "people_in_several_confirmed_finds": confirmed_finds_of.values().filter(|n| **n > 1).count(),
        "confirmed_error_rms_m": rms_of(&confirmed_errors),
        "confirmed_error_max_m": confirmed_errors.iter().copied().reduce(f64::max),
        "people_split_detail": split_detail(finds, &finds_of, &people_of),
    })
}
