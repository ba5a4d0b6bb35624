//! A drone client over real gRPC: opens (or resumes) a session, streams frames with a bounded
//! window of unacked frames, and on a transport failure reconnects, resumes the session and
//! resends every unacked frame (the server answers ACK_DUPLICATE for those it had stored).

use crate::proto::{self, ingest_client::IngestClient, AckStatus};
use anyhow::{anyhow, Context};
use indicatif::ProgressBar;
use std::collections::VecDeque;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::metadata::{Ascii, MetadataValue};
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use tonic::Code;

/// Unacked frames in flight at most (below the server's default queue of 32, so a
/// well-behaved drone is not dropped).
pub const WINDOW: usize = 16;
/// Reconnect attempts before giving up.
pub const MAX_RECONNECTS: u32 = 20;
/// Wait before the n-th reconnect: n times this.
const BACKOFF_STEP: Duration = Duration::from_millis(250);

/// How fast frames are sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// As fast as acks allow.
    Fast,
    /// A fixed rate, frames per second.
    Fps(f64),
    /// The capture timestamps' own rate.
    Recorded,
}

/// What the server answered, frame by frame.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tally {
    /// ACK_STORED.
    pub stored: u64,
    /// ACK_DUPLICATE.
    pub duplicate: u64,
    /// ACK_DROPPED.
    pub dropped: u64,
    /// ACK_REJECTED.
    pub rejected: u64,
    /// Reconnects that were needed.
    pub reconnects: u32,
    /// The first few rejection reasons.
    pub reasons: Vec<String>,
}

/// Where a drone sends its frames: the server, the token it presents, and for an https://
/// server what it trusts and the certificate it shows.
#[derive(Debug, Clone)]
pub struct Target {
    /// The server's gRPC URL (http://host:port, or https:// for a TLS listener).
    pub url: String,
    /// The bearer token (`groundstation token create --role drone`), if the server wants one.
    pub token: Option<String>,
    /// TLS settings for an https:// URL.
    pub tls: ClientTls,
}

/// A drone's TLS settings.
#[derive(Debug, Clone, Default)]
pub struct ClientTls {
    /// A CA (PEM) to trust besides the system's (a ground station's self-signed certificate).
    pub ca: Option<std::path::PathBuf>,
    /// The drone's certificate and key (PEM), for a server that asks for client certificates.
    pub identity: Option<(std::path::PathBuf, std::path::PathBuf)>,
}

impl Target {
    /// `url` with `token`, trusting the system's CAs.
    pub fn new(url: &str, token: Option<&str>) -> Self {
        Self {
            url: url.to_string(),
            token: token.map(str::to_string),
            tls: ClientTls::default(),
        }
    }

    /// The same target with these TLS settings.
    pub fn with_tls(mut self, tls: ClientTls) -> Self {
        self.tls = tls;
        self
    }
}

fn client_tls(url: &str, t: &ClientTls) -> anyhow::Result<tonic::transport::ClientTlsConfig> {
    let read =
        |p: &std::path::Path| std::fs::read(p).with_context(|| format!("reading {}", p.display()));
    let mut c = tonic::transport::ClientTlsConfig::new().with_native_roots();
    if let Some(ca) = &t.ca {
        c = c.ca_certificate(tonic::transport::Certificate::from_pem(read(ca)?));
    }
    if let Some((cert, key)) = &t.identity {
        c = c.identity(tonic::transport::Identity::from_pem(
            read(cert)?,
            read(key)?,
        ));
    }
    if let Some(host) = url
        .strip_prefix("https://")
        .and_then(|r| r.split([':', '/']).next())
    {
        c = c.domain_name(host);
    }
    Ok(c)
}

/// Adds `authorization: Bearer <token>` to every call.
#[derive(Debug, Clone)]
pub struct Bearer(Option<MetadataValue<Ascii>>);

