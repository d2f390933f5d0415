//! The slowest cycle of a deterministic run: the loop on a simulated clock
//! (cycles back to back, no network input) holding `reach` on the
//! in-process strata-sim, run several times. Every run computes the same
//! cycles on the same states, so a cycle that is slow because of what it
//! computes is slow in every run; a cycle slow in one run only was slowed
//! by the machine (preemption, a stalled virtual CPU).
//!
//! Prints each run's compute median/p99/max and the cycles over one period
//! (1 ms), then the cycles over a period in every run.
//!
//! `cargo bench -p strata-controller --bench worst_cycle` runs 3 x 60 000
//! cycles; `-- CYCLES RUNS` changes them.

mod common;

use std::collections::BTreeSet;
use std::time::Duration;

use common::Error;
use strata_controller::{Clock, start, zenoh_config};
use strata_schemas::keys;
use strata_schemas::{EventMsg, from_json_slice};

/// One run: the loop's report and the cycles that missed their deadline.
async fn run(cycles: u64) -> Result<(String, BTreeSet<u64>), Error> {
    let robot = common::robot()?;
    let mut config = common::reach_in_process(Clock::Simulated)?;
    // An event for every miss, with its cycle number.
    config.deadline_event_interval = Duration::ZERO;
    let session = zenoh::open(zenoh_config(&["tcp/127.0.0.1:0".into()], &[], None)?).await?;
    let events = session
        .declare_subscriber(keys::events(&robot))
        .with(zenoh::handlers::RingChannel::new(1 << 16))
        .await?;
    let handle = start(session.clone(), config).await?;
    while handle.stats().cycles < cycles {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let report = handle.shutdown().await;
    let mut missed = BTreeSet::new();
    while let Ok(Some(sample)) = events.try_recv() {
        if let Ok(EventMsg::DeadlineMiss { cycle, .. }) =
            from_json_slice::<EventMsg>(&sample.payload().to_bytes())
        {
            missed.insert(cycle);
        }
    }
    session.close().await?;
    Ok((report.to_string(), missed))
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> Result<(), Error> {
    let mut numbers = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse::<u64>().ok());
    let cycles = numbers.next().unwrap_or(60_000);
    let runs = numbers.next().unwrap_or(3).max(1);
    println!(
        "worst cycle: {runs} runs of {cycles} cycles, simulated clock, in-process strata-sim (JVRC-1), reach"
    );
    let mut every: Option<BTreeSet<u64>> = None;
    for i in 1..=runs {
        let (report, missed) = run(cycles).await?;
        println!("run {i}: {report}");
        println!("  cycles over 1 ms: {missed:?}");
        every = Some(match every {
            None => missed,
            Some(before) => before.intersection(&missed).copied().collect(),
        });
    }
    println!(
        "cycles over 1 ms in every run: {:?}",
        every.unwrap_or_default()
    );
    Ok(())
}
