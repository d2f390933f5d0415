//! What the supervisor knows about each robot: its model and behaviour
//! library (from `robots/<robot>/`), whether its controller is alive, the
//! active behaviour, and per primitive the latest state, the goals seen and
//! the gains sent.
//!
//! Locks are short and synchronous (`std::sync`), taken by small methods
//! that never await; a poisoned lock is taken over (the data are plain
//! values, valid after any panic).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, RwLock};

use strata_behaviours::{library_dir, library_files, read_behaviour};
use strata_control::Gains;
use strata_schemas::{BehaviourSpec, GoalMsg, PrimitiveStateMsg, TelemetryMsg};

use crate::error::SupervisorError;
use crate::reaction::ReactionStats;
use crate::validate::RobotModel;

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One primitive as the supervisor sees it.
#[derive(Clone, Debug)]
pub(crate) struct PrimitiveTrack {
    /// Its latest state publication.
    pub state: Option<PrimitiveStateMsg>,
    /// Feasible, as of the latest state or feasibility event.
    pub feasible: bool,
    /// The goal in force: every goal seen since the activation, merged
    /// (absent fields keep their value); `None` before the first.
    pub goal: Option<GoalMsg>,
    /// The last goal under which the primitive was feasible (the `retreat` target).
    pub feasible_goal: Option<GoalMsg>,
    /// The goals sent since the activation (on the primitive's `goal` key
    /// or by a policy), merged; unlike [`PrimitiveTrack::goal`], not the
    /// goals read from the controller's listing when its behaviour is
    /// adopted, where a goal held from the robot's state reads as the
    /// kind's default.
    pub sent: Option<GoalMsg>,
    /// Its gains as far as the supervisor has set them.
    pub gains: Option<Gains>,
}

impl Default for PrimitiveTrack {
    fn default() -> Self {
        PrimitiveTrack {
            state: None,
            feasible: true,
            goal: None,
            feasible_goal: None,
            sent: None,
            gains: None,
        }
    }
}

impl PrimitiveTrack {
    /// A goal arrived. The goal it replaces was in force while the
    /// primitive was feasible, so it becomes the retreat target.
    pub fn goal_seen(&mut self, goal: &GoalMsg) {
        self.goal_adopted(goal);
        self.sent = Some(merge(self.sent.take().unwrap_or_default(), goal));
    }

    /// A goal in force read from the controller's listing: for the
    /// policies, as [`PrimitiveTrack::goal_seen`], but not a goal sent.
    pub fn goal_adopted(&mut self, goal: &GoalMsg) {
        if self.feasible && self.goal.is_some() {
            self.feasible_goal = self.goal.clone();
        }
        let merged = merge(self.goal.take().unwrap_or_default(), goal);
        self.goal = Some(merged);
    }

    /// The feasibility flag flipped (or a state reported it).
    pub fn feasibility(&mut self, feasible: bool) {
        if feasible && !self.feasible && self.goal.is_some() {
            self.feasible_goal = self.goal.clone();
        }
        self.feasible = feasible;
    }
}

/// `base` with the fields that `update` sets replaced.
pub(crate) fn merge(mut base: GoalMsg, update: &GoalMsg) -> GoalMsg {
    macro_rules! take {
        ($($f:ident),*) => { $( if update.$f.is_some() { base.$f = update.$f.clone(); } )* };
    }
    take!(
        position,
        orientation,
        velocity,
        acceleration,
        force,
        measured_force,
        posture
    );
    base.continuous = false;
    base
}

/// The live part of a robot.
#[derive(Clone, Debug, Default)]
pub(crate) struct Live {
    /// Its controller's liveliness token is present.
    pub alive: bool,
    /// The active behaviour (set by an activation or adopted from the controller).
    pub active: Option<BehaviourSpec>,
    /// Primitives by name.
    pub primitives: BTreeMap<String, PrimitiveTrack>,
    /// The latest controller time seen (s).
    pub stamp: f64,
    /// The latest loop telemetry of its controller.
    pub telemetry: Option<TelemetryMsg>,
}