impl tonic::service::Interceptor for Bearer {
    fn call(&mut self, mut r: tonic::Request<()>) -> Result<tonic::Request<()>, tonic::Status> {
        if let Some(v) = &self.0 {
            r.metadata_mut().insert("authorization", v.clone());
        }
        Ok(r)
    }
}

/// The drone API client with the token on every call.
pub type Client = IngestClient<InterceptedService<Channel, Bearer>>;

/// Connects a gRPC channel to the target.
pub async fn connect(t: &Target) -> anyhow::Result<Client> {
    let url = &t.url;
    let bearer = match &t.token {
        Some(tok) => Some(
            format!("Bearer {}", tok.trim())
                .parse()
                .context("the token is not printable ASCII")?,
        ),
        None => None,
    };
    let mut ep =
        Channel::from_shared(url.to_string()).with_context(|| format!("bad server URL {url}"))?;
    if url.starts_with("https://") {
        super::super::serve_tls::install_crypto();
        ep = ep
            .tls_config(client_tls(url, &t.tls)?)
            .context("TLS settings")?;
    }
    let ch = ep
        .connect()
        .await
        .with_context(|| format!("connecting to {url}"))?;
    Ok(IngestClient::with_interceptor(ch, Bearer(bearer)).max_decoding_message_size(usize::MAX))
}

/// True for statuses a retry cannot fix.
fn is_final(code: Code) -> bool {
    matches!(
        code,
        Code::NotFound
            | Code::FailedPrecondition
            | Code::InvalidArgument
            | Code::PermissionDenied
            | Code::Unauthenticated
    )
}

struct Run<'a, F> {
    make: F,
    n: u64,
    next: u64,
    pending: VecDeque<proto::Frame>,
    peeked: Option<proto::Frame>,
    tally: Tally,
    pacing: Pacing,
    start: Option<(tokio::time::Instant, i64)>,
    pb: &'a ProgressBar,
}

impl<F: FnMut(u64) -> anyhow::Result<proto::Frame>> Run<'_, F> {
    fn take_next(&mut self, session: &str) -> anyhow::Result<proto::Frame> {
        let mut f = match self.peeked.take() {
            Some(f) => f,
            None => (self.make)(self.next)?,
        };
        f.session_id = session.to_string();
        f.seq = self.next + 1;
        self.next += 1;
        self.pending.push_back(f.clone());
        Ok(f)
    }

    fn due(&mut self) -> tokio::time::Instant {
        let now = tokio::time::Instant::now();
        let Some(ts) = self.pending_ts_of_next() else {
            return now;
        };
        let (t0, ts0) = *self.start.get_or_insert((now, ts));
        match self.pacing {
            Pacing::Fast => now,
            Pacing::Fps(fps) => t0 + Duration::from_secs_f64(self.next as f64 / fps.max(1e-3)),
            Pacing::Recorded => t0 + Duration::from_nanos((ts - ts0).max(0) as u64),
        }
    }

    fn pending_ts_of_next(&mut self) -> Option<i64> {
        // Pacing needs the next frame's timestamp; peeking builds it (it is kept for sending).
        if self.pacing != Pacing::Recorded {
            return Some(0);
        }
        if self.peeked.is_none() {
            self.peeked = (self.make)(self.next).ok();
        }
        self.peeked.as_ref().map(|f| f.timestamp_ns)
    }

    fn on_ack(&mut self, a: proto::FrameAck) {
        let Some(pos) = self.pending.iter().position(|f| f.seq == a.seq) else {
            return;
        };
        self.pending.remove(pos);
        match AckStatus::try_from(a.status) {
            Ok(AckStatus::AckStored) => self.tally.stored += 1,
            Ok(AckStatus::AckDuplicate) => self.tally.duplicate += 1,
            Ok(AckStatus::AckDropped) => self.tally.dropped += 1,
            _ => {
                self.tally.rejected += 1;
                if self.tally.reasons.len() < 5 {
                    self.tally
                        .reasons
                        .push(format!("seq {}: {}", a.seq, a.reason));
                }
            }
        }
        self.pb.inc(1);
    }

    async fn stream_once(
        &mut self,
        client: &mut Client,
        session: &str,
    ) -> Result<(), tonic::Status> {
        let (tx, rx) = mpsc::channel(WINDOW * 2);
        for f in self.pending.iter() {
            let _ = tx.try_send(f.clone());
        }
        if self.pending.is_empty() {
            if self.next >= self.n {
                return Ok(());
            }
            let f = self
                .take_next(session)
                .map_err(|e| tonic::Status::internal(e.to_string()))?;
            let _ = tx.try_send(f);
        }
        let mut acks = client
            .stream_frames(ReceiverStream::new(rx))
            .await?
            .into_inner();
        loop {
            if self.next >= self.n && self.pending.is_empty() {
                return Ok(());
            }
            let can_send = self.next < self.n && self.pending.len() < WINDOW;
            let due = if can_send {
                self.due()
            } else {
                tokio::time::Instant::now()
            };
            tokio::select! {
                _ = tokio::time::sleep_until(due), if can_send => {
                    let f = self.take_next(session).map_err(|e| tonic::Status::internal(e.to_string()))?;
                    if tx.send(f).await.is_err() {
                        return Err(tonic::Status::unavailable("request stream closed"));
                    }
                }
                a = acks.message() => match a? {
                    Some(a) => self.on_ack(a),
                    None => return Err(tonic::Status::unavailable("server ended the stream with frames unacked")),
                },
            }
        }
    }
}

