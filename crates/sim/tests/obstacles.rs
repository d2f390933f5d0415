//! Contacts with obstacles (boxes, spheres, capsules; static and moving) and
//! between links of the robot.

mod common;

use common::*;
use strata_model::RobotCollision;
use strata_sim::{Against, Geometry, Obstacle, Shape, SimConfig, Simulator, World};

/// A box obstacle `name` of half extents `half_extents`, centred at `position`.
fn slab(name: &str, half_extents: [f64; 3], position: [f64; 3]) -> Obstacle {
    Obstacle::new(name, Shape::Box { half_extents }, position)
}

/// A wall (a box) moving at 0.2 m/s pushes a box along the ground ahead of it.
#[test]
fn a_moving_wall_pushes_a_box_along_the_ground() {
    let (model, collision) = box_body([0.3, 0.2, 0.1], 2.0);
    let wall = slab("wall", [0.05, 1.0, 0.5], [-0.35, 0.0, 0.5]).moving([0.2, 0.0, 0.0], [0.0; 3]);
    let world = World::default().with(wall);
    let mut sim = Simulator::new(&model, &collision, world, SimConfig::default()).unwrap();
    sim.set_state(&[0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0], &[0.0; 6])
        .unwrap();
    for _ in 0..3000 {
        sim.step(&[]).unwrap();
    }
    let wall_x = sim.world().obstacles[0].position[0];
    let front = wall_x + 0.05 + 0.15;
    let (x, vx) = (sim.q()[0], sim.v()[0]);
    println!("wall face at {front:.4} m, box centre at {x:.4} m moving at {vx:.4} m/s");
    assert!((wall_x - 0.25).abs() < 1e-9);
    assert!((x - front).abs() < 2e-3, "box at {x}, wall face at {front}");
    assert!((vx - 0.2).abs() < 2e-3);
    assert!(
        sim.contacts()
            .iter()
            .any(|c| c.against == Against::Obstacle(0) && c.normal_force() > 0.0)
    );
}

/// A free-floating rod of 1 kg along x: a URDF cylinder of radius 2 cm and
/// `length` (simulated as a capsule) with principal inertia `[ixx, iyy, izz]`.
fn rod(inertia: [f64; 3], length: f64) -> (strata_model::Model, RobotCollision) {
    let [ixx, iyy, izz] = inertia;
    floating_body(&format!(
        r#"<robot name="rod"><link name="rod">
      <inertial><mass value="1"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
      <collision><origin rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="{length}"/></geometry></collision>
    </link></robot>"#
    ))
}

/// A rod (a URDF cylinder, simulated as a capsule) dropped onto a table
/// comes to rest lying on it, on both ends.
#[test]
fn a_capsule_lands_on_a_table_and_lies_flat() {
    let (model, collision) = rod([0.0021, 0.0021, 0.0002], 0.5);
    let table = slab("table", [0.5, 0.5, 0.02], [0.0, 0.0, 0.7]);
    let world = World::empty().with(table);
    let mut sim = Simulator::new(&model, &collision, world, SimConfig::default()).unwrap();
    let tilt = strata_model::spatial::Mat3::exp(&strata_model::spatial::Vec3([0.05, 0.1, 0.0]))
        .to_quaternion();
    sim.set_state(
        &[0.0, 0.0, 0.9, tilt[0], tilt[1], tilt[2], tilt[3]],
        &[0.0; 6],
    )
    .unwrap();
    for _ in 0..2000 {
        sim.step(&[]).unwrap();
    }
    let z = sim.q()[2];
    let resting: Vec<_> = sim
        .contacts()
        .iter()
        .filter(|c| c.normal_force() > 0.0)
        .collect();
    // A rod may roll on the table: only the vertical motion must have stopped.
    let vz = sim.v()[2];
    println!(
        "rod rests at z = {z:.5} m (table top 0.72 + radius 0.02), on {} contacts, v_z {vz:.1e} m/s",
        resting.len()
    );
    assert!((z - 0.74).abs() < 2e-4);
    assert!(resting.len() >= 2);
    assert!(vz.abs() < 1e-4);
}

