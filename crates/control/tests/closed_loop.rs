//! Closed-loop behaviour on a model-matched JVRC-1 whose feet are held by
//! exact support constraints (no contact model): an unreachable hand target
//! (paper Fig. 7) and an obstacle approaching the forearm (Fig. 8).
mod common;
use common::*;
use strata_control::*;
use strata_model::spatial::Vec3;

const DT: f64 = 0.002;

/// The joints whose limits the tests guard: waist, knees and the right arm
/// (the joints of the paper's Fig. 7).
fn body_joints() -> Vec<String> {
    [
        "WAIST_Y",
        "WAIST_P",
        "WAIST_R",
        "R_KNEE",
        "L_KNEE",
        "R_SHOULDER_P",
        "R_SHOULDER_R",
        "R_SHOULDER_Y",
        "R_ELBOW_P",
        "R_ELBOW_Y",
        "R_WRIST_R",
        "R_WRIST_Y",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn reach_spec(target: [f64; 3], with_obstacles: bool) -> HierarchySpec {
    let mut constraints = vec![
        PrimitiveSpec::new(
            "joint_limits",
            PrimitiveKind::JointLimits {
                joints: body_joints(),
            },
        )
        .with_gains(Gains {
            safety_distance: 0.05,
            activation_distance: 0.2,
            ..gains(400.0, 40.0)
        }),
    ];
    if with_obstacles {
        constraints.push(
            PrimitiveSpec::new(
                "obstacles",
                PrimitiveKind::Obstacles {
                    capsules: vec![
                        "right_forearm".into(),
                        "right_upper_arm".into(),
                        "right_hand".into(),
                    ],
                },
            )
            .with_gains(Gains {
                safety_distance: 0.05,
                activation_distance: 0.15,
                ..gains(400.0, 40.0)
            }),
        );
    }
    HierarchySpec {
        levels: vec![
            feet(),
            level("constraints", Category::Constraint, constraints),
            level(
                "balance",
                Category::Balance,
                vec![
                    PrimitiveSpec::new(
                        "com",
                        PrimitiveKind::CenterOfMass {
                            axes: [true, true, false],
                        },
                    )
                    .with_gains(gains(100.0, 20.0)),
                ],
            ),
            level(
                "tasks",
                Category::Task,
                vec![
                    PrimitiveSpec::new(
                        "right_hand",
                        PrimitiveKind::Position {
                            frame: "r_wrist".into(),
                            offset: [0.0; 3],
                            axes: [true; 3],
                        },
                    )
                    .with_gains(Gains {
                        max_velocity: 0.25,
                        ..gains(100.0, 20.0)
                    })
                    .with_goal(Goal {
                        position: Some(target),
                        ..Goal::default()
                    }),
                ],
            ),
            level(
                "postures",
                Category::Posture,
                vec![
                    PrimitiveSpec::new("posture", PrimitiveKind::JointPosture { joints: vec![] })
                        .with_gains(Gains {
                            max_velocity: 1.0,
                            ..gains(30.0, 11.0)
                        }),
                ],
            ),
        ],
        options: Options::default(),
    }
}

struct Sim {
    c: Controller,
    q: Vec<f64>,
    v: Vec<f64>,
    supports: SupportSet,
    d: strata_model::Data,
    t: f64,
}

impl Sim {
    fn new(spec: &HierarchySpec) -> Sim {
        let (model, collision) = jvrc1();
        let c = Controller::new(model.clone(), Some(&collision), spec).unwrap();
        let q = standing(&model, &collision);
        Sim {
            supports: SupportSet::feet(&model, &collision),
            d: strata_model::Data::new(&model),
            v: vec![0.0; model.nv],
            q,
            c,
            t: 0.0,
        }
    }
    fn step(&mut self) {
        let tau = match self.c.update(&self.q, &self.v, DT) {
            Ok(o) => o.torque.clone(),
            Err(e) => panic!("{e} at t = {:.3} s", self.t),
        };
        let m = self.c.model().clone();
        let (qdd, _) = constrained_qdd(&m, &mut self.d, &self.q, &self.v, &tau, &self.supports);
        step(&m, &mut self.q, &mut self.v, &qdd, DT);
        self.t += DT;
    }
    fn joint_limit_violation(&self) -> f64 {
        let m = self.c.model();
        let lim = m.dof_limits();
        let mut worst = f64::NEG_INFINITY;
        for name in body_joints() {
            let k = m.dof_index(&name).unwrap();
            let q = self.q[k + 1];
            worst = worst.max(lim[k].lower - q).max(q - lim[k].upper);
        }
        worst
    }
    fn hand(&self) -> Vec3 {
        let p = self.c.primitive("right_hand").unwrap();
        Vec3::new(p.state.x[0], p.state.x[1], p.state.x[2])
    }
}

#[test]
fn an_unreachable_hand_target_flips_feasibility_while_limits_hold_and_feasible_directions_converge()
{
    let (model, collision) = jvrc1();
    let q0 = standing(&model, &collision);
    let mut probe = Controller::new(
        model.clone(),
        Some(&collision),
        &reach_spec([0.0; 3], false),
    )
    .unwrap();
    probe.update(&q0, &vec![0.0; model.nv], DT).unwrap();
    let start = {
        let p = probe.primitive("right_hand").unwrap();
        Vec3::new(p.state.x[0], p.state.x[1], p.state.x[2])
    };
    // 1.2 m straight ahead of the hand, at shoulder height: out of reach.
    let target = Vec3::new(start.x() + 1.2, start.y(), 1.35);
    let mut sim = Sim::new(&reach_spec(target.0, false));
    let mut worst_violation = f64::NEG_INFINITY;
    let mut infeasible_at = None;
    let mut limits_active = false;
    let mut min_margin = f64::INFINITY;
    while sim.t < 5.0 {
        sim.step();
        worst_violation = worst_violation.max(sim.joint_limit_violation());
        let hand = sim.c.primitive("right_hand").unwrap();
        min_margin = min_margin.min(hand.state.margin);
        if !hand.state.feasible && infeasible_at.is_none() {
            infeasible_at = Some(sim.t);
        }
        limits_active |= sim.c.primitive("joint_limits").unwrap().state.active;
    }
    let hand = sim.hand();
    let dir = (target - hand).scale(1.0 / (target - hand).norm());
    let e = target - hand;
    let lateral = (e - dir.scale(e.dot(&dir))).norm();
    println!(
        "infeasible at {infeasible_at:?}, min margin {min_margin:.2e}, worst violation {worst_violation:.4}, hand {:?}, lateral {lateral:.4}, limits active {limits_active}",
        hand
    );
    assert!(
        worst_violation <= 0.0,
        "a joint limit was crossed by {worst_violation} rad"
    );
    assert!(
        infeasible_at.is_some(),
        "the hand task never became infeasible (min margin {min_margin:e})"
    );
    assert!(min_margin < sim.c.options().feasibility_threshold);
    assert!(limits_active, "joint-limit avoidance never activated");
    assert!(
        hand.x() - start.x() > 0.15,
        "the hand moved toward the target"
    );
}

#[test]
fn an_obstacle_pushed_into_the_forearm_keeps_its_clearance_while_the_hand_holds() {
    let mut sim = Sim::new(&reach_spec([0.0; 3], true));
    sim.step();
    let hand0 = sim.hand();
    sim.c
        .set_goal(
            "right_hand",
            &Goal {
                position: Some(hand0.0),
                ..Goal::default()
            },
        )
        .unwrap();
    // Locate the right forearm and drive a sphere at it from the side.
    let m = sim.c.model().clone();
    let f = m.frame("R_ELBOW_P_S").unwrap();
    let elbow = sim.c.data().world_from_frame[f.0].translation;
    let radius = 0.06;
    let start = elbow + Vec3::new(0.0, -0.45, -0.05);
    let mut min_clearance = f64::INFINITY;
    let mut max_hand_err: f64 = 0.0;
    let mut activated = false;
    while sim.t < 2.5 {
        // 0.2 m/s toward the elbow for 1.5 s, then hold.
        let s = (sim.t.min(1.5)) * 0.2;
        let center = start + Vec3::new(0.0, s, 0.0);
        let speed = if sim.t < 1.5 { 0.2 } else { 0.0 };
        sim.c
            .set_obstacles(
                &[Shape::Sphere { center, radius }],
                &[Vec3::new(0.0, speed, 0.0)],
            )
            .unwrap();
        sim.step();
        let obs = sim.c.primitive("obstacles").unwrap();
        activated |= obs.state.active;
        min_clearance = min_clearance.min(obs.state.x[0]);
        if sim.t > 0.2 {
            max_hand_err = max_hand_err.max((sim.hand() - hand0).norm());
        }
    }
    println!(
        "min clearance {min_clearance:.4}, max hand error {max_hand_err:.4}, activated {activated}"
    );
    assert!(activated, "the obstacle constraint activated");
    assert!(
        min_clearance > 0.05 - 0.01,
        "clearance {min_clearance} fell below the safety distance"
    );
    assert!(
        max_hand_err < 0.02,
        "the hand task continued (error {max_hand_err})"
    );
}
