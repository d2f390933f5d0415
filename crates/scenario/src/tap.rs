//! The controller's side of a run, for whoever records it
//! (`strata scenario --record`): the behaviour it was built from, and at
//! every control cycle the inputs it took since the last one (in their wire
//! form, the form the rig applied), the robot state it ran on and the
//! controller after the cycle.

use std::path::Path;

use strata_control::Controller;
use strata_schemas::{BehaviourSpec, GoalMsg, ShapeMsg};

/// An input the scenario gave its controller, as on the wire: the rig
/// applies exactly this (converted as the service converts it), so a
/// replay that converts it again applies the same.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioInput {
    /// A goal of a primitive (`primitives/<p>/goal`).
    Goal {
        /// The primitive.
        primitive: String,
        /// Its goal.
        goal: GoalMsg,
    },
    /// The world obstacles (`obstacles`), with their velocities.
    Obstacles(Vec<ShapeMsg>),
}

/// How a run starts.
#[derive(Clone, Copy, Debug)]
pub struct TapStart<'a> {
    /// The scenario.
    pub scenario: &'a str,
    /// The robot's folder.
    pub robot_dir: &'a Path,
    /// The behaviour the controller was built from.
    pub behaviour: &'a BehaviourSpec,
    /// The control period (s).
    pub dt: f64,
}

/// One control cycle as the controller saw it.
#[derive(Clone, Copy, Debug)]
pub struct TapCycle<'a> {
    /// The cycle, from 0.
    pub cycle: u64,
    /// Simulated time of the state (s).
    pub stamp: f64,
    /// The configuration the cycle ran on.
    pub q: &'a [f64],
    /// The velocity it ran on.
    pub v: &'a [f64],
    /// The inputs applied since the previous cycle, in order.
    pub inputs: &'a [ScenarioInput],
    /// The controller after the cycle.
    pub controller: &'a Controller,
    /// The torques it computed.
    pub torque: &'a [f64],
}

/// Receives a run's start and every cycle, synchronously from the loop.
pub trait CycleTap {
    /// Before the first cycle; an error stops the run before it starts.
    fn start(&mut self, start: &TapStart<'_>) -> Result<(), String>;
    /// After each cycle.
    fn cycle(&mut self, cycle: &TapCycle<'_>);
}
