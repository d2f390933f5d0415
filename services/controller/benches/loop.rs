//! The control loop at 1 kHz in real time against the in-process simulator,
//! with every primitive's state published at 100 Hz and a teleoperation
//! stream of continuous right-hand goals at 500 Hz over Zenoh (loopback).
//! Reports cycle compute median/p99, period jitter p99, deadline misses and
//! the latency from a goal's `put` by the client to the first torques
//! computed with it (p99; every put carries its Zenoh timestamp, so the
//! loopback hop is included), plus the publications received.
//!
//! `cargo bench -p strata-controller --bench loop` runs 60 s;
//! `STRATA_BENCH_SECONDS=10` (or a number as the first argument) shortens it.
//! The loop asks for `SCHED_FIFO` priority 80 (`STRATA_BENCH_RT_PRIORITY`
//! changes it, `0` keeps the normal scheduler); what it got is printed.
//! `STRATA_BENCH_RECORD=FILE.mcap` records the run (`--record`): run it
//! with and without, back to back, to see what recording costs the loop.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use strata_controller::{Clock, start};
use strata_schemas::keys::{self, Id, PrimitiveTopic};

fn seconds() -> f64 {
    std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<f64>().ok())
        .or_else(|| std::env::var("STRATA_BENCH_SECONDS").ok()?.parse().ok())
        .unwrap_or(60.0)
}

fn rt_priority() -> Option<u8> {
    let p = std::env::var("STRATA_BENCH_RT_PRIORITY")
        .ok()
        .and_then(|p| p.parse::<u8>().ok())
        .unwrap_or(80);
    (p > 0).then_some(p)
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> Result<(), common::Error> {
    let duration = seconds();
    let robot = common::robot()?;
    let mut config = common::reach_in_process(Clock::RealTime)?;
    config.realtime_priority = rt_priority();
    let record = std::env::var_os("STRATA_BENCH_RECORD").map(std::path::PathBuf::from);
    config.record = record.clone().map(|path| strata_controller::RecordConfig {
        path,
        ..Default::default()
    });
    let (a, b) = strata_testkit::net::pair().await;

    let received = Arc::new(AtomicU64::new(0));
    let counter = received.clone();
    let _states = b
        .declare_subscriber(keys::every_primitive(&robot, PrimitiveTopic::State))
        .callback(move |_| {
            counter.fetch_add(1, Ordering::Relaxed);
        })
        .await?;
    let handle = start(a.clone(), config).await?;
    let scheduling = handle.scheduling().clone();
    let alive = b
        .liveliness()
        .declare_subscriber(keys::alive(&robot))
        .history(true)
        .await?;
    tokio::time::timeout(Duration::from_secs(30), alive.recv_async()).await??;

    let hand = Id::new("right_hand")?;
    let publisher = b.declare_publisher(keys::goal(&robot, &hand)).await?;
    let start_at = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_micros(2000));
    let mut sent = 0u64;
    while start_at.elapsed().as_secs_f64() < duration {
        tick.tick().await;
        let t = start_at.elapsed().as_secs_f64();
        // A 2 cm circle around the standing hand position.
        let (s, c) = (t * 2.0).sin_cos();
        let goal = serde_json::json!({
            "position": [0.115 + 0.02 * c, -0.368 + 0.02 * s, 0.84],
            "continuous": true
        });
        publisher
            .put(goal.to_string())
            .timestamp(b.new_timestamp())
            .await?;
        sent += 1;
    }
    let height = handle.robot_state().map(|s| s.q[2]).unwrap_or(f64::NAN);
    let report = handle.shutdown().await;
    let s = report.stats;
    println!("loop benchmark: {duration} s at 1 kHz, real time, in-process strata-sim (JVRC-1)");
    println!("  scheduling             {scheduling}");
    println!("  cycles                 {}", s.cycles);
    println!(
        "  compute median         {:.1} us",
        s.compute_median_ns as f64 / 1e3
    );
    println!(
        "  compute p99            {:.1} us",
        s.compute_p99_ns as f64 / 1e3
    );
    println!(
        "  compute max            {:.1} us",
        s.compute_max_ns as f64 / 1e3
    );
    println!(
        "  period jitter p99      {:.1} us",
        s.jitter_p99_ns as f64 / 1e3
    );
    println!("  deadline misses        {}", s.deadline_misses);
    println!(
        "  goal put -> torque p99 {:.1} us ({} goals applied of {sent} sent)",
        s.goal_latency_p99_ns as f64 / 1e3,
        s.goals_applied
    );
    println!(
        "  state publications     {} received",
        received.load(Ordering::Relaxed)
    );
    println!(
        "  dropped                {} inputs, {} outputs",
        s.dropped_inputs, s.dropped_outputs
    );
    println!("  pelvis height at end   {height:.3} m");
    if let Some(path) = record {
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!(
            "  recorded               {} ({:.1} MB)",
            path.display(),
            size as f64 / 1e6
        );
    }
    println!("{report}");
    Ok(())
}
