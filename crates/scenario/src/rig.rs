//! The closed loop every scenario runs: the behaviour's controller at the
//! simulator's rate (one control cycle per 1 ms step), reading the simulated
//! sensors and writing torques, plus the measurements every summary shares
//! (fall, joint-limit violation, foot slip and sink) and the per-sample hook.
//! A fixed-base robot (an arm) has no base to fall and no soles. With
//! `--estimate-base` the controller runs on the estimated base
//! ([`crate::estimation`]); every measurement stays on the simulator's truth.

use std::time::{Duration, Instant};

use strata_behaviours::{GoalMsgExt, angular_velocities, goal_msg, shapes, velocities};
use strata_control::{
    Controller, ForceBinding, Goal, PrimitiveKind, SensorFault, Shape, WrenchFilterSettings,
    WrenchReading,
};
use strata_model::spatial::Vec3;
use strata_model::{Data, FrameId};
use strata_schemas::{BehaviourSpec, ShapeMsg};
use strata_sim::{
    Against, Geometry, Obstacle, SimConfig, Simulator, StandingController, StandingGains, World,
};

use crate::dimensions::Dimensions;
use crate::error::ScenarioError;
use crate::estimation::Estimation;
use crate::options::ScenarioOptions;
use crate::record::{ConstraintSample, EffectiveMassSample, Sample, SupportSample, TaskSample};
use crate::robot::Robot;
use crate::tap::{ScenarioInput, TapCycle, TapStart};

/// Steps (at 1 kHz, 0.1 s) the simulator holds the robot on its own
/// standing controller before a run on the estimated base, as the
/// controller service does.
const SETTLE_STEPS: usize = 100;

/// The robot standing in the simulator under one behaviour's controller.
pub(crate) struct Rig {
    pub robot: Robot,
    pub controller: Controller,
    pub sim: Simulator,
    /// Measurement workspace (kinematics of the simulated state).
    pub data: Data,
    options: ScenarioOptions,
    /// The robot's size and stance.
    pub dims: Dimensions,
    /// Base height at the start (floating base only).
    pub z0: Option<f64>,
    /// Horizontal CoM position at the start.
    pub com0: Vec3,
    /// Base below half its start height, or a non-foot geometry on the ground.
    pub fell: bool,
    /// Largest `max(lower - q, q - upper)` over the guarded joints (rad).
    pub max_violation: f64,
    /// The DoF of `max_violation`.
    pub worst_dof: Option<usize>,
    /// Largest horizontal displacement of a sole centre (m).
    pub max_slip: f64,
    /// Deepest sole corner below the ground (m, >= 0).
    pub max_sink: f64,
    /// Largest horizontal CoM excursion from the start (m).
    pub max_com_excursion: f64,
    com: Vec3,
    /// Guarded DoFs with their index in `q`.
    guarded: Vec<(usize, usize)>,
    /// Index in `q` of each velocity coordinate of a 1-DoF joint.
    q_index: Vec<Option<usize>>,
    soles: Vec<(FrameId, Vec3, Vec3)>,
    corners: Vec<(FrameId, Vec3)>,
    ground: f64,
    foot_sensors: Vec<(usize, Option<usize>)>,
    /// `(time, primitive index, feasible)` of every feasibility flip.
    pub flips: Vec<(f64, usize, bool)>,
    sample: Sample,
    wall: f64,
    /// Wall-clock time of each `Controller::update` (ns).
    cycle_ns: Vec<u64>,
    dt: f64,
    /// Control cycles run.
    cycles: u64,
    /// Inputs applied since the last cycle, for the tap.
    inputs: Vec<ScenarioInput>,
    /// Tasks reading a force sensor, with the sensor's index in the
    /// simulator's wrenches.
    bindings: Vec<(ForceBinding, usize)>,
    /// `(time, primitive, fault)` of every fall back to holding position.
    pub sensor_faults: Vec<(f64, String, SensorFault)>,
    /// With `--estimate-base`: the estimator the controller's base comes from.
    pub estimation: Option<Estimation>,
}

