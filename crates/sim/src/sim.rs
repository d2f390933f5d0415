//! The simulator: state, contacts, constraint solve and time stepping.

use serde::Serialize;
use strata_model::spatial::{Inertia, Mat3, Vec3};
use strata_model::{BodyId, Data, JointKind, Model, RobotCollision, SplitMix64};

use crate::config::{Integrator, ModelMismatch, SimConfig};
use crate::error::{SimError, StepError};
use crate::sensors::{FootWrench, Gaussian, SensorWrench, Sensors, add_noise};
use crate::world::World;

mod contacts;
mod force;
mod solver;

use solver::{Direct, RowState, Rows};

/// How many pushes can be pending (scheduled or acting) at once.
pub const MAX_PUSHES: usize = 16;

/// A joint is given a limit row when its predicted distance to the limit
/// after the step is below this (rad or m).
const JOINT_LIMIT_MARGIN: f64 = 0.0;

/// Which piece of the robot's collision geometry a contact involves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Geometry {
    /// A corner of a sole (indices into the collision description's `soles`).
    SoleCorner {
        /// Sole index.
        sole: usize,
        /// Corner index, 0..4.
        corner: usize,
    },
    /// A corner of a box (indices into the collision description's `boxes`).
    BoxCorner {
        /// Box index.
        index: usize,
        /// Corner index, 0..8.
        corner: usize,
    },
    /// A capsule (index into the collision description's `capsules`).
    Capsule {
        /// Capsule index.
        index: usize,
    },
}

/// What the robot's geometry touches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "type", content = "index", rename_all = "snake_case")]
pub enum Against {
    /// The ground plane.
    Ground,
    /// An obstacle (index into `World::obstacles`).
    Obstacle(usize),
    /// Another capsule of the robot (self-collision; index into `capsules`).
    Capsule(usize),
}

/// An active contact of the last step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Contact {
    /// The robot geometry.
    pub geometry: Geometry,
    /// What it touches.
    pub against: Against,
    /// The body carrying the geometry.
    #[serde(skip)]
    pub body: BodyId,
    /// Contact point on the robot's surface (m, world).
    pub point: [f64; 3],
    /// Unit normal from the other surface towards the robot (world).
    pub normal: [f64; 3],
    /// Signed distance between the surfaces at the start of the step (m);
    /// negative when penetrating, positive for a speculative contact.
    pub distance: f64,
    /// Force on the robot (N, world), the step's impulse over `dt`. For a
    /// self-collision the other capsule receives the opposite force.
    pub force: [f64; 3],
}

impl Contact {
    /// Penetration depth (m), zero when not penetrating.
    pub fn penetration(&self) -> f64 {
        (-self.distance).max(0.0)
    }
    /// Normal component of the force (N).
    pub fn normal_force(&self) -> f64 {
        Vec3(self.force).dot(&Vec3(self.normal))
    }
}

/// What happened during one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepReport {
    /// Simulated time after the step (s).
    pub time: f64,
    /// Contacts in the solve.
    pub contacts: usize,
    /// Contacts found beyond `max_contacts` and dropped.
    pub dropped_contacts: usize,
    /// Constraint rows (3 per contact, plus joint-limit and joint-friction rows).
    pub constraint_rows: usize,
    /// Gauss–Seidel sweeps used (an exact active-set solve counts as one).
    pub solver_iterations: usize,
    /// Whether the exact active-set solve ended the solve.
    pub direct_solve: bool,
    /// Commanded torques clamped to their effort limit.
    pub clamped_torques: usize,
    /// The scheme that advanced this step.
    pub integrator: Integrator,
}

/// Read-only view of the simulated state.
#[derive(Clone, Copy, Debug)]
pub struct State<'a> {
    /// Simulated time (s).
    pub time: f64,
    /// Configuration (nq).
    pub q: &'a [f64],
    /// Velocity (nv).
    pub v: &'a [f64],
}

#[derive(Clone, Copy, Debug)]
struct PointGeom {
    body: usize,
    local: Vec3,
    geometry: Geometry,
}

#[derive(Clone, Copy, Debug)]
struct CapsuleGeom {
    body: usize,
    a: Vec3,
    b: Vec3,
    radius: f64,
    /// Index in the collision description.
    index: usize,
}

#[derive(Clone, Copy, Debug)]
struct SoleGeom {
    body: usize,
    center: Vec3,
    /// `R_bs`: the sole link's axes in its body's.
    body_from_sole: Mat3,
}

#[derive(Clone, Copy, Debug)]
struct ContactWork {
    body_b: Option<usize>,
    n: Vec3,
    t1: Vec3,
    t2: Vec3,
    mu: f64,
    v_other: Vec3,
    key: u64,
    /// A world contact whose normal opposes another penetrating world
    /// contact's: the robot is pinched between them, and it gets no
    /// Baumgarte push (see [`Simulator::mark_pinched`]).
    pinched: bool,
}

#[derive(Clone, Copy, Debug)]
struct Push {
    active: bool,
    body: usize,
    local_point: Vec3,
    force: Vec3,
    torque: Vec3,
    start: f64,
    end: f64,
}

/// Scratch of the Runge–Kutta path.
#[derive(Clone, Debug)]
struct Rk4 {
    q: Vec<f64>,
    v: Vec<f64>,
    dq: Vec<f64>,
    tau: Vec<f64>,
    kv: Vec<f64>,
    ka: Vec<f64>,
}

