//! The Zenoh key expressions of DESIGN.md §5, declared once.
//!
//! ```text
//! strata/<robot>/state                          robot state        (RobotStateMsg)
//! strata/<robot>/command                        torques            (CommandMsg)
//! strata/<robot>/primitives                     query              (Vec<PrimitiveInfo>)
//! strata/<robot>/primitives/<p>/state           primitive readouts (PrimitiveStateMsg)
//! strata/<robot>/primitives/<p>/jacobian        query              (JacobianMsg)
//! strata/<robot>/primitives/<p>/effective_mass  query              (EffectiveMassMsg)
//! strata/<robot>/primitives/<p>/goal            subscribed         (GoalMsg)
//! strata/<robot>/primitives/<p>/gains           subscribed         (GainsMsg)
//! strata/<robot>/behaviour                      query              (BehaviourSpec)
//! strata/<robot>/body                           query              (BodyMsg)
//! strata/<robot>/events                         events             (EventMsg)
//! strata/<robot>/telemetry                      loop statistics    (TelemetryMsg)
//! strata/<robot>/obstacles                      subscribed         (Vec<ShapeMsg>)
//! strata/<robot>/alive                          liveliness token
//! ```
//!
//! Robot ids and primitive names are [`Id`]s: `[a-z0-9_]`, 1 to 64
//! characters, so that a name can never carry a `/`, a wildcard or a `@`
//! chunk into a key.
//!
//! ```
//! use strata_schemas::keys::{self, Id, Key, PrimitiveTopic};
//! let robot = Id::new("jvrc1").unwrap();
//! let hand = Id::new("right_hand").unwrap();
//! assert_eq!(keys::goal(&robot, &hand), "strata/jvrc1/primitives/right_hand/goal");
//! assert_eq!(keys::every_primitive(&robot, PrimitiveTopic::Goal), "strata/jvrc1/primitives/*/goal");
//! let (r, p, topic) = keys::parse_primitive_key("strata/jvrc1/primitives/right_hand/goal").unwrap();
//! assert_eq!((r.as_str(), p.as_str(), topic), ("jvrc1", "right_hand", PrimitiveTopic::Goal));
//! assert!(Key::parse("strata/jvrc1/primitives/Right-Hand/goal").is_err());
//! ```

use std::fmt;

use crate::error::{WireError, code};

/// The first chunk of every key.
pub const ROOT: &str = "strata";

/// Longest robot id or primitive name.
pub const MAX_ID_LEN: usize = 64;

/// A robot id, behaviour, level or primitive name: `[a-z0-9_]`, 1 to
/// [`MAX_ID_LEN`] characters.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(String);

impl Id {
    /// Validates a name.
    pub fn new(name: &str) -> Result<Id, WireError> {
        check_id(name, "")?;
        Ok(Id(name.to_string()))
    }
    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Id {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Checks the id rule, reporting `path` on failure.
pub fn check_id(name: &str, path: &str) -> Result<(), WireError> {
    let ok_chars = name
        .bytes()
        .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
    if name.is_empty() || name.len() > MAX_ID_LEN || !ok_chars {
        return Err(WireError::new(
            code::INVALID_ID,
            path,
            format!(
                "'{name}' is not a valid name: use 1 to {MAX_ID_LEN} characters of a-z, 0-9 and _"
            ),
        ));
    }
    Ok(())
}

/// A robot-level topic: `strata/<robot>/<topic>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RobotTopic {
    /// `state`: the robot's state, published by the robot (or simulator).
    State,
    /// `command`: torques, published by the controller.
    Command,
    /// `primitives`: queryable list of primitives.
    Primitives,
    /// `behaviour`: queryable current composition.
    Behaviour,
    /// `events`: feasibility flips, activations, rejected inputs, ...,
    /// published by the controller only.
    Events,
    /// `policy`: the supervisor's policy actions (halt, retreat, switch),
    /// published by the supervisor; on a key of their own so that the
    /// router's policy can tell them from the controller's events.
    Policy,
    /// `alive`: the liveliness token of a running controller.
    Alive,
    /// `telemetry`: the control loop's own statistics, published.
    Telemetry,
    /// `obstacles`: subscribed; replaces the world obstacles.
    Obstacles,
    /// `actions`: queryable; the supervisor's policy goals.
    Actions,
    /// `body`: queryable; link frames, collision capsules and obstacles
    /// in the world.
    Body,
}

impl RobotTopic {
    /// Every robot-level topic.
    pub const ALL: [RobotTopic; 11] = [
        RobotTopic::State,
        RobotTopic::Command,
        RobotTopic::Primitives,
        RobotTopic::Behaviour,
        RobotTopic::Events,
        RobotTopic::Policy,
        RobotTopic::Alive,
        RobotTopic::Telemetry,
        RobotTopic::Obstacles,
        RobotTopic::Actions,
        RobotTopic::Body,
    ];
    /// The key chunk.
    pub fn as_str(self) -> &'static str {
        match self {
            RobotTopic::State => "state",
            RobotTopic::Command => "command",
            RobotTopic::Primitives => "primitives",
            RobotTopic::Behaviour => "behaviour",
            RobotTopic::Events => "events",
            RobotTopic::Policy => "policy",
            RobotTopic::Alive => "alive",
            RobotTopic::Telemetry => "telemetry",
            RobotTopic::Obstacles => "obstacles",
            RobotTopic::Actions => "actions",
            RobotTopic::Body => "body",
        }
    }
}

