//! Building from a spec: validates a [`HierarchySpec`] against the robot,
//! resolves every primitive ([`super::resolve`]), orders the levels (a
//! constraint level's joint limits first, as their own level) and allocates
//! every buffer of the cycle. Reads the spec, the robot and its collision
//! model; writes the [`HierarchyModel`] and a fresh [`HierarchyData`]. The
//! only step that allocates.

use std::collections::HashSet;
use std::sync::Arc;

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Data, Model, RobotCollision};

use super::data::{Blend, ConstraintRow, RowsReadout, Workspace, WorkspaceSizes};
use super::goals::apply_goal;
use super::model::{CapsuleRef, Level, Resolved};
use super::resolve::Resolver;
use super::validate::check_gains;
use super::{
    CycleEvents, CycleOutput, HierarchyData, HierarchyModel, MAX_LEVEL_ROWS, MAX_OBSTACLES,
    Primitive, PrimitiveState,
};
use crate::bounds::Bounds;
use crate::error::ControlError;
use crate::spec::{Category, HierarchySpec, LevelSpec, Options, PrimitiveSpec};

/// Most rows of one support level.
const MAX_SUPPORT_LEVEL_ROWS: usize = 6 * 4;

/// Builds and validates a hierarchy for `model` (see [`crate::Controller::new`]),
/// its gains and goals within `bounds`.
pub(crate) fn build(
    model: Arc<Model>,
    collision: Option<&RobotCollision>,
    spec: &HierarchySpec,
    bounds: &Bounds,
) -> Result<(HierarchyModel, HierarchyData), ControlError> {
    let nv = model.nv;
    let actuated: Vec<usize> = if model.is_floating() {
        (6..nv).collect()
    } else {
        (0..nv).collect()
    };
    let limits = model.dof_limits();
    let effort: Vec<f64> = actuated.iter().map(|&d| limits[d].effort).collect();
    check_options(&spec.options)?;
    if spec.levels.is_empty() {
        return Err(ControlError::Invalid {
            reason: "the hierarchy has no levels".into(),
        });
    }
    let (capsules, capsule_names) = robot_capsules(&model, collision)?;
    let resolver = Resolver {
        model: &model,
        collision,
        capsule_names: &capsule_names,
        capsules: &capsules,
        actuated: &actuated,
        limits: &limits,
    };
    let mut built = Built {
        levels: Vec::new(),
        primitives: Vec::new(),
        resolved: Vec::new(),
        names: HashSet::new(),
        bounds,
    };
    let mut previous: Option<Category> = None;
    for (li, lspec) in spec.levels.iter().enumerate() {
        if let Some(p) = previous
            && lspec.category < p
        {
            return Err(ControlError::LevelOrder {
                level: lspec.name.clone(),
                category: lspec.category.name(),
                previous: p.name(),
            });
        }
        previous = Some(lspec.category);
        built.add_level(&resolver, li, lspec)?;
    }
    let data = HierarchyData {
        dynamics: Data::new(&model),
        primitives: built.primitives,
        obstacles: Vec::with_capacity(MAX_OBSTACLES),
        obstacle_velocity: Vec::with_capacity(MAX_OBSTACLES),
        obstacle_angular_velocity: Vec::with_capacity(MAX_OBSTACLES),
        ws: Workspace::new(workspace_sizes(&model, &built.levels)),
        output: CycleOutput {
            torque: vec![0.0; actuated.len()],
            saturated: false,
            qdd: vec![0.0; nv],
            generalized_force: vec![0.0; nv],
            support_forces: vec![0.0; support_rows(&built.levels)],
            unsupported: false,
        },
        events: CycleEvents::preallocated(),
        first_cycle: true,
        q: vec![0.0; model.nq],
        v: vec![0.0; nv],
    };
    let model = HierarchyModel {
        robot: model,
        options: spec.options,
        levels: built.levels,
        resolved: built.resolved,
        capsules,
        actuated,
        effort,
        limits,
    };
    Ok((model, data))
}

