//! `groundstation serve`: gRPC ingest and the HTTP API over one store, with graceful
//! shutdown on Ctrl-C / SIGTERM that commits every queued frame.

use crate::config::Config;
use crate::ingest::IngestService;
use crate::service::Sessions;
use crate::store::Store;
use anyhow::Context;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::watch;

/// How long open streams get to finish after a shutdown signal before the pipelines drain.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(5);
/// Longest wait between two sweeps for idle sessions.
const IDLE_CHECK_MAX: Duration = Duration::from_secs(5);

/// Flags of `serve` (they override GS_* variables, which override the config file).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ServeArgs {
    /// TOML config file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// gRPC address (drones); port 0 picks a free port. Default 0.0.0.0:50051, env GS_GRPC_ADDR.
    #[arg(long)]
    pub grpc_addr: Option<String>,
    /// HTTP address (REST, dashboard); port 0 picks a free port. Default 0.0.0.0:8080, env GS_HTTP_ADDR.
    #[arg(long)]
    pub http_addr: Option<String>,
    /// sqlite://FILE or postgres://... Default sqlite://./groundstation.db, env GS_DATABASE_URL.
    #[arg(long)]
    pub database_url: Option<String>,
    /// How long a closing session waits for its stages' last results (the SLAM backend's last
    /// keyframes, edges and map version), milliseconds; what is still in flight then is logged
    /// and lost. Default 5000, env GS_FINISH_WAIT_MS.
    #[arg(long)]
    pub finish_wait_ms: Option<u64>,
    /// Let anyone who reaches the ports in, without a token (local use only; logged as a
    /// warning). Env GS_INSECURE_NO_AUTH=true.
    #[arg(long)]
    pub insecure_no_auth: bool,
    /// TLS certificate chain (PEM) for both listeners; plaintext is refused then. Env GS_TLS_CERT.
    #[arg(long)]
    pub tls_cert: Option<PathBuf>,
    /// TLS private key (PEM). Env GS_TLS_KEY.
    #[arg(long)]
    pub tls_key: Option<PathBuf>,
    /// CA (PEM) that drones' client certificates must chain to (mutual TLS on gRPC). Env
    /// GS_TLS_CLIENT_CA.
    #[arg(long)]
    pub tls_client_ca: Option<PathBuf>,
    /// Listen for MAVLink telemetry on this UDP address (e.g. 0.0.0.0:14550): sessions opened
    /// with a mavlink_system_id take their frames' positions from it. Env GS_MAVLINK_UDP.
    #[arg(long)]
    pub mavlink_udp: Option<String>,
}

impl ServeArgs {
    /// Defaults < file < env < these flags.
    pub fn config(&self) -> anyhow::Result<Config> {
        let mut c = Config::load(self.config.as_deref())?;
        if let Some(v) = &self.grpc_addr {
            c.grpc_addr = v.clone();
        }
        if let Some(v) = &self.http_addr {
            c.http_addr = v.clone();
        }
        if let Some(v) = &self.database_url {
            c.database_url = v.clone();
        }
        if let Some(v) = self.finish_wait_ms {
            c.pipeline.finish_wait_ms = v;
        }
        if self.insecure_no_auth {
            c.auth.enabled = false;
        }
        if let Some(p) = &self.tls_cert {
            c.tls.cert = Some(p.clone());
        }
        if let Some(p) = &self.tls_key {
            c.tls.key = Some(p.clone());
        }
        if let Some(p) = &self.tls_client_ca {
            c.tls.client_ca = Some(p.clone());
        }
        if let Some(a) = &self.mavlink_udp {
            c.mavlink_udp = Some(a.clone());
        }
        c.validate()?;
        Ok(c)
    }
}

/// A running service.
pub struct Server {
    /// The bound gRPC address.
    pub grpc_addr: SocketAddr,
    /// The bound HTTP address.
    pub http_addr: SocketAddr,
    /// The session manager.
    pub sessions: Sessions,
    stop: watch::Sender<bool>,
    grpc: tokio::task::JoinHandle<Result<(), tonic::transport::Error>>,
    http: tokio::task::JoinHandle<std::io::Result<()>>,
}

