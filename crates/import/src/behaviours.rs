//! The `stand` and `reach` behaviours of an imported robot, in the layout
//! of JVRC-1's (`robots/jvrc1/behaviours/`), with its gains scaled to the
//! robot's size.
//!
//! The gains are accelerations per unit of error (stiffness 1/s^2, damping
//! 1/s): the operational-space law multiplies them by each task's own
//! inertia, so the robot's mass enters through the model and needs no
//! factor. Its size does: a robot `s` times JVRC-1's size keeps JVRC-1's
//! dynamics under Froude scaling (times scale with `sqrt(s)`), so
//! stiffness scales with `1/s`, damping with `1/sqrt(s)`, linear velocity
//! limits with `sqrt(s)`, angular ones with `1/sqrt(s)`, distances with
//! `s`; angles (joint-limit margins) do not scale.
//!
//! ## Balance: the robot's own inverted pendulum
//! The centre-of-mass task is the one gain that Froude similarity cannot
//! carry over from JVRC-1, because what bounds it is the sole, and the
//! sole's length against the height of the centre of mass is a proportion
//! of the robot, not of its size. Every acceleration `a` the CoM task asks
//! for must be made by moving the centre of pressure: on the linear
//! inverted pendulum (CoM height `z`, `omega = sqrt(g / z)`) the CoM obeys
//! `x'' = omega^2 (x - p)`, so a law `x'' = -kp e - kd e'` asks for the CoP
//! `p = x + (kp e + kd e') / omega^2`, and the feet tip as soon as that
//! leaves the sole. With JVRC-1's task gains (100/s^2, 20/s, scaled) the
//! law cancels a push almost as it comes: under a push of 10 % of the
//! weight at the torso for 0.1 s (the `stand` scenario) the planned
//! support force equals the push (-92 N against 89 N on Talos at the end
//! of the push, a deceleration of 0.1 g), which needs the CoP `0.1 z`
//! ahead of the CoM;
//! Talos (CoM 0.905 m high, sole half-length 9.76 cm: at most 0.108 g)
//! planned it 11.0 to 11.3 cm ahead of the sole centre (9.4 cm for the
//! deceleration, 1.6 cm for the angular momentum the lower levels ask
//! for, mostly the posture resisting the joint motion the push causes:
//! with the posture all but off, 8.2 cm and Talos stands), and fell.
//! JVRC-1 (0.874 m, 9.94 cm) and G1 (0.688 m, 8.78 cm) have the longer
//! feet for their height and stood.
//!
//! So `com` gets the gains of capture-point control of the robot's own
//! pendulum: the capture point `xi = x + x' / omega` diverges as
//! `xi' = omega (xi - p)`, and `p = xi + (k / omega) (xi - xi_goal)` makes
//! it converge at rate `k`; written as a CoM law that is
//! `kp = k omega`, `kd = omega + k`. With `k = omega` (critically damped,
//! both poles at `-omega`): `kp = omega^2 = g / z`, `kd = 2 omega`, and the
//! CoP asked for is `p - x_goal = 2 (xi - xi_goal)`, twice the capture
//! point's offset (the least CoP that stops the pendulum is the capture
//! point itself): a push whose capture point stays within half the sole
//! is taken by the ankles alone, whatever the robot's proportions (10 %
//! of the weight for 0.1 s leaves `x' = 0.098 m/s`, a capture point
//! `x' / omega` of 3.2 cm on Talos).
//!
//! The pendulum length is the leg length the scale is measured on (hip
//! joint to sole centre; the CoM of JVRC-1, Talos and G1 stands 1.02, 1.11
//! and 1.00 times as high), which puts `omega` at most 6 % above the
//! pendulum's and keeps the law Froude consistent (`g / l` scales as
//! `1 / s`, like every other stiffness). JVRC-1's size gets 11.5/s^2 and
//! 6.77/s, Talos 12.1/s^2 and 6.95/s: under the same push Talos plans its
//! CoP at most 6.1 cm ahead of the sole centre (62 % of the half-length),
//! the CoM moves 10 mm and comes back; JVRC-1 plans 5.7 cm (57 %, 7.8 cm
//! with its task gains).
//!
//! The other tasks keep JVRC-1's gains scaled by size. The hip height is
//! vertical; the torso's orientation keeps the trunk's angular momentum
//! out of the CoP (with JVRC-1's CoM gains, softening the torso or the hip
//! to 10/s^2, 3/s did not save Talos), and with the balance law above the
//! posture's share of the CoP is 4 mm.

