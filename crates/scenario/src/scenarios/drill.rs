//! `drill` (paper Sec. II-A and Eq. 13): the `drill` behaviour before a
//! wall within reach. The arm is raised in joint space (the posture's goal,
//! the tool task off: [`RAISED`]) so that the tool tip (the end of the
//! right hand's capsule) stands [`GAP`] before the wall with the forearm
//! level; the tool task (a 6D pose at the tip) takes over, approaches the
//! wall at [`APPROACH_SPEED`] under the PD law until its wrist sensor feels
//! the contact, then switches to the hybrid law (force along the wall's
//! normal, world `x`; motion in the wall's plane and in orientation): the
//! force goal ramps to [`FORCE_GOAL`], the tip follows a square of side
//! [`SQUARE_SIDE`] in the wall's plane at [`SQUARE_SPEED`], then the force
//! goal ramps back to zero and the tool withdraws under PD.
//!
//! The force that counts is the one the simulator's contact delivers (the
//! sum of the wall's contact forces on the robot along the normal), not the
//! command; the wrist sensor's reading (with [`FORCE_NOISE`] of noise,
//! filtered) is what the law sees. The wall is placed by forward kinematics
//! of the raised arm. Its surface has a friction coefficient of
//! [`WALL_FRICTION`] (a smooth panel): the motion rows carry no friction
//! compensation, and at the simulator's default 0.8 the run fails (the arm
//! folds before the square is done and the robot falls).
//!
//! Choices the physics forced, made on `drill.json` by [`tune`] (the file
//! stays as the golden test recorded it):
//! - The tool's point is the hand capsule's end ([`TIP`]; the file's 12 cm
//!   is inside the capsule, which touches first).
//! - The tool's gains are stiff (2500 / 100 linear, 10 000 / 200 angular,
//!   within the discrete bounds): pressing along the hand is a compressive
//!   load, and the hand's rotational stiffness (its small rotational
//!   inertia times the gain) must exceed `F L` (20 N times the 18 cm from
//!   the wrist, 3.6 N m/rad), else the wrist buckles; at 400 / 40 it folded
//!   mid-square. The posture is raised to 200 / 28 for the same reason.
//! - Its directions are kept down to a normalized eigenvalue of 0.003 (the
//!   behaviour's `discard_threshold`): a 6D task on a hand whose roll is
//!   far lighter than its pitch has a margin of about 0.008 here, and the
//!   default threshold damped it into millimetres of lag.
//! - The shoulder's yaw is given back by the wrist's roll joint
//!   ([`WRIST_OFFSET`]) so that the elbow's and the wrist's yaw axes are not
//!   aligned (a wrist singularity along which the pose rows drove them
//!   against each other until a joint limit).
//! - The square's goal speeds up over [`SQUARE_START`] rather than jumping
//!   to speed (the tip's break from static friction cost 3 N of force).

use strata_control::{Law, WrenchFilterSettings};
use strata_model::spatial::Vec3;
use strata_schemas::{BehaviourSpec, KindMsg, PerAxis};
use strata_sim::{Against, Obstacle, Shape, SimConfig, World, WrenchNoise};

use super::{Outcome, Run};
use crate::error::ScenarioError;
use crate::options::ScenarioOptions;
use crate::plot::Panel;
use crate::rig::Rig;

/// The normal force goal (N).
const FORCE_GOAL: f64 = 20.0;
/// Side of the square (m).
const SQUARE_SIDE: f64 = 0.04;
/// Speed along the square (m/s).
const SQUARE_SPEED: f64 = 0.01;
/// Time over which the tip's goal speeds up to [`SQUARE_SPEED`] (s).
const SQUARE_START: f64 = 0.5;
/// Speed of the approach to the wall (m/s).
const APPROACH_SPEED: f64 = 0.02;
/// Gap between the raised tip and the wall (m).
const GAP: f64 = 0.02;
/// Contact is declared when the filtered normal force exceeds this (N).
const CONTACT_FORCE: f64 = 2.0;
/// Time over which the force goal ramps up and down (s).
const RAMP: f64 = 0.3;
/// Coulomb friction of the wall's surface.
const WALL_FRICTION: f64 = 0.1;
/// Standard deviation of the wrist sensor's force noise (N, each axis).
const FORCE_NOISE: f64 = 0.2;
/// The settled force stays within this of the goal (N).
const SETTLED_WITHIN: f64 = 1.0;
/// The tool task and its sensor.
const TOOL: &str = "tool";
const SENSOR: &str = "right_wrist";
/// The tool frame `-z` along world `+x` (a quarter turn about `-y`).
const TOOL_ORIENTATION: [f64; 4] = [
    0.0,
    -std::f64::consts::FRAC_1_SQRT_2,
    0.0,
    std::f64::consts::FRAC_1_SQRT_2,
];
/// Force rows of the hybrid law: the wall's normal.
const HYBRID: Law = Law::Hybrid {
    force_axes: [true, false, false, false, false, false],
};

