//! Nothing invalid reaches the cycle (DESIGN §5, STYLE "Errors"):
//! `Controller::new` refuses a malformed hierarchy with an error that names
//! the culprit; `set_goal`, `set_gains` and `set_obstacles` refuse bad values
//! atomically (the previous value stays in force, bit for bit); `update`
//! refuses a wrong-size or non-finite state with a `CycleError` and keeps
//! working. A property test drives the reference hierarchy with random
//! valid goals, gains and states: every cycle succeeds with finite torques.
mod common;
use std::sync::{Arc, OnceLock};

use common::*;
use proptest::prelude::*;
use strata_control::*;
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Model, RobotCollision};

fn robot() -> &'static (Arc<Model>, RobotCollision) {
    static ROBOT: OnceLock<(Arc<Model>, RobotCollision)> = OnceLock::new();
    ROBOT.get_or_init(jvrc1)
}

fn build(spec: &HierarchySpec) -> Result<Controller, ControlError> {
    let (model, collision) = robot();
    Controller::new(model.clone(), Some(collision), spec)
}

/// The error of a spec that must be refused; its message must name `culprit`.
fn refused(spec: &HierarchySpec, culprit: &str) -> ControlError {
    let e = build(spec).expect_err("the hierarchy should be refused");
    assert!(
        e.to_string().contains(culprit),
        "'{e}' does not name '{culprit}'"
    );
    e
}

fn hand(kind: PrimitiveKind) -> PrimitiveSpec {
    PrimitiveSpec::new("hand", kind).with_gains(gains(100.0, 20.0))
}

fn wrist() -> PrimitiveKind {
    PrimitiveKind::Position {
        frame: "r_wrist".into(),
        offset: [0.0; 3],
        axes: [true; 3],
    }
}

/// Feet, a hand task and a posture; `extra` joins the task level.
fn spec_with_task(extra: PrimitiveSpec) -> HierarchySpec {
    HierarchySpec {
        levels: vec![
            feet(),
            level("tasks", Category::Task, vec![extra]),
            level(
                "postures",
                Category::Posture,
                vec![PrimitiveSpec::new(
                    "posture",
                    PrimitiveKind::JointPosture { joints: vec![] },
                )],
            ),
        ],
        options: Options::default(),
    }
}

/// Feet, one constraint and a posture.
fn spec_with_constraint(c: PrimitiveSpec) -> HierarchySpec {
    let mut s = spec_with_task(hand(wrist()));
    s.levels
        .insert(1, level("constraints", Category::Constraint, vec![c]));
    s
}

fn spec_with_posture(p: PrimitiveSpec) -> HierarchySpec {
    let mut s = spec_with_task(hand(wrist()));
    s.levels[2].primitives = vec![p];
    s
}

#[test]
fn the_test_specs_themselves_are_valid() {
    build(&spec_with_task(hand(wrist()))).unwrap();
    build(&spec_with_constraint(PrimitiveSpec::new(
        "limits",
        PrimitiveKind::JointLimits { joints: vec![] },
    )))
    .unwrap();
    build(&reference::hierarchy()).unwrap();
}

#[test]
fn an_unknown_frame_is_named() {
    let e = refused(
        &spec_with_task(hand(PrimitiveKind::Position {
            frame: "r_wirst".into(),
            offset: [0.0; 3],
            axes: [true; 3],
        })),
        "r_wirst",
    );
    assert_eq!(
        e,
        ControlError::UnknownFrame {
            primitive: "hand".into(),
            name: "r_wirst".into()
        }
    );
    let e = refused(
        &spec_with_task(PrimitiveSpec::new(
            "head",
            PrimitiveKind::Orientation {
                frame: "NECK_Q_S".into(),
                axes: [true; 3],
            },
        )),
        "NECK_Q_S",
    );
    assert!(matches!(e, ControlError::UnknownFrame { ref primitive, .. } if primitive == "head"));
    let mut s = spec_with_task(hand(wrist()));
    s.levels[0].primitives.push(PrimitiveSpec::new(
        "touch",
        PrimitiveKind::PointContact {
            frame: "l_palm".into(),
            offset: [0.0; 3],
            friction: 0.5,
        },
    ));
    assert!(matches!(
        refused(&s, "l_palm"),
        ControlError::UnknownFrame { .. }
    ));
}