use strata_schemas::behaviour::{CategoryMsg, KindMsg, LevelMsg, PrimitiveMsg};
use strata_schemas::{BehaviourSpec, GainsMsg, GoalMsg, PerAxis, Policy};

use crate::derive::JVRC1_LEG_LENGTH;
use crate::sole::round_dec;

/// Gravity (m/s^2), for the balance gains.
const GRAVITY: f64 = 9.81;

/// Coulomb friction of the feet (JVRC-1's).
pub(crate) const FRICTION: f64 = 0.6;
/// Safety distance of a prismatic joint's limits, as a fraction of the
/// smallest prismatic range.
pub(crate) const PRISMATIC_SAFETY: f64 = 0.05;
/// Activation distance of a prismatic joint's limits, as a fraction of the
/// smallest prismatic range (the posture starts a quarter of the range in).
pub(crate) const PRISMATIC_ACTIVATION: f64 = 0.2;

/// Which links and capsules the behaviours name.
pub(crate) struct Names {
    /// Soles `left_foot`, `right_foot`; empty for a fixed base.
    pub(crate) soles: Vec<String>,
    /// Every actuated revolute joint (limits in rad).
    pub(crate) joints: Vec<String>,
    /// Every actuated prismatic joint (limits in m), with the smallest of
    /// their ranges (m).
    pub(crate) prismatic: Option<(Vec<String>, f64)>,
    /// Self-collision pairs.
    pub(crate) pairs: Vec<[String; 2]>,
    /// Capsules of the reaching arm, for obstacle avoidance.
    pub(crate) arm_capsules: Vec<String>,
    /// Hand frames with their primitive names: `right_hand` (the one that
    /// reaches) then `left_hand` for two arms; `hand` for one.
    pub(crate) hands: Vec<(String, String)>,
    /// The head frame, with the world axes its task controls (those the
    /// joints between the torso and the head turn about).
    pub(crate) head: Option<(String, [bool; 3])>,
    /// The root link (hip height), floating base only.
    pub(crate) hip: Option<String>,
    /// The torso link, floating base only, with the world axes its task
    /// controls (those the joints between the root and the torso turn
    /// about).
    pub(crate) torso: Option<(String, [bool; 3])>,
}

/// Size relative to JVRC-1 and the gains that follow.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scale(pub(crate) f64);

impl Scale {
    fn stiffness(&self, x: f64) -> f64 {
        sig(x / self.0)
    }
    fn damping(&self, x: f64) -> f64 {
        sig(x / self.0.sqrt())
    }
    fn speed(&self, x: f64) -> f64 {
        sig(x * self.0.sqrt())
    }
    fn angular_speed(&self, x: f64) -> f64 {
        sig(x / self.0.sqrt())
    }
    /// A distance (m) for this size.
    pub(crate) fn distance(&self, x: f64) -> f64 {
        sig(x * self.0)
    }

    /// A task's gains: JVRC-1's 100, 20 and a velocity limit.
    fn task(&self, angular: bool) -> GainsMsg {
        GainsMsg {
            stiffness: Some(PerAxis::Uniform(self.stiffness(100.0))),
            damping: Some(PerAxis::Uniform(self.damping(20.0))),
            max_velocity: (!angular).then_some(Some(self.speed(0.3))),
            max_angular_velocity: angular.then_some(Some(self.angular_speed(1.0))),
            ..GainsMsg::default()
        }
    }

    /// The pendulum frequency `omega = sqrt(g / l)` (1/s) of a leg `l`
    /// long (the scale's reference, JVRC-1's leg, times the scale).
    pub(crate) fn pendulum_frequency(&self) -> f64 {
        (GRAVITY / (JVRC1_LEG_LENGTH * self.0)).sqrt()
    }

    /// The centre-of-mass task's gains: capture-point control of the
    /// robot's inverted pendulum converging at its own rate `omega`,
    /// `omega^2` and `2 omega` (see the module's doc), and JVRC-1's velocity
    /// limit.
    fn balance(&self) -> GainsMsg {
        let omega = self.pendulum_frequency();
        GainsMsg {
            stiffness: Some(PerAxis::Uniform(sig(omega * omega))),
            damping: Some(PerAxis::Uniform(sig(2.0 * omega))),
            max_velocity: Some(Some(self.speed(0.3))),
            ..GainsMsg::default()
        }
    }