/// Every option finite and non-negative.
fn check_options(o: &Options) -> Result<(), ControlError> {
    for (field, x) in [
        ("discard_threshold", o.discard_threshold),
        ("feasibility_threshold", o.feasibility_threshold),
        ("feasibility_hysteresis", o.feasibility_hysteresis),
        ("blend_time", o.blend_time),
    ] {
        if !x.is_finite() || x < 0.0 {
            return Err(ControlError::OutOfRange {
                primitive: "options".into(),
                field,
                reason: "must be finite and >= 0".into(),
            });
        }
    }
    Ok(())
}

/// The robot's capsules in their bodies (those on world-fixed frames left
/// out) and their names.
fn robot_capsules(
    model: &Model,
    collision: Option<&RobotCollision>,
) -> Result<(Vec<CapsuleRef>, Vec<String>), ControlError> {
    let mut capsules = Vec::new();
    let mut capsule_names = Vec::new();
    if let Some(c) = collision {
        for cap in &c.capsules {
            let f = model
                .frame_id(&cap.link)
                .ok_or_else(|| ControlError::UnknownFrame {
                    primitive: cap.name.clone(),
                    name: cap.link.clone(),
                })?;
            let fr = &model.frames[f.0];
            let Some(body) = fr.body else { continue };
            let x = fr.body_from_frame;
            capsules.push(CapsuleRef {
                body,
                a: x.act_point(&Vec3(cap.a)),
                b: x.act_point(&Vec3(cap.b)),
                radius: cap.radius,
            });
            capsule_names.push(cap.name.clone());
        }
    }
    Ok((capsules, capsule_names))
}

/// The levels, primitives and resolved primitives built so far, the
/// primitives' names (a set: the duplicate check stays linear in the
/// primitives) and the bounds their gains and goals must keep.
struct Built<'a> {
    levels: Vec<Level>,
    primitives: Vec<Primitive>,
    resolved: Vec<Resolved>,
    names: HashSet<String>,
    bounds: &'a Bounds,
}

