//! Safe magnitudes (issue 14, item 2): the bounds that gains, goals and
//! feed-forwards are checked against, derived from the robot model and the
//! loop period.
//!
//! # Discrete stability of the task laws
//!
//! Every motion law of the hierarchy is, per row, a PD on an error `e`:
//! `a* = -Kp e - Kd ė` (the PD and hybrid motion rows with `Kp`, `Kd`; the
//! impedance law with `Kp / M_des`, `Kd / M_des`; postures and constraints
//! with their first entries). The controller computes `a*` once a period
//! `dt` and the plant holds it until the next one. Two discretisations of
//! that loop matter, the simulator's semi-implicit Euler and the exact
//! zero-order hold of a continuous plant (its RK4 integrator, a real robot).
//!
//! Semi-implicit Euler, `ė+ = ė + dt a*`, `e+ = e + dt ė+`:
//! `[e+, ė+] = [[1 - Kp dt², dt (1 - Kd dt)], [-Kp dt, 1 - Kd dt]] [e, ė]`,
//! trace `T = 2 - Kp dt² - Kd dt`, determinant `D = 1 - Kd dt`. By Jury's
//! test (`|D| < 1`, `1 - T + D > 0`, `1 + T + D > 0`) the loop is stable
//! iff `0 < Kd dt < 2`, `Kp > 0` and `Kp dt² + 2 Kd dt < 4`.
//!
//! Zero-order hold, `e+ = e + dt ė + dt²/2 a*`, `ė+ = ė + dt a*`:
//! `T = 2 - Kp dt²/2 - Kd dt`, `D = 1 - Kd dt + Kp dt²/2`; stable iff
//! `Kd dt < 2` and `Kp dt < 2 Kd` (`D < 1`: a sampled spring adds energy
//! each period unless the damping takes it out; with `Kd = 0` every
//! stiffness is unstable).
//!
//! The bounds keep a gain margin of [`GAIN_MARGIN`] = 2 on top: the loop
//! must stay stable with its gains doubled, because the hierarchy
//! realises `a*` through the model's inertias (`Lambda*`), and a plant
//! lighter than its model (a payload dropped, links' inertias off) scales
//! the gains it feels. So, for every row with `Kp` or `Kd` positive:
//!
//! - `Kd dt < 1`;
//! - `Kp dt² + 2 Kd dt < 2`;
//! - `Kp dt < 2 Kd` (homogeneous in the gains: the margin leaves it as is).
//!
//! `Kp = Kd = 0` (feed-forward only) is accepted: nothing is fed back.
//! `crates/control/tests/magnitudes.rs` simulates the scalar closed loop
//! for both discretisations and checks that accepted gains decay.
//!
//! The hybrid law's force rows command `f_d + k_f (f_d - f_m)`; in a stiff
//! contact the measured force is last period's command, so the force error
//! follows `e+ = -k_f e`: stable iff `k_f < 1`, and with the gain margin
//! `force_gain < 0.5`.
//!
//! # Caps from the model
//!
//! With `m` the robot's mass (at least [`MIN_MASS`]), `g` = [`GRAVITY`] and
//! `L` its reach (the farthest frame from the root at the neutral
//! configuration, at least [`MIN_REACH`]):
//!
//! | quantity | cap |
//! |---|---|
//! | task force, `max_force`, force and measured-force goals, linear rows | [`FORCE_CAP_IN_WEIGHTS`] `m g` (N) |
//! | their angular rows | `10 m g L` (N m) |
//! | feed-forward acceleration, linear rows | [`ACCELERATION_CAP_IN_G`] `g` (m/s²) |
//! | angular rows | `10 g / L` (rad/s²) |
//! | velocity goal, linear rows | `sqrt(2 · 10 g · L)` (m/s): the speed reached from rest at the acceleration cap over the reach |
//! | angular rows | that over `L` (rad/s) |
//!
//! | position goal (a frame's point, the centre of mass) | [`WORKSPACE`] from the world origin (m) |
//! | posture goal of a joint without position limits | [`MAX_POSTURE`] (rad or m) |
//!
//! | obstacle size (a radius, a half extent, half a capsule's length) | [`MAX_OBSTACLE_SIZE`] (m) |
//! | obstacle placement (a centre, a capsule's ends) | [`WORKSPACE`] from the world origin (m) |
//! | obstacle velocity | the linear velocity cap (m/s) |
//! | obstacle angular velocity | the angular velocity cap (rad/s) |
//!
//! | a primitive's point in its frame (`offset` of a position, pose or point contact) | [`MAX_OFFSET`] from the frame origin (m) |
//! | a support's Coulomb friction coefficient | [`MIN_FRICTION`] to [`MAX_FRICTION`] |
//!
//! The position and posture caps keep every PD error finite and small
//! enough that `Kp e` (with `Kp dt² < 2`, at most `2 / dt²`) and the
//! velocity cap's `|Kp / Kd e|` stay many orders of magnitude from
//! overflow: a goal at 1e308 m was finite but its `Kp e` was not. The
//! workspace is absolute rather than relative to the robot so that the
//! check needs no state; it is [`strata_model::urdf_bounds::MAX_LENGTH`],
//! the largest length a URDF may give.
//!
//! A frame offset is a fixed joint that the behaviour adds to the robot,
//! so it takes the bound of a URDF joint origin: an offset of 1e300 m was
//! finite, but the point's Jacobian, velocity and `Kp e` were not, and the
//! first cycle's torques were non-finite. The friction coefficient scales
//! the rows of the friction cones and divides the contact margin: outside
//! its range (real contacts lie between about 0.05, wet ice, and 2, rubber
//! on a rough floor), `mu f_z` overflows or underflows.
//!
//! A primitive's `max_force` left infinite (`Gains::default()`, a wire
//! `null`) is the force cap, so that every task has a finite one.