/// A robot.
#[derive(Debug)]
pub(crate) struct Robot {
    /// Its id.
    pub id: String,
    /// Its model; `None` for a robot discovered on the network that has no
    /// folder in `robots/`.
    pub model: Option<RobotModel>,
    library: RwLock<BTreeMap<String, BehaviourSpec>>,
    live: Mutex<Live>,
    activating: AtomicBool,
    reaction: Mutex<ReactionStats>,
}

/// Marks an activation in flight; dropping it ends it.
pub(crate) struct Activating<'a>(&'a AtomicBool);

impl Drop for Activating<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::Release);
    }
}

impl Robot {
    fn new(id: String, model: Option<RobotModel>) -> Self {
        Robot {
            id,
            model,
            library: RwLock::new(BTreeMap::new()),
            live: Mutex::new(Live::default()),
            activating: AtomicBool::new(false),
            reaction: Mutex::new(ReactionStats::default()),
        }
    }

    /// Runs `f` on the live state.
    pub fn with_live<R>(&self, f: impl FnOnce(&mut Live) -> R) -> R {
        f(&mut lock(&self.live))
    }

    /// The library, sorted by name.
    pub fn behaviours(&self) -> Vec<BehaviourSpec> {
        let lib = self.library.read().unwrap_or_else(PoisonError::into_inner);
        lib.values().cloned().collect()
    }

    /// A behaviour of the library.
    pub fn behaviour(&self, name: &str) -> Option<BehaviourSpec> {
        let lib = self.library.read().unwrap_or_else(PoisonError::into_inner);
        lib.get(name).cloned()
    }

    /// Whether the library has `name`.
    pub fn has_behaviour(&self, name: &str) -> bool {
        let lib = self.library.read().unwrap_or_else(PoisonError::into_inner);
        lib.contains_key(name)
    }

    /// Adds a behaviour unless its name is taken; `false` when it is.
    pub fn add_behaviour(&self, spec: BehaviourSpec) -> bool {
        self.add_saved_behaviour(spec, |_| Ok(())).unwrap_or(false)
    }

    /// Adds a behaviour unless its name is taken (`Ok(false)`), after
    /// `save` kept it (its error adds nothing): no two requests can both
    /// save one name.
    pub fn add_saved_behaviour(
        &self,
        spec: BehaviourSpec,
        save: impl FnOnce(&BehaviourSpec) -> std::io::Result<()>,
    ) -> std::io::Result<bool> {
        let mut lib = self.library.write().unwrap_or_else(PoisonError::into_inner);
        if lib.contains_key(&spec.name) {
            return Ok(false);
        }
        save(&spec)?;
        lib.insert(spec.name.clone(), spec);
        Ok(true)
    }

    /// Starts an activation; `None` while another one is in flight.
    pub fn begin_activation(&self) -> Option<Activating<'_>> {
        self.activating
            .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
            .ok()
            .map(|_| Activating(&self.activating))
    }

    /// Records a policy reaction time.
    pub fn record_reaction(&self, seconds: f64) {
        lock(&self.reaction).record(seconds);
    }

    /// The policy reaction times so far.
    pub fn reactions(&self) -> ReactionStats {
        lock(&self.reaction).clone()
    }

    /// `spec` accepted by the controller: it is active, and the goals seen
    /// under the previous behaviour no longer apply.
    pub fn set_active(&self, spec: BehaviourSpec) {
        let mut live = lock(&self.live);
        for track in live.primitives.values_mut() {
            track.goal = None;
            track.feasible_goal = None;
            track.sent = None;
            track.gains = None;
            track.feasible = true;
        }
        live.active = Some(spec);
    }
}

/// Every robot: those of the robots folder, and those discovered on the
/// network (without a model).
#[derive(Debug, Default)]
pub(crate) struct Robots {
    map: RwLock<BTreeMap<String, Arc<Robot>>>,
}

