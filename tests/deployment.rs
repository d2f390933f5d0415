//! A deployment of `strata deploy init` with real processes over mutual
//! TLS, on the default QUIC link (issue 13, items 4 and 5): `strata router --config router.json5` and
//! `strata controller --zenoh-config controller.json5`, and clients in this
//! test opened from the `operator` and `observer` files. The observer reads
//! the controller's telemetry through the router; its goals never reach
//! the loop, the operator's do. With `strata supervisor` too, a router
//! restart moves nothing: the supervisor keeps the running behaviour and
//! the goals in force, and sends nothing (issue 13, item 7). And the
//! supervisor's HTTPS with the deployment's certificate, which a client of
//! the deployment's CA accepts and one of another CA refuses (item 3). And
//! Python's `eclipse-zenoh` opens the role files: an observer reads the
//! telemetry, an operator's goal is applied (item 2; skipped without the
//! venv `.ci/run` installs).

mod common;
mod deployed;
mod venv;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::distance;
use deployed::{
    Running, TOKEN, controller, deploy, hand, open, role, router, supervisor, until_supervised,
};
use futures_util::StreamExt;
use strata_schemas::{TelemetryMsg, from_json_slice};
use strata_testkit::net::{free_port, within};

/// A deployment in `dir` with its router and `strata controller` (as the
/// `controller` role) running: the folder, the router and the controller.
async fn routed(dir: &Path) -> (PathBuf, Running, Running) {
    let out = deploy(dir);
    let router = router(&out, dir).await;
    let controller = controller(&["--zenoh-config", &role(&out, "controller")], dir);
    (out, router, controller)
}

