//! What the view draws, on one Rerun recording: every call sets the
//! timeline [`TIMELINE`] to the controller's stamp, then logs.
//!
//! Rerun's time is per thread: a [`Scene`] is used from one thread only
//! (the view's logging thread, or the scenario's loop).
//!
//! | entity | what |
//! |---|---|
//! | `world/robot/<link>` | `world_from_link` (Transform3D) and the link frame's axes |
//! | `world/robot/<link>/visual/<k>` | the link's `k`-th `<visual>` when it is a drawable mesh ([`crate::mesh`]): Asset3D, with the visual's origin and scale as Transform3D (static) |
//! | `world/robot/<link>/{capsules,boxes}` | the link's collision geometry in its frame, unless its meshes replace it ([`crate::body`]) (static) |
//! | `world/robot/<link>/soles` | foot soles (static) |
//! | `world/tasks/<p>/{position,goal,error}` | a task's point, its goal and the segment between them |
//! | `world/tasks/<p>/{lambda,lambda_star}` | effective-inertia ellipsoids (see [`crate::ellipsoid`]) |
//! | `world/tasks/<p>/sequence/<k>/{lambda,lambda_star}` | scenario recordings: the overlaid sequence of Fig. 5, one pair every [`crate::SEQUENCE_PERIOD`] |
//! | `world/supports/<p>/{planned,measured}` | support forces as arrows at the contact point |
//! | `world/obstacles/{spheres,capsules,boxes}` | world obstacles |
//! | `world/clearance` | closest robot-obstacle segment of each obstacle, labelled with its distance |
//! | `world/estimate/base` | the controller's base estimate (`--estimate-base`): Transform3D and axes |
//! | `world/estimate/base/confidence` | a sphere of radius [`CONFIDENCE_SIGMAS`] `position_std` about it |
//! | `world/truth/base` | the in-process simulator's true base at the estimate's stamp: Transform3D, axes, a labelled point |
//! | `plots/...` | time series: margins, feasibility, activations, distances, errors, effective masses, loop times |
//! | `plots/estimate/...` | the estimate's `position_std_mm`, `linear_velocity_std_cm_s`, `tilt_residual_deg`, `contact/<sole>` (0 or 1) and, with the truth, `error/orientation_deg`, `error/height_mm`, `error/linear_velocity_cm_s` ([`crate::estimate::BaseError`]) |
//! | `events` | controller events as text |

use rerun::{
    Arrows3D, Asset3D, Boxes3D, Capsules3D, Ellipsoids3D, FillMode, LineStrips3D, Points3D,
    Quaternion, RecordingStream, Rgba32, Scalars, TextLog, Transform3D, TransformAxes3D,
    ViewCoordinates,
};
use strata_control::Shape;
use strata_model::spatial::Vec3;
use strata_schemas::{BaseEstimateMsg, BaseTruthMsg};

use crate::body::{CapsulePlacement, LinkGeometry, RobotBody, box_quaternion};
use crate::ellipsoid::Ellipsoid;
use crate::error::VizError;
use crate::estimate::BaseError;
use crate::mesh::SkipReason;

/// The timeline: the controller's stamp (robot time, s).
pub const TIMELINE: &str = "stamp";

/// Longest wait of [`Scene::flush`].
pub const FLUSH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// Metres of arrow per newton of support force (500 N draws 0.5 m).
pub const FORCE_SCALE: f64 = 0.001;

/// Radius of the base estimate's confidence sphere, in standard deviations
/// of each position coordinate (`position_std`).
pub const CONFIDENCE_SIGMAS: f64 = 3.0;