/// Sets up logging once (RUST_LOG, default info).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// Connects the store, binds both ports and starts serving.
pub async fn start(cfg: Config) -> anyhow::Result<Server> {
    // Each stage has a thread of its own: OpenCV's shared worker pool would serialise the
    // stages' calls (measured: 1.1 of 2 cores busy, SLAM at 1 frame/s); one thread per call
    // lets the stage threads use the cores side by side.
    opencv::core::set_num_threads(1).context("setting OpenCV's threads")?;
    let store = Store::connect(&cfg.database_url)
        .await
        .with_context(|| format!("opening the database {}", cfg.database_url))?;
    let grpc_l = TcpListener::bind(&cfg.grpc_addr)
        .await
        .with_context(|| format!("binding gRPC {}", cfg.grpc_addr))?;
    let http_l = TcpListener::bind(&cfg.http_addr)
        .await
        .with_context(|| format!("binding HTTP {}", cfg.http_addr))?;
    let (grpc_addr, http_addr) = (grpc_l.local_addr()?, http_l.local_addr()?);
    // Before serving: GET /api/v1/jobs/{id} never shows a dead process's job as running.
    match crate::service::job_recovery::sweep(&store).await {
        Ok(0) => {}
        Ok(n) => tracing::warn!(
            jobs = n,
            "jobs interrupted by the last shutdown marked failed"
        ),
        Err(e) => tracing::warn!("sweeping interrupted jobs: {e}"),
    }
    if cfg.auth.enabled {
        tracing::info!("tokens required (groundstation token create --role drone|operator|admin)");
    } else {
        tracing::warn!(
            "authentication is OFF (--insecure-no-auth): anyone who reaches {} or {} may \
             stream, read and change everything",
            cfg.grpc_addr,
            cfg.http_addr
        );
    }
    super::serve_tls::install_crypto();
    let grpc_tls = super::serve_tls::grpc(&cfg.tls)?;
    let http_tls = super::serve_tls::http(&cfg.tls).await?;
    if grpc_tls.is_some() {
        tracing::info!(
            client_certificates = cfg.tls.client_ca.is_some(),
            "TLS on both listeners"
        );
    }
    let poll = Duration::from_millis(cfg.auth.revocation_poll_ms);
    let max_streams = cfg.ingest.max_streams_per_connection;
    // A quarter of the timeout, at most every 5 s: an idle session lives at most 25 % longer.
    let idle_check = Duration::from_secs(cfg.ingest.session_idle_timeout_s.max(1))
        .div_f64(4.0)
        .min(IDLE_CHECK_MAX);
    let mavlink = cfg.mavlink_udp.clone();
    let sessions = Sessions::new(store.clone(), Arc::new(cfg));
    let (stop, stop_rx) = watch::channel(false);
    sessions.auth().spawn_revocation_poll(poll, stop_rx.clone());
    sessions.spawn_idle_sweeper(idle_check, stop_rx.clone());
    sessions
        .search()
        .start(stop_rx.clone())
        .await
        .context("loading the search map's finds")?;
    if let Some(addr) = mavlink {
        let l = crate::ingest::mavlink::MavlinkListener::bind(&addr, sessions.telemetry())
            .await
            .with_context(|| format!("binding MAVLink UDP {addr}"))?;
        println!("mavlink listening on {}", l.local_addr()?);
        tokio::spawn(l.run(stop_rx.clone()));
    }

    let (health, health_svc) = tonic_health::server::health_reporter();
    health
        .set_serving::<crate::proto::ingest_server::IngestServer<IngestService>>()
        .await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(crate::proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()
        .context("building gRPC reflection")?;
    let ingest = IngestService::new(sessions.clone()).into_server();
    let mut rx = stop_rx.clone();
    let mut builder = tonic::transport::Server::builder().max_concurrent_streams(max_streams);
    if let Some(tls) = grpc_tls {
        builder = builder.tls_config(tls).context("gRPC TLS")?;
    }
    let grpc = tokio::spawn(
        builder
            .add_service(health_svc)
            .add_service(reflection)
            .add_service(ingest)
            .serve_with_incoming_shutdown(
                tonic::transport::server::TcpIncoming::from(grpc_l),
                async move {
                    let _ = rx.wait_for(|s| *s).await;
                },
            ),
    );
    crate::service::job_recovery::spawn_sweeper(store.clone(), stop_rx.clone());
    let app = super::serve_http::router(sessions.clone());
    let mut rx = stop_rx;
    let http = match http_tls {
        None => tokio::spawn(async move {
            axum::serve(http_l, app)
                .with_graceful_shutdown(async move {
                    let _ = rx.wait_for(|s| *s).await;
                })
                .await
        }),
        Some(tls) => {
            let handle = axum_server::Handle::new();
            let on_stop = handle.clone();
            tokio::spawn(async move {
                let _ = rx.wait_for(|s| *s).await;
                on_stop.graceful_shutdown(Some(SHUTDOWN_GRACE));
            });
            let server = axum_server::from_tcp_rustls(http_l.into_std()?, tls).handle(handle);
            tokio::spawn(async move { server.serve(app.into_make_service()).await })
        }
    };
    Ok(Server {
        grpc_addr,
        http_addr,
        sessions,
        stop,
        grpc,
        http,
    })
}

impl Server {
    /// Stops accepting, lets streams finish (bounded), commits every queued frame, closes
    /// the database. Open sessions stay open and are resumable.
    pub async fn shutdown(self) {
        let _ = self.stop.send(true);
        if tokio::time::timeout(SHUTDOWN_GRACE, self.grpc)
            .await
            .is_err()
        {
            tracing::warn!("gRPC streams still open after {SHUTDOWN_GRACE:?}; draining anyway");
        }
        self.sessions.shutdown().await;
        let _ = tokio::time::timeout(SHUTDOWN_GRACE, self.http).await;
        self.sessions.store().close().await;
    }
}

/// Resolves on Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}

/// Prints the bound addresses in the form tests and scripts parse.
pub fn print_addresses(s: &Server) {
    println!("grpc listening on {}", s.grpc_addr);
    println!("http listening on {}", s.http_addr);
}

/// Runs `serve` until a signal.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    init_tracing();
    let cfg = args.config()?;
    let rt = tokio::runtime::Runtime::new()?;
    rt.block_on(async {
        let server = start(cfg).await?;
        print_addresses(&server);
        tracing::info!(backend = server.sessions.store().backend(), "serving");
        shutdown_signal().await;
        tracing::info!("shutting down: committing queued frames");
        server.shutdown().await;
        anyhow::Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::ServeArgs;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        serve: ServeArgs,
    }

    #[test]
    fn finish_wait_flag_overrides_the_default() {
        let cli = Cli::try_parse_from(["serve", "--finish-wait-ms", "1234"]).expect("parse");
        let c = cli.serve.config().expect("config");
        assert_eq!(c.pipeline.finish_wait_ms, 1234);
        assert!(Cli::try_parse_from(["serve", "--finish-wait-ms", "soon"]).is_err());
    }
}
