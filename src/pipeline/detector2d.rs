//! The built-in 2D detector a session chooses at OpenSession: its proto value, its stored
//! name and the 2D stage configuration it selects.

use crate::proto;
use gs_mtdt::{DetectorKind, Mtdt2dConfig};

/// Name and detector of every choice a drone can make (stored names = gs-mtdt's serde names).
const CHOICES: [(&str, DetectorKind); 3] = [
    ("motion_hog", DetectorKind::MotionHog),
    ("classical", DetectorKind::Classical),
    ("upper_body", DetectorKind::UpperBody),
];

/// The stored name of the proto choice; `Ok(None)` for UNSPECIFIED (the server's default).
pub fn name_from_proto(v: i32) -> Result<Option<&'static str>, String> {
    let kind = match proto::PersonDetector::try_from(v) {
        Ok(proto::PersonDetector::Unspecified) => return Ok(None),
        Ok(proto::PersonDetector::MotionHog) => DetectorKind::MotionHog,
        Ok(proto::PersonDetector::Classical) => DetectorKind::Classical,
        Ok(proto::PersonDetector::UpperBody) => DetectorKind::UpperBody,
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

/// The 2D stage configuration of a session's choice (`None` = the default).
pub fn config_for(choice: Option<DetectorKind>) -> Mtdt2dConfig {
    match choice {
        Some(DetectorKind::Classical) => Mtdt2dConfig::classical(),
        Some(DetectorKind::UpperBody) => Mtdt2dConfig::upper_body(),
        _ => Mtdt2dConfig::default(),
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
        ] {
            let name = name_from_proto(v as i32).expect("known").expect("named");
            assert_eq!(from_name(name), Some(kind));
            assert_eq!(config_for(Some(kind)).detector, kind);
        }
        assert!(name_from_proto(99).unwrap_err().contains("99"));
        assert_eq!(from_name("bogus"), None);
        assert_eq!(config_for(None).detector, DetectorKind::MotionHog);
    }
}
