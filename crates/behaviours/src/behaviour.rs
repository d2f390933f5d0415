//! A behaviour composition ([`BehaviourSpec`]) into the hierarchy of
//! `strata-control` ([`HierarchySpec`]), and the controller's refusals back
//! onto the JSON path of the field at fault.

use std::collections::HashSet;

use strata_control::{
    Category, ControlError, Gains, HierarchySpec, LevelSpec, Options, PrimitiveKind, PrimitiveSpec,
    Shape,
};
use strata_model::RobotSensors;
use strata_schemas::check::{check_id, join};
use strata_schemas::{BehaviourSpec, LawMsg, OptionsMsg, Policy, PrimitiveMsg, WireError, code};

use crate::error::wire_error;
use crate::gains::{GainsMsgExt, non_negative};
use crate::goal::GoalMsgExt;
use crate::kind::{KindMsgExt, name_path, to_category, to_law};
use crate::shape::{check_fixed, shapes};

/// [`BehaviourSpec`] into what `strata_control::Controller::new` takes.
pub trait BehaviourSpecExt {
    /// Validates the composition and converts it for
    /// `strata_control::Controller::new`. Every error carries the JSON path
    /// of the bad field (`levels[2].primitives[0].gains.stiffness`). What
    /// needs the robot model (frame, joint and geometry names; posture
    /// limits; row counts) is checked by the controller: [`Self::locate`]
    /// gives its errors a path too.
    fn to_spec(&self) -> Result<HierarchySpec, WireError>;

    /// The world obstacles, validated (at most `strata_control::MAX_OBSTACLES`).
    fn obstacles(&self) -> Result<Vec<Shape>, WireError>;

    /// A refusal of `strata_control::Controller::new` for this behaviour's
    /// [`Self::to_spec`], with the JSON path of the field at fault
    /// (`levels[3].primitives[0].kind.frame`).
    fn locate(&self, err: &ControlError) -> WireError;
}

impl BehaviourSpecExt for BehaviourSpec {
    fn to_spec(&self) -> Result<HierarchySpec, WireError> {
        check_id(&self.name, "name")?;
        if let Some(f) = &self.fallback {
            check_id(f, "fallback")?;
            if *f == self.name {
                return Err(WireError::new(
                    code::INVALID_VALUE,
                    "fallback",
                    "a behaviour cannot fall back to itself",
                ));
            }
        }
        if self.policy == Policy::Switch && self.fallback.is_none() {
            return Err(WireError::new(
                code::MISSING_FIELD,
                "fallback",
                "the switch policy needs a fallback behaviour",
            ));
        }
        if self.levels.is_empty() {
            return Err(WireError::new(
                code::EMPTY,
                "levels",
                "a behaviour needs at least one level",
            ));
        }
        let options = self.options.to_options().map_err(|e| e.within("options"))?;
        let mut levels: Vec<LevelSpec> = Vec::with_capacity(self.levels.len());
        // Names seen so far: the duplicate checks stay linear in the
        // primitives (a behaviour holds at most `MAX_PRIMITIVES`).
        let mut level_names = HashSet::new();
        let mut primitive_names = HashSet::new();
        for (li, level) in self.levels.iter().enumerate() {
            let lp = format!("levels[{li}]");
            check_id(&level.name, &join(&lp, "name"))?;
            if !level_names.insert(level.name.as_str()) {
                let msg = format!("a level named '{}' comes earlier", level.name);
                return Err(WireError::new(code::DUPLICATE_NAME, join(&lp, "name"), msg));
            }
            let category = to_category(level.category);
            if let Some(prev) = levels.last().filter(|l| l.category > category) {
                let msg = format!(
                    "a {} level cannot come after a {} level",
                    category.name(),
                    prev.category.name()
                );
                return Err(WireError::new(
                    code::LEVEL_ORDER,
                    join(&lp, "category"),
                    msg,
                ));
            }
            if level.primitives.is_empty() {
                return Err(WireError::new(
                    code::EMPTY,
                    join(&lp, "primitives"),
                    "a level needs at least one primitive",
                ));
            }
            let mut primitives = Vec::with_capacity(level.primitives.len());
            for (pi, p) in level.primitives.iter().enumerate() {
                let pp = format!("{lp}.primitives[{pi}]");
                let spec = p.to_primitive_spec().map_err(|e| e.within(&pp))?;
                if !primitive_names.insert(p.name.as_str()) {
                    let msg = format!("a primitive named '{}' comes earlier", spec.name);
                    return Err(WireError::new(code::DUPLICATE_NAME, join(&pp, "name"), msg));
                }
                let own = spec.kind.category();
                if !(own == category || (own == Category::Task && category == Category::Balance)) {
                    let msg = format!(
                        "a {} primitive cannot be in a {} level",
                        own.name(),
                        category.name()
                    );
                    return Err(WireError::new(code::WRONG_CATEGORY, join(&pp, "kind"), msg));
                }
                if p.policy == Some(Policy::Switch)
                    && p.fallback.is_none()
                    && self.fallback.is_none()
                {
                    let msg = "the switch policy needs a fallback behaviour";
                    return Err(WireError::new(
                        code::MISSING_FIELD,
                        join(&pp, "fallback"),
                        msg,
                    ));
                }
                primitives.push(spec);
            }
            levels.push(LevelSpec {
                name: level.name.clone(),
                category,
                primitives,
            });
        }
        Ok(HierarchySpec { levels, options })
    }

