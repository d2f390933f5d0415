//! Goal put -> first torques computed with it, on loopback: the operator
//! straight to the controller (Zenoh peers over TCP), then through
//! `strata router` with the generated deployment, over each of its links:
//! QUIC (the default) and TLS over TCP, both mutual TLS 1.3 (issue 13,
//! item 8; target p99 < 2 ms through the router).
//!
//! Each run spawns `strata controller` (JVRC-1 on the simulated robot,
//! `reach`, its loop under `SCHED_FIFO` 80 unless `--rt-priority 0`), puts
//! right-hand goals at 500 Hz for the run's length, each stamped with the
//! client's clock (the controller counts from that stamp to the cycle that
//! computes torques with the goal, on the same host clock), and reads the
//! controller's own median and p99 of that latency from its telemetry.
//!
//! `cargo bench --bench router_latency --no-default-features` runs 20 s
//! each; `-- --seconds N` changes it.

#[path = "../tests/deployed/mod.rs"]
mod deployed;

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use deployed::{controller, deploy_over, hand, latest, open, open_config, router};
use strata_schemas::{TelemetryMsg, from_json_slice};
use strata_testkit::net::free_port;

/// Goals a second.
const GOAL_RATE: f64 = 500.0;

fn seconds() -> f64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(20.0)
}

fn rt_priority() -> String {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == "--rt-priority")
        .and_then(|i| args.get(i + 1).cloned())
        .unwrap_or_else(|| "80".into())
}

/// Puts right-hand goals stamped with the client's clock for `seconds`
/// once the controller publishes the hand's state; the controller's
/// telemetry at the end.
async fn run(session: &zenoh::Session, seconds: f64) -> TelemetryMsg {
    let states = latest(session, "strata/jvrc1/primitives/right_hand/state").await;
    let telemetry = session
        .declare_subscriber("strata/jvrc1/telemetry")
        .await
        .unwrap();
    let start = hand(&states).await;
    states.undeclare().await.unwrap();
    let key = "strata/jvrc1/primitives/right_hand/goal";
    let publisher = session.declare_publisher(key).await.unwrap();
    let period = Duration::from_secs_f64(1.0 / GOAL_RATE);
    let mut tick = tokio::time::interval(period);
    let t0 = Instant::now();
    let mut sent = 0u64;
    while t0.elapsed().as_secs_f64() < seconds {
        sent += 1;
        tick.tick().await;
        let phase = t0.elapsed().as_secs_f64() * std::f64::consts::TAU * 0.25;
        let goal = [
            start[0] + 0.03 * phase.cos() - 0.03,
            start[1] + 0.03 * phase.sin(),
            start[2],
        ];
        let since_epoch = SystemTime::now().duration_since(UNIX_EPOCH).unwrap();
        let stamp = zenoh::time::Timestamp::new(since_epoch.into(), session.zid().into());
        let payload = serde_json::json!({ "position": goal }).to_string();
        publisher.put(payload).timestamp(stamp).await.unwrap();
    }
    println!("  {sent} goals put in {seconds} s");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let mut last = None;
    while let Ok(Some(s)) = telemetry.try_recv() {
        last = Some(s);
    }
    let s = match last {
        Some(s) => s,
        None => telemetry.recv_async().await.unwrap(),
    };
    from_json_slice(&s.payload().to_bytes()).unwrap()
}

fn row(name: &str, t: &TelemetryMsg) {
    println!(
        "  {name:<22} median {:>7.1} us  p99 {:>7.1} us  over {} goals applied, {} coalesced ({} deadline misses)",
        t.goal_latency_median_ns as f64 / 1e3,
        t.goal_latency_p99_ns as f64 / 1e3,
        t.goals_applied,
        t.inputs_coalesced,
        t.deadline_misses
    );
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let seconds = seconds();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();

    let priority = rt_priority();
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let direct = {
        let _controller = controller(
            &["--zenoh-listen", &endpoint, "--rt-priority", &priority],
            d,
        );
        let mut config = zenoh::Config::default();
        config
            .insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
            .unwrap();
        config.insert_json5("listen/endpoints", "[]").unwrap();
        config
            .insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        let session = open_config(config).await;
        let t = run(&session, seconds).await;
        session.close().await.unwrap();
        t
    };

    let quic = routed(d, "quic", &priority, seconds).await;
    let tls = routed(d, "tls", &priority, seconds).await;

    println!("goal put -> first torques with it, {seconds} s at {GOAL_RATE} Hz each (loopback)");
    row("direct (TCP, peers)", &direct);
    row("router (QUIC, mTLS)", &quic);
    row("router (TLS, mTLS)", &tls);
    let target = quic.goal_latency_p99_ns < 2_000_000;
    println!(
        "  target p99 < 2 ms through the router (QUIC, the default): {}",
        if target { "met" } else { "missed" }
    );
}

/// A deployment over `link` (`quic` or `tls`) in `d/<link>`, its router and
/// controller: the controller's telemetry after a run of the operator's
/// goals through the router.
async fn routed(d: &std::path::Path, link: &str, priority: &str, seconds: f64) -> TelemetryMsg {
    let (out, _) = deploy_over(&d.join(link), link);
    let _router = router(&out, d).await;
    let controller_config = deployed::role(&out, "controller");
    let _controller = controller(
        &[
            "--zenoh-config",
            &controller_config,
            "--rt-priority",
            priority,
        ],
        d,
    );
    let session = open(&out, "operator").await;
    let telemetry = run(&session, seconds).await;
    session.close().await.unwrap();
    telemetry
}
