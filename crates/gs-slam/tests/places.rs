//! Place recognition on the simulator's loop flight: the vocabulary learned from the first
//! views ranks, for the view that closes the loop, a view of the same place first among the
//! older ones; ORB descriptors are not indexed.

use gs_core::KeyFrameId;
use gs_sim::{SimConfig, Simulator};
use gs_slam::config::{FeatureConfig, FeatureKind, PlaceConfig};
use gs_slam::features::{Descriptors, FeatureExtractor, Features};
use gs_slam::places::{PlaceIndex, Vocabulary};
use std::sync::Arc;

/// Every n-th frame of the 450 is a "keyframe".
const STEP: usize = 15;
/// Half resolution (320x240) keeps the debug test short.
const SCALE: f64 = 0.5;
/// Views this close (metres, truth) show the same place.
const SAME_PLACE_M: f64 = 0.6;
/// The query's most recent views are not loop candidates (like `loop_min_separation`).
const RECENT: usize = 10;

fn views(sim: &Simulator, cfg: &FeatureConfig) -> Vec<(Features, nalgebra::Vector3<f64>)> {
    let mut ex = FeatureExtractor::new(cfg).expect("extractor");
    (0..sim.len())
        .step_by(STEP)
        .chain(std::iter::once(sim.len() - 1))
        .map(|i| {
            let r = sim.render(i).expect("render");
            let depth = r.frame.depth.as_ref().expect("depth");
            let f = ex
                .extract(&r.frame.color, depth, &sim.config().intrinsics)
                .expect("features");
            (f, r.pose.translation.vector)
        })
        .collect()
}

#[test]
fn the_view_closing_the_loop_ranks_a_view_of_the_same_place_first() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let cfg = PlaceConfig::default();
    let views = views(&sim, &FeatureConfig::default());
    let (query, query_at) = views.last().expect("views");
    let mut sample = query.descriptors.empty_like();
    for (f, _) in views.iter().take(cfg.train_keyframes) {
        sample.extend(&f.descriptors);
    }
    let vocab = Arc::new(
        Vocabulary::train(&sample, &cfg)
            .expect("train")
            .expect("enough descriptors"),
    );
    assert_eq!(vocab.len(), cfg.words);
    let old = views.len() - 1;
    let index = with_vocabulary(&vocab, &views[..old]);
    assert_eq!(index.len(), old);
    let bag = vocab.quantise(&query.descriptors).expect("bag");
    let ranked = index.rank(&bag, 3, |id| (id.0 as usize) + RECENT < old);
    assert_eq!(ranked.len(), 3);
    assert!(ranked.windows(2).all(|w| w[0].1 >= w[1].1));
    let best = views[ranked[0].0 .0 as usize].1;
    let d = (best - query_at).norm();
    assert!(
        d <= SAME_PLACE_M,
        "best-scored view {} is {d:.2} m away: {ranked:?}",
        ranked[0].0 .0
    );
    // A view's own words score it first.
    let own = vocab.quantise(&views[5].0.descriptors).expect("bag");
    assert_eq!(index.rank(&own, 1, |_| true)[0].0, KeyFrameId(5));
}

/// An index of `views` built the way the backend builds one (vocabulary first, then bags).
fn with_vocabulary(
    vocab: &Arc<Vocabulary>,
    views: &[(Features, nalgebra::Vector3<f64>)],
) -> PlaceIndex {
    let mut index = PlaceIndex::with_vocabulary(vocab.clone());
    for (i, (f, _)) in views.iter().enumerate() {
        index.insert(
            KeyFrameId(i as u64),
            Arc::new(vocab.quantise(&f.descriptors).expect("bag")),
        );
    }
    index
}

#[test]
fn binary_descriptors_are_not_indexed() {
    let sim = Simulator::new(SimConfig::loop_flight().scaled(SCALE)).expect("sim");
    let orb = FeatureConfig {
        kind: FeatureKind::Orb,
        ..FeatureConfig::default()
    };
    let views = views(&sim, &orb);
    let mut sample = views[0].0.descriptors.empty_like();
    for (f, _) in &views {
        sample.extend(&f.descriptors);
    }
    assert!(matches!(sample, Descriptors::Binary { .. }));
    assert!(!sample.is_empty());
    assert!(Vocabulary::train(&sample, &PlaceConfig::default())
        .expect("train")
        .is_none());
}
