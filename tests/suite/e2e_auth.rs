//! Tokens and roles against the real binary with auth on (as `serve` runs by default): every
//! refusal over gRPC from Rust and from Python grpcio, and over REST per role; a revocation
//! takes effect on the running server.

use crate::e2e_support::*;
use groundstation::proto::{self, AckStatus};
use reqwest::StatusCode;
use std::time::{Duration, Instant};
use tonic::Code;

const W: u32 = 16;
const H: u32 = 12;
/// How soon a revocation must be honoured by the running server (the issue says within a
/// second; the poll is every 500 ms, the rest is slack for a loaded CI machine).
const REVOKE_WITHIN: Duration = Duration::from_millis(1500);

fn authed<T>(msg: T, token: Option<&str>) -> tonic::Request<T> {
    match token {
        Some(t) => bearer(msg, t),
        None => tonic::Request::new(msg),
    }
}

fn drone_open(drone: &str) -> proto::OpenSessionRequest {
    proto::OpenSessionRequest {
        drone_id: drone.into(),
        ..open_req(W, H)
    }
}

async fn open_code(srv: &Server, drone: &str, token: Option<&str>) -> Result<String, Code> {
    let mut c = srv.client().await;
    c.open_session(authed(drone_open(drone), token))
        .await
        .map(|r| r.into_inner().session_id)
        .map_err(|s| s.code())
}

async fn stream_code(
    srv: &Server,
    session: &str,
    seq: u64,
    token: Option<&str>,
) -> Result<AckStatus, Code> {
    let mut c = srv.client().await;
    let f = frames(session, seq, seq, W, H);
    let mut acks = c
        .stream_frames(authed(tokio_stream::iter(f), token))
        .await
        .map_err(|s| s.code())?
        .into_inner();
    match acks.message().await {
        Ok(Some(a)) => Ok(a.status()),
        Ok(None) => Err(Code::Unknown),
        Err(s) => Err(s.code()),
    }
}

async fn close_code(srv: &Server, session: &str, token: Option<&str>) -> Result<(), Code> {
    let mut c = srv.client().await;
    c.close_session(authed(
        proto::CloseSessionRequest {
            session_id: session.into(),
        },
        token,
    ))
    .await
    .map(|_| ())
    .map_err(|s| s.code())
}

/// A token in the right shape that the server never issued.
const UNKNOWN: &str =
    "gs_0123456789abcdef_0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

struct Tokens {
    drone_a: String,
    drone_b: String,
    operator: String,
    admin: String,
    revoked: String,
}