/// A simulated robot in a world. See the [crate docs](crate) for the model.
///
/// Owns the plant model (the given model, or a modified copy under
/// [`SimConfig::mismatch`]) and its own [`Data`]; every buffer is allocated
/// in [`Simulator::new`] and [`Simulator::set_world`], so that
/// [`Simulator::step`] does not allocate.
#[derive(Clone, Debug)]
pub struct Simulator {
    model: Model,
    data: Data,
    config: SimConfig,
    world: World,
    collision: RobotCollision,
    floating: bool,
    n_act: usize,
    q: Vec<f64>,
    v: Vec<f64>,
    steps: u64,
    damping: Vec<f64>,
    friction: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    effort: Vec<f64>,
    /// Per DoF, at the current configuration: world axis, a point on it, and
    /// whether it rotates (else translates).
    ax_w: Vec<Vec3>,
    ax_o: Vec<Vec3>,
    ax_rot: Vec<bool>,
    /// DoFs of each body's chain to the root, ascending.
    chain_off: Vec<usize>,
    chain: Vec<usize>,
    points: Vec<PointGeom>,
    capsules: Vec<CapsuleGeom>,
    soles: Vec<SoleGeom>,
    /// `R_ws` of each sole at the configuration of the last measurement's
    /// contacts: the axes of [`Sensors::feet_local`].
    world_from_sole: Vec<Mat3>,
    sole_names: Vec<String>,
    /// Force sensors: their names, mounts, and which bodies are distal.
    force_sensors: force::ForceSensors,
    pairs: Vec<(usize, usize)>,
    /// Every obstacle placed at its current pose (world coordinates).
    placed: Vec<strata_model::Shape>,
    obstacle_radius: Vec<f64>,
    /// World end points of every capsule at the current configuration.
    cap_world: Vec<(Vec3, Vec3)>,
    contacts: Vec<Contact>,
    work: Vec<ContactWork>,
    dropped: usize,
    prev_keys: Vec<u64>,
    prev_normal: Vec<f64>,
    prev_tangent: Vec<Vec3>,
    prev_limit: Vec<[f64; 2]>,
    prev_friction: Vec<f64>,
    rows: Rows,
    direct: Direct,
    tau: Vec<f64>,
    tau_ext: Vec<f64>,
    v_free: Vec<f64>,
    dv: Vec<f64>,
    xd: Vec<f64>,
    q_next: Vec<f64>,
    v_next: Vec<f64>,
    rk: Rk4,
    pushes: [Push; MAX_PUSHES],
    gauss: Gaussian,
    truth: Sensors,
    ring: Vec<Sensors>,
    /// The truth of each measurement in `ring`, without its noise.
    measured: Vec<Sensors>,
    ring_head: usize,
    last: StepReport,
}

/// `a x b` then dot `c`, as `c . (a x b)`.
#[inline(always)]
fn triple(c: &Vec3, a: &Vec3, b: &Vec3) -> f64 {
    c.dot(&a.cross(b))
}

/// Two unit tangents completing `n` to a right-handed frame (deterministic).
fn tangents(n: &Vec3) -> (Vec3, Vec3) {
    let a = n.0.map(f64::abs);
    let e = if a[0] <= a[1] && a[0] <= a[2] {
        Vec3::new(1.0, 0.0, 0.0)
    } else if a[1] <= a[2] {
        Vec3::new(0.0, 1.0, 0.0)
    } else {
        Vec3::new(0.0, 0.0, 1.0)
    };
    let t1 = n.cross(&e);
    let t1 = t1.scale(1.0 / t1.norm());
    (t1, n.cross(&t1))
}

fn quat_rotation(q: &[f64]) -> Mat3 {
    let mut x = [q[0], q[1], q[2], q[3]];
    let n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]).sqrt();
    if n > 0.0 {
        for c in &mut x {
            *c /= n;
        }
    }
    Mat3::from_quaternion(&x)
}

/// The plant: `model` with the mass and centre-of-mass changes of `m` applied.
pub(crate) fn apply_mismatch(
    model: &Model,
    m: &ModelMismatch,
    seed: u64,
) -> Result<Model, SimError> {
    let mut plant = model.clone();
    let nb = plant.bodies.len();
    let mut scale = vec![m.mass_scale; nb];
    let mut offset = vec![Vec3::ZERO; nb];
    let body_of = |link: &str| -> Result<usize, SimError> {
        let f = model.frame_id(link).ok_or_else(|| SimError::UnknownLink {
            name: link.to_string(),
        })?;
        model.frames[f.0]
            .body
            .map(|b| b.0)
            .ok_or_else(|| SimError::UnknownLink {
                name: link.to_string(),
            })
    };
    for s in &m.link_mass_scales {
        scale[body_of(&s.link)?] *= s.scale;
    }
    for o in &m.com_offsets {
        let b = body_of(&o.link)?;
        offset[b] += Vec3(o.offset);
    }
    // A stream of its own, so that the noise does not depend on the mismatch.
    let mut rng = SplitMix64(seed ^ 0x6d69_736d_6174_6368);
    for i in 0..nb {
        let u = rng.range(-1.0, 1.0);
        let d = Vec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        scale[i] *= 1.0 + m.random_mass_spread * u;
        offset[i] += d.scale(m.random_com_offset);
    }
    for (i, b) in plant.bodies.iter_mut().enumerate() {
        let inertia = b.inertia;
        if inertia.mass <= 0.0 {
            continue;
        }
        let c = inertia.com();
        let cx = Mat3::skew(&c);
        // I_c = I_o + m [c]x [c]x
        let i_c = inertia.rotational.add(&cx.mul_mat(&cx).scale(inertia.mass));
        b.inertia = Inertia::from_com(inertia.mass * scale[i], c + offset[i], i_c.scale(scale[i]));
    }
    Ok(plant)
}

