//! What the tests and benches that run Strata as processes of a generated
//! deployment share (`tests/deployment.rs`, `benches/router_latency.rs`):
//! `strata deploy init` on a free loopback port, `strata router`, `strata
//! controller` (JVRC-1 running `reach`), `strata supervisor`, client
//! sessions retried until their peer answers, and the hand's position from
//! its state stream. Every child is killed when its [`Running`] is dropped.
//!
//! Not a test binary: each user includes it with `mod deployed;` (a bench
//! with `#[path]`).

// Each user uses part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use strata_schemas::{PrimitiveStateMsg, from_json_slice};
use strata_testkit::net::{free_port, within};

/// The supervisor's bearer token.
pub const TOKEN: &str = "deployment";

/// A child process killed when dropped.
pub struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `strata <args>` in `dir`, its output dropped, `$STRATA_TOKEN` set.
pub fn strata(args: &[&str], dir: &Path) -> Running {
    let mut command = Command::new(env!("CARGO_BIN_EXE_strata"));
    command.stdout(Stdio::null()).stderr(Stdio::null());
    spawn(command, args, dir)
}

/// [`strata`] in the network namespace `netns` (`ip netns exec`, which
/// runs `strata` in its own process: killing it kills `strata`), its
/// standard output and error written to `log`.
pub fn strata_in(netns: &str, args: &[&str], dir: &Path, log: &Path) -> Running {
    let mut command = Command::new("ip");
    command.args(["netns", "exec", netns, env!("CARGO_BIN_EXE_strata")]);
    logged(&mut command, log);
    spawn(command, args, dir)
}

/// `command`'s standard output and error written to (a new) `log`.
fn logged(command: &mut Command, log: &Path) {
    let file = std::fs::File::create(log).unwrap();
    command.stdout(file.try_clone().unwrap()).stderr(file);
}

/// Starts `command` with `args` in `dir`, `$STRATA_TOKEN` set, its output
/// dropped unless the command says where it goes.
fn spawn(mut command: Command, args: &[&str], dir: &Path) -> Running {
    let child = command
        .args(args)
        .current_dir(dir)
        .env("STRATA_TOKEN", TOKEN)
        .stdin(Stdio::null())
        .spawn()
        .unwrap();
    Running(child)
}

/// `strata deploy init` in `dir/deploy` for a router on a free loopback
/// port over the default link (QUIC); the folder.
pub fn deploy(dir: &Path) -> PathBuf {
    deploy_over(dir, "quic").0
}

/// `strata deploy init` in `dir/deploy` for a router on a free loopback
/// port over `link` (`quic` or `tls`); the folder and the router's
/// endpoint.
pub fn deploy_over(dir: &Path, link: &str) -> (PathBuf, String) {
    let endpoint = format!("{link}/127.0.0.1:{}", free_port());
    let out = dir.join("deploy");
    deploy_with(&out, &["--router", &endpoint]);
    (out, endpoint)
}

/// `strata deploy init --out out <args>`, which must succeed.
pub fn deploy_with(out: &Path, args: &[&str]) {
    let init = Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(["deploy", "init", "--out"])
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(
        init.status.success(),
        "{}",
        String::from_utf8_lossy(&init.stderr)
    );
}

/// The Zenoh configuration file of role (or router) `name` in `dir`.
pub fn role(dir: &Path, name: &str) -> String {
    dir.join(format!("{name}.json5")).display().to_string()
}

/// `strata router` for the deployment in `out`, once it listens (a client
/// started before would give up); its output goes to `dir/router.log`.
pub async fn router(out: &Path, dir: &Path) -> Running {
    let log = dir.join("router.log");
    let mut command = Command::new(env!("CARGO_BIN_EXE_strata"));
    logged(&mut command, &log);
    let running = spawn(command, &["router", "--config", &role(out, "router")], dir);
    until_listening(&log).await;
    running
}

