//! TLS for `serve` (rustls on ring): the gRPC listener's tonic config (with optional client
//! certificates for drones) and the HTTP listener's axum-server config, from PEM files.

use crate::config::TlsConfig;
use anyhow::Context;
use std::path::Path;

/// Makes rustls use ring for this process (once; later calls are no-ops).
pub fn install_crypto() {
    // Err means a provider is already installed, which is what we want. ring is deprecated in
    // rustls 0.23.48 only for lacking post-quantum key exchange; aws-lc-rs, which has it, needs
    // cmake to build, and tonic and sqlx are built on ring here too.
    #[allow(deprecated)]
    let _ = rustls::crypto::ring::default_provider().install_default();
}

fn read(p: &Path, what: &str) -> anyhow::Result<Vec<u8>> {
    std::fs::read(p).with_context(|| format!("reading the TLS {what} {}", p.display()))
}

/// The gRPC listener's TLS, when a certificate and key are configured.
pub fn grpc(t: &TlsConfig) -> anyhow::Result<Option<tonic::transport::ServerTlsConfig>> {
    let (Some(cert), Some(key)) = (&t.cert, &t.key) else {
        return Ok(None);
    };
    let identity =
        tonic::transport::Identity::from_pem(read(cert, "certificate")?, read(key, "key")?);
    let mut c = tonic::transport::ServerTlsConfig::new().identity(identity);
    if let Some(ca) = &t.client_ca {
        c = c.client_ca_root(tonic::transport::Certificate::from_pem(read(
            ca,
            "client CA",
        )?));
    }
    Ok(Some(c))
}

/// The HTTP listener's TLS, when a certificate and key are configured.
pub async fn http(t: &TlsConfig) -> anyhow::Result<Option<axum_server::tls_rustls::RustlsConfig>> {
    let (Some(cert), Some(key)) = (&t.cert, &t.key) else {
        return Ok(None);
    };
    let c = axum_server::tls_rustls::RustlsConfig::from_pem(
        read(cert, "certificate")?,
        read(key, "key")?,
    )
    .await
    .context("loading the TLS certificate and key")?;
    Ok(Some(c))
}