impl Simulator {
    /// Builds a simulator for `model` (the nominal model; the plant is a copy,
    /// modified under [`SimConfig::mismatch`]) with its collision geometry,
    /// in `world`. The state starts at the neutral configuration at rest; use
    /// [`Simulator::set_state`] or [`Simulator::stand`].
    pub fn new(
        model: &Model,
        collision: &RobotCollision,
        world: World,
        config: SimConfig,
    ) -> Result<Self, SimError> {
        config.validate()?;
        collision.validate(model)?;
        if model.bodies.iter().any(|b| b.mimic.is_some()) {
            return Err(SimError::UnsupportedModel {
                reason:
                    "honoured mimic joints (build the model without ModelBuilder::honour_mimic)"
                        .into(),
            });
        }
        if model.nv == 0 {
            return Err(SimError::UnsupportedModel {
                reason: "the model has no degree of freedom".into(),
            });
        }
        let plant = match &config.mismatch {
            Some(m) => apply_mismatch(model, m, config.seed)?,
            None => model.clone(),
        };
        let nv = plant.nv;
        let nq = plant.nq;
        let floating = plant.is_floating();
        let n_act = plant.n_actuated();
        let data = Data::new(&plant);

        // Joint parameters per DoF.
        let mut damping = vec![0.0; nv];
        let mut friction = vec![0.0; nv];
        let mut effort = vec![f64::INFINITY; nv];
        let limits = plant.dof_limits();
        let lower: Vec<f64> = limits.iter().map(|l| l.lower).collect();
        let upper: Vec<f64> = limits.iter().map(|l| l.upper).collect();
        for b in &plant.bodies {
            if b.kind == JointKind::Free {
                continue;
            }
            damping[b.idx_v] = config.joint_damping.unwrap_or(b.damping);
            friction[b.idx_v] = config.joint_friction.unwrap_or(b.friction);
            effort[b.idx_v] = limits[b.idx_v].effort;
        }

        // Chains of DoFs per body.
        let mut chain_off = Vec::with_capacity(plant.bodies.len() + 1);
        let mut chain = Vec::new();
        for b in &plant.bodies {
            chain_off.push(chain.len());
            let last = b.idx_v + b.kind.nv() - 1;
            let start = chain.len();
            chain.push(last);
            chain.extend_from_slice(plant.dof_ancestors(last));
            chain[start..].reverse();
        }
        chain_off.push(chain.len());

        // Geometry in body frames.
        let body_from = |link: &str| -> Option<(usize, strata_model::spatial::Se3)> {
            let f = plant.frame_id(link)?;
            let fr = &plant.frames[f.0];
            fr.body.map(|b| (b.0, fr.body_from_frame))
        };
        let mut points = Vec::new();
        let mut soles = Vec::new();
        let mut sole_names = Vec::new();
        for (si, s) in collision.soles.iter().enumerate() {
            sole_names.push(s.name.clone());
            match body_from(&s.link) {
                Some((b, x)) => {
                    soles.push(SoleGeom {
                        body: b,
                        center: x.act_point(&Vec3(s.center)),
                        body_from_sole: x.rotation,
                    });
                    for (k, c) in s.corners.iter().enumerate() {
                        points.push(PointGeom {
                            body: b,
                            local: x.act_point(&Vec3(*c)),
                            geometry: Geometry::SoleCorner {
                                sole: si,
                                corner: k,
                            },
                        });
                    }
                }
                // A sole welded to the world never moves: keep its slot, no points.
                None => soles.push(SoleGeom {
                    body: usize::MAX,
                    center: Vec3::ZERO,
                    body_from_sole: Mat3::IDENTITY,
                }),
            }
        }
        for (bi, bx) in collision.boxes.iter().enumerate() {
            if let Some((b, x)) = body_from(&bx.link) {
                for (k, c) in bx.corners().iter().enumerate() {
                    points.push(PointGeom {
                        body: b,
                        local: x.act_point(&Vec3(*c)),
                        geometry: Geometry::BoxCorner {
                            index: bi,
                            corner: k,
                        },
                    });
                }
            }
        }
        let mut capsules = Vec::new();
        let mut capsule_slot = vec![usize::MAX; collision.capsules.len()];
        for (ci, c) in collision.capsules.iter().enumerate() {
            if let Some((b, x)) = body_from(&c.link) {
                capsule_slot[ci] = capsules.len();
                capsules.push(CapsuleGeom {
                    body: b,
                    a: x.act_point(&Vec3(c.a)),
                    b: x.act_point(&Vec3(c.b)),
                    radius: c.radius,
                    index: ci,
                });
            }
        }
        let mut pairs = Vec::new();
        for [a, b] in &collision.self_collision_pairs {
            let ia = collision
                .capsules
                .iter()
                .position(|c| &c.name == a)
                .expect("validated");
            let ib = collision
                .capsules
                .iter()
                .position(|c| &c.name == b)
                .expect("validated");
            if capsule_slot[ia] != usize::MAX && capsule_slot[ib] != usize::MAX {
                pairs.push((capsule_slot[ia], capsule_slot[ib]));
            }
        }

        let n_capsules = capsules.len();
        let max_contacts = config.max_contacts;
        // Per DoF at most a lower, an upper and a friction row.
        let cap_rows = 3 * max_contacts + 3 * nv;
        let n_feet = collision.soles.len();
        let truth = Sensors::new(nq, nv, n_act, n_feet);
        let ring = vec![truth.clone(); config.sensor_delay_steps + 1];
        let idle_push = Push {
            active: false,
            body: 0,
            local_point: Vec3::ZERO,
            force: Vec3::ZERO,
            torque: Vec3::ZERO,
            start: 0.0,
            end: 0.0,
        };
        let mut sim = Simulator {
            gauss: Gaussian::new(config.seed),
            data,
            config,
            world: World::empty(),
            collision: collision.clone(),
            floating,
            n_act,
            q: plant.neutral(),
            v: vec![0.0; nv],
            steps: 0,
            damping,
            friction,
            lower,
            upper,
            effort,
            ax_w: vec![Vec3::ZERO; nv],
            ax_o: vec![Vec3::ZERO; nv],
            ax_rot: vec![false; nv],
            chain_off,
            chain,
            points,
            capsules,
            world_from_sole: vec![Mat3::IDENTITY; soles.len()],
            soles,
            sole_names,
            force_sensors: force::ForceSensors::default(),
            pairs,
            placed: Vec::new(),
            obstacle_radius: Vec::new(),
            cap_world: vec![(Vec3::ZERO, Vec3::ZERO); n_capsules],
            contacts: Vec::with_capacity(max_contacts),
            work: Vec::with_capacity(max_contacts),
            dropped: 0,
            prev_keys: Vec::with_capacity(max_contacts),
            prev_normal: Vec::with_capacity(max_contacts),
            prev_tangent: Vec::with_capacity(max_contacts),
            prev_limit: vec![[0.0; 2]; nv],
            prev_friction: vec![0.0; nv],
            rows: Rows::new(cap_rows, nv),
            direct: Direct {
                state: vec![RowState::Free; cap_rows],
                active: Vec::with_capacity(cap_rows),
                candidate: vec![0.0; cap_rows],
                matrix: vec![0.0; cap_rows * cap_rows],
                rhs: vec![0.0; cap_rows],
                residual: vec![0.0; cap_rows],
            },
            tau: vec![0.0; nv],
            tau_ext: vec![0.0; nv],
            v_free: vec![0.0; nv],
            dv: vec![0.0; nv],
            xd: vec![0.0; nv],
            q_next: vec![0.0; nq],
            v_next: vec![0.0; nv],
            rk: Rk4 {
                q: vec![0.0; nq],
                v: vec![0.0; nv],
                dq: vec![0.0; nv],
                tau: vec![0.0; nv],
                kv: vec![0.0; nv],
                ka: vec![0.0; nv],
            },
            pushes: [idle_push; MAX_PUSHES],
            truth,
            measured: ring.clone(),
            ring,
            ring_head: 0,
            last: StepReport {
                time: 0.0,
                contacts: 0,
                dropped_contacts: 0,
                constraint_rows: 0,
                solver_iterations: 0,
                direct_solve: false,
                clamped_torques: 0,
                integrator: Integrator::SemiImplicitEuler,
            },
            model: plant,
        };
        sim.set_world(world)?;
        let (q, v) = (sim.q.clone(), sim.v.clone());
        sim.set_state(&q, &v)?;
        Ok(sim)
    }