#[test]
fn an_unknown_joint_is_named_in_every_joint_list() {
    let bad = names(&["R_ELBOW_P", "R_ELBOW_X"]);
    let e = refused(
        &spec_with_posture(PrimitiveSpec::new(
            "posture",
            PrimitiveKind::JointPosture {
                joints: bad.clone(),
            },
        )),
        "R_ELBOW_X",
    );
    assert_eq!(
        e,
        ControlError::UnknownJoint {
            primitive: "posture".into(),
            name: "R_ELBOW_X".into()
        }
    );
    let e = refused(
        &spec_with_posture(PrimitiveSpec::new(
            "effort",
            PrimitiveKind::EffortPosture {
                joints: bad.clone(),
            },
        )),
        "R_ELBOW_X",
    );
    assert!(matches!(e, ControlError::UnknownJoint { .. }));
    let pairs = vec![MirrorPair {
        left: "L_ELBOW_P".into(),
        right: "R_ELBOW_X".into(),
        sign: 1.0,
    }];
    let e = refused(
        &spec_with_posture(PrimitiveSpec::new(
            "mirror",
            PrimitiveKind::SymmetryPosture { pairs },
        )),
        "R_ELBOW_X",
    );
    assert!(matches!(e, ControlError::UnknownJoint { .. }));
    let e = refused(
        &spec_with_constraint(PrimitiveSpec::new(
            "limits",
            PrimitiveKind::JointLimits { joints: bad },
        )),
        "R_ELBOW_X",
    );
    assert!(matches!(e, ControlError::UnknownJoint { ref primitive, .. } if primitive == "limits"));
    // The floating base is not an actuated joint.
    let e = refused(
        &spec_with_posture(PrimitiveSpec::new(
            "posture",
            PrimitiveKind::JointPosture {
                joints: names(&["base_x"]),
            },
        )),
        "base_x",
    );
    assert!(matches!(e, ControlError::UnknownJoint { .. }));
}

#[test]
fn an_unknown_capsule_or_sole_is_named() {
    let e = refused(
        &spec_with_constraint(PrimitiveSpec::new(
            "obstacles",
            PrimitiveKind::Obstacles {
                capsules: names(&["right_forearm", "tail"]),
            },
        )),
        "tail",
    );
    assert_eq!(
        e,
        ControlError::UnknownGeometry {
            primitive: "obstacles".into(),
            name: "tail".into()
        }
    );
    let e = refused(
        &spec_with_constraint(PrimitiveSpec::new(
            "self",
            PrimitiveKind::SelfCollision {
                pairs: vec![["left_hand".into(), "right_wing".into()]],
            },
        )),
        "right_wing",
    );
    assert!(matches!(e, ControlError::UnknownGeometry { .. }));
    let mut s = spec_with_task(hand(wrist()));
    s.levels[0].primitives[1] = PrimitiveSpec::new(
        "right_foot",
        PrimitiveKind::Foot {
            sole: "middle_foot".into(),
            friction: 0.8,
        },
    );
    let e = refused(&s, "middle_foot");
    assert_eq!(
        e,
        ControlError::UnknownGeometry {
            primitive: "right_foot".into(),
            name: "middle_foot".into()
        }
    );
}

#[test]
fn collision_primitives_without_a_collision_model_are_refused() {
    let (model, _) = robot();
    let e = Controller::new(model.clone(), None, &spec_with_task(hand(wrist()))).unwrap_err();
    assert_eq!(
        e,
        ControlError::NoCollisionModel {
            primitive: "left_foot".into()
        }
    );
    assert!(e.to_string().contains("left_foot"));
}

#[test]
fn duplicate_primitive_names_are_refused_across_levels() {
    let mut s = spec_with_task(hand(wrist()));
    s.levels[2].primitives[0].name = "hand".into();
    let e = refused(&s, "hand");
    assert_eq!(
        e,
        ControlError::DuplicateName {
            name: "hand".into()
        }
    );
    let mut s = spec_with_task(hand(wrist()));
    s.levels[1]
        .primitives
        .push(hand(PrimitiveKind::Orientation {
            frame: "r_wrist".into(),
            axes: [true; 3],
        }));
    assert!(matches!(
        refused(&s, "hand"),
        ControlError::DuplicateName { .. }
    ));
}

