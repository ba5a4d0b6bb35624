//! The groundstation service: gRPC ingest, per-session pipelines, storage, REST API.

pub mod api;
pub mod cli;
pub mod config;
pub mod error;
pub mod ingest;
pub mod metrics;
pub mod pipeline;
pub mod service;
pub mod store;

/// Generated code of the drone API (proto/groundstation/v1).
pub mod proto {
    #![allow(missing_docs, clippy::all)]
    tonic::include_proto!("groundstation.v1");
    /// Encoded descriptor set for gRPC server reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] =
        tonic::include_file_descriptor_set!("groundstation_descriptor");
}

pub use error::{Error, Result};
