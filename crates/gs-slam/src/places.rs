//! Place recognition for loop and relocalisation candidates: a flat visual vocabulary learned
//! (k-means, OpenCV) from the map's own first keyframes, each keyframe a bag of words, scored
//! tf-idf cosine against a query. It shortlists the keyframes worth full descriptor matching,
//! so the cost of a loop search stops growing with the map by a full match per keyframe.
//! Binary descriptors (ORB) are not indexed: callers fall back to matching every keyframe.

use crate::config::PlaceConfig;
use crate::features::{Descriptors, Features};
use crate::keyframes::KeyFrames;
use crate::matching::nearest_rows;
use crate::Result;
use gs_core::KeyFrameId;
use opencv::core::{kmeans, set_rng_seed, Mat, TermCriteria, TermCriteria_Type, KMEANS_PP_CENTERS};
use opencv::prelude::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Seed of OpenCV's RNG for k-means++ (the same map gives the same vocabulary).
const KMEANS_SEED: i32 = 0x5eed;

/// A keyframe's words: (word, count), sorted by word.
pub type BagOfWords = Vec<(u32, u32)>;

/// The learned words: one row per word, as wide as the float descriptors they came from.
#[derive(Debug)]
pub struct Vocabulary {
    cols: usize,
    words: Vec<f32>,
}

impl Vocabulary {
    /// Learns `cfg.words` words from `descriptors` (float rows); `None` when there are too few.
    pub fn train(descriptors: &Descriptors, cfg: &PlaceConfig) -> Result<Option<Self>> {
        let Descriptors::Float { cols, .. } = descriptors else {
            return Ok(None);
        };
        if descriptors.len() < cfg.words.max(1) {
            return Ok(None);
        }
        let data = descriptors.to_mat()?;
        let mut labels = Mat::default();
        let mut centers = Mat::default();
        let criteria = TermCriteria::new(
            TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32,
            cfg.kmeans_iterations as i32,
            cfg.kmeans_epsilon,
        )?;
        set_rng_seed(KMEANS_SEED)?;
        kmeans(
            &data,
            cfg.words as i32,
            &mut labels,
            criteria,
            1,
            KMEANS_PP_CENTERS,
            &mut centers,
        )?;
        // k-means gives a continuous CV_32F matrix, one centre per row.
        let words = centers.data_typed::<f32>()?.to_vec();
        Ok(Some(Self { cols: *cols, words }))
    }

    /// Words in the vocabulary.
    pub fn len(&self) -> usize {
        self.words.len() / self.cols.max(1)
    }

    /// True when it has no words.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bag of words of `descriptors` (nearest word of each); empty for binary ones or
    /// another width.
    pub fn quantise(&self, descriptors: &Descriptors) -> Result<BagOfWords> {
        let Descriptors::Float { cols, data } = descriptors else {
            return Ok(Vec::new());
        };
        if *cols != self.cols || self.is_empty() {
            return Ok(Vec::new());
        }
        let mut counts: BTreeMap<u32, u32> = BTreeMap::new();
        for w in nearest_rows(data, &self.words, self.cols) {
            *counts.entry(w as u32).or_insert(0) += 1;
        }
        Ok(counts.into_iter().collect())
    }
}

/// Bags of words of a map's keyframes (by id), with document frequencies for the idf.
#[derive(Debug, Clone, Default)]
pub struct PlaceIndex {
    vocabulary: Option<Arc<Vocabulary>>,
    bags: Vec<Option<Arc<BagOfWords>>>,
    /// Keyframes containing each word.
    doc_freq: Vec<u32>,
    /// Keyframes with a bag.
    docs: u32,
}

impl PlaceIndex {
    /// An empty index over a vocabulary learned elsewhere.
    pub fn with_vocabulary(vocabulary: Arc<Vocabulary>) -> Self {
        Self {
            doc_freq: vec![0; vocabulary.len()],
            vocabulary: Some(vocabulary),
            ..Default::default()
        }
    }

    /// The vocabulary, once learned.
    pub fn vocabulary(&self) -> Option<&Arc<Vocabulary>> {
        self.vocabulary.as_ref()
    }

    /// Keyframes indexed.
    pub fn len(&self) -> usize {
        self.docs as usize
    }

    /// True before any keyframe is indexed.
    pub fn is_empty(&self) -> bool {
        self.docs == 0
    }

