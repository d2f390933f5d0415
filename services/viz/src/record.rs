//! A `strata_scenario::Recorder` that records a scenario to Rerun
//! (`strata scenario NAME --rerun-save FILE`).

use std::path::Path;

use strata_control::Shape;
use strata_model::PackagePath;
use strata_scenario::{Recorder, Sample};

use crate::Sink;
use crate::body::RobotBody;
use crate::ellipsoid::leading_block;
use crate::error::VizError;
use crate::scene::{MeshCounts, Scene};

/// Period (simulated s) of the robot, tasks and support forces in the recording.
pub const POSE_PERIOD: f64 = 1.0 / 30.0;
/// Period of the time series (margins, activations, distances, errors).
pub const SERIES_PERIOD: f64 = 0.01;
/// Period of the effective-inertia ellipsoids.
pub const MASS_PERIOD: f64 = 0.1;
/// Period of the overlaid ellipsoid sequence (paper Fig. 5), as the
/// `effective_inertia` scenario reports its samples.
pub const SEQUENCE_PERIOD: f64 = 0.25;

/// Passes a stream of stamps once per `period`, on a fixed phase (the
/// stamps `t0 + k period`, within a nanosecond) so that rounding in the
/// stamps does not skip a beat; after a gap longer than a period the phase
/// restarts, and a stamp that goes back (a new run) starts again.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Every {
    period: f64,
    next: f64,
    last: f64,
}

impl Every {
    const TOLERANCE: f64 = 1e-9;

    pub(crate) fn new(period: f64) -> Every {
        Every {
            period,
            next: f64::NEG_INFINITY,
            last: f64::NEG_INFINITY,
        }
    }

    /// Whether `stamp` is due.
    pub(crate) fn due(&mut self, stamp: f64) -> bool {
        if stamp < self.last {
            self.next = f64::NEG_INFINITY;
        }
        self.last = stamp;
        if stamp < self.next - Self::TOLERANCE {
            return false;
        }
        self.next = if stamp - self.next > self.period {
            stamp + self.period
        } else {
            self.next + self.period
        };
        true
    }
}

/// What a [`RerunRecorder`] has logged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RecordCounts {
    /// Samples received.
    pub samples: u64,
    /// Robot poses logged.
    pub poses: u64,
    /// Samples whose time series were logged.
    pub series: u64,
    /// Effective-inertia ellipsoid pairs (`Lambda`, `Lambda*`) logged.
    pub ellipsoids: u64,
    /// Pairs of the overlaid sequence logged.
    pub sequence: u64,
    /// The URDF visual meshes logged (once, static) and skipped.
    pub meshes: MeshCounts,
}

/// Records the [`Sample`]s of a scenario run: the robot (posed from `q`),
/// each task's goal and point, obstacles and clearance, planned and
/// measured support forces at the soles, the effective-inertia ellipsoids
/// `Lambda` and `Lambda*` of every operational task (the
/// `effective_inertia` scenario's sequence, also overlaid every
/// [`SEQUENCE_PERIOD`]), and the margins, activations,
/// distances and errors as time series, on the simulated time. Decimated to
/// [`POSE_PERIOD`], [`SERIES_PERIOD`] and [`MASS_PERIOD`] so that the
/// scenario's loop stays fast.
///
/// ```no_run
/// # fn run() -> Result<(), Box<dyn std::error::Error>> {
/// use std::{cell::RefCell, path::Path, rc::Rc};
/// use strata_viz::{RerunRecorder, Sink};
/// let recorder = Rc::new(RefCell::new(RerunRecorder::new(
///     "jvrc1",
///     Path::new("robots/jvrc1"),
///     &strata_model::PackagePath::from_env([]),
///     &Sink::Save("reach.rrd".into()),
/// )?));
/// let mut options = strata_scenario::ScenarioOptions::new("robots");
/// options.recorder = Some(recorder.clone());
/// strata_scenario::run("reach", &options)?;
/// recorder.borrow().flush()?;
/// # Ok(()) }
/// ```
pub struct RerunRecorder {
    scene: Scene,
    counts: RecordCounts,
    pose: Every,
    series: Every,
    mass: Every,
    sequence: Every,
    snapshots: usize,
    obstacles: Option<Vec<Shape>>,
    refused_q: bool,
}