/// A primitive-level topic: `strata/<robot>/primitives/<p>/<topic>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PrimitiveTopic {
    /// `state`: readouts of every cycle (published, decimated).
    State,
    /// `jacobian`: queryable `J` and prioritized `J*`.
    Jacobian,
    /// `effective_mass`: queryable `Lambda` and prioritized `Lambda*`.
    EffectiveMass,
    /// `goal`: subscribed; teleoperation writes here.
    Goal,
    /// `gains`: subscribed.
    Gains,
}

impl PrimitiveTopic {
    /// Every primitive-level topic.
    pub const ALL: [PrimitiveTopic; 5] = [
        PrimitiveTopic::State,
        PrimitiveTopic::Jacobian,
        PrimitiveTopic::EffectiveMass,
        PrimitiveTopic::Goal,
        PrimitiveTopic::Gains,
    ];
    /// The key chunk.
    pub fn as_str(self) -> &'static str {
        match self {
            PrimitiveTopic::State => "state",
            PrimitiveTopic::Jacobian => "jacobian",
            PrimitiveTopic::EffectiveMass => "effective_mass",
            PrimitiveTopic::Goal => "goal",
            PrimitiveTopic::Gains => "gains",
        }
    }
}

/// A concrete key expression.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    /// `strata/<robot>/<topic>`.
    Robot {
        /// Robot id.
        robot: Id,
        /// Topic.
        topic: RobotTopic,
    },
    /// `strata/<robot>/primitives/<primitive>/<topic>`.
    Primitive {
        /// Robot id.
        robot: Id,
        /// Primitive name.
        primitive: Id,
        /// Topic.
        topic: PrimitiveTopic,
    },
}

impl Key {
    /// Parses a concrete key (no wildcards). Errors carry the code
    /// `invalid_key`, or `invalid_id` for a malformed robot or primitive name.
    pub fn parse(key: &str) -> Result<Key, WireError> {
        let bad = |why: &str| {
            WireError::new(
                code::INVALID_KEY,
                "",
                format!("'{key}' is not a Strata key: {why}"),
            )
        };
        let chunks: Vec<&str> = key.split('/').collect();
        if chunks[0] != ROOT {
            return Err(bad("it does not start with 'strata/'"));
        }
        let robot = || Id::new(chunks[1]);
        match chunks.len() {
            3 => {
                let topic = find_topic(RobotTopic::ALL, RobotTopic::as_str, chunks[2])
                    .ok_or_else(|| bad("unknown robot topic"))?;
                Ok(Key::Robot {
                    robot: robot()?,
                    topic,
                })
            }
            5 if chunks[2] == "primitives" => {
                let topic = find_topic(PrimitiveTopic::ALL, PrimitiveTopic::as_str, chunks[4])
                    .ok_or_else(|| bad("unknown primitive topic"))?;
                Ok(Key::Primitive {
                    robot: robot()?,
                    primitive: Id::new(chunks[3])?,
                    topic,
                })
            }
            _ => Err(bad(
                "expected strata/<robot>/<topic> or strata/<robot>/primitives/<primitive>/<topic>",
            )),
        }
    }

    /// The robot the key belongs to.
    pub fn robot(&self) -> &Id {
        match self {
            Key::Robot { robot, .. } | Key::Primitive { robot, .. } => robot,
        }
    }
}

