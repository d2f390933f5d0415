//! Shared fixtures of the strata-sim tests.
// Each test file uses part of what is here (and of what it re-exports).
#![allow(dead_code, unused_imports)]

use strata_model::{Model, ModelBuilder, RobotCollision};
use strata_sim::{SimConfig, Simulator, StandingController, StandingGains, World};
pub use strata_testkit::jvrc1;
pub use strata_testkit::robots::{robot_dir, urdf};

/// A free-floating box body: one link with a `<box>` collision element, whose
/// eight corners are its contact points (via the URDF fallback).
pub fn box_urdf(size: [f64; 3], mass: f64) -> String {
    let [x, y, z] = size;
    let (ixx, iyy, izz) = (
        mass * (y * y + z * z) / 12.0,
        mass * (x * x + z * z) / 12.0,
        mass * (x * x + y * y) / 12.0,
    );
    format!(
        r#"<robot name="box">
  <link name="box">
    <inertial><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
    <collision><geometry><box size="{x} {y} {z}"/></geometry></collision>
  </link>
</robot>"#
    )
}

pub fn box_body(size: [f64; 3], mass: f64) -> (Model, RobotCollision) {
    floating_body(&box_urdf(size, mass))
}

/// The free-floating body of the URDF text `urdf`, its contact geometry
/// from the URDF's `<collision>` elements.
pub fn floating_body(urdf: &str) -> (Model, RobotCollision) {
    let model = ModelBuilder::new()
        .floating(true)
        .build_from_str(urdf)
        .unwrap();
    let collision = RobotCollision::from_urdf_str(urdf).unwrap();
    (model, collision)
}

/// JVRC-1 standing in its standing posture under the standing controller.
pub struct Standing {
    pub model: Model,
    pub collision: RobotCollision,
    pub sim: Simulator,
    pub ctrl: StandingController,
    pub q0: Vec<f64>,
    pub tau: Vec<f64>,
}

impl Standing {
    pub fn new(config: SimConfig, world: World) -> Self {
        let (model, collision) = jvrc1();
        let mut sim = Simulator::new(&model, &collision, world, config).unwrap();
        let q0 = sim
            .stand(&collision.standing_configuration(&model).unwrap())
            .unwrap();
        let ctrl =
            StandingController::new(&model, &collision, &q0, StandingGains::default()).unwrap();
        let tau = vec![0.0; sim.n_actuated()];
        Standing {
            model,
            collision,
            sim,
            ctrl,
            q0,
            tau,
        }
    }

    /// One control cycle: controller on the sensors, then a step.
    pub fn cycle(&mut self) -> strata_sim::StepReport {
        let s = self.sim.sensors();
        self.ctrl.compute(&self.model, &s.q, &s.v, &mut self.tau);
        self.sim.step(&self.tau).unwrap()
    }
}

pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Ground plus three obstacles placed where JVRC-1, standing, touches them
/// (within the contact margin): a table under the right hand, a ball moving
/// into the left hand, a pole in front of the right shin.
pub fn busy_world() -> World {
    use strata_sim::{Obstacle, Shape};
    World::default()
        .with(Obstacle::new(
            "table",
            Shape::Box {
                half_extents: [0.1, 0.1, 0.02],
            },
            [0.2, -0.38, 0.655],
        ))
        .with(
            Obstacle::new(
                "ball",
                Shape::Sphere { radius: 0.05 },
                [0.183, 0.39 + 0.0415 + 0.055, 0.717],
            )
            .moving([0.0, -0.05, 0.0], [0.0, 0.0, 0.5]),
        )
        .with(Obstacle::new(
            "pole",
            Shape::Capsule {
                half_length: 0.3,
                radius: 0.03,
            },
            [0.25, -0.096, 0.3],
        ))
}