#[test]
fn a_primitive_in_a_level_of_another_category_is_refused() {
    let e = refused(
        &spec_with_task(PrimitiveSpec::new(
            "foot",
            PrimitiveKind::Foot {
                sole: "left_foot".into(),
                friction: 0.8,
            },
        )),
        "foot",
    );
    assert_eq!(
        e,
        ControlError::WrongCategory {
            primitive: "foot".into(),
            kind: "support",
            level: "task"
        }
    );
    let e = refused(
        &spec_with_task(PrimitiveSpec::new(
            "p",
            PrimitiveKind::JointPosture { joints: vec![] },
        )),
        "posture",
    );
    assert!(matches!(
        e,
        ControlError::WrongCategory {
            kind: "posture",
            level: "task",
            ..
        }
    ));
    let e = refused(&spec_with_constraint(hand(wrist())), "hand");
    assert!(matches!(
        e,
        ControlError::WrongCategory {
            kind: "task",
            level: "constraint",
            ..
        }
    ));
    let e = refused(
        &spec_with_posture(PrimitiveSpec::new("arm", wrist())),
        "arm",
    );
    assert!(matches!(
        e,
        ControlError::WrongCategory {
            kind: "task",
            level: "posture",
            ..
        }
    ));
    // Tasks may sit in a balance level; nothing else may.
    let mut s = spec_with_task(hand(wrist()));
    s.levels.insert(
        1,
        level(
            "balance",
            Category::Balance,
            vec![PrimitiveSpec::new(
                "com",
                PrimitiveKind::CenterOfMass { axes: [true; 3] },
            )],
        ),
    );
    build(&s).unwrap();
    s.levels[1].primitives.push(PrimitiveSpec::new(
        "limits",
        PrimitiveKind::JointLimits { joints: vec![] },
    ));
    assert!(matches!(
        refused(&s, "limits"),
        ControlError::WrongCategory {
            kind: "constraint",
            level: "balance",
            ..
        }
    ));
}

#[test]
fn levels_out_of_hierarchy_order_are_refused() {
    // Tasks above constraints.
    let mut s = spec_with_constraint(PrimitiveSpec::new(
        "limits",
        PrimitiveKind::JointLimits { joints: vec![] },
    ));
    s.levels.swap(1, 2);
    let e = refused(&s, "constraints");
    assert_eq!(
        e,
        ControlError::LevelOrder {
            level: "constraints".into(),
            category: "constraint",
            previous: "task"
        }
    );
    // Postures above tasks, and supports below everything.
    let mut s = spec_with_task(hand(wrist()));
    s.levels.swap(1, 2);
    assert!(matches!(
        refused(&s, "tasks"),
        ControlError::LevelOrder {
            previous: "posture",
            ..
        }
    ));
    let mut s = spec_with_task(hand(wrist()));
    s.levels.rotate_left(1);
    assert!(matches!(
        refused(&s, "supports"),
        ControlError::LevelOrder {
            category: "support",
            ..
        }
    ));
    // Two levels of one category in a row are fine (priorities among tasks).
    let mut s = spec_with_task(hand(wrist()));
    s.levels.insert(
        2,
        level(
            "more_tasks",
            Category::Task,
            vec![PrimitiveSpec::new(
                "head",
                PrimitiveKind::Orientation {
                    frame: "NECK_P_S".into(),
                    axes: [true; 3],
                },
            )],
        ),
    );
    build(&s).unwrap();
}

#[test]
fn empty_hierarchies_and_empty_levels_are_refused() {
    let e = build(&HierarchySpec::default()).unwrap_err();
    assert!(matches!(e, ControlError::Invalid { .. }), "{e}");
    let mut s = spec_with_task(hand(wrist()));
    s.levels
        .insert(1, level("nothing_here", Category::Constraint, vec![]));
    assert!(matches!(
        refused(&s, "nothing_here"),
        ControlError::Invalid { .. }
    ));
}

#[test]
fn a_level_with_more_rows_than_the_solver_takes_is_refused() {
    let poses: Vec<PrimitiveSpec> = [
        "r_wrist",
        "l_wrist",
        "NECK_P_S",
        "R_ELBOW_P_S",
        "L_ELBOW_P_S",
    ]
    .iter()
    .map(|f| {
        PrimitiveSpec::new(
            format!("pose_{f}"),
            PrimitiveKind::Pose {
                frame: f.to_string(),
                offset: [0.0; 3],
                axes: [true; 6],
            },
        )
    })
    .collect();
    let mut s = spec_with_task(hand(wrist()));
    s.levels[1].primitives = poses;
    assert!(matches!(refused(&s, "tasks"), ControlError::Invalid { .. }));
}