impl Rig {
    /// Stands the robot (the collision file's standing posture) in `world`
    /// under `behaviour` as `edit` leaves it, whose obstacles are also
    /// placed in the simulated world, in a simulator configured as
    /// `configure` leaves the default (seeded by the options; with
    /// hardware's sensors under `--estimate-base`), with the robot's force
    /// sensors mounted; `scenario` names the run for the tap.
    pub fn new(
        options: &ScenarioOptions,
        scenario: &str,
        behaviour: &str,
        world: World,
        edit: impl FnOnce(&mut BehaviourSpec),
        configure: impl FnOnce(&mut SimConfig),
    ) -> Result<Rig, ScenarioError> {
        let robot = Robot::open(&options.robots_dir.join(&options.robot))?;
        let mut spec = robot.behaviour(behaviour)?;
        edit(&mut spec);
        let controller = robot.controller(&spec)?;
        let mut world = world;
        for (i, shape) in controller.obstacles().iter().enumerate() {
            world
                .obstacles
                .push(Obstacle::from_shape(format!("{behaviour}_{i}"), shape));
        }
        let mut config = SimConfig {
            seed: options.seed,
            ..SimConfig::default()
        };
        if options.estimate_base {
            if !robot.model.is_floating() {
                return Err(ScenarioError::Unsupported {
                    scenario: scenario.to_string(),
                    robot: options.robot.clone(),
                    missing: "a floating base to estimate (--estimate-base)".into(),
                });
            }
            config = config.with_hardware_sensors();
        }
        configure(&mut config);
        let mut sim = Simulator::new(&robot.model, &robot.collision, world, config)?;
        sim.set_force_sensors(&robot.sensors.force_sensors)?;
        let posture = robot
            .collision
            .standing_configuration(&robot.model)
            .map_err(|source| ScenarioError::Collision {
                path: robot.dir.join("collision.json"),
                source,
            })?;
        let mut q0 = sim.stand(&posture)?;
        if options.estimate_base {
            // An estimate starts at rest, standing: the soles loaded first.
            let gains = StandingGains::default();
            StandingController::new(&robot.model, &robot.collision, &posture, gains)?
                .hold(&mut sim, SETTLE_STEPS)
                .map_err(|source| ScenarioError::Step { time: 0.0, source })?;
            q0 = sim.state().q.to_vec();
        }
        let model = robot.model.clone();
        let mut data = Data::new(&model);
        let com0 = strata_model::center_of_mass(&model, &mut data, &q0, None);
        strata_model::frames_forward_kinematics(&model, &mut data, &q0);
        let dims = Dimensions::measure(&robot, &q0)?;
        let q_index = q_indices(&model);
        let guarded = guarded_dofs(&controller)
            .into_iter()
            .filter_map(|k| Some((k, q_index[k]?)))
            .collect();
        let mut soles = Vec::new();
        let mut corners = Vec::new();
        let mut foot_sensors = Vec::new();
        for sole in &robot.collision.soles {
            if let Some(f) = model.frame_id(&sole.link) {
                let c = data.world_from_frame[f.0].act_point(&Vec3(sole.center));
                soles.push((f, Vec3(sole.center), c));
                corners.extend(sole.corners.iter().map(|c| (f, Vec3(*c))));
            }
        }
        for (i, p) in controller.primitives().iter().enumerate() {
            if let PrimitiveKind::Foot { sole, .. } = &p.kind {
                foot_sensors.push((i, sim.foot_index(sole)));
            }
        }
        let dt = sim.config().dt;
        let ground = sim.world().ground.unwrap_or(f64::NEG_INFINITY);
        let estimation = if options.estimate_base {
            let height = sim.world().ground.unwrap_or(0.0);
            Some(Estimation::new(&model, &robot.collision, height, &q0)?)
        } else {
            None
        };
        if let Some(tap) = &options.tap {
            tap.borrow_mut()
                .start(&TapStart {
                    scenario,
                    robot_dir: &robot.dir,
                    behaviour: &spec,
                    dt,
                })
                .map_err(|message| ScenarioError::Tap { message })?;
        }
        let mut rig = Rig {
            z0: model.is_floating().then(|| q0[2]),
            dims,
            com0,
            robot,
            controller,
            sim,
            data,
            options: options.clone(),
            fell: false,
            max_violation: f64::NEG_INFINITY,
            worst_dof: None,
            max_slip: 0.0,
            max_sink: 0.0,
            max_com_excursion: 0.0,
            com: com0,
            guarded,
            q_index,
            soles,
            corners,
            ground,
            foot_sensors,
            flips: Vec::new(),
            sample: Sample::default(),
            wall: 0.0,
            cycle_ns: Vec::new(),
            dt,
            cycles: 0,
            inputs: Vec::new(),
            bindings: Vec::new(),
            sensor_faults: Vec::new(),
            estimation,
        };
        rig.measure();
        Ok(rig)
    }

