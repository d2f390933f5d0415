//! Joint limits as hard stops, actuator torque limits, implicit viscous
//! damping and Coulomb joint friction, on a fixed-base pendulum.

mod common;

use strata_model::{Model, ModelBuilder, RobotCollision};
use strata_sim::{SimConfig, Simulator, World};

/// A 1 kg point-like bob at 0.5 m on a joint about y (horizontal at q = 0,
/// gravity torque m g l cos q = 4.905 N m at q = 0 pushing q up); limits
/// [-0.5, 0.5] rad, effort 5 N m. `dynamics` is inserted into the joint.
fn pendulum(dynamics: &str) -> Model {
    let urdf = format!(
        r#"<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="5" velocity="10"/>
    {dynamics}
  </joint>
</robot>"#
    );
    ModelBuilder::new().build_from_str(&urdf).unwrap()
}

fn sim(model: &Model, config: SimConfig) -> Simulator {
    Simulator::new(model, &RobotCollision::default(), World::empty(), config).unwrap()
}

const INERTIA: f64 = 0.25 + 1e-4;
const GRAVITY_TORQUE: f64 = 0.5 * 9.81;

#[test]
fn a_joint_limit_is_a_hard_stop() {
    let model = pendulum("");
    let mut s = sim(&model, SimConfig::default());
    s.set_state(&[0.0], &[0.0]).unwrap();
    let (mut max_q, mut limit_rows) = (f64::MIN, 0);
    for _ in 0..2000 {
        let r = s.step(&[0.0]).unwrap();
        max_q = max_q.max(s.q()[0]);
        limit_rows = limit_rows.max(r.constraint_rows);
    }
    println!(
        "pendulum falling onto its 0.5 rad limit: max q {max_q:.6}, rests at {:.6} with v {:.2e}",
        s.q()[0],
        s.v()[0]
    );
    assert_eq!(limit_rows, 1);
    assert!(max_q < 0.5 + 1e-4, "overshoot {}", max_q - 0.5);
    assert!((s.q()[0] - 0.5).abs() < 2e-4 && s.v()[0].abs() < 1e-6);
}

#[test]
fn commanded_torques_are_clamped_to_the_effort_limit_and_reported() {
    let model = pendulum("");
    let mut s = sim(&model, SimConfig::default());
    let r = s.step(&[-100.0]).unwrap();
    assert_eq!(r.clamped_torques, 1);
    assert_eq!(s.ground_truth().tau[0], -5.0);
    assert_eq!(s.ground_truth().clamped_torques, 1);
    let r = s.step(&[3.0]).unwrap();
    assert_eq!(r.clamped_torques, 0);
    let mut s = sim(
        &model,
        SimConfig {
            torque_limits: false,
            ..SimConfig::default()
        },
    );
    assert_eq!(s.step(&[-100.0]).unwrap().clamped_torques, 0);
    assert_eq!(s.ground_truth().tau[0], -100.0);
}

/// Damping far beyond what an explicit step could take (`dt d / I = 80` at
/// 2 ms): the implicit step decays monotonically.
#[test]
fn stiff_joint_damping_is_integrated_implicitly() {
    let model = ModelBuilder::new()
        .gravity([0.0; 3])
        .build_from_str(&pendulum_text())
        .unwrap();
    let config = SimConfig {
        dt: 2e-3,
        joint_damping: Some(1e4),
        joint_limits: false,
        ..SimConfig::default()
    };
    let mut s = sim(&model, config);
    s.set_state(&[0.0], &[1.0]).unwrap();
    let mut prev = 1.0;
    let mut first = None;
    for _ in 0..100 {
        s.step(&[0.0]).unwrap();
        let v = s.v()[0];
        assert!(v >= 0.0 && v <= prev, "v went from {prev} to {v}");
        first.get_or_insert(v);
        prev = v;
    }
    // Implicit Euler: v_k = v_0 / (1 + dt d / I)^k.
    let expected = 1.0 / (1.0 + 2e-3 * 1e4 / INERTIA);
    let first = first.unwrap();
    println!("after one step v = {first:.6e}; backward Euler predicts {expected:.6e}");
    assert!((first - expected).abs() < 1e-9);
    assert!(prev < 1e-6);
}

fn pendulum_text() -> String {
    r#"<robot name="pendulum"><link name="base"/>
  <link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="5" velocity="10"/></joint></robot>"#
        .to_string()
}

/// Coulomb friction from the URDF `<dynamics friction>`: 6 N m holds the
/// 4.9 N m gravity torque; 3 N m lets the pendulum go with the acceleration
/// `(m g l - F) / I`.
#[test]
fn coulomb_joint_friction_holds_below_and_slips_above_its_torque() {
    let held = pendulum(r#"<dynamics damping="0" friction="6"/>"#);
    let mut s = sim(&held, SimConfig::default());
    for _ in 0..1000 {
        s.step(&[0.0]).unwrap();
    }
    println!(
        "friction 6 N m vs gravity 4.905 N m: q after 1 s = {:.3e}",
        s.q()[0]
    );
    // The Delassus regularization lets it creep by ~1e-6 of the free motion per step.
    assert!(s.q()[0].abs() < 1e-6);

    let slips = pendulum(r#"<dynamics damping="0" friction="3"/>"#);
    let mut s = sim(&slips, SimConfig::default());
    for _ in 0..100 {
        s.step(&[0.0]).unwrap();
    }
    let expected = 0.5 * (GRAVITY_TORQUE - 3.0) / INERTIA * 0.1f64.powi(2);
    println!(
        "friction 3 N m: q after 0.1 s = {:.5}, constant-torque estimate {expected:.5}",
        s.q()[0]
    );
    assert!((s.q()[0] - expected).abs() < 0.05 * expected);
    // The config can override the URDF value.
    let mut s = sim(
        &slips,
        SimConfig {
            joint_friction: Some(10.0),
            ..SimConfig::default()
        },
    );
    for _ in 0..100 {
        s.step(&[0.0]).unwrap();
    }
    assert!(s.q()[0].abs() < 1e-6);
}
