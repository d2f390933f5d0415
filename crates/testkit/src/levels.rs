//! Builders for the levels and primitives that the control tests write
//! again and again on JVRC-1: the two foot supports, the CoM balance task,
//! hand tasks, the whole-body posture, and the standing hierarchy they make
//! together (paper Eq. 2: supports -> balance -> tasks -> postures).

use strata_control::{
    Category, Gains, Goal, HierarchySpec, LevelSpec, MirrorPair, Options, PrimitiveKind,
    PrimitiveSpec,
};

/// Friction coefficient of the feet in [`feet`].
pub const FOOT_FRICTION: f64 = 0.8;

/// PD gains: stiffness `K_p = kp` and damping `K_d = kd` on every axis, the
/// other gains at their defaults.
pub fn pd(kp: f64, kd: f64) -> Gains {
    Gains {
        stiffness: [kp; 6],
        damping: [kd; 6],
        ..Gains::default()
    }
}

/// [`pd`] gains with speed caps of 10 m/s and 10 rad/s, far above what the
/// tests command, so that a test's PD law is never saturated unless it
/// sets a cap of its own.
pub fn gains(kp: f64, kd: f64) -> Gains {
    Gains {
        max_velocity: 10.0,
        max_angular_velocity: 10.0,
        ..pd(kp, kd)
    }
}

/// `base` gains with the speed cap `max_velocity` (m/s, rad/s for joints).
pub fn capped(max_velocity: f64, base: Gains) -> Gains {
    Gains {
        max_velocity,
        ..base
    }
}

/// A level named `name` of `category`.
pub fn level(name: &str, category: Category, primitives: Vec<PrimitiveSpec>) -> LevelSpec {
    LevelSpec {
        name: name.into(),
        category,
        primitives,
    }
}

/// A foot support `name` on the sole of the same name, friction
/// [`FOOT_FRICTION`].
pub fn foot(name: &str) -> PrimitiveSpec {
    PrimitiveSpec::new(
        name,
        PrimitiveKind::Foot {
            sole: name.into(),
            friction: FOOT_FRICTION,
        },
    )
}

/// The `supports` level: `left_foot` and `right_foot` ([`foot`]).
pub fn feet() -> LevelSpec {
    level(
        "supports",
        Category::Support,
        vec![foot("left_foot"), foot("right_foot")],
    )
}

/// The gains of a constraint: potential-field `base` gains acting inside
/// `activation` (m or rad) of the limit, holding `safety` from it (paper
/// Eq. 14-17).
pub fn zone(safety: f64, activation: f64, base: Gains) -> Gains {
    Gains {
        safety_distance: safety,
        activation_distance: activation,
        ..base
    }
}

/// A `joint_limits` constraint on `joints`.
pub fn joint_limits(joints: Vec<String>) -> PrimitiveSpec {
    PrimitiveSpec::new("joint_limits", PrimitiveKind::JointLimits { joints })
}

/// An `obstacles` constraint on the collision capsules `capsules`.
pub fn obstacles(capsules: &[&str]) -> PrimitiveSpec {
    PrimitiveSpec::new(
        "obstacles",
        PrimitiveKind::Obstacles {
            capsules: names(capsules),
        },
    )
}

/// The `com` primitive: the centre of mass, horizontal axes (x, y) only.
pub fn com(gains: Gains) -> PrimitiveSpec {
    PrimitiveSpec::new(
        "com",
        PrimitiveKind::CenterOfMass {
            axes: [true, true, false],
        },
    )
    .with_gains(gains)
}

/// The `balance` level holding [`com`].
pub fn balance(gains: Gains) -> LevelSpec {
    level("balance", Category::Balance, vec![com(gains)])
}

/// A `constraints` level.
pub fn constraints(primitives: Vec<PrimitiveSpec>) -> LevelSpec {
    level("constraints", Category::Constraint, primitives)
}

/// A `tasks` level.
pub fn tasks(primitives: Vec<PrimitiveSpec>) -> LevelSpec {
    level("tasks", Category::Task, primitives)
}

/// A 3D position task `name` at the origin of `frame`.
pub fn position(name: &str, frame: &str) -> PrimitiveSpec {
    PrimitiveSpec::new(
        name,
        PrimitiveKind::Position {
            frame: frame.into(),
            offset: [0.0; 3],
            axes: [true; 3],
        },
    )
}

/// A 6D pose task `name` at the origin of `frame`: [`position`] with the
/// orientation axes too.
pub fn pose(name: &str, frame: &str) -> PrimitiveSpec {
    PrimitiveSpec {
        kind: PrimitiveKind::Pose {
            frame: frame.into(),
            offset: [0.0; 3],
            axes: [true; 6],
        },
        ..position(name, frame)
    }
}

/// A 3D orientation task `name` of `frame`.
pub fn orientation(name: &str, frame: &str) -> PrimitiveSpec {
    PrimitiveSpec::new(
        name,
        PrimitiveKind::Orientation {
            frame: frame.into(),
            axes: [true; 3],
        },
    )
}

/// The `posture` primitive: every actuated joint (a joint posture with no
/// joint list).
pub fn posture(gains: Gains) -> PrimitiveSpec {
    PrimitiveSpec::new("posture", PrimitiveKind::JointPosture { joints: vec![] }).with_gains(gains)
}

/// A `postures` level.
pub fn postures(primitives: Vec<PrimitiveSpec>) -> LevelSpec {
    level("postures", Category::Posture, primitives)
}

/// The mirror pair `L_<joint>` / `R_<joint>` of a symmetry posture, which
/// drives `q_L - sign q_R` to zero.
pub fn mirror(joint: &str, sign: f64) -> MirrorPair {
    MirrorPair {
        left: format!("L_{joint}"),
        right: format!("R_{joint}"),
        sign,
    }
}

/// A goal position `p` (world, m), nothing else.
pub fn goal_at(p: [f64; 3]) -> Goal {
    Goal {
        position: Some(p),
        ..Goal::default()
    }
}

/// JVRC-1 standing: [`feet`], [`balance`] with `gains(100, 20)`, a `tasks`
/// level holding `tasks` (none when empty), and [`postures`] with
/// `gains(30, 11)`; default options.
pub fn standing_hierarchy(tasks: Vec<PrimitiveSpec>) -> HierarchySpec {
    let mut levels = vec![feet(), balance(gains(100.0, 20.0))];
    if !tasks.is_empty() {
        levels.push(self::tasks(tasks));
    }
    levels.push(postures(vec![posture(gains(30.0, 11.0))]));
    HierarchySpec {
        levels,
        options: Options::default(),
    }
}

/// Names as owned strings.
pub fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}
