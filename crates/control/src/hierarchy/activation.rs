//! Constraint activation and release: each constraint row's distance,
//! its activation zone and hysteresis, its release while the lower levels
//! pull away from its limit ([`update_constraint_activation`], before the
//! rows are filled), and that pull measured after the solve
//! ([`update_constraint_pressure`]).

use strata_model::Data;
use strata_model::cholesky_r_mul;
use strata_model::spatial::{Se3, Vec3};

use super::data::{Blend, ConstraintRow};
use super::model::CapsuleRef;
use super::tolerances::{COINCIDENT_POINTS, MIN_ZONE_SPAN, PRESSURE_OPINION};
use super::{ActivationChange, HierarchyData, HierarchyModel, MAX_OBSTACLES, Primitive, Resolved};
use crate::geometry::{Proximity, Shape, capsule_shape, segment_segment};
use crate::ramp::smoothstep;
use crate::spec::Gains;
use strata_model::dense::dot;

/// Distances and activation of every constraint row: reads the body
/// placements (`dynamics`), `q`, the obstacles and each row's last
/// pressure and demand; writes each row's distance, closest points, blend
/// and engagement, the primitive's `active`, `released` and smallest
/// distance (`x[0]`), and the activation events.
pub(crate) fn update_constraint_activation(
    model: &HierarchyModel,
    data: &mut HierarchyData,
    dt: f64,
) {
    let blend_time = model.options.blend_time;
    for pi in 0..data.primitives.len() {
        let p = &mut data.primitives[pi];
        let resolved = &model.resolved[pi];
        if !measure_rows(model, &data.dynamics, &data.q, &data.obstacles, p, resolved) {
            continue;
        }
        let gains = p.gains;
        let enabled = p.blend.target;
        let (zone, release) = (
            gains.activation_distance,
            gains.activation_distance * (1.0 + gains.hysteresis),
        );
        let was_active = p.state.active;
        let mut any_active = false;
        let mut released = 0;
        let mut min_d = f64::INFINITY;
        for r in p.rows.iter_mut() {
            update_row_activation(
                r,
                enabled,
                zone,
                release,
                gains.safety_distance,
                dt,
                blend_time,
            );
            any_active |= r.blend.target;
            released += usize::from(r.engaged && !r.blend.target);
            min_d = min_d.min(r.distance);
        }
        p.state.active = any_active;
        p.state.x[0] = min_d;
        p.state.released = released;
        if any_active != was_active
            && data.events.activations.len() < data.events.activations.capacity()
        {
            data.events.activations.push(ActivationChange {
                primitive: pi,
                active: any_active,
            });
        }
    }
}

/// The distance (and, for distance rows, the closest points) of each of a
/// constraint primitive's rows; false for any other primitive.
fn measure_rows(
    model: &HierarchyModel,
    d: &Data,
    q: &[f64],
    obstacles: &[Shape],
    p: &mut Primitive,
    resolved: &Resolved,
) -> bool {
    let floating = model.robot.is_floating();
    let rows = &mut p.rows;
    match resolved {
        Resolved::JointLimits { rows: limits } => {
            for (l, r) in limits.iter().zip(rows.iter_mut()) {
                let qj = if floating { q[l.dof + 1] } else { q[l.dof] };
                r.distance = l.side * (qj - l.limit);
            }
        }
        Resolved::Obstacles { capsules } => {
            for (ci, &c) in capsules.iter().enumerate() {
                let cap = &model.capsules[c];
                let o = d.world_from_body[cap.body.0];
                let (a, b) = (o.act_point(&cap.a), o.act_point(&cap.b));
                for oi in 0..MAX_OBSTACLES {
                    let r = &mut rows[ci * MAX_OBSTACLES + oi];
                    if let Some(s) = obstacles.get(oi) {
                        r.proximity = capsule_shape(&a, &b, cap.radius, s);
                        r.distance = r.proximity.distance;
                    } else {
                        r.distance = f64::INFINITY;
                    }
                }
            }
        }
        Resolved::SelfCollision { pairs } => {
            for (k, &(c1, c2)) in pairs.iter().enumerate() {
                let (k1, k2) = (&model.capsules[c1], &model.capsules[c2]);
                let r = &mut rows[k];
                r.proximity = capsule_pair_proximity(
                    k1,
                    &d.world_from_body[k1.body.0],
                    k2,
                    &d.world_from_body[k2.body.0],
                );
                r.distance = r.proximity.distance;
            }
        }
        _ => return false,
    }
    true
}

