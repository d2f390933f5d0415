//! The role matrix: which role may put, subscribe, query, answer or hold a
//! liveliness token on which key. One table, [`GRANTS`]: the router's
//! access-control policy ([`crate::policy`]), the README's table
//! ([`markdown`]) and the tests are made from it.

use strata_schemas::keys::{self, Id, Key, PrimitiveTopic, RobotTopic};

/// A client role: one certificate (its common name is [`Role::name`]) and
/// one Zenoh configuration each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// `strata controller`: the control loop of one robot.
    Controller,
    /// A robot's hardware driver, or `strata simulator`.
    Driver,
    /// `strata supervisor`: behaviours, policies and the HTTP API.
    Supervisor,
    /// Teleoperation (`strata teleop`): goals, and reading everything.
    Operator,
    /// Read only (`strata watch`, dashboards).
    Observer,
}

impl Role {
    /// Every role, in the order of the README's columns.
    pub const ALL: [Role; 5] = [
        Role::Controller,
        Role::Driver,
        Role::Supervisor,
        Role::Operator,
        Role::Observer,
    ];

    /// The role's name: its certificate's common name and its files' stem.
    pub fn name(self) -> &'static str {
        match self {
            Role::Controller => "controller",
            Role::Driver => "driver",
            Role::Supervisor => "supervisor",
            Role::Operator => "operator",
            Role::Observer => "observer",
        }
    }
}

/// What a role may do on a key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Access {
    /// Publish (`put`).
    Put,
    /// Subscribe, and receive the puts.
    Subscribe,
    /// Send queries (`get`), and receive the replies.
    Query,
    /// Declare a queryable, receive the queries, and reply.
    Answer,
    /// Declare a liveliness token.
    Token,
    /// Declare a liveliness subscriber and send liveliness queries, and
    /// receive the tokens.
    Watch,
}

impl Access {
    /// The word of the README's table.
    pub fn word(self) -> &'static str {
        match self {
            Access::Put => "put",
            Access::Subscribe => "sub",
            Access::Query => "query",
            Access::Answer => "answer",
            Access::Token => "token",
            Access::Watch => "watch",
        }
    }
}

/// A key of a robot, without the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Topic {
    /// `strata/<robot>/<topic>`.
    Robot(RobotTopic),
    /// `strata/<robot>/primitives/<p>/<topic>`, every primitive.
    Primitive(PrimitiveTopic),
}

impl Topic {
    /// The key after `strata/<robot>/`: `state`, `primitives/<p>/goal`.
    pub fn suffix(self) -> String {
        match self {
            Topic::Robot(t) => t.as_str().to_string(),
            Topic::Primitive(t) => format!("primitives/<p>/{}", t.as_str()),
        }
    }

    /// The key expression of this topic for `robot` (every primitive for a
    /// primitive topic).
    pub fn key(self, robot: &Id) -> String {
        match self {
            Topic::Robot(topic) => Key::Robot {
                robot: robot.clone(),
                topic,
            }
            .to_string(),
            Topic::Primitive(topic) => keys::every_primitive(robot, topic),
        }
    }

    /// The key expression of this topic for every robot: `strata/*/events`,
    /// `strata/*/primitives/*/goal`.
    pub fn every_robot_key(self) -> String {
        match self {
            Topic::Robot(topic) => keys::every_robot(topic),
            Topic::Primitive(topic) => format!("{}/*/primitives/*/{}", keys::ROOT, topic.as_str()),
        }
    }
}

/// Which robots a grant covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Scope {
    /// Each robot of the deployment (`--robot`), by name.
    EachRobot,
    /// Every robot, `strata/*/...`: the supervisor's subscriptions are
    /// declared on `strata/*/...` (it discovers robots from their `alive`
    /// tokens), and a rule must include the declared key expression, so
    /// per-robot rules would refuse them. Used for reading only.
    EveryRobot,
}

/// One row of the matrix: `role` may `access` every key of `topics`, for
/// the robots of `scope`.
#[derive(Clone, Copy, Debug)]
pub struct Grant {
    /// Who.
    pub role: Role,
    /// What.
    pub access: Access,
    /// For which robots.
    pub scope: Scope,
    /// On which keys.
    pub topics: &'static [Topic],
}