use strata_model::spatial::Vec3;
use strata_model::{Data, Model, Shape, forward_kinematics};

use crate::error::ControlError;
use crate::spec::{Gains, Goal, Law, PrimitiveKind};

/// The period the bounds assume until [`crate::Controller::set_period`]
/// says otherwise: 1 ms, the controller service's default rate of 1 kHz.
pub const DEFAULT_PERIOD: f64 = 1e-3;
/// The factor by which accepted gains may be multiplied and still give a
/// stable discrete loop (see the module docs).
pub const GAIN_MARGIN: f64 = 2.0;
/// Standard gravity (m/s²), the unit of the weight and acceleration caps.
pub const GRAVITY: f64 = 9.81;
/// The force cap in robot weights.
pub const FORCE_CAP_IN_WEIGHTS: f64 = 10.0;
/// The acceleration cap in `g`.
pub const ACCELERATION_CAP_IN_G: f64 = 10.0;
/// The smallest mass (kg) the force cap is computed from, so that a model
/// of near-massless links still takes forces.
pub const MIN_MASS: f64 = 1.0;
/// The smallest reach (m) the caps are computed from.
pub const MIN_REACH: f64 = 0.1;

/// The farthest a position goal may be from the world origin (m).
pub const WORKSPACE: f64 = strata_model::urdf_bounds::MAX_LENGTH;
/// The largest posture goal of a joint without position limits (a
/// continuous joint), rad or m.
pub const MAX_POSTURE: f64 = strata_model::urdf_bounds::MAX_ANGLE;

/// The farthest a primitive's point may be from its frame's origin (m):
/// the `offset` of a position, pose or point-contact primitive, bounded as
/// a URDF joint origin is ([`strata_model::urdf_bounds::MAX_LENGTH`]).
pub const MAX_OFFSET: f64 = strata_model::urdf_bounds::MAX_LENGTH;
/// The smallest Coulomb friction coefficient of a support, a fifth of wet
/// ice's.
pub const MIN_FRICTION: f64 = 0.01;
/// The largest Coulomb friction coefficient of a support, five times
/// rubber's on a rough floor.
pub const MAX_FRICTION: f64 = 10.0;

/// The largest obstacle (m): a sphere's or capsule's radius, a box's half
/// extent, half a capsule's length. Room-sized obstacles (walls, tables,
/// a floor) fit; a box 2 km across that encloses the robot does not.
pub const MAX_OBSTACLE_SIZE: f64 = 100.0;