/// The phases of the script, in order.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Approach,
    Press { since: f64 },
    Square { since: f64 },
    Release { since: f64 },
    Withdraw,
}

/// What is measured along the run.
#[derive(Default)]
struct Tally {
    contact_at: Option<f64>,
    square_at: Option<f64>,
    /// Last time during the press the delivered force was off by more than
    /// [`SETTLED_WITHIN`].
    last_unsettled: f64,
    force_error2: f64,
    force_samples: f64,
    max_force_error: f64,
    /// When it was reached (s).
    max_force_error_at: f64,
    max_tangential_error: f64,
    /// Largest angle between the tool's axis and the wall's normal (rad).
    max_tilt: f64,
    min_margin: f64,
}

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let wall = Obstacle {
        friction: Some(WALL_FRICTION),
        ..Obstacle::new(
            "wall",
            Shape::Box {
                half_extents: [0.05, 0.4, 0.4],
            },
            [5.0, 0.0, 1.0],
        )
    };
    let configure = |c: &mut SimConfig| {
        c.wrench_noise = WrenchNoise {
            force: FORCE_NOISE,
            torque: 0.0,
        };
    };
    let mut run = Run::configured(
        "drill",
        options,
        "drill",
        World::default().with(wall),
        tune,
        configure,
    )?;
    if run.rig.controller.primitive(TOOL).is_none() {
        return Err(run.unsupported("a tool pose task in drill"));
    }
    run.rig
        .bind_force_sensor(TOOL, SENSOR, WrenchFilterSettings::default())?;
    let raised = raised_tip(&mut run.rig)?;
    let wall_x = raised.x() + GAP;
    if let Some(o) = run.rig.sim.obstacle_mut(0) {
        o.position = [wall_x + 0.05, raised.y(), raised.z()];
    }
    run.panels = vec![
        Panel::new(
            "normal force on the wall",
            "N",
            &["delivered (sim contact)", "goal", "wrist sensor, filtered"],
        ),
        Panel::new(
            "tool tip in the wall's plane",
            "m",
            &["y - y0", "z - z0", "goal y - y0", "goal z - z0"],
        ),
        Panel::new("tangential error", "m", &["|tip - goal| in the plane"]),
        Panel::new("tool feasibility margin", "-", &["tool"]),
    ];
    let raise = run.seconds(2.5, 2.0);
    raise_arm(&mut run, raised, raise)?;
    script(run, raised, wall_x)
}

/// Raises the arm in joint space (the posture's goal: the shoulder pitch
/// at zero, the elbow bent a quarter turn, the tool task off) over `until`
/// seconds, then hands the tool task the pose the tip reached, its axis
/// along the wall's normal.
fn raise_arm(run: &mut Run, raised: Vec3, until: f64) -> Result<(), ScenarioError> {
    run.rig.controller.set_enabled(TOOL, false)?;
    let model = run.rig.robot.model.clone();
    let mut posture: Vec<f64> = (6..model.nv).map(|k| run.rig.joint_position(k)).collect();
    for (joint, value) in RAISED {
        if let Some(k) = model.dof_index(joint) {
            posture[k - 6] = value;
        }
    }
    run.rig.set_goal(
        "posture",
        &strata_control::Goal {
            posture: Some(posture),
            ..strata_control::Goal::default()
        },
    )?;
    let origin = tip(&run.rig);
    run.watch(until, |rig, panels| plot(rig, panels, origin, f64::NAN))?;
    run.rig.set_goal(
        TOOL,
        &strata_control::Goal {
            position: Some(raised.0),
            orientation: is_pose(&run.rig).then_some(TOOL_ORIENTATION),
            ..strata_control::Goal::default()
        },
    )?;

    run.rig.controller.set_enabled(TOOL, true)?;
    run.watch(until + 0.5, |rig, panels| {
        plot(rig, panels, origin, f64::NAN)
    })?;
    Ok(())
}