/// The next telemetry message on `sub`.
async fn telemetry(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> TelemetryMsg {
    let s = within(sub.recv_async()).await.unwrap();
    from_json_slice(&s.payload().to_bytes()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn through_the_router_only_the_operator_s_goals_reach_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (out, _router, _controller) = routed(d).await;
    let observer = open(&out, "observer").await;
    let operator = open(&out, "operator").await;
    let sub = within(observer.declare_subscriber("strata/jvrc1/telemetry"))
        .await
        .unwrap();
    let before = telemetry(&sub).await;
    let goal = "strata/jvrc1/primitives/head/goal";
    let payload = r#"{"orientation": [0.0, 0.0, 0.0, 1.0]}"#;
    for _ in 0..20 {
        observer.put(goal, payload).await.unwrap();
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    while sub.try_recv().ok().flatten().is_some() {}
    let after_observer = telemetry(&sub).await;
    assert_eq!(after_observer.goals_applied, before.goals_applied);
    assert_eq!(after_observer.inputs_rejected, before.inputs_rejected);
    within(async {
        loop {
            operator.put(goal, payload).await.unwrap();
            if telemetry(&sub).await.goals_applied > before.goals_applied {
                return;
            }
        }
    })
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_router_restart_under_a_teleop_goal_moves_nothing_and_sends_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (out, first_router, _controller) = routed(d).await;
    let http = format!("127.0.0.1:{}", free_port());
    let state = d.join("state").display().to_string();
    let supervisor_config = role(&out, "supervisor");
    let _supervisor = supervisor(
        &http,
        &["--zenoh-config", &supervisor_config, "--state-dir", &state],
        d,
    );
    let web = reqwest::Client::new();
    let running_reach = |alive: bool, active: &str| alive && active == "reach";
    until_supervised(&web, &http, running_reach).await;
    // Everything the supervisor streams from here on.
    let streamed = Arc::new(Mutex::new(String::new()));
    let events = web
        .get(format!("http://{http}/v1/events?robot=jvrc1"))
        .bearer_auth(TOKEN)
        .send()
        .await
        .unwrap();
    let log = streamed.clone();
    tokio::spawn(async move {
        let mut body = events.bytes_stream();
        while let Some(Ok(chunk)) = body.next().await {
            log.lock()
                .unwrap()
                .push_str(&String::from_utf8_lossy(&chunk));
        }
    });
    let observer = open(&out, "observer").await;
    let operator = open(&out, "operator").await;
    let states = deployed::latest(&observer, "strata/jvrc1/primitives/right_hand/state").await;
    let start = hand(&states).await;
    let goal = [start[0] + 0.04, start[1], start[2] + 0.04];
    let payload = serde_json::json!({ "position": goal }).to_string();
    within(async {
        loop {
            operator
                .put("strata/jvrc1/primitives/right_hand/goal", payload.clone())
                .await
                .unwrap();
            if distance(&hand(&states).await, &goal) < 0.005 {
                return;
            }
        }
    })
    .await;
    tokio::time::sleep(Duration::from_secs(1)).await;
    while states.try_recv().ok().flatten().is_some() {}
    let held = hand(&states).await;

    drop(first_router);
    until_supervised(&web, &http, |alive, _| !alive).await;
    let _router = router(&out, d).await;
    until_supervised(&web, &http, running_reach).await;
    tokio::time::sleep(Duration::from_secs(2)).await;
    while states.try_recv().ok().flatten().is_some() {}
    let after = hand(&states).await;
    assert!(
        distance(&after, &held) < 0.005,
        "the hand moved {:.4} m",
        distance(&after, &held)
    );
    let log = streamed.lock().unwrap().clone();
    assert!(
        log.contains("\"status\":\"up\""),
        "the supervisor saw the controller come back: {log}"
    );
    assert!(
        !log.contains("reapplied"),
        "the behaviour was sent again: {log}"
    );
}

/// `GET path` over HTTPS on loopback `port`, trusting only the certificate
/// authority in `ca` (the server's certificate must name 127.0.0.1): the
/// response as text, or the error of the handshake.
async fn https_get(port: u16, ca: &Path, path: &str) -> std::io::Result<String> {
    let tcp = tokio::net::TcpStream::connect(("127.0.0.1", port)).await?;
    deployed::https(tcp, "127.0.0.1", ca, "GET", path, None).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_supervisor_serves_https_with_the_deployment_s_certificate_to_clients_of_its_ca_only() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = deploy(d);
    let port = free_port();
    let http = format!("127.0.0.1:{port}");
    let file = |name: &str| out.join(name).display().to_string();
    let (cert, key) = (file("https.pem"), file("https.key"));
    let _supervisor = supervisor(
        &http,
        &[
            "--tls-cert",
            &cert,
            "--tls-key",
            &key,
            "--zenoh-listen",
            "tcp/127.0.0.1:0",
        ],
        d,
    );
    let ca = out.join("ca.pem");
    let response = within(async {
        loop {
            match https_get(port, &ca, "/v1/robots").await {
                Ok(response) => return response,
                Err(_) => tokio::time::sleep(Duration::from_millis(50)).await,
            }
        }
    })
    .await;
    assert!(response.starts_with("HTTP/1.1 200"), "{response}");
    assert!(response.contains("\"jvrc1\""), "{response}");

    // A client of another certificate authority refuses the server's
    // certificate (rustls says BadSignature: both authorities have the
    // same name, and the other's key did not sign it).
    let other = tempfile::tempdir().unwrap();
    let other_out = deploy(other.path());
    let refused = https_get(port, &other_out.join("ca.pem"), "/v1/robots")
        .await
        .unwrap_err();
    assert!(
        refused.to_string().contains("invalid peer certificate"),
        "not refused for its certificate: {refused}"
    );
    // Plain HTTP gets no HTTP answer.
    let mut plain = tokio::net::TcpStream::connect(("127.0.0.1", port))
        .await
        .unwrap();
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    plain
        .write_all(b"GET /v1/robots HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut answer = Vec::new();
    let _ = within(plain.read_to_end(&mut answer)).await;
    assert!(
        !String::from_utf8_lossy(&answer).contains("HTTP/1.1"),
        "plain HTTP was answered"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn through_the_router_a_second_controller_of_a_robot_that_is_alive_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (out, _router, _controller) = routed(d).await;
    let observer = open(&out, "observer").await;
    let sub = within(observer.declare_subscriber("strata/jvrc1/telemetry"))
        .await
        .unwrap();
    telemetry(&sub).await;
    let robots = deployed::robots();
    let config = role(&out, "controller");
    let mut second = std::process::Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(["controller", "--robots", &robots, "--zenoh-config", &config])
        .current_dir(d)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = within(async {
        loop {
            if let Some(status) = second.try_wait().unwrap() {
                return status;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut second.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(!status.success(), "{stderr}");
    assert!(
        stderr.contains("jvrc1") && stderr.contains("alive"),
        "{stderr}"
    );
    // The first one still runs.
    telemetry(&sub).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn python_eclipse_zenoh_reads_and_puts_through_the_router_with_the_role_files() {
    let Some(python) = venv::python("zenoh", "the Python client of a deployment") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (out, _router, _controller) = routed(d).await;
    let operator = python_client(&python, &out, "operator").await;
    assert!(operator.0, "{}", operator.1);
    let line = operator.1.lines().next().unwrap_or_default();
    let seen: serde_json::Value = serde_json::from_str(line).unwrap();
    assert!(seen["goals_applied"].as_u64() > seen["first_goals_applied"].as_u64());
    // The observer's file read the telemetry; its own goals are not applied.
    let observer = python_client(&python, &out, "observer").await;
    assert!(!observer.0, "{}", observer.1);
    assert!(
        observer.1.contains("\"goals_applied\": null"),
        "{}",
        observer.1
    );
}

/// `tests/deployed/python_client.py` reading as the observer and putting
/// goals as `putter`: whether it saw a goal applied, and what it printed
/// (its JSON line first, then its error output).
async fn python_client(python: &Path, out: &Path, putter: &str) -> (bool, String) {
    let script = format!(
        "{}/tests/deployed/python_client.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut command = std::process::Command::new(python);
    command
        .arg(script)
        .args([role(out, "observer"), role(out, putter)])
        .arg("jvrc1");
    // The script gives up by itself after 10 s.
    let output = tokio::task::spawn_blocking(move || command.output())
        .await
        .unwrap()
        .unwrap();
    let printed = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    (output.status.success(), printed)
}
