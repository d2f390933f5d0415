//! The JVRC-1 collision file: it loads, fits the model, and its soles are
//! where the feet are.

mod common;

use common::*;
use strata_model::spatial::Vec3;
use strata_model::{CollisionError, RobotCollision};
use strata_sim::{Against, Geometry, SimConfig, Simulator, World};

#[test]
fn jvrc1_collision_file_loads_and_validates_against_the_model() {
    let (model, c) = jvrc1();
    c.validate(&model).unwrap();
    assert_eq!(c.soles.len(), 2);
    assert!(c.sole("left_foot").is_some() && c.sole("right_foot").is_some());
    for part in ["hand", "forearm", "upper_arm", "thigh", "shin"] {
        for side in ["left", "right"] {
            assert!(
                c.capsule(&format!("{side}_{part}")).is_some(),
                "{side}_{part}"
            );
        }
    }
    for part in ["torso", "chest", "pelvis", "head"] {
        assert!(c.capsule(part).is_some(), "{part}");
    }
    assert!(!c.self_collision_pairs.is_empty());
}

#[test]
fn an_unknown_link_in_the_collision_file_is_named_in_the_error() {
    let (model, _) = jvrc1();
    let text = std::fs::read_to_string(robot_dir("jvrc1").join("collision.json"))
        .unwrap()
        .replacen("L_KNEE_S", "L_SHIN", 1);
    let c = RobotCollision::from_json_str(&text).unwrap();
    match c.validate(&model) {
        Err(CollisionError::UnknownLink { link, .. }) => assert_eq!(link, "L_SHIN"),
        other => panic!("expected UnknownLink, got {other:?}"),
    }
    let err = Simulator::new(&model, &c, World::default(), SimConfig::default()).unwrap_err();
    assert!(err.to_string().contains("L_SHIN"), "{err}");
}

/// At the standing (bent-knee) and at the neutral (straight) posture, with the
/// base placed by `standing_configuration`, all eight sole corners lie on the
/// ground plane: the soles are flat and at the bottom of the feet.
#[test]
fn sole_corners_lie_on_the_ground_when_standing() {
    let (model, c) = jvrc1();
    for ground in [0.0, 0.25] {
        let world = World {
            ground: Some(ground),
            obstacles: vec![],
        };
        let mut sim = Simulator::new(&model, &c, world, SimConfig::default()).unwrap();
        for posture in [c.standing_configuration(&model).unwrap(), model.neutral()] {
            let q = sim.standing_configuration(&posture).unwrap();
            let mut data = strata_model::Data::new(&model);
            strata_model::frames_forward_kinematics(&model, &mut data, &q);
            for sole in &c.soles {
                let x = data.world_from_frame[model.frame(&sole.link).unwrap().0];
                for corner in &sole.corners {
                    let z = x.act_point(&Vec3(*corner)).z();
                    assert!(
                        (z - ground).abs() < 1e-9,
                        "{} corner at z = {z}, ground {ground}",
                        sole.name
                    );
                }
                // The sole normal points up, into the foot.
                let n = x.rotation.mul_vec(&Vec3(sole.normal));
                assert!((n.z() - 1.0).abs() < 1e-9);
            }
        }
    }
}

/// Standing, the robot touches the world with its eight sole corners only:
/// no capsule is within the contact margin (1 cm) of the ground, and no
/// self-collision pair is within it of each other.
#[test]
fn standing_robot_touches_the_ground_with_its_soles_only() {
    let (model, c) = jvrc1();
    let mut sim = Simulator::new(&model, &c, World::default(), SimConfig::default()).unwrap();
    let q0 = sim
        .stand(&c.standing_configuration(&model).unwrap())
        .unwrap();
    let mut gc = strata_sim::GravityCompensation::new(&model, &c).unwrap();
    let mut tau = vec![0.0; sim.n_actuated()];
    gc.torques(&model, &q0, &mut tau);
    sim.step(&tau).unwrap();
    assert_eq!(sim.contacts().len(), 8);
    for contact in sim.contacts() {
        assert!(
            matches!(contact.geometry, Geometry::SoleCorner { .. }),
            "{contact:?}"
        );
        assert_eq!(contact.against, Against::Ground);
    }
}
