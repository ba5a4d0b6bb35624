//! The integration tests in one binary: each test binary links OpenCV, tonic, axum and sqlx, so
//! one link instead of two dozen saves CI minutes. `cargo test --test suite <module>` runs one file.

mod e2e_support;
#[macro_use]
mod store_support;

mod api_events;
mod api_health;
mod api_openapi;
mod api_schemathesis;
mod api_sessions;
mod api_slam;
mod api_slam_octree;
mod api_tracks;
mod bench_slam_cli;
mod bench_smoke;
mod cli_serve;
mod dashboard_chromium;
mod e2e_auth;
mod e2e_compose;
mod e2e_demo;
mod e2e_durability;
mod e2e_grpc_std;
mod e2e_ingest;
mod e2e_job_recovery;
mod e2e_learned;
mod e2e_limits;
mod e2e_mavlink;
mod e2e_people3d;
mod e2e_python;
mod e2e_sar_aerial;
mod e2e_sar_map;
mod e2e_skeletons;
mod e2e_slam;
mod e2e_slam_restart;
mod e2e_tls;
mod e2e_video;
mod eval_cli;
mod eval_slam_cli;
mod slam_service_eval;
mod store_frames;
mod store_outputs;
mod store_sessions;
