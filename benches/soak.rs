//! The 60 s soak of issue 14 (item 7): `cargo bench --bench soak`, or
//! `cargo bench --bench soak -- --seconds 10` for a shorter one
//! (`--http-clients`, `--sse-subscribers`, `--publishers` and `--goal-rate`
//! change the load). See `tests/load/mod.rs` for the load.
//!
//! The services run as they are deployed: `strata up` (JVRC-1 on the
//! real-time clock at 1 kHz, the controller and the supervisor) in a child
//! process, its loop under `SCHED_FIFO` priority 80 (`--rt-priority 0`
//! keeps the normal scheduler; a refusal is printed and the loop runs
//! anyway). The load comes from this process at nice 10 (`--load-nice`):
//! on a machine of two cores the clients would otherwise take the
//! service's CPU, as they would not from the other hosts they run on in a
//! lab. Reactions are still timed here, on the clients' side, so a starved
//! client only makes them look slower. Resident memory is the service's.
//!
//! Prints the report and exits non-zero when a target is missed: policy
//! reaction p99 < 10 ms, no retreat missed, no HTTP failure, no task died,
//! torques finite and within limits, the robot still standing, resident
//! memory growth < 10 MB.

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/load/mod.rs"]
mod load;

use std::net::SocketAddr;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use strata_testkit::net::free_port;

/// The value after `--name` on the command line, if any.
fn arg<T: std::str::FromStr>(name: &str) -> Option<T> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1)?.parse().ok())
}

/// `strata up` in a child process, its output in a log file.
struct Service {
    child: Child,
    http: SocketAddr,
    zenoh: String,
    log: std::path::PathBuf,
    _dir: tempfile::TempDir,
}

impl Service {
    fn spawn(robots: &Path, rt_priority: u8) -> Service {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let http = SocketAddr::from(([127, 0, 0, 1], free_port()));
        let zenoh = format!("tcp/127.0.0.1:{}", free_port());
        let log = dir.path().join("strata-up.log");
        let out = std::fs::File::create(&log).expect("the service's log");
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_strata"));
        cmd.arg("up")
            .args(["--robot", "jvrc1", "--robots"])
            .arg(robots)
            .args(["--http", &http.to_string(), "--zenoh-listen", &zenoh])
            .arg("--state-dir")
            .arg(dir.path().join("state"));
        if rt_priority > 0 {
            cmd.args(["--rt-priority", &rt_priority.to_string()]);
        }
        let child = cmd
            .env(strata_supervisor::TOKEN_ENV, common::TOKEN)
            .stdin(Stdio::null())
            .stdout(out.try_clone().expect("the log, twice"))
            .stderr(out)
            .spawn()
            .expect("strata up starts");
        Service {
            child,
            http,
            zenoh,
            log,
            _dir: dir,
        }
    }

    /// Waits until the supervisor answers and sees the controller alive.
    async fn ready(&mut self, robots: &Path) -> common::System {
        let web = reqwest::Client::new();
        let healthz = format!("http://{}/healthz", self.http);
        let deadline = Instant::now() + Duration::from_secs(60);
        while !web
            .get(&healthz)
            .send()
            .await
            .is_ok_and(|r| r.status().is_success())
        {
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!(
                    "strata up ended ({status}); its log: {}",
                    self.log.display()
                );
            }
            assert!(
                Instant::now() < deadline,
                "strata up did not answer in 60 s"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let system = common::System::attach(robots, &self.zenoh, self.http).await;
        system.wait_alive_in_supervisor("jvrc1").await;
        system
    }

    /// Stops the service with ctrl-c (its ramp to damping and shutdown),
    /// killing it if it has not ended after 10 s.
    fn stop(mut self) {
        let pid = self.child.id() as libc::pid_t;
        // SAFETY: signals a child process this value owns and has not reaped.
        unsafe { libc::kill(pid, libc::SIGINT) };
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What the run missed of the targets, by name.
fn missed(report: &load::Report) -> Vec<&'static str> {
    let mut missed = Vec::new();
    if report.reaction_ms(0.99).is_none_or(|p99| p99 >= 10.0) {
        missed.push("policy reaction p99 < 10 ms");
    }
    if report.retreats_missed > 0 {
        missed.push("every retreat answered");
    }
    if report.http_failed > 0 {
        missed.push("no HTTP failure");
    }
    if !(report.controller_alive && report.supervisor_healthy) {
        missed.push("no task died");
    }
    let torques_held = report
        .telemetry_end
        .as_ref()
        .is_some_and(|t| t.non_finite_torques == 0 && t.max_torque_fraction <= 1.0 + 1e-12);
    if !torques_held {
        missed.push("torques all finite and within limits");
    }
    if !report.standing() {
        missed.push("the robot still standing");
    }
    if report.rss_growth_kib() >= 10 * 1024 {
        missed.push("resident memory growth < 10 MB");
    }
    missed
}

fn main() {
    let soak = load::Load::soak();
    let load = load::Load {
        duration: Duration::from_secs(arg("--seconds").unwrap_or(60)),
        http_clients: arg("--http-clients").unwrap_or(soak.http_clients),
        sse_subscribers: arg("--sse-subscribers").unwrap_or(soak.sse_subscribers),
        publishers: arg("--publishers").unwrap_or(soak.publishers),
        goal_rate: arg("--goal-rate").unwrap_or(soak.goal_rate),
        ..soak
    };
    let robots = common::repo_robots();
    let mut service = Service::spawn(&robots, arg("--rt-priority").unwrap_or(80));
    let nice: i32 = arg("--load-nice").unwrap_or(10);
    // Before any thread of this process starts, so that all of them (the
    // runtime's, Zenoh's) inherit it; the service started before keeps 0.
    // SAFETY: sets the calling thread's nice value; no pointers involved.
    if unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, nice) } != 0 {
        eprintln!(
            "the load runs at nice 0: {}",
            std::io::Error::last_os_error()
        );
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("a tokio runtime");
    let pid = service.child.id();
    let report = runtime.block_on(async {
        let system = service.ready(&robots).await;
        load::run(&system, &load, pid).await
    });
    let log = std::fs::read_to_string(&service.log).unwrap_or_default();
    service.stop();
    if let Some(line) = log.lines().find(|l| l.trim_start().starts_with("loop")) {
        println!("service: {}", line.trim());
    }
    println!("{report}");
    let missed = missed(&report);
    if missed.is_empty() {
        println!("every target held");
    } else {
        println!("missed: {}", missed.join(", "));
        std::process::exit(1);
    }
}
