//! Shared harness of the end-to-end tests: the real `groundstation` binary on ephemeral
//! loopback ports, over SQLite (always) and PostgreSQL (when GS_TEST_POSTGRES_URL is set; a
//! fresh database per test).
#![allow(dead_code)]

use groundstation::proto::{self, ingest_client::IngestClient};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tonic::transport::Channel;

/// How long the server gets to print its addresses.
const START_TIMEOUT: Duration = Duration::from_secs(60);

/// A database for one test.
pub struct Db {
    /// The URL the server is started with.
    pub url: String,
    /// "sqlite" or "postgres".
    pub backend: &'static str,
    _dir: Option<tempfile::TempDir>,
}

/// SQLite always; PostgreSQL too when GS_TEST_POSTGRES_URL is set.
pub async fn databases(test: &str) -> Vec<Db> {
    let dir = tempfile::tempdir().expect("tempdir");
    let url = format!("sqlite://{}/gs.db", dir.path().display());
    let mut v = vec![Db {
        url,
        backend: "sqlite",
        _dir: Some(dir),
    }];
    match std::env::var("GS_TEST_POSTGRES_URL") {
        Ok(base) if !base.is_empty() => v.push(fresh_postgres(&base, test).await),
        _ => eprintln!("note: GS_TEST_POSTGRES_URL unset, {test} runs on SQLite only"),
    }
    v
}

async fn fresh_postgres(base: &str, test: &str) -> Db {
    use sqlx::Connection;
    let name = format!("gs_{test}_{}", uuid::Uuid::new_v4().simple());
    let mut c = sqlx::PgConnection::connect(base)
        .await
        .expect("connect to GS_TEST_POSTGRES_URL");
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&mut c)
        .await
        .expect("create database");
    let (head, _) = base
        .rsplit_once('/')
        .expect("postgres URL with a database name");
    Db {
        url: format!("{head}/{name}"),
        backend: "postgres",
        _dir: None,
    }
}

/// `msg` with `authorization: Bearer <token>` metadata.
pub fn bearer<T>(msg: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(msg);
    r.metadata_mut().insert(
        "authorization",
        format!("Bearer {token}").parse().expect("ascii"),
    );
    r
}