const LINK_AXES: f32 = 0.05;
/// Axes of the estimated and true bases: longer than a link's, to stand out.
const BASE_AXES: f32 = 0.25;
const ESTIMATE_COLOR: Rgba32 = Rgba32::from_unmultiplied_rgba(255, 120, 0, 90);
const TRUTH_COLOR: Rgba32 = Rgba32::from_rgb(0, 190, 90);
const ROBOT_COLOR: Rgba32 = Rgba32::from_unmultiplied_rgba(170, 170, 180, 255);
const POSITION_COLOR: Rgba32 = Rgba32::from_rgb(40, 200, 80);
const GOAL_COLOR: Rgba32 = Rgba32::from_rgb(230, 50, 50);
const LAMBDA_COLOR: Rgba32 = Rgba32::from_rgb(60, 140, 255);
const LAMBDA_STAR_COLOR: Rgba32 = Rgba32::from_rgb(255, 150, 30);
const PLANNED_COLOR: Rgba32 = Rgba32::from_rgb(255, 210, 0);
const MEASURED_COLOR: Rgba32 = Rgba32::from_rgb(0, 200, 220);
const OBSTACLE_COLOR: Rgba32 = Rgba32::from_unmultiplied_rgba(200, 60, 200, 160);
const CLEARANCE_COLOR: Rgba32 = Rgba32::from_rgb(255, 80, 160);

fn f32s(v: &Vec3) -> [f32; 3] {
    v.0.map(|x| x as f32)
}

fn quat(q: &[f64; 4]) -> Quaternion {
    Quaternion::from_xyzw(q.map(|x| x as f32))
}

/// One point of a time series.
fn scalar(value: f64) -> Scalars {
    Scalars::single(value)
}

/// The URDF visual meshes of a [`Scene`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshCounts {
    /// Meshes logged as `Asset3D`.
    pub drawn: usize,
    /// Meshes not drawn: a format Rerun does not load.
    pub skipped_format: usize,
    /// Meshes not drawn: no file found, or it could not be read.
    pub skipped_missing: usize,
}

/// One Rerun recording of one robot.
pub struct Scene {
    rec: RecordingStream,
    body: RobotBody,
    obstacles: Vec<Shape>,
    posed: bool,
    meshes: MeshCounts,
}

