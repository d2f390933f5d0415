//! Contact detection: every robot point and capsule against the ground, the
//! obstacles and, for the listed pairs, the other capsules.

use strata_model::BodyId;
use strata_model::spatial::Vec3;

use super::{Against, Contact, ContactWork, Geometry, Simulator, quat_rotation, tangents};
use crate::geometry::{self, Hit};

impl Simulator {
    fn add_contact(
        &mut self,
        geometry: Geometry,
        against: Against,
        body: usize,
        body_b: Option<usize>,
        hit: Hit,
        key: u64,
    ) {
        if self.contacts.len() == self.contacts.capacity() {
            self.dropped += 1;
            return;
        }
        let (mu, v_other) = match against {
            Against::Obstacle(i) => {
                let o = &self.world.obstacles[i];
                let w = Vec3(o.angular_velocity);
                let v = Vec3(o.linear_velocity) + w.cross(&(hit.point - Vec3(o.position)));
                (o.friction.unwrap_or(self.config.friction), v)
            }
            _ => (self.config.friction, Vec3::ZERO),
        };
        let (t1, t2) = tangents(&hit.normal);
        self.contacts.push(Contact {
            geometry,
            against,
            body: BodyId(body),
            point: hit.point.0,
            normal: hit.normal.0,
            distance: hit.distance,
            force: [0.0; 3],
        });
        self.work.push(ContactWork {
            body_b,
            n: hit.normal,
            t1,
            t2,
            mu,
            v_other,
            key,
            pinched: false,
        });
    }

