//! `--record` and `strata replay`: a run on the in-process simulator with
//! goals, gains, obstacles and a behaviour switch over Zenoh, recorded,
//! then replayed bit for bit; a recording whose torque moved by one bit is
//! caught at its cycle and channel; a file that cannot be created is
//! refused at start (`record_write_error.rs`: one that fails later).

mod common;

use std::path::Path;
use std::time::Duration;

use common::{controller, reach, robot, sim_config, within};
use strata_controller::{ControllerHandle, RecordConfig, replay};
use strata_schemas::keys::{self, Id};
use zenoh::Session;

const REVISION: &str = "test-revision";

fn hand() -> Id {
    Id::new("right_hand").unwrap()
}

fn record_to(path: &Path) -> RecordConfig {
    RecordConfig {
        path: path.to_path_buf(),
        git_revision: REVISION.into(),
        ..RecordConfig::default()
    }
}

/// Waits until the loop has run `n` cycles.
async fn run_until(handle: &ControllerHandle, n: u64) {
    within(async {
        while handle.stats().cycles < n {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await;
}

async fn get(client: &Session, key: &str, body: Vec<u8>) {
    let replies = within(client.get(key).payload(body)).await.unwrap();
    let reply = within(replies.recv_async()).await.unwrap();
    assert!(reply.result().is_ok(), "{key} refused");
}

/// A run with every kind of input, recorded to `path`.
async fn recorded_run(path: &Path) {
    let mut config = sim_config();
    config.record = Some(record_to(path));
    let (handle, _a, b) = controller(config).await;
    let goal = keys::goal(&robot(), &hand());
    run_until(&handle, 200).await;
    for (i, x) in [0.02, 0.04, 0.06].iter().enumerate() {
        let payload = format!(r#"{{"position":[{},-0.368,0.85]}}"#, 0.3 + x);
        within(b.put(goal.clone(), payload)).await.unwrap();
        run_until(&handle, 300 + 100 * i as u64).await;
    }
    within(b.put(keys::gains(&robot(), &hand()), r#"{"stiffness":150}"#))
        .await
        .unwrap();
    within(b.put(
        keys::obstacles(&robot()),
        r#"[{"type":"sphere","center":[0.6,-0.6,1.2],"radius":0.05}]"#,
    ))
    .await
    .unwrap();
    run_until(&handle, 700).await;
    let mut next = reach();
    next.name = "reach_again".into();
    get(
        &b,
        &keys::behaviour(&robot()),
        serde_json::to_vec(&next).unwrap(),
    )
    .await;
    run_until(&handle, 1100).await;
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_recorded_run_replays_bit_for_bit_and_twice_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    recorded_run(&path).await;
    let report = replay(&path, None, REVISION).unwrap();
    assert!(report.identical, "{:?}", report.first_divergence);
    assert!(report.cycles >= 1100, "{} cycles", report.cycles);
    assert!(
        report.compared > 1000,
        "{} messages compared",
        report.compared
    );
    assert_eq!(report.max_abs_torque_difference, 0.0);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    assert_eq!(replay(&path, None, REVISION).unwrap(), report);
}

#[tokio::test(flavor = "multi_thread")]
async fn another_revision_replays_with_a_warning_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    recorded_run(&path).await;
    let report = replay(&path, None, "other-revision").unwrap();
    assert!(report.identical, "{:?}", report.first_divergence);
    assert_eq!(
        report.warnings,
        ["recorded at revision test-revision, replayed at other-revision"]
    );
}

/// Copies the recording at `from` to `to`, moving one torque of the
/// `n`-th command by one bit.
fn with_one_torque_bit_moved(from: &Path, to: &Path, n: usize) -> u64 {
    let bytes = std::fs::read(from).unwrap();
    let mut out =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).unwrap())).unwrap();
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = record {
            out.write_metadata(&m).unwrap();
        }
    }
    let command = keys::command(&robot());
    let (mut seen, mut moved_at) = (0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let mut m = m.unwrap();
        if m.channel.topic == command {
            if seen == n {
                let mut v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                let t = v["tau"][3].as_f64().unwrap();
                v["tau"][3] = f64::from_bits(t.to_bits() + 1).into();
                m.data = serde_json::to_vec(&v).unwrap().into();
                moved_at = m.log_time;
            }
            seen += 1;
        }
        out.write(&m).unwrap();
    }
    out.finish().unwrap();
    moved_at
}

#[tokio::test(flavor = "multi_thread")]
async fn a_torque_moved_by_one_bit_fails_the_replay_with_its_cycle_and_channel() {
    let dir = tempfile::tempdir().unwrap();
    let (path, moved) = (dir.path().join("run.mcap"), dir.path().join("moved.mcap"));
    recorded_run(&path).await;
    let log_time = with_one_torque_bit_moved(&path, &moved, 500);
    let report = replay(&moved, None, REVISION).unwrap();
    assert!(!report.identical);
    let d = report.first_divergence.unwrap();
    assert_eq!(d.channel, keys::command(&robot()));
    assert_eq!(d.field, "tau[3]");
    assert_eq!(d.cycle, log_time / 1_000_000);
    assert!(report.max_abs_torque_difference > 0.0);
    assert!(report.max_abs_torque_difference < 1e-9);
}

#[test]
fn an_unwritable_recording_file_is_refused_at_start_with_its_path() {
    let mut config = sim_config();
    config.record = Some(record_to(Path::new("/no/such/dir/run.mcap")));
    let err = strata_controller::realtime::split(&config).err().unwrap();
    let text = err.to_string();
    assert!(text.contains("/no/such/dir/run.mcap"), "{text}");
}