impl Scene {
    /// A scene on `rec`: logs the static parts (Z up, the link geometry),
    /// then says once how many of the URDF's visual meshes it drew.
    pub fn new(rec: RecordingStream, body: RobotBody) -> Scene {
        let mut meshes = MeshCounts::default();
        for s in body.skipped_meshes() {
            match s.reason {
                SkipReason::Format => meshes.skipped_format += 1,
                SkipReason::Missing => meshes.skipped_missing += 1,
            }
        }
        let mut scene = Scene {
            rec,
            body,
            obstacles: Vec::new(),
            posed: false,
            meshes,
        };
        scene.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP());
        let mut drawn = 0;
        let mut unread = 0;
        for link in scene.body.links() {
            let path = format!("world/robot/{}", link.link);
            scene.log_static(&path, &TransformAxes3D::new(LINK_AXES));
            let n = scene.log_meshes(&path, link);
            drawn += n;
            unread += link.meshes.len() - n;
            if !link.meshes_complete || n < link.meshes.len() {
                scene.log_collision(&path, link);
            }
            scene.log_soles(&path, link);
        }
        scene.meshes.drawn = drawn;
        scene.meshes.skipped_missing += unread;
        let m = scene.meshes;
        if m.drawn + m.skipped_format + m.skipped_missing > 0 {
            tracing::info!(
                "{}: {} URDF visual meshes drawn, {} skipped ({} in a format Rerun does not load, {} not found); links without a drawn mesh show their collision geometry",
                scene.body.model().name,
                m.drawn,
                m.skipped_format + m.skipped_missing,
                m.skipped_format,
                m.skipped_missing,
            );
        }
        scene
    }

    /// The URDF visual meshes drawn and skipped.
    pub fn meshes(&self) -> MeshCounts {
        self.meshes
    }

    /// Logs `link`'s visual meshes under `path/visual/<k>`; returns how many.
    fn log_meshes(&self, path: &str, link: &LinkGeometry) -> usize {
        let mut drawn = 0;
        for mesh in &link.meshes {
            let contents = match std::fs::read(&mesh.path) {
                Ok(contents) => contents,
                Err(e) => {
                    tracing::debug!("mesh {} not read: {e}", mesh.path.display());
                    continue;
                }
            };
            let mut asset = Asset3D::from_file_contents(contents, Some(mesh.media_type));
            if let Some([r, g, b, a]) = mesh.color {
                let byte = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
                asset = asset.with_albedo_factor(Rgba32::from_unmultiplied_rgba(
                    byte(r),
                    byte(g),
                    byte(b),
                    byte(a),
                ));
            }
            let at = format!("{path}/visual/{}", mesh.index);
            let placed = Transform3D::from_translation(mesh.translation.map(|x| x as f32))
                .with_quaternion(quat(&mesh.quaternion))
                .with_scale(mesh.scale.map(|x| x as f32));
            if self.log_static(&at, &placed) && self.log_static(&at, &asset) {
                drawn += 1;
            }
        }
        drawn
    }

    /// Logs `link`'s capsules and boxes under `path`.
    fn log_collision(&self, path: &str, link: &LinkGeometry) {
        if !link.capsules.is_empty() {
            let placements: Vec<CapsulePlacement> = link
                .capsules
                .iter()
                .map(|c| CapsulePlacement::of_segment(&Vec3(c.a), &Vec3(c.b)))
                .collect();
            let capsules = Capsules3D::from_lengths_and_radii(
                placements.iter().map(|p| p.length as f32),
                link.capsules.iter().map(|c| c.radius as f32),
            )
            .with_translations(placements.iter().map(|p| f32s(&p.translation)))
            .with_quaternions(placements.iter().map(|p| quat(&p.quaternion)))
            .with_labels(link.capsules.iter().map(|c| c.name.clone()))
            .with_colors([ROBOT_COLOR]);
            self.log_static(&format!("{path}/capsules"), &capsules);
        }
        if !link.boxes.is_empty() {
            let boxes = Boxes3D::from_centers_and_half_sizes(
                link.boxes.iter().map(|b| b.center.map(|x| x as f32)),
                link.boxes.iter().map(|b| b.half_extents.map(|x| x as f32)),
            )
            .with_quaternions(link.boxes.iter().map(|b| quat(&box_quaternion(b))))
            .with_labels(link.boxes.iter().map(|b| b.name.clone()))
            .with_fill_mode(FillMode::Solid)
            .with_colors([ROBOT_COLOR]);
            self.log_static(&format!("{path}/boxes"), &boxes);
        }
    }

    /// Logs `link`'s soles under `path`.
    fn log_soles(&self, path: &str, link: &LinkGeometry) {
        if !link.soles.is_empty() {
            let strips = link.soles.iter().map(|s| {
                let mut corners: Vec<[f32; 3]> =
                    s.corners.iter().map(|c| c.map(|x| x as f32)).collect();
                corners.push(corners[0]);
                corners
            });
            let soles = LineStrips3D::new(strips)
                .with_labels(link.soles.iter().map(|s| s.name.clone()))
                .with_colors([PLANNED_COLOR]);
            self.log_static(&format!("{path}/soles"), &soles);
        }
    }

    /// The robot's model and geometry.
    pub fn body(&self) -> &RobotBody {
        &self.body
    }

    /// Logs `what` as static at `path`; whether Rerun took it.
    fn log_static(&self, path: &str, what: &impl rerun::AsComponents) -> bool {
        let logged = self.rec.log_static(path, what);
        if let Err(e) = &logged {
            tracing::debug!("rerun refused {path}: {e}");
        }
        logged.is_ok()
    }

    fn log(&self, path: &str, what: &impl rerun::AsComponents) {
        if let Err(e) = self.rec.log(path, what) {
            tracing::debug!("rerun refused {path}: {e}");
        }
    }

    fn at(&self, stamp: f64) {
        self.rec.set_duration_secs(
            TIMELINE,
            if stamp.is_finite() {
                stamp.max(0.0)
            } else {
                0.0
            },
        );
    }

    /// The robot at configuration `q` (`nq` values): each link's placement,
    /// then the clearance to the obstacles.
    pub fn robot(&mut self, stamp: f64, q: &[f64]) -> Result<(), VizError> {
        self.body.update(q)?;
        self.posed = true;
        self.at(stamp);
        for link in self.body.links() {
            let x = self.body.world_from_link(link);
            let t = Transform3D::from_translation(f32s(&x.translation))
                .with_quaternion(quat(&x.rotation.to_quaternion()));
            self.log(&format!("world/robot/{}", link.link), &t);
        }
        self.clearance();
        Ok(())
    }

    fn clearance(&self) {
        if !self.posed || self.obstacles.is_empty() {
            return;
        }
        let pairs: Vec<_> = self.body.clearance(&self.obstacles);
        let strips = pairs
            .iter()
            .flatten()
            .map(|p| [f32s(&p.point_robot), f32s(&p.point_other)]);
        let labels = pairs
            .iter()
            .flatten()
            .map(|p| format!("{:.3} m", p.distance));
        self.log(
            "world/clearance",
            &LineStrips3D::new(strips)
                .with_labels(labels)
                .with_colors([CLEARANCE_COLOR]),
        );
        for (i, p) in pairs.iter().enumerate() {
            if let Some(p) = p {
                self.log(
                    &format!("plots/clearance/obstacle_{i}"),
                    &scalar(p.distance),
                );
            }
        }
    }

    /// The world obstacles (replacing the previous ones).
    pub fn obstacles(&mut self, stamp: f64, obstacles: &[Shape]) {
        self.obstacles = obstacles.iter().filter(|s| s.is_valid()).copied().collect();
        self.at(stamp);
        let (mut sphere_c, mut sphere_r) = (Vec::new(), Vec::new());
        let (mut caps, mut cap_r) = (Vec::new(), Vec::new());
        let (mut box_c, mut box_h, mut box_q) = (Vec::new(), Vec::new(), Vec::new());
        for shape in &self.obstacles {
            match shape {
                Shape::Sphere { center, radius } => {
                    sphere_c.push(f32s(center));
                    sphere_r.push([*radius as f32; 3]);
                }
                Shape::Capsule { a, b, radius } => {
                    caps.push(CapsulePlacement::of_segment(a, b));
                    cap_r.push(*radius as f32);
                }
                Shape::Box {
                    center,
                    rotation,
                    half_extents,
                } => {
                    box_c.push(f32s(center));
                    box_h.push(f32s(half_extents));
                    box_q.push(quat(&rotation.to_quaternion()));
                }
            }
        }
        self.log(
            "world/obstacles/spheres",
            &Ellipsoids3D::from_centers_and_half_sizes(sphere_c, sphere_r)
                .with_fill_mode(FillMode::Solid)
                .with_colors([OBSTACLE_COLOR]),
        );
        self.log(
            "world/obstacles/capsules",
            &Capsules3D::from_lengths_and_radii(caps.iter().map(|p| p.length as f32), cap_r)
                .with_translations(caps.iter().map(|p| f32s(&p.translation)))
                .with_quaternions(caps.iter().map(|p| quat(&p.quaternion)))
                .with_fill_mode(FillMode::Solid)
                .with_colors([OBSTACLE_COLOR]),
        );
        self.log(
            "world/obstacles/boxes",
            &Boxes3D::from_centers_and_half_sizes(box_c, box_h)
                .with_quaternions(box_q)
                .with_fill_mode(FillMode::Solid)
                .with_colors([OBSTACLE_COLOR]),
        );
        self.clearance();
    }

    /// A task's current point (world).
    pub fn task_position(&self, stamp: f64, task: &str, position: &[f64; 3]) {
        self.at(stamp);
        self.log(
            &format!("world/tasks/{task}/position"),
            &Points3D::new([position.map(|x| x as f32)])
                .with_radii([0.015])
                .with_colors([POSITION_COLOR])
                .with_labels([task]),
        );
    }

    /// A task's goal (world), with the segment from its point when known.
    pub fn task_goal(&self, stamp: f64, task: &str, goal: &[f64; 3], position: Option<&[f64; 3]>) {
        self.at(stamp);
        let g = goal.map(|x| x as f32);
        self.log(
            &format!("world/tasks/{task}/goal"),
            &Points3D::new([g])
                .with_radii([0.02])
                .with_colors([GOAL_COLOR]),
        );
        if let Some(p) = position {
            self.log(
                &format!("world/tasks/{task}/error"),
                &LineStrips3D::new([[p.map(|x| x as f32), g]]).with_colors([GOAL_COLOR]),
            );
        }
    }

    /// The effective-inertia ellipsoids of a task centred at its point:
    /// `Lambda` (unconstrained) and `Lambda*` (prioritized), 3 x 3 linear
    /// blocks, with their mean eigenvalues (trace / 3) as time series.
    pub fn effective_mass(
        &self,
        stamp: f64,
        task: &str,
        center: &[f64; 3],
        lambda: &[f64; 9],
        lambda_star: &[f64; 9],
    ) {
        self.at(stamp);
        for (name, e) in
            self.ellipsoids(&format!("world/tasks/{task}"), center, lambda, lambda_star)
        {
            let mean = e.eigenvalues.iter().sum::<f64>() / 3.0;
            self.log(
                &format!("plots/effective_mass/{task}/{name}"),
                &scalar(mean),
            );
        }
    }

    /// The `index`-th ellipsoid pair of a task's overlaid sequence (paper
    /// Fig. 5): logged once under `world/tasks/<p>/sequence/<index>`, so it
    /// stays in view for the rest of the timeline.
    pub fn effective_mass_snapshot(
        &self,
        stamp: f64,
        task: &str,
        index: usize,
        center: &[f64; 3],
        lambda: &[f64; 9],
        lambda_star: &[f64; 9],
    ) {
        self.at(stamp);
        let path = format!("world/tasks/{task}/sequence/{index}");
        self.ellipsoids(&path, center, lambda, lambda_star);
    }

    /// Logs `<path>/lambda` and `<path>/lambda_star`; returns what it drew.
    fn ellipsoids(
        &self,
        path: &str,
        center: &[f64; 3],
        lambda: &[f64; 9],
        lambda_star: &[f64; 9],
    ) -> Vec<(&'static str, Ellipsoid)> {
        let c = center.map(|x| x as f32);
        let mut drawn = Vec::new();
        for (name, m, color) in [
            ("lambda", lambda, LAMBDA_COLOR),
            ("lambda_star", lambda_star, LAMBDA_STAR_COLOR),
        ] {
            let Some(e) = Ellipsoid::of_inertia(m) else {
                continue;
            };
            self.log(
                &format!("{path}/{name}"),
                &Ellipsoids3D::from_centers_and_half_sizes([c], [e.radii.map(|r| r as f32)])
                    .with_quaternions([quat(&e.quaternion())])
                    .with_fill_mode(FillMode::MajorWireframe)
                    .with_colors([color]),
            );
            drawn.push((name, e));
        }
        drawn
    }

    /// A support's force arrows at its contact point: the force the
    /// controller planned and, when known, the measured one (world, N).
    pub fn support(
        &self,
        stamp: f64,
        support: &str,
        point: &[f64; 3],
        planned: &[f64; 3],
        measured: Option<&[f64; 3]>,
    ) {
        self.at(stamp);
        let origin = point.map(|x| x as f32);
        let arrow = |f: &[f64; 3], color: Rgba32| {
            Arrows3D::from_vectors([f.map(|x| (x * FORCE_SCALE) as f32)])
                .with_origins([origin])
                .with_colors([color])
        };
        self.log(
            &format!("world/supports/{support}/planned"),
            &arrow(planned, PLANNED_COLOR),
        );
        if let Some(m) = measured {
            self.log(
                &format!("world/supports/{support}/measured"),
                &arrow(m, MEASURED_COLOR),
            );
        }
        self.log(
            &format!("plots/support_force/{support}"),
            &scalar(planned[2]),
        );
    }

    /// `world_from_base` of a base pose `q[0..7]` at `path`, with its axes.
    fn base(&self, path: &str, pose: &[f64; 7]) {
        let t = Transform3D::from_translation([pose[0], pose[1], pose[2]].map(|x| x as f32))
            .with_quaternion(quat(&[pose[3], pose[4], pose[5], pose[6]]));
        self.log(path, &t);
        self.log(path, &TransformAxes3D::new(BASE_AXES));
    }

    /// The controller's base estimate at its stamp: `world/estimate/base`,
    /// its confidence sphere, and the series `estimate/...` of its standard
    /// deviations, tilt residual and sole contacts (the first of
    /// `collision.json`'s soles, by name); with the simulator's `truth`,
    /// `world/truth/base` and the estimate's errors. Non-finite values are
    /// not logged.
    pub fn base_estimate(&self, estimate: &BaseEstimateMsg) {
        let e = estimate;
        if !e.base_pose.iter().all(|x| x.is_finite()) {
            return;
        }
        self.at(e.stamp);
        self.base("world/estimate/base", &e.base_pose);
        if e.position_std.is_finite() && e.position_std >= 0.0 {
            let r = (CONFIDENCE_SIGMAS * e.position_std) as f32;
            self.log(
                "world/estimate/base/confidence",
                &Ellipsoids3D::from_centers_and_half_sizes([[0.0; 3]], [[r; 3]])
                    .with_fill_mode(FillMode::Solid)
                    .with_colors([ESTIMATE_COLOR])
                    .with_labels(["estimate"]),
            );
        }
        self.series(e.stamp, "estimate/position_std_mm", e.position_std * 1e3);
        self.series(
            e.stamp,
            "estimate/linear_velocity_std_cm_s",
            e.linear_velocity_std * 1e2,
        );
        if let Some(tilt) = e.tilt_residual {
            self.series(e.stamp, "estimate/tilt_residual_deg", tilt.to_degrees());
        }
        for (sole, on) in self.body.soles().iter().zip(e.contacts) {
            let series = format!("estimate/contact/{}", sole.name);
            self.series(e.stamp, &series, f64::from(u8::from(on)));
        }
        if let Some(truth) = &e.truth {
            self.base_truth(e, truth);
        }
    }

    /// `world/truth/base` and the errors of `estimate` against `truth`.
    fn base_truth(&self, estimate: &BaseEstimateMsg, truth: &BaseTruthMsg) {
        if !truth.base_pose.iter().all(|x| x.is_finite()) {
            return;
        }
        self.at(truth.stamp);
        self.base("world/truth/base", &truth.base_pose);
        self.log(
            "world/truth/base/marker",
            &Points3D::new([[0.0; 3]])
                .with_radii([0.01])
                .with_colors([TRUTH_COLOR])
                .with_labels(["truth"]),
        );
        if let Some(err) = BaseError::of(estimate, truth) {
            let t = estimate.stamp;
            self.series(
                t,
                "estimate/error/orientation_deg",
                err.orientation.to_degrees(),
            );
            self.series(t, "estimate/error/height_mm", err.height * 1e3);
            self.series(
                t,
                "estimate/error/linear_velocity_cm_s",
                err.linear_velocity * 1e2,
            );
        }
    }

    /// One value of the time series `plots/<series>`.
    pub fn series(&self, stamp: f64, series: &str, value: f64) {
        if value.is_finite() {
            self.at(stamp);
            self.log(&format!("plots/{series}"), &scalar(value));
        }
    }

    /// One value of each of the time series `plots/<series>/<primitive>`
    /// of a primitive, as `(series, value)` pairs.
    pub fn primitive_series(&self, stamp: f64, primitive: &str, values: &[(&str, f64)]) {
        for (series, value) in values {
            self.series(stamp, &format!("{series}/{primitive}"), *value);
        }
    }

    /// A line of the event log (`level` one of Rerun's `TextLogLevel`s).
    pub fn event(&self, stamp: f64, text: &str, level: &str) {
        self.at(stamp);
        self.log("events", &TextLog::new(text).with_level(level));
    }

    /// Sends everything logged so far to the sink and waits for it, at most
    /// [`FLUSH_TIMEOUT`] (a viewer that is not there does not hang the caller).
    pub fn flush(&self) -> Result<(), VizError> {
        self.rec
            .flush_with_timeout(FLUSH_TIMEOUT)
            .map_err(|e| VizError::Flush(e.to_string()))
    }
}