/// Streams `n` frames made by `make(index)` (seq = index + 1) into a new session opened with
/// `open`, or into `open.resume_session_id`; returns the session id and the tally.
pub async fn fly<F>(
    url: &Target,
    open: proto::OpenSessionRequest,
    n: u64,
    make: F,
    pacing: Pacing,
    pb: &ProgressBar,
) -> anyhow::Result<(String, Tally)>
where
    F: FnMut(u64) -> anyhow::Result<proto::Frame>,
{
    let mut client = connect(url).await?;
    let opened = client
        .open_session(open.clone())
        .await
        .context("OpenSession")?
        .into_inner();
    let session = opened.session_id;
    let mut run = Run {
        make,
        n,
        next: opened.last_stored_seq.min(n),
        pending: VecDeque::new(),
        peeked: None,
        tally: Tally::default(),
        pacing,
        start: None,
        pb,
    };
    pb.set_position(run.next);
    let mut attempt = 0;
    loop {
        match run.stream_once(&mut client, &session).await {
            Ok(()) => return Ok((session, run.tally)),
            Err(s) if is_final(s.code()) => return Err(anyhow!("StreamFrames: {s}")),
            Err(s) => {
                attempt += 1;
                if attempt > MAX_RECONNECTS {
                    return Err(anyhow!("StreamFrames failed {attempt} times, last: {s}"));
                }
                pb.println(format!(
                    "stream failed ({}), reconnecting ({attempt})",
                    s.message()
                ));
                tokio::time::sleep(BACKOFF_STEP * attempt).await;
                let Ok(mut c) = connect(url).await else {
                    continue;
                };
                let resume = proto::OpenSessionRequest {
                    resume_session_id: Some(session.clone()),
                    ..open.clone()
                };
                if let Err(e) = c.open_session(resume).await {
                    if is_final(e.code()) {
                        return Err(anyhow!("resuming {session}: {e}"));
                    }
                    continue;
                }
                client = c;
                run.tally.reconnects += 1;
            }
        }
    }
}

/// Closes the session and returns its final counts.
pub async fn close(url: &Target, session: &str) -> anyhow::Result<proto::CloseSessionResponse> {
    let mut c = connect(url).await?;
    Ok(c.close_session(proto::CloseSessionRequest {
        session_id: session.to_string(),
    })
    .await
    .context("CloseSession")?
    .into_inner())
}