    // ----- accessors -------------------------------------------------------

    /// The plant model (the nominal model unless a mismatch is configured).
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }
    /// The collision description in use.
    pub fn collision(&self) -> &RobotCollision {
        &self.collision
    }
    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// Mutable access to one obstacle, to move it or change its twist between
    /// steps. Values are not re-validated (use [`Simulator::set_world`] for that).
    pub fn obstacle_mut(&mut self, index: usize) -> Option<&mut crate::world::Obstacle> {
        self.world.obstacles.get_mut(index)
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }
    /// The state (ground truth).
    pub fn state(&self) -> State<'_> {
        State {
            time: self.time(),
            q: &self.q,
            v: &self.v,
        }
    }
    /// Configuration (nq), ground truth.
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// Velocity (nv), ground truth.
    pub fn v(&self) -> &[f64] {
        &self.v
    }
    /// The measurements as a controller receives them: with the configured
    /// noise and `sensor_delay_steps` late.
    pub fn sensors(&self) -> &Sensors {
        &self.ring[self.ring_head]
    }
    /// The current measurements without noise or delay.
    pub fn ground_truth(&self) -> &Sensors {
        &self.truth
    }
    /// The ground truth of the instant [`Self::sensors`] were measured at:
    /// what they would read without noise (`sensor_delay_steps` late, as
    /// they are). What an estimate made from them is to be compared with.
    pub fn measured_truth(&self) -> &Sensors {
        &self.measured[self.ring_head]
    }
    /// Contacts of the last step (including speculative ones with zero force).
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }
    /// What the last step did.
    pub fn last_report(&self) -> StepReport {
        self.last
    }
    /// Names of the soles, in the order of [`Sensors::feet`].
    pub fn foot_names(&self) -> &[String] {
        &self.sole_names
    }
    /// Index of a sole in [`Sensors::feet`].
    pub fn foot_index(&self, name: &str) -> Option<usize> {
        self.sole_names.iter().position(|n| n == name)
    }
    /// Number of actuated DoFs (the length of the torque vector of [`Simulator::step`]).
    pub fn n_actuated(&self) -> usize {
        self.n_act
    }

    /// Kinetic energy of the current state (J).
    pub fn kinetic_energy(&mut self) -> f64 {
        strata_model::forward_velocity(&self.model, &mut self.data, &self.q, &self.v);
        strata_model::kinetic_energy(&self.model, &self.data)
    }
    /// Gravitational potential energy of the current state (J, zero at the world origin).
    pub fn potential_energy(&mut self) -> f64 {
        strata_model::forward_kinematics(&self.model, &mut self.data, &self.q);
        strata_model::potential_energy(&self.model, &self.data)
    }

    // ----- set-up ----------------------------------------------------------

    /// Replaces the world; sizes the buffers for its obstacles.
    pub fn set_world(&mut self, world: World) -> Result<(), SimError> {
        if world.ground.is_some_and(|g| !g.is_finite()) {
            return Err(SimError::NonFinite {
                what: "ground height",
            });
        }
        for o in &world.obstacles {
            o.is_valid().map_err(|reason| SimError::InvalidObstacle {
                name: o.name.clone(),
                reason,
            })?;
        }
        let n = world.obstacles.len();
        self.placed = vec![
            strata_model::Shape::Sphere {
                center: Vec3::ZERO,
                radius: 0.0
            };
            n
        ];
        self.obstacle_radius = vec![0.0; n];
        self.world = world;
        // Contact keys name obstacles by index: start the warm start afresh.
        self.prev_keys.clear();
        self.prev_normal.clear();
        self.prev_tangent.clear();
        Ok(())
    }

    /// Sets the state. `q` (nq) is normalized (base quaternion); `v` (nv).
    /// Resets the warm start, the sensor history and the IMU.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        let (nq, nv) = (self.model.nq, self.model.nv);
        if q.len() != nq {
            return Err(SimError::WrongSize {
                what: "q",
                got: q.len(),
                expected: nq,
            });
        }
        if v.len() != nv {
            return Err(SimError::WrongSize {
                what: "v",
                got: v.len(),
                expected: nv,
            });
        }
        if !q.iter().all(|x| x.is_finite()) {
            return Err(SimError::NonFinite { what: "q" });
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(SimError::NonFinite { what: "v" });
        }
        if self.floating && q[3..7].iter().all(|x| *x == 0.0) {
            return Err(SimError::NonFinite {
                what: "q (zero base quaternion)",
            });
        }
        self.q.copy_from_slice(q);
        strata_model::normalize(&self.model, &mut self.q);
        self.v.copy_from_slice(v);
        self.prev_keys.clear();
        self.prev_normal.clear();
        self.prev_tangent.clear();
        self.prev_limit.fill([0.0; 2]);
        self.prev_friction.fill(0.0);
        self.contacts.clear();
        self.work.clear();
        // Sensors: truth at rest (the IMU reads gravity only), history filled.
        let g = self.model.gravity;
        self.truth.time = self.time();
        self.truth.q.copy_from_slice(&self.q);
        self.truth.v.copy_from_slice(&self.v);
        let r = if self.floating {
            quat_rotation(&self.q[3..7])
        } else {
            Mat3::IDENTITY
        };
        self.truth.imu.angular_velocity = if self.floating {
            [self.v[3], self.v[4], self.v[5]]
        } else {
            [0.0; 3]
        };
        self.truth.imu.linear_acceleration = r.tr_mul_vec(&(-g)).0;
        self.truth.feet.fill(FootWrench::default());
        self.truth.wrenches.fill(SensorWrench::default());
        self.truth.tau.fill(0.0);
        self.truth.clamped_torques = 0;
        strata_model::forward_kinematics(&self.model, &mut self.data, &self.q);
        self.update_sole_axes();
        self.truth.express_feet_locally(&self.world_from_sole);
        for i in 0..self.ring.len() {
            let (ring, truth) = (&mut self.ring, &self.truth);
            self.measured[i].copy_from(truth);
            ring[i].copy_from(truth);
            add_noise(
                &mut ring[i],
                &self.config.noise,
                &self.config.wrench_noise,
                self.floating,
                &mut self.gauss,
            );
            ring[i].express_feet_locally(&self.world_from_sole);
        }
        self.ring_head = 0;
        Ok(())
    }

    /// The configuration that puts the robot on the ground in `posture`
    /// (nq; its base position x, y and orientation are kept): the base height
    /// is chosen so that the lowest sole corner (or, without soles, the
    /// lowest point of any geometry) touches the ground (`z = 0` without one).
    /// A fixed base has nothing to place: the posture is returned as given
    /// (normalized).
    pub fn standing_configuration(&mut self, posture: &[f64]) -> Result<Vec<f64>, SimError> {
        if posture.len() != self.model.nq {
            return Err(SimError::WrongSize {
                what: "posture",
                got: posture.len(),
                expected: self.model.nq,
            });
        }
        let mut q = posture.to_vec();
        strata_model::normalize(&self.model, &mut q);
        if !self.floating {
            return Ok(q);
        }
        strata_model::forward_kinematics(&self.model, &mut self.data, &q);
        let ground = self.world.ground.unwrap_or(0.0);
        let mut lowest = f64::INFINITY;
        let has_soles = self
            .points
            .iter()
            .any(|p| matches!(p.geometry, Geometry::SoleCorner { .. }));
        for p in &self.points {
            if has_soles && !matches!(p.geometry, Geometry::SoleCorner { .. }) {
                continue;
            }
            lowest = lowest.min(self.data.world_from_body[p.body].act_point(&p.local).z());
        }
        if !has_soles {
            for c in &self.capsules {
                let x = &self.data.world_from_body[c.body];
                lowest = lowest
                    .min(x.act_point(&c.a).z() - c.radius)
                    .min(x.act_point(&c.b).z() - c.radius);
            }
        }
        if !lowest.is_finite() {
            return Err(SimError::UnsupportedModel {
                reason: "the robot has no collision geometry to stand on".into(),
            });
        }
        q[2] += ground - lowest;
        Ok(q)
    }

    /// Places the robot at rest on the ground in `posture` (see
    /// [`Simulator::standing_configuration`]; a fixed base at rest in
    /// `posture`) and returns the configuration.
    pub fn stand(&mut self, posture: &[f64]) -> Result<Vec<f64>, SimError> {
        let q = self.standing_configuration(posture)?;
        let v = vec![0.0; self.model.nv];
        self.set_state(&q, &v)?;
        Ok(q)
    }

    /// Applies a wrench (world axes; `force` at the origin of `link`, plus
    /// `torque`) from now on for `duration` seconds.
    pub fn push(
        &mut self,
        link: &str,
        force: [f64; 3],
        torque: [f64; 3],
        duration: f64,
    ) -> Result<(), SimError> {
        let now = self.time();
        self.schedule_push(link, force, torque, None, now, duration)
    }

    /// Applies `force` (world axes) at `point` (link frame; `None` for the
    /// link origin) plus a pure `torque` (world axes), during
    /// `[start, start + duration)` of simulated time.
    pub fn schedule_push(
        &mut self,
        link: &str,
        force: [f64; 3],
        torque: [f64; 3],
        point: Option<[f64; 3]>,
        start: f64,
        duration: f64,
    ) -> Result<(), SimError> {
        let f = self
            .model
            .frame_id(link)
            .ok_or_else(|| SimError::UnknownLink {
                name: link.to_string(),
            })?;
        let frame = &self.model.frames[f.0];
        let Some(body) = frame.body else {
            return Err(SimError::UnknownLink {
                name: format!("{link} (welded to the world)"),
            });
        };
        let p = point.unwrap_or([0.0; 3]);
        if !force.iter().chain(&torque).chain(&p).all(|x| x.is_finite())
            || !start.is_finite()
            || !duration.is_finite()
        {
            return Err(SimError::NonFinite { what: "push" });
        }
        if duration < 0.0 {
            return Err(SimError::InvalidPush {
                text: link.to_string(),
                reason: "negative duration",
            });
        }
        let now = self.time();
        let slot = self
            .pushes
            .iter()
            .position(|p| !p.active || p.end <= now)
            .ok_or(SimError::TooManyPushes { max: MAX_PUSHES })?;
        self.pushes[slot] = Push {
            active: true,
            body: body.0,
            local_point: frame.body_from_frame.act_point(&Vec3(p)),
            force: Vec3(force),
            torque: Vec3(torque),
            start,
            end: start + duration,
        };
        Ok(())
    }

    /// Removes every pending push.
    pub fn clear_pushes(&mut self) {
        for p in &mut self.pushes {
            p.active = false;
        }
    }

    // ----- the step --------------------------------------------------------

    /// Advances the simulation by one step of `dt` with the torques of the
    /// actuated joints (`nv - 6` for a floating base, `nv` otherwise).
    ///
    /// Torques beyond the URDF effort limits are clamped (counted in the
    /// report and in [`Sensors::clamped_torques`]). On an error the state is
    /// unchanged. Does not allocate.
    pub fn step(&mut self, tau_actuated: &[f64]) -> Result<StepReport, StepError> {
        if tau_actuated.len() != self.n_act {
            return Err(StepError::WrongTorqueCount {
                got: tau_actuated.len(),
                expected: self.n_act,
            });
        }
        if let Some(index) = tau_actuated.iter().position(|t| !t.is_finite()) {
            return Err(StepError::NonFiniteTorque { index });
        }
        let nv = self.model.nv;
        let off = nv - self.n_act;
        let mut clamped = 0;
        self.tau[..off].fill(0.0);
        for (k, &t) in tau_actuated.iter().enumerate() {
            let e = self.effort[off + k];
            let tc = if self.config.torque_limits {
                t.clamp(-e, e)
            } else {
                t
            };
            if tc != t {
                clamped += 1;
            }
            self.tau[off + k] = tc;
        }
        let h = self.config.dt;
        let t_now = self.time();

        let mut integrator = Integrator::SemiImplicitEuler;
        let mut iterations = 0;
        let mut direct = false;
        let rk_mode = self.config.integrator == Integrator::RungeKutta4;
        let mut use_rk4 = false;
        if rk_mode {
            strata_model::forward_kinematics(&self.model, &mut self.data, &self.q);
            self.update_axes();
            self.detect_contacts();
            use_rk4 = self.contacts.is_empty() && !self.joint_rows_needed();
        }
        if use_rk4 {
            integrator = Integrator::RungeKutta4;
            self.external_forces(t_now);
            self.rk4_step(h);
            self.truth.feet.fill(FootWrench::default());
            self.rows.n = 0;
            self.rows.n_contact = 0;
        } else {
            strata_model::crba(&self.model, &mut self.data, &self.q);
            strata_model::nonlinear_effects(&self.model, &mut self.data, &self.q, &self.v);
            self.update_axes();
            self.external_forces(t_now);
            for k in 0..nv {
                self.xd[k] = h * self.damping[k];
            }
            if !strata_model::cholesky_decompose_shifted(&self.model, &mut self.data, &self.xd) {
                return Err(StepError::SingularMassMatrix);
            }
            for k in 0..nv {
                self.v_free[k] = h
                    * (self.tau[k] + self.tau_ext[k]
                        - self.data.nonlinear_effects[k]
                        - self.damping[k] * self.v[k]);
            }
            strata_model::cholesky_lt_solve(&self.model, &self.data, &mut self.v_free);
            for (x, di) in self.v_free.iter_mut().zip(&self.data.factor_inv_d) {
                *x *= di;
            }
            strata_model::cholesky_l_solve(&self.model, &self.data, &mut self.v_free);
            for k in 0..nv {
                self.v_free[k] += self.v[k];
            }
            if !rk_mode {
                self.detect_contacts();
            }
            self.build_rows(h);
            (iterations, direct) = self.solve_rows();
            self.apply_impulses(h);
            self.integrate_positions(h);
        }
        if !self
            .v_next
            .iter()
            .chain(&self.q_next)
            .all(|x| x.is_finite())
        {
            return Err(StepError::Diverged);
        }
        self.update_sensors(h, clamped);
        self.q.copy_from_slice(&self.q_next);
        self.v.copy_from_slice(&self.v_next);
        self.steps += 1;
        self.advance_obstacles(h);
        self.publish_sensors();
        self.last = StepReport {
            time: self.time(),
            contacts: self.contacts.len(),
            dropped_contacts: self.dropped,
            constraint_rows: self.rows.n,
            solver_iterations: iterations,
            direct_solve: direct,
            clamped_torques: clamped,
            integrator,
        };
        Ok(self.last)
    }
}