/// Waits until the `strata router` logging to `log` says it listens: its
/// QUIC endpoint is a UDP port, which no connection attempt can probe.
pub async fn until_listening(log: &Path) {
    within(async {
        while !std::fs::read_to_string(log)
            .unwrap_or_default()
            .contains(" listening on ")
        {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
}

/// The shipped robots.
pub fn robots() -> String {
    format!("{}/robots", env!("CARGO_MANIFEST_DIR"))
}

/// `strata controller` for JVRC-1 running `reach`, with `more` (its Zenoh
/// session, ...).
pub fn controller(more: &[&str], dir: &Path) -> Running {
    let robots = robots();
    let mut args = vec!["controller", "--robots", &robots, "--behaviour", "reach"];
    args.extend_from_slice(more);
    strata(&args, dir)
}

/// `strata simulator` of JVRC-1 (a driver of the robot protocol), with
/// `more` (its Zenoh session, ...).
pub fn simulator(more: &[&str], dir: &Path) -> Running {
    let robots = robots();
    let mut args = vec!["simulator", "--robots", &robots];
    args.extend_from_slice(more);
    strata(&args, dir)
}

/// `strata supervisor` of the shipped robots on `http`, with `more` (its
/// Zenoh session, TLS, ...).
pub fn supervisor(http: &str, more: &[&str], dir: &Path) -> Running {
    let robots = robots();
    let mut args = vec!["supervisor", "--robots", &robots, "--http", http];
    args.extend_from_slice(more);
    strata(&args, dir)
}

/// A session of `config`, retried until its peer or router answers.
pub async fn open_config(config: zenoh::Config) -> zenoh::Session {
    within(async {
        loop {
            if let Ok(s) = zenoh::open(config.clone()).await {
                return s;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    })
    .await
}

/// A client session of `name`'s role in the deployment `out`.
pub async fn open(out: &Path, name: &str) -> zenoh::Session {
    open_config(zenoh::Config::from_file(role(out, name)).unwrap()).await
}

/// A subscriber that keeps only the latest samples of its stream.
pub type Latest =
    zenoh::pubsub::Subscriber<zenoh::handlers::RingChannelHandler<zenoh::sample::Sample>>;

/// A subscriber of `key` on `session` keeping its latest 16 samples: a
/// 1 kHz stream left unread drops its oldest, where a FIFO's full queue
/// would hold up the session's receiving of every other key.
pub async fn latest(session: &zenoh::Session, key: &str) -> Latest {
    within(
        session
            .declare_subscriber(key)
            .with(zenoh::handlers::RingChannel::new(16)),
    )
    .await
    .unwrap()
}

/// The hand's position in its next state with three rows.
pub async fn hand(states: &Latest) -> [f64; 3] {
    within(async {
        loop {
            let s = states.recv_async().await.unwrap();
            let m: PrimitiveStateMsg = from_json_slice(&s.payload().to_bytes()).unwrap();
            if m.rows == 3 {
                return [m.position[0], m.position[1], m.position[2]];
            }
        }
    })
    .await
}

/// `GET /v1/robots`: whether jvrc1 is alive in the supervisor, and its
/// active behaviour.
pub async fn supervised(web: &reqwest::Client, http: &str) -> (bool, String) {
    let Ok(r) = web.get(format!("http://{http}/v1/robots")).send().await else {
        return (false, String::new());
    };
    let robots: serde_json::Value = r.json().await.unwrap_or_default();
    let jvrc1 = robots
        .as_array()
        .and_then(|a| a.iter().find(|r| r["id"] == "jvrc1"))
        .cloned()
        .unwrap_or_default();
    let active = jvrc1["active_behaviour"].as_str().unwrap_or("").to_string();
    (jvrc1["alive"] == true, active)
}

/// Waits until [`supervised`] says what `want` is looking for.
pub async fn until_supervised(
    web: &reqwest::Client,
    http: &str,
    want: impl Fn(bool, &str) -> bool,
) {
    within(async {
        loop {
            let (alive, active) = supervised(web, http).await;
            if want(alive, &active) {
                return;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
}

/// An HTTP/1.1 request with the bearer token over TLS on `tcp`, trusting
/// only the certificate authority in `ca`, to the server `host` (a name or
/// address its certificate must have): the response as text (status line,
/// headers and body), or the error of the handshake.
pub async fn https(
    tcp: tokio::net::TcpStream,
    host: &str,
    ca: &Path,
    method: &str,
    path: &str,
    body: Option<&str>,
) -> std::io::Result<String> {
    use rustls::pki_types::pem::PemObject;
    use rustls::pki_types::{CertificateDer, ServerName};
    use std::sync::Arc;
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    let mut roots = rustls::RootCertStore::empty();
    for cert in CertificateDer::pem_file_iter(ca).unwrap() {
        roots.add(cert.unwrap()).unwrap();
    }
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth();
    let name = ServerName::try_from(host.to_string()).unwrap();
    let mut tls = tokio_rustls::TlsConnector::from(Arc::new(config))
        .connect(name, tcp)
        .await?;
    let body = body.unwrap_or("");
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nAuthorization: Bearer {TOKEN}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    tls.write_all(request.as_bytes()).await?;
    let mut response = Vec::new();
    match tls.read_to_end(&mut response).await {
        Err(e) if response.is_empty() || e.kind() != std::io::ErrorKind::UnexpectedEof => {
            return Err(e);
        }
        _ => {}
    }
    Ok(String::from_utf8_lossy(&response).into_owned())
}
