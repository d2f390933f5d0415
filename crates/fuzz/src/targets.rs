//! One case of each target: pick a seed (or an accepted mutant), mutate it,
//! feed it to the real entry point, judge the result.

use serde_json::{Value, json};
use strata_behaviours::build_controller;
use strata_model::{Data, ModelBuilder, RobotCollision, rnea};
use strata_schemas::{
    BehaviourSpec, CommandMode, CommandMsg, PrimitiveInfo, WireError, from_json_slice,
};
use strata_sim::{SimConfig, Simulator, World};

use crate::controller::{BLEND_CYCLES, Controller, Plant};
use crate::rng::Rng;
use crate::robot::Robot;
use crate::{Input, Outcome, Target, check, json as mutate_json, xml};

/// Cases one controller lives for before it is built again (and after a
/// failure): long enough for inputs to pile up, short enough that a robot
/// that fell does not stay fallen.
pub const EPISODE_CASES: usize = 64;
/// Accepted mutants kept as further seeds.
const POOL: usize = 64;
/// Cycles run after an accepted goal, gains or obstacles input: with a
/// publication every 4 cycles, each accepted input is published once.
const CYCLES: usize = 4;

/// A seed: a document, and the primitive it is for (goals, gains).
#[derive(Clone)]
struct Entry {
    primitive: Option<String>,
    value: Value,
}

struct Episode {
    controller: Controller,
    behaviour: String,
    seeds: Vec<Entry>,
    cases: usize,
    trail: Vec<Input>,
}

/// The state of one target between cases.
pub(crate) struct Engine<'r> {
    robot: &'r Robot,
    target: Target,
    episode: Option<Episode>,
    episodes: usize,
    /// Seeds of the targets without a controller.
    seeds: Vec<Entry>,
    /// Accepted mutants.
    pool: Vec<Entry>,
    /// The input of the case running (or last run).
    input: Input,
}

/// What a case gives back for the record: the behaviour the controller
/// ran and the inputs it had accepted before.
pub(crate) struct Context {
    pub behaviour: Option<String>,
    pub before: Vec<Input>,
}

