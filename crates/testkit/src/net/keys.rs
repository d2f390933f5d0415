//! Key expressions of one robot for tests, built by
//! `strata_schemas::keys` from plain names.

use strata_schemas::keys::{self, Id, PrimitiveTopic};

/// The keys of one robot (`strata/<robot>/...`); names are checked as
/// [`Id`]s and a bad one panics, as a test's typo should.
#[derive(Clone, Debug)]
pub struct RobotKeys {
    robot: Id,
}

/// A method `<topic>(&self) -> String` for each of these robot topics, the
/// key `strata_schemas::keys::<topic>` builds for the robot.
macro_rules! robot_keys {
    ($($topic:ident: $doc:literal;)*) => {
        $(
            #[doc = $doc]
            pub fn $topic(&self) -> String {
                keys::$topic(&self.robot)
            }
        )*
    };
}

/// A method `<topic>(&self, primitive: &str) -> String` for each of these
/// primitive topics, the key `strata_schemas::keys::<topic>` builds for the
/// robot and `primitive`.
macro_rules! primitive_keys {
    ($($topic:ident: $doc:literal;)*) => {
        $(
            #[doc = $doc]
            pub fn $topic(&self, primitive: &str) -> String {
                keys::$topic(&self.robot, &id(primitive))
            }
        )*
    };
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
    robot_keys! {
        state: "`strata/<robot>/state`.";
        command: "`strata/<robot>/command`.";
        primitives: "`strata/<robot>/primitives`.";
        behaviour: "`strata/<robot>/behaviour`.";
        events: "`strata/<robot>/events`.";
        policy: "`strata/<robot>/policy`.";
        alive: "`strata/<robot>/alive`.";
        telemetry: "`strata/<robot>/telemetry`.";
        obstacles: "`strata/<robot>/obstacles`.";
    }
    primitive_keys! {
        primitive_state: "`strata/<robot>/primitives/<p>/state`.";
        jacobian: "`strata/<robot>/primitives/<p>/jacobian`.";
        effective_mass: "`strata/<robot>/primitives/<p>/effective_mass`.";
        goal: "`strata/<robot>/primitives/<p>/goal`.";
        gains: "`strata/<robot>/primitives/<p>/gains`.";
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