impl RerunRecorder {
    /// A recorder of robot `robot` (`<robot_dir>/<robot>.urdf`, its meshes
    /// found through `packages`) into `sink`.
    pub fn new(
        robot: &str,
        robot_dir: &Path,
        packages: &PackagePath,
        sink: &Sink,
    ) -> Result<RerunRecorder, VizError> {
        let body = RobotBody::load(robot, robot_dir, packages)?;
        let rec = sink.open(robot)?;
        let scene = Scene::new(rec, body);
        let counts = RecordCounts {
            meshes: scene.meshes(),
            ..RecordCounts::default()
        };
        Ok(RerunRecorder {
            scene,
            counts,
            pose: Every::new(POSE_PERIOD),
            series: Every::new(SERIES_PERIOD),
            mass: Every::new(MASS_PERIOD),
            sequence: Every::new(SEQUENCE_PERIOD),
            snapshots: 0,
            obstacles: None,
            refused_q: false,
        })
    }

    /// What has been logged so far.
    pub fn counts(&self) -> RecordCounts {
        self.counts
    }

    /// Writes out everything recorded so far (also done on drop).
    pub fn flush(&self) -> Result<(), VizError> {
        self.scene.flush()
    }

    fn pose(&mut self, s: &Sample) {
        if let Err(e) = self.scene.robot(s.time, &s.q) {
            if !self.refused_q {
                tracing::warn!("scenario sample not drawn: {e}");
                self.refused_q = true;
            }
            return;
        }
        self.counts.poses += 1;
        for t in &s.tasks {
            self.scene.task_position(s.time, &t.name, &t.position);
            self.scene
                .task_goal(s.time, &t.name, &t.goal, Some(&t.position));
        }
        for f in &s.supports {
            let Some(point) = self.scene.body().sole_center(&f.name) else {
                continue;
            };
            let planned = [f.planned[0], f.planned[1], f.planned[2]];
            self.scene
                .support(s.time, &f.name, &point.0, &planned, Some(&f.measured_force));
        }
    }

    fn series(&mut self, s: &Sample) {
        self.counts.series += 1;
        let flag = |on: bool| f64::from(u8::from(on));
        for t in &s.tasks {
            let values = [
                ("margin", t.margin),
                ("feasible", flag(t.feasible)),
                ("error", t.error),
            ];
            self.scene.primitive_series(s.time, &t.name, &values);
        }
        for c in &s.constraints {
            let values = [
                ("margin", c.margin),
                ("active", flag(c.active)),
                ("active_rows", c.rows as f64),
                ("distance", c.distance),
            ];
            self.scene.primitive_series(s.time, &c.name, &values);
        }
    }

    fn masses(&mut self, s: &Sample, snapshot: bool) {
        for m in &s.effective_masses {
            let (Some(lambda), Some(lambda_star)) = (
                leading_block(m.rows, &m.lambda),
                leading_block(m.rows, &m.lambda_star),
            ) else {
                continue;
            };
            let Some(task) = s.tasks.iter().find(|t| t.name == m.name) else {
                continue;
            };
            self.scene
                .effective_mass(s.time, &m.name, &task.position, &lambda, &lambda_star);
            self.counts.ellipsoids += 1;
            if snapshot {
                self.counts.sequence += 1;
                self.scene.effective_mass_snapshot(
                    s.time,
                    &m.name,
                    self.snapshots,
                    &task.position,
                    &lambda,
                    &lambda_star,
                );
            }
        }
        if snapshot {
            self.snapshots += 1;
        }
    }
}