    /// The options the rig was made with.
    pub fn robot_options(&self) -> &ScenarioOptions {
        &self.options
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// The median and 99th percentile of the control cycles so far (µs,
    /// wall clock: `Controller::update` alone, without the simulator).
    pub fn cycle_time(&self) -> Option<(f64, f64)> {
        let mut t = self.cycle_ns.clone();
        if t.is_empty() {
            return None;
        }
        t.sort_unstable();
        let at = |f: f64| t[((t.len() - 1) as f64 * f).round() as usize] as f64 / 1e3;
        Some((at(0.5), at(0.99)))
    }

    /// Simulated seconds over wall-clock seconds of the loop so far.
    pub fn real_time_factor(&self) -> f64 {
        if self.wall > 0.0 {
            self.time() / self.wall
        } else {
            f64::INFINITY
        }
    }

    /// One control cycle and one simulation step. With `--estimate-base`
    /// the controller runs on the estimated state, and a cycle without a new
    /// estimate steps the simulator on the last torques.
    pub fn step(&mut self) -> Result<(), ScenarioError> {
        let start = Instant::now();
        let time = self.time();
        self.read_force_sensors(time)?;
        let sensors = self.sim.sensors();
        let state = match &mut self.estimation {
            None => Some((sensors.q.as_slice(), sensors.v.as_slice())),
            Some(e) => e
                .update(sensors, self.sim.measured_truth())
                .then_some((e.q.as_slice(), e.v.as_slice())),
        };
        let ran = state.is_some();
        let mut tapped = Duration::ZERO;
        if let Some((q, v)) = state {
            let cycle = Instant::now();
            self.controller
                .update(q, v, self.dt)
                .map_err(|source| ScenarioError::Cycle { time, source })?;
            self.cycle_ns
                .push(u64::try_from(cycle.elapsed().as_nanos()).unwrap_or(u64::MAX));
            let tapping = Instant::now();
            if let Some(tap) = &self.options.tap {
                tap.borrow_mut().cycle(&TapCycle {
                    cycle: self.cycles,
                    stamp: time,
                    q,
                    v,
                    inputs: &self.inputs,
                    controller: &self.controller,
                    torque: &self.controller.output().torque,
                });
            }
            self.inputs.clear();
            self.cycles += 1;
            // The tap's time is the recorder's, not the loop's.
            tapped = tapping.elapsed();
        }
        self.sim
            .step(&self.controller.output().torque)
            .map_err(|source| ScenarioError::Step { time, source })?;
        self.wall += (start.elapsed() - tapped).as_secs_f64();
        if ran {
            for flip in &self.controller.events().feasibility {
                self.flips.push((time, flip.primitive, flip.feasible));
            }
        }
        self.measure();
        if let Some(recorder) = self.options.recorder.clone() {
            self.fill_sample();
            recorder.borrow_mut().record(&self.sample);
        }
        Ok(())
    }

    /// Binds task `primitive` to the robot's force sensor `sensor`: from the
    /// next cycle it reads the sensor's wrench, filtered as `settings` say,
    /// and holds its position if the reading goes missing or stale.
    pub fn bind_force_sensor(
        &mut self,
        primitive: &str,
        sensor: &str,
        settings: WrenchFilterSettings,
    ) -> Result<(), ScenarioError> {
        let index = self
            .sim
            .force_sensor_index(sensor)
            .ok_or_else(|| ScenarioError::Sensors {
                path: self.robot.sensors_path(),
                message: format!(
                    "primitive '{primitive}' reads force sensor '{sensor}', which the robot does not have (it has: {})",
                    self.sim.force_sensor_names().join(", ")
                ),
            })?;
        let binding = ForceBinding::new(&self.controller, primitive, sensor, settings)?;
        self.bindings.push((binding, index));
        Ok(())
    }

    /// The binding of task `primitive`, if it reads a force sensor.
    pub fn force_binding(&self, primitive: &str) -> Option<&ForceBinding> {
        self.bindings
            .iter()
            .map(|(b, _)| b)
            .find(|b| b.primitive() == primitive)
    }

    /// Every bound task takes its sensor's reading of this cycle (the
    /// simulator's measurement, with its noise and delay, stamped with its
    /// time); a fall back to holding position is recorded.
    fn read_force_sensors(&mut self, time: f64) -> Result<(), ScenarioError> {
        let sensors = self.sim.sensors();
        for (binding, index) in &mut self.bindings {
            let reading = sensors.wrenches.get(*index).map(|w| WrenchReading {
                stamp: sensors.time,
                wrench: [
                    w.force[0],
                    w.force[1],
                    w.force[2],
                    w.torque[0],
                    w.torque[1],
                    w.torque[2],
                ],
                point: w.point,
            });
            if let Some(fault) = binding.apply(&mut self.controller, time, reading.as_ref())? {
                self.sensor_faults
                    .push((time, binding.primitive().to_string(), fault));
            }
            if self.options.tap.is_some() {
                let measured = self
                    .controller
                    .primitive(binding.primitive())
                    .map(|p| p.measured_force());
                self.inputs.push(ScenarioInput::Goal {
                    primitive: binding.primitive().to_string(),
                    goal: goal_msg(&Goal {
                        measured_force: measured,
                        ..Goal::default()
                    }),
                });
            }
        }
        Ok(())
    }

    fn measure(&mut self) {
        let model = self.robot.model.clone();
        let q = self.sim.q();
        let com = strata_model::center_of_mass(&model, &mut self.data, q, None);
        strata_model::frames_forward_kinematics(&model, &mut self.data, q);
        let lim = model.dof_limits();
        for &(k, i) in &self.guarded {
            let x = q[i];
            let violation = (lim[k].lower - x).max(x - lim[k].upper);
            if violation > self.max_violation {
                self.max_violation = violation;
                self.worst_dof = Some(k);
            }
        }
        for (f, local, start) in &self.soles {
            let c = self.data.world_from_frame[f.0].act_point(local);
            let d = c - *start;
            self.max_slip = self.max_slip.max(d.x().hypot(d.y()));
        }
        for (f, local) in &self.corners {
            let z = self.data.world_from_frame[f.0].act_point(local).z();
            self.max_sink = self.max_sink.max(self.ground - z);
        }
        self.com = com;
        let dc = com - self.com0;
        self.max_com_excursion = self.max_com_excursion.max(dc.x().hypot(dc.y()));
        let Some(z0) = self.z0 else {
            return;
        };
        if q[2] < 0.5 * z0 {
            self.fell = true;
        }
        // A speculative contact (within the simulator's margin, carrying
        // nothing) is not on the ground: an imported shin may stop 5 mm above it.
        let off_foot = self.sim.contacts().iter().any(|c| {
            c.against == Against::Ground
                && !matches!(c.geometry, Geometry::SoleCorner { .. })
                && (c.distance <= 0.0 || c.normal_force() > 0.0)
        });
        if off_foot {
            self.fell = true;
        }
    }

    fn fill_sample(&mut self) {
        let s = &mut self.sample;
        s.time = self.sim.time();
        s.q.clear();
        s.q.extend_from_slice(self.sim.q());
        s.tasks.clear();
        s.constraints.clear();
        s.effective_masses.clear();
        let mut lambda = [0.0; 36];
        let mut lambda_star = [0.0; 36];
        for (i, p) in self.controller.primitives().iter().enumerate() {
            let positional = matches!(
                p.kind,
                PrimitiveKind::Position { .. }
                    | PrimitiveKind::Pose { .. }
                    | PrimitiveKind::CenterOfMass { .. }
            );
            if p.kind.category() == strata_control::Category::Constraint {
                s.constraints.push(ConstraintSample {
                    name: p.name.clone(),
                    active: p.state.active,
                    distance: p.state.x[0],
                    rows: p.state.rows,
                    margin: p.state.margin,
                });
            }
            if !positional {
                continue;
            }
            s.tasks.push(TaskSample {
                name: p.name.clone(),
                goal: p.goal_position(),
                position: [p.state.x[0], p.state.x[1], p.state.x[2]],
                error: p.state.error,
                feasible: p.state.feasible,
                margin: p.state.margin,
            });
            let n = self
                .controller
                .effective_masses(i, &mut lambda, &mut lambda_star);
            s.effective_masses.push(EffectiveMassSample {
                name: p.name.clone(),
                rows: n,
                lambda: lambda[..n * n].to_vec(),
                lambda_star: lambda_star[..n * n].to_vec(),
            });
        }
        s.obstacles.clear();
        s.obstacles.extend_from_slice(self.controller.obstacles());
        s.supports.clear();
        let feet = &self.sim.ground_truth().feet;
        for &(i, sensor) in &self.foot_sensors {
            let p = &self.controller.primitives()[i];
            s.supports.push(SupportSample {
                name: p.name.clone(),
                planned: p.state.wrench,
                measured_force: sensor
                    .and_then(|k| feet.get(k))
                    .map_or([0.0; 3], |f| f.force),
            });
        }
    }

    /// The controlled point of a position-like task (m, world): the
    /// controller's, or with `--estimate-base` the simulator's true point
    /// (the controller's is where it believes the point is).
    pub fn position(&self, name: &str) -> Vec3 {
        let Some(p) = self.controller.primitive(name) else {
            return Vec3::ZERO;
        };
        if self.estimation.is_some() {
            match &p.kind {
                PrimitiveKind::Position { frame, offset, .. }
                | PrimitiveKind::Pose { frame, offset, .. } => {
                    return self.frame_point(frame, Vec3(*offset));
                }
                PrimitiveKind::CenterOfMass { .. } => return self.com,
                _ => {}
            }
        }
        Vec3::new(p.state.x[0], p.state.x[1], p.state.x[2])
    }

    /// Position of velocity coordinate `k`'s joint (rad or m; NaN for the
    /// floating base's coordinates).
    pub fn joint_position(&self, k: usize) -> f64 {
        self.q_index
            .get(k)
            .copied()
            .flatten()
            .map_or(f64::NAN, |i| self.sim.q()[i])
    }

    /// Base height above the ground (m; floating base only).
    pub fn base_height(&self) -> Option<f64> {
        self.z0.map(|_| self.sim.q()[2])
    }

    /// The names of the primitives whose feasibility flag is down.
    pub fn infeasible(&self) -> Vec<String> {
        self.controller
            .primitives()
            .iter()
            .filter(|p| !p.state.feasible)
            .map(|p| p.name.clone())
            .collect()
    }

    /// The feasibility margin of a primitive (NaN when there is none).
    pub fn margin(&self, name: &str) -> f64 {
        self.controller
            .primitive(name)
            .map_or(f64::NAN, |p| p.state.margin)
    }

    /// The safety distance of a constraint's gains (0 when there is none).
    pub fn safety_distance(&self, name: &str) -> f64 {
        self.controller
            .primitive(name)
            .map_or(0.0, |p| p.gains.safety_distance)
    }

    /// The goal position of a task.
    pub fn goal(&self, name: &str) -> Vec3 {
        self.controller
            .primitive(name)
            .map_or(Vec3::ZERO, |p| Vec3(p.goal_position()))
    }

    /// Sets a task's goal position.
    pub fn set_target(&mut self, name: &str, target: Vec3) -> Result<(), ScenarioError> {
        self.set_goal(
            name,
            &Goal {
                position: Some(target.0),
                ..Goal::default()
            },
        )
    }

    /// Sets a task's goal as its goal key would: in its wire form,
    /// converted back (a quaternion normalised, vectors given all 6
    /// values), so that a replay of the recorded message applies the same.
    pub fn set_goal(&mut self, name: &str, goal: &Goal) -> Result<(), ScenarioError> {
        let msg = goal_msg(goal);
        let wire = msg.to_goal().map_err(|e| ScenarioError::Input {
            what: format!("the goal of {name}"),
            message: e.to_string(),
        })?;
        self.controller.set_goal(name, &wire)?;
        if self.options.tap.is_some() {
            self.inputs.push(ScenarioInput::Goal {
                primitive: name.to_string(),
                goal: msg,
            });
        }
        Ok(())
    }

    /// Replaces the controller's world obstacles as the obstacles key
    /// would (the simulated world's are the caller's to move).
    pub fn set_obstacles(&mut self, obstacles: &[ShapeMsg]) -> Result<(), ScenarioError> {
        let input = |e: strata_schemas::WireError| ScenarioError::Input {
            what: "the obstacles".into(),
            message: e.to_string(),
        };
        let (s, v, w) = (
            shapes(obstacles).map_err(input)?,
            velocities(obstacles).map_err(input)?,
            angular_velocities(obstacles).map_err(input)?,
        );
        self.controller.set_moving_obstacles(&s, &v, &w)?;
        if self.options.tap.is_some() {
            self.inputs
                .push(ScenarioInput::Obstacles(obstacles.to_vec()));
        }
        Ok(())
    }

    /// A primitive's index, or a behaviour error naming it.
    pub fn index(&self, name: &str) -> Result<usize, ScenarioError> {
        self.controller.primitive_index(name).ok_or_else(|| {
            ScenarioError::Control(strata_control::ControlError::UnknownPrimitive {
                name: name.to_string(),
            })
        })
    }

    /// The first time primitive `index` became infeasible at or after `since`.
    pub fn first_infeasible(&self, index: usize, since: f64) -> Option<f64> {
        self.flips
            .iter()
            .find(|(t, i, feasible)| *i == index && !feasible && *t >= since)
            .map(|(t, _, _)| *t)
    }

    /// Centre of mass of the simulated state (m, world).
    pub fn com(&self) -> Vec3 {
        self.com
    }

    /// Origin of a frame (m, world); the origin for an unknown frame.
    pub fn frame_position(&self, name: &str) -> Vec3 {
        self.robot
            .model
            .frame_id(name)
            .map_or(Vec3::ZERO, |f| self.data.world_from_frame[f.0].translation)
    }

    /// A point of a frame (m, frame coordinates) in the simulated world; the
    /// point itself for an unknown frame.
    pub fn frame_point(&self, name: &str, point: Vec3) -> Vec3 {
        self.robot
            .model
            .frame_id(name)
            .map_or(point, |f| self.data.world_from_frame[f.0].act_point(&point))
    }

    /// World endpoints and radius of a robot capsule.
    pub fn capsule(&self, name: &str) -> Option<(Vec3, Vec3, f64)> {
        let c = self.robot.collision.capsule(name)?;
        let f = self.robot.model.frame_id(&c.link)?;
        let x = &self.data.world_from_frame[f.0];
        Some((x.act_point(&Vec3(c.a)), x.act_point(&Vec3(c.b)), c.radius))
    }

    /// Smallest signed distance between the named robot capsules and the
    /// controller's world obstacles (m).
    pub fn clearance(&self, capsules: &[String]) -> f64 {
        let mut d = f64::INFINITY;
        for name in capsules {
            if let Some((a, b, r)) = self.capsule(name) {
                for shape in self.controller.obstacles() {
                    d = d.min(strata_control::geometry::capsule_shape(&a, &b, r, shape).distance);
                }
            }
        }
        d
    }

    /// Signed distance between two robot capsules (m).
    pub fn capsule_distance(&self, first: &str, second: &str) -> f64 {
        match (self.capsule(first), self.capsule(second)) {
            (Some((a, b, r)), Some((c, d, s))) => {
                let shape = Shape::Capsule {
                    a: c,
                    b: d,
                    radius: s,
                };
                strata_control::geometry::capsule_shape(&a, &b, r, &shape).distance
            }
            _ => f64::INFINITY,
        }
    }
}

/// The index in `q` of each velocity coordinate of a 1-DoF joint (mimic
/// joints have none of their own; the floating base's are `None`).
fn q_indices(model: &strata_model::Model) -> Vec<Option<usize>> {
    let mut out = vec![None; model.nv];
    for b in &model.bodies {
        if b.mimic.is_none() && b.kind != strata_model::JointKind::Free {
            out[b.idx_v] = Some(b.idx_q);
        }
    }
    out
}

/// The DoFs of the behaviour's joint-limit constraint (every DoF with finite
/// limits when it lists none, or when the behaviour has none).
fn guarded_dofs(controller: &Controller) -> Vec<usize> {
    let model = controller.model();
    let lim = model.dof_limits();
    let listed: Vec<usize> = controller
        .primitives()
        .iter()
        .filter_map(|p| match &p.kind {
            PrimitiveKind::JointLimits { joints } => Some(joints),
            _ => None,
        })
        .flatten()
        .filter_map(|j| model.dof_index(j))
        .collect();
    if listed.is_empty() {
        let start = if model.is_floating() { 6 } else { 0 };
        (start..model.nv)
            .filter(|&k| lim[k].lower.is_finite() && lim[k].upper.is_finite())
            .collect()
    } else {
        listed
    }
}
