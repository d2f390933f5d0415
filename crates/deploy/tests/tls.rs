//! The written deployment over real TLS 1.3 (issue 13, items 1 and 5), on
//! each of the two links (`quic/`, the default, and `tls/`): a router
//! opened from `router.json5` and clients from `<role>.json5`, with the
//! certificates `init` made. Every role connects, and the router knows
//! each client by its certificate's common name, which the policy's
//! subjects use (an observer's goal does not reach the controller, an
//! operator's does). That a client without a certificate, or with one of
//! another authority, cannot connect is shown against the `strata router`
//! process, in the workspace's `tests/access_control.rs`.

use std::path::Path;
use std::time::Duration;

use strata_deploy::{InitOptions, Role, RouterEndpoint, init, robots};
use strata_testkit::net::{free_port, within};
use zenoh::Session;

/// The links a deployment can use.
const LINKS: [&str; 2] = ["quic", "tls"];

/// A deployment in `dir` for a router on a free loopback port over `link`.
fn deployment(dir: &Path, link: &str) {
    let port = free_port();
    init(&InitOptions {
        out: dir.to_path_buf(),
        router: RouterEndpoint::parse(&format!("{link}/127.0.0.1:{port}")).unwrap(),
        robots: robots(&["jvrc1".into()]).unwrap(),
        http_hosts: Vec::new(),
        force: false,
    })
    .unwrap();
}

fn config(dir: &Path, name: &str) -> zenoh::Config {
    zenoh::Config::from_file(dir.join(format!("{name}.json5"))).unwrap()
}

/// The router of the deployment in `dir`, listening.
async fn router(dir: &Path) -> Session {
    within(zenoh::open(config(dir, "router"))).await.unwrap()
}

/// Opens a client session from `config`: `Err` when it cannot connect.
async fn client(config: zenoh::Config) -> zenoh::Result<Session> {
    within(zenoh::open(config)).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_role_connects_to_the_router_over_mutual_tls_on_either_link() {
    for link in LINKS {
        let dir = tempfile::tempdir().unwrap();
        deployment(dir.path(), link);
        let _router = router(dir.path()).await;
        for role in Role::ALL {
            let session = client(config(dir.path(), role.name())).await;
            assert!(
                session.is_ok(),
                "{link} {}: {:?}",
                role.name(),
                session.err()
            );
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_policy_knows_each_client_by_its_certificate_on_either_link() {
    for link in LINKS {
        policy_knows_each_client(link).await;
    }
}

/// An observer's goals do not reach the controller over `link`, an
/// operator's do.
async fn policy_knows_each_client(link: &str) {
    let dir = tempfile::tempdir().unwrap();
    deployment(dir.path(), link);
    let _router = router(dir.path()).await;
    let controller = client(config(dir.path(), "controller")).await.unwrap();
    let operator = client(config(dir.path(), "operator")).await.unwrap();
    let observer = client(config(dir.path(), "observer")).await.unwrap();
    let goals = within(controller.declare_subscriber("strata/jvrc1/primitives/*/goal"))
        .await
        .unwrap();
    let key = "strata/jvrc1/primitives/right_hand/goal";
    // The operator's goal arrives (its subscription reaches the operator's
    // session through the router asynchronously: put until it does).
    within(async {
        loop {
            operator.put(key, "operator").await.unwrap();
            if let Ok(Ok(s)) =
                tokio::time::timeout(Duration::from_millis(100), goals.recv_async()).await
            {
                assert_eq!(s.payload().try_to_string().unwrap(), "operator");
                return;
            }
        }
    })
    .await;
    while goals.try_recv().ok().flatten().is_some() {}
    // The observer's goals do not, while the operator's that follow do.
    for _ in 0..5 {
        observer.put(key, "observer").await.unwrap();
    }
    operator.put(key, "after").await.unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut received = Vec::new();
    while let Ok(Some(s)) = goals.try_recv() {
        received.push(s.payload().try_to_string().unwrap().into_owned());
    }
    assert_eq!(received, ["after"], "{link}");
}
