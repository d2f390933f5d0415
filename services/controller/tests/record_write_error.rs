//! A recording whose file stops taking writes mid-run (here the process's
//! file-size limit, `RLIMIT_FSIZE`, as a full disk would) stops with an
//! event saying why, and the control loop goes on commanding. Its own test
//! binary: the limit is the whole process's.

mod common;

use std::time::Duration;

use common::{controller, robot, sim_config, subscribe, within};
use strata_controller::RecordConfig;
use strata_schemas::keys;
use strata_schemas::{EventMsg, from_json_slice};

/// Bytes a file of this process may grow to.
const FILE_LIMIT: u64 = 256 * 1024;

#[tokio::test(flavor = "multi_thread")]
async fn a_recording_that_cannot_write_stops_with_an_event_and_the_loop_goes_on() {
    // SAFETY: plain system calls on this process's own signal disposition
    // and limits; a write past the limit then fails with EFBIG instead of
    // raising SIGXFSZ.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
        let limit = libc::rlimit {
            rlim_cur: FILE_LIMIT,
            rlim_max: FILE_LIMIT,
        };
        assert_eq!(libc::setrlimit(libc::RLIMIT_FSIZE, &limit), 0);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut config = sim_config();
    config.record = Some(RecordConfig {
        path: path.clone(),
        ..RecordConfig::default()
    });
    let (handle, _a, b) = controller(config).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let reason = within(async {
        loop {
            let s = events.recv_async().await.unwrap();
            if let Ok(EventMsg::Recording { reason, .. }) = from_json_slice(&s.payload().to_bytes())
            {
                return reason;
            }
        }
    })
    .await;
    assert!(reason.contains("File too large"), "{reason}");
    let cycles = handle.stats().cycles;
    within(async {
        while handle.stats().cycles < cycles + 500 {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await;
    assert!(handle.stats().commanding, "the loop stopped commanding");
    let report = handle.shutdown().await;
    assert!(report.ramped);
    assert!(std::fs::metadata(&path).unwrap().len() <= FILE_LIMIT);
}
