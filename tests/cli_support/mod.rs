//! What the `strata` CLI tests (`cli_model`, `cli_sim`) share: the built
//! binary run from the repository root, and a run that must succeed with a
//! JSON report on stdout.
//!
//! Not a test binary: each CLI test file includes it with `mod cli_support;`.

// Each CLI test file uses part of it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Output;

use assert_cmd::Command;
use serde_json::Value;

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `strata ...` run from the repository root.
pub fn strata() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_strata"));
    cmd.current_dir(repo());
    cmd
}

/// Runs `cmd`, which must succeed (its stderr is the failure message).
pub fn succeeded(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// [`succeeded`], its stdout read as JSON.
pub fn json_report(cmd: &mut Command) -> Value {
    serde_json::from_slice(&succeeded(cmd).stdout).unwrap()
}

/// [`succeeded`], its stdout as text.
pub fn text_report(cmd: &mut Command) -> String {
    String::from_utf8(succeeded(cmd).stdout).unwrap()
}
