//! The world obstacles as the loop keeps them between updates: each moves
//! with its velocity (given on the wire, or estimated from successive
//! updates), so that a steadily moving obstacle arrives at its next update
//! where the controller already has it, and the constraint sees no jump.
//!
//! - A velocity given with an obstacle is used as given.
//! - An obstacle without one gets an estimate from the finite difference
//!   `(p_k - p_{k-1}) / (t_k - t_{k-1})` of its reference point (a
//!   sphere's or box's centre, a capsule's midpoint) between its last two
//!   updates, by the loop time at which the loop took them, smoothed
//!   ([`SMOOTHING`]) and capped ([`ESTIMATE_CAP`]). This needs the same body
//!   at the same index (same kind, size and orientation) and two updates at
//!   most [`ESTIMATE_GAP`] apart; otherwise the obstacle is at rest.
//!   Updates closer than [`MIN_GAP`] keep the previous estimate.
//! - Between updates each obstacle is translated by `v (t - t_k)` for at
//!   most [`EXTRAPOLATION`] after its update; after that it stands still
//!   (velocity 0) until the next update.
//!
//! Everything is in loop time, so a replay moves the obstacles as the run
//! did. Allocation-free.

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
    n: usize,
    /// Loop time of the last update.
    at: f64,
    /// Where they are at the last [`Self::advance`], and how fast.
    now: [Shape; MAX_OBSTACLES],
    now_velocity: [Vec3; MAX_OBSTACLES],
}

impl MovingObstacles {
    pub fn new() -> Self {
        MovingObstacles {
            given: [REST; MAX_OBSTACLES],
            velocity: [Vec3::ZERO; MAX_OBSTACLES],
            n: 0,
            at: f64::NEG_INFINITY,
            now: [REST; MAX_OBSTACLES],
            now_velocity: [Vec3::ZERO; MAX_OBSTACLES],
        }
    }

    /// An update at loop time `t`: `shapes`, with the velocities given for
    /// them (`None`: estimate one). Extra shapes beyond the fixed capacity
    /// are ignored (the host refuses them first).
    pub fn update(&mut self, shapes: &[Shape], given: &[Option<Vec3>], t: f64) {
        let n = shapes.len().min(MAX_OBSTACLES);
        let gap = t - self.at;
        for i in 0..n {
            let s = shapes[i];
            self.velocity[i] = match given.get(i).copied().flatten() {
                Some(v) => v,
                None if i < self.n && same_body(&self.given[i], &s) => {
                    if gap < MIN_GAP {
                        self.velocity[i]
                    } else if gap <= ESTIMATE_GAP {
                        let raw = (reference(&s) - reference(&self.given[i])).scale(1.0 / gap);
                        let v = self.velocity[i];
                        capped(v + (raw - v).scale((gap / SMOOTHING).min(1.0)))
                    } else {
                        Vec3::ZERO
                    }
                }
                None => Vec3::ZERO,
            };
            self.given[i] = s;
        }
        self.n = n;
        self.at = t;
        self.advance(t);
    }

    /// Whether any obstacle moves (so that [`Self::advance`] is worth a
    /// cycle).
    pub fn moving(&self) -> bool {
        self.velocity[..self.n].iter().any(|v| *v != Vec3::ZERO)
    }

    /// Moves the obstacles to loop time `t`.
    pub fn advance(&mut self, t: f64) {
        let elapsed = (t - self.at).clamp(0.0, EXTRAPOLATION);
        let still = t - self.at > EXTRAPOLATION;
        for i in 0..self.n {
            let v = self.velocity[i];
            self.now[i] = translated(&self.given[i], v.scale(elapsed));
            self.now_velocity[i] = if still { Vec3::ZERO } else { v };
        }
    }

    /// The obstacles where the last [`Self::advance`] put them.
    pub fn shapes(&self) -> &[Shape] {
        &self.now[..self.n]
    }

    /// Their velocities.
    pub fn velocities(&self) -> &[Vec3] {
        &self.now_velocity[..self.n]
    }
}

/// A shape's reference point: a sphere's or box's centre, a capsule's
/// midpoint.
fn reference(s: &Shape) -> Vec3 {
    match *s {
        Shape::Sphere { center, .. } | Shape::Box { center, .. } => center,
        Shape::Capsule { a, b, .. } => (a + b).scale(0.5),
    }
}

/// Whether `b` is `a` moved without turning: same kind, size and
/// orientation.
fn same_body(a: &Shape, b: &Shape) -> bool {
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
        ) => r == s && b0 - a0 == b1 - a1,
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
        ) => q == p && h == k,
        _ => false,
    }
}

/// `s` moved by `d`.
fn translated(s: &Shape, d: Vec3) -> Shape {
    match *s {
        Shape::Sphere { center, radius } => Shape::Sphere {
            center: center + d,
            radius,
        },
        Shape::Capsule { a, b, radius } => Shape::Capsule {
            a: a + d,
            b: b + d,
            radius,
        },
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => Shape::Box {
            center: center + d,
            rotation,
            half_extents,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(x: f64, y: f64, z: f64) -> Shape {
        Shape::Sphere {
            center: Vec3::new(x, y, z),
            radius: 0.06,
        }
    }

    fn center(s: &Shape) -> Vec3 {
        reference(s)
    }

    #[test]
    fn an_obstacle_without_velocity_moves_at_the_rate_of_its_updates() {
        let mut w = MovingObstacles::new();
        w.update(&[sphere(0.5, -0.6, 1.0)], &[None], 1.0);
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
            w.update(&[sphere(0.5, y, 1.0)], &[None], t);
            jump = (center(&w.shapes()[0]) - predicted).norm();
        }
        let v = w.velocities()[0];
        assert!((v - Vec3::new(0.0, 0.3, 0.0)).norm() < 1e-3, "{v:?}");
        assert!(jump < 1e-4, "{jump}");
    }

    #[test]
    fn a_given_velocity_is_used_as_given_and_moving_stops_after_the_extrapolation_time() {
        let mut w = MovingObstacles::new();
        let v = Vec3::new(0.0, 0.3, 0.0);
        w.update(&[sphere(0.5, -0.6, 1.0)], &[Some(v)], 2.0);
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
        w.update(&[sphere(0.5, -0.6, 1.0)], &[None], 1.0);
        let bigger = Shape::Sphere {
            center: Vec3::new(0.5, -0.5, 1.0),
            radius: 0.1,
        };
        w.update(&[bigger], &[None], 1.02);
        assert!(!w.moving());
        w.update(&[sphere(0.5, -0.6, 1.0)], &[None], 1.04);
        w.update(
            &[sphere(0.5, -0.5, 1.0)],
            &[None],
            1.04 + ESTIMATE_GAP + 0.01,
        );
        assert!(!w.moving());
    }
}
