//! The invariants the oracle checks on what a decoder accepted.

use strata_model::{Model, RobotCollision};
use strata_schemas::{GainsMsg, GoalMsg, PerAxis, PrimitiveInfo};

/// Every value finite.
pub(crate) fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Every torque finite and within its actuator's limit (a relative 1e-9
/// for rounding).
pub(crate) fn torques(what: &str, tau: &[f64], effort: &[f64]) -> Result<(), String> {
    for (i, (t, e)) in tau.iter().zip(effort).enumerate() {
        if !t.is_finite() {
            return Err(format!("{what}: torque {i} is {t}"));
        }
        if t.abs() > e * (1.0 + 1e-9) {
            return Err(format!("{what}: torque {i} is {t}, beyond its limit {e}"));
        }
    }
    Ok(())
}

/// A vector field of a goal: 3 or 6 finite values.
fn spatial(field: &str, v: &Option<Vec<f64>>) -> Result<(), String> {
    match v {
        Some(v) if !(v.len() == 3 || v.len() == 6) || !finite(v) => {
            Err(format!("goal.{field} is {v:?}: not 3 or 6 finite values"))
        }
        _ => Ok(()),
    }
}

fn goal(g: &GoalMsg) -> Result<(), String> {
    let bad = |field: &str| Err(format!("goal.{field} is not finite"));
    if g.position.is_some_and(|p| !finite(&p)) {
        return bad("position");
    }
    if let Some(q) = g.orientation {
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !finite(&q) || (n - 1.0).abs() > 1e-3 {
            return Err(format!("goal.orientation {q:?} is not a unit quaternion"));
        }
    }
    spatial("velocity", &g.velocity)?;
    spatial("acceleration", &g.acceleration)?;
    spatial("force", &g.force)?;
    spatial("measured_force", &g.measured_force)?;
    if g.posture.as_ref().is_some_and(|p| !finite(p)) {
        return bad("posture");
    }
    Ok(())
}

fn per_axis(field: &str, v: &Option<PerAxis>) -> Result<(), String> {
    let ok = match v {
        None => true,
        Some(PerAxis::Uniform(x)) => x.is_finite() && *x >= 0.0,
        Some(PerAxis::Axes(xs)) => {
            (xs.len() == 3 || xs.len() == 6) && xs.iter().all(|x| x.is_finite() && *x >= 0.0)
        }
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "gains.{field} is {v:?}: not finite and >= 0, 1, 3 or 6 values"
        ))
    }
}

fn gains(g: &GainsMsg) -> Result<(), String> {
    per_axis("stiffness", &g.stiffness)?;
    per_axis("damping", &g.damping)?;
    per_axis("inertia", &g.inertia)?;
    let limits = [
        ("max_velocity", g.max_velocity.flatten()),
        ("max_angular_velocity", g.max_angular_velocity.flatten()),
        ("max_force", g.max_force.flatten()),
    ];
    for (field, x) in limits {
        if x.is_some_and(|x| !(x.is_finite() && x > 0.0)) {
            return Err(format!("gains.{field} is {x:?}: not finite and > 0"));
        }
    }
    let scalars = [
        ("force_gain", g.force_gain),
        ("safety_distance", g.safety_distance),
        ("activation_distance", g.activation_distance),
        ("hysteresis", g.hysteresis),
    ];
    for (field, x) in scalars {
        if x.is_some_and(|x| !(x.is_finite() && x >= 0.0)) {
            return Err(format!("gains.{field} is {x:?}: not finite and >= 0"));
        }
    }
    Ok(())
}

/// What the host lists for a primitive (what it accepted): a finite goal
/// and finite, non-negative gains.
pub(crate) fn primitive(p: &PrimitiveInfo) -> Result<(), String> {
    goal(&p.goal)
        .and_then(|()| gains(&p.gains))
        .map_err(|e| format!("primitive '{}' lists {e}", p.name))
}

/// An accepted collision model: finite geometry, positive radii and
/// extents, a finite standing posture.
pub(crate) fn collision(c: &RobotCollision) -> Result<(), String> {
    for k in &c.capsules {
        if !(finite(&k.a) && finite(&k.b) && k.radius.is_finite() && k.radius > 0.0) {
            return Err(format!(
                "capsule '{}' accepted with a = {:?}, b = {:?}, radius {}",
                k.name, k.a, k.b, k.radius
            ));
        }
    }
    for b in &c.boxes {
        let positive = b.half_extents.iter().all(|x| x.is_finite() && *x > 0.0);
        if !(finite(&b.center) && finite(&b.rpy) && positive) {
            return Err(format!(
                "box '{}' accepted with centre {:?}, rpy {:?}, half extents {:?}",
                b.name, b.center, b.rpy, b.half_extents
            ));
        }
    }
    for s in &c.soles {
        let positive = s.half_extents.iter().all(|x| x.is_finite() && *x > 0.0);
        let corners = s.corners.iter().all(|p| finite(p));
        if !(finite(&s.center) && finite(&s.normal) && positive && corners) {
            return Err(format!(
                "sole '{}' accepted with non-finite or non-positive geometry",
                s.name
            ));
        }
    }
    if let Some((joint, x)) = c.standing_posture.iter().find(|(_, x)| !x.is_finite()) {
        return Err(format!("standing posture of '{joint}' accepted as {x}"));
    }
    Ok(())
}

/// An accepted model: bodies after their parents, indices within `nq` and
/// `nv`, one name per DoF, finite inertias and placements, every actuated
/// joint with a finite positive effort limit.
pub(crate) fn model(m: &Model) -> Result<(), String> {
    if m.dof_names.len() != m.nv {
        return Err(format!("{} DoF names for nv = {}", m.dof_names.len(), m.nv));
    }
    for (i, b) in m.bodies.iter().enumerate() {
        if b.parent.is_some_and(|p| p.0 >= i) {
            return Err(format!("body '{}' comes before its parent", b.name));
        }
        if b.idx_q + b.kind.nq() > m.nq || b.idx_v + b.kind.nv() > m.nv {
            return Err(format!("body '{}' indexes past nq or nv", b.name));
        }
        let inertia = &b.inertia;
        let rotational = (0..3).all(|r| (0..3).all(|c| inertia.rotational.0[r][c].is_finite()));
        if !(inertia.mass.is_finite()
            && inertia.mass >= 0.0
            && finite(&inertia.first_moment.0)
            && rotational)
        {
            return Err(format!(
                "body '{}' has a non-finite or negative inertia",
                b.name
            ));
        }
        let x = &b.parent_from_joint;
        let rotation = (0..3).all(|r| (0..3).all(|c| x.rotation.0[r][c].is_finite()));
        if !(rotation && finite(&x.translation.0)) {
            return Err(format!(
                "joint '{}' has a non-finite placement",
                b.joint_name
            ));
        }
    }
    let first = m.nv - m.n_actuated();
    for (name, l) in m.dof_names[first..].iter().zip(&m.dof_limits()[first..]) {
        if !(l.effort.is_finite() && l.effort > 0.0) {
            return Err(format!(
                "actuated joint '{name}' has effort limit {}",
                l.effort
            ));
        }
    }
    Ok(())
}
