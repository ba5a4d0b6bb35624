//! `groundstation bench auth`: what a token check costs. A token's first use verifies its
//! Argon2id hash (on purpose slow); later uses hit the in-memory cache. gRPC checks once per
//! call (a stream's frames ride on it), REST once per request. Wall and CPU time.

use groundstation::service::auth::{self, Auth, Role};
use groundstation::store::Store;
use std::time::Instant;

/// Flags of `bench auth`.
#[derive(Debug, Clone, clap::Args)]
pub struct AuthBench {
    /// Distinct tokens whose first use is timed (each an Argon2id verification).
    #[arg(long, default_value_t = 20)]
    pub tokens: usize,
    /// Cached checks timed (a request with a token already seen).
    #[arg(long, default_value_t = 100_000)]
    pub requests: usize,
}

/// USER_HZ on Linux.
const CLOCK_TICKS: f64 = 100.0;

/// CPU time of the whole process so far, seconds (the Argon2 checks run on tokio's blocking
/// threads).
fn cpu_s() -> f64 {
    super::bench_load::sample_self(CLOCK_TICKS).map_or(0.0, |(cpu, _)| cpu)
}

/// Runs the benchmark and prints JSON.
pub fn run(a: AuthBench) -> anyhow::Result<()> {
    let tmp = std::env::temp_dir().join(format!("gs-auth-{}", uuid::Uuid::new_v4().simple()));
    std::fs::create_dir_all(&tmp)?;
    let url = format!("sqlite://{}/auth.db", tmp.display());
    // One worker thread: nothing else runs beside the checks.
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let store = Store::connect(&url).await?;
        let mut secrets = Vec::with_capacity(a.tokens);
        for i in 0..a.tokens {
            secrets.push(auth::issue(&store, Role::Operator, None, &format!("bench {i}")).await?);
        }
        let gate = Auth::with_store(store.clone());
        let header = |s: &str| format!("Bearer {s}");
        let (w0, c0) = (Instant::now(), cpu_s());
        for s in &secrets {
            gate.authenticate(Some(&header(s))).await?;
        }
        let first_ms = w0.elapsed().as_secs_f64() * 1e3 / a.tokens as f64;
        let first_cpu_ms = (cpu_s() - c0) * 1e3 / a.tokens as f64;
        let headers: Vec<String> = secrets.iter().map(|s| header(s)).collect();
        let (w0, c0) = (Instant::now(), cpu_s());
        for i in 0..a.requests {
            gate.authenticate(Some(&headers[i % headers.len()])).await?;
        }
        let hit_us = w0.elapsed().as_secs_f64() * 1e6 / a.requests as f64;
        let hit_cpu_us = (cpu_s() - c0) * 1e6 / a.requests as f64;
        let report = serde_json::json!({
            "first_use_ms": first_ms,
            "first_use_cpu_ms": first_cpu_ms,
            "cached_us": hit_us,
            "cached_cpu_us": hit_cpu_us,
            "tokens": a.tokens,
            "requests": a.requests,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        store.close().await;
        let _ = std::fs::remove_dir_all(&tmp);
        anyhow::Ok(())
    })
}
