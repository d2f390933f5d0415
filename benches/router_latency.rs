//! Goal put -> first torques computed with it, on loopback: the operator
//! straight to the controller (Zenoh peers over TCP), then through
//! `strata router` over mutual TLS with the generated deployment (issue 13,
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

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use strata_schemas::{PrimitiveStateMsg, TelemetryMsg, from_json_slice};
use strata_testkit::net::free_port;

/// Goals a second.
const GOAL_RATE: f64 = 500.0;
/// Longest wait for a process or a first message.
const PATIENCE: Duration = Duration::from_secs(60);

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
        .expect("strata starts");
    Running(child)
}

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

/// `strata controller` for JVRC-1 running `reach`, on `zenoh` (its flags).
fn controller(zenoh: &[&str], dir: &Path) -> Running {
    let robots = format!("{}/robots", env!("CARGO_MANIFEST_DIR"));
    let priority = rt_priority();
    let mut args = vec![
        "controller",
        "--robots",
        &robots,
        "--behaviour",
        "reach",
        "--rt-priority",
        &priority,
    ];
    args.extend_from_slice(zenoh);
    strata(&args, dir)
}

/// `config` opened, retried until its peer or router answers.
async fn open(config: zenoh::Config) -> zenoh::Session {
    let deadline = Instant::now() + PATIENCE;
    loop {
        if let Ok(s) = zenoh::open(config.clone()).await {
            return s;
        }
        assert!(Instant::now() < deadline, "no Zenoh session in 60 s");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Puts right-hand goals stamped with the client's clock for `seconds`
/// once the controller publishes the hand's state; the controller's
/// telemetry at the end.
async fn run(session: &zenoh::Session, seconds: f64) -> TelemetryMsg {
    let states = session
        .declare_subscriber("strata/jvrc1/primitives/right_hand/state")
        .await
        .unwrap();
    let telemetry = session
        .declare_subscriber("strata/jvrc1/telemetry")
        .await
        .unwrap();
    let start = tokio::time::timeout(PATIENCE, async {
        loop {
            let s = states.recv_async().await.unwrap();
            let m: PrimitiveStateMsg = from_json_slice(&s.payload().to_bytes()).unwrap();
            if m.rows == 3 {
                return [m.position[0], m.position[1], m.position[2]];
            }
        }
    })
    .await
    .expect("the hand's state within 60 s");
    // Undeclared: its queue, full, would hold up the session's receiving.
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

/// `strata deploy init` for a router on `port`, in `dir/deploy`.
fn deploy(dir: &Path, port: u16) -> PathBuf {
    let out = dir.join("deploy");
    let init = Command::new(env!("CARGO_BIN_EXE_strata"))
        .args([
            "deploy",
            "init",
            "--router",
            &format!("tls/127.0.0.1:{port}"),
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        init.status.success(),
        "{}",
        String::from_utf8_lossy(&init.stderr)
    );
    out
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

    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let direct = {
        let _controller = controller(&["--zenoh-listen", &endpoint], d);
        let mut config = zenoh::Config::default();
        config
            .insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
            .unwrap();
        config.insert_json5("listen/endpoints", "[]").unwrap();
        config
            .insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        let session = open(config).await;
        let t = run(&session, seconds).await;
        session.close().await.unwrap();
        t
    };

    let port = free_port();
    let out = deploy(d, port);
    let file = |name: &str| out.join(format!("{name}.json5")).display().to_string();
    let router_config = file("router");
    let _router = strata(&["router", "--config", &router_config], d);
    let deadline = Instant::now() + PATIENCE;
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            Instant::now() < deadline,
            "the router did not listen in 60 s"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let controller_config = file("controller");
    let _controller = controller(&["--zenoh-config", &controller_config], d);
    let session = open(zenoh::Config::from_file(file("operator")).unwrap()).await;
    let routed = run(&session, seconds).await;

    println!("goal put -> first torques with it, {seconds} s at {GOAL_RATE} Hz each (loopback)");
    row("direct (TCP, peers)", &direct);
    row("router (mutual TLS)", &routed);
    let target = routed.goal_latency_p99_ns < 2_000_000;
    println!(
        "  target p99 < 2 ms through the router: {}",
        if target { "met" } else { "missed" }
    );
}