/// The joints the arm is raised with, and their values: the upper arm
/// down, the forearm level and forward, yawed by the shoulder and the hand
/// yawed back by the wrist's roll joint so that the tool points along the
/// wall's normal with `R_WRIST_R` away from zero: at zero the elbow's and
/// the wrist's yaw axes align, and the pose task's rows turn them against
/// each other along the singular direction until a joint limit.
const RAISED: [(&str, f64); 4] = [
    ("R_SHOULDER_P", 0.0),
    ("R_ELBOW_P", -std::f64::consts::FRAC_PI_2),
    ("R_SHOULDER_Y", -WRIST_OFFSET),
    ("R_WRIST_R", WRIST_OFFSET),
];

/// The yaw taken by the shoulder and given back by the wrist (rad).
const WRIST_OFFSET: f64 = 0.4;

/// The tool tip in the hand's frame: the end of the `right_hand` capsule.
const TIP: [f64; 3] = [0.0, 0.0085, -0.183];

/// `drill.json` as this scenario runs it (the file itself is the golden
/// test's, `crates/scenario/tests/golden.rs`, and stays as recorded): the
/// tool's point at [`TIP`], its gains stiff (2500 / 100 on the linear rows,
/// 10 000 / 200 on the angular ones) with a hybrid force gain of 0.3, the
/// directions kept down to a normalized eigenvalue of 0.003 (feasible above
/// 0.002), the posture at 200 / 28. See the module docs for why.
fn tune(spec: &mut BehaviourSpec) {
    spec.options.discard_threshold = Some(0.003);
    spec.options.feasibility_threshold = Some(0.002);
    for p in spec.levels.iter_mut().flat_map(|l| l.primitives.iter_mut()) {
        if p.name == TOOL {
            if let KindMsg::Pose { offset, .. } = &mut p.kind {
                *offset = TIP;
            }
            p.gains.stiffness = Some(PerAxis::Axes(vec![
                2500.0, 2500.0, 2500.0, 10_000.0, 10_000.0, 10_000.0,
            ]));
            p.gains.damping = Some(PerAxis::Axes(vec![
                100.0, 100.0, 100.0, 200.0, 200.0, 200.0,
            ]));
            p.gains.force_gain = Some(0.3);
        } else if matches!(p.kind, KindMsg::JointPosture { .. }) {
            p.gains.stiffness = Some(PerAxis::Uniform(200.0));
            p.gains.damping = Some(PerAxis::Uniform(28.0));
        }
    }
}

/// Where the tip will be with the arm raised ([`RAISED`]) from the
/// standing configuration, by forward kinematics.
fn raised_tip(rig: &mut Rig) -> Result<Vec3, ScenarioError> {
    let model = rig.robot.model.clone();
    let mut q = rig.sim.q().to_vec();
    for (joint, value) in RAISED {
        let b = model.bodies.iter().find(|b| b.joint_name == joint);
        let Some(b) = b else {
            return Err(ScenarioError::Unsupported {
                scenario: "drill".into(),
                robot: rig.robot_options().robot.clone(),
                missing: format!("JVRC-1's right arm ({joint})"),
            });
        };
        q[b.idx_q] = value;
    }
    let offset = tool_offset(rig);
    let mut data = strata_model::Data::new(&model);
    strata_model::frames_forward_kinematics(&model, &mut data, &q);
    let f = model
        .frame_id("r_wrist")
        .unwrap_or(strata_model::FrameId(0));
    Ok(data.world_from_frame[f.0].act_point(&offset))
}

/// Whether the tool task also holds the tool's axis (a pose task).
fn is_pose(rig: &Rig) -> bool {
    matches!(
        rig.controller.primitive(TOOL).map(|p| &p.kind),
        Some(strata_control::PrimitiveKind::Pose { .. })
    )
}

/// The tool's controlled point in its frame.
fn tool_offset(rig: &Rig) -> Vec3 {
    match rig.controller.primitive(TOOL).map(|p| &p.kind) {
        Some(
            strata_control::PrimitiveKind::Pose { offset, .. }
            | strata_control::PrimitiveKind::Position { offset, .. },
        ) => Vec3(*offset),
        _ => Vec3::ZERO,
    }
}

/// The tool tip in the simulated world (m).
fn tip(rig: &Rig) -> Vec3 {
    rig.frame_point("r_wrist", tool_offset(rig))
}

/// The angle between the tool's axis (its frame's `-z`) and the wall's
/// normal into the wall (world `+x`), in the simulated state (rad).
fn tilt(rig: &Rig) -> f64 {
    let axis =
        rig.frame_point("r_wrist", Vec3::new(0.0, 0.0, -1.0)) - rig.frame_position("r_wrist");
    axis.x().clamp(-1.0, 1.0).acos()
}