/// The topic among `all` whose key chunk (`as_str`) is `chunk`.
fn find_topic<T: Copy, const N: usize>(
    all: [T; N],
    as_str: fn(T) -> &'static str,
    chunk: &str,
) -> Option<T> {
    all.into_iter().find(|t| as_str(*t) == chunk)
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Key::Robot { robot, topic } => write!(f, "{ROOT}/{robot}/{}", topic.as_str()),
            Key::Primitive {
                robot,
                primitive,
                topic,
            } => {
                write!(
                    f,
                    "{ROOT}/{robot}/primitives/{primitive}/{}",
                    topic.as_str()
                )
            }
        }
    }
}

/// Parses a concrete primitive key into `(robot, primitive, topic)`.
pub fn parse_primitive_key(key: &str) -> Result<(Id, Id, PrimitiveTopic), WireError> {
    match Key::parse(key)? {
        Key::Primitive {
            robot,
            primitive,
            topic,
        } => Ok((robot, primitive, topic)),
        Key::Robot { .. } => Err(WireError::new(
            code::INVALID_KEY,
            "",
            format!("'{key}' is not a primitive key"),
        )),
    }
}

fn robot_key(robot: &Id, topic: RobotTopic) -> String {
    Key::Robot {
        robot: robot.clone(),
        topic,
    }
    .to_string()
}

fn primitive_key(robot: &Id, primitive: &Id, topic: PrimitiveTopic) -> String {
    Key::Primitive {
        robot: robot.clone(),
        primitive: primitive.clone(),
        topic,
    }
    .to_string()
}

/// Declares one key builder per topic: `robot_keys!` for
/// `strata/<robot>/<topic>` (`fn state(robot)`), `primitive_keys!` for
/// `strata/<robot>/primitives/<p>/<topic>` (`fn goal(robot, primitive)`).
macro_rules! robot_keys {
    ($($(#[$doc:meta])* $name:ident => $topic:ident;)*) => {
        $(
            $(#[$doc])*
            pub fn $name(robot: &Id) -> String {
                robot_key(robot, RobotTopic::$topic)
            }
        )*
    };
}

/// See [`robot_keys`].
macro_rules! primitive_keys {
    ($($(#[$doc:meta])* $name:ident => $topic:ident;)*) => {
        $(
            $(#[$doc])*
            pub fn $name(robot: &Id, primitive: &Id) -> String {
                primitive_key(robot, primitive, PrimitiveTopic::$topic)
            }
        )*
    };
}

robot_keys! {
    /// `strata/<robot>/state`.
    state => State;
    /// `strata/<robot>/command`.
    command => Command;
    /// `strata/<robot>/primitives`.
    primitives => Primitives;
    /// `strata/<robot>/behaviour`.
    behaviour => Behaviour;
    /// `strata/<robot>/events`.
    events => Events;
    /// `strata/<robot>/policy`.
    policy => Policy;
    /// `strata/<robot>/alive`.
    alive => Alive;
    /// `strata/<robot>/telemetry`.
    telemetry => Telemetry;
    /// `strata/<robot>/obstacles`.
    obstacles => Obstacles;
    /// `strata/<robot>/actions`.
    actions => Actions;
    /// `strata/<robot>/body`.
    body => Body;
}

primitive_keys! {
    /// `strata/<robot>/primitives/<p>/state`.
    primitive_state => State;
    /// `strata/<robot>/primitives/<p>/jacobian`.
    jacobian => Jacobian;
    /// `strata/<robot>/primitives/<p>/effective_mass`.
    effective_mass => EffectiveMass;
    /// `strata/<robot>/primitives/<p>/goal`.
    goal => Goal;
    /// `strata/<robot>/primitives/<p>/gains`.
    gains => Gains;
}

/// The subscription to one topic of every primitive of a robot:
/// `strata/<robot>/primitives/*/<topic>`.
pub fn every_primitive(robot: &Id, topic: PrimitiveTopic) -> String {
    format!("{ROOT}/{robot}/primitives/*/{}", topic.as_str())
}

/// The subscription to one topic of every robot: `strata/*/<topic>`
/// (`strata/*/alive` discovers running controllers).
pub fn every_robot(topic: RobotTopic) -> String {
    format!("{ROOT}/*/{}", topic.as_str())
}
