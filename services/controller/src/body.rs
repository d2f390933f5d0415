//! The `strata/<robot>/body` reply: where the robot's links and collision
//! capsules are, and the obstacles the controller avoids, for a view of
//! the robot (the operator console). Computed off the loop, on a query,
//! by forward kinematics from the latest robot state the loop used.

use strata_behaviours::shape_msg;
use strata_control::Shape;
use strata_model::spatial::Vec3;
use strata_model::{Data, Model, RobotCollision, frames_forward_kinematics};
use strata_schemas::{BodyMsg, CapsuleMsg, LinkMsg, RobotStateMsg};

/// The body at `state`: every moving body's frame, every capsule of
/// `collision`, and `obstacles` moving at `velocities` and turning at
/// `angular_velocities` (zero where absent).
pub(crate) fn body_msg(
    model: &Model,
    collision: Option<&RobotCollision>,
    state: &RobotStateMsg,
    obstacles: &[Shape],
    velocities: &[Vec3],
    angular_velocities: &[Vec3],
) -> BodyMsg {
    let mut data = Data::new(model);
    frames_forward_kinematics(model, &mut data, &state.q);
    let links = (model.bodies.iter().zip(&data.world_from_body))
        .map(|(b, o)| LinkMsg {
            name: b.name.clone(),
            parent: b.parent.map(|p| model.bodies[p.0].name.clone()),
            position: o.translation.0,
            orientation: o.rotation.to_quaternion(),
        })
        .collect();
    let capsules = collision
        .map(|c| c.capsules.as_slice())
        .unwrap_or_default()
        .iter()
        .filter_map(|c| {
            let o = data.world_from_frame[model.frame_id(&c.link)?.0];
            Some(CapsuleMsg {
                name: c.name.clone(),
                link: c.link.clone(),
                a: o.act_point(&Vec3(c.a)).0,
                b: o.act_point(&Vec3(c.b)).0,
                radius: c.radius,
            })
        })
        .collect();
    let obstacles = obstacles
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let at = |v: &[Vec3]| v.get(i).copied().unwrap_or(Vec3::ZERO);
            shape_msg(s, at(velocities), at(angular_velocities))
        })
        .collect();
    BodyMsg {
        stamp: state.stamp,
        links,
        capsules,
        obstacles,
    }
}
