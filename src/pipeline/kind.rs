//! The perception pipelines a session can run, by their stored names and proto values.

use crate::proto;
use serde::{Deserialize, Serialize};

/// One perception pipeline.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    utoipa::ToSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum PipelineKind {
    /// RGB-D visual SLAM (runs first: the 3D people stage uses its pose).
    Slam,
    /// 2D multi-target detection and tracking (colour only).
    Mtdt2d,
    /// 3D people detection and tracking (needs depth).
    Mtdt3d,
}

impl PipelineKind {
    /// Every pipeline, in the order the stages run.
    pub const ALL: [PipelineKind; 3] = [
        PipelineKind::Slam,
        PipelineKind::Mtdt2d,
        PipelineKind::Mtdt3d,
    ];

    /// The stored / CLI name: "slam", "mtdt2d", "mtdt3d".
    pub fn as_str(self) -> &'static str {
        match self {
            PipelineKind::Slam => "slam",
            PipelineKind::Mtdt2d => "mtdt2d",
            PipelineKind::Mtdt3d => "mtdt3d",
        }
    }

    /// Parses a stored / CLI name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.as_str() == s.trim())
    }

    /// True when the pipeline cannot run on a colour-only frame.
    pub fn needs_depth(self) -> bool {
        !matches!(self, PipelineKind::Mtdt2d)
    }

    /// From the proto enum; `None` for UNSPECIFIED or unknown values.
    pub fn from_proto(v: i32) -> Option<Self> {
        match proto::Pipeline::try_from(v).ok()? {
            proto::Pipeline::Mtdt2d => Some(PipelineKind::Mtdt2d),
            proto::Pipeline::Mtdt3d => Some(PipelineKind::Mtdt3d),
            proto::Pipeline::Slam => Some(PipelineKind::Slam),
            proto::Pipeline::Unspecified | proto::Pipeline::None => None,
        }
    }

    /// To the proto enum.
    pub fn to_proto(self) -> proto::Pipeline {
        match self {
            PipelineKind::Slam => proto::Pipeline::Slam,
            PipelineKind::Mtdt2d => proto::Pipeline::Mtdt2d,
            PipelineKind::Mtdt3d => proto::Pipeline::Mtdt3d,
        }
    }

    /// Parses a comma list such as "mtdt2d,slam" (sorted into run order, no repeats).
    pub fn parse_list(s: &str) -> Result<Vec<Self>, String> {
        let mut v = Vec::new();
        for name in s.split(',').filter(|n| !n.trim().is_empty()) {
            let k = Self::parse(name)
                .ok_or_else(|| format!("unknown pipeline {name:?} (mtdt2d, mtdt3d, slam)"))?;
            v.push(k);
        }
        v.sort();
        v.dedup();
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_proto_values_round_trip() {
        for k in PipelineKind::ALL {
            assert_eq!(PipelineKind::parse(k.as_str()), Some(k));
            assert_eq!(PipelineKind::from_proto(k.to_proto() as i32), Some(k));
        }
        assert_eq!(PipelineKind::from_proto(0), None);
        assert_eq!(
            PipelineKind::parse_list("mtdt3d, mtdt2d,slam,mtdt2d").expect("list"),
            PipelineKind::ALL.to_vec()
        );
        assert!(PipelineKind::parse_list("mtdt2d,orb").is_err());
    }
}
