//! Simulator configuration. Every field has a default (`SimConfig::default()`)
//! and the whole configuration is (de)serializable, unknown fields refused.

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// How the state is advanced over one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Semi-implicit (symplectic) Euler at the velocity level: free velocity
    /// from the dynamics with implicit joint damping, constraint impulses,
    /// then `q+ = q (+) dt v+`. Used for every step with active constraints.
    SemiImplicitEuler,
    /// Classical Runge–Kutta 4 on `(q, v)` (ABA for the accelerations) for
    /// steps with no active constraint row (no contact within the margin, no
    /// joint near a limit, no joint Coulomb friction); other steps fall back
    /// to [`Integrator::SemiImplicitEuler`]. Damping is explicit in this path
    /// and external forces are held constant over the step. Four times the
    /// cost of a free step; conserves energy far better.
    RungeKutta4,
}

/// Contact model parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactParams {
    /// Fraction of the penetration (beyond `slop`) removed per step through
    /// the normal-velocity target (Baumgarte), in `[0, 1]`.
    pub baumgarte: f64,
    /// Penetration (m) left uncorrected, so that resting contacts do not
    /// chatter between touching and separated.
    pub slop: f64,
    /// Contacts are created when the surfaces are closer than this (m).
    /// Separated contacts are speculative: they may close the gap within the
    /// step but not cross it, which keeps fast bodies from tunnelling.
    pub margin: f64,
    /// Relative diagonal regularization of the Delassus matrix
    /// (`W_ii (1 + eps)`), which makes redundant contact sets well posed.
    pub regularization: f64,
    /// The largest separating velocity (m/s) the Baumgarte term asks of a
    /// contact. A deep penetration (an obstacle placed through a body, or
    /// enclosing it) is then pushed out at this speed over many steps
    /// rather than in one: uncapped, a 10 cm penetration asked for 20 m/s
    /// at 1 ms, and a body pierced from two sides was driven apart until
    /// the state diverged (fuzz finding, issue 14 item 6). Resting contacts
    /// (penetrations of a few slops) are far below it.
    pub max_correction_velocity: f64,
    /// How deep (m) a contact point (a sole corner) may be inside an
    /// obstacle before its contact is ignored; a capsule's contacts with an
    /// obstacle are ignored as soon as its axis is inside it. Deeper, the
    /// body is pierced or enclosed: its contacts push its parts out through
    /// opposite faces (a set no velocity satisfies) and the nearest face
    /// flips as it moves; the robot inside a thin box obstacle was
    /// squeezed until its state diverged (fuzz finding, issue 14 item 6).
    /// Such a body passes through the obstacle, as through a ghost, until
    /// it comes out on a side. The ground is a half space with one normal:
    /// its contacts are never ignored.
    pub enclosed_depth: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            baumgarte: 0.2,
            slop: 1e-4,
            margin: 0.01,
            regularization: 1e-6,
            max_correction_velocity: 1.0,
            enclosed_depth: 0.01,
        }
    }
}

/// Parameters of the projected Gauss–Seidel solver.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverParams {
    /// Upper bound on the sweeps per step.
    pub max_iterations: usize,
    /// Stop after a sweep in which no update changed its row's velocity by
    /// more than this (m/s or rad/s): the residual of the velocity
    /// constraints is then of this order.
    pub tolerance: f64,
    /// Start from the previous step's impulses (matched by contact feature).
    pub warm_start: bool,
    /// When the first sweep has not converged, solve the active set it
    /// reached exactly (dense Cholesky of its Delassus block) and keep that
    /// solution if it satisfies every condition. Makes resting contact exact
    /// instead of limited by the sweep tolerance.
    pub direct: bool,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            max_iterations: 100,
            tolerance: 1e-7,
            warm_start: true,
            direct: true,
        }
    }
}

/// Standard deviations of the Gaussian noise added to the measurements (SI
/// units; zero disables). Ground truth is available separately.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorNoise {
    /// Joint positions (rad or m).
    pub joint_position: f64,
    /// Joint velocities (rad/s or m/s).
    pub joint_velocity: f64,
    /// Base position (m), each axis.
    pub base_position: f64,
    /// Base orientation (rad), a random rotation vector in the base frame.
    pub base_orientation: f64,
    /// Base linear velocity (m/s, base frame).
    pub base_linear_velocity: f64,
    /// Base angular velocity (rad/s, base frame).
    pub base_angular_velocity: f64,
    /// IMU angular velocity (rad/s).
    pub gyroscope: f64,
    /// IMU linear acceleration (m/s^2).
    pub accelerometer: f64,
    /// A constant bias added to the IMU angular velocity (rad/s, base frame),
    /// as a MEMS gyroscope has after power-up; zero by default. Deterministic
    /// (no random draw), so that it leaves the noise stream unchanged.
    pub gyroscope_bias: [f64; 3],
    /// A constant bias added to the IMU specific force (m/s^2, base frame);
    /// zero by default, deterministic like `gyroscope_bias`.
    pub accelerometer_bias: [f64; 3],
}