/// Runs `python args...`, asserts it succeeded, and parses its last stdout line as JSON.
pub async fn python_json(python: &std::ffi::OsStr, args: &[&str]) -> serde_json::Value {
    let out = tokio::process::Command::new(python)
        .args(args)
        .output()
        .await
        .expect("run python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.lines().last().expect("a line")).expect("json")
}

/// `groundstation token create` on `db`: (id, secret).
pub fn create_token(db: &str, role: &str, drone_id: Option<&str>) -> (String, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_groundstation"));
    cmd.args(["token", "create", "--role", role, "--database-url", db]);
    if let Some(d) = drone_id {
        cmd.args(["--drone-id", d]);
    }
    let out = cmd.output().expect("run token create");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "token create: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let id = stdout
        .lines()
        .find_map(|l| l.strip_prefix("id "))
        .expect("an `id` line")
        .to_string();
    let secret = stdout.lines().last().expect("the secret line").to_string();
    (id, secret)
}

/// A running server process.
pub struct Server {
    child: Child,
    /// http://127.0.0.1:PORT of gRPC.
    pub grpc: String,
    /// http://127.0.0.1:PORT of the HTTP API.
    pub http: String,
}

impl Server {
    /// Starts `groundstation serve` on `db` with extra env, on ephemeral ports.
    pub fn start(db: &str, env: &[(&str, &str)]) -> Server {
        Self::spawn(
            &["--grpc-addr", "127.0.0.1:0", "--http-addr", "127.0.0.1:0"],
            db,
            env,
        )
    }

    /// Starts `serve` as it runs in the field: tokens required.
    pub fn start_secure(db: &str) -> Server {
        Self::start(db, &[("GS_INSECURE_NO_AUTH", "false")])
    }

    /// Starts it with the addresses taken from env (GS_GRPC_ADDR, GS_HTTP_ADDR).
    pub fn start_with_grpc_env(db: &str, env: &[(&str, &str)]) -> Server {
        Self::spawn(&[], db, env)
    }

    fn spawn(addr_flags: &[&str], db: &str, env: &[(&str, &str)]) -> Server {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_groundstation"));
        cmd.arg("serve")
            .args(addr_flags)
            .args(["--database-url", db])
            .env("RUST_LOG", "warn")
            // Tests of other things run without tokens; the auth tests turn them back on with
            // ("GS_INSECURE_NO_AUTH", "false").
            .env("GS_INSECURE_NO_AUTH", "true")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("spawn groundstation");
        let out = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let (mut grpc, mut http) = (None, None);
        let deadline = Instant::now() + START_TIMEOUT;
        while grpc.is_none() || http.is_none() {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = rx.recv_timeout(left).expect("server printed its addresses");
            if let Some(a) = line.strip_prefix("grpc listening on ") {
                grpc = Some(format!("http://{a}"));
            }
            if let Some(a) = line.strip_prefix("http listening on ") {
                http = Some(format!("http://{a}"));
            }
        }
        Server {
            child,
            grpc: grpc.expect("grpc"),
            http: http.expect("http"),
        }
    }

    /// The server's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// A line of /proc/PID/status as a number (e.g. "VmRSS" in kB, "Threads").
    pub fn proc_status(&self, key: &str) -> u64 {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).expect("status");
        s.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .expect("a number")
    }

    /// Names of the server's threads (Linux `comm`, at most 15 bytes).
    pub fn thread_names(&self) -> Vec<String> {
        let dir = format!("/proc/{}/task", self.pid());
        std::fs::read_dir(&dir)
            .expect("task dir")
            .filter_map(|e| std::fs::read_to_string(e.ok()?.path().join("comm")).ok())
            .map(|n| n.trim_end().to_owned())
            .collect()
    }

    /// SIGKILL: no shutdown, no flushing.
    pub fn kill(mut self) {
        self.child.kill().expect("kill");
        let _ = self.child.wait();
    }

    /// SIGTERM and wait for a clean exit.
    pub fn terminate(mut self) -> std::process::ExitStatus {
        let pid = self.child.id().to_string();
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .expect("kill -TERM");
        self.child.wait().expect("wait")
    }

    /// A gRPC client.
    pub async fn client(&self) -> IngestClient<Channel> {
        IngestClient::connect(self.grpc.clone())
            .await
            .expect("grpc connect")
    }

    /// GET a JSON document from the HTTP API.
    pub async fn get_json(&self, path: &str) -> serde_json::Value {
        self.get_json_as(path, None).await
    }

    /// GET a JSON document with a bearer token.
    pub async fn get_json_as(&self, path: &str, token: Option<&str>) -> serde_json::Value {
        let mut r = reqwest::Client::new().get(format!("{}{path}", self.http));
        if let Some(t) = token {
            r = r.bearer_auth(t);
        }
        let r = r.send().await.expect("GET");
        assert!(r.status().is_success(), "GET {path}: {}", r.status());
        r.json().await.expect("json")
    }

    /// The REST view of a session.
    pub async fn session(&self, id: &str) -> serde_json::Value {
        self.get_json(&format!("/api/v1/sessions/{id}")).await
    }

    /// Seqs listed by REST for a session.
    pub async fn frame_seqs(&self, id: &str) -> Vec<u64> {
        self.frame_seqs_as(id, None).await
    }

    /// Seqs listed by REST for a session, read with `token`.
    pub async fn frame_seqs_with(&self, id: &str, token: &str) -> Vec<u64> {
        self.frame_seqs_as(id, Some(token)).await
    }

    async fn frame_seqs_as(&self, id: &str, token: Option<&str>) -> Vec<u64> {
        let v = self
            .get_json_as(&format!("/api/v1/sessions/{id}/frames?limit=10000"), token)
            .await;
        v["frames"]
            .as_array()
            .expect("frames")
            .iter()
            .map(|f| f["seq"].as_u64().expect("seq"))
            .collect()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// An OpenSession request for synthetic w x h RGB-D frames.
pub fn open_req(w: u32, h: u32) -> proto::OpenSessionRequest {
    proto::OpenSessionRequest {
        drone_id: "test-drone".into(),
        intrinsics: Some(groundstation::ingest::synth::intrinsics(w, h)),
        depth_scale: 5000.0,
        frame_rate: 30.0,
        ..Default::default()
    }
}

/// Opens a session for a simulated camera running `pipeline` and returns its id.
pub async fn open_sim(
    c: &mut IngestClient<Channel>,
    cam: &gs_sim::SimConfig,
    pipeline: proto::Pipeline,
) -> String {
    let k = &cam.intrinsics;
    c.open_session(proto::OpenSessionRequest {
        drone_id: "sim-drone".into(),
        intrinsics: Some(proto::CameraIntrinsics {
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
            width: k.width,
            height: k.height,
            distortion: vec![],
        }),
        depth_scale: cam.depth_scale,
        frame_rate: cam.fps as f32,
        pipelines: vec![pipeline as i32],
        // These tests score perception: every frame is processed (acks wait for it).
        wait_for_perception: Some(true),
        ..Default::default()
    })
    .await
    .expect("open")
    .into_inner()
    .session_id
}

/// `frames` addressed to session `id`.
pub fn for_session(frames: &[proto::Frame], id: &str) -> Vec<proto::Frame> {
    frames
        .iter()
        .map(|f| proto::Frame {
            session_id: id.to_string(),
            ..f.clone()
        })
        .collect()
}

/// Opens a session and returns its id.
pub async fn open(c: &mut IngestClient<Channel>, w: u32, h: u32) -> String {
    c.open_session(open_req(w, h))
        .await
        .expect("open")
        .into_inner()
        .session_id
}

/// Streams `frames` on one call and collects every ack (the stream ends when all are sent).
pub async fn stream(
    c: &mut IngestClient<Channel>,
    frames: Vec<proto::Frame>,
) -> Result<Vec<proto::FrameAck>, tonic::Status> {
    let mut acks = c
        .stream_frames(tokio_stream::iter(frames))
        .await?
        .into_inner();
    let mut out = vec![];
    while let Some(a) = acks.message().await? {
        out.push(a);
    }
    Ok(out)
}

/// Streams `frames` at `fps` (a drone's rate, not a burst) and collects the acks.
pub async fn stream_at(
    c: &mut IngestClient<Channel>,
    frames: Vec<proto::Frame>,
    fps: f64,
) -> Result<Vec<proto::FrameAck>, tonic::Status> {
    let period = std::time::Duration::from_secs_f64(1.0 / fps);
    let paced = futures::stream::unfold(frames.into_iter(), move |mut it| async move {
        let f = it.next()?;
        tokio::time::sleep(period).await;
        Some((f, it))
    });
    let mut acks = c.stream_frames(paced).await?.into_inner();
    let mut out = vec![];
    while let Some(a) = acks.message().await? {
        out.push(a);
    }
    Ok(out)
}

/// Waits until `stage` of the session has processed `n` frames (perception runs after the
/// acks); panics after a minute and a half.
pub async fn wait_processed(srv: &Server, session: &str, stage: &str, n: u64) {
    let t0 = std::time::Instant::now();
    loop {
        let s = srv.get_json(&format!("/api/v1/sessions/{session}")).await;
        let done = s["frames_processed"][stage].as_u64().unwrap_or(0);
        if done >= n {
            return;
        }
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(90),
            "{stage} processed {done} of {n} frames: {s}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
}

/// The ack status of each ack.
pub fn statuses(acks: &[proto::FrameAck]) -> Vec<proto::AckStatus> {
    acks.iter()
        .map(|a| proto::AckStatus::try_from(a.status).expect("status"))
        .collect()
}

/// Synthetic frames seq `from..=to` for `session`.
pub fn frames(session: &str, from: u64, to: u64, w: u32, h: u32) -> Vec<proto::Frame> {
    (from..=to)
        .map(|s| groundstation::ingest::synth::rgbd_frame(session, s, w, h))
        .collect()
}

/// One Server-Sent Events message: its `event:` name and its `data:` JSON.
pub type SseMessage = (String, serde_json::Value);

/// Subscribes to a session's SSE stream (the server subscribes before it answers).
pub async fn subscribe(srv: &Server, session: &str) -> reqwest::Response {
    let r = reqwest::get(format!("{}/api/v1/sessions/{session}/events", srv.http))
        .await
        .expect("subscribe");
    assert!(r.status().is_success(), "events: {}", r.status());
    r
}

/// Reads SSE messages until `done` holds for the messages read so far; returns them all.
pub async fn sse_until(
    r: reqwest::Response,
    done: impl Fn(&[SseMessage]) -> bool,
) -> Vec<SseMessage> {
    use futures::StreamExt;
    let (mut body, mut out) = (String::new(), Vec::new());
    let mut stream = r.bytes_stream();
    while !done(&out) {
        let chunk = stream.next().await.expect("stream open").expect("chunk");
        body.push_str(&String::from_utf8_lossy(&chunk));
        while let Some(end) = body.find("\n\n") {
            let block: String = body.drain(..end + 2).collect();
            let name = block.lines().find_map(|l| l.strip_prefix("event: "));
            let data = block.lines().find_map(|l| l.strip_prefix("data: "));
            if let (Some(n), Some(d)) = (name, data) {
                out.push((n.to_string(), serde_json::from_str(d).expect("event JSON")));
            }
        }
    }
    out
}