/// A rod (capsule) falls across a ball and a bar (a capsule obstacle): it
/// comes to rest on both, level, without passing through either.
#[test]
fn a_rod_falling_on_a_ball_and_a_bar_rests_on_both() {
    let (model, collision) = rod([0.0002, 0.0301, 0.0301], 0.6);
    let world = World::empty()
        .with(Obstacle::new(
            "ball",
            Shape::Sphere { radius: 0.05 },
            [0.2, 0.0, 0.0],
        ))
        .with(
            Obstacle::new(
                "bar",
                Shape::Capsule {
                    half_length: 0.5,
                    radius: 0.05,
                },
                [-0.2, 0.0, 0.0],
            )
            .rotated([std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
        );
    let mut sim = Simulator::new(&model, &collision, world, SimConfig::default()).unwrap();
    sim.set_state(
        &[0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 1.0],
        &[0.0, 0.0, -1.0, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let mut lowest = f64::MAX;
    for _ in 0..1500 {
        sim.step(&[]).unwrap();
        lowest = lowest.min(sim.q()[2]);
    }
    let on_ball = sim
        .contacts()
        .iter()
        .any(|c| c.against == Against::Obstacle(0) && c.normal_force() > 0.0);
    let on_bar = sim
        .contacts()
        .iter()
        .any(|c| c.against == Against::Obstacle(1) && c.normal_force() > 0.0);
    println!(
        "rod on a ball and a bar: rests at z = {:.5} m (expected 0.07), lowest {lowest:.5} m, on ball {on_ball}, on bar {on_bar}",
        sim.q()[2]
    );
    assert!(on_ball && on_bar);
    assert!((sim.q()[2] - 0.07).abs() < 2e-4 && lowest > 0.07 - 2e-3);
    assert!(norm(sim.v()) < 1e-3);
}

/// JVRC-1 on a fixed base closes its arms in front of its chest: the
/// self-collision pairs stop the forearms and hands from passing through
/// each other and the torso; without self-collision they interpenetrate.
#[test]
fn self_collision_keeps_the_arms_from_passing_through_each_other() {
    let model = strata_testkit::robots::fixed("jvrc1");
    let (_, collision) = jvrc1();
    // Arms forward, elbows bent, forearms turned inwards across the chest.
    let target: Vec<(usize, f64)> = [
        ("R_SHOULDER_P", -1.5),
        ("L_SHOULDER_P", -1.5),
        ("R_ELBOW_P", -1.5),
        ("L_ELBOW_P", -1.5),
        ("R_SHOULDER_Y", 1.5),
        ("L_SHOULDER_Y", -1.5),
    ]
    .iter()
    .map(|(j, x)| (model.dof_index(j).unwrap(), *x))
    .collect();
    let run = |self_collision: bool| {
        let config = SimConfig {
            self_collision,
            ..SimConfig::default()
        };
        let mut sim = Simulator::new(&model, &collision, World::empty(), config).unwrap();
        let mut gc = strata_sim::GravityCompensation::new(&model, &collision).unwrap();
        let mut tau = vec![0.0; model.nv];
        let (mut self_contacts, mut deepest) = (0, 0.0f64);
        for _ in 0..1500 {
            let q = sim.q().to_vec();
            let v = sim.v().to_vec();
            gc.torques(&model, &q, &mut tau);
            for &(k, x) in &target {
                tau[k] += 40.0 * (x - q[k]) - 4.0 * v[k];
            }
            sim.step(&tau).unwrap();
            for c in sim.contacts() {
                if let (Against::Capsule(_), Geometry::Capsule { .. }) = (c.against, c.geometry) {
                    self_contacts += 1;
                    deepest = deepest.max(c.penetration());
                }
            }
        }
        (
            self_contacts,
            deepest,
            closest_pair(&model, &collision, sim.q()),
        )
    };
    let (n_on, pen_on, d_on) = run(true);
    let (n_off, _, d_off) = run(false);
    println!(
        "arms closing: with self-collision {n_on} capsule contacts, deepest {:.2} mm, closest pair {} at {:.4} m; \
         without: {n_off} contacts, closest pair {} at {:.4} m",
        pen_on * 1e3,
        d_on.1,
        d_on.0,
        d_off.1,
        d_off.0
    );
    assert!(n_on > 0 && n_off == 0);
    assert!(pen_on < 2e-3);
    assert!(d_on.0 > -2e-3 && d_off.0 < -0.01);
}

/// The self-collision pair with the smallest signed distance at `q`.
fn closest_pair(model: &strata_model::Model, c: &RobotCollision, q: &[f64]) -> (f64, String) {
    use strata_model::spatial::Vec3;
    let mut data = strata_model::Data::new(model);
    strata_model::frames_forward_kinematics(model, &mut data, q);
    let seg = |name: &str| {
        let cap = c.capsule(name).unwrap();
        let x = data.world_from_frame[model.frame(&cap.link).unwrap().0];
        (
            x.act_point(&Vec3(cap.a)),
            x.act_point(&Vec3(cap.b)),
            cap.radius,
        )
    };
    let mut out = (f64::MAX, String::new());
    for [n1, n2] in &c.self_collision_pairs {
        let ((a1, b1, r1), (a2, b2, r2)) = (seg(n1), seg(n2));
        // Dense sampling is plenty for a test.
        let mut best = f64::MAX;
        for i in 0..=60 {
            for j in 0..=60 {
                let p = a1 + (b1 - a1).scale(i as f64 / 60.0);
                let q = a2 + (b2 - a2).scale(j as f64 / 60.0);
                best = best.min((p - q).norm());
            }
        }
        if best - r1 - r2 < out.0 {
            out = (best - r1 - r2, format!("{n1}/{n2}"));
        }
    }
    out
}

/// Fuzz finding (obstacles, seed 14; issue 14 item 6): JVRC-1 standing
/// inside a thin box obstacle (6 cm thick, through its body) was pushed out
/// through both faces at once at up to 28 m/s (the Baumgarte term of a
/// 14 cm penetration at 1 ms) and its state diverged within 15 steps. Its
/// pierced capsules now ignore the obstacle, the correction is capped at
/// `max_correction_velocity`, and two seconds later the state is finite
/// and no speed came near the divergence.
#[test]
fn a_robot_standing_inside_a_thin_box_obstacle_does_not_diverge() {
    let (model, collision) = strata_testkit::jvrc1();
    let posture = collision.standing_configuration(&model).unwrap();
    for (name, obstacle) in [
        ("slab", slab("slab", [0.03, 100.0, 100.0], [0.0, -0.3, 0.9])),
        (
            "sphere",
            Obstacle::new("sphere", Shape::Sphere { radius: 0.3 }, [0.0, 0.0, 0.8]),
        ),
    ] {
        let world = World::default().with(obstacle);
        let mut sim = Simulator::new(&model, &collision, world, SimConfig::default()).unwrap();
        sim.stand(&posture).unwrap();
        let zero = vec![0.0; sim.n_actuated()];
        let mut fastest = 0.0f64;
        for _ in 0..2000 {
            sim.step(&zero).unwrap();
            fastest = sim.v().iter().fold(fastest, |m, v| m.max(v.abs()));
        }
        assert!(sim.q().iter().all(|x| x.is_finite()), "{name}");
        assert!(fastest < 100.0, "{name}: a speed of {fastest}");
    }
}

/// Fuzz finding (obstacles, seed 2; issue 14 item 6): a box through
/// JVRC-1's trunk (0.24 x 0.4 x 0.3 m) penetrates the torso from below and
/// both thighs from above, while the feet stand on the ground. Pushing each
/// contact out through its face asks the chain between them to stretch: the
/// contact set was singular up to its regularization and its impulses drove
/// an ankle to 70 rad/s in the first step. Pinched contacts now get no
/// push, only their non-penetration: the robot, unactuated, collapses
/// onto the box at the speeds of a fall (within twice those of the same
/// fall without it; before, the step diverged).
#[test]
fn a_box_pinching_the_torso_and_thighs_does_not_kick_the_robot() {
    let (model, collision) = strata_testkit::jvrc1();
    let posture = collision.standing_configuration(&model).unwrap();
    // The fastest speed over the first 0.2 s, unactuated, and the obstacle
    // contacts at the end.
    let sag = |world: World| {
        let mut sim = Simulator::new(&model, &collision, world, SimConfig::default()).unwrap();
        sim.stand(&posture).unwrap();
        let zero = vec![0.0; sim.n_actuated()];
        let mut fastest = 0.0f64;
        for _ in 0..200 {
            sim.step(&zero).unwrap();
            fastest = sim.v().iter().fold(fastest, |m, v| m.max(v.abs()));
        }
        let touching = sim
            .contacts()
            .iter()
            .filter(|c| matches!(c.against, Against::Obstacle(_)))
            .count();
        (fastest, touching)
    };
    let trunk = slab("trunk", [0.12, 0.2, 0.15], [0.02, 0.0, 0.9]);
    let (pinched, touching) = sag(World::default().with(trunk));
    let (free, _) = sag(World::default());
    assert!(touching > 0, "the box touches the robot");
    assert!(
        pinched < 2.0 * free,
        "a speed of {pinched}, {free} without the box"
    );
}