/// Why `shape` is beyond [`MAX_OBSTACLE_SIZE`] or placed beyond
/// [`WORKSPACE`], as `(field, reason)`; `None` when within. The shape's
/// own validity (finite, non-negative sizes) is checked first, by the
/// caller.
pub fn obstacle_out_of_bounds(shape: &Shape) -> Option<(&'static str, String)> {
    let far = |field: &'static str, p: &Vec3| {
        let d = p.x().hypot(p.y()).hypot(p.z());
        (d > WORKSPACE).then(|| {
            (
                field,
                format!(
                    "it is {d} m from the world origin, beyond the workspace bound of {WORKSPACE} m"
                ),
            )
        })
    };
    let big = |field: &'static str, x: f64| {
        (x > MAX_OBSTACLE_SIZE).then(|| {
            (
                field,
                format!("{x} m is beyond the obstacle size bound of {MAX_OBSTACLE_SIZE} m"),
            )
        })
    };
    match shape {
        Shape::Sphere { center, radius } => {
            far("center", center).or_else(|| big("radius", *radius))
        }
        Shape::Capsule { a, b, radius } => far("a", a)
            .or_else(|| far("b", b))
            .or_else(|| big("radius", *radius))
            .or_else(|| big("half length", 0.5 * (*b - *a).norm())),
        Shape::Box {
            center,
            half_extents,
            ..
        } => far("center", center)
            .or_else(|| half_extents.0.iter().find_map(|x| big("half_extents", *x))),
    }
}

/// Why a primitive kind's numbers are beyond their bounds, as `(field,
/// reason)`: an `offset` farther than [`MAX_OFFSET`] from its frame, a
/// `friction` outside [`MIN_FRICTION`, `MAX_FRICTION`]; `None` when within.
/// Non-finite offsets are left to the caller's finiteness check (they are
/// `non_finite`, not out of range); a non-finite friction is out of range.
pub fn kind_out_of_bounds(kind: &PrimitiveKind) -> Option<(&'static str, String)> {
    let far = |offset: &[f64; 3]| {
        // hypot: the squares of a finite offset may overflow.
        let d = offset[0].hypot(offset[1]).hypot(offset[2]);
        (d.is_finite() && d > MAX_OFFSET).then(|| {
            (
                "offset",
                format!(
                    "the point is {d} m from its frame, beyond the offset bound of {MAX_OFFSET} m"
                ),
            )
        })
    };
    let friction = |mu: f64| {
        (!(MIN_FRICTION..=MAX_FRICTION).contains(&mu)).then(|| {
            (
                "friction",
                format!(
                    "{mu} is out of range: a friction coefficient must be within [{MIN_FRICTION}, {MAX_FRICTION}]"
                ),
            )
        })
    };
    match kind {
        PrimitiveKind::Position { offset, .. } | PrimitiveKind::Pose { offset, .. } => far(offset),
        PrimitiveKind::PointContact {
            offset,
            friction: mu,
            ..
        } => far(offset).or_else(|| friction(*mu)),
        PrimitiveKind::Foot { friction: mu, .. } => friction(*mu),
        PrimitiveKind::Orientation { .. }
        | PrimitiveKind::CenterOfMass { .. }
        | PrimitiveKind::JointPosture { .. }
        | PrimitiveKind::EffortPosture { .. }
        | PrimitiveKind::SymmetryPosture { .. }
        | PrimitiveKind::JointLimits { .. }
        | PrimitiveKind::Obstacles { .. }
        | PrimitiveKind::SelfCollision { .. } => None,
    }
}

/// The bounds of one robot at one loop period (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// The loop period `dt` (s).
    pub period: f64,
    /// The robot's reach `L` (m).
    pub reach: f64,
    /// Largest force on a linear row (N).
    pub force: f64,
    /// Largest moment on an angular row (N m).
    pub moment: f64,
    /// Largest feed-forward acceleration of a linear row (m/s²).
    pub acceleration: f64,
    /// Largest feed-forward acceleration of an angular row (rad/s²).
    pub angular_acceleration: f64,
    /// Largest velocity goal of a linear row (m/s).
    pub velocity: f64,
    /// Largest velocity goal of an angular row (rad/s).
    pub angular_velocity: f64,
    /// Largest distance of a position goal from the world origin (m).
    pub workspace: f64,
    /// Largest posture goal of a joint without position limits.
    pub posture: f64,
}

