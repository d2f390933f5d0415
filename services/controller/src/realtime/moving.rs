//! The world obstacles as the loop keeps them between updates: each moves
//! with its velocity (given on the wire, or estimated from successive
//! updates) and turns with its angular velocity (given on the wire), so
//! that a steadily moving obstacle arrives at its next update where the
//! controller already has it, and the constraint sees no jump.
//!
//! - A velocity or angular velocity given with an obstacle is used as
//!   given: the velocity of its reference point (a sphere's or box's
//!   centre, a capsule's midpoint) and its angular velocity about it.
//! - An obstacle without a velocity gets an estimate from the finite
//!   difference `(p_k - p_{k-1}) / (t_k - t_{k-1})` of its reference point
//!   between its last two updates, by the loop time at which the loop took
//!   them, smoothed ([`SMOOTHING`]) and capped ([`ESTIMATE_CAP`]). This
//!   needs the same body at the same index (same kind and size, and the
//!   same orientation unless the update gives an angular velocity, which
//!   explains the turn) and two updates at most [`ESTIMATE_GAP`] apart;
//!   otherwise the obstacle is at rest. Updates closer than [`MIN_GAP`]
//!   keep the previous estimate.
//! - An obstacle without an angular velocity does not turn: no angular
//!   velocity is estimated. A box's orientation from successive updates
//!   is ambiguous up to its symmetries (a sender may report a cube turned
//!   by 90 degrees as another orientation), and a capsule's turn about its
//!   own axis cannot be seen, so an estimate would be neither cheap nor
//!   robust.
//! - Between updates each obstacle is turned by `w (t - t_k)` about its
//!   reference point and translated by `v (t - t_k)`
//!   ([`strata_control::geometry::moved`]: a box's orientation, a
//!   capsule's ends about its midpoint; a sphere only translates) for at
//!   most [`EXTRAPOLATION`] after its update; after that it stands still
//!   (velocities 0) until the next update.
//! - An update of the same body that lands within [`BLEND_LIMIT`] of where
//!   the loop already has it does not move it there at once: the
//!   difference in position and in velocity is blended out over
//!   [`BLEND`] with a cubic (Hermite) correction of its reference point,
//!   so that the obstacle's position and velocity, and with them the
//!   constraint's torques, stay continuous. This is what keeps sparse
//!   updates without a velocity from stepping the torques: the first of
//!   them finds the obstacle at rest and a whole update interval behind.
//!   A farther jump is a new placement and is taken at once, so an
//!   obstacle put close to the robot is never held back.
//!
//! Everything is in loop time, so a replay moves the obstacles as the run
//! did. Allocation-free.

use strata_control::geometry::{moved, reference_point};
use strata_control::{MAX_OBSTACLES, Shape};
use strata_model::spatial::Vec3;

/// Updates further apart than this (s) give no velocity estimate.
pub const ESTIMATE_GAP: f64 = 0.5;

/// How long after its last update (s) an obstacle keeps moving.
pub const EXTRAPOLATION: f64 = 0.2;

/// Updates closer than this (s) keep the previous estimate: the loop's
/// arrival times jitter by a cycle or more.
pub const MIN_GAP: f64 = 0.005;

/// Time constant (s) of the estimate's smoothing: each update moves it
/// toward the finite difference by `min(1, gap / SMOOTHING)`, so that one
/// update that arrived late does not throw it.
pub const SMOOTHING: f64 = 0.1;

/// The largest estimated speed (m/s).
pub const ESTIMATE_CAP: f64 = 2.0;

/// How long (s) the correction toward an update takes.
pub const BLEND: f64 = 0.1;

/// The largest jump (m) of an update that is blended in; a farther one is
/// taken at once.
pub const BLEND_LIMIT: f64 = 0.05;

