//! The service's subcommands (serve, replay, demo, detect-people, token): one module each. The
//! command line itself and the bench and eval harness live in the binary (src/main.rs).

pub mod demo;
pub mod demo_aerial;
pub mod detect_people;
pub mod replay;
pub mod serve;
mod serve_http;
pub mod serve_tls;
pub mod token;
