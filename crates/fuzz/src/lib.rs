//! # strata-fuzz
//!
//! Structure-aware fuzzing of every Strata decoder that takes outside
//! bytes, through the entry points the services use (issue 14, item 6):
//!
//! | target | entry point | after an accepted input |
//! |---|---|---|
//! | `goal` | `Host::goal` of a controller from `realtime::split` (in-process simulator, simulated clock) | 4 cycles |
//! | `gains` | `Host::gains` | 4 cycles |
//! | `obstacles` | `Host::obstacles` | 4 cycles |
//! | `behaviour` | `Preparer::prepare` + `Host::install` | the blend and 4 cycles |
//! | `robot_state` | `Host::robot_state_in` (external backend) | 1 cycle (after every case) |
//! | `command` | `from_json_slice::<CommandMsg>` + `ModelCheck::validate` (the simulator's driver) | — |
//! | `collision_json` | `RobotCollision::from_json_str` + `validate`, then the standing posture, the simulator and the stand behaviour on it | one controller update |
//! | `urdf` | `ModelBuilder::build_from_str` (floating base) and `RobotCollision::from_urdf_str` | gravity torques at the neutral configuration |
//!
//! **Seeds** are valid messages: the robot's behaviours, URDF and
//! `collision.json`, the goals and gains the controller lists for each
//! primitive (and the same with every field the primitive's kind writes),
//! obstacle lists, the standing robot's state, torque and damping commands.
//! **Mutants** are made at the structure level (numbers to extremes and to
//! tokens JSON cannot hold, fields dropped, duplicated, renamed or added,
//! wrong types, arrays lengthened to 100 000 and shortened, enum tags
//! swapped, subtrees spliced between seeds, nesting thousands deep; for
//! URDF, attributes, names, joint types and whole elements) mixed with
//! byte damage; accepted mutants join the seeds. Every case draws from its
//! own stream of `strata_model::SplitMix64`, seeded by the run's seed and
//! the case number, so a run replays exactly from its seed.
//!
//! **Oracle**: no panic (caught per case); a refusal is a typed error with a
//! code (wire errors) and a non-empty message; an accepted input holds the
//! wire's invariants (the host's listing of every primitive: finite goals,
//! 3 or 6 values per vector, finite non-negative gains; an accepted command
//! has one finite torque per actuator; an accepted model or collision model
//! is finite, with positive sizes and effort limits); the cycles after it
//! keep the loop running, with every torque finite and within its
//! actuator's limit (the loop's own and each published command), the
//! simulated robot's state finite and, except for robot states (the damping
//! hold is the right answer to an absurd measured state), no cycle failed.
//!
//! A controller lives for [`EPISODE_CASES`] cases (or until a failure),
//! starting with each of the robot's behaviours in turn; a failure records
//! the inputs that controller accepted before it.
//!
//! Not a coverage-guided fuzzer: no instrumentation, so it finds what its
//! mutators reach from the seeds.
#![warn(missing_docs)]

mod bytes;
mod check;
mod controller;
mod json;
mod rng;
mod robot;
mod targets;
mod xml;

use std::cell::{Cell, RefCell};
use std::collections::HashSet;
use std::fmt;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Once;

use thiserror::Error;

pub use robot::Robot;
pub use targets::EPISODE_CASES;

use rng::Rng;
use targets::Engine;

/// A decoder under fuzzing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Target {
    /// `strata/<robot>/primitives/<p>/goal`.
    Goal,
    /// `strata/<robot>/primitives/<p>/gains`.
    Gains,
    /// `strata/<robot>/obstacles`.
    Obstacles,
    /// A behaviour query's payload.
    Behaviour,
    /// `strata/<robot>/state`.
    RobotState,
    /// `strata/<robot>/command`, as the simulator reads it.
    Command,
    /// A robot folder's `collision.json`.
    CollisionJson,
    /// A robot folder's URDF.
    Urdf,
}

