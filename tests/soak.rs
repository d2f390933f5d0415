//! The short soak of the test suite (issue 14, item 7): the properties of
//! `cargo bench --bench soak` (60 s) under a shorter, lighter load on the
//! simulated clock. Reaction times are printed, not asserted: a debug
//! build on a loaded machine says nothing about them.

mod common;
mod load;

use std::time::Duration;

use common::{System, behaviour, repo_robots};
use load::{Load, Report};
use strata_schemas::keys::Id;

/// JVRC-1's controller (in-process simulator on the simulated clock) and
/// the supervisor, on a loopback router.
async fn system() -> System {
    let robots = repo_robots();
    let mut system = System::start(&robots, &[]).await;
    let mut cfg = strata_controller::ControllerConfig::new(
        Id::new("jvrc1").unwrap(),
        robots.join("jvrc1"),
        behaviour(&robots, "jvrc1", "stand"),
    );
    cfg.backend = strata_controller::Backend::InProcess {
        sim: strata_sim::SimConfig::default(),
        clock: strata_controller::Clock::Simulated,
    };
    let controller = system.start_controller_with(cfg).await;
    system.controllers.push(Some(controller));
    system.wait_alive_in_supervisor("jvrc1").await;
    system
}

fn assert_held(report: &Report, load: &Load) {
    assert!(report.controller_alive, "the controller died\n{report}");
    assert!(report.supervisor_healthy, "the supervisor died\n{report}");
    assert_eq!(
        report.retreats_missed, 0,
        "a retreat did not come\n{report}"
    );
    assert!(report.retreats_asked >= 2, "{report}");
    assert!(report.standing(), "the robot fell\n{report}");
    assert_eq!(report.http_failed, 0, "{report}");
    assert!(report.http_ok > 0, "{report}");
    assert_eq!(report.sse_events.len(), load.sse_subscribers);
    assert!(
        report.sse_events[0] >= report.retreats_asked,
        "every subscriber sees every policy event\n{report}"
    );
    assert!(report.malformed_sent > 0 && report.goals_sent > 10 * report.malformed_sent / 2);
    let end = report.telemetry_end.expect("telemetry during the run");
    assert!(
        end.commanding,
        "the controller still commands torques\n{report}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn under_a_goal_flood_http_and_sse_load_the_retreat_policy_still_acts() {
    let system = system().await;
    let load = Load {
        duration: Duration::from_secs(4),
        http_clients: 10,
        http_pause: Duration::from_millis(50),
        sse_subscribers: 4,
        publishers: 2,
        goal_rate: 2_000.0,
        ..Load::soak()
    };
    let report = load::run(&system, &load, std::process::id()).await;
    println!("{report}");
    assert_held(&report, &load);
}