#[test]
fn negative_or_non_finite_gains_are_refused_at_build() {
    let with = |g: Gains| spec_with_task(hand(wrist()).with_gains(g));
    let base = gains(100.0, 20.0);
    let mut g = base;
    g.stiffness[2] = -1.0;
    assert!(matches!(
        refused(&with(g), "hand"),
        ControlError::OutOfRange {
            field: "stiffness",
            ..
        }
    ));
    let mut g = base;
    g.damping[0] = -0.1;
    assert!(matches!(
        refused(&with(g), "hand"),
        ControlError::OutOfRange {
            field: "damping",
            ..
        }
    ));
    let mut g = base;
    g.stiffness[1] = f64::NAN;
    assert_eq!(
        refused(&with(g), "stiffness"),
        ControlError::NonFinite {
            primitive: "hand".into(),
            field: "stiffness"
        }
    );
    let mut g = base;
    g.damping[5] = f64::INFINITY;
    assert!(matches!(
        refused(&with(g), "hand"),
        ControlError::NonFinite {
            field: "damping",
            ..
        }
    ));
    for (field, g) in [
        (
            "max_velocity",
            Gains {
                max_velocity: f64::NAN,
                ..base
            },
        ),
        (
            "max_force",
            Gains {
                max_force: f64::NAN,
                ..base
            },
        ),
        (
            "force_gain",
            Gains {
                force_gain: f64::INFINITY,
                ..base
            },
        ),
        (
            "safety_distance",
            Gains {
                safety_distance: f64::INFINITY,
                ..base
            },
        ),
        (
            "hysteresis",
            Gains {
                hysteresis: f64::NAN,
                ..base
            },
        ),
    ] {
        assert_eq!(
            refused(&with(g), field),
            ControlError::NonFinite {
                primitive: "hand".into(),
                field
            }
        );
    }
    for (field, g) in [
        (
            "max_velocity",
            Gains {
                max_velocity: 0.0,
                ..base
            },
        ),
        (
            "max_velocity",
            Gains {
                max_angular_velocity: -1.0,
                ..base
            },
        ),
        (
            "max_force",
            Gains {
                max_force: 0.0,
                ..base
            },
        ),
        (
            "force_gain",
            Gains {
                force_gain: -0.5,
                ..base
            },
        ),
        (
            "hysteresis",
            Gains {
                hysteresis: -0.1,
                ..base
            },
        ),
    ] {
        assert!(
            matches!(refused(&with(g), field), ControlError::OutOfRange { field: f, .. } if f == field)
        );
    }
    // Unlimited speeds and forces are allowed.
    build(&with(Gains {
        max_velocity: f64::INFINITY,
        max_force: f64::INFINITY,
        ..base
    }))
    .unwrap();
}

#[test]
fn an_impedance_law_needs_a_positive_inertia() {
    let mut g = gains(100.0, 20.0);
    g.inertia[1] = 0.0;
    let s = spec_with_task(hand(wrist()).with_law(Law::Impedance).with_gains(g));
    assert_eq!(
        refused(&s, "inertia"),
        ControlError::OutOfRange {
            primitive: "hand".into(),
            field: "inertia",
            reason: "must be > 0 for impedance control".into()
        }
    );
    // The PD law does not use it.
    build(&spec_with_task(hand(wrist()).with_gains(g))).unwrap();
}

#[test]
fn a_safety_distance_at_or_beyond_the_activation_distance_is_refused() {
    for (safety, activation) in [(0.2, 0.1), (0.1, 0.1)] {
        let s = spec_with_constraint(
            PrimitiveSpec::new("limits", PrimitiveKind::JointLimits { joints: vec![] }).with_gains(
                Gains {
                    safety_distance: safety,
                    activation_distance: activation,
                    ..Gains::default()
                },
            ),
        );
        let e = refused(&s, "limits");
        assert!(
            matches!(
                e,
                ControlError::OutOfRange {
                    field: "activation_distance",
                    ..
                }
            ),
            "{e}"
        );
    }
    let s = spec_with_constraint(
        PrimitiveSpec::new("limits", PrimitiveKind::JointLimits { joints: vec![] }).with_gains(
            Gains {
                safety_distance: -0.01,
                ..Gains::default()
            },
        ),
    );
    assert!(matches!(
        refused(&s, "limits"),
        ControlError::OutOfRange {
            field: "safety_distance",
            ..
        }
    ));
}

#[test]
fn a_non_finite_offset_is_refused() {
    let s = spec_with_task(hand(PrimitiveKind::Position {
        frame: "r_wrist".into(),
        offset: [0.0, f64::NAN, 0.0],
        axes: [true; 3],
    }));
    assert_eq!(
        refused(&s, "offset"),
        ControlError::NonFinite {
            primitive: "hand".into(),
            field: "offset"
        }
    );
    let s = spec_with_task(hand(PrimitiveKind::Pose {
        frame: "r_wrist".into(),
        offset: [f64::INFINITY, 0.0, 0.0],
        axes: [true; 6],
    }));
    assert!(matches!(
        refused(&s, "hand"),
        ControlError::NonFinite {
            field: "offset",
            ..
        }
    ));
    let mut s = spec_with_task(hand(wrist()));
    s.levels[0].primitives.push(PrimitiveSpec::new(
        "touch",
        PrimitiveKind::PointContact {
            frame: "l_wrist".into(),
            offset: [0.0, 0.0, f64::NAN],
            friction: 0.5,
        },
    ));
    assert!(matches!(
        refused(&s, "touch"),
        ControlError::NonFinite {
            field: "offset",
            ..
        }
    ));
}