/// The pieces of [`Simulator::step`].
impl Simulator {
    /// World axis, a point on it and the kind of every DoF, from `data.world_from_body`.
    fn update_axes(&mut self) {
        for (i, b) in self.model.bodies.iter().enumerate() {
            let x = &self.data.world_from_body[i];
            let iv = b.idx_v;
            match b.kind {
                JointKind::Free => {
                    for k in 0..3 {
                        let e = x.rotation.col(k);
                        self.ax_w[iv + k] = e;
                        self.ax_rot[iv + k] = false;
                        self.ax_w[iv + 3 + k] = e;
                        self.ax_o[iv + 3 + k] = x.translation;
                        self.ax_rot[iv + 3 + k] = true;
                    }
                }
                JointKind::Revolute { axis } => {
                    self.ax_w[iv] = x.rotation.mul_vec(&axis);
                    self.ax_o[iv] = x.translation;
                    self.ax_rot[iv] = true;
                }
                JointKind::Prismatic { axis } => {
                    self.ax_w[iv] = x.rotation.mul_vec(&axis);
                    self.ax_rot[iv] = false;
                }
            }
        }
    }

    #[inline(always)]
    fn chain(&self, body: usize) -> &[usize] {
        &self.chain[self.chain_off[body]..self.chain_off[body + 1]]
    }

