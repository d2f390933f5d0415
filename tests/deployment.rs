//! A deployment of `strata deploy init` with real processes over TLS
//! (issue 13, items 4 and 5): `strata router --config router.json5` and
//! `strata controller --zenoh-config controller.json5`, and clients in this
//! test opened from the `operator` and `observer` files. The observer reads
//! the controller's telemetry through the router; its goals never reach
//! the loop, the operator's do.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use strata_schemas::{TelemetryMsg, from_json_slice};
use strata_testkit::net::within;

/// A child process killed when dropped.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn strata(args: &[&str], dir: &Path) -> Running {
    let child = Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    Running(child)
}

fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

fn role(dir: &Path, name: &str) -> String {
    dir.join(format!("{name}.json5")).display().to_string()
}

/// The next telemetry message on `sub`.
async fn telemetry(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> TelemetryMsg {
    let s = within(sub.recv_async()).await.unwrap();
    from_json_slice(&s.payload().to_bytes()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn through_the_router_over_tls_only_the_operator_s_goals_reach_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let router = format!("tls/127.0.0.1:{}", free_port());
    let out = d.join("deploy");
    let init = Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(["deploy", "init", "--router", &router, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        init.status.success(),
        "{}",
        String::from_utf8_lossy(&init.stderr)
    );
    let _router = strata(&["router", "--config", &role(&out, "router")], d);
    let repo = env!("CARGO_MANIFEST_DIR");
    let _controller = strata(
        &[
            "controller",
            "--robots",
            &format!("{repo}/robots"),
            "--behaviour",
            "reach",
            "--zenoh-config",
            &role(&out, "controller"),
        ],
        d,
    );
    // The clients retry until the router listens.
    let open = |name: &str| {
        let config = zenoh::Config::from_file(role(&out, name)).unwrap();
        async move {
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
    };
    let observer = open("observer").await;
    let operator = open("operator").await;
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
