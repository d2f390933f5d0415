//! Re-records the regression suite of recorded runs (`tests/recordings/`,
//! replayed bit for bit by `tests/replay_regressions.rs`): JVRC-1 on the
//! in-process simulator with the simulated clock, driven over Zenoh on
//! loopback. Run it when a change is meant to move recorded behaviour, and
//! say why in the commit:
//!
//! ```text
//! cargo run --release -p strata-controller --example record_regressions [RUN ...]
//! ```
//!
//! With run names (`obstacle`), only those are re-recorded.
//!
//! Each run is 0.2-0.3 s of robot time at 1 kHz; the inputs are sent at
//! given cycles (the cycle that consumes each is the loop's, and is
//! recorded). The files are then rewritten at zstd level 19 (about a fifth
//! smaller than the live recording's level), messages unchanged.

use std::path::{Path, PathBuf};
use std::time::Duration;

use strata_controller::{Backend, Clock, ControllerConfig, ControllerHandle, RecordConfig};
use strata_schemas::keys::{self, Id};
use strata_schemas::{BehaviourSpec, from_json_slice};
use strata_sim::SimConfig;
use zenoh::Session;

/// What a run sends, and at which cycle.
enum Send {
    /// A payload on a key.
    Put(String, String),
    /// A query with a payload (behaviour, actions).
    Query(String, String),
}

struct Run {
    name: &'static str,
    behaviour: &'static str,
    cycles: u64,
    script: Vec<(u64, Send)>,
}

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn robot() -> Id {
    Id::new("jvrc1").expect("an id")
}

fn behaviour(name: &str) -> BehaviourSpec {
    let path = workspace().join(format!("robots/jvrc1/behaviours/{name}.json"));
    from_json_slice(&std::fs::read(path).expect("a shipped behaviour")).expect("a behaviour")
}

fn hand_goal(p: [f64; 3], continuous: bool) -> Send {
    let key = keys::goal(&robot(), &Id::new("right_hand").expect("an id"));
    Send::Put(
        key,
        format!(
            r#"{{"position":[{},{},{}],"continuous":{continuous}}}"#,
            p[0], p[1], p[2]
        ),
    )
}

/// Stiffer right-hand gains: the arm reaches its limits sooner.
fn stiff_hand() -> Send {
    let key = keys::gains(&robot(), &Id::new("right_hand").expect("an id"));
    Send::Put(key, r#"{"stiffness":400}"#.into())
}

fn sphere(center: [f64; 3]) -> Send {
    Send::Put(
        keys::obstacles(&robot()),
        format!(
            r#"[{{"type":"sphere","center":[{},{},{}],"radius":0.06}}]"#,
            center[0], center[1], center[2]
        ),
    )
}

fn runs() -> Vec<Run> {
    let teleop = (0..15)
        .map(|i| {
            let x = 0.3 + 0.004 * i as f64;
            (30 + 8 * i, hand_goal([x, -0.368, 0.85], true))
        })
        .collect();
    let approach = (0..10)
        .map(|i| (30 + 20 * i, sphere([0.12, -0.7 + 0.02 * i as f64, 0.84])))
        .collect();
    let reach = serde_json::to_string(&behaviour("reach")).expect("JSON");
    let retreat = r#"{"policy":"retreat","goals":[{"primitive":"right_hand","goal":{"position":[0.3,-0.368,0.85]}}]}"#;
    vec![
        Run {
            name: "stand",
            behaviour: "stand",
            cycles: 200,
            script: Vec::new(),
        },
        Run {
            name: "reach_teleop",
            behaviour: "reach",
            cycles: 260,
            script: teleop,
        },
        Run {
            name: "joint_limits",
            behaviour: "reach",
            cycles: 400,
            script: vec![
                (20, stiff_hand()),
                (30, hand_goal([0.6, -0.368, 0.7], false)),
            ],
        },
        Run {
            name: "obstacle",
            behaviour: "reach",
            cycles: 250,
            script: approach,
        },
        Run {
            name: "behaviour_switch",
            behaviour: "stand",
            cycles: 300,
            script: vec![
                (50, Send::Query(keys::behaviour(&robot()), reach)),
                (270, hand_goal([0.32, -0.368, 0.9], false)),
            ],
        },
        Run {
            name: "policy_retreat",
            behaviour: "reach",
            cycles: 250,
            script: vec![
                (30, hand_goal([1.2, -0.368, 0.85], false)),
                (150, Send::Query(keys::actions(&robot()), retreat.into())),
            ],
        },
    ]
}

async fn until_cycle(handle: &ControllerHandle, n: u64) {
    while handle.stats().cycles < n {
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
}

async fn send(client: &Session, what: &Send) {
    match what {
        Send::Put(key, payload) => client.put(key, payload.as_str()).await.expect("a put"),
        Send::Query(key, payload) => {
            let replies = client
                .get(key)
                .payload(payload.as_str())
                .await
                .expect("a query");
            let reply = replies.recv_async().await.expect("a reply");
            assert!(reply.result().is_ok(), "{key} refused");
        }
    }
}

async fn record(run: &Run, dir: &Path, revision: &str) {
    let path = dir.join(format!("{}.mcap", run.name));
    let mut config = ControllerConfig::new(
        robot(),
        workspace().join("robots/jvrc1"),
        behaviour(run.behaviour),
    );
    config.backend = Backend::InProcess {
        sim: SimConfig::default(),
        clock: Clock::Simulated,
    };
    // A short ramp: the files stay small.
    config.shutdown_ramp = Duration::from_millis(20);
    config.record = Some(RecordConfig {
        path: path.clone(),
        behaviour_files: vec![PathBuf::from(format!(
            "robots/jvrc1/behaviours/{}.json",
            run.behaviour
        ))],
        options: [("regression".to_string(), run.name.to_string())].into(),
        git_revision: revision.to_string(),
    });
    let (a, b) = strata_testkit::net::pair().await;
    let handle = strata_controller::start(a, config)
        .await
        .expect("a controller");
    for (cycle, what) in &run.script {
        until_cycle(&handle, *cycle).await;
        send(&b, what).await;
    }
    until_cycle(&handle, run.cycles).await;
    handle.shutdown().await;
    recompress(&path);
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    println!("{}: {} KiB", path.display(), size / 1024);
}

/// Rewrites the recording at `path` at zstd level 19: the same metadata,
/// channels, schemas and messages (sequence and times included).
fn recompress(path: &Path) {
    let bytes = std::fs::read(path).expect("the recording");
    let file = std::io::BufWriter::new(std::fs::File::create(path).expect("the recording"));
    let mut out = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(19)
        .profile("strata")
        .create(file)
        .expect("a writer");
    for record in mcap::read::LinearReader::new(&bytes).expect("an MCAP file") {
        if let Ok(mcap::records::Record::Metadata(m)) = record {
            out.write_metadata(&m).expect("the metadata");
        }
    }
    for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        out.write(&message.expect("a message")).expect("a message");
    }
    out.finish().expect("the summary");
}

fn revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

#[tokio::main(flavor = "multi_thread")]
async fn main() {
    let dir = workspace().join("tests/recordings");
    std::fs::create_dir_all(&dir).expect("the recordings folder");
    let revision = revision();
    let only: Vec<String> = std::env::args().skip(1).collect();
    for run in runs() {
        if only.is_empty() || only.iter().any(|n| n == run.name) {
            record(&run, &dir, &revision).await;
        }
    }
}