/// The normal force the wall's contacts deliver (N): the sum of their
/// normal components on the robot.
fn delivered(rig: &Rig) -> f64 {
    rig.sim
        .contacts()
        .iter()
        .filter(|c| c.against == Against::Obstacle(0))
        .map(|c| c.normal_force())
        .sum()
}

/// The wrist sensor's filtered force along the wall's normal, as pushed by
/// the robot (N).
fn sensed(rig: &Rig) -> f64 {
    rig.force_binding(TOOL)
        .map_or(f64::NAN, |b| -b.filter().value()[0])
}

fn plot(rig: &Rig, panels: &mut [Panel], origin: Vec3, goal_force: f64) {
    let t = rig.time();
    let p = tip(rig) - origin;
    let g = rig.goal(TOOL) - origin;
    panels[0].push(t, &[delivered(rig), goal_force, sensed(rig)]);
    panels[1].push(t, &[p.y(), p.z(), g.y(), g.z()]);
    panels[2].push(t, &[(p.y() - g.y()).hypot(p.z() - g.z())]);
    panels[3].push(t, &[rig.margin(TOOL)]);
}

/// The point of the square path of side `side`, `s` metres along it from
/// the corner `c0`: `+y`, `+z`, `-y`, `-z`.
fn square(c0: Vec3, side: f64, s: f64) -> Vec3 {
    let s = s.clamp(0.0, 4.0 * side);
    let (dy, dz) = if s < side {
        (s, 0.0)
    } else if s < 2.0 * side {
        (side, s - side)
    } else if s < 3.0 * side {
        (3.0 * side - s, side)
    } else {
        (0.0, 4.0 * side - s)
    };
    c0 + Vec3::new(0.0, dy, dz)
}

/// How far along the square the tip's goal is `t` seconds after it
/// starts (m): at [`SQUARE_SPEED`] after a constant acceleration over
/// [`SQUARE_START`], so that the tip does not jerk out of static friction.
fn path_length(t: f64) -> f64 {
    if t < SQUARE_START {
        0.5 * SQUARE_SPEED * t * t / SQUARE_START
    } else {
        SQUARE_SPEED * (t - 0.5 * SQUARE_START)
    }
}

/// The script's state between cycles.
struct Script {
    phase: Phase,
    origin: Vec3,
    wall_x: f64,
    corner: Vec3,
    goal_force: f64,
    t0: f64,
    press: f64,
    side: f64,
    /// When the run ends (set at the withdrawal).
    end: f64,
    tally: Tally,
}

impl Script {
    /// This cycle's goal of the tool (`None` fields are left), and the
    /// phase changes.
    fn cycle(&mut self, rig: &mut Rig) -> Result<strata_control::Goal, ScenarioError> {
        let t = rig.time();
        let mut goal = strata_control::Goal::default();
        match self.phase {
            Phase::Approach => {
                let x = self.origin.x() + APPROACH_SPEED * (t - self.t0);
                goal.position = Some([x, self.origin.y(), self.origin.z()]);
                if sensed(rig) > CONTACT_FORCE {
                    rig.controller.set_law(TOOL, HYBRID)?;
                    let p = tip(rig);
                    self.corner = Vec3::new(self.wall_x, p.y(), p.z());
                    goal.position = Some(self.corner.0);
                    self.tally.contact_at = Some(t);
                    self.phase = Phase::Press { since: t };
                }
            }
            Phase::Press { since } => {
                self.goal_force = FORCE_GOAL * ((t - since) / RAMP).min(1.0);
                if (delivered(rig) - FORCE_GOAL).abs() > SETTLED_WITHIN {
                    self.tally.last_unsettled = t;
                }
                if t - since >= self.press {
                    self.tally.square_at = Some(t);
                    self.phase = Phase::Square { since: t };
                }
            }
            Phase::Square { since } => {
                let g = square(self.corner, self.side, path_length(t - since));
                goal.position = Some(g.0);
                self.measure(rig);
                if path_length(t - since) >= 4.0 * self.side {
                    self.phase = Phase::Release { since: t };
                }
            }
            Phase::Release { since } => {
                self.goal_force = FORCE_GOAL * (1.0 - (t - since) / RAMP).max(0.0);
                if t - since >= RAMP {
                    rig.controller.set_law(TOOL, Law::Pd)?;
                    let p = tip(rig);
                    goal.position = Some([p.x() - 0.05, p.y(), p.z()]);
                    self.goal_force = f64::NAN;
                    self.phase = Phase::Withdraw;
                    self.end = t + 1.0;
                }
            }
            Phase::Withdraw => {}
        }
        if self.goal_force.is_finite() {
            goal.force = Some([self.goal_force, 0.0, 0.0, 0.0, 0.0, 0.0]);
        }
        Ok(goal)
    }

