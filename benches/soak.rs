//! The 60 s soak of issue 14 (item 7): `cargo bench --bench soak`, or
//! `cargo bench --bench soak -- --seconds 10` for a shorter one
//! (`--http-clients`, `--sse-subscribers`, `--publishers` and `--goal-rate`
//! change the load). The
//! controller runs JVRC-1 on the real-time clock (1 kHz); see
//! `tests/load/mod.rs` for the load. Prints the report and exits non-zero
//! when a target is missed: policy reaction p99 < 10 ms, no retreat missed,
//! no HTTP failure, no task died, torques finite and within limits,
//! resident memory growth < 10 MB.

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/load/mod.rs"]
mod load;

use std::time::Duration;

/// The value after `--name` on the command line, if any.
fn arg<T: std::str::FromStr>(name: &str) -> Option<T> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1)?.parse().ok())
}

fn main() {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .expect("a tokio runtime");
    let soak = load::Load::soak();
    let load = load::Load {
        duration: Duration::from_secs(arg("--seconds").unwrap_or(60)),
        http_clients: arg("--http-clients").unwrap_or(soak.http_clients),
        sse_subscribers: arg("--sse-subscribers").unwrap_or(soak.sse_subscribers),
        publishers: arg("--publishers").unwrap_or(soak.publishers),
        goal_rate: arg("--goal-rate").unwrap_or(soak.goal_rate),
        ..soak
    };
    let report = runtime.block_on(async {
        let system = load::system(strata_controller::Clock::RealTime).await;
        load::run(&system, &load).await
    });
    println!("{report}");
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
        .is_some_and(|t| t.non_finite_torques == 0 && t.max_torque_fraction <= 1.0 + 1e-12);
    if !torques_held {
        missed.push("torques all finite and within limits");
    }
    if report.rss_growth_kib() >= 10 * 1024 {
        missed.push("resident memory growth < 10 MB");
    }
    if missed.is_empty() {
        println!("every target held");
    } else {
        println!("missed: {}", missed.join(", "));
        std::process::exit(1);
    }
}