/// The correction `c(tau)` of a reference point `tau` after an update, and
/// its rate: the cubic with `c(0) = c0`, `c'(0) = d0` and `c(BLEND) =
/// c'(BLEND) = 0`; zero after [`BLEND`].
fn correction(c0: Vec3, d0: Vec3, tau: f64) -> (Vec3, Vec3) {
    if tau >= BLEND {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let s = tau / BLEND;
    let (h00, h10) = (1.0 + s * s * (2.0 * s - 3.0), s * (1.0 - s) * (1.0 - s));
    let (dh00, dh10) = (6.0 * s * (s - 1.0), (3.0 * s - 1.0) * (s - 1.0));
    (
        c0.scale(h00) + d0.scale(BLEND * h10),
        c0.scale(dh00 / BLEND) + d0.scale(dh10),
    )
}

/// `v` with its norm at most [`ESTIMATE_CAP`].
fn capped(v: Vec3) -> Vec3 {
    let n = v.norm();
    if n > ESTIMATE_CAP {
        v.scale(ESTIMATE_CAP / n)
    } else {
        v
    }
}

const REST: Shape = Shape::Sphere {
    center: Vec3::ZERO,
    radius: 0.0,
};

/// The world obstacles of the last update, their velocities and where
/// they are now.
#[derive(Debug)]
pub(crate) struct MovingObstacles {
    /// As given at the last update.
    given: [Shape; MAX_OBSTACLES],
    velocity: [Vec3; MAX_OBSTACLES],
    angular: [Vec3; MAX_OBSTACLES],
    /// The correction toward the last update at that update, of position
    /// (m) and of velocity (m/s): see [`correction`].
    offset: [Vec3; MAX_OBSTACLES],
    offset_rate: [Vec3; MAX_OBSTACLES],
    n: usize,
    /// Loop time of the last update.
    at: f64,
    /// Where they are at the last [`Self::advance`], and how fast.
    now: [Shape; MAX_OBSTACLES],
    now_velocity: [Vec3; MAX_OBSTACLES],
    now_angular: [Vec3; MAX_OBSTACLES],
}

impl MovingObstacles {
    pub fn new() -> Self {
        MovingObstacles {
            given: [REST; MAX_OBSTACLES],
            velocity: [Vec3::ZERO; MAX_OBSTACLES],
            angular: [Vec3::ZERO; MAX_OBSTACLES],
            offset: [Vec3::ZERO; MAX_OBSTACLES],
            offset_rate: [Vec3::ZERO; MAX_OBSTACLES],
            n: 0,
            at: f64::NEG_INFINITY,
            now: [REST; MAX_OBSTACLES],
            now_velocity: [Vec3::ZERO; MAX_OBSTACLES],
            now_angular: [Vec3::ZERO; MAX_OBSTACLES],
        }
    }

    /// An update at loop time `t`: `shapes`, with the velocities given for
    /// them (`None`: estimate one) and their angular velocities (zero
    /// where absent: not turning). Extra shapes beyond the fixed capacity
    /// are ignored (the host refuses them first).
    pub fn update(&mut self, shapes: &[Shape], given: &[Option<Vec3>], angular: &[Vec3], t: f64) {
        let n = shapes.len().min(MAX_OBSTACLES);
        let gap = t - self.at;
        self.advance(t);
        for i in 0..n {
            let s = shapes[i];
            let w = angular.get(i).copied().unwrap_or(Vec3::ZERO);
            let same = i < self.n && same_body(&self.given[i], &s, w != Vec3::ZERO);
            self.velocity[i] = match given.get(i).copied().flatten() {
                Some(v) => v,
                None if same => {
                    if gap < MIN_GAP {
                        self.velocity[i]
                    } else if gap <= ESTIMATE_GAP {
                        let raw = (reference_point(&s) - reference_point(&self.given[i]))
                            .scale(1.0 / gap);
                        let v = self.velocity[i];
                        capped(v + (raw - v).scale((gap / SMOOTHING).min(1.0)))
                    } else {
                        Vec3::ZERO
                    }
                }
                None => Vec3::ZERO,
            };
            let jump = reference_point(&self.now[i]) - reference_point(&s);
            (self.offset[i], self.offset_rate[i]) = if same && jump.norm() <= BLEND_LIMIT {
                (jump, self.now_velocity[i] - self.velocity[i])
            } else {
                (Vec3::ZERO, Vec3::ZERO)
            };
            self.angular[i] = w;
            self.given[i] = s;
        }
        self.n = n;
        self.at = t;
        self.advance(t);
    }

    /// Whether any obstacle moves, turns or is still being blended toward
    /// its update (so that [`Self::advance`] is worth a cycle).
    pub fn moving(&self) -> bool {
        let n = self.n;
        (self.velocity[..n].iter().chain(&self.angular[..n]))
            .chain(&self.offset[..n])
            .chain(&self.offset_rate[..n])
            .any(|v| *v != Vec3::ZERO)
    }

    /// Moves and turns the obstacles to loop time `t`.
    pub fn advance(&mut self, t: f64) {
        let tau = (t - self.at).max(0.0);
        let elapsed = tau.min(EXTRAPOLATION);
        let still = tau > EXTRAPOLATION;
        for i in 0..self.n {
            let (v, w) = (self.velocity[i], self.angular[i]);
            let (c, dc) = correction(self.offset[i], self.offset_rate[i], tau);
            self.now[i] = moved(&self.given[i], v.scale(elapsed) + c, w.scale(elapsed));
            self.now_velocity[i] = if still { Vec3::ZERO } else { v } + dc;
            self.now_angular[i] = if still { Vec3::ZERO } else { w };
            if tau >= BLEND {
                (self.offset[i], self.offset_rate[i]) = (Vec3::ZERO, Vec3::ZERO);
            }
        }
    }

    /// The obstacles where the last [`Self::advance`] put them.
    pub fn shapes(&self) -> &[Shape] {
        &self.now[..self.n]
    }

    /// Their velocities (their reference points').
    pub fn velocities(&self) -> &[Vec3] {
        &self.now_velocity[..self.n]
    }

    /// Their angular velocities about their reference points.
    pub fn angular_velocities(&self) -> &[Vec3] {
        &self.now_angular[..self.n]
    }
}

/// How far apart (m) a capsule's lengths may be and still be one body's:
/// a sender that turns a capsule's ends rounds their distance.
const SAME_LENGTH: f64 = 1e-9;

/// Whether `b` is `a` moved: same kind and size, and unless `turning`
/// (the update explains a turn), the same orientation.
fn same_body(a: &Shape, b: &Shape, turning: bool) -> bool {
    match (*a, *b) {
        (Shape::Sphere { radius: r, .. }, Shape::Sphere { radius: s, .. }) => r == s,
        (
            Shape::Capsule {
                a: a0,
                b: b0,
                radius: r,
            },
            Shape::Capsule {
                a: a1,
                b: b1,
                radius: s,
            },
        ) => {
            let (axis0, axis1) = (b0 - a0, b1 - a1);
            r == s
                && if turning {
                    (axis0.norm() - axis1.norm()).abs() <= SAME_LENGTH
                } else {
                    axis0 == axis1
                }
        }
        (
            Shape::Box {
                rotation: q,
                half_extents: h,
                ..
            },
            Shape::Box {
                rotation: p,
                half_extents: k,
                ..
            },
        ) => (turning || q == p) && h == k,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_model::spatial::Mat3;

    fn sphere(x: f64, y: f64, z: f64) -> Shape {
        Shape::Sphere {
            center: Vec3::new(x, y, z),
            radius: 0.06,
        }
    }

    fn center(s: &Shape) -> Vec3 {
        reference_point(s)
    }

    #[test]
    fn an_obstacle_without_velocity_moves_at_the_rate_of_its_updates() {
        let mut w = MovingObstacles::new();
        w.update(&[sphere(0.5, -0.6, 1.0)], &[None], &[], 1.0);
        assert!(!w.moving(), "one update gives no velocity");
        // Updates of a steady 0.3 m/s every 20 ms: the estimate converges
        // on it; between updates the sphere moves on, so that the next
        // update lands about where it already is.
        let mut jump = f64::INFINITY;
        for k in 1..=40 {
            let t = 1.0 + 0.02 * f64::from(k);
            w.advance(t);
            let predicted = center(&w.shapes()[0]);
            let y = -0.6 + 0.3 * 0.02 * f64::from(k);
            w.update(&[sphere(0.5, y, 1.0)], &[None], &[], t);
            jump = (center(&w.shapes()[0]) - predicted).norm();
        }
        let v = w.velocities()[0];
        assert!((v - Vec3::new(0.0, 0.3, 0.0)).norm() < 1e-3, "{v:?}");
        assert!(jump < 1e-4, "{jump}");
    }

    /// A sphere at 0.3 m/s put at 10 Hz without velocity: the first
    /// update after the first finds it at rest and 3 cm behind. Snapped,
    /// it would jump 30 mm and 0.3 m/s in one cycle; blended, it moves at
    /// most about a millimetre a cycle and its velocity changes smoothly.
    #[test]
    fn updates_of_the_same_body_are_blended_in_without_a_jump_in_position_or_velocity() {
        let mut w = MovingObstacles::new();
        let mut last: Option<(Vec3, Vec3)> = None;
        let (mut step, mut dv) = (0.0_f64, 0.0_f64);
        for k in 0..=1000 {
            let t = 1e-3 * f64::from(k);
            if k % 100 == 0 {
                w.update(&[sphere(0.5, -0.6 + 0.3 * t, 1.0)], &[None], &[], t);
            } else {
                w.advance(t);
            }
            let (p, v) = (center(&w.shapes()[0]), w.velocities()[0]);
            if let Some((p0, v0)) = last {
                step = step.max((p - p0).norm());
                dv = dv.max((v - v0).norm());
            }
            last = Some((p, v));
        }
        assert!(step < 1e-3, "moved {step} m in a cycle");
        assert!(dv < 0.05, "velocity changed {dv} m/s in a cycle");
        let (p, v) = last.unwrap();
        assert!((p - Vec3::new(0.5, -0.3, 1.0)).norm() < 1e-6, "{p:?}");
        assert!((v - Vec3::new(0.0, 0.3, 0.0)).norm() < 1e-6, "{v:?}");
    }

    #[test]
    fn a_jump_farther_than_the_blend_limit_is_taken_at_once() {
        let mut w = MovingObstacles::new();
        w.update(&[sphere(0.5, -0.6, 1.0)], &[Some(Vec3::ZERO)], &[], 1.0);
        w.update(&[sphere(0.5, -0.4, 1.0)], &[Some(Vec3::ZERO)], &[], 1.1);
        assert_eq!(w.shapes(), &[sphere(0.5, -0.4, 1.0)]);
        assert!(!w.moving());
    }

    #[test]
    fn a_given_velocity_is_used_as_given_and_moving_stops_after_the_extrapolation_time() {
        let mut w = MovingObstacles::new();
        let v = Vec3::new(0.0, 0.3, 0.0);
        w.update(&[sphere(0.5, -0.6, 1.0)], &[Some(v)], &[], 2.0);
        assert_eq!(w.velocities(), &[v]);
        w.advance(2.1);
        assert!((center(&w.shapes()[0]) - Vec3::new(0.5, -0.57, 1.0)).norm() < 1e-12);
        w.advance(3.0);
        let held = Vec3::new(0.5, -0.6 + 0.3 * EXTRAPOLATION, 1.0);
        assert!((center(&w.shapes()[0]) - held).norm() < 1e-12);
        assert_eq!(w.velocities(), &[Vec3::ZERO]);
    }

    #[test]
    fn another_body_or_a_long_gap_gives_no_estimate() {
        let mut w = MovingObstacles::new();
        w.update(&[sphere(0.5, -0.6, 1.0)], &[None], &[], 1.0);
        let bigger = Shape::Sphere {
            center: Vec3::new(0.5, -0.5, 1.0),
            radius: 0.1,
        };
        w.update(&[bigger], &[None], &[], 1.02);
        assert!(!w.moving());
        w.update(&[sphere(0.5, -0.6, 1.0)], &[None], &[], 1.04);
        w.update(
            &[sphere(0.5, -0.5, 1.0)],
            &[None],
            &[],
            1.04 + ESTIMATE_GAP + 0.01,
        );
        assert!(!w.moving());
    }

    fn bar(center: Vec3, rotation: Mat3) -> Shape {
        Shape::Box {
            center,
            rotation,
            half_extents: Vec3::new(0.3, 0.01, 0.02),
        }
    }

    fn rod(center: Vec3, half: Vec3) -> Shape {
        Shape::Capsule {
            a: center - half,
            b: center + half,
            radius: 0.02,
        }
    }

    #[test]
    fn a_given_angular_velocity_turns_boxes_and_capsules_about_their_reference_points_until_the_extrapolation_time()
     {
        let mut w = MovingObstacles::new();
        let (c, r0, half) = (
            Vec3::new(0.5, -0.4, 1.0),
            Mat3::exp(&Vec3::new(0.0, 0.0, 0.3)),
            Vec3::new(0.2, 0.0, 0.0),
        );
        let spin = Vec3::new(0.0, 0.0, 2.0);
        let v = Vec3::new(0.0, 0.1, 0.0);
        w.update(
            &[bar(c, r0), rod(c, half), sphere(0.5, -0.4, 1.0)],
            &[Some(v), Some(Vec3::ZERO), None],
            &[spin, spin, spin],
            2.0,
        );
        assert!(w.moving());
        assert_eq!(w.angular_velocities(), &[spin; 3]);
        w.advance(2.1);
        let turn = Mat3::exp(&spin.scale(0.1));
        match w.shapes()[0] {
            Shape::Box {
                center, rotation, ..
            } => {
                assert!((center - (c + v.scale(0.1))).norm() < 1e-12);
                let expect = turn.mul_mat(&r0);
                let d = (rotation.0.iter().flatten().zip(expect.0.iter().flatten()))
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                assert!(d < 1e-12, "{rotation:?}");
            }
            s => panic!("{s:?}"),
        }
        match w.shapes()[1] {
            Shape::Capsule { a, b, .. } => {
                assert!(
                    ((a + b).scale(0.5) - c).norm() < 1e-12,
                    "about its midpoint"
                );
                assert!((b - c - turn.mul_vec(&half)).norm() < 1e-12);
            }
            s => panic!("{s:?}"),
        }
        assert_eq!(
            w.shapes()[2],
            sphere(0.5, -0.4, 1.0),
            "a sphere only translates"
        );
        w.advance(3.0);
        let held = Mat3::exp(&spin.scale(EXTRAPOLATION)).mul_vec(&half);
        match w.shapes()[1] {
            Shape::Capsule { b, .. } => assert!((b - c - held).norm() < 1e-12),
            s => panic!("{s:?}"),
        }
        assert_eq!(w.angular_velocities(), &[Vec3::ZERO; 3]);
    }

    /// A capsule that turns as it moves: with its angular velocity given,
    /// its midpoint's velocity is still estimated; without, the turned
    /// capsule is taken for another body and stands.
    #[test]
    fn a_turning_obstacle_gets_a_velocity_estimate_only_with_its_angular_velocity() {
        for (turning, expect) in [(true, Vec3::new(0.0, 0.3, 0.0)), (false, Vec3::ZERO)] {
            let mut w = MovingObstacles::new();
            let spin = Vec3::new(0.0, 0.0, 1.0);
            let given = if turning { spin } else { Vec3::ZERO };
            for k in 0..=40 {
                let t = 0.02 * f64::from(k);
                let c = Vec3::new(0.5, -0.6 + 0.3 * t, 1.0);
                let half = Mat3::exp(&spin.scale(t)).mul_vec(&Vec3::new(0.2, 0.0, 0.0));
                w.update(&[rod(c, half)], &[None], &[given], t);
            }
            let v = w.velocities()[0];
            assert!((v - expect).norm() < 1e-3, "turning {turning}: {v:?}");
        }
    }
}
