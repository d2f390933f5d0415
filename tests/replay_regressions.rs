//! The regression suite of recorded runs (`tests/recordings/*.mcap`,
//! re-recorded by `cargo run --release -p strata-controller --example
//! record_regressions`): each replays bit for bit, so a change that moves a
//! torque bit fails here with the cycle and channel. `strata replay` reports
//! as JSON and exits 1 on a difference; the `mcap` package from PyPI and
//! Foxglove's TypeScript reader (`@mcap/core` from npm) read the files.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn recordings() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(workspace().join("tests/recordings"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    files
}

fn jvrc1() -> PathBuf {
    workspace().join("robots/jvrc1")
}

#[test]
fn every_recorded_run_replays_bit_for_bit() {
    let files = recordings();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "behaviour_switch",
            "joint_limits",
            "obstacle",
            "policy_retreat",
            "reach_teleop",
            "stand"
        ]
    );
    for file in &files {
        let report = strata_controller::replay(file, Some(&jvrc1()), "").unwrap();
        assert!(
            report.identical,
            "{} moved: {:?}",
            file.display(),
            report.first_divergence
        );
        assert!(
            report.cycles >= 200,
            "{}: {} cycles",
            file.display(),
            report.cycles
        );
        assert_eq!(report.max_abs_torque_difference, 0.0);
    }
}

/// `strata replay FILE --json`: its exit status and its report.
fn strata_replay(file: &Path) -> (Option<i32>, Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_strata"))
        .arg("replay")
        .arg(file)
        .arg("--json")
        .args(["--robots", &workspace().join("robots").to_string_lossy()])
        .output()
        .unwrap();
    let report = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code(), report)
}

/// Copies `from` to `to` with the 200th torque command's first torque
/// moved by one bit; returns that command's cycle (1 kHz).
fn move_one_torque_bit(from: &Path, to: &Path) -> u64 {
    let bytes = std::fs::read(from).unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(to).unwrap());
    let mut out = mcap::Writer::new(file).unwrap();
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = record {
            out.write_metadata(&m).unwrap();
        }
    }
    let (mut seen, mut cycle) = (0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let mut m = m.unwrap();
        if m.channel.topic == "strata/jvrc1/command" {
            if seen == 200 {
                let mut v: Value = serde_json::from_slice(&m.data).unwrap();
                let t = v["tau"][0].as_f64().unwrap();
                v["tau"][0] = f64::from_bits(t.to_bits() ^ 1).into();
                m.data = serde_json::to_vec(&v).unwrap().into();
                cycle = m.log_time / 1_000_000;
            }
            seen += 1;
        }
        out.write(&m).unwrap();
    }
    out.finish().unwrap();
    cycle
}

#[test]
fn strata_replay_reports_as_json_and_exits_1_with_the_cycle_and_channel_of_a_moved_bit() {
    let stand = workspace().join("tests/recordings/stand.mcap");
    let (code, report) = strata_replay(&stand);
    assert_eq!(code, Some(0), "{report}");
    assert_eq!(report["identical"], true);
    assert_eq!(report["first_divergence"], Value::Null);
    assert_eq!(report["max_abs_torque_difference"], 0.0);
    assert!(report["cycles"].as_u64().unwrap() >= 200);
    assert!(report["cycles_per_second"].as_f64().unwrap() > 0.0);

    let dir = tempfile::tempdir().unwrap();
    let moved = dir.path().join("moved.mcap");
    let cycle = move_one_torque_bit(&stand, &moved);
    let (code, report) = strata_replay(&moved);
    assert_eq!(code, Some(1), "{report}");
    assert_eq!(report["identical"], false);
    let d = &report["first_divergence"];
    assert_eq!(d["cycle"], cycle);
    assert_eq!(d["channel"], "strata/jvrc1/command");
    assert_eq!(d["field"], "tau[0]");
}