/// Standard deviations of the Gaussian noise on every measured wrench (the
/// soles' and the force sensors'), per axis (zero disables). A field of its
/// own so that configurations written before force sensors keep their
/// meaning and their random stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WrenchNoise {
    /// Force (N), each world axis.
    pub force: f64,
    /// Moment (N m), each world axis.
    pub torque: f64,
}

/// Scale the mass of one link's body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkScale {
    /// A URDF link; the whole moving body it belongs to is scaled.
    pub link: String,
    /// Factor on mass and rotational inertia (positive).
    pub scale: f64,
}

/// Move the centre of mass of one link's body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkOffset {
    /// A URDF link; the whole moving body it belongs to is changed.
    pub link: String,
    /// Offset of the centre of mass in the body frame (m).
    pub offset: [f64; 3],
}

/// A plant that differs from the nominal model: the simulator integrates the
/// modified model while a controller keeps the nominal one. The rotational
/// inertia about the centre of mass is kept (scaled with the mass) when the
/// centre of mass moves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelMismatch {
    /// Factor on every body's mass and inertia.
    pub mass_scale: f64,
    /// Per-link factors, applied after `mass_scale`.
    pub link_mass_scales: Vec<LinkScale>,
    /// Per-link centre-of-mass offsets.
    pub com_offsets: Vec<LinkOffset>,
    /// Every body's mass is also scaled by `1 + u`, `u` uniform in
    /// `[-spread, spread]` (seeded).
    pub random_mass_spread: f64,
    /// Every body's centre of mass also moves by a vector uniform in
    /// `[-r, r]^3` (m, seeded).
    pub random_com_offset: f64,
}

impl Default for ModelMismatch {
    fn default() -> Self {
        ModelMismatch {
            mass_scale: 1.0,
            link_mass_scales: Vec::new(),
            com_offsets: Vec::new(),
            random_mass_spread: 0.0,
            random_com_offset: 0.0,
        }
    }
}

/// Everything that sets how the simulator behaves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Time step (s), in `(0, 0.01]`. Default 1 ms.
    pub dt: f64,
    /// Time integration scheme.
    pub integrator: Integrator,
    /// Coulomb friction coefficient between the robot and the world (and
    /// between links), unless an obstacle sets its own.
    pub friction: f64,
    /// Contact model.
    pub contact: ContactParams,
    /// Constraint solver.
    pub solver: SolverParams,
    /// Joint position limits as hard stops.
    pub joint_limits: bool,
    /// Clamp commanded torques to the URDF effort limits.
    pub torque_limits: bool,
    /// Contacts between the capsule pairs listed in the collision file.
    pub self_collision: bool,
    /// Viscous damping (N m s/rad or N s/m) of every joint, replacing the
    /// URDF `<dynamics damping>` when set. Integrated implicitly.
    pub joint_damping: Option<f64>,
    /// Coulomb friction torque (N m or N) of every joint, replacing the URDF
    /// `<dynamics friction>` when set.
    pub joint_friction: Option<f64>,
    /// At most this many contacts per step; further ones are dropped (and counted).
    pub max_contacts: usize,
    /// Measurement noise.
    pub noise: SensorNoise,
    /// Noise on the measured wrenches (soles and force sensors).
    pub wrench_noise: WrenchNoise,
    /// Measurements are delivered this many steps late.
    pub sensor_delay_steps: usize,
    /// Simulate a plant that differs from the model given.
    pub mismatch: Option<ModelMismatch>,
    /// Seed of the noise (and of the random mismatch).
    pub seed: u64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt: 1e-3,
            integrator: Integrator::SemiImplicitEuler,
            friction: 0.8,
            contact: ContactParams::default(),
            solver: SolverParams::default(),
            joint_limits: true,
            torque_limits: true,
            self_collision: true,
            joint_damping: None,
            joint_friction: None,
            max_contacts: 64,
            noise: SensorNoise::default(),
            wrench_noise: WrenchNoise::default(),
            sensor_delay_steps: 0,
            mismatch: None,
            seed: 0,
        }
    }
}