impl Bounds {
    /// The bounds of `model` at `period`, which must be finite and > 0.
    pub fn new(model: &Model, period: f64) -> Result<Bounds, ControlError> {
        check_period(period)?;
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, &model.neutral());
        let root = data
            .world_from_body
            .first()
            .map_or(strata_model::spatial::Vec3::ZERO, |x| x.translation);
        let reach = data
            .world_from_frame
            .iter()
            .map(|x| (x.translation - root).norm())
            .fold(MIN_REACH, f64::max);
        let force = FORCE_CAP_IN_WEIGHTS * model.total_mass().max(MIN_MASS) * GRAVITY;
        let acceleration = ACCELERATION_CAP_IN_G * GRAVITY;
        let velocity = (2.0 * acceleration * reach).sqrt();
        Ok(Bounds {
            period,
            reach,
            force,
            moment: force * reach,
            acceleration,
            angular_acceleration: acceleration / reach,
            velocity,
            angular_velocity: velocity / reach,
            workspace: WORKSPACE,
            posture: MAX_POSTURE,
        })
    }

    /// The same robot at another period.
    pub(crate) fn at_period(&self, period: f64) -> Result<Bounds, ControlError> {
        check_period(period)?;
        Ok(Bounds { period, ..*self })
    }

    /// The loop rate `1 / dt` (Hz).
    pub fn rate(&self) -> f64 {
        1.0 / self.period
    }

    /// Checks `gains` of primitive `name` under `law` against the bounds
    /// and returns them with an infinite `max_force` set to the force cap.
    /// The gains' own ranges (finite, non-negative) are checked first, by
    /// the caller.
    pub(crate) fn gains(&self, name: &str, law: &Law, g: &Gains) -> Result<Gains, ControlError> {
        let bad = |field: &'static str, reason: String| ControlError::OutOfRange {
            primitive: name.to_string(),
            field,
            reason,
        };
        let impedance = matches!(law, Law::Impedance);
        for i in 0..6 {
            let (kp, kd) = if impedance {
                (g.stiffness[i] / g.inertia[i], g.damping[i] / g.inertia[i])
            } else {
                (g.stiffness[i], g.damping[i])
            };
            if let Err((field, reason)) = self.stable(kp, kd) {
                let row = if g.stiffness.iter().all(|x| *x == g.stiffness[0])
                    && g.damping.iter().all(|x| *x == g.damping[0])
                {
                    String::new()
                } else {
                    format!(" (row {i})")
                };
                let law = if impedance {
                    format!(
                        " (impedance: Kp and Kd are stiffness and damping over the inertia {})",
                        g.inertia[i]
                    )
                } else {
                    String::new()
                };
                return Err(bad(field, format!("{reason}{row}{law}")));
            }
        }
        if g.force_gain >= 0.5 {
            return Err(bad(
                "force_gain",
                format!(
                    "force gain {} is unstable in a stiff contact: the force error follows e+ = -k_f e, so k_f must stay below 1, and below 0.5 with the gain margin of {GAIN_MARGIN}",
                    g.force_gain
                ),
            ));
        }
        let mut out = *g;
        if g.max_force.is_infinite() {
            out.max_force = self.force;
        } else if g.max_force > self.force {
            return Err(bad(
                "max_force",
                format!(
                    "{} N is beyond the robot's force cap of {} N ({FORCE_CAP_IN_WEIGHTS} times its weight); null means that cap",
                    g.max_force,
                    shown(self.force)
                ),
            ));
        }
        Ok(out)
    }

    /// Whether the scalar loop `a* = -Kp e - Kd ė` is stable at this period
    /// with the gain margin; on refusal, the field at fault and why.
    fn stable(&self, kp: f64, kd: f64) -> Result<(), (&'static str, String)> {
        let dt = self.period;
        let hz = shown(self.rate());
        let m = GAIN_MARGIN;
        if m * kd * dt >= 2.0 {
            return Err((
                "damping",
                format!(
                    "damping {kd} is unstable at {hz} Hz: Kd dt must stay below {} (the bound 2 over the gain margin {m}); largest damping: {}",
                    2.0 / m,
                    shown(2.0 / (m * dt))
                ),
            ));
        }
        if m * (kp * dt * dt + 2.0 * kd * dt) >= 4.0 {
            return Err((
                "stiffness",
                format!(
                    "stiffness {kp} is unstable at {hz} Hz: Kp dt^2 + 2 Kd dt must stay below {} (the bound 4 over the gain margin {m}); largest stiffness with this damping: {}",
                    4.0 / m,
                    shown((4.0 / m - 2.0 * kd * dt) / (dt * dt))
                ),
            ));
        }
        if kp > 0.0 && kp * dt >= 2.0 * kd {
            return Err((
                "damping",
                format!(
                    "damping {kd} leaves stiffness {kp} undamped at {hz} Hz: a sampled spring needs Kd > Kp dt / 2; smallest damping with this stiffness: {}",
                    shown(kp * dt / 2.0)
                ),
            ));
        }
        Ok(())
    }

    /// Checks the magnitudes of a task goal's position, velocity,
    /// feed-forward acceleration, force and measured force against the caps.
    pub(crate) fn goal(&self, name: &str, goal: &Goal) -> Result<(), ControlError> {
        if let Some(p) = &goal.position {
            // hypot: the squares of a finite goal may overflow.
            let norm = p[0].hypot(p[1]).hypot(p[2]);
            if norm > self.workspace {
                return Err(ControlError::OutOfRange {
                    primitive: name.to_string(),
                    field: "position",
                    reason: format!(
                        "it is {norm} m from the world origin, beyond the workspace bound of {} m",
                        shown(self.workspace)
                    ),
                });
            }
        }
        for (field, values, linear, angular, unit) in [
            (
                "velocity",
                &goal.velocity,
                self.velocity,
                self.angular_velocity,
                ["m/s", "rad/s"],
            ),
            (
                "acceleration",
                &goal.acceleration,
                self.acceleration,
                self.angular_acceleration,
                ["m/s^2", "rad/s^2"],
            ),
            ("force", &goal.force, self.force, self.moment, ["N", "N m"]),
            (
                "measured_force",
                &goal.measured_force,
                self.force,
                self.moment,
                ["N", "N m"],
            ),
        ] {
            let Some(v) = values else { continue };
            for (block, cap, unit) in [(0, linear, unit[0]), (1, angular, unit[1])] {
                let part = &v[3 * block..3 * block + 3];
                let norm = part.iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm > cap {
                    let what = if block == 0 { "linear" } else { "angular" };
                    return Err(ControlError::OutOfRange {
                        primitive: name.to_string(),
                        field,
                        reason: format!(
                            "its {what} part has norm {norm} {unit}, beyond the robot's cap of {} {unit}",
                            shown(cap)
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

/// `x` rounded to 6 significant digits, for a bound in a message
/// (`1960000`, not `1959999.9999999998`).
fn shown(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let k = x.abs().log10().floor() as i32 - 5;
    if k >= 0 {
        let p = 10f64.powi(k);
        (x / p).round() * p
    } else {
        let p = 10f64.powi(-k);
        (x * p).round() / p
    }
}

/// A loop period: finite and > 0.
fn check_period(period: f64) -> Result<(), ControlError> {
    if period.is_finite() && period > 0.0 {
        Ok(())
    } else {
        Err(ControlError::OutOfRange {
            primitive: "controller".into(),
            field: "period",
            reason: format!("{period} s: the loop period must be finite and > 0"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(offset: [f64; 3]) -> PrimitiveKind {
        PrimitiveKind::Pose {
            frame: "r_wrist".into(),
            offset,
            axes: [true; 6],
        }
    }

    fn foot(friction: f64) -> PrimitiveKind {
        PrimitiveKind::Foot {
            sole: "left_foot".into(),
            friction,
        }
    }

    #[test]
    fn an_offset_beyond_max_offset_is_out_of_bounds_and_names_the_bound() {
        let (field, reason) = kind_out_of_bounds(&pose([0.0, 0.0, -1e300])).unwrap();
        assert_eq!(field, "offset");
        assert!(reason.contains("1000 m"), "{reason}");
        // The norm, not each coordinate: 800 m on two axes is 1131 m away.
        assert!(kind_out_of_bounds(&pose([800.0, 0.0, 800.0])).is_some());
        // hypot: a norm whose squares overflow is still measured.
        assert!(kind_out_of_bounds(&pose([1e200, 1e200, 0.0])).is_some());
        assert_eq!(kind_out_of_bounds(&pose([0.0, 0.0, -MAX_OFFSET])), None);
        assert_eq!(kind_out_of_bounds(&pose([0.0, 0.0, -0.12])), None);
        // Non-finite offsets are the finiteness check's.
        assert_eq!(kind_out_of_bounds(&pose([f64::NAN, 0.0, 0.0])), None);
        let point = PrimitiveKind::PointContact {
            frame: "r_wrist".into(),
            offset: [2e3, 0.0, 0.0],
            friction: 0.5,
        };
        assert_eq!(kind_out_of_bounds(&point).unwrap().0, "offset");
    }

    #[test]
    fn a_friction_outside_its_range_is_out_of_bounds() {
        for mu in [
            0.0,
            -1.0,
            1e-300,
            0.009,
            10.5,
            1e300,
            f64::INFINITY,
            f64::NAN,
        ] {
            let (field, reason) = kind_out_of_bounds(&foot(mu)).expect("out of range");
            assert_eq!(field, "friction");
            assert!(reason.contains("[0.01, 10]"), "{reason}");
        }
        for mu in [MIN_FRICTION, 0.6, MAX_FRICTION] {
            assert_eq!(kind_out_of_bounds(&foot(mu)), None, "{mu}");
        }
    }
}