    fn obstacles(&self) -> Result<Vec<Shape>, WireError> {
        check_fixed(&self.obstacles)
            .and_then(|()| shapes(&self.obstacles))
            .map_err(|e| e.within("obstacles"))
    }

    fn locate(&self, err: &ControlError) -> WireError {
        let mut out = wire_error(err);
        let primitives: Vec<(String, &PrimitiveMsg)> = self
            .levels
            .iter()
            .enumerate()
            .flat_map(|(li, l)| {
                l.primitives
                    .iter()
                    .enumerate()
                    .map(move |(pi, p)| (format!("levels[{li}].primitives[{pi}]"), p))
            })
            .collect();
        let find = |name: &str| primitives.iter().find(|(_, p)| p.name == name);
        let field = out.path.clone();
        out.path = match err {
            ControlError::LevelOrder { level, .. } => self
                .levels
                .iter()
                .position(|l| l.name == *level)
                .map_or_else(|| "levels".into(), |i| format!("levels[{i}].category")),
            ControlError::Invalid { .. } => "levels".into(),
            ControlError::UnknownPrimitive { .. } => String::new(),
            // The second of the two is the duplicate.
            ControlError::DuplicateName { name } => {
                let second = primitives.iter().filter(|(_, p)| p.name == *name).nth(1);
                second.map_or_else(String::new, |(p, _)| join(p, "name"))
            }
            ControlError::OutOfRange { primitive, .. }
            | ControlError::NonFinite { primitive, .. }
                if primitive == "options" =>
            {
                join("options", &field)
            }
            ControlError::UnknownFrame { primitive, name }
            | ControlError::UnknownJoint { primitive, name }
            | ControlError::UnknownGeometry { primitive, name } => match find(primitive) {
                Some((path, p)) => join(path, &join("kind", &name_path(&p.kind, name))),
                None => String::new(),
            },
            ControlError::NoCollisionModel { primitive }
            | ControlError::WrongCategory { primitive, .. } => {
                find(primitive).map_or_else(String::new, |(p, _)| join(p, "kind"))
            }
            ControlError::NonFinite { primitive, .. }
            | ControlError::WrongSize { primitive, .. }
            | ControlError::OutOfRange { primitive, .. }
            | ControlError::NotApplicable { primitive, .. } => match find(primitive) {
                Some((path, _)) => join(path, &join(section(&field), &field)),
                None => String::new(),
            },
        };
        out
    }
}

/// The part of a primitive that a field of a `ControlError` belongs to.
fn section(field: &str) -> &'static str {
    match field {
        "position" | "orientation" | "velocity" | "acceleration" | "force" | "measured_force"
        | "posture" => "goal",
        "frame" | "offset" | "axes" | "friction" | "sign" | "joints" | "capsules" | "pairs"
        | "sole" => "kind",
        _ => "gains",
    }
}

/// [`PrimitiveMsg`] into a [`PrimitiveSpec`].
pub trait PrimitiveMsgExt {
    /// Validates and converts one primitive; paths are relative to it.
    fn to_primitive_spec(&self) -> Result<PrimitiveSpec, WireError>;
}