impl Target {
    /// Every target, in the order `all` runs them.
    pub const ALL: [Target; 8] = [
        Target::Goal,
        Target::Gains,
        Target::Obstacles,
        Target::Behaviour,
        Target::RobotState,
        Target::Command,
        Target::CollisionJson,
        Target::Urdf,
    ];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Target::Goal => "goal",
            Target::Gains => "gains",
            Target::Obstacles => "obstacles",
            Target::Behaviour => "behaviour",
            Target::RobotState => "robot_state",
            Target::Command => "command",
            Target::CollisionJson => "collision_json",
            Target::Urdf => "urdf",
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Target {
    type Err = FuzzError;
    fn from_str(s: &str) -> Result<Target, FuzzError> {
        Target::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| FuzzError::UnknownTarget(s.to_string()))
    }
}

/// What went wrong before fuzzing could start.
#[derive(Debug, Error)]
pub enum FuzzError {
    /// No target of that name.
    #[error(
        "unknown fuzz target '{0}' (goal, gains, obstacles, behaviour, robot_state, command, collision_json, urdf)"
    )]
    UnknownTarget(String),
    /// The robot folder could not be loaded.
    #[error("cannot load the robot: {0}")]
    Robot(String),
    /// The controller could not be built from a valid behaviour.
    #[error("cannot build the controller: {0}")]
    Controller(String),
}

/// How a case ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Accepted, and the oracle held.
    Accepted,
    /// Refused with a typed error and a message.
    Refused,
    /// The oracle failed: why.
    Failed(String),
}

/// One input: the bytes, and the primitive they are for (goals, gains).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Input {
    /// The primitive of a goal or gains input.
    pub primitive: Option<String>,
    /// The payload.
    pub bytes: Vec<u8>,
}

/// A failing case, with what it takes to replay it.
#[derive(Clone, Debug)]
pub struct Failure {
    /// The target.
    pub target: Target,
    /// The run's seed.
    pub seed: u64,
    /// The case number (from 0): `--seed S --cases N` with `N > case`
    /// replays it.
    pub case: u64,
    /// The behaviour the controller started with (controller targets).
    pub behaviour: Option<String>,
    /// The inputs that controller accepted before, in order.
    pub before: Vec<Input>,
    /// The failing input.
    pub input: Input,
    /// What the oracle saw.
    pub reason: String,
}

impl Failure {
    /// Writes the case under `dir` as `<target>-<case>/`: `input` (the
    /// payload), `primitive`, `behaviour`, `before-<k>` (each with its
    /// `before-<k>.primitive`) and `reason.txt`. Returns the folder.
    pub fn write(&self, dir: &Path) -> std::io::Result<PathBuf> {
        let folder = dir.join(format!("{}-{}", self.target, self.case));
        std::fs::create_dir_all(&folder)?;
        std::fs::write(folder.join("input"), &self.input.bytes)?;
        if let Some(p) = &self.input.primitive {
            std::fs::write(folder.join("primitive"), p)?;
        }
        if let Some(b) = &self.behaviour {
            std::fs::write(folder.join("behaviour"), b)?;
        }
        for (k, i) in self.before.iter().enumerate() {
            std::fs::write(folder.join(format!("before-{k:03}")), &i.bytes)?;
            if let Some(p) = &i.primitive {
                std::fs::write(folder.join(format!("before-{k:03}.primitive")), p)?;
            }
        }
        let reason = format!(
            "{}\ntarget {} seed {} case {}\n",
            self.reason, self.target, self.seed, self.case
        );
        std::fs::write(folder.join("reason.txt"), reason)?;
        Ok(folder)
    }
}

/// Failures kept per target with their inputs (one per distinct reason);
/// the rest are counted.
pub const KEPT_FAILURES: usize = 20;

/// The counts of a run so far.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// Cases run.
    pub cases: u64,
    /// Accepted (the oracle held).
    pub accepted: u64,
    /// Refused with a typed error.
    pub refused: u64,
    /// The oracle failed.
    pub failed: u64,
    /// The first failure of each distinct reason (numbers set aside), at
    /// most [`KEPT_FAILURES`].
    pub failures: Vec<Failure>,
}