    /// Linear velocity of world point `p` per unit rate of DoF `k`.
    #[inline(always)]
    fn point_column(&self, k: usize, p: &Vec3) -> Vec3 {
        if self.ax_rot[k] {
            self.ax_w[k].cross(&(*p - self.ax_o[k]))
        } else {
            self.ax_w[k]
        }
    }

    /// Generalized forces of the pushes acting at time `t` into `tau_ext`.
    fn external_forces(&mut self, t: f64) {
        self.tau_ext.fill(0.0);
        let eps = 1e-6 * self.config.dt;
        for i in 0..MAX_PUSHES {
            let p = self.pushes[i];
            if !p.active {
                continue;
            }
            if t + eps >= p.end {
                self.pushes[i].active = false;
                continue;
            }
            if t + eps < p.start {
                continue;
            }
            let point = self.data.world_from_body[p.body].act_point(&p.local_point);
            for idx in self.chain_off[p.body]..self.chain_off[p.body + 1] {
                let k = self.chain[idx];
                let w = self.ax_w[k];
                self.tau_ext[k] += if self.ax_rot[k] {
                    triple(&w, &(point - self.ax_o[k]), &p.force) + w.dot(&p.torque)
                } else {
                    w.dot(&p.force)
                };
            }
        }
    }

    /// Whether some joint needs a limit or friction row this step.
    fn joint_rows_needed(&self) -> bool {
        let h = self.config.dt;
        for k in 0..self.model.nv {
            if self.friction[k] > 0.0 {
                return true;
            }
            if self.config.joint_limits && self.dof_q(k).is_some() {
                let q = self.q[self.dof_q(k).unwrap_or(0)];
                let reach = 2.0 * h * self.v[k].abs() + JOINT_LIMIT_MARGIN;
                if q - self.lower[k] < reach || self.upper[k] - q < reach {
                    return true;
                }
            }
        }
        false
    }