impl Recorder for RerunRecorder {
    fn record(&mut self, sample: &Sample) {
        self.counts.samples += 1;
        if self.obstacles.as_deref() != Some(&sample.obstacles[..]) {
            self.scene.obstacles(sample.time, &sample.obstacles);
            self.obstacles = Some(sample.obstacles.clone());
        }
        if self.pose.due(sample.time) {
            self.pose(sample);
        }
        if self.series.due(sample.time) {
            self.series(sample);
        }
        let snapshot = self.sequence.due(sample.time);
        if self.mass.due(sample.time) || snapshot {
            self.masses(sample, snapshot);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_model::spatial::Vec3;
    use strata_scenario::{ConstraintSample, EffectiveMassSample, SupportSample, TaskSample};

    #[test]
    fn every_passes_once_per_period_and_restarts_when_time_goes_back() {
        let mut e = Every::new(0.1);
        let passed: Vec<bool> = [0.0, 0.05, 0.1, 0.15, 0.21, 0.0, 0.01]
            .iter()
            .map(|t| e.due(*t))
            .collect();
        assert_eq!(passed, [true, false, true, false, true, true, false]);
    }

    fn robot_dir() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1")
    }

    fn samples(body: &RobotBody, n: usize) -> Vec<Sample> {
        let q = body.model().neutral();
        let lambda = vec![2.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0];
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.001;
                Sample {
                    time: t,
                    q: q.clone(),
                    tasks: vec![TaskSample {
                        name: "right_hand".into(),
                        goal: [0.4, -0.2, 1.0],
                        position: [0.3, -0.2, 0.9 + t],
                        error: 0.1,
                        feasible: true,
                        margin: 0.5,
                    }],
                    constraints: vec![ConstraintSample {
                        name: "obstacles".into(),
                        active: i % 2 == 0,
                        distance: 0.2,
                        rows: 1,
                        margin: 0.9,
                    }],
                    obstacles: vec![Shape::Sphere {
                        center: Vec3::new(0.5, 0.0, 1.0),
                        radius: 0.1,
                    }],
                    supports: vec![SupportSample {
                        name: "left_foot".into(),
                        planned: [0.0, 0.0, 300.0, 0.0, 0.0, 0.0],
                        measured_force: [0.0, 0.0, 290.0],
                    }],
                    effective_masses: vec![EffectiveMassSample {
                        name: "right_hand".into(),
                        rows: 3,
                        lambda: lambda.clone(),
                        lambda_star: lambda.iter().map(|x| 2.0 * x).collect(),
                    }],
                }
            })
            .collect()
    }

    /// JVRC-1's body and a recorder of it into `path`.
    fn jvrc1_recorder(path: &std::path::Path) -> (RobotBody, RerunRecorder) {
        let body = RobotBody::load("jvrc1", &robot_dir(), &PackagePath::new()).unwrap();
        let sink = Sink::Save(path.to_path_buf());
        let rec = RerunRecorder::new("jvrc1", &robot_dir(), &PackagePath::new(), &sink).unwrap();
        (body, rec)
    }

    #[test]
    fn a_few_samples_record_to_a_non_empty_rrd_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scenario.rrd");
        let (body, rec) = jvrc1_recorder(&path);
        {
            let mut rec = rec;
            for s in samples(&body, 250) {
                rec.record(&s);
            }
            rec.flush().unwrap();
            // 0.25 s of samples: poses at 30 Hz, series at 100 Hz, ellipsoids at 10 Hz.
            let c = rec.counts();
            assert_eq!(c.samples, 250);
            assert_eq!(c.poses, 8);
            assert_eq!(c.series, 25);
            assert_eq!(c.ellipsoids, 3);
            assert_eq!(c.sequence, 1);
        }
        let len = std::fs::metadata(&path).unwrap().len();
        assert!(len > 0, "{} is empty", path.display());
    }

    #[test]
    fn a_sample_of_the_wrong_size_is_skipped_without_panicking() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.rrd");
        let (body, mut rec) = jvrc1_recorder(&path);
        let mut s = samples(&body, 1).remove(0);
        s.q.truncate(3);
        s.effective_masses[0].rows = 5;
        rec.record(&s);
        rec.flush().unwrap();
        assert_eq!(rec.counts().poses, 0);
        assert_eq!(rec.counts().ellipsoids, 0);
        assert!(path.exists());
    }

    #[test]
    fn a_recording_into_a_missing_folder_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/folder/x.rrd");
        let err = RerunRecorder::new(
            "jvrc1",
            &robot_dir(),
            &PackagePath::new(),
            &Sink::Save(path),
        );
        assert!(matches!(err, Err(VizError::Recording(_))));
    }
}