use Access::{Answer, Put, Query, Subscribe, Token, Watch};
use Role::{Controller, Driver, Observer, Operator, Supervisor};
use Scope::{EachRobot, EveryRobot};

const fn r(topic: RobotTopic) -> Topic {
    Topic::Robot(topic)
}

const fn p(topic: PrimitiveTopic) -> Topic {
    Topic::Primitive(topic)
}

/// Every published key: what the supervisor, the operator and the observer
/// read.
const PUBLISHED: &[Topic] = &[
    r(RobotTopic::State),
    r(RobotTopic::Command),
    r(RobotTopic::Events),
    r(RobotTopic::Policy),
    r(RobotTopic::Telemetry),
    r(RobotTopic::Obstacles),
    p(PrimitiveTopic::State),
    p(PrimitiveTopic::Goal),
    p(PrimitiveTopic::Gains),
];

/// The read-only queries: primitive listing, body, Jacobians, effective masses.
/// Not `behaviour`: a query on it without a payload only reads, but one
/// with a payload activates a behaviour, and the router's policy cannot
/// tell payloads apart.
const READ_QUERIES: &[Topic] = &[
    r(RobotTopic::Primitives),
    r(RobotTopic::Body),
    p(PrimitiveTopic::Jacobian),
    p(PrimitiveTopic::EffectiveMass),
];

/// The role matrix. Anything not granted here is denied.
pub const GRANTS: &[Grant] = &[
    Grant {
        role: Controller,
        access: Put,
        scope: EachRobot,
        topics: &[
            r(RobotTopic::Command),
            r(RobotTopic::Events),
            r(RobotTopic::Telemetry),
            p(PrimitiveTopic::State),
        ],
    },
    Grant {
        role: Controller,
        access: Subscribe,
        scope: EachRobot,
        topics: &[
            r(RobotTopic::State),
            r(RobotTopic::Obstacles),
            p(PrimitiveTopic::Goal),
            p(PrimitiveTopic::Gains),
        ],
    },
    Grant {
        role: Controller,
        access: Answer,
        scope: EachRobot,
        topics: &[
            r(RobotTopic::Primitives),
            r(RobotTopic::Body),
            r(RobotTopic::Behaviour),
            r(RobotTopic::Actions),
            p(PrimitiveTopic::Jacobian),
            p(PrimitiveTopic::EffectiveMass),
        ],
    },
    Grant {
        role: Controller,
        access: Token,
        scope: EachRobot,
        topics: &[r(RobotTopic::Alive)],
    },
    // A controller asks whether its robot's token is declared already
    // before it declares its own: a second controller of a robot that is
    // alive refuses to start.
    Grant {
        role: Controller,
        access: Watch,
        scope: EachRobot,
        topics: &[r(RobotTopic::Alive)],
    },
    Grant {
        role: Driver,
        access: Put,
        scope: EachRobot,
        topics: &[r(RobotTopic::State)],
    },
    Grant {
        role: Driver,
        access: Subscribe,
        scope: EachRobot,
        topics: &[r(RobotTopic::Command)],
    },
    // The supervisor's policy events (halt, retreat, switch) go on the
    // robot's `policy`: `events` is the controller's alone.
    Grant {
        role: Supervisor,
        access: Put,
        scope: EachRobot,
        topics: &[
            r(RobotTopic::Obstacles),
            r(RobotTopic::Policy),
            p(PrimitiveTopic::Goal),
            p(PrimitiveTopic::Gains),
        ],
    },
    Grant {
        role: Supervisor,
        access: Query,
        scope: EachRobot,
        topics: &[
            r(RobotTopic::Primitives),
            r(RobotTopic::Body),
            r(RobotTopic::Behaviour),
            r(RobotTopic::Actions),
            p(PrimitiveTopic::Jacobian),
            p(PrimitiveTopic::EffectiveMass),
        ],
    },
    Grant {
        role: Supervisor,
        access: Subscribe,
        scope: EveryRobot,
        topics: PUBLISHED,
    },
    Grant {
        role: Supervisor,
        access: Watch,
        scope: EveryRobot,
        topics: &[r(RobotTopic::Alive)],
    },
    // Any primitive's goal: the key does not say whether a primitive is a
    // task; the controller refuses a goal a primitive cannot take.
    Grant {
        role: Operator,
        access: Put,
        scope: EachRobot,
        topics: &[p(PrimitiveTopic::Goal)],
    },
    Grant {
        role: Operator,
        access: Subscribe,
        scope: EachRobot,
        topics: PUBLISHED,
    },
    Grant {
        role: Operator,
        access: Query,
        scope: EachRobot,
        topics: READ_QUERIES,
    },
    Grant {
        role: Operator,
        access: Watch,
        scope: EachRobot,
        topics: &[r(RobotTopic::Alive)],
    },
    Grant {
        role: Observer,
        access: Subscribe,
        scope: EachRobot,
        topics: PUBLISHED,
    },
    Grant {
        role: Observer,
        access: Query,
        scope: EachRobot,
        topics: READ_QUERIES,
    },
    Grant {
        role: Observer,
        access: Watch,
        scope: EachRobot,
        topics: &[r(RobotTopic::Alive)],
    },
];

