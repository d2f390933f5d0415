//! The robot's own size and stance, from its model, its collision file and
//! its behaviours: what the scenarios scale their targets, obstacles and
//! pushes by, so that one script fits JVRC-1, a larger humanoid and an arm.

use serde::Serialize;
use strata_model::{JointKind, Model};
use strata_schemas::BehaviourSpec;
use strata_schemas::behaviour::KindMsg;

use crate::error::ScenarioError;
use crate::robot::Robot;

/// JVRC-1's arm length as [`Dimensions::arm_length`] measures it (m): the
/// reference the scenarios' distances were written for.
pub const JVRC1_ARM_LENGTH: f64 = 0.544_059_698_840_131;

/// The hand primitives of `reach` a scenario (and `strata teleop`'s hint)
/// moves, in order of preference: the names `strata robot import` and
/// JVRC-1's behaviours give them.
pub const HAND_PRIMITIVES: [&str; 3] = ["right_hand", "hand", "left_hand"];

/// The dimensions of one robot. Written into every summary as figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dimensions {
    /// The hand primitive of `reach` the scenarios move: `right_hand`, else
    /// `hand` (a single arm), else `left_hand`.
    pub hand: Option<String>,
    /// The frame of that hand task.
    pub hand_frame: Option<String>,
    /// Arm length `L` (m): the sum of the joint-origin distances along the
    /// hand's chain, from the first joint of its arm (the shoulder: the
    /// first body below a body with more than one child, or the root of a
    /// fixed-base arm) to the hand frame.
    pub arm_length: Option<f64>,
    /// The link of the arm chain's first joint (the shoulder).
    pub shoulder: Option<String>,
    /// The arm chain's velocity coordinates, shoulder first.
    #[serde(skip)]
    pub arm_dofs: Vec<usize>,
    /// Height of the base above the ground standing (m; floating base only).
    pub hip_height: Option<f64>,
    /// Length and width of the first sole rectangle (m; `collision.json`).
    pub foot_size: Option<[f64; 2]>,
    /// Weight `m g` of the moving bodies (N).
    pub weight: f64,
    /// The torso link: the frame of `stand`'s `torso` primitive.
    pub torso: Option<String>,
}

impl Dimensions {
    /// The dimensions of `robot` standing at `q0` (its `behaviours/reach.json`
    /// and `behaviours/stand.json` are read when present).
    pub fn measure(robot: &Robot, q0: &[f64]) -> Result<Dimensions, ScenarioError> {
        let model = &robot.model;
        let reach = robot.optional_behaviour("reach")?;
        let stand = robot.optional_behaviour("stand")?;
        let hand = reach.as_ref().and_then(|spec| {
            HAND_PRIMITIVES.iter().find_map(|h| {
                primitive_frame(spec, h).map(|frame| (h.to_string(), frame.to_string()))
            })
        });
        let chain = hand.as_ref().and_then(|(_, frame)| arm_chain(model, frame));
        let (arm_length, shoulder, arm_dofs) = match chain {
            Some(c) => (Some(c.length), Some(c.shoulder), c.dofs),
            None => (None, None, Vec::new()),
        };
        let (hand, hand_frame) = hand.unzip();
        let foot_size = robot
            .collision
            .soles
            .first()
            .map(|s| [2.0 * s.half_extents[0], 2.0 * s.half_extents[1]]);
        Ok(Dimensions {
            hand,
            hand_frame,
            arm_length,
            shoulder,
            arm_dofs,
            hip_height: model.is_floating().then(|| q0[2]),
            foot_size,
            weight: model.total_mass() * model.gravity.norm(),
            torso: stand
                .as_ref()
                .and_then(|s| primitive_frame(s, "torso"))
                .map(str::to_string),
        })
    }

    /// `L / L_JVRC-1`: distances written for JVRC-1 are multiplied by it
    /// (1 without an arm).
    pub fn scale(&self) -> f64 {
        self.arm_length.map_or(1.0, |l| l / JVRC1_ARM_LENGTH)
    }
}

/// The frame of primitive `name` of `spec`, when it has one.
fn primitive_frame<'a>(spec: &'a BehaviourSpec, name: &str) -> Option<&'a str> {
    spec.levels
        .iter()
        .flat_map(|l| &l.primitives)
        .find(|p| p.name == name)
        .and_then(|p| match &p.kind {
            KindMsg::Position { frame, .. }
            | KindMsg::Orientation { frame, .. }
            | KindMsg::Pose { frame, .. } => Some(frame.as_str()),
            _ => None,
        })
}

struct ArmChain {
    length: f64,
    shoulder: String,
    dofs: Vec<usize>,
}

/// Walks the body tree up from the body of `frame` to the first joint of
/// its arm (see [`Dimensions::arm_length`]); `None` for a frame welded to
/// the world.
fn arm_chain(model: &Model, frame: &str) -> Option<ArmChain> {
    let f = &model.frames[model.frame_id(frame)?.0];
    let mut b = f.body?.0;
    let mut children = vec![0usize; model.bodies.len()];
    for body in &model.bodies {
        if let Some(p) = body.parent {
            children[p.0] += 1;
        }
    }
    let mut length = f.body_from_frame.translation.norm();
    let mut dofs = Vec::new();
    loop {
        let body = &model.bodies[b];
        if body.kind == JointKind::Free {
            break;
        }
        if body.mimic.is_none() {
            dofs.push(body.idx_v);
        }
        match body.parent {
            Some(p) if children[p.0] == 1 && model.bodies[p.0].kind != JointKind::Free => {
                length += body.parent_from_joint.translation.norm();
                b = p.0;
            }
            _ => break,
        }
    }
    dofs.reverse();
    Some(ArmChain {
        length,
        shoulder: model.bodies[b].name.clone(),
        dofs,
    })
}