#[test]
fn a_task_with_no_axis_selected_is_refused() {
    for kind in [
        PrimitiveKind::Position {
            frame: "r_wrist".into(),
            offset: [0.0; 3],
            axes: [false; 3],
        },
        PrimitiveKind::Orientation {
            frame: "r_wrist".into(),
            axes: [false; 3],
        },
        PrimitiveKind::Pose {
            frame: "r_wrist".into(),
            offset: [0.0; 3],
            axes: [false; 6],
        },
        PrimitiveKind::CenterOfMass { axes: [false; 3] },
    ] {
        let e = refused(&spec_with_task(hand(kind.clone())), "hand");
        assert!(
            matches!(e, ControlError::OutOfRange { field: "axes", .. }),
            "{kind:?}: {e}"
        );
    }
}

#[test]
fn a_non_positive_friction_or_bad_options_are_refused() {
    let mut s = spec_with_task(hand(wrist()));
    s.levels[0].primitives[0] = PrimitiveSpec::new(
        "left_foot",
        PrimitiveKind::Foot {
            sole: "left_foot".into(),
            friction: 0.0,
        },
    );
    assert!(matches!(
        refused(&s, "left_foot"),
        ControlError::OutOfRange {
            field: "friction",
            ..
        }
    ));
    for (field, o) in [
        (
            "blend_time",
            Options {
                blend_time: -0.01,
                ..Options::default()
            },
        ),
        (
            "discard_threshold",
            Options {
                discard_threshold: f64::NAN,
                ..Options::default()
            },
        ),
        (
            "feasibility_threshold",
            Options {
                feasibility_threshold: f64::INFINITY,
                ..Options::default()
            },
        ),
    ] {
        let mut s = spec_with_task(hand(wrist()));
        s.options = o;
        assert!(
            matches!(refused(&s, field), ControlError::OutOfRange { field: f, .. } if f == field)
        );
    }
}

#[test]
fn an_invalid_initial_goal_is_refused_at_build() {
    let s = spec_with_task(hand(wrist()).with_goal(goal_at([0.3, f64::NAN, 1.0])));
    assert_eq!(
        refused(&s, "position"),
        ControlError::NonFinite {
            primitive: "hand".into(),
            field: "position"
        }
    );
    let s = spec_with_task(
        hand(PrimitiveKind::Orientation {
            frame: "r_wrist".into(),
            axes: [true; 3],
        })
        .with_goal(Goal {
            orientation: Some([0.0, 0.0, 0.0, 2.0]),
            ..Goal::default()
        }),
    );
    assert!(matches!(
        refused(&s, "hand"),
        ControlError::OutOfRange {
            field: "orientation",
            ..
        }
    ));
}

// ---------------------------------------------------------------- run time

/// The reference hierarchy after one cycle at the standing posture, and that state.
fn running() -> (Controller, Vec<f64>, Vec<f64>) {
    let (model, collision) = robot();
    let mut c = build(&reference::hierarchy()).unwrap();
    let q = standing(model, collision);
    let v: Vec<f64> = (0..model.nv)
        .map(|k| 0.01 * ((k % 5) as f64 - 2.0))
        .collect();
    c.update(&q, &v, 0.001).unwrap();
    (c, q, v)
}

/// `a` and `b` give bit-identical cycles from here on.
fn assert_same_cycles(a: &mut Controller, b: &mut Controller, q: &[f64], v: &[f64]) {
    for k in 0..3 {
        let ta = a.update(q, v, 0.001).unwrap().torque.clone();
        let tb = b.update(q, v, 0.001).unwrap().torque.clone();
        assert_eq!(ta, tb, "cycle {k} differs");
        for (pa, pb) in a.primitives().iter().zip(b.primitives()) {
            assert_eq!(pa.state, pb.state, "{} differs", pa.name);
        }
    }
}

/// The default goal with what `set` sets.
fn with(set: impl FnOnce(&mut Goal)) -> Goal {
    let mut g = Goal::default();
    set(&mut g);
    g
}