impl Built<'_> {
    /// Adds spec level `li` (two levels for a constraint level with joint
    /// limits and distance constraints).
    fn add_level(
        &mut self,
        resolver: &Resolver,
        li: usize,
        lspec: &LevelSpec,
    ) -> Result<(), ControlError> {
        if lspec.primitives.is_empty() {
            return Err(ControlError::Invalid {
                reason: format!("level '{}' has no primitives", lspec.name),
            });
        }
        let mut level = Level {
            name: lspec.name.clone(),
            category: lspec.category,
            primitives: Vec::new(),
            max_rows: 0,
            sub: false,
        };
        for ps in &lspec.primitives {
            let resolved = self.add_primitive(resolver, li, lspec.category, ps)?;
            level.max_rows += resolved.max_rows();
            level.primitives.push(self.primitives.len() - 1);
        }
        // Constraint levels activate only a few rows at once; cap them.
        let cap = if lspec.category == Category::Support {
            MAX_SUPPORT_LEVEL_ROWS
        } else {
            MAX_LEVEL_ROWS
        };
        if lspec.category != Category::Constraint
            && lspec.category != Category::Posture
            && level.max_rows > cap
        {
            return Err(ControlError::Invalid {
                reason: format!(
                    "level '{}' has {} rows, more than {}",
                    lspec.name, level.max_rows, cap
                ),
            });
        }
        level.max_rows = level.max_rows.min(cap);
        self.split_limits_first(&mut level);
        self.levels.push(level);
        Ok(())
    }

    /// The constraint level stacks joint limits and distance rows
    /// (Eq. 18, 19). Joint limits are hard stops: in a constraint level they take
    /// precedence over the distance constraints (solved as a level of their
    /// own first, the distance rows in its null space), so that a distance
    /// row never drives a joint through its limit. Pushes the limits' level
    /// and leaves the distance rows in `level`, marked [`Level::sub`].
    fn split_limits_first(&mut self, level: &mut Level) {
        let resolved = &self.resolved;
        let (limits_first, rest): (Vec<usize>, Vec<usize>) = level
            .primitives
            .iter()
            .partition(|&&i| matches!(resolved[i], Resolved::JointLimits { .. }));
        if level.category == Category::Constraint && !limits_first.is_empty() && !rest.is_empty() {
            let rows = |ids: &[usize]| {
                ids.iter()
                    .map(|&i| resolved[i].max_rows())
                    .sum::<usize>()
                    .min(MAX_LEVEL_ROWS)
            };
            self.levels.push(Level {
                name: level.name.clone(),
                category: level.category,
                max_rows: rows(&limits_first),
                primitives: limits_first,
                sub: false,
            });
            level.max_rows = rows(&rest);
            level.primitives = rest;
            level.sub = true;
        }
    }

    /// Validates, resolves and adds primitive `ps` of spec level `li`;
    /// returns its resolved form.
    fn add_primitive(
        &mut self,
        resolver: &Resolver,
        li: usize,
        category: Category,
        ps: &PrimitiveSpec,
    ) -> Result<&Resolved, ControlError> {
        if !self.names.insert(ps.name.clone()) {
            return Err(ControlError::DuplicateName {
                name: ps.name.clone(),
            });
        }
        let cat = ps.kind.category();
        let fits = cat == category || (cat == Category::Task && category == Category::Balance);
        if !fits {
            return Err(ControlError::WrongCategory {
                primitive: ps.name.clone(),
                kind: cat.name(),
                level: category.name(),
            });
        }
        let gains = check_gains(&ps.name, &ps.law, &ps.gains, self.bounds)?;
        let resolved = resolver.resolve(ps)?;
        let nv = resolver.model.nv;
        let n_posture = match &resolved {
            Resolved::JointPosture { dofs } => dofs.len(),
            _ => 0,
        };
        let mut prim = Primitive {
            name: ps.name.clone(),
            kind: ps.kind.clone(),
            level: li,
            law: ps.law,
            gains,
            state: PrimitiveState::new(),
            blend: Blend::new(ps.enabled),
            rows: vec![ConstraintRow::new(); resolved.constraint_rows()],
            goal_position: Vec3::ZERO,
            goal_orientation: Mat3::IDENTITY,
            goal_velocity: [0.0; 6],
            goal_acceleration: [0.0; 6],
            goal_force: [0.0; 6],
            measured_force: [0.0; 6],
            goal_posture: vec![0.0; n_posture],
            has_goal_position: false,
            has_goal_orientation: false,
            has_goal_posture: false,
            row_start: 0,
            row_count: 0,
            min_vector: [1.0; 6],
            readout: RowsReadout::new(resolved.max_rows().min(MAX_LEVEL_ROWS), nv),
        };
        apply_goal(
            resolver.model,
            resolver.limits,
            self.bounds,
            &mut prim,
            &resolved,
            &ps.goal,
        )?;
        self.primitives.push(prim);
        self.resolved.push(resolved);
        Ok(&self.resolved[self.resolved.len() - 1])
    }
}

/// Rows of every support level together (at least 1).
fn support_rows(levels: &[Level]) -> usize {
    levels
        .iter()
        .filter(|l| l.category == Category::Support)
        .map(|l| l.max_rows)
        .sum::<usize>()
        .max(1)
}

/// The sizes of the cycle's buffers for these levels.
fn workspace_sizes(model: &Model, levels: &[Level]) -> WorkspaceSizes {
    let nv = model.nv;
    WorkspaceSizes {
        nv,
        bodies: model.n_bodies(),
        levels: levels.len(),
        max_rows: levels.iter().map(|l| l.max_rows).max().unwrap_or(0).max(6),
        total_rank: levels.iter().map(|l| l.max_rows).sum::<usize>().min(nv),
        constraint_rows: levels
            .iter()
            .filter(|l| l.category == Category::Constraint)
            .map(|l| l.max_rows)
            .sum(),
        support_rows: support_rows(levels),
    }
}