    /// The force and tangential errors of a cycle on the square.
    fn measure(&mut self, rig: &Rig) {
        let e = delivered(rig) - FORCE_GOAL;
        let tally = &mut self.tally;
        tally.force_error2 += e * e;
        tally.force_samples += 1.0;
        if e.abs() > tally.max_force_error {
            tally.max_force_error = e.abs();
            tally.max_force_error_at = rig.time();
        }
        let (p, g) = (tip(rig), rig.goal(TOOL));
        tally.max_tangential_error = tally
            .max_tangential_error
            .max((p.y() - g.y()).hypot(p.z() - g.z()));
        tally.max_tilt = tally.max_tilt.max(tilt(rig));
    }
}

/// Approach, press, square, release and withdraw, then the summary.
fn script(mut run: Run, origin: Vec3, wall_x: f64) -> Outcome {
    let t0 = run.rig.time();
    let mut script = Script {
        phase: Phase::Approach,
        origin,
        wall_x,
        corner: origin,
        goal_force: f64::NAN,
        t0,
        press: run.seconds(1.5, 1.0),
        side: run.seconds(SQUARE_SIDE, 0.25 * SQUARE_SIDE),
        end: f64::INFINITY,
        tally: Tally {
            min_margin: f64::INFINITY,
            ..Tally::default()
        },
    };
    let approach_limit = t0 + 3.0 * GAP / APPROACH_SPEED;
    let dt = run.rig.sim.config().dt;
    while run.rig.time() < script.end {
        let t = run.rig.time();
        if t > approach_limit && script.tally.contact_at.is_none() {
            break;
        }
        let held = run
            .rig
            .force_binding(TOOL)
            .is_some_and(|b| b.fault().is_some());
        script.tally.min_margin = script.tally.min_margin.min(run.rig.margin(TOOL));
        let goal = script.cycle(&mut run.rig)?;
        if !held && goal != strata_control::Goal::default() {
            run.rig.set_goal(TOOL, &goal)?;
        }
        let goal_force = script.goal_force;
        run.until(
            t + dt,
            |_| Ok(()),
            |rig, panels| plot(rig, panels, origin, goal_force),
        )?;
    }
    summarize(&mut run, &script.tally, script.side);
    Ok(run.finish())
}

/// The figures and checks of the summary.
fn summarize(run: &mut Run, tally: &Tally, side: f64) {
    let faults = run.rig.sensor_faults.len();
    let s = &mut run.summary;
    let rms = (tally.force_error2 / tally.force_samples).sqrt();
    let settle = tally
        .contact_at
        .map(|c| (tally.last_unsettled - c).max(0.0));
    s.figure("force_goal", FORCE_GOAL);
    s.figure("rms_force_error", rms);
    s.figure("max_force_error", tally.max_force_error);
    s.figure("max_force_error_at", tally.max_force_error_at);
    s.figure("contact_settle_time", settle);
    s.figure("contact_at", tally.contact_at);
    s.figure("max_tangential_error", tally.max_tangential_error);
    s.figure("min_margin", tally.min_margin);
    s.figure("max_tool_tilt", tally.max_tilt);
    s.figure("square_side", side);
    s.figure("square_speed", SQUARE_SPEED);
    s.figure("wall_friction", WALL_FRICTION);
    s.figure("sensor", SENSOR);
    s.figure("sensor_force_noise", FORCE_NOISE);
    s.figure("sensor_faults", faults);
    s.max_task_error = Some(tally.max_tangential_error);
    s.check(
        "the tool touched the wall",
        tally.contact_at.is_some(),
        format!("contact at {:?} s", tally.contact_at),
    );
    s.check(
        "the force settled before the square",
        tally.square_at.is_some() && tally.last_unsettled < tally.square_at.unwrap_or(0.0),
        format!("within {SETTLED_WITHIN} N after {:?} s", settle),
    );
    s.check(
        "RMS force error below 1 N",
        rms < 1.0,
        format!("{rms:.3} N on the square (goal {FORCE_GOAL} N)"),
    );
    s.check(
        "max force error below 3 N",
        tally.max_force_error < 3.0,
        format!("{:.3} N", tally.max_force_error),
    );
    s.check(
        "tangential error below 5 mm",
        tally.max_tangential_error < 0.005,
        format!("{:.2} mm", 1e3 * tally.max_tangential_error),
    );
    s.check(
        "the sensor never failed",
        faults == 0,
        format!("{faults} fall-backs to holding position"),
    );
}