#[test]
fn set_goal_refuses_bad_goals_and_keeps_the_previous_one() {
    let (mut c, q, v) = running();
    let nj = c.model().nv - 6;
    c.set_goal("right_hand", &goal_at([0.3, -0.3, 1.0]))
        .unwrap();
    let mut reference = c.clone();
    let nan = f64::NAN;
    let posture_ok: Vec<f64> = (0..nj).map(|k| q[k + 7]).collect();
    let non_finite = |primitive: &str, field| ControlError::NonFinite {
        primitive: primitive.into(),
        field,
    };
    let not_applicable = |primitive: &str, kind, field| ControlError::NotApplicable {
        primitive: primitive.into(),
        kind,
        field,
    };
    let mut bad_posture = posture_ok.clone();
    bad_posture[3] = nan;
    let cases: Vec<(&str, Goal, ControlError)> = vec![
        (
            "nobody",
            goal_at([0.0; 3]),
            ControlError::UnknownPrimitive {
                name: "nobody".into(),
            },
        ),
        (
            "right_hand",
            // A valid position with an invalid velocity: nothing is applied.
            Goal {
                position: Some([0.5, -0.2, 0.9]),
                velocity: Some([0.0, nan, 0.0, 0.0, 0.0, 0.0]),
                ..Goal::default()
            },
            non_finite("right_hand", "velocity"),
        ),
        (
            "right_hand",
            goal_at([f64::INFINITY, 0.0, 1.0]),
            non_finite("right_hand", "position"),
        ),
        (
            "head",
            with(|g| g.orientation = Some([0.0, nan, 0.0, 1.0])),
            non_finite("head", "orientation"),
        ),
        (
            "right_hand",
            with(|g| g.force = Some([0.0, 0.0, nan, 0.0, 0.0, 0.0])),
            non_finite("right_hand", "force"),
        ),
        (
            "right_hand",
            with(|g| g.measured_force = Some([f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0.0, 0.0])),
            non_finite("right_hand", "measured_force"),
        ),
        (
            "right_hand",
            with(|g| g.acceleration = Some([nan; 6])),
            non_finite("right_hand", "acceleration"),
        ),
        (
            "posture",
            with(|g| g.posture = Some(vec![0.0; nj - 1])),
            ControlError::WrongSize {
                primitive: "posture".into(),
                field: "posture",
                got: nj - 1,
                expected: nj,
            },
        ),
        (
            "posture",
            with(|g| g.posture = Some(bad_posture)),
            non_finite("posture", "posture"),
        ),
        (
            "com",
            with(|g| g.orientation = Some([0.0, 0.0, 0.0, 1.0])),
            not_applicable("com", "center_of_mass", "orientation"),
        ),
        (
            "head",
            goal_at([0.0, 0.0, 1.5]),
            not_applicable("head", "orientation", "position"),
        ),
        (
            "right_hand",
            with(|g| g.posture = Some(posture_ok.clone())),
            not_applicable("right_hand", "pose", "posture"),
        ),
        (
            "posture",
            with(|g| g.velocity = Some([0.0; 6])),
            not_applicable("posture", "joint_posture", "velocity"),
        ),
        (
            "joint_limits",
            goal_at([0.0; 3]),
            not_applicable("joint_limits", "joint_limits", "position"),
        ),
        (
            "left_foot",
            with(|g| g.force = Some([0.0; 6])),
            not_applicable("left_foot", "foot", "force"),
        ),
    ];
    for (name, goal, expect) in cases {
        assert_eq!(
            c.set_goal(name, &goal),
            Err(expect),
            "goal {goal:?} for {name}"
        );
    }
    // Out-of-range values, with a reason that names the value.
    let e = c
        .set_goal(
            "head",
            &Goal {
                orientation: Some([0.0, 0.0, 0.6, 0.6]),
                ..Goal::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::OutOfRange {
                field: "orientation",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("head"));
    let knee = c.model().dof_index("R_KNEE").unwrap() - 6;
    let mut bent = posture_ok.clone();
    bent[knee] = -0.1; // below the knee's lower limit of 0
    let e = c
        .set_goal(
            "posture",
            &Goal {
                posture: Some(bent),
                ..Goal::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::OutOfRange {
                field: "posture",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("R_KNEE"), "'{e}' names the joint");
    // Nothing of it reached the controller.
    assert_eq!(
        c.primitive("right_hand").unwrap().goal_position(),
        [0.3, -0.3, 1.0]
    );
    assert_same_cycles(&mut c, &mut reference, &q, &v);
    // And a valid goal still goes through.
    c.set_goal("right_hand", &goal_at([0.5, -0.2, 0.9]))
        .unwrap();
    assert_eq!(
        c.primitive("right_hand").unwrap().goal_position(),
        [0.5, -0.2, 0.9]
    );
}

#[test]
fn a_nearly_unit_quaternion_is_accepted_and_normalised() {
    let (mut c, _, _) = running();
    c.set_goal(
        "head",
        &Goal {
            orientation: Some([0.0, 0.0, 0.0, 1.0005]),
            ..Goal::default()
        },
    )
    .unwrap();
    let o = c.primitive("head").unwrap().goal_orientation();
    assert!(
        (o.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12,
        "{o:?}"
    );
}

#[test]
fn set_gains_refuses_bad_gains_and_keeps_the_previous_ones() {
    let (mut c, q, v) = running();
    let mut reference = c.clone();
    let before = c.primitive("com").unwrap().gains;
    let base = gains(100.0, 20.0);
    let mut neg = base;
    neg.stiffness[0] = -5.0;
    let mut nan = base;
    nan.damping[1] = f64::NAN;
    assert!(matches!(
        c.set_gains("com", &neg),
        Err(ControlError::OutOfRange {
            field: "stiffness",
            ..
        })
    ));
    assert_eq!(
        c.set_gains("com", &nan),
        Err(ControlError::NonFinite {
            primitive: "com".into(),
            field: "damping"
        })
    );
    assert!(matches!(
        c.set_gains(
            "obstacles",
            &Gains {
                safety_distance: 0.3,
                activation_distance: 0.2,
                ..base
            }
        ),
        Err(ControlError::OutOfRange {
            field: "activation_distance",
            ..
        })
    ));
    assert_eq!(
        c.set_gains("nobody", &base),
        Err(ControlError::UnknownPrimitive {
            name: "nobody".into()
        })
    );
    assert_eq!(c.primitive("com").unwrap().gains, before);
    assert_same_cycles(&mut c, &mut reference, &q, &v);
    assert_eq!(
        c.set_enabled("nobody", true),
        Err(ControlError::UnknownPrimitive {
            name: "nobody".into()
        })
    );
}

#[test]
fn set_obstacles_refuses_bad_shapes_and_keeps_the_previous_ones() {
    let (mut c, q, v) = running();
    let ball = Shape::Sphere {
        center: Vec3::new(0.3, -0.4, 0.9),
        radius: 0.05,
    };
    c.set_obstacles(&[ball], &[Vec3::new(0.0, 0.1, 0.0)])
        .unwrap();
    let mut reference = c.clone();
    let too_many = vec![ball; MAX_OBSTACLES + 1];
    assert!(matches!(
        c.set_obstacles(&too_many, &[]),
        Err(ControlError::OutOfRange { field: "count", .. })
    ));
    let bad_shapes = [
        Shape::Sphere {
            center: Vec3::new(f64::NAN, 0.0, 1.0),
            radius: 0.1,
        },
        Shape::Sphere {
            center: Vec3::new(0.3, 0.0, 1.0),
            radius: -0.1,
        },
        Shape::Capsule {
            a: Vec3::ZERO,
            b: Vec3::new(0.0, f64::INFINITY, 0.0),
            radius: 0.1,
        },
        Shape::Box {
            center: Vec3::ZERO,
            rotation: Mat3::IDENTITY,
            half_extents: Vec3::new(0.1, -0.1, 0.1),
        },
    ];
    for s in bad_shapes {
        let e = c.set_obstacles(&[ball, s], &[]).unwrap_err();
        assert!(
            matches!(e, ControlError::OutOfRange { field: "shape", .. }),
            "{s:?}: {e}"
        );
        assert!(
            e.to_string().contains("obstacle 1"),
            "'{e}' names the obstacle"
        );
    }
    assert_eq!(
        c.set_obstacles(&[ball, ball], &[Vec3::ZERO]),
        Err(ControlError::WrongSize {
            primitive: "obstacles".into(),
            field: "velocities",
            got: 1,
            expected: 2
        })
    );
    assert_eq!(c.obstacles(), &[ball]);
    assert_same_cycles(&mut c, &mut reference, &q, &v);
    // Nine obstacles never fit; eight do.
    c.set_obstacles(&vec![ball; MAX_OBSTACLES], &[]).unwrap();
}

/// A non-finite obstacle velocity reaches the constraint law (the row's
/// distance rate) and poisons the torques.
#[test]
fn set_obstacles_refuses_a_non_finite_velocity() {
    let (mut c, _, _) = running();
    let ball = Shape::Sphere {
        center: Vec3::new(0.3, -0.4, 0.9),
        radius: 0.05,
    };
    let e = c.set_obstacles(&[ball], &[Vec3::new(0.0, f64::NAN, 0.0)]);
    assert!(
        matches!(
            e,
            Err(ControlError::NonFinite { .. } | ControlError::OutOfRange { .. })
        ),
        "{e:?}"
    );
    assert!(c.obstacles().is_empty());
}

#[test]
fn update_refuses_a_bad_state_and_keeps_working() {
    let (mut c, q, v) = running();
    let mut reference = c.clone();
    let (nq, nv) = (q.len(), v.len());
    assert_eq!(
        c.update(&q[..nq - 1], &v, 0.001),
        Err(CycleError::WrongStateSize)
    );
    assert_eq!(
        c.update(&q, &[v.as_slice(), &[0.0]].concat(), 0.001),
        Err(CycleError::WrongStateSize)
    );
    assert_eq!(c.update(&[], &[], 0.001), Err(CycleError::WrongStateSize));
    let mut bad_q = q.clone();
    bad_q[20] = f64::NAN;
    assert_eq!(c.update(&bad_q, &v, 0.001), Err(CycleError::NonFiniteState));
    let mut bad_v = v.clone();
    bad_v[nv - 1] = f64::INFINITY;
    assert_eq!(c.update(&q, &bad_v, 0.001), Err(CycleError::NonFiniteState));
    assert_eq!(c.update(&q, &v, f64::NAN), Err(CycleError::NonFiniteState));
    assert!(!CycleError::NonFiniteState.to_string().is_empty());
    assert_same_cycles(&mut c, &mut reference, &q, &v);
}

// ---------------------------------------------------------------- property

fn unit_quaternion() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0f64..1.0)
        .prop_filter("not too short", |x| {
            x.iter().map(|v| v * v).sum::<f64>() > 0.01
        })
        .prop_map(|x| {
            let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            [x[0] / n, x[1] / n, x[2] / n, x[3] / n]
        })
}

/// Valid gains: any law-independent values in their allowed ranges, the
/// damping above the `Kp dt / 2` that a sampled spring needs at 1 kHz
/// (`strata_control::bounds`).
fn valid_gains() -> impl Strategy<Value = Gains> {
    (
        prop::array::uniform6(0.0f64..1000.0),
        prop::array::uniform6(0.01f64..100.0),
        (0.01f64..5.0, 0.01f64..5.0, 1.0f64..1000.0),
        (0.0f64..0.1, 0.01f64..0.3, 0.0f64..1.0),
    )
        .prop_map(
            |(
                stiffness,
                damping,
                (max_velocity, max_angular_velocity, max_force),
                (safety, span, hysteresis),
            )| Gains {
                stiffness,
                damping: std::array::from_fn(|i| damping[i] + stiffness[i] * 0.0005),
                max_velocity,
                max_angular_velocity,
                max_force,
                safety_distance: safety,
                activation_distance: safety + span,
                hysteresis,
                ..Gains::default()
            },
        )
}

#[derive(Debug, Clone)]
struct Case {
    com: [f64; 3],
    hand: [f64; 3],
    hand_orientation: [f64; 4],
    head: [f64; 4],
    /// Posture goal as fractions of each joint's range.
    posture: Vec<f64>,
    gains: Vec<Gains>,
    obstacle: [f64; 3],
    seed: u64,
}

fn cases() -> impl Strategy<Value = Case> {
    let cube = || (-1.5f64..1.5, -1.5f64..1.5, -0.5f64..2.5).prop_map(|(x, y, z)| [x, y, z]);
    (
        (cube(), cube(), cube()),
        (unit_quaternion(), unit_quaternion()),
        prop::collection::vec(0.0f64..=1.0, 44),
        prop::collection::vec(valid_gains(), 8),
        any::<u64>(),
    )
        .prop_map(
            |((com, hand, obstacle), (hand_orientation, head), posture, gains, seed)| Case {
                com,
                hand,
                hand_orientation,
                head,
                posture,
                gains,
                obstacle,
                seed,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_valid_goals_gains_and_states_give_finite_torques(case in cases()) {
        let (model, collision) = robot();
        let mut c = build(&reference::hierarchy()).unwrap();
        let limits = model.dof_limits();
        let posture: Vec<f64> = (6..model.nv)
            .map(|k| limits[k].lower + case.posture[k - 6] * (limits[k].upper - limits[k].lower))
            .collect();
        c.set_goal("com", &Goal { position: Some(case.com), ..Goal::default() }).unwrap();
        c.set_goal("right_hand", &Goal { position: Some(case.hand), orientation: Some(case.hand_orientation), ..Goal::default() }).unwrap();
        c.set_goal("head", &Goal { orientation: Some(case.head), ..Goal::default() }).unwrap();
        c.set_goal("posture", &Goal { posture: Some(posture), ..Goal::default() }).unwrap();
        let names: Vec<String> = c.primitives().iter().map(|p| p.name.clone()).collect();
        for (name, g) in names.iter().zip(&case.gains) {
            c.set_gains(name, g).unwrap();
        }
        c.set_obstacles(&[Shape::Sphere { center: Vec3(case.obstacle), radius: 0.1 }], &[Vec3::new(0.0, 0.2, 0.0)]).unwrap();
        let q0 = standing(model, collision);
        let mut rng = strata_model::SplitMix64(case.seed);
        for _ in 0..4 {
            let mut q = q0.clone();
            for (i, x) in q.iter_mut().enumerate() {
                *x += match i {
                    0..=2 => rng.range(-0.05, 0.05),
                    3..=6 => 0.0,
                    _ => rng.range(-0.1, 0.1),
                };
            }
            let v: Vec<f64> = (0..model.nv).map(|_| rng.range(-0.5, 0.5)).collect();
            let out = c.update(&q, &v, 0.001);
            prop_assert!(out.is_ok(), "{:?}", out.err());
            let out = out.unwrap();
            prop_assert!(out.torque.iter().all(|t| t.is_finite()));
            prop_assert!(out.qdd.iter().chain(&out.support_forces).all(|t| t.is_finite()));
        }
    }
}