    /// Index in `q` of a joint DoF (`None` for the free-flyer's).
    #[inline]
    fn dof_q(&self, k: usize) -> Option<usize> {
        if self.floating {
            if k < 6 { None } else { Some(k + 1) }
        } else {
            Some(k)
        }
    }

    /// `q_next = q (+) h v_next`.
    fn integrate_positions(&mut self, h: f64) {
        for (d, v) in self.rk.dq.iter_mut().zip(&self.v_next) {
            *d = h * v;
        }
        strata_model::integrate(&self.model, &self.q, &self.rk.dq, &mut self.q_next);
    }

    /// Generalized force of one Runge–Kutta stage: `tau + tau_ext - D v`.
    fn stage_torque(&mut self, use_stage_v: bool) {
        for k in 0..self.model.nv {
            let v = if use_stage_v { self.rk.v[k] } else { self.v[k] };
            self.rk.tau[k] = self.tau[k] + self.tau_ext[k] - self.damping[k] * v;
        }
    }

    /// Classical RK4 on `(q, v)`; configuration stages by `integrate`.
    fn rk4_step(&mut self, h: f64) {
        let nv = self.model.nv;
        // Stage 1 at (q, v).
        self.stage_torque(false);
        strata_model::aba(&self.model, &mut self.data, &self.q, &self.v, &self.rk.tau);
        self.rk.kv.copy_from_slice(&self.v);
        self.rk.ka.copy_from_slice(&self.data.ddq);
        self.rk.v.copy_from_slice(&self.v);
        for (c, w) in [(0.5, 2.0), (0.5, 2.0), (1.0, 1.0)] {
            for k in 0..nv {
                self.rk.dq[k] = c * h * self.rk.v[k];
                self.rk.v[k] = self.v[k] + c * h * self.data.ddq[k];
                self.rk.kv[k] += w * self.rk.v[k];
            }
            strata_model::integrate(&self.model, &self.q, &self.rk.dq, &mut self.rk.q);
            self.stage_torque(true);
            strata_model::aba(
                &self.model,
                &mut self.data,
                &self.rk.q,
                &self.rk.v,
                &self.rk.tau,
            );
            for k in 0..nv {
                self.rk.ka[k] += w * self.data.ddq[k];
            }
        }
        for k in 0..nv {
            self.rk.dq[k] = h / 6.0 * self.rk.kv[k];
            self.v_next[k] = self.v[k] + h / 6.0 * self.rk.ka[k];
        }
        strata_model::integrate(&self.model, &self.q, &self.rk.dq, &mut self.q_next);
    }