    /// A constraint's gains: JVRC-1's 400, 40 and its distances (scaled
    /// unless they are angles).
    fn constraint(&self, safety: f64, activation: f64, angles: bool) -> GainsMsg {
        let d = |x: f64| if angles { x } else { self.distance(x) };
        GainsMsg {
            stiffness: Some(PerAxis::Uniform(self.stiffness(400.0))),
            damping: Some(PerAxis::Uniform(self.damping(40.0))),
            safety_distance: Some(d(safety)),
            activation_distance: Some(d(activation)),
            ..GainsMsg::default()
        }
    }

    /// The posture's gains: JVRC-1's 30, 11, 1 rad/s.
    fn posture(&self) -> GainsMsg {
        GainsMsg {
            stiffness: Some(PerAxis::Uniform(self.stiffness(30.0))),
            damping: Some(PerAxis::Uniform(self.damping(11.0))),
            max_velocity: Some(Some(self.angular_speed(1.0))),
            ..GainsMsg::default()
        }
    }
}

/// Three significant digits.
fn sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    round_dec(x, digits)
}

fn primitive(name: &str, kind: KindMsg, gains: GainsMsg) -> PrimitiveMsg {
    PrimitiveMsg {
        name: name.to_string(),
        kind,
        law: Default::default(),
        gains,
        goal: GoalMsg::default(),
        enabled: true,
        policy: None,
        fallback: None,
        sensor: None,
    }
}

fn level(name: &str, category: CategoryMsg, primitives: Vec<PrimitiveMsg>) -> Option<LevelMsg> {
    (!primitives.is_empty()).then(|| LevelMsg {
        name: name.to_string(),
        category,
        primitives,
    })
}

