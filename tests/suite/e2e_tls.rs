//! TLS on both listeners of the real binary, with certificates made here (rcgen): a TLS drone
//! streams, a plaintext one is refused; HTTPS answers a Python client that trusts the CA and
//! plain HTTP gets nothing; with a client CA, only a drone with a certificate signed by it
//! gets in.

use crate::e2e_support::*;
use groundstation::cli::replay::drone::{self, ClientTls, Target};
use groundstation::proto::AckStatus;
use rcgen::{BasicConstraints, CertificateParams, DistinguishedName, DnType, IsCa, KeyPair};
use std::path::{Path, PathBuf};

const W: u32 = 16;
const H: u32 = 12;

/// A CA, a server certificate for localhost / 127.0.0.1 and a drone's client certificate,
/// all signed by the CA, written as PEM files.
struct Pki {
    ca: PathBuf,
    cert: PathBuf,
    key: PathBuf,
    client_cert: PathBuf,
    client_key: PathBuf,
}

/// Parameters for `names` with a subject of its own (rcgen's default subject is the same for
/// every certificate, which makes a leaf look self-signed to OpenSSL).
fn params(cn: &str, names: &[&str]) -> CertificateParams {
    let mut p = CertificateParams::new(names.iter().map(|n| n.to_string()).collect::<Vec<_>>())
        .expect("params");
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, cn);
    p.distinguished_name = dn;
    p
}

fn pki(dir: &Path) -> Pki {
    let ca_key = KeyPair::generate().expect("ca key");
    let mut ca_params = params("groundstation test CA", &[]);
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    let ca = ca_params.self_signed(&ca_key).expect("ca");
    let key = KeyPair::generate().expect("key");
    let cert = params("localhost", &["localhost", "127.0.0.1"])
        .signed_by(&key, &ca, &ca_key)
        .expect("server cert");
    let client_key = KeyPair::generate().expect("client key");
    let client = params("drone-1", &["drone-1"])
        .signed_by(&client_key, &ca, &ca_key)
        .expect("client cert");
    let write = |name: &str, pem: String| {
        let p = dir.join(name);
        std::fs::write(&p, pem).expect("write pem");
        p
    };
    Pki {
        ca: write("ca.pem", ca.pem()),
        cert: write("cert.pem", cert.pem()),
        key: write("key.pem", key.serialize_pem()),
        client_cert: write("client.pem", client.pem()),
        client_key: write("client-key.pem", client_key.serialize_pem()),
    }
}

fn port(url: &str) -> &str {
    url.rsplit(':').next().expect("port")
}

async fn store_one(target: &Target) -> anyhow::Result<AckStatus> {
    let mut c = drone::connect(target).await?;
    let sid = c
        .open_session(open_req(W, H))
        .await?
        .into_inner()
        .session_id;
    let f = frames(&sid, 1, 1, W, H);
    let mut acks = c.stream_frames(tokio_stream::iter(f)).await?.into_inner();
    let a = acks
        .message()
        .await?
        .ok_or_else(|| anyhow::anyhow!("no ack"))?;
    Ok(a.status())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tls_listeners_take_tls_clients_and_refuse_plaintext() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = pki(dir.path());
    let db = format!("sqlite://{}/tls.db", dir.path().display());
    let (cert, key) = (p.cert.display().to_string(), p.key.display().to_string());
    let srv = Server::start(&db, &[("GS_TLS_CERT", &cert), ("GS_TLS_KEY", &key)]);
    let grpc = format!("https://localhost:{}", port(&srv.grpc));
    let tls = ClientTls {
        ca: Some(p.ca.clone()),
        identity: None,
    };
    let ok = store_one(&Target::new(&grpc, None).with_tls(tls.clone())).await;
    assert_eq!(ok.expect("TLS drone"), AckStatus::AckStored);
    // Plaintext gRPC on the TLS port: no session.
    assert!(store_one(&Target::new(&srv.grpc, None)).await.is_err());
    // A client that does not trust the CA: refused by its own check.
    assert!(store_one(&Target::new(&grpc, None)).await.is_err());

    let Some(py) = std::env::var_os("GS_TEST_PYTHON").filter(|p| !p.is_empty()) else {
        eprintln!("note: GS_TEST_PYTHON unset, skipping the HTTPS half");
        return;
    };
    let https = format!("https://localhost:{}/healthz", port(&srv.http));
    let script = r#"
import ssl, sys, urllib.request
ctx = ssl.create_default_context(cafile=sys.argv[2])
try:
    print(urllib.request.urlopen(sys.argv[1], context=ctx, timeout=10).read().decode())
except Exception as e:
    print("HTTPS FAILED:", repr(e))
try:
    urllib.request.urlopen(sys.argv[3], timeout=10).read()
    print("PLAINTEXT ANSWERED")
except Exception as e:
    print("plaintext refused:", type(e).__name__)
"#;
    let plain = format!("http://127.0.0.1:{}/healthz", port(&srv.http));
    let out = tokio::process::Command::new(&py)
        .args(["-c", script, &https, &p.ca.display().to_string(), &plain])
        .output()
        .await
        .expect("python");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("\"status\":\"ok\""), "{stdout}");
    assert!(stdout.contains("plaintext refused"), "{stdout}");
    srv.terminate();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_ca_lets_in_only_drones_with_its_certificates() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = pki(dir.path());
    let db = format!("sqlite://{}/mtls.db", dir.path().display());
    let (cert, key, ca) = (
        p.cert.display().to_string(),
        p.key.display().to_string(),
        p.ca.display().to_string(),
    );
    let srv = Server::start(
        &db,
        &[
            ("GS_TLS_CERT", &cert),
            ("GS_TLS_KEY", &key),
            ("GS_TLS_CLIENT_CA", &ca),
        ],
    );
    let grpc = format!("https://localhost:{}", port(&srv.grpc));
    let without = ClientTls {
        ca: Some(p.ca.clone()),
        identity: None,
    };
    assert!(
        store_one(&Target::new(&grpc, None).with_tls(without))
            .await
            .is_err(),
        "a drone without a client certificate got in"
    );
    let with = ClientTls {
        ca: Some(p.ca.clone()),
        identity: Some((p.client_cert.clone(), p.client_key.clone())),
    };
    let ok = store_one(&Target::new(&grpc, None).with_tls(with)).await;
    assert_eq!(ok.expect("drone with a certificate"), AckStatus::AckStored);
    srv.terminate();
}

#[tokio::test]
async fn postgres_is_reached_over_tls_when_the_url_asks() {
    let (Ok(base), Ok(ca)) = (
        std::env::var("GS_TEST_POSTGRES_URL"),
        std::env::var("GS_TEST_POSTGRES_CA"),
    ) else {
        eprintln!("note: GS_TEST_POSTGRES_URL / GS_TEST_POSTGRES_CA unset, skipping");
        return;
    };
    let url = groundstation::store::admin::create_test_database(&base)
        .await
        .expect("create test database");
    // The certificate checked against the server's own (scripts/pg.sh makes it for 127.0.0.1).
    let verified = format!("{url}?sslmode=verify-full&sslrootcert={ca}");
    let store = groundstation::store::Store::connect(&verified)
        .await
        .expect("TLS with a verified certificate");
    assert!(store
        .list_tokens()
        .await
        .expect("query over TLS")
        .is_empty());
    store.close().await;
    // The test server refuses plaintext TCP, so the store above really spoke TLS.
    let plain = format!("{url}?sslmode=disable");
    assert!(groundstation::store::Store::connect(&plain).await.is_err());
}
