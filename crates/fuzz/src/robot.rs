//! The robot fuzzed (JVRC-1 by default), loaded once: its model and
//! collision model, the text of its URDF and `collision.json`, its
//! behaviours; the seeds of every target come from here.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::Value;
use strata_model::{LoadedRobot, Model};
use strata_schemas::BehaviourSpec;
use strata_schemas::keys::Id;

use crate::FuzzError;
use crate::json::Vocabulary;

/// A robot folder, loaded.
pub struct Robot {
    pub(crate) id: Id,
    pub(crate) dir: PathBuf,
    pub(crate) model: Arc<Model>,
    pub(crate) urdf: String,
    pub(crate) collision_json: String,
    /// `behaviours/*.json` by file name, parsed.
    pub(crate) behaviours: Vec<(String, Value)>,
    /// The `stand` behaviour (or the first), for the collision target.
    pub(crate) stand: BehaviourSpec,
    pub(crate) vocabulary: Vocabulary,
}

impl Robot {
    /// Loads the robot folder `dir` (`<name>.urdf`, `collision.json`,
    /// `behaviours/*.json`; the id is the folder's name).
    pub fn load(dir: &Path) -> Result<Robot, FuzzError> {
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let id = Id::new(name).map_err(|e| FuzzError::Robot(format!("{}: {e}", dir.display())))?;
        let LoadedRobot {
            model,
            collision,
            urdf,
        } = LoadedRobot::load(dir, id.as_str()).map_err(|e| FuzzError::Robot(e.to_string()))?;
        let read = |path: &Path| {
            std::fs::read_to_string(path)
                .map_err(|e| FuzzError::Robot(format!("{}: {e}", path.display())))
        };
        let urdf_text = read(&urdf)?;
        let collision_json = read(&dir.join("collision.json"))?;
        let mut behaviours = Vec::new();
        let folder = dir.join("behaviours");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
            .map_err(|e| FuzzError::Robot(format!("{}: {e}", folder.display())))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        for path in files {
            let value: Value = serde_json::from_str(&read(&path)?)
                .map_err(|e| FuzzError::Robot(format!("{}: {e}", path.display())))?;
            let stem = path.file_stem().unwrap_or_default().to_string_lossy();
            behaviours.push((stem.to_string(), value));
        }
        if behaviours.is_empty() {
            return Err(FuzzError::Robot(format!(
                "{}: no behaviour to start the controller with",
                folder.display()
            )));
        }
        let (_, stand) = behaviours
            .iter()
            .find(|(n, _)| n == "stand")
            .unwrap_or(&behaviours[0]);
        let stand = serde_json::from_value(stand.clone())
            .map_err(|e| FuzzError::Robot(format!("{}: {e}", folder.display())))?;
        let names = model
            .frames
            .iter()
            .map(|f| f.name.clone())
            .chain(model.dof_names.iter().cloned())
            .chain(collision.capsules.iter().map(|c| c.name.clone()))
            .chain(collision.soles.iter().map(|s| s.name.clone()));
        let vocabulary = Vocabulary::new(names);
        Ok(Robot {
            id,
            dir: dir.to_path_buf(),
            model: Arc::new(model),
            urdf: urdf_text,
            collision_json,
            behaviours,
            stand,
            vocabulary,
        })
    }

    /// The effort limit of each actuated joint, in DoF order after the base.
    pub(crate) fn effort(&self) -> Vec<f64> {
        let first = self.model.nv - self.model.n_actuated();
        self.model.dof_limits()[first..]
            .iter()
            .map(|l| l.effort)
            .collect()
    }
}