/// `stand` and `reach`.
pub(crate) fn behaviours(names: &Names, scale: Scale) -> [BehaviourSpec; 2] {
    let floating = !names.soles.is_empty();
    let supports = || {
        names
            .soles
            .iter()
            .map(|s| {
                primitive(
                    s,
                    KindMsg::Foot {
                        sole: s.clone(),
                        friction: FRICTION,
                    },
                    GainsMsg::default(),
                )
            })
            .collect::<Vec<_>>()
    };
    let joint_limits = || {
        primitive(
            "joint_limits",
            KindMsg::JointLimits {
                joints: names.joints.clone(),
            },
            scale.constraint(0.05, 0.2, true),
        )
    };
    // Slides (gripper fingers: a few centimetres) keep distances that are
    // fractions of their range: the revolute joints' 0.05 would exceed it.
    let prismatic_limits = || {
        names.prismatic.as_ref().map(|(joints, range)| {
            primitive(
                "prismatic_limits",
                KindMsg::JointLimits {
                    joints: joints.clone(),
                },
                scale.constraint(
                    sig(PRISMATIC_SAFETY * range),
                    sig(PRISMATIC_ACTIVATION * range),
                    true,
                ),
            )
        })
    };
    let self_collision = || {
        (!names.pairs.is_empty()).then(|| {
            primitive(
                "self_collision",
                KindMsg::SelfCollision {
                    pairs: names.pairs.clone(),
                },
                scale.constraint(0.03, 0.12, false),
            )
        })
    };
    let balance = || {
        if floating {
            vec![primitive(
                "com",
                KindMsg::CenterOfMass {
                    axes: [true, true, false],
                },
                scale.balance(),
            )]
        } else {
            Vec::new()
        }
    };
    let body = || {
        let mut out = Vec::new();
        if let Some(hip) = &names.hip {
            out.push(primitive(
                "hip",
                KindMsg::Position {
                    frame: hip.clone(),
                    offset: [0.0; 3],
                    axes: [false, false, true],
                },
                scale.task(false),
            ));
        }
        if let Some((torso, axes)) = names.torso.as_ref().filter(|(_, a)| a.contains(&true)) {
            out.push(primitive(
                "torso",
                KindMsg::Orientation {
                    frame: torso.clone(),
                    axes: *axes,
                },
                scale.task(true),
            ));
        }
        out
    };
    let posture = || {
        vec![primitive(
            "posture",
            KindMsg::JointPosture { joints: Vec::new() },
            scale.posture(),
        )]
    };

    let mut stand_constraints = vec![joint_limits()];
    stand_constraints.extend(prismatic_limits());
    stand_constraints.extend(self_collision());
    let stand_levels = [
        level("supports", CategoryMsg::Support, supports()),
        level("constraints", CategoryMsg::Constraint, stand_constraints),
        level("balance", CategoryMsg::Balance, balance()),
        level("tasks", CategoryMsg::Task, body()),
        level("postures", CategoryMsg::Posture, posture()),
    ];
    let stand = BehaviourSpec {
        name: "stand".into(),
        description: if floating {
            "Stand on both feet: supports, joint limits, self-collision, centre of mass over the support polygon, hip height, torso orientation, whole-body posture (derived by strata robot import).".into()
        } else {
            "Hold still: joint limits, self-collision, whole-body posture (derived by strata robot import).".into()
        },
        levels: stand_levels.into_iter().flatten().collect(),
        options: Default::default(),
        obstacles: Vec::new(),
        policy: Policy::Notify,
        fallback: None,
    };

    let mut reach_constraints = vec![joint_limits()];
    reach_constraints.extend(prismatic_limits());
    if !names.arm_capsules.is_empty() {
        reach_constraints.push(primitive(
            "obstacles",
            KindMsg::Obstacles {
                capsules: names.arm_capsules.clone(),
            },
            scale.constraint(0.05, 0.15, false),
        ));
    }
    reach_constraints.extend(self_collision());
    let mut tasks = Vec::new();
    for (i, (primitive_name, frame)) in names.hands.iter().enumerate() {
        let mut p = primitive(
            primitive_name,
            KindMsg::Position {
                frame: frame.clone(),
                offset: [0.0; 3],
                axes: [true; 3],
            },
            scale.task(false),
        );
        if i == 0 {
            p.policy = Some(Policy::Retreat);
        } else {
            p.enabled = false;
        }
        tasks.push(p);
    }
    let head = names.head.as_ref().filter(|(_, a)| a.contains(&true));
    if let Some((frame, axes)) = head {
        tasks.push(primitive(
            "head",
            KindMsg::Orientation {
                frame: frame.clone(),
                axes: *axes,
            },
            scale.task(true),
        ));
    }
    let reacher = names.hands.first().map_or("hand", |h| h.0.as_str());
    let reach_levels = [
        level("supports", CategoryMsg::Support, supports()),
        level("constraints", CategoryMsg::Constraint, reach_constraints),
        level("balance", CategoryMsg::Balance, balance()),
        level("tasks", CategoryMsg::Task, tasks),
        level("body", CategoryMsg::Task, body()),
        level("postures", CategoryMsg::Posture, posture()),
    ];
    let reach = BehaviourSpec {
        name: "reach".into(),
        description: format!(
            "{} and reach with the {} (position task, retreat to the last feasible goal when infeasible){}; arm obstacle avoidance against the obstacles given at run time (derived by strata robot import).",
            if floating { "Stand" } else { "Hold" },
            reacher.replace('_', " "),
            if head.is_some() {
                " while the head keeps its orientation"
            } else {
                ""
            },
        ),
        levels: reach_levels.into_iter().flatten().collect(),
        options: Default::default(),
        obstacles: Vec::new(),
        policy: Policy::Notify,
        fallback: None,
    };
    [stand, reach]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_keep_three_significant_digits_and_scale_as_froude() {
        assert_eq!(sig(123.456), 123.0);
        assert_eq!(sig(0.012345), 0.0123);
        let s = Scale(4.0);
        assert_eq!(s.stiffness(100.0), 25.0);
        assert_eq!(s.damping(20.0), 10.0);
        assert_eq!(s.speed(0.3), 0.6);
        assert_eq!(s.distance(0.03), 0.12);
        let one = Scale(1.0);
        assert_eq!(one.task(false).stiffness, Some(PerAxis::Uniform(100.0)));
    }

    #[test]
    fn balance_gains_are_the_pendulum_s_and_scale_as_froude() {
        // JVRC-1's leg, 0.8557 m: omega = 3.386/s.
        let one = Scale(1.0).balance();
        assert_eq!(one.stiffness, Some(PerAxis::Uniform(11.5)));
        assert_eq!(one.damping, Some(PerAxis::Uniform(6.77)));
        assert_eq!(one.max_velocity, Some(Some(0.3)));
        // A quarter of the leg: omega doubles.
        let s = Scale(0.25).balance();
        assert_eq!(s.stiffness, Some(PerAxis::Uniform(45.9)));
        assert_eq!(s.damping, Some(PerAxis::Uniform(13.5)));
    }
}
