//! `strata deploy init`: writes the deployment folder and says what it
//! wrote; a folder in use, a bad router endpoint or a bad robot id is bad
//! input (exit code 2) with a message naming it.
mod cli_support;

use std::os::unix::fs::PermissionsExt;

use cli_support::{strata, text_report};

#[test]
fn deploy_init_writes_every_file_and_prints_them_and_the_next_steps() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("lab");
    let text = text_report(
        strata()
            .args(["deploy", "init", "--router", "quic/10.0.0.2:7447"])
            .args(["--robot", "jvrc1", "--robot", "talos", "--out"])
            .arg(&out),
    );
    assert!(
        text.contains("quic/10.0.0.2:7447") && text.contains("jvrc1, talos"),
        "{text}"
    );
    assert!(text.contains("next steps"), "{text}");
    assert!(text.contains("open UDP port 7447"), "{text}");
    for stem in [
        "ca",
        "router",
        "controller",
        "driver",
        "supervisor",
        "operator",
        "observer",
    ] {
        let key = out.join(format!("{stem}.key"));
        let mode = std::fs::metadata(&key).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "{}", key.display());
        assert!(out.join(format!("{stem}.pem")).is_file(), "{stem}.pem");
        assert!(text.contains(&format!("{stem}.key")), "{text}");
        if stem != "ca" {
            zenoh::Config::from_file(out.join(format!("{stem}.json5"))).unwrap();
        }
    }
}

#[test]
fn deploy_init_refuses_a_folder_that_is_not_empty_unless_forced() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("notes.txt"), "mine").unwrap();
    let out = strata()
        .args(["deploy", "init", "--out"])
        .arg(tmp.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("not empty") && err.contains("--force"),
        "{err}"
    );
    assert!(!tmp.path().join("ca.key").exists());
    text_report(
        strata()
            .args(["deploy", "init", "--force", "--out"])
            .arg(tmp.path()),
    );
    assert!(tmp.path().join("ca.key").exists());
}

#[test]
fn deploy_init_refuses_a_bad_router_or_robot_id_with_exit_code_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("lab");
    for (args, named) in [
        (["--router", "tcp/10.0.0.2:7447"], "tcp/10.0.0.2:7447"),
        (["--router", "tls/10.0.0.2"], "tls/10.0.0.2"),
        (["--robot", "JVRC-1"], "JVRC-1"),
    ] {
        let out = strata()
            .args(["deploy", "init"])
            .args(args)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains(named), "{err}");
        assert!(!out_dir.exists(), "nothing is written for {args:?}");
    }
}
