//! Leg kinematics: each sole relative to the base, in the base frame.

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{BodyId, Data, Model, RobotCollision};

use crate::error::{BuildError, MAX_FEET};

/// A sole as the leg kinematics see it: the body carrying it and its
/// centre and link frame in that body.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SoleFrame {
    /// The moving body the sole's link is merged into.
    body: BodyId,
    /// Sole centre in the body frame (m).
    center_in_body: Vec3,
    /// `R_{body, link}`: the sole link's axes in the body frame.
    body_from_link: Mat3,
    /// `n`: unit normal of the sole into the foot, in the link frame.
    pub(crate) normal: Vec3,
    /// The rectangle's two edge directions (unit, link frame) and their
    /// half lengths (m), from its corners.
    pub(crate) edges: [(Vec3, f64); 2],
}

impl SoleFrame {
    /// Whether a centre of pressure at `o` from the centre (link frame)
    /// lies within `margin` of the half lengths along both edges.
    pub(crate) fn holds(&self, o: &Vec3, margin: f64) -> bool {
        self.edges.iter().all(|(u, h)| o.dot(u).abs() <= margin * h)
    }
}

/// The edge directions and half lengths of the rectangle with `corners`
/// in order around it.
fn edges(corners: &[[f64; 3]; 4]) -> [(Vec3, f64); 2] {
    let c = corners.map(Vec3);
    [c[1] - c[0], c[3] - c[0]].map(|e| {
        let n = e.norm();
        (e.scale(1.0 / n), 0.5 * n)
    })
}

impl SoleFrame {
    /// The soles of `collision`, checked against `model`.
    pub(crate) fn all(
        model: &Model,
        collision: &RobotCollision,
    ) -> Result<([SoleFrame; MAX_FEET], usize), BuildError> {
        let n = collision.soles.len();
        if n == 0 {
            return Err(BuildError::NoSoles);
        }
        if n > MAX_FEET {
            return Err(BuildError::TooManyFeet { count: n });
        }
        let unit = SoleFrame {
            body: BodyId(0),
            center_in_body: Vec3::ZERO,
            body_from_link: Mat3::IDENTITY,
            normal: Vec3::new(0.0, 0.0, 1.0),
            edges: [(Vec3::ZERO, 0.0); 2],
        };
        let mut out = [unit; MAX_FEET];
        for (sole, slot) in collision.soles.iter().zip(out.iter_mut()) {
            let named = || (sole.name.clone(), sole.link.clone());
            let frame = model.frame_id(&sole.link).ok_or_else(|| {
                let (sole, link) = named();
                BuildError::UnknownLink { sole, link }
            })?;
            let f = &model.frames[frame.0];
            let body = f.body.filter(|b| b.0 != 0).ok_or_else(|| {
                let (sole, link) = named();
                BuildError::SoleNotOnALeg { sole, link }
            })?;
            let n = Vec3(sole.normal);
            *slot = SoleFrame {
                body,
                center_in_body: f.body_from_frame.act_point(&Vec3(sole.center)),
                body_from_link: f.body_from_frame.rotation,
                normal: n.scale(1.0 / n.norm()),
                edges: edges(&sole.corners),
            };
        }
        Ok((out, n))
    }
}

/// One sole relative to the base, in the base frame `b`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SoleKinematics {
    /// `r_i = p_{b,i}(q_j)`: the sole centre in the base frame (m).
    pub(crate) position: Vec3,
    /// `dr_i/dt = J_i(q_j) dq_j`: its velocity relative to the base (m/s).
    pub(crate) velocity: Vec3,
    /// `R_{b,i}`: the sole link's axes in the base frame.
    pub(crate) rotation: Mat3,
    /// `omega_{b,i}`: the sole link's angular velocity relative to the
    /// base, in the base frame (rad/s).
    pub(crate) angular_velocity: Vec3,
}

impl SoleKinematics {
    /// The point of the sole at `offset` from its centre (link frame) and
    /// its velocity relative to the base, both in the base frame:
    /// `r_i + R_{b,i} o` and `dr_i/dt + omega_{b,i} x R_{b,i} o`.
    pub(crate) fn point(&self, offset: &Vec3) -> (Vec3, Vec3) {
        let o = self.rotation.mul_vec(offset);
        (
            self.position + o,
            self.velocity + self.angular_velocity.cross(&o),
        )
    }
}

/// Scratch of the leg kinematics: a configuration with the base at the
/// world origin (so world quantities are base-frame ones) and its `Data`.
#[derive(Clone, Debug)]
pub(crate) struct Legs {
    /// `[0 0 0, 0 0 0 1, q_j]`.
    q: Vec<f64>,
    /// `[0 (6), dq_j]`.
    v: Vec<f64>,
    data: Data,
}

impl Legs {
    pub(crate) fn new(model: &Model) -> Self {
        let mut q = vec![0.0; model.nq];
        q[6] = 1.0;
        Legs {
            q,
            v: vec![0.0; model.nv],
            data: Data::new(model),
        }
    }

    /// Writes `out[i]` for each of `soles` from the joint positions `q_j`
    /// (nq - 7) and rates `dq_j` (nv - 6). One forward velocity pass over
    /// the whole tree (strata-model's [`strata_model::forward_velocity`]).
    pub(crate) fn compute(
        &mut self,
        model: &Model,
        soles: &[SoleFrame],
        joints: &[f64],
        rates: &[f64],
        out: &mut [SoleKinematics],
    ) {
        self.q[7..].copy_from_slice(joints);
        self.v[6..].copy_from_slice(rates);
        strata_model::forward_velocity(model, &mut self.data, &self.q, &self.v);
        for (s, o) in soles.iter().zip(out.iter_mut()) {
            let x = &self.data.world_from_body[s.body.0];
            *o = SoleKinematics {
                position: x.act_point(&s.center_in_body),
                velocity: strata_model::point_velocity(&self.data, s.body, &s.center_in_body),
                rotation: x.rotation.mul_mat(&s.body_from_link),
                angular_velocity: x.rotation.mul_vec(&self.data.velocity[s.body.0].angular),
            };
        }
    }
}
