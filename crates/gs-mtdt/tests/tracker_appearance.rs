//! Colour appearance in the 2D tracker: it decides ambiguous associations and gives the id of
//! a recently deleted person back when that person reappears (scripted detections).

use gs_core::{BBox, Detection2D, TrackId};
use gs_mtdt::appearance::{AppearanceCost, Histogram};
use gs_mtdt::reid::ReidConfig;
use gs_mtdt::{Tracker2d, TrackerConfig};

fn det(x: f64, y: f64) -> Detection2D {
    Detection2D {
        bbox: BBox::new(x, y, 20.0, 50.0),
        score: 1.0,
        source: "test".into(),
    }
}

fn red() -> Option<Histogram> {
    Some(Histogram(vec![0.9, 0.1, 0.0]))
}

fn blue() -> Option<Histogram> {
    Some(Histogram(vec![0.0, 0.1, 0.9]))
}

/// Two people standing side by side; then a single detection nearer the red one but blue.
fn ambiguous_pick(cfg: TrackerConfig) -> (TrackId, TrackId, TrackId) {
    let mut tr = Tracker2d::new(cfg);
    let mut ids = (TrackId(0), TrackId(0));
    for _ in 0..20 {
        let (states, _) =
            tr.update_with_appearance(&[det(100.0, 100.0), det(130.0, 100.0)], &[red(), blue()]);
        ids = (states[0].id, states[1].id);
    }
    let (states, _) = tr.update_with_appearance(&[det(111.0, 100.0)], &[blue()]);
    let seen: Vec<_> = states.iter().filter(|s| s.is_visible()).collect();
    assert_eq!(seen.len(), 1, "{states:?}");
    (ids.0, ids.1, seen[0].id)
}

#[test]
fn colour_decides_between_equally_near_tracks() {
    let (_, blue_id, got) = ambiguous_pick(TrackerConfig::default());
    assert_eq!(got, blue_id);
    // Without appearance the nearer (red) track takes it: the test depends on colour.
    let no_colour = TrackerConfig {
        appearance: AppearanceCost {
            weight: 0.0,
            gate: 1.0,
            ..AppearanceCost::default()
        },
        ..TrackerConfig::default()
    };
    let (red_id, _, got) = ambiguous_pick(no_colour);
    assert_eq!(got, red_id);
}

/// A red person walks 30 frames, is hidden for `gap` frames, and reappears nearby as `look`.
fn reappear(gap: u32, look: Option<Histogram>, cfg: TrackerConfig) -> (TrackId, TrackId) {
    let mut tr = Tracker2d::new(cfg);
    let mut first = TrackId(0);
    for f in 0..30 {
        let (states, _) =
            tr.update_with_appearance(&[det(100.0 + 2.0 * f as f64, 100.0)], &[red()]);
        first = states[0].id;
    }
    for _ in 0..gap {
        tr.update_with_appearance(&[], &[]);
    }
    let (states, _) = tr.update_with_appearance(&[det(190.0, 100.0)], &[look]);
    let seen: Vec<_> = states.iter().filter(|s| s.is_visible()).collect();
    assert_eq!(seen.len(), 1);
    (first, seen[0].id)
}

#[test]
fn reappearing_person_takes_the_id_back() {
    let cfg = TrackerConfig {
        reid: ReidConfig {
            enabled: true,
            ..ReidConfig::default()
        },
        ..TrackerConfig::default()
    };
    let gap = cfg.invisible_for_too_long + 5;
    let (first, again) = reappear(gap, red(), cfg.clone());
    assert_eq!(again, first, "same colour, within reach: same id");
    let (first, other) = reappear(gap, blue(), cfg.clone());
    assert_ne!(other, first, "another colour is another person");
    let too_late = gap + cfg.reid.window;
    let (first, late) = reappear(too_late, red(), cfg);
    assert_ne!(late, first, "forgotten after the re-identification window");
    let (first, off) = reappear(gap, red(), TrackerConfig::default());
    assert_ne!(off, first, "re-identification is off by default");
}