/// Every topic of a robot, in the order of the README's rows.
pub fn every_topic() -> impl Iterator<Item = Topic> {
    RobotTopic::ALL
        .into_iter()
        .map(Topic::Robot)
        .chain(PrimitiveTopic::ALL.into_iter().map(Topic::Primitive))
}

/// What `role` may do on `topic`: `(access, scope)` of every grant naming it.
pub fn accesses(role: Role, topic: Topic) -> Vec<(Access, Scope)> {
    GRANTS
        .iter()
        .filter(|g| g.role == role && g.topics.contains(&topic))
        .map(|g| (g.access, g.scope))
        .collect()
}

/// The matrix as a Markdown table: a row per key, a column per role, the
/// accesses in each cell (`*`: for every robot, not only the deployment's).
pub fn markdown() -> String {
    let mut out = String::from("| key (`strata/<robot>/...`) |");
    for role in Role::ALL {
        out.push_str(&format!(" {} |", role.name()));
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(Role::ALL.len()));
    out.push('\n');
    for topic in every_topic() {
        out.push_str(&format!("| `{}` |", topic.suffix()));
        for role in Role::ALL {
            let cell: Vec<String> = accesses(role, topic)
                .into_iter()
                .map(|(access, scope)| match scope {
                    EachRobot => access.word().to_string(),
                    EveryRobot => format!("{}\\*", access.word()),
                })
                .collect();
            let cell = if cell.is_empty() {
                "-".to_string()
            } else {
                cell.join(", ")
            };
            out.push_str(&format!(" {cell} |"));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;

    #[test]
    fn no_role_has_two_grants_of_one_access_and_scope() {
        let mut seen = HashSet::new();
        for g in GRANTS {
            assert!(seen.insert((g.role, g.access, g.scope)), "{g:?}");
        }
    }

    #[test]
    fn only_the_controller_publishes_command_primitive_states_and_alive_and_only_the_driver_state()
    {
        let writers = |topic: Topic, access: Access| -> Vec<Role> {
            Role::ALL
                .into_iter()
                .filter(|role| accesses(*role, topic).iter().any(|(a, _)| *a == access))
                .collect()
        };
        assert_eq!(writers(r(RobotTopic::Command), Put), [Controller]);
        assert_eq!(writers(r(RobotTopic::Events), Put), [Controller]);
        assert_eq!(writers(r(RobotTopic::Policy), Put), [Supervisor]);
        assert_eq!(writers(r(RobotTopic::Telemetry), Put), [Controller]);
        assert_eq!(writers(p(PrimitiveTopic::State), Put), [Controller]);
        assert_eq!(writers(r(RobotTopic::Alive), Token), [Controller]);
        assert_eq!(writers(r(RobotTopic::State), Put), [Driver]);
        assert_eq!(writers(r(RobotTopic::Behaviour), Query), [Supervisor]);
        assert_eq!(writers(r(RobotTopic::Actions), Query), [Supervisor]);
        assert_eq!(writers(p(PrimitiveTopic::Gains), Put), [Supervisor]);
        assert_eq!(writers(r(RobotTopic::Obstacles), Put), [Supervisor]);
        assert_eq!(
            writers(p(PrimitiveTopic::Goal), Put),
            [Supervisor, Operator]
        );
    }

    #[test]
    fn every_robot_grants_only_read() {
        for g in GRANTS.iter().filter(|g| g.scope == EveryRobot) {
            assert!(matches!(g.access, Subscribe | Watch), "{g:?}");
        }
    }
}
