//! The cues evaluated on each proposal; each module has its own config and fusion weight.

pub mod face;
pub mod hog;
pub mod motion;
pub mod patch;
pub mod shape;
pub mod skin;

use serde::{Deserialize, Serialize};

/// The cues, in a fixed order (the index into [`CueValues`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cue {
    /// HOG full body on the projected window.
    Hog,
    /// Frontal face in the head region.
    Face,
    /// Skin colour in the face (or head) region.
    Skin,
    /// 3D motion by voxel change detection.
    Motion,
    /// Depth head-and-shoulder template.
    Shape,
}

/// Number of cues.
pub const CUE_COUNT: usize = 5;

impl Cue {
    /// All cues in index order.
    pub const ALL: [Cue; CUE_COUNT] = [Cue::Hog, Cue::Face, Cue::Skin, Cue::Motion, Cue::Shape];

    /// The cue's name in JSON output.
    pub fn name(self) -> &'static str {
        match self {
            Cue::Hog => "hog",
            Cue::Face => "face",
            Cue::Skin => "skin",
            Cue::Motion => "motion",
            Cue::Shape => "shape",
        }
    }
}

/// Each cue's log-likelihood term l_j for one proposal; `None` = not observed (no face
/// visible, no colour image, first frame) and contributes nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CueValues(pub [Option<f64>; CUE_COUNT]);

impl CueValues {
    /// The value of one cue.
    pub fn get(&self, c: Cue) -> Option<f64> {
        self.0[c as usize]
    }

    /// Sets the value of one cue.
    pub fn set(&mut self, c: Cue, v: Option<f64>) {
        self.0[c as usize] = v;
    }

    /// The observed cues as (name, value) pairs.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        Cue::ALL
            .iter()
            .filter_map(|&c| self.get(c).map(|v| (c.name(), v)))
            .collect()
    }
}
