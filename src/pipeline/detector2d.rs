//! The built-in 2D detector a session chooses at OpenSession: its proto value, its stored
//! name and the 2D stage configuration it selects.

use crate::proto;
use gs_mtdt::learned::{LearnedConfig, MODEL_FILE};
use gs_mtdt::{DetectorKind, Mtdt2d, Mtdt2dConfig, MtdtError};
use std::path::PathBuf;

/// Name and detector of every choice a drone can make (stored names = gs-mtdt's serde names).
const CHOICES: [(&str, DetectorKind); 5] = [
    ("motion_hog", DetectorKind::MotionHog),
    ("classical", DetectorKind::Classical),
    ("upper_body", DetectorKind::UpperBody),
    ("learned", DetectorKind::Learned),
    ("auto", DetectorKind::Auto),
];

/// The detector of a session that chose none: motion + HOG while the camera is still, the
/// learned detector while it moves (a drone's camera rarely is still; motion + HOG alone finds
/// no one from a moving one).
pub const DEFAULT_DETECTOR: DetectorKind = DetectorKind::Auto;

/// Environment variable naming the folder of the learned models.
pub const MODELS_DIR_ENV: &str = "GS_MODELS_DIR";
/// The models folder when the variable is unset (relative to the working directory, where
/// `scripts/models.sh` puts them).
pub const DEFAULT_MODELS_DIR: &str = "models";

/// The stored name of the proto choice; `Ok(None)` for UNSPECIFIED (the server's default).
pub fn name_from_proto(v: i32) -> Result<Option<&'static str>, String> {
    let kind = match proto::PersonDetector::try_from(v) {
        Ok(proto::PersonDetector::Unspecified) => return Ok(None),
        Ok(proto::PersonDetector::MotionHog) => DetectorKind::MotionHog,
        Ok(proto::PersonDetector::Classical) => DetectorKind::Classical,
        Ok(proto::PersonDetector::UpperBody) => DetectorKind::UpperBody,
        Ok(proto::PersonDetector::Learned) => DetectorKind::Learned,
        Ok(proto::PersonDetector::Auto) => DetectorKind::Auto,
        Err(_) => {
            return Err(format!(
                "detector_2d {v} is not a known PersonDetector value"
            ))
        }
    };
    Ok(CHOICES.iter().find(|(_, k)| *k == kind).map(|(n, _)| *n))
}

/// The detector of a stored name; `None` for a name this build does not know.
pub fn from_name(name: &str) -> Option<DetectorKind> {
    CHOICES.iter().find(|(n, _)| *n == name).map(|(_, k)| *k)
}

/// The folder of the learned models (env `GS_MODELS_DIR`, else `models`).
pub fn models_dir() -> PathBuf {
    std::env::var_os(MODELS_DIR_ENV)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(DEFAULT_MODELS_DIR))
}

/// The 2D stage configuration of a session's choice (`None` = [`DEFAULT_DETECTOR`]).
pub fn config_for(choice: Option<DetectorKind>) -> Mtdt2dConfig {
    let learned = LearnedConfig {
        model: models_dir().join(MODEL_FILE),
        ..LearnedConfig::default()
    };
    match choice.unwrap_or(DEFAULT_DETECTOR) {
        DetectorKind::Classical => Mtdt2dConfig::classical(),
        DetectorKind::UpperBody => Mtdt2dConfig::upper_body(),
        DetectorKind::Learned => Mtdt2dConfig {
            learned,
            ..Mtdt2dConfig::learned()
        },
        DetectorKind::Auto => Mtdt2dConfig {
            learned,
            ..Mtdt2dConfig::auto()
        },
        DetectorKind::MotionHog | DetectorKind::External => Mtdt2dConfig::default(),
    }
}

/// The 2D pipeline of `cfg`; a learned (or auto) detector whose model is missing or corrupt
/// falls back to motion + HOG with a warning naming the file and the fetch command.
pub fn build(cfg: Mtdt2dConfig) -> Result<(Mtdt2d, Mtdt2dConfig), MtdtError> {
    match Mtdt2d::new(cfg.clone()) {
        Ok(m) => Ok((m, cfg)),
        Err(e @ MtdtError::Model { .. }) => {
            tracing::warn!("2D stage: {e}; falling back to motion + HOG");
            let fallback = Mtdt2dConfig::default();
            Ok((Mtdt2d::new(fallback.clone())?, fallback))
        }
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_proto_choice_round_trips_to_its_detector() {
        assert_eq!(name_from_proto(0), Ok(None));
        for (v, kind) in [
            (proto::PersonDetector::MotionHog, DetectorKind::MotionHog),
            (proto::PersonDetector::Classical, DetectorKind::Classical),
            (proto::PersonDetector::UpperBody, DetectorKind::UpperBody),
            (proto::PersonDetector::Learned, DetectorKind::Learned),
            (proto::PersonDetector::Auto, DetectorKind::Auto),
        ] {
            let name = name_from_proto(v as i32).expect("known").expect("named");
            assert_eq!(from_name(name), Some(kind));
            assert_eq!(config_for(Some(kind)).detector, kind);
        }
        assert!(name_from_proto(99).unwrap_err().contains("99"));
        assert_eq!(from_name("bogus"), None);
        assert_eq!(config_for(None).detector, DetectorKind::Auto);
    }

    /// `learned` and `auto` (the default) with the model missing or corrupt: motion + HOG.
    #[test]
    fn a_learned_or_auto_choice_without_a_usable_model_falls_back_to_motion_hog() {
        let dir = tempfile::tempdir().expect("tempdir");
        let missing = dir.path().join(MODEL_FILE);
        let corrupt = dir.path().join("corrupt.pb");
        std::fs::write(&corrupt, b"not a TensorFlow graph").expect("write");
        for model in [missing, corrupt] {
            for base in [Mtdt2dConfig::learned(), Mtdt2dConfig::auto()] {
                let cfg = Mtdt2dConfig {
                    learned: LearnedConfig {
                        model: model.clone(),
                        ..LearnedConfig::default()
                    },
                    ..base
                };
                let (m, used) = build(cfg).expect("falls back");
                assert_eq!(used.detector, DetectorKind::MotionHog, "{model:?}");
                assert_eq!(m.config().detector, DetectorKind::MotionHog);
            }
        }
    }
}
