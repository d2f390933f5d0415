//! The robots of `robots/`, loaded as the tests and benchmarks use them:
//! JVRC-1 with a floating base and its `collision.json`, the fixed-base arms
//! (planar3, xArm 7), and JVRC-1's standing configuration.

use std::path::{Path, PathBuf};

use strata_model::{LoadedRobot, Model, ModelBuilder, RobotCollision};

/// The repository root (where `robots/` is).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `robots/` folder.
pub fn robots_dir() -> PathBuf {
    repo_root().join("robots")
}

/// `robots/<name>`: the folder of robot `name`.
pub fn robot_dir(name: &str) -> PathBuf {
    robots_dir().join(name)
}

/// `robots/<name>/<name>.urdf`.
pub fn urdf(name: &str) -> PathBuf {
    strata_model::robot::urdf_path(&robot_dir(name), name)
}

/// Robot `name` as every Strata service loads it
/// ([`LoadedRobot::load`]: floating base, `collision.json` beside the URDF
/// or else the URDF's `<collision>` elements). Panics if it does not load.
pub fn floating(name: &str) -> (Model, RobotCollision) {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&robot_dir(name), name).unwrap_or_else(|e| panic!("robot {name}: {e}"));
    (model, collision)
}

/// Robot `name` with a fixed base (`nq = nv`), without collision model.
/// Panics if it does not load.
pub fn fixed(name: &str) -> Model {
    ModelBuilder::new()
        .build_from_file(urdf(name))
        .unwrap_or_else(|e| panic!("robot {name}: {e}"))
}

/// JVRC-1 with a free-flyer root (`nq` 51, `nv` 50) and its `collision.json`.
pub fn jvrc1() -> (Model, RobotCollision) {
    floating("jvrc1")
}

/// planar3, fixed base (`nq = nv = 3`).
pub fn planar3() -> Model {
    fixed("planar3")
}

/// xArm 7, fixed base (`nq = nv = 7`).
pub fn xarm7() -> Model {
    fixed("xarm7")
}

/// Base height (m) of [`standing`]: the soles just on the ground.
pub const STANDING_HEIGHT: f64 = 0.8;

/// The standing posture of the collision file, base at [`STANDING_HEIGHT`].
pub fn standing(model: &Model, collision: &RobotCollision) -> Vec<f64> {
    let mut q = collision
        .standing_configuration(model)
        .expect("the collision file's standing posture fits the model");
    q[2] = STANDING_HEIGHT;
    q
}

/// JVRC-1's waist joints.
pub const WAIST: [&str; 3] = ["WAIST_Y", "WAIST_P", "WAIST_R"];

/// JVRC-1's neck joints.
pub const NECK: [&str; 3] = ["NECK_Y", "NECK_R", "NECK_P"];

/// The joints of a JVRC-1 leg, hip to ankle, without the side prefix.
const LEG: &str = "HIP_P HIP_R HIP_Y KNEE ANKLE_R ANKLE_P";

/// The joints of a JVRC-1 arm, shoulder to wrist (no fingers), without the
/// side prefix.
const ARM: &str = "SHOULDER_P SHOULDER_R SHOULDER_Y ELBOW_P ELBOW_Y WRIST_R WRIST_Y";

/// JVRC-1's leg joints on `side` (`'R'` or `'L'`), hip to ankle.
pub fn leg(side: char) -> Vec<String> {
    sided(side, LEG)
}

/// JVRC-1's arm joints on `side` (`'R'` or `'L'`), shoulder to wrist.
pub fn arm(side: char) -> Vec<String> {
    sided(side, ARM)
}

fn sided(side: char, joints: &str) -> Vec<String> {
    joints.split(' ').map(|j| format!("{side}_{j}")).collect()
}