impl PrimitiveMsgExt for PrimitiveMsg {
    fn to_primitive_spec(&self) -> Result<PrimitiveSpec, WireError> {
        check_id(&self.name, "name")?;
        let kind = self.kind.to_kind().map_err(|e| e.within("kind"))?;
        let gains = self
            .gains
            .apply_to(&Gains::default())
            .map_err(|e| e.within("gains"))?;
        if self.goal.continuous {
            return Err(WireError::new(
                code::NOT_APPLICABLE,
                "goal.continuous",
                "an initial goal is not part of a stream",
            ));
        }
        let goal = self.goal.to_goal().map_err(|e| e.within("goal"))?;
        if let Some(f) = &self.fallback {
            check_id(f, "fallback")?;
        }
        if let Some(sensor) = &self.sensor {
            check_sensor_use(sensor, &kind, &self.law)?;
        }
        Ok(PrimitiveSpec {
            name: self.name.clone(),
            kind,
            law: to_law(self.law),
            gains,
            goal,
            enabled: self.enabled,
        })
    }
}

/// A primitive's `sensor`: an id, on a frame task whose law reads a force.
fn check_sensor_use(sensor: &str, kind: &PrimitiveKind, law: &LawMsg) -> Result<(), WireError> {
    check_id(sensor, "sensor")?;
    if !matches!(
        kind,
        PrimitiveKind::Position { .. }
            | PrimitiveKind::Orientation { .. }
            | PrimitiveKind::Pose { .. }
    ) {
        return Err(WireError::new(
            code::NOT_APPLICABLE,
            "sensor",
            "only a frame's position, orientation or pose task reads a force sensor",
        ));
    }
    if matches!(law, LawMsg::Pd) {
        return Err(WireError::new(
            code::NOT_APPLICABLE,
            "sensor",
            "the pd law reads no force: a sensor needs the impedance or hybrid law",
        ));
    }
    Ok(())
}

/// A primitive of a behaviour that reads one of the robot's force sensors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SensorUse {
    /// The primitive's name.
    pub primitive: String,
    /// The sensor's index in the robot's `sensors.json` (its
    /// `force_sensors`).
    pub sensor: usize,
}

/// The primitives of `spec` that read a force sensor, each with the index
/// of its sensor in `sensors`. A sensor not named in the robot folder's
/// `sensors.json` is refused at `levels[i].primitives[j].sensor`. What
/// else a `sensor` must satisfy is checked by [`BehaviourSpecExt::to_spec`].
pub fn sensor_uses(
    spec: &BehaviourSpec,
    sensors: &RobotSensors,
) -> Result<Vec<SensorUse>, WireError> {
    let mut uses = Vec::new();
    for (li, level) in spec.levels.iter().enumerate() {
        for (pi, p) in level.primitives.iter().enumerate() {
            let Some(name) = &p.sensor else {
                continue;
            };
            let Some(sensor) = sensors.force_sensors.iter().position(|s| s.name == *name) else {
                let known: Vec<&str> = sensors
                    .force_sensors
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect();
                return Err(WireError::new(
                    code::UNKNOWN_SENSOR,
                    format!("levels[{li}].primitives[{pi}].sensor"),
                    format!(
                        "the robot has no force sensor '{name}' (its sensors.json names: {})",
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        }
                    ),
                ));
            };
            uses.push(SensorUse {
                primitive: p.name.clone(),
                sensor,
            });
        }
    }
    Ok(uses)
}

/// [`OptionsMsg`] into the hierarchy's [`Options`].
pub trait OptionsMsgExt {
    /// Validates (finite, >= 0) over the defaults; paths name the field.
    /// `saturate_torques` may only be `true`: saturation at the actuator
    /// limits is always on for a behaviour from a file or the wire.
    fn to_options(&self) -> Result<Options, WireError>;
}

impl OptionsMsgExt for OptionsMsg {
    fn to_options(&self) -> Result<Options, WireError> {
        let d = Options::default();
        if self.saturate_torques == Some(false) {
            return Err(WireError::new(
                code::INVALID_VALUE,
                "saturate_torques",
                "torques are always saturated at the actuator limits; a behaviour cannot turn that off",
            ));
        }
        Ok(Options {
            discard_threshold: non_negative(
                "discard_threshold",
                self.discard_threshold,
                d.discard_threshold,
            )?,
            feasibility_threshold: non_negative(
                "feasibility_threshold",
                self.feasibility_threshold,
                d.feasibility_threshold,
            )?,
            feasibility_hysteresis: non_negative(
                "feasibility_hysteresis",
                self.feasibility_hysteresis,
                d.feasibility_hysteresis,
            )?,
            blend_time: non_negative("blend_time", self.blend_time, d.blend_time)?,
            saturate_torques: self.saturate_torques.unwrap_or(d.saturate_torques),
        })
    }
}
