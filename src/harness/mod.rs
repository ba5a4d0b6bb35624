//! The bench and eval harness: benchmarks (`groundstation bench ...`) and offline evaluation
//! (`groundstation eval ...`) over the service library, the algorithm crates and the peers'
//! glue (PCL, OpenCV-Python). Kept in the binary so the service library holds the service.

pub mod bench;
pub mod bench_auth;
pub mod bench_detectors;
pub mod bench_finds;
pub mod bench_finds_dump;
pub mod bench_load;
pub mod bench_mtdt2d;
pub mod bench_people3d;
pub mod bench_people3d_hog;
pub mod bench_slam;
pub mod eval;
pub mod eval_mot;
pub mod eval_people3d;
pub mod eval_slam;
