//! How a scenario is run: where the robots are, where the outputs go, the
//! seed, the length, the per-sample hook, and whether the base is estimated.

use std::cell::RefCell;
use std::fmt;
use std::path::PathBuf;
use std::rc::Rc;

use crate::record::Recorder;
use crate::tap::CycleTap;

/// A recorder shared with the caller, who reads it back after the run.
pub type SharedRecorder = Rc<RefCell<dyn Recorder>>;

/// A cycle tap shared with the caller.
pub type SharedTap = Rc<RefCell<dyn CycleTap>>;

/// How long a scenario runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Length {
    /// The scenario as specified (a few simulated seconds per phase).
    #[default]
    Full,
    /// The same script with shorter phases, for debug-build tests; the
    /// acceptance is the same.
    Short,
}

/// Options of [`crate::run`].
#[derive(Clone)]
pub struct ScenarioOptions {
    /// The folder of robot folders (holding `<robot>/<robot>.urdf`,
    /// `<robot>/collision.json` and `<robot>/behaviours/*.json`).
    pub robots_dir: PathBuf,
    /// The robot's folder name in `robots_dir` (default [`crate::ROBOT`]).
    pub robot: String,
    /// Where `<scenario>.json` and `<scenario>.png` are written; `None`
    /// writes nothing.
    pub output_dir: Option<PathBuf>,
    /// Seed of the simulator's noise and of any randomised part of a script.
    pub seed: u64,
    /// Full or short.
    pub length: Length,
    /// A TrueType font for the plot's text; `None` tries the usual system
    /// fonts. Without a font the plot is drawn without text.
    pub font: Option<PathBuf>,
    /// Receives every control cycle's [`crate::Sample`].
    pub recorder: Option<SharedRecorder>,
    /// Receives the controller's inputs, states and outputs of every cycle.
    pub tap: Option<SharedTap>,
    /// The controller balances on a base estimated from hardware-like
    /// sensors (`strata scenario --estimate-base`), not on the simulator's
    /// truth; the summary adds the estimate's errors and their checks.
    pub estimate_base: bool,
    /// How long `stand` stands before its push (s); `None`: the length's
    /// (10 s, or 3 s short).
    pub stand_duration: Option<f64>,
}

impl ScenarioOptions {
    /// Options for robot [`crate::ROBOT`] of `robots_dir`, writing nothing,
    /// seed 0, full length, the base from the simulator.
    pub fn new(robots_dir: impl Into<PathBuf>) -> Self {
        ScenarioOptions {
            robots_dir: robots_dir.into(),
            robot: crate::ROBOT.to_string(),
            output_dir: None,
            seed: 0,
            length: Length::Full,
            font: None,
            recorder: None,
            tap: None,
            estimate_base: false,
            stand_duration: None,
        }
    }
}

impl fmt::Debug for ScenarioOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ScenarioOptions")
            .field("robots_dir", &self.robots_dir)
            .field("robot", &self.robot)
            .field("output_dir", &self.output_dir)
            .field("seed", &self.seed)
            .field("length", &self.length)
            .field("font", &self.font)
            .field("recorder", &self.recorder.is_some())
            .field("tap", &self.tap.is_some())
            .field("estimate_base", &self.estimate_base)
            .field("stand_duration", &self.stand_duration)
            .finish()
    }
}