    /// Ground-truth sensors of the step from `(q, v)` to `(q_next, v_next)`.
    fn update_sensors(&mut self, h: f64, clamped: usize) {
        let t = &mut self.truth;
        t.time = (self.steps + 1) as f64 * h;
        t.q.copy_from_slice(&self.q_next);
        t.v.copy_from_slice(&self.v_next);
        let g = self.model.gravity;
        if self.floating {
            let r0 = quat_rotation(&self.q[3..7]);
            let r1 = quat_rotation(&self.q_next[3..7]);
            let v0 = r0.mul_vec(&Vec3::new(self.v[0], self.v[1], self.v[2]));
            let v1 = r1.mul_vec(&Vec3::new(self.v_next[0], self.v_next[1], self.v_next[2]));
            let a = (v1 - v0).scale(1.0 / h);
            t.imu.linear_acceleration = r1.tr_mul_vec(&(a - g)).0;
            t.imu.angular_velocity = [self.v_next[3], self.v_next[4], self.v_next[5]];
        } else {
            t.imu.linear_acceleration = (-g).0;
            t.imu.angular_velocity = [0.0; 3];
        }
        let off = self.model.nv - self.n_act;
        t.tau.copy_from_slice(&self.tau[off..]);
        t.clamped_torques = clamped;
        for (s, out) in self.soles.iter().zip(t.feet.iter_mut()) {
            *out = FootWrench::default();
            if s.body != usize::MAX {
                out.center = self.data.world_from_body[s.body].act_point(&s.center).0;
            }
        }
        for c in &self.contacts {
            if let Geometry::SoleCorner { sole, .. } = c.geometry {
                let out = &mut t.feet[sole];
                let f = Vec3(c.force);
                let m = (Vec3(c.point) - Vec3(out.center)).cross(&f);
                for k in 0..3 {
                    out.force[k] += f.0[k];
                    out.torque[k] += m.0[k];
                }
                if c.normal_force() > 0.0 {
                    out.active_corners += 1;
                }
            }
        }
        self.update_sole_axes();
        self.truth.express_feet_locally(&self.world_from_sole);
        self.measure_wrenches(self.time());
    }

    /// Pushes the new measurement into the delay ring, with noise.
    fn publish_sensors(&mut self) {
        let len = self.ring.len();
        self.measured[self.ring_head].copy_from(&self.truth);
        self.measured[self.ring_head].express_feet_locally(&self.world_from_sole);
        let slot = &mut self.ring[self.ring_head];
        slot.copy_from(&self.truth);
        add_noise(
            slot,
            &self.config.noise,
            &self.config.wrench_noise,
            self.floating,
            &mut self.gauss,
        );
        slot.express_feet_locally(&self.world_from_sole);
        self.ring_head = (self.ring_head + 1) % len;
    }

    /// `R_ws` of every sole from `data.world_from_body` (the configuration
    /// the sole centres are placed at); a sole welded to the world keeps
    /// world axes.
    fn update_sole_axes(&mut self) {
        for (r, s) in self.world_from_sole.iter_mut().zip(&self.soles) {
            if s.body != usize::MAX {
                *r = self.data.world_from_body[s.body]
                    .rotation
                    .mul_mat(&s.body_from_sole);
            }
        }
    }

    /// Moves the obstacles along their twists.
    fn advance_obstacles(&mut self, h: f64) {
        for o in &mut self.world.obstacles {
            for k in 0..3 {
                o.position[k] += h * o.linear_velocity[k];
            }
            let w = Vec3(o.angular_velocity);
            if w.norm() > 0.0 {
                let r = Mat3::exp(&w.scale(h)).mul_mat(&quat_rotation(&o.orientation));
                o.orientation = r.to_quaternion();
            }
        }
    }
}
