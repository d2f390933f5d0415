//! The external backend over real Zenoh sessions: a test-side fake robot
//! publishes `strata/<robot>/state` and receives `strata/<robot>/command`.
mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use common::*;
use strata_behaviours::BehaviourSpecExt;
use strata_control::Controller;
use strata_controller::realtime::{self, Sink};
use strata_controller::{Backend, ControllerHandle};
use strata_model::LoadedRobot;
use strata_schemas::keys::{self, Id};
use strata_schemas::{
    CommandMode, CommandMsg, EventMsg, JacobianMsg, RobotStateMsg, TelemetryMsg, Watchdog,
    from_json_slice,
};

struct Null;
impl Sink for Null {
    fn put(&mut self, _: &str, _: Vec<u8>) {}
}

/// JVRC-1 standing at rest, as the in-process simulator starts it.
fn standing_state() -> RobotStateMsg {
    let mut parts = realtime::split(&sim_config()).unwrap();
    parts.rt.cycle();
    parts.host.drain(&mut Null);
    parts.host.robot_state().unwrap()
}

/// Publishes the same state every millisecond with a growing stamp, until
/// the flag it returns clears.
fn fake_robot(session: zenoh::Session, state: RobotStateMsg) -> Arc<AtomicBool> {
    let run = Arc::new(AtomicBool::new(true));
    let running = run.clone();
    tokio::spawn(async move {
        let key = keys::state(&robot());
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        let mut stamp = 0.0;
        while running.load(Ordering::Acquire) {
            tick.tick().await;
            stamp += 0.001;
            let mut s = state.clone();
            s.stamp = stamp;
            let _ = session.put(&key, serde_json::to_vec(&s).unwrap()).await;
        }
    });
    run
}

/// A controller with the external backend on session `a`, once `b` sees
/// it alive.
async fn external_controller(a: &zenoh::Session, b: &zenoh::Session) -> ControllerHandle {
    let mut config = sim_config();
    config.backend = Backend::External;
    let handle = within(strata_controller::start(a.clone(), config))
        .await
        .unwrap();
    wait_alive(b).await;
    handle
}

#[tokio::test(flavor = "multi_thread")]
async fn a_fake_robot_gets_torques_for_its_states_and_damping_when_it_falls_silent() {
    let (a, b) = pair().await;
    let commands = subscribe(&b, keys::command(&robot())).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let handle = external_controller(&a, &b).await;
    let run = fake_robot(b.clone(), standing_state());

    let cmd: CommandMsg =
        next_where(&commands, |c: &CommandMsg| c.mode == CommandMode::Torque).await;
    assert_eq!(cmd.tau.len(), 44);
    assert!(cmd.stamp > 0.0);
    assert!(cmd.tau.iter().all(|t| t.is_finite()));
    // Gravity is held: the knees carry load.
    assert!(cmd.tau.iter().any(|t| t.abs() > 1.0));

    run.store(false, Ordering::Release);
    let e: EventMsg = next_where(&events, |e: &EventMsg| {
        matches!(e, EventMsg::Watchdog { .. })
    })
    .await;
    assert!(matches!(
        e,
        EventMsg::Watchdog {
            tripped: Watchdog::RobotState,
            ..
        }
    ));
    let _: CommandMsg =
        next_where(&commands, |c: &CommandMsg| c.mode == CommandMode::Damping).await;
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn the_jacobian_query_matches_controller_jacobians_at_the_robot_state() {
    let (a, b) = pair().await;
    let telemetry = subscribe(&b, keys::telemetry(&robot())).await;
    let handle = external_controller(&a, &b).await;
    let state = standing_state();
    let run = fake_robot(b.clone(), state.clone());
    // Every blend has settled (blend time 0.1 s).
    next_where(&telemetry, |t: &TelemetryMsg| {
        t.cycles > 400 && t.commanding
    })
    .await;

    let hand = Id::new("right_hand").unwrap();
    let body = get(&b, &keys::jacobian(&robot(), &hand), None)
        .await
        .unwrap();
    let j: JacobianMsg = from_json_slice(&body).unwrap();
    run.store(false, Ordering::Release);

    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let model = Arc::new(model);
    let mut c =
        Controller::new(model.clone(), Some(&collision), &reach().to_spec().unwrap()).unwrap();
    for _ in 0..400 {
        c.update(&state.q, &state.v, 0.001).unwrap();
    }
    let index = c.primitive_index("right_hand").unwrap();
    let expected = c.jacobians(index);
    assert_eq!(j.dof_names, model.dof_names);
    assert_eq!(j.rows.len(), expected.rows);
    let nv = model.nv;
    for r in 0..expected.rows {
        for k in 0..nv {
            let (got, want) = (j.jacobian[r][k], expected.jacobian[r * nv + k]);
            assert!((got - want).abs() < 1e-12, "J[{r}][{k}] {got} vs {want}");
            let (got, want) = (
                j.prioritized_jacobian[r][k],
                expected.prioritized[r * nv + k],
            );
            assert!((got - want).abs() < 1e-6, "J*[{r}][{k}] {got} vs {want}");
        }
    }
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_recorded_external_run_with_its_watchdog_replays_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("external.mcap");
    let (a, b) = pair().await;
    let mut config = sim_config();
    config.backend = Backend::External;
    config.record = Some(strata_controller::RecordConfig {
        path: path.clone(),
        ..Default::default()
    });
    let commands = subscribe(&b, keys::command(&robot())).await;
    let handle = within(strata_controller::start(a.clone(), config))
        .await
        .unwrap();
    wait_alive(&b).await;
    let run = fake_robot(b.clone(), standing_state());
    let _: CommandMsg = next_where(&commands, |c: &CommandMsg| c.mode == CommandMode::Torque).await;
    let goal = keys::goal(&robot(), &Id::new("right_hand").unwrap());
    within(b.put(goal, r#"{"position":[0.14,-0.368,0.84]}"#))
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    run.store(false, Ordering::Release);
    let _: CommandMsg =
        next_where(&commands, |c: &CommandMsg| c.mode == CommandMode::Damping).await;
    handle.shutdown().await;
    let report = strata_controller::replay(&path, None, "unknown").unwrap();
    assert!(report.identical, "{:?}", report.first_divergence);
    assert!(report.compared > 100, "{} compared", report.compared);
}