    /// Finds every pair of surfaces closer than the margin.
    pub(super) fn detect_contacts(&mut self) {
        self.contacts.clear();
        self.work.clear();
        self.dropped = 0;
        let margin = self.config.contact.margin;
        let enclosed = self.config.contact.enclosed_depth;
        let nobs = self.world.obstacles.len();
        for (i, o) in self.world.obstacles.iter().enumerate() {
            let r = quat_rotation(&o.orientation);
            let c = Vec3(o.position);
            let (placed, bound) = o.shape.placed(r, c);
            self.placed[i] = placed;
            self.obstacle_radius[i] = bound;
        }
        let ez = Vec3::new(0.0, 0.0, 1.0);
        let key = |geom: usize, other: usize, sub: u8| {
            ((geom as u64) << 32) | ((other as u64) << 4) | sub as u64
        };
        let np = self.points.len();
        for gi in 0..np {
            let pg = self.points[gi];
            let p = self.data.world_from_body[pg.body].act_point(&pg.local);
            if let Some(gz) = self.world.ground {
                let d = p.z() - gz;
                if d < margin {
                    let hit = Hit {
                        distance: d,
                        normal: ez,
                        point: p,
                    };
                    self.add_contact(
                        pg.geometry,
                        Against::Ground,
                        pg.body,
                        None,
                        hit,
                        key(gi, 0, 0),
                    );
                }
            }
            for oi in 0..nobs {
                let centre = Vec3(self.world.obstacles[oi].position);
                if (p - centre).norm() - self.obstacle_radius[oi] > margin {
                    continue;
                }
                let hit = geometry::sphere_vs(&p, 0.0, &self.placed[oi]);
                if hit.distance < margin && hit.distance > -enclosed {
                    self.add_contact(
                        pg.geometry,
                        Against::Obstacle(oi),
                        pg.body,
                        None,
                        hit,
                        key(gi, 1 + oi, 0),
                    );
                }
            }
        }
        let mut buf = [(
            0u8,
            Hit {
                distance: 0.0,
                normal: ez,
                point: Vec3::ZERO,
            },
        ); 3];
        for ci in 0..self.capsules.len() {
            let cg = self.capsules[ci];
            let x = &self.data.world_from_body[cg.body];
            self.cap_world[ci] = (x.act_point(&cg.a), x.act_point(&cg.b));
        }
        for ci in 0..self.capsules.len() {
            let cg = self.capsules[ci];
            let (a, b) = self.cap_world[ci];
            let r = cg.radius;
            let geom = Geometry::Capsule { index: cg.index };
            if let Some(gz) = self.world.ground {
                for (sub, e) in [(0u8, a), (1u8, b)] {
                    if sub == 1 && cg.a == cg.b {
                        break;
                    }
                    let d = e.z() - r - gz;
                    if d < margin {
                        let hit = Hit {
                            distance: d,
                            normal: ez,
                            point: e - ez.scale(r),
                        };
                        self.add_contact(
                            geom,
                            Against::Ground,
                            cg.body,
                            None,
                            hit,
                            key(np + ci, 0, sub),
                        );
                    }
                }
            }
            for oi in 0..nobs {
                let centre = Vec3(self.world.obstacles[oi].position);
                let t = {
                    let ab = b - a;
                    let l2 = ab.dot(&ab);
                    if l2 > 0.0 {
                        ((centre - a).dot(&ab) / l2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                };
                let closest = a + (b - a).scale(t);
                if (closest - centre).norm() - self.obstacle_radius[oi] - r > margin {
                    continue;
                }
                let n = geometry::capsule_vs(&a, &b, r, &self.placed[oi], &mut buf);
                // Pierced: its axis is inside the obstacle (the surface is
                // `r` in front of it), and the contacts would push its
                // parts out through opposite faces. None is kept.
                if buf[..n].iter().any(|(_, hit)| hit.distance + r < 0.0) {
                    continue;
                }
                for &(sub, hit) in &buf[..n] {
                    if hit.distance < margin {
                        self.add_contact(
                            geom,
                            Against::Obstacle(oi),
                            cg.body,
                            None,
                            hit,
                            key(np + ci, 1 + oi, sub),
                        );
                    }
                }
            }
        }
        if self.config.self_collision {
            for pi in 0..self.pairs.len() {
                let (i, j) = self.pairs[pi];
                let (ci, cj) = (self.capsules[i], self.capsules[j]);
                let ((a1, b1), (a2, b2)) = (self.cap_world[i], self.cap_world[j]);
                // Bounding spheres first.
                let (m1, m2) = ((a1 + b1).scale(0.5), (a2 + b2).scale(0.5));
                let reach =
                    0.5 * ((b1 - a1).norm() + (b2 - a2).norm()) + ci.radius + cj.radius + margin;
                if (m1 - m2).norm() > reach {
                    continue;
                }
                let hit = geometry::capsule_capsule(&a1, &b1, ci.radius, &a2, &b2, cj.radius);
                if hit.distance < margin {
                    let geom = Geometry::Capsule { index: ci.index };
                    let k = key(np + i, 1 + nobs + j, 0);
                    self.add_contact(
                        geom,
                        Against::Capsule(cj.index),
                        ci.body,
                        Some(cj.body),
                        hit,
                        k,
                    );
                }
            }
        }
        self.mark_pinched();
    }

    /// Marks the world contacts (ground, obstacles) that penetrate beyond
    /// the slop with a normal opposing another such contact's (`n_i . n_j
    /// < 0`): the robot is pinched between them, an obstacle through the
    /// trunk pushing the torso up and the thighs down while the feet stand
    /// on the ground, or a box on a foot. Pushing both out (Baumgarte) asks
    /// the chain between them to stretch, which no velocity does: the
    /// active set is then singular up to its regularization, and its
    /// impulses, about the push over the regularization, drove JVRC-1's
    /// ankle to 70 rad/s in one step and the state to divergence (fuzz
    /// finding, obstacles seed 2, issue 14 item 6). A pinched contact keeps
    /// its non-penetration row (it goes no deeper) without the push, a set
    /// that standing still satisfies. Contacts between the robot's own
    /// capsules are relative, and left as they are.
    fn mark_pinched(&mut self) {
        let slop = self.config.contact.slop;
        let n = self.contacts.len();
        let deep =
            |s: &Self, i: usize| s.work[i].body_b.is_none() && s.contacts[i].distance < -slop;
        for i in 0..n {
            if !deep(self, i) {
                continue;
            }
            for j in i + 1..n {
                if deep(self, j) && self.work[i].n.dot(&self.work[j].n) < 0.0 {
                    self.work[i].pinched = true;
                    self.work[j].pinched = true;
                }
            }
        }
    }
}