/// `dir`, once `ready` says it holds what `install` (a package manager's
/// command) puts there; `None`, having said SKIPPED, when it cannot be
/// installed.
fn installed(dir: PathBuf, ready: fn(&Path) -> bool, mut install: Command) -> Option<PathBuf> {
    if ready(&dir) {
        return Some(dir);
    }
    match install.output() {
        Ok(o) if o.status.success() => Some(dir),
        Ok(o) => {
            println!(
                "SKIPPED: {install:?} failed: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            None
        }
        Err(e) => {
            println!("SKIPPED: {install:?} cannot run ({e})");
            None
        }
    }
}

/// Where the `mcap` package from PyPI (pinned, with its zstd and lz4
/// readers) is installed for the tests, once per machine.
fn python_mcap() -> Option<PathBuf> {
    let dir = strata_testkit::published::cache_dir().join("python-mcap-1.6.0");
    let mut pip = Command::new("python3");
    pip.args(["-m", "pip", "install", "-q", "--target"])
        .arg(&dir)
        .arg("mcap==1.6.0");
    installed(dir, |d| d.join("mcap").is_dir(), pip)
}

/// Checks a reader's summary of `file` (the JSON of `tools/mcap_summary.py`
/// or `tools/mcap_info.mjs`) against the file as the `mcap` crate reads it.
fn check_summary(file: &Path, summary: &Value) {
    assert_eq!(summary["profile"], "strata");
    let meta = &summary["metadata"]["strata"];
    assert_eq!(meta["robot"], "jvrc1");
    assert_eq!(meta["rate"], "1000");
    let bytes = std::fs::read(file).unwrap();
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_default() += 1;
    }
    let channels = summary["channels"].as_object().unwrap();
    assert_eq!(channels.len(), counts.len());
    for (topic, n) in &counts {
        let c = &channels[topic];
        assert_eq!(c["messages"], *n, "{topic}");
        assert_eq!(c["message_encoding"], "json", "{topic}");
        assert_eq!(c["schema_encoding"], "jsonschema", "{topic}");
    }
    for (topic, schema) in [
        ("strata/jvrc1/state", "robot_state"),
        ("strata/jvrc1/command", "command"),
        ("strata/jvrc1/behaviour", "behaviour"),
        ("strata/jvrc1/telemetry", "telemetry"),
        ("strata/jvrc1/primitives/right_hand/goal", "goal"),
        (
            "strata/jvrc1/primitives/right_hand/state",
            "primitive_state",
        ),
    ] {
        assert_eq!(channels[topic]["schema"], schema, "{topic}");
    }
}

/// Runs a reader's summary command; its JSON.
fn summary_of(mut command: Command) -> Value {
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_mcap_package_from_pypi_reads_the_channels_schemas_and_message_counts_of_a_recording() {
    let Some(site) = python_mcap() else { return };
    let file = workspace().join("tests/recordings/behaviour_switch.mcap");
    let mut python = Command::new("python3");
    python
        .arg(workspace().join("tools/mcap_summary.py"))
        .arg(&file)
        .env("PYTHONPATH", &site);
    check_summary(&file, &summary_of(python));
}

/// Where Foxglove's TypeScript reader (`@mcap/core`, pinned, and `fzstd`
/// for its zstd chunks) is installed from npm for the tests, once per
/// machine.
fn node_mcap() -> Option<PathBuf> {
    let dir = strata_testkit::published::cache_dir().join("node-mcap-core-2.2.2");
    let mut npm = Command::new("npm");
    npm.args(["install", "--silent", "--no-audit", "--no-fund", "--prefix"])
        .arg(&dir)
        .args(["@mcap/core@2.2.2", "fzstd@0.1.1"]);
    installed(
        dir,
        |d| d.join("node_modules/@mcap/core").is_dir() && d.join("node_modules/fzstd").is_dir(),
        npm,
    )
}

#[test]
fn foxglove_s_typescript_reader_opens_a_recording_through_its_summary_index() {
    let Some(modules) = node_mcap() else { return };
    let file = workspace().join("tests/recordings/behaviour_switch.mcap");
    let mut node = Command::new("node");
    node.arg(workspace().join("tools/mcap_info.mjs"))
        .arg(&file)
        .env("MCAP_NODE_MODULES", &modules);
    let summary = summary_of(node);
    check_summary(&file, &summary);
    assert_eq!(summary["read"], summary["messages"], "{summary}");
    assert!(summary["chunks"].as_u64().unwrap() >= 1);
}

#[test]
fn strata_replay_plays_a_recording_to_the_rerun_view() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("stand.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_strata"))
        .arg("replay")
        .arg(workspace().join("tests/recordings/stand.mcap"))
        .args(["--robots", &workspace().join("robots").to_string_lossy()])
        .arg("--rerun-save")
        .arg(&rrd)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000, "{stderr}");
    let stat = |name: &str| {
        stderr
            .split(&format!("{name}: "))
            .nth(1)
            .and_then(|s| s.split([',', ' ']).next())
            .and_then(|n| n.parse::<u64>().ok())
            .unwrap_or(0)
    };
    // The view logs poses at its own rate (0.22 s of robot time here).
    assert!(stat("robot_poses") >= 5, "{stderr}");
    assert!(stat("primitive_states") >= 100, "{stderr}");
    assert_eq!(stat("dropped"), 0, "{stderr}");
}