impl<'r> Engine<'r> {
    pub(crate) fn new(robot: &'r Robot, target: Target) -> Engine<'r> {
        let mut e = Engine {
            robot,
            target,
            episode: None,
            episodes: 0,
            seeds: Vec::new(),
            pool: Vec::new(),
            input: Input {
                primitive: None,
                bytes: Vec::new(),
            },
        };
        e.seeds = e.stateless_seeds();
        e
    }

    fn stateless_seeds(&self) -> Vec<Entry> {
        let r = self.robot;
        let entry = |value| Entry {
            primitive: None,
            value,
        };
        match self.target {
            Target::Command => {
                let na = r.model.n_actuated();
                let names = &r.model.dof_names[r.model.nv - na..];
                vec![
                    entry(json!({"stamp": 0.5, "mode": "torque", "tau": vec![0.0; na]})),
                    entry(
                        json!({"stamp": 1.0, "mode": "torque", "tau": vec![1.5; na], "dof_names": names}),
                    ),
                    entry(json!({"stamp": 2.0, "mode": "damping"})),
                ]
            }
            Target::CollisionJson => serde_json::from_str(&r.collision_json)
                .map(|v| vec![entry(v)])
                .unwrap_or_default(),
            Target::Urdf => vec![entry(Value::String(r.urdf.clone()))],
            _ => Vec::new(),
        }
    }

    /// The controller of this episode, built with each of the robot's
    /// behaviours in turn.
    fn episode(&mut self) -> Result<&mut Episode, String> {
        if self
            .episode
            .as_ref()
            .is_none_or(|e| e.cases >= EPISODE_CASES)
        {
            let k = self.episodes % self.robot.behaviours.len();
            self.episodes += 1;
            self.start(k)?;
        }
        Ok(self.episode.as_mut().unwrap())
    }

    /// A new controller running the robot's behaviour `k`.
    fn start(&mut self, k: usize) -> Result<(), String> {
        self.episode = None;
        let (name, spec) = &self.robot.behaviours[k];
        let spec: BehaviourSpec = serde_json::from_value(spec.clone())
            .map_err(|e| format!("behaviour {name} does not parse: {e}"))?;
        let plant = if self.target == Target::RobotState {
            Plant::External
        } else {
            Plant::Simulated
        };
        let controller = Controller::new(self.robot, spec, plant)
            .map_err(|e| format!("cannot build the controller: {e}"))?;
        let seeds = self.controller_seeds(&controller);
        self.episode = Some(Episode {
            controller,
            behaviour: name.clone(),
            seeds,
            cases: 0,
            trail: Vec::new(),
        });
        Ok(())
    }

    /// Feeds `inputs` in order to a new controller running `behaviour`
    /// (controller targets; the others ignore it).
    pub(crate) fn replay(
        &mut self,
        behaviour: &str,
        inputs: &[Input],
    ) -> Result<Vec<Outcome>, String> {
        if matches!(
            self.target,
            Target::Command | Target::CollisionJson | Target::Urdf
        ) {
            let outcomes = inputs
                .iter()
                .map(|i| feed_stateless(self.robot, self.target, &i.bytes))
                .collect();
            return Ok(outcomes);
        }
        let k = self
            .robot
            .behaviours
            .iter()
            .position(|(n, _)| n == behaviour)
            .ok_or_else(|| format!("the robot has no behaviour '{behaviour}'"))?;
        self.start(k)?;
        let target = self.target;
        let episode = self.episode.as_mut().unwrap();
        Ok(inputs
            .iter()
            .map(|i| feed_controller(&mut episode.controller, target, i))
            .collect())
    }

    fn controller_seeds(&self, c: &Controller) -> Vec<Entry> {
        let prims = c.primitives();
        let anonymous = |value| Entry {
            primitive: None,
            value,
        };
        match self.target {
            Target::Goal => prims.iter().flat_map(goal_seeds).collect(),
            Target::Gains => prims.iter().flat_map(gains_seeds).collect(),
            Target::Obstacles => {
                let mut seeds = vec![
                    json!([]),
                    json!([{"type": "sphere", "center": [0.6, -0.3, 1.0], "radius": 0.1}]),
                    json!([{"type": "capsule", "a": [0.5, 0.2, 0.8], "b": [0.5, -0.2, 0.8], "radius": 0.05}]),
                    json!([
                        {"type": "box", "center": [0.7, 0.0, 0.9], "half_extents": [0.1, 0.3, 0.02],
                         "orientation": [0.0, 0.0, 0.0, 1.0]},
                        {"type": "sphere", "center": [0.4, 0.4, 1.2], "radius": 0.05}
                    ]),
                ];
                seeds.extend(
                    self.robot
                        .behaviours
                        .iter()
                        .filter_map(|(_, b)| b.get("obstacles").cloned()),
                );
                seeds.into_iter().map(anonymous).collect()
            }
            Target::Behaviour => self
                .robot
                .behaviours
                .iter()
                .map(|(_, b)| anonymous(b.clone()))
                .collect(),
            Target::RobotState => standing_state(self.robot)
                .map(|s| {
                    let mut named = s.clone();
                    named["dof_names"] = json!(self.robot.model.dof_names);
                    named["contact_forces"] = json!([
                        {"name": "left_foot", "wrench": [0.0, 0.0, 300.0, 0.0, 0.0, 0.0]},
                        {"name": "right_foot", "wrench": [0.0, 0.0, 300.0, 0.0, 0.0, 0.0]}
                    ]);
                    vec![anonymous(s), anonymous(named)]
                })
                .unwrap_or_default(),
            Target::Command | Target::CollisionJson | Target::Urdf => Vec::new(),
        }
    }

    fn pick(&self, rng: &mut Rng, seeds: &[Entry]) -> Entry {
        if !self.pool.is_empty() && rng.chance(0.3) {
            rng.pick(&self.pool).clone()
        } else {
            rng.pick(seeds).clone()
        }
    }

    fn keep(&mut self, rng: &mut Rng, entry: Entry) {
        if self.pool.len() < POOL {
            self.pool.push(entry);
        } else {
            let i = rng.below(POOL);
            self.pool[i] = entry;
        }
    }

    /// One case: makes an input ([`Engine::input`]), feeds it, judges it.
    pub(crate) fn case(&mut self, rng: &mut Rng) -> Outcome {
        self.input = Input {
            primitive: None,
            bytes: Vec::new(),
        };
        match self.target {
            Target::Command | Target::CollisionJson | Target::Urdf => self.stateless(rng),
            _ => self.with_controller(rng),
        }
    }

    /// The input of the last case.
    pub(crate) fn input(&self) -> &Input {
        &self.input
    }

    /// The behaviour the controller started with and the inputs it accepted.
    pub(crate) fn context(&self) -> Context {
        match &self.episode {
            Some(e) => Context {
                behaviour: Some(e.behaviour.clone()),
                before: e.trail.clone(),
            },
            None => Context {
                behaviour: None,
                before: Vec::new(),
            },
        }
    }

    /// Drops the controller: after a failure its state is suspect.
    pub(crate) fn reset(&mut self) {
        self.episode = None;
    }

    fn stateless(&mut self, rng: &mut Rng) -> Outcome {
        let seeds = self.seeds.clone();
        let entry = self.pick(rng, &seeds);
        let bytes = match self.target {
            Target::Urdf => xml::mutate(rng, entry.value.as_str().unwrap_or_default()),
            _ => {
                let donors: Vec<Value> = seeds.iter().map(|e| e.value.clone()).collect();
                mutate_json::mutate(rng, &entry.value, &donors, &self.robot.vocabulary)
            }
        };
        self.input.bytes = bytes.clone();
        let outcome = feed_stateless(self.robot, self.target, &bytes);
        if outcome == Outcome::Accepted {
            let value = match self.target {
                Target::Urdf => Value::String(String::from_utf8_lossy(&bytes).into_owned()),
                _ => serde_json::from_slice(&bytes).unwrap_or(Value::Null),
            };
            self.keep(
                rng,
                Entry {
                    primitive: None,
                    value,
                },
            );
        }
        outcome
    }

    fn with_controller(&mut self, rng: &mut Rng) -> Outcome {
        let target = self.target;
        let vocabulary = &self.robot.vocabulary;
        let episode = match self.episode() {
            Ok(e) => e,
            Err(reason) => return Outcome::Failed(reason),
        };
        episode.cases += 1;
        let seeds = episode.seeds.clone();
        let mut entry = self.pick(rng, &seeds);
        let donors: Vec<Value> = seeds.iter().map(|e| e.value.clone()).collect();
        let bytes = mutate_json::mutate(rng, &entry.value, &donors, vocabulary);
        if entry.primitive.is_some() && rng.chance(0.05) {
            // Another primitive, or a name that is none.
            let names: Vec<String> = seeds.iter().filter_map(|e| e.primitive.clone()).collect();
            entry.primitive = Some(if rng.chance(0.5) {
                rng.pick(&names).clone()
            } else {
                rng.pick(&vocabulary.strings).clone()
            });
        }
        self.input = Input {
            primitive: entry.primitive.clone(),
            bytes: bytes.clone(),
        };
        let episode = self.episode.as_mut().unwrap();
        let outcome = feed_controller(&mut episode.controller, target, &self.input);
        if outcome == Outcome::Accepted {
            episode.trail.push(self.input.clone());
            if let Ok(value) = serde_json::from_slice(&bytes) {
                self.keep(
                    rng,
                    Entry {
                        primitive: entry.primitive,
                        value,
                    },
                );
            }
        }
        outcome
    }
}

/// Feeds `input` to its entry point on `c`, runs the cycles after it and
/// judges the result.
fn feed_controller(c: &mut Controller, target: Target, input: &Input) -> Outcome {
    let (bytes, primitive) = (&input.bytes, input.primitive.as_deref().unwrap_or_default());
    let (answer, cycles, must_hold) = match target {
        Target::Goal => (c.goal(primitive, bytes), CYCLES, true),
        Target::Gains => (c.gains(primitive, bytes), CYCLES, true),
        Target::Obstacles => (c.obstacles(bytes), CYCLES, true),
        Target::Behaviour => (c.behaviour(bytes), BLEND_CYCLES + CYCLES, true),
        _ => (c.robot_state(bytes), 1, false),
    };
    match answer {
        Ok(()) => match c.cycles(cycles, must_hold) {
            Ok(()) => Outcome::Accepted,
            Err(reason) => Outcome::Failed(reason),
        },
        Err(e) if target == Target::RobotState => {
            // A state refused leaves the loop running on: it must still damp safely.
            match c.cycles(1, false) {
                Ok(()) => refusal(&e),
                Err(reason) => Outcome::Failed(reason),
            }
        }
        Err(e) => refusal(&e),
    }
}

/// Feeds `bytes` to a decoder without a controller.
fn feed_stateless(robot: &Robot, target: Target, bytes: &[u8]) -> Outcome {
    match target {
        Target::Command => command(robot, bytes),
        Target::CollisionJson => collision(robot, bytes),
        _ => urdf(bytes),
    }
}

/// A refusal must say what is wrong: a code and a message.
fn refusal(e: &WireError) -> Outcome {
    if e.code.is_empty() || e.message.trim().is_empty() {
        Outcome::Failed(format!("a refusal without a code or a message: {e:?}"))
    } else {
        Outcome::Refused
    }
}

/// A refusal of a model or collision loader: a message.
fn refused_with(message: String) -> Outcome {
    if message.trim().is_empty() {
        Outcome::Failed("a refusal without a message".into())
    } else {
        Outcome::Refused
    }
}

/// The goal a primitive lists, and that goal with every field its kind
/// writes (zero vectors, a unit quaternion, `continuous`).
fn goal_seeds(p: &PrimitiveInfo) -> Vec<Entry> {
    let six = p.writable.iter().any(|w| w == "goal.orientation");
    seeds(p, serde_json::to_value(&p.goal), "goal.", |field| {
        Some(match field {
            "velocity" | "acceleration" | "force" | "measured_force" => {
                json!(vec![0.0; if six { 6 } else { 3 }])
            }
            "orientation" => json!([0.0, 0.0, 0.0, 1.0]),
            "position" => json!([0.3, -0.2, 1.0]),
            "continuous" => json!(true),
            _ => return None,
        })
    })
}

/// The gains a primitive lists, and gains with every field its kind has.
fn gains_seeds(p: &PrimitiveInfo) -> Vec<Entry> {
    seeds(p, serde_json::to_value(&p.gains), "gains.", |field| {
        Some(match field {
            "stiffness" => json!([100.0, 100.0, 100.0]),
            "damping" => json!([20.0, 20.0, 20.0, 10.0, 10.0, 10.0]),
            "inertia" => json!(1.0),
            "max_velocity" => json!(0.5),
            "max_angular_velocity" => json!(1.0),
            "max_force" => json!(100.0),
            "force_gain" => json!(0.1),
            "safety_distance" => json!(0.05),
            "activation_distance" => json!(0.2),
            "hysteresis" => json!(0.1),
            _ => return None,
        })
    })
}

/// Two seeds for `p`: the value it lists, and that value with each field
/// it writes (`writable` entries under `prefix`) that the listing leaves
/// out set to `value(field)`.
fn seeds(
    p: &PrimitiveInfo,
    listed: serde_json::Result<Value>,
    prefix: &str,
    value: impl Fn(&str) -> Option<Value>,
) -> Vec<Entry> {
    let listed = listed.unwrap_or_else(|_| json!({}));
    let mut full = listed.clone();
    for field in p.writable.iter().filter_map(|w| w.strip_prefix(prefix)) {
        if full.get(field).is_none()
            && let Some(v) = value(field)
        {
            full[field] = v;
        }
    }
    [listed, full]
        .into_iter()
        .map(|value| Entry {
            primitive: Some(p.name.clone()),
            value,
        })
        .collect()
}

/// The robot standing at rest, as the in-process simulator starts it.
fn standing_state(robot: &Robot) -> Option<Value> {
    let spec = serde_json::from_value(robot.behaviours[0].1.clone()).ok()?;
    let mut c = Controller::new(robot, spec, Plant::Simulated).ok()?;
    c.cycles(1, false).ok()?;
    serde_json::to_value(c.published_state()?).ok()
}

/// The simulator's decoder: `CommandMsg` then `validate` against the model.
fn command(robot: &Robot, bytes: &[u8]) -> Outcome {
    use strata_behaviours::ModelCheck;
    let checked =
        from_json_slice::<CommandMsg>(bytes).and_then(|c| c.validate(&robot.model).map(|()| c));
    match checked {
        Err(e) => refusal(&e),
        Ok(c) => {
            let na = robot.model.n_actuated();
            if c.mode == CommandMode::Torque && (c.tau.len() != na || !check::finite(&c.tau)) {
                return Outcome::Failed(format!(
                    "an accepted torque command has {} torques (finite: {}) for {na} actuators",
                    c.tau.len(),
                    check::finite(&c.tau)
                ));
            }
            if c.dof_names.as_ref().is_some_and(|n| n.len() != na) {
                return Outcome::Failed(
                    "an accepted command names the wrong number of joints".into(),
                );
            }
            Outcome::Accepted
        }
    }
}

/// `collision.json` as the services load it: parsed, validated against
/// the model, its standing posture solved, the simulator built and stood
/// up on it, and the stand behaviour built and run one cycle with it.
fn collision(robot: &Robot, bytes: &[u8]) -> Outcome {
    let Ok(text) = std::str::from_utf8(bytes) else {
        // `read_to_string` refuses it before the decoder sees it.
        return Outcome::Refused;
    };
    let model = &robot.model;
    let c = match RobotCollision::from_json_str(text).and_then(|c| c.validate(model).map(|()| c)) {
        Ok(c) => c,
        Err(e) => return refused_with(e.to_string()),
    };
    if let Err(reason) = check::collision(&c) {
        return Outcome::Failed(reason);
    }
    let q = match c.standing_configuration(model) {
        Ok(q) => q,
        Err(e) => return refused_with(e.to_string()),
    };
    if q.len() != model.nq || !check::finite(&q) {
        return Outcome::Failed("the standing configuration is not nq finite values".into());
    }
    let mut sim = match Simulator::new(model, &c, World::default(), SimConfig::default()) {
        Ok(s) => s,
        Err(e) => return refused_with(e.to_string()),
    };
    if let Err(e) = sim.stand(&q) {
        return refused_with(e.to_string());
    }
    let mut controller = match build_controller(model, Some(&c), &robot.stand) {
        Ok(c) => c,
        Err(e) => return refusal(&e),
    };
    let v = vec![0.0; model.nv];
    if let Ok(out) = controller.update(&q, &v, 0.001)
        && let Err(reason) =
            check::torques("the stand behaviour's torque", &out.torque, &robot.effort())
    {
        return Outcome::Failed(reason);
    }
    Outcome::Accepted
}

/// A URDF as the services load it (floating base) and its `<collision>`
/// elements: an accepted model must be well formed, its effort limits
/// finite and positive, its gravity torques at the neutral configuration
/// finite.
fn urdf(bytes: &[u8]) -> Outcome {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return Outcome::Refused;
    };
    let collision = RobotCollision::from_urdf_str(text);
    if let Ok(c) = &collision
        && let Err(reason) = check::collision(c)
    {
        return Outcome::Failed(format!("from the URDF's <collision>: {reason}"));
    }
    let model = match ModelBuilder::new().floating(true).build_from_str(text) {
        Ok(m) => m,
        Err(e) => return refused_with(e.to_string()),
    };
    if let Err(reason) = check::model(&model) {
        return Outcome::Failed(reason);
    }
    if let Ok(c) = &collision {
        // A typed answer either way: no panic is what is checked.
        let _ = c.validate(&model);
    }
    let mut data = Data::new(&model);
    let (q, zero) = (model.neutral(), vec![0.0; model.nv]);
    let tau = rnea(&model, &mut data, &q, &zero, &zero);
    if !check::finite(tau) {
        return Outcome::Failed(
            "the gravity torques at the neutral configuration are not finite".into(),
        );
    }
    Outcome::Accepted
}
