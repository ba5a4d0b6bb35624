//! `bench finds --dump DIR` and `--remerge DIR`: a flight's sightings kept as the search map
//! received them, with the person each track followed, so that a merging rule
//! (`--merge-config`) is scored on the very same flights in a second instead of flying them
//! again (a live run takes minutes and never repeats itself exactly). The re-merge runs the
//! service's own placing and dating (`search_map::place`) and `FindMerger`; position errors
//! and latency need the flight's truth and clock, so only the merging figures are scored.

use super::bench_finds::{score, Votes};
use groundstation::pipeline::events::SightingEvent;
use groundstation::service::search_clock::SearchClock;
use groundstation::service::search_map::{place, record_from};
use groundstation::store::FindRecord;
use gs_geo::{FindMerger, MergeConfig};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::path::Path;

/// The sightings, one JSON object a line, in the order the search map received them.
const SIGHTINGS: &str = "sightings.jsonl";
/// Each track's votes for the people it followed, and the sessions.
const TRACKS: &str = "tracks.json";

/// One sighting as the search map received it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Received {
    /// Its session.
    pub session_id: String,
    /// The server's clock when it came, seconds since the Unix epoch.
    pub now_s: f64,
    /// The sighting.
    pub sighting: SightingEvent,
}

/// The tracks of a run and who they were.
#[derive(Debug, Serialize, Deserialize)]
struct Tracks {
    sessions: Vec<String>,
    colour_only: bool,
    votes: Vec<(String, u64, Votes)>,
}

/// Writes a run's sightings and tracks into `dir`.
pub fn write(
    dir: &Path,
    received: &[Received],
    votes_of: &HashMap<(String, u64), Votes>,
    sessions: &[String],
    colour_only: bool,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join(SIGHTINGS))?);
    for r in received {
        serde_json::to_writer(&mut f, r)?;
        f.write_all(b"\n")?;
    }
    f.flush()?;
    let mut votes: Vec<(String, u64, Votes)> = votes_of
        .iter()
        .map(|((s, t), v)| (s.clone(), *t, v.clone()))
        .collect();
    votes.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
    let t = Tracks {
        sessions: sessions.to_vec(),
        colour_only,
        votes,
    };
    std::fs::write(dir.join(TRACKS), serde_json::to_vec(&t)?)?;
    Ok(())
}

/// Merges the sightings dumped in `dir` again under `cfg` and scores the finds.
pub fn remerge(dir: &Path, cfg: MergeConfig) -> anyhow::Result<serde_json::Value> {
    let read = |name: &str| {
        std::fs::File::open(dir.join(name)).map_err(|e| {
            anyhow::anyhow!("{}: {e} (write it with --dump)", dir.join(name).display())
        })
    };
    let tracks: Tracks = serde_json::from_reader(std::io::BufReader::new(read(TRACKS)?))?;
    let mut merger = FindMerger::new(cfg.clone(), 1);
    let (mut frame, mut clock) = (None, SearchClock::default());
    for (i, line) in std::io::BufReader::new(read(SIGHTINGS)?)
        .lines()
        .enumerate()
    {
        let r: Received = serde_json::from_str(&line?)
            .map_err(|e| anyhow::anyhow!("{SIGHTINGS} line {}: {e}", i + 1))?;
        // As the search map takes a batch of one: merged, then held tracks due flushed.
        if let Some((_, s)) = place(&mut frame, &mut clock, &r.session_id, &r.sighting, r.now_s) {
            merger.add(s);
        }
        merger.flush_due_by(|s| clock.present(s, r.now_s));
    }
    merger.flush_due_by(|_| f64::INFINITY);
    let finds: Vec<FindRecord> = match &frame {
        Some(frame) => merger
            .finds()
            .filter_map(|f| record_from(f, frame, &cfg, None, None))
            .collect(),
        None => Vec::new(),
    };
    let votes_of: HashMap<(String, u64), Votes> = tracks
        .votes
        .into_iter()
        .map(|(s, t, v)| ((s, t), v))
        .collect();
    Ok(score(
        &finds,
        &votes_of,
        &HashMap::new(),
        &HashMap::new(),
        &HashMap::new(),
        &tracks.sessions,
        tracks.colour_only,
    ))
}