    /// Indexes `keyframes` not indexed yet; learns the vocabulary first once
    /// `cfg.train_keyframes` keyframes have features. Returns the ids newly indexed.
    pub fn update(&mut self, keyframes: &KeyFrames, cfg: &PlaceConfig) -> Result<Vec<KeyFrameId>> {
        if self.vocabulary.is_none() {
            let with_features: Vec<&Features> = keyframes
                .iter()
                .filter(|k| k.pending.is_none() && !k.features.descriptors.is_empty())
                .map(|k| k.features.as_ref())
                .collect();
            if with_features.len() < cfg.train_keyframes.max(1) {
                return Ok(Vec::new());
            }
            let Some(first) = with_features.first() else {
                return Ok(Vec::new());
            };
            let mut sample = first.descriptors.empty_like();
            for f in &with_features {
                sample.extend(&f.descriptors);
            }
            match Vocabulary::train(&sample, cfg)? {
                Some(v) => *self = Self::with_vocabulary(Arc::new(v)),
                None => return Ok(Vec::new()),
            }
        }
        let Some(vocab) = self.vocabulary.clone() else {
            return Ok(Vec::new());
        };
        let mut added = Vec::new();
        for kf in keyframes.iter() {
            let i = kf.id.0 as usize;
            if kf.pending.is_some() || self.bags.get(i).is_some_and(Option::is_some) {
                continue;
            }
            let bag = vocab.quantise(&kf.features.descriptors)?;
            self.insert(kf.id, Arc::new(bag));
            added.push(kf.id);
        }
        Ok(added)
    }

    /// Adds a keyframe's bag (computed with this index's vocabulary; ignored without one).
    pub fn insert(&mut self, id: KeyFrameId, bag: Arc<BagOfWords>) {
        if self.vocabulary.is_none() {
            return;
        }
        let i = id.0 as usize;
        if self.bags.len() <= i {
            self.bags.resize(i + 1, None);
        }
        if self.bags[i].is_some() {
            return;
        }
        for &(w, _) in bag.iter() {
            if let Some(df) = self.doc_freq.get_mut(w as usize) {
                *df += 1;
            }
        }
        self.docs += 1;
        self.bags[i] = Some(bag);
    }

    /// A keyframe's bag, when indexed.
    pub fn bag(&self, id: KeyFrameId) -> Option<&Arc<BagOfWords>> {
        self.bags.get(id.0 as usize)?.as_ref()
    }

    /// The vocabulary and only the bags of `ids` (what changed, for another index to merge).
    pub fn delta(&self, ids: &[KeyFrameId]) -> PlaceIndex {
        let mut out = match &self.vocabulary {
            Some(v) => Self::with_vocabulary(v.clone()),
            None => Self::default(),
        };
        for &id in ids {
            if let Some(b) = self.bag(id) {
                out.insert(id, b.clone());
            }
        }
        out
    }

    /// Adopts `other`'s vocabulary and the bags this index lacks (the frontend follows the
    /// backend's index this way).
    pub fn merge(&mut self, other: &PlaceIndex) {
        if self.vocabulary.is_none() {
            if let Some(v) = &other.vocabulary {
                *self = Self::with_vocabulary(v.clone());
            }
        }
        for (i, b) in other.bags.iter().enumerate() {
            if let Some(b) = b {
                self.insert(KeyFrameId(i as u64), b.clone());
            }
        }
    }

    fn idf(&self, w: u32) -> f64 {
        let df = self.doc_freq.get(w as usize).copied().unwrap_or(0).max(1);
        (f64::from(self.docs.max(1)) / f64::from(df)).ln().max(0.0)
    }

    /// Indexed keyframes passing `eligible`, by tf-idf cosine similarity to `query`, best
    /// first, at most `n`.
    pub fn rank(
        &self,
        query: &BagOfWords,
        n: usize,
        eligible: impl Fn(KeyFrameId) -> bool,
    ) -> Vec<(KeyFrameId, f64)> {
        let weight = |bag: &BagOfWords| -> (BTreeMap<u32, f64>, f64) {
            let total: u32 = bag.iter().map(|&(_, c)| c).sum();
            let m: BTreeMap<u32, f64> = bag
                .iter()
                .map(|&(w, c)| (w, f64::from(c) / f64::from(total.max(1)) * self.idf(w)))
                .collect();
            let norm = m.values().map(|v| v * v).sum::<f64>().sqrt();
            (m, norm)
        };
        let (q, qn) = weight(query);
        if qn <= 0.0 {
            return Vec::new();
        }
        let mut scored: Vec<(KeyFrameId, f64)> = self
            .bags
            .iter()
            .enumerate()
            .filter_map(|(i, b)| Some((KeyFrameId(i as u64), b.as_ref()?)))
            .filter(|(id, _)| eligible(*id))
            .filter_map(|(id, b)| {
                let (k, kn) = weight(b);
                if kn <= 0.0 {
                    return None;
                }
                let dot: f64 = k.iter().filter_map(|(w, v)| Some(v * q.get(w)?)).sum();
                Some((id, dot / (qn * kn)))
            })
            .collect();
        scored.sort_by(|a, b| b.1.total_cmp(&a.1));
        scored.truncate(n);
        scored
    }
}