/// Runs the cases of one target, one [`Fuzzer::step`] at a time.
pub struct Fuzzer<'r> {
    target: Target,
    seed: u64,
    engine: Engine<'r>,
    tally: Tally,
    reasons: HashSet<String>,
}

thread_local! {
    /// Set while a case runs on this thread: its panics are caught and
    /// recorded, not printed.
    static CATCHING: Cell<bool> = const { Cell::new(false) };
    /// Where the last caught panic happened, and its message.
    static CAUGHT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// A panic hook that records the panics of fuzz cases and passes every
/// other panic to the previous hook.
fn install_hook() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if CATCHING.get() {
                CAUGHT.with_borrow_mut(|c| *c = info.to_string());
            } else {
                previous(info);
            }
        }));
    });
}

/// What the message of a panic is, when caught.
fn panic_reason() -> String {
    let text = CAUGHT.with_borrow_mut(std::mem::take);
    format!("panic: {}", text.replace('\n', " "))
}

/// The reason with its numbers set aside: failures that differ only in a
/// value count once.
fn shape_of(reason: &str) -> String {
    reason
        .chars()
        .filter(|c| !(c.is_ascii_digit() || *c == '.' || *c == '-' || *c == 'e'))
        .collect()
}

impl<'r> Fuzzer<'r> {
    /// A fuzzer of `target` on `robot`, seeded `seed`.
    pub fn new(robot: &'r Robot, target: Target, seed: u64) -> Fuzzer<'r> {
        install_hook();
        Fuzzer {
            target,
            seed,
            engine: Engine::new(robot, target),
            tally: Tally::default(),
            reasons: HashSet::new(),
        }
    }

    /// Runs the next case and returns how it ended.
    pub fn step(&mut self) -> Outcome {
        let case = self.tally.cases;
        let mut rng = Rng::for_case(self.seed, case);
        CATCHING.set(true);
        let result = panic::catch_unwind(AssertUnwindSafe(|| self.engine.case(&mut rng)));
        CATCHING.set(false);
        let outcome = result.unwrap_or_else(|_| Outcome::Failed(panic_reason()));
        self.tally.cases += 1;
        match &outcome {
            Outcome::Accepted => self.tally.accepted += 1,
            Outcome::Refused => self.tally.refused += 1,
            Outcome::Failed(reason) => {
                self.tally.failed += 1;
                if self.tally.failures.len() < KEPT_FAILURES
                    && self.reasons.insert(shape_of(reason))
                {
                    let context = self.engine.context();
                    self.tally.failures.push(Failure {
                        target: self.target,
                        seed: self.seed,
                        case,
                        behaviour: context.behaviour,
                        before: context.before,
                        input: self.engine.input().clone(),
                        reason: reason.clone(),
                    });
                }
                self.engine.reset();
            }
        }
        outcome
    }

    /// The counts so far.
    pub fn tally(&self) -> &Tally {
        &self.tally
    }

    /// The target.
    pub fn target(&self) -> Target {
        self.target
    }

    /// The input of the last case run.
    pub fn last_input(&self) -> &Input {
        self.engine.input()
    }
}

/// Feeds `inputs` in order to `target` on `robot`: for the controller
/// targets, a new controller starting with the robot's behaviour
/// `behaviour` (the file name without `.json`); the outcome of each. A
/// panic is caught and ends the replay as a failure. What a regression
/// test of a fuzz finding calls.
pub fn replay(
    robot: &Robot,
    target: Target,
    behaviour: &str,
    inputs: &[Input],
) -> Result<Vec<Outcome>, FuzzError> {
    install_hook();
    let mut engine = Engine::new(robot, target);
    CATCHING.set(true);
    let result = panic::catch_unwind(AssertUnwindSafe(|| engine.replay(behaviour, inputs)));
    CATCHING.set(false);
    match result {
        Ok(outcomes) => outcomes.map_err(FuzzError::Controller),
        Err(_) => Ok(vec![Outcome::Failed(panic_reason())]),
    }
}