impl Robots {
    /// Loads every `<dir>/<robot>/<robot>.urdf` and its
    /// `behaviours/*.json`, then the behaviours kept in
    /// `<state_dir>/behaviours/<robot>/` ([`saved_behaviours_dir`]). A robot
    /// whose model or collision file does not load, behaviours that do not
    /// validate, and a second file declaring a name already declared (see
    /// [`load_library`]) are skipped with a warning naming them. A missing
    /// folder gives no robots.
    pub fn load(dir: &Path, state_dir: Option<&Path>) -> Result<Robots, SupervisorError> {
        let robots = Robots::default();
        if !dir.is_dir() {
            tracing::warn!(dir = %dir.display(), "no robots folder: no robot models");
            return Ok(robots);
        }
        let entries = std::fs::read_dir(dir).map_err(|e| SupervisorError::RobotsDir {
            path: dir.display().to_string(),
            message: e.to_string(),
        })?;
        let mut names: Vec<String> = entries
            .filter_map(Result::ok)
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| strata_schemas::keys::Id::new(n).is_ok())
            .collect();
        names.sort();
        for name in names {
            let urdf = strata_model::robot::urdf_path(&dir.join(&name), &name);
            if !urdf.is_file() {
                continue;
            }
            let model = match RobotModel::load(&urdf) {
                Ok(model) => model,
                Err(e) => {
                    tracing::warn!(robot = %name, error = %e, "robot folder skipped");
                    continue;
                }
            };
            let robot = Robot::new(name.clone(), Some(model));
            let mut folders = vec![library_dir(&dir.join(&name))];
            folders.extend(state_dir.map(|state| saved_behaviours_dir(state, &name)));
            for skipped in load_library(&robot, &folders) {
                tracing::warn!(file = %skipped.file, reason = %skipped.reason, "behaviour skipped");
            }
            robots.insert(robot);
        }
        Ok(robots)
    }

    fn insert(&self, robot: Robot) -> Arc<Robot> {
        let mut map = self.map.write().unwrap_or_else(PoisonError::into_inner);
        map.entry(robot.id.clone())
            .or_insert_with(|| Arc::new(robot))
            .clone()
    }

    /// A robot by id.
    pub fn get(&self, id: &str) -> Option<Arc<Robot>> {
        let map = self.map.read().unwrap_or_else(PoisonError::into_inner);
        map.get(id).cloned()
    }

    /// A robot by id, added (without a model) when it is new.
    pub fn get_or_discover(&self, id: &str) -> Arc<Robot> {
        match self.get(id) {
            Some(r) => r,
            None => self.insert(Robot::new(id.to_string(), None)),
        }
    }

    /// Every robot, by id.
    pub fn all(&self) -> Vec<Arc<Robot>> {
        let map = self.map.read().unwrap_or_else(PoisonError::into_inner);
        map.values().cloned().collect()
    }
}

/// `<state_dir>/behaviours/<robot>`: where the behaviours added over HTTP
/// to `robot` are kept.
pub(crate) fn saved_behaviours_dir(state_dir: &Path, robot: &str) -> std::path::PathBuf {
    state_dir.join("behaviours").join(robot)
}

/// Writes `spec` as `<dir>/<name>.json` all at once: a temporary file
/// beside it, synced, renamed into place, and the folder synced, so that a
/// crash leaves the old state or the new one.
pub(crate) fn save_behaviour(dir: &Path, spec: &BehaviourSpec) -> std::io::Result<()> {
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let path = dir.join(format!("{}.json", spec.name));
    let temp = dir.join(format!(".{}.json.{}", spec.name, std::process::id()));
    let mut text = serde_json::to_vec_pretty(spec).map_err(std::io::Error::other)?;
    text.push(b'\n');
    let mut file = std::fs::File::create(&temp)?;
    file.write_all(&text)?;
    file.sync_all()?;
    drop(file);
    std::fs::rename(&temp, &path)?;
    std::fs::File::open(dir)?.sync_all()
}

/// A behaviour file left out of a library, and why.
#[derive(Debug)]
pub(crate) struct Skipped {
    /// The file.
    pub file: String,
    /// Why it was left out.
    pub reason: String,
}