impl SimConfig {
    /// These settings with the sensors of a typical humanoid's hardware
    /// (`strata simulator --hardware-like`): encoders at 0.1 mrad and 5
    /// mrad/s, a gyroscope at 2 mrad/s with a (0.01, -0.008, 0.006) rad/s
    /// bias, an accelerometer at 0.05 m/s^2 with a (0.02, -0.015, 0.01)
    /// m/s^2 bias, wrenches at 2 N and 0.1 N m, every measurement 2 steps
    /// late. The other noise fields (the base's, which hardware does not
    /// measure) are left as they are.
    pub fn with_hardware_sensors(mut self) -> Self {
        self.noise.joint_position = 1e-4;
        self.noise.joint_velocity = 5e-3;
        self.noise.gyroscope = 2e-3;
        self.noise.accelerometer = 0.05;
        self.noise.gyroscope_bias = [0.01, -0.008, 0.006];
        self.noise.accelerometer_bias = [0.02, -0.015, 0.01];
        self.wrench_noise.force = 2.0;
        self.wrench_noise.torque = 0.1;
        self.sensor_delay_steps = 2;
        self
    }

    /// Checks ranges; every error names the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &'static str, reason: &str| {
            Err(SimError::InvalidConfig {
                field,
                reason: reason.to_string(),
            })
        };
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.01) {
            return bad("dt", "must be in (0, 0.01] s");
        }
        if !nonneg(self.friction) {
            return bad("friction", "must be finite and non-negative");
        }
        let c = &self.contact;
        if !(c.baumgarte.is_finite() && (0.0..=1.0).contains(&c.baumgarte)) {
            return bad("contact.baumgarte", "must be in [0, 1]");
        }
        if !(c.max_correction_velocity.is_finite() && c.max_correction_velocity > 0.0) {
            return bad(
                "contact.max_correction_velocity",
                "must be finite and positive",
            );
        }
        if !(c.enclosed_depth.is_finite() && c.enclosed_depth > 0.0) {
            return bad("contact.enclosed_depth", "must be finite and positive");
        }
        if !nonneg(c.slop) {
            return bad("contact.slop", "must be finite and non-negative");
        }
        if !nonneg(c.margin) {
            return bad("contact.margin", "must be finite and non-negative");
        }
        if !nonneg(c.regularization) {
            return bad("contact.regularization", "must be finite and non-negative");
        }
        if self.solver.max_iterations == 0 {
            return bad("solver.max_iterations", "must be at least 1");
        }
        if !nonneg(self.solver.tolerance) {
            return bad("solver.tolerance", "must be finite and non-negative");
        }
        if self.joint_damping.is_some_and(|d| !nonneg(d)) {
            return bad("joint_damping", "must be finite and non-negative");
        }
        if self.joint_friction.is_some_and(|f| !nonneg(f)) {
            return bad("joint_friction", "must be finite and non-negative");
        }
        if self.max_contacts == 0 {
            return bad("max_contacts", "must be at least 1");
        }
        let n = &self.noise;
        for (field, x) in [
            ("noise.joint_position", n.joint_position),
            ("noise.joint_velocity", n.joint_velocity),
            ("noise.base_position", n.base_position),
            ("noise.base_orientation", n.base_orientation),
            ("noise.base_linear_velocity", n.base_linear_velocity),
            ("noise.base_angular_velocity", n.base_angular_velocity),
            ("noise.gyroscope", n.gyroscope),
            ("noise.accelerometer", n.accelerometer),
            ("wrench_noise.force", self.wrench_noise.force),
            ("wrench_noise.torque", self.wrench_noise.torque),
        ] {
            if !nonneg(x) {
                return bad(field, "must be finite and non-negative");
            }
        }
        for (field, b) in [
            ("noise.gyroscope_bias", n.gyroscope_bias),
            ("noise.accelerometer_bias", n.accelerometer_bias),
        ] {
            if !b.iter().all(|x| x.is_finite()) {
                return bad(field, "must be finite");
            }
        }
        if self.sensor_delay_steps > 10_000 {
            return bad("sensor_delay_steps", "must be at most 10000");
        }
        if let Some(m) = &self.mismatch {
            if !(m.mass_scale.is_finite() && m.mass_scale > 0.0) {
                return bad("mismatch.mass_scale", "must be finite and positive");
            }
            if !(m.random_mass_spread.is_finite() && (0.0..1.0).contains(&m.random_mass_spread)) {
                return bad("mismatch.random_mass_spread", "must be in [0, 1)");
            }
            if !nonneg(m.random_com_offset) {
                return bad(
                    "mismatch.random_com_offset",
                    "must be finite and non-negative",
                );
            }
            if m.link_mass_scales
                .iter()
                .any(|s| !(s.scale.is_finite() && s.scale > 0.0))
            {
                return bad(
                    "mismatch.link_mass_scales",
                    "every scale must be finite and positive",
                );
            }
            if m.com_offsets
                .iter()
                .any(|o| !o.offset.iter().all(|x| x.is_finite()))
            {
                return bad("mismatch.com_offsets", "every offset must be finite");
            }
        }
        Ok(())
    }
}