fn tokens(db: &str) -> Tokens {
    let (revoked_id, revoked) = create_token(db, "drone", Some("drone-a"));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
        .args(["token", "revoke", &revoked_id, "--database-url", db])
        .output()
        .expect("token revoke");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Tokens {
        drone_a: create_token(db, "drone", Some("drone-a")).1,
        drone_b: create_token(db, "drone", Some("drone-b")).1,
        operator: create_token(db, "operator", None).1,
        admin: create_token(db, "admin", None).1,
        revoked,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_refuses_strangers_and_other_drones() {
    for db in databases("e2e_auth_grpc").await {
        let t = tokens(&db.url);
        let srv = Server::start_secure(&db.url);
        let b = db.backend;
        assert_eq!(
            open_code(&srv, "drone-a", None).await,
            Err(Code::Unauthenticated),
            "{b}"
        );
        assert_eq!(
            open_code(&srv, "drone-a", Some(UNKNOWN)).await,
            Err(Code::Unauthenticated)
        );
        assert_eq!(
            open_code(&srv, "drone-a", Some("Basic x")).await,
            Err(Code::Unauthenticated)
        );
        assert_eq!(
            open_code(&srv, "drone-a", Some(&t.revoked)).await,
            Err(Code::Unauthenticated)
        );
        assert_eq!(
            open_code(&srv, "drone-a", Some(&t.operator)).await,
            Err(Code::PermissionDenied)
        );
        assert_eq!(
            open_code(&srv, "drone-a", Some(&t.drone_b)).await,
            Err(Code::PermissionDenied)
        );
        let sid = open_code(&srv, "drone-a", Some(&t.drone_a))
            .await
            .expect("own drone opens");
        assert_eq!(
            stream_code(&srv, &sid, 1, Some(&t.drone_a)).await,
            Ok(AckStatus::AckStored)
        );
        assert_eq!(
            stream_code(&srv, &sid, 2, None).await,
            Err(Code::Unauthenticated)
        );
        assert_eq!(
            stream_code(&srv, &sid, 2, Some(&t.drone_b)).await,
            Err(Code::PermissionDenied)
        );
        assert_eq!(
            stream_code(&srv, &sid, 2, Some(&t.operator)).await,
            Err(Code::PermissionDenied)
        );
        let mut c = srv.client().await;
        let resume = proto::OpenSessionRequest {
            resume_session_id: Some(sid.clone()),
            ..Default::default()
        };
        let r = c.open_session(authed(resume, Some(&t.drone_b))).await;
        assert_eq!(
            r.map(|_| ()).map_err(|s| s.code()),
            Err(Code::PermissionDenied)
        );
        assert_eq!(
            close_code(&srv, &sid, Some(&t.drone_b)).await,
            Err(Code::PermissionDenied)
        );
        assert_eq!(
            close_code(&srv, &sid, Some(&t.operator)).await,
            Err(Code::PermissionDenied)
        );
        // An admin may stream into and close any session.
        assert_eq!(
            stream_code(&srv, &sid, 2, Some(&t.admin)).await,
            Ok(AckStatus::AckStored)
        );
        assert_eq!(close_code(&srv, &sid, Some(&t.admin)).await, Ok(()));
        // What was acknowledged is stored; the refused streams stored nothing.
        assert_eq!(
            srv.frame_seqs_with(&sid, &t.operator).await,
            vec![1, 2],
            "{b}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_revoked_token_stops_working_on_the_running_server() {
    for db in databases("e2e_auth_revoke").await {
        let srv = Server::start_secure(&db.url);
        let (id, secret) = create_token(&db.url, "drone", Some("drone-r"));
        open_code(&srv, "drone-r", Some(&secret))
            .await
            .expect("valid token opens");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
            .args(["token", "revoke", &id, "--database-url", &db.url])
            .output()
            .expect("token revoke");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let t0 = Instant::now();
        loop {
            match open_code(&srv, "drone-r", Some(&secret)).await {
                Err(Code::Unauthenticated) => break,
                Ok(_) => assert!(
                    t0.elapsed() < REVOKE_WITHIN,
                    "revoked token still accepted after {:?} ({})",
                    t0.elapsed(),
                    db.backend
                ),
                Err(other) => panic!("unexpected {other:?}"),
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        eprintln!(
            "{}: revocation honoured after {:?}",
            db.backend,
            t0.elapsed()
        );
        // The listing shows it revoked and never prints a secret.
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_groundstation"))
            .args(["token", "list", "--database-url", &db.url])
            .output()
            .expect("token list");
        let list = String::from_utf8_lossy(&out.stdout);
        let line = list.lines().find(|l| l.starts_with(&id)).expect("listed");
        let cols: Vec<&str> = line.split_whitespace().collect();
        assert_eq!((cols[1], cols[2]), ("drone", "drone-r"), "{line}");
        assert_ne!(cols[4], "-", "the revoked column is filled: {line}");
        assert!(!list.contains(&secret[20..]), "no secret in the listing");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rest_answers_401_403_and_200_per_role() {
    for db in databases("e2e_auth_rest").await {
        let t = tokens(&db.url);
        let srv = Server::start_secure(&db.url);
        let sid = open_code(&srv, "drone-a", Some(&t.drone_a))
            .await
            .expect("open");
        let http = reqwest::Client::new();
        let get = |path: &str, token: Option<&str>| {
            let mut r = http.get(format!("{}{path}", srv.http));
            if let Some(tok) = token {
                r = r.bearer_auth(tok);
            }
            r.send()
        };
        for open in ["/healthz", "/readyz", "/", "/api/v1/openapi.json"] {
            assert_eq!(
                get(open, None).await.expect("get").status(),
                StatusCode::OK,
                "{open}"
            );
        }
        let r = get("/api/v1/sessions", None).await.expect("get");
        assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
        let body: serde_json::Value = r.json().await.expect("json");
        assert_eq!(body["error"]["code"], "unauthenticated", "{body}");
        for (tok, want) in [
            (UNKNOWN, StatusCode::UNAUTHORIZED),
            (t.revoked.as_str(), StatusCode::UNAUTHORIZED),
            (t.drone_a.as_str(), StatusCode::FORBIDDEN),
            (t.operator.as_str(), StatusCode::OK),
            (t.admin.as_str(), StatusCode::OK),
        ] {
            for path in [
                "/api/v1/sessions".to_string(),
                format!("/api/v1/sessions/{sid}"),
                format!("/api/v1/sessions/{sid}/tracks.csv"),
                "/metrics".to_string(),
            ] {
                let r = get(&path, Some(tok)).await.expect("get");
                assert_eq!(r.status(), want, "{path} ({})", db.backend);
            }
        }
        let job = |token: &str, content_type: &str| {
            http.post(format!("{}/api/v1/sessions/{sid}/jobs", srv.http))
                .bearer_auth(token)
                .header("content-type", content_type)
                .body(r#"{"kind":"rebuild_map"}"#)
                .send()
        };
        let r = job(&t.operator, "application/json").await.expect("post");
        assert_eq!(r.status(), StatusCode::FORBIDDEN);
        let body: serde_json::Value = r.json().await.expect("json");
        assert_eq!(body["error"]["code"], "permission_denied", "{body}");
        // A cross-site form or fetch sends text/plain: refused before anything runs.
        let r = job(&t.admin, "text/plain").await.expect("post");
        assert_eq!(r.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE);
        let r = job(&t.admin, "application/json").await.expect("post");
        assert!(r.status().is_success(), "{}", r.status());
        // No CORS by default: a foreign origin gets no allow header.
        let r = http
            .get(format!("{}/api/v1/sessions", srv.http))
            .bearer_auth(&t.operator)
            .header("origin", "https://evil.example")
            .send()
            .await
            .expect("get");
        assert!(r.headers().get("access-control-allow-origin").is_none());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_grpcio_drone_sees_the_same_refusals() {
    let Some(py) = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("note: GS_TEST_PYTHON unset (a venv python with grpcio grpcio-tools), skipping");
        return;
    };
    let root = env!("CARGO_MANIFEST_DIR");
    let db = databases("e2e_auth_py").await.remove(0);
    let t = tokens(&db.url);
    let srv = Server::start_secure(&db.url);
    let tokens = serde_json::json!({
        "drone_a": t.drone_a, "drone_b": t.drone_b, "operator": t.operator,
        "revoked": t.revoked, "unknown": UNKNOWN,
    });
    let v = python_json(
        &py,
        &[
            &format!("{root}/tests/py/auth_client.py"),
            srv.grpc.trim_start_matches("http://"),
            &format!("{root}/proto"),
            &tokens.to_string(),
        ],
    )
    .await;
    for (case, want) in [
        ("open_no_token", "UNAUTHENTICATED"),
        ("open_unknown", "UNAUTHENTICATED"),
        ("open_revoked", "UNAUTHENTICATED"),
        ("open_operator", "PERMISSION_DENIED"),
        ("open_other_drone", "PERMISSION_DENIED"),
        ("open_own", "OK"),
        ("stream_own", "OK"),
        ("stream_own_status", "ACK_STORED"),
        ("stream_other_drone", "PERMISSION_DENIED"),
        ("stream_no_token", "UNAUTHENTICATED"),
        ("resume_other_drone", "PERMISSION_DENIED"),
        ("close_other_drone", "PERMISSION_DENIED"),
        ("close_own", "OK"),
    ] {
        assert_eq!(v[case], want, "{case}: {v}");
    }
    let sid = v["session_id"].as_str().expect("id");
    assert_eq!(srv.frame_seqs_with(sid, &t.operator).await, vec![1]);
}
