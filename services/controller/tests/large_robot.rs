//! Issue 12: the loop's fixed buffers hold robots of 128 velocity
//! coordinates, and a larger robot is refused at load time with its size
//! and the limit's name, never a panic.
use std::path::Path;

use strata_controller::realtime::{self, MAX_NV};
use strata_controller::{Backend, ControllerConfig, ControllerError};
use strata_schemas::keys::Id;
use strata_schemas::{BehaviourSpec, from_json_slice};

/// A folder of its own under the temporary folder, removed on drop.
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("strata-large-robot-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fixed-base serial chain of `n` revolute joints (`robot.json` welds the
/// base), in `dir/chain/`.
fn chain_robot(dir: &Path, n: usize) -> std::path::PathBuf {
    let robot = dir.join("chain");
    std::fs::create_dir_all(&robot).unwrap();
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
        )
    };
    let mut urdf = String::from("<robot name=\"chain\">\n");
    urdf += &link("l0");
    for i in 1..=n {
        urdf += &link(&format!("l{i}"));
        urdf += &format!(
            r#"<joint name="j{i}" type="revolute"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.05"/><axis xyz="{}"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>"#,
            i - 1,
            if i % 2 == 0 { "0 1 0" } else { "1 0 0" }
        );
    }
    urdf += "</robot>\n";
    std::fs::write(robot.join("chain.urdf"), urdf).unwrap();
    std::fs::write(robot.join("robot.json"), r#"{"base": "fixed"}"#).unwrap();
    robot
}

/// A joint posture over every joint of the chain (the default: naming
/// them would pass a behaviour's own limit of 128 joints for the robot
/// beyond the loop buffers).
fn hold() -> BehaviourSpec {
    let json = r#"{"name": "hold", "levels": [{"name": "posture", "category": "posture", "primitives": [
            {"name": "posture", "kind": {"type": "joint_posture"}}]}]}"#;
    from_json_slice(json.as_bytes()).unwrap()
}

fn config(dir: &Path, n: usize) -> ControllerConfig {
    let mut config = ControllerConfig::new(Id::new("chain").unwrap(), chain_robot(dir, n), hold());
    config.backend = Backend::External;
    config
}

#[test]
fn a_robot_of_128_velocity_coordinates_loads_into_the_loop() {
    const { assert!(MAX_NV >= 128) };
    let dir = Scratch::new("fits");
    let parts = realtime::split(&config(&dir.0, 128)).unwrap();
    assert_eq!(
        parts.host.model().nv,
        128,
        "the base is welded by robot.json"
    );
}

#[test]
fn a_robot_beyond_the_loop_buffers_is_refused_with_its_size() {
    let dir = Scratch::new("too-large");
    let err = realtime::split(&config(&dir.0, MAX_NV + 1)).err().unwrap();
    assert!(
        matches!(err, ControllerError::TooManyDofs { nv, max, .. } if nv == MAX_NV + 1 && max == MAX_NV),
        "{err}"
    );
    let message = err.to_string();
    assert!(message.contains("chain.urdf"), "{message}");
    assert!(
        message.contains(&format!("{} velocity coordinates", MAX_NV + 1)),
        "{message}"
    );
    assert!(message.contains("MAX_NV"), "{message}");
}