/// Closest points between two of the robot's capsules (in the world):
/// `point_robot` on the first, `point_other` on the second, the normal
/// pointing from the second to the first.
fn capsule_pair_proximity(k1: &CapsuleRef, o1: &Se3, k2: &CapsuleRef, o2: &Se3) -> Proximity {
    let (p1, p2) = segment_segment(
        &o1.act_point(&k1.a),
        &o1.act_point(&k1.b),
        &o2.act_point(&k2.a),
        &o2.act_point(&k2.b),
    );
    let diff = p1 - p2;
    let len = diff.norm();
    let normal = if len > COINCIDENT_POINTS {
        diff.scale(1.0 / len)
    } else {
        Vec3::new(0.0, 0.0, 1.0)
    };
    Proximity {
        distance: len - k1.radius - k2.radius,
        point_robot: p1 - normal.scale(k1.radius),
        point_other: p2 + normal.scale(k2.radius),
        normal,
    }
}

/// Updates a constraint row's activation. A row is engaged (it has a row in
/// its level, weighted by [`ConstraintRow::weight`]) from the cycle it
/// enters the activation zone, at full blend weight (its proximity weight is
/// zero at the zone's edge, so nothing jumps), until it is beyond
/// `activation_distance * (1 + hysteresis)` (or its primitive is disabled)
/// and has blended out. Inside the zone and outside the safety distance it is
/// released while the lower levels pull away from the limit and its law asks
/// for no push (the distance is not closing): its blend
/// weight fades to zero over the blend time and stays there, the row still
/// engaged so that the lower levels' pull keeps being measured along it, and
/// blends back in over the blend time once they push toward the limit again.
pub(crate) fn update_row_activation(
    r: &mut ConstraintRow,
    enabled: bool,
    zone: f64,
    release: f64,
    safety: f64,
    dt: f64,
    blend_time: f64,
) {
    if !enabled || r.distance > release {
        r.blend.target = false;
    } else if r.distance < zone {
        if r.engaged {
            r.blend.target = !(r.distance >= safety && r.pressure > 0.0 && r.demand <= 0.0);
        } else {
            r.engaged = true;
            r.blend = Blend::new(true);
        }
    }
    r.blend.step(dt, blend_time);
    if r.blend.alpha == 0.0 && (!enabled || r.distance > release) {
        r.engaged = false;
    }
}

impl ConstraintRow {
    /// Row weight: a smooth proximity ramp across the zone (0 at the
    /// activation distance, 1 at the safety distance and closer) times the
    /// release blend. Lower levels keep part of a joint's motion until it is
    /// at its safety distance, and nothing jumps as a row goes live.
    pub(crate) fn weight(&self, g: &Gains) -> f64 {
        let span = (g.activation_distance - g.safety_distance).max(MIN_ZONE_SPAN);
        let x = ((g.activation_distance - self.distance) / span).clamp(0.0, 1.0);
        smoothstep(x) * self.blend.weight()
    }
}

/// Release: after every level, the lower levels' pull on each live
/// constraint row (positive when moving away from the limit would help
/// them), which [`update_row_activation`] reads next cycle. Reads the
/// constraint directions and the lower levels' own accelerations of
/// [`super::basis`], and the postures' desired change; writes each
/// constraint row's pressure.
pub(crate) fn update_constraint_pressure(model: &HierarchyModel, data: &mut HierarchyData) {
    let m = &*model.robot;
    let d = &data.dynamics;
    let nv = m.nv;
    let ws = &mut data.ws;
    // The highest lower level with an opinion along the row decides;
    // postures only when no task cares (their whitened change is formed
    // then, once).
    let mut pressure = |row: Option<usize>| -> f64 {
        let Some(i) = row else { return 0.0 };
        let dir = &ws.dirs[i * nv..(i + 1) * nv];
        for l in 0..ws.lower_levels {
            let u = &ws.lower_u[l * nv..(l + 1) * nv];
            let p = dot(dir, u);
            if p.abs() > PRESSURE_OPINION * dot(u, u).sqrt() {
                return p;
            }
        }
        if ws.posture_white_pending {
            ws.posture_desired_white
                .copy_from_slice(&ws.posture_desired);
            cholesky_r_mul(m, d, &mut ws.posture_desired_white);
            ws.posture_white_pending = false;
        }
        dot(dir, &ws.posture_desired_white)
    };
    for p in &mut data.primitives {
        for r in p.rows.iter_mut() {
            r.pressure = pressure(r.row);
        }
    }
}
