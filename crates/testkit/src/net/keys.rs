//! Key expressions of one robot for tests, built by
//! `strata_schemas::keys` from plain names.

use strata_schemas::keys::{self, Id, PrimitiveTopic};

/// The keys of one robot (`strata/<robot>/...`); names are checked as
/// [`Id`]s and a bad one panics, as a test's typo should.
#[derive(Clone, Debug)]
pub struct RobotKeys {
    robot: Id,
}

fn id(name: &str) -> Id {
    Id::new(name).unwrap_or_else(|e| panic!("'{name}' is not a key name: {e}"))
}

impl RobotKeys {
    /// The keys of `robot`.
    pub fn new(robot: &str) -> RobotKeys {
        RobotKeys { robot: id(robot) }
    }
    /// The robot id.
    pub fn robot(&self) -> &Id {
        &self.robot
    }
    /// `strata/<robot>/state`.
    pub fn state(&self) -> String {
        keys::state(&self.robot)
    }
    /// `strata/<robot>/command`.
    pub fn command(&self) -> String {
        keys::command(&self.robot)
    }
    /// `strata/<robot>/primitives`.
    pub fn primitives(&self) -> String {
        keys::primitives(&self.robot)
    }
    /// `strata/<robot>/behaviour`.
    pub fn behaviour(&self) -> String {
        keys::behaviour(&self.robot)
    }
    /// `strata/<robot>/events`.
    pub fn events(&self) -> String {
        keys::events(&self.robot)
    }
    /// `strata/<robot>/alive`.
    pub fn alive(&self) -> String {
        keys::alive(&self.robot)
    }
    /// `strata/<robot>/telemetry`.
    pub fn telemetry(&self) -> String {
        keys::telemetry(&self.robot)
    }
    /// `strata/<robot>/obstacles`.
    pub fn obstacles(&self) -> String {
        keys::obstacles(&self.robot)
    }
    /// `strata/<robot>/primitives/<p>/state`.
    pub fn primitive_state(&self, primitive: &str) -> String {
        keys::primitive_state(&self.robot, &id(primitive))
    }
    /// `strata/<robot>/primitives/<p>/jacobian`.
    pub fn jacobian(&self, primitive: &str) -> String {
        keys::jacobian(&self.robot, &id(primitive))
    }
    /// `strata/<robot>/primitives/<p>/effective_mass`.
    pub fn effective_mass(&self, primitive: &str) -> String {
        keys::effective_mass(&self.robot, &id(primitive))
    }
    /// `strata/<robot>/primitives/<p>/goal`.
    pub fn goal(&self, primitive: &str) -> String {
        keys::goal(&self.robot, &id(primitive))
    }
    /// `strata/<robot>/primitives/<p>/gains`.
    pub fn gains(&self, primitive: &str) -> String {
        keys::gains(&self.robot, &id(primitive))
    }
    /// `strata/<robot>/primitives/*/<topic>`.
    pub fn every_primitive(&self, topic: PrimitiveTopic) -> String {
        keys::every_primitive(&self.robot, topic)
    }
    /// The primitive of a key `strata/<robot>/primitives/<p>/<topic>` of
    /// this robot.
    pub fn primitive_of(&self, key: &str) -> Option<String> {
        let (robot, primitive, _) = keys::parse_primitive_key(key).ok()?;
        (robot == self.robot).then(|| primitive.as_str().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_keys_are_the_schemas_keys_of_plain_names() {
        let k = RobotKeys::new("jvrc1");
        assert_eq!(
            k.goal("right_hand"),
            "strata/jvrc1/primitives/right_hand/goal"
        );
        assert_eq!(k.alive(), "strata/jvrc1/alive");
        assert_eq!(
            k.every_primitive(PrimitiveTopic::Goal),
            "strata/jvrc1/primitives/*/goal"
        );
        assert_eq!(
            k.primitive_of("strata/jvrc1/primitives/hip/goal")
                .as_deref(),
            Some("hip")
        );
        assert_eq!(k.primitive_of("strata/other/primitives/hip/goal"), None);
    }
}
