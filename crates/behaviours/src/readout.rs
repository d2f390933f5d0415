//! What the controller publishes and answers about its primitives, from
//! the controller's own types: state readouts, the primitive listing, row
//! labels and the events of a cycle.

use strata_control::{Category, CycleEvents, Law, Primitive, PrimitiveKind, PrimitiveState};
use strata_schemas::{EventMsg, GoalMsg, PrimitiveInfo, PrimitiveStateMsg};

use crate::gains::gains_msg;
use crate::kind::{category_msg, kind_msg, law_msg};

/// The readouts of `state`, a primitive of `kind` named `name`, at `stamp`.
pub fn primitive_state_msg(
    name: &str,
    kind: &PrimitiveKind,
    state: &PrimitiveState,
    stamp: f64,
) -> PrimitiveStateMsg {
    let n = state.rows.min(6);
    let mut msg = PrimitiveStateMsg {
        name: name.to_string(),
        kind: kind.name().to_string(),
        stamp,
        rows: state.rows,
        position: Vec::new(),
        velocity: Vec::new(),
        force: Vec::new(),
        distance: None,
        wrench: None,
        active: state.active,
        activation: state.activation,
        feasible: state.feasible,
        margin: state.margin,
        discarded: state.discarded,
        error: state.error,
    };
    match kind.category() {
        Category::Task | Category::Balance => {
            msg.position = state.x[..n].to_vec();
            msg.velocity = state.xdot[..n].to_vec();
            msg.force = state.force[..n].to_vec();
        }
        Category::Support => {
            if n > 0 {
                msg.position = state.x[..3].to_vec();
            }
            msg.velocity = state.xdot[..n].to_vec();
            msg.wrench = Some(state.wrench);
        }
        Category::Constraint => msg.distance = Some(state.x[0]).filter(|d| d.is_finite()),
        Category::Posture => {}
    }
    msg
}

/// Labels of the rows of a kind whose rows are fixed: `x`, `y`, `z` (linear,
/// world axes) and `rx`, `ry`, `rz` (angular). `None` for postures (one row
/// per joint of the model) and constraints (rows come and go).
pub fn row_labels(kind: &PrimitiveKind) -> Option<Vec<String>> {
    const ALL: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
    let pick = |axes: &[bool], first: usize| {
        Some(
            axes.iter()
                .enumerate()
                .filter(|(_, on)| **on)
                .map(|(i, _)| ALL[first + i].to_string())
                .collect(),
        )
    };
    match kind {
        PrimitiveKind::Position { axes, .. } | PrimitiveKind::CenterOfMass { axes } => {
            pick(axes, 0)
        }
        PrimitiveKind::Orientation { axes, .. } => pick(axes, 3),
        PrimitiveKind::Pose { axes, .. } => pick(axes, 0),
        PrimitiveKind::Foot { .. } => pick(&[true; 6], 0),
        PrimitiveKind::PointContact { .. } => pick(&[true; 3], 0),
        _ => None,
    }
}

/// The listing entry of a built primitive whose level has `level_name`
/// and `category`.
pub fn primitive_info(p: &Primitive, level_name: &str, category: Category) -> PrimitiveInfo {
    let goal = GoalMsg {
        position: p.kind.takes_position_goal().then(|| p.goal_position()),
        orientation: p
            .kind
            .takes_orientation_goal()
            .then(|| p.goal_orientation()),
        posture: p
            .kind
            .takes_posture_goal()
            .then(|| p.goal_posture().to_vec()),
        ..GoalMsg::default()
    };
    let mut readable: Vec<&str> = vec![
        "active",
        "activation",
        "feasible",
        "margin",
        "discarded",
        "rows",
    ];
    let mut writable: Vec<&str> = Vec::new();
    match p.kind.category() {
        Category::Task | Category::Balance => {
            readable.extend(["position", "velocity", "force", "error"]);
            writable.extend(goal.position.map(|_| "goal.position"));
            writable.extend(goal.orientation.map(|_| "goal.orientation"));
            writable.extend([
                "goal.velocity",
                "goal.acceleration",
                "goal.force",
                "goal.measured_force",
            ]);
            writable.extend(["gains.stiffness", "gains.damping", "gains.max_velocity"]);
            writable.extend(["gains.max_angular_velocity", "gains.max_force"]);
            match p.law {
                Law::Impedance => writable.push("gains.inertia"),
                Law::Hybrid { .. } => writable.push("gains.force_gain"),
                Law::Pd => {}
            }
        }
        Category::Posture => {
            readable.push("error");
            writable.extend(goal.posture.as_ref().map(|_| "goal.posture"));
            writable.extend(["gains.stiffness", "gains.damping", "gains.max_velocity"]);
        }
        Category::Constraint => {
            readable.push("distance");
            writable.extend(["gains.stiffness", "gains.damping", "gains.safety_distance"]);
            writable.extend(["gains.activation_distance", "gains.hysteresis"]);
        }
        Category::Support => readable.extend(["position", "velocity", "wrench"]),
    }
    if matches!(p.kind.category(), Category::Task | Category::Support) {
        readable.extend(["jacobian", "effective_mass"]);
    }
    PrimitiveInfo {
        name: p.name.clone(),
        kind: kind_msg(&p.kind),
        level: p.level,
        level_name: level_name.to_string(),
        category: category_msg(category),
        law: law_msg(p.law),
        enabled: p.enabled(),
        gains: gains_msg(&p.gains),
        goal,
        readable: readable.into_iter().map(String::from).collect(),
        writable: writable.into_iter().map(String::from).collect(),
    }
}

/// The events of a cycle: feasibility flips, then activation changes;
/// `primitives` are the controller's (`Controller::primitives`).
pub fn cycle_events(events: &CycleEvents, primitives: &[Primitive], stamp: f64) -> Vec<EventMsg> {
    let name = |i: usize| {
        primitives
            .get(i)
            .map_or_else(|| format!("#{i}"), |p| p.name.clone())
    };
    let flips = events.feasibility.iter().map(|f| EventMsg::Feasibility {
        primitive: name(f.primitive),
        feasible: f.feasible,
        margin: f.margin,
        stamp,
    });
    let activations = events.activations.iter().map(|a| EventMsg::Activation {
        primitive: name(a.primitive),
        active: a.active,
        stamp,
    });
    flips.chain(activations).collect()
}
