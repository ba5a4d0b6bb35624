//! Readers (and a few writers) for the evaluation formats: MOTChallenge text, TUM trajectories,
//! TUM RGB-D folders, the TUM fr3 cabinet keyframe layout and the simulator's people.txt.

pub mod keyframes;
pub mod motchallenge;
pub mod people;
pub mod text;
pub mod tum;
pub mod tum_rgbd;

pub use keyframes::read_keyframe_folder;
pub use motchallenge::{format_mot, parse_mot, read_mot, MotRow};
pub use people::{parse_people, read_people, PersonRow};
pub use tum::{format_tum, parse_tum, read_tum, write_tum, StampedPose};
pub use tum_rgbd::{read_rgbd_folder, read_tum_rgbd_folder, RgbdFrameRef, RgbdSequence};