/// Reads, validates and adds the behaviour files of `folders` (the robot's
/// library, then the state folder's), each sorted by file name; returns
/// the files left out. A name belongs to the first file that declares it:
/// a later file declaring it too is refused, naming both files, whether
/// or not either validates (so which one is loaded never depends on the
/// other's faults). Fallbacks may name behaviours of later files, so a file
/// whose only fault is an unknown fallback is retried until no more are
/// added.
fn load_library(robot: &Robot, folders: &[std::path::PathBuf]) -> Vec<Skipped> {
    let mut skipped = Vec::new();
    let Some(model) = &robot.model else {
        return skipped;
    };
    let mut declared: BTreeMap<String, String> = BTreeMap::new();
    let mut pending: Vec<(String, BehaviourSpec)> = Vec::new();
    for folder in folders {
        let files = match library_files(folder) {
            Ok(files) => files,
            Err(_) if !folder.exists() => continue,
            Err(e) => {
                let file = folder.display().to_string();
                skipped.push(Skipped {
                    file,
                    reason: e.to_string(),
                });
                continue;
            }
        };
        for path in files {
            let file = path.display().to_string();
            let spec = match read_behaviour(&path) {
                Ok(spec) => spec,
                Err(e) => {
                    skipped.push(Skipped {
                        file,
                        reason: e.to_string(),
                    });
                    continue;
                }
            };
            match declared.get(&spec.name) {
                Some(first) => skipped.push(Skipped {
                    reason: format!(
                        "the behaviour name '{}' is already declared by {first}",
                        spec.name
                    ),
                    file,
                }),
                None => {
                    declared.insert(spec.name.clone(), file.clone());
                    pending.push((file, spec));
                }
            }
        }
    }
    loop {
        let before = pending.len();
        let mut failed = Vec::new();
        for (file, spec) in pending {
            match model.check(&spec, |f| robot.has_behaviour(f)) {
                Ok(()) => {
                    robot.add_behaviour(spec);
                }
                Err(e) => failed.push((file, spec, e)),
            }
        }
        if failed.len() == before || failed.is_empty() {
            skipped.extend(failed.into_iter().map(|(file, _, e)| Skipped {
                file,
                reason: e.to_string(),
            }));
            return skipped;
        }
        pending = failed.into_iter().map(|(f, s, _)| (f, s)).collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64) -> GoalMsg {
        GoalMsg {
            position: Some([x, 0.0, 1.0]),
            ..GoalMsg::default()
        }
    }

    /// A robots folder holding a copy of the shipped planar3's URDF.
    fn planar3_robots() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/planar3");
        std::fs::create_dir_all(dir.path().join("planar3")).unwrap();
        std::fs::copy(
            shipped.join("planar3.urdf"),
            dir.path().join("planar3/planar3.urdf"),
        )
        .unwrap();
        dir
    }

    /// Behaviours that name each other as fallbacks (a -> b -> a) never
    /// enter the library: a fallback must name a behaviour already in it,
    /// so a cycle has no first member; one that names a loaded behaviour
    /// does enter it.
    #[test]
    fn a_fallback_cycle_is_refused_and_a_fallback_to_a_loaded_behaviour_is_kept() {
        let dir = planar3_robots();
        let robot_dir = dir.path().join("planar3");
        std::fs::create_dir_all(robot_dir.join("behaviours")).unwrap();
        let behaviour = |name: &str, fallback: Option<&str>| {
            let fallback = fallback.map_or(String::new(), |f| {
                format!(r#""policy":"switch","fallback":"{f}","#)
            });
            let text = format!(
                r#"{{"name":"{name}",{fallback}"levels":[{{"name":"postures","category":"posture","primitives":[{{"name":"posture","kind":{{"type":"joint_posture"}}}}]}}]}}"#
            );
            std::fs::write(robot_dir.join(format!("behaviours/{name}.json")), text).unwrap();
        };
        behaviour("a", Some("b"));
        behaviour("b", Some("a"));
        behaviour("c", Some("hold"));
        behaviour("hold", None);
        let robots = Robots::load(dir.path(), None).unwrap();
        let robot = robots.get("planar3").unwrap();
        assert!(!robot.has_behaviour("a") && !robot.has_behaviour("b"));
        assert!(robot.has_behaviour("hold") && robot.has_behaviour("c"));
    }

    /// Writes a one-posture behaviour named `name` as `<dir>/<file>.json`.
    fn write_posture_behaviour(dir: &Path, file: &str, name: &str, description: &str) {
        std::fs::create_dir_all(dir).unwrap();
        let text = format!(
            r#"{{"name":"{name}","description":"{description}","levels":[{{"name":"postures","category":"posture","primitives":[{{"name":"posture","kind":{{"type":"joint_posture"}}}}]}}]}}"#
        );
        std::fs::write(dir.join(format!("{file}.json")), text).unwrap();
    }

    /// Two files declaring one behaviour name, in the robot's library or
    /// in the state folder: the first (by folder, then file name) is kept,
    /// every later one is refused with a reason naming the first, never
    /// silently.
    #[test]
    fn a_second_file_declaring_a_taken_name_is_refused_naming_both_files() {
        let dir = planar3_robots();
        let state = tempfile::tempdir().unwrap();
        let library = library_dir(&dir.path().join("planar3"));
        let saved = saved_behaviours_dir(state.path(), "planar3");
        write_posture_behaviour(&library, "a", "hold", "first");
        write_posture_behaviour(&library, "b", "hold", "second");
        write_posture_behaviour(&saved, "hold", "hold", "saved");
        write_posture_behaviour(&saved, "other", "other", "saved");
        let urdf = dir.path().join("planar3/planar3.urdf");
        let robot = Robot::new("planar3".into(), Some(RobotModel::load(&urdf).unwrap()));
        let skipped = load_library(&robot, &[library.clone(), saved.clone()]);

        assert_eq!(robot.behaviour("hold").unwrap().description, "first");
        assert!(robot.has_behaviour("other"));
        let first = library.join("a.json").display().to_string();
        let refused: Vec<(String, String)> =
            skipped.into_iter().map(|s| (s.file, s.reason)).collect();
        assert_eq!(
            refused.iter().map(|r| r.0.clone()).collect::<Vec<_>>(),
            [
                library.join("b.json").display().to_string(),
                saved.join("hold.json").display().to_string()
            ]
        );
        for (file, reason) in &refused {
            assert!(reason.contains(&first), "{file}: {reason}");
            assert!(reason.contains("'hold'"), "{file}: {reason}");
        }
    }

    #[test]
    fn a_broken_robot_folder_is_skipped_and_the_others_load() {
        let dir = planar3_robots();
        std::fs::create_dir_all(dir.path().join("broken")).unwrap();
        std::fs::write(dir.path().join("broken/broken.urdf"), "<robot name=").unwrap();
        let robots = Robots::load(dir.path(), None).unwrap();
        assert!(robots.get("planar3").is_some_and(|r| r.model.is_some()));
        assert!(robots.get("broken").is_none());
    }

    #[test]
    fn the_goal_replaced_while_feasible_becomes_the_retreat_target() {
        let mut t = PrimitiveTrack::default();
        t.goal_seen(&at(0.3));
        assert_eq!(t.feasible_goal, None);
        t.goal_seen(&at(2.0));
        assert_eq!(t.feasible_goal, Some(at(0.3)));
        t.feasibility(false);
        t.goal_seen(&at(3.0));
        assert_eq!(t.feasible_goal, Some(at(0.3)));
        t.feasibility(true);
        assert_eq!(t.feasible_goal, Some(at(3.0)));
    }

    #[test]
    fn goals_merge_field_by_field() {
        let mut t = PrimitiveTrack::default();
        t.goal_seen(&at(0.3));
        t.goal_seen(&GoalMsg {
            orientation: Some([0.0, 0.0, 0.0, 1.0]),
            continuous: true,
            ..GoalMsg::default()
        });
        let g = t.goal.unwrap();
        assert_eq!(g.position, Some([0.3, 0.0, 1.0]));
        assert_eq!(g.orientation, Some([0.0, 0.0, 0.0, 1.0]));
        assert!(!g.continuous);
    }

    #[test]
    fn a_goal_read_from_the_listing_is_in_force_for_the_policies_but_not_counted_as_sent() {
        let mut t = PrimitiveTrack::default();
        t.goal_adopted(&at(0.0));
        assert_eq!(t.goal, Some(at(0.0)));
        assert_eq!(t.sent, None);
        t.goal_seen(&at(0.3));
        assert_eq!(t.goal, Some(at(0.3)));
        assert_eq!(t.sent, Some(at(0.3)));
        assert_eq!(t.feasible_goal, Some(at(0.0)));
    }
}
