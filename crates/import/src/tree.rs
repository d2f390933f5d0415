//! The robot's tree at its neutral configuration, with each body's
//! geometry: where the legs, feet, arms, hands and head are.
//!
//! All decisions read the neutral configuration (every joint at zero, the
//! base at the origin, upright): URDFs are drawn standing, z up, x forward,
//! y to the robot's left (REP 103).

use strata_model::spatial::{Se3, Vec3};
use strata_model::{BodyId, Data, JointKind, Model};

/// A branch shorter than this fraction of the robot's height (from its
/// joint to its farthest point) is a finger: a body with two branches or
/// more, all fingers, is a hand.
const FINGER_LENGTH: f64 = 0.1;
/// A leg reaches this fraction of the robot's height below the root.
const LEG_DROP: f64 = 0.25;
/// Two feet reach the floor within this fraction of the robot's height
/// (a foot without geometry counts at its ankle).
const FLOOR_BAND: f64 = 0.1;
/// An ancestor of a foot whose own geometry comes this close (m) to the
/// floor is part of the foot (a foot with a toe joint).
const FOOT_TOUCH: f64 = 0.01;
/// A terminal body lighter than this fraction of its arm, on a prismatic
/// joint or a revolute joint of less than [`FINGER_RANGE`], is a gripper
/// finger; the hand is its parent.
const LIGHT_END: f64 = 0.05;
/// Largest range (rad) of a gripper finger's revolute joint (a wrist turns further).
const FINGER_RANGE: f64 = std::f64::consts::FRAC_PI_2;

/// The tree, with geometry, at the neutral configuration.
pub(crate) struct Tree<'m> {
    pub(crate) model: &'m Model,
    /// Child bodies of each body.
    pub(crate) children: Vec<Vec<usize>>,
    /// `world_from_body` at the neutral configuration.
    pub(crate) world: Vec<Se3>,
    /// Each body's geometry points (m, body frame).
    pub(crate) points: Vec<Vec<Vec3>>,
    /// Mass of each body's subtree (kg).
    pub(crate) subtree_mass: Vec<f64>,
    /// Extent in z of every point and body origin (m).
    pub(crate) height: f64,
}

/// The legs found, or why not.
pub(crate) enum Legs {
    /// No limb reaches the floor far below the root.
    None,
    /// One leg, ending at this foot body.
    One(usize),
    /// Two feet: left, right.
    Two([usize; 2]),
}

/// A limb ending at a hand or head.
#[derive(Clone, Debug)]
pub(crate) struct Limb {
    /// The end body.
    pub(crate) end: usize,
    /// Why it ends there.
    pub(crate) why: String,
}

/// The arms and head found.
pub(crate) struct UpperBody {
    /// The torso: the body the arms and head branch from (`None`: the world).
    pub(crate) torso: Option<usize>,
    /// Arm ends: left then right for two, one for a single arm.
    pub(crate) arms: Vec<Limb>,
    /// The head chain's end.
    pub(crate) head: Option<Limb>,
}

impl<'m> Tree<'m> {
    /// The tree of `model` with `points` (per body, body frame).
    pub(crate) fn new(model: &'m Model, points: Vec<Vec<Vec3>>) -> Tree<'m> {
        let nb = model.n_bodies();
        let mut children = vec![Vec::new(); nb];
        for (i, b) in model.bodies.iter().enumerate() {
            if let Some(BodyId(p)) = b.parent {
                children[p].push(i);
            }
        }
        let mut data = Data::new(model);
        strata_model::forward_kinematics(model, &mut data, &model.neutral());
        let world = data.world_from_body.clone();
        let mut subtree_mass: Vec<f64> = model.bodies.iter().map(|b| b.inertia.mass).collect();
        for i in (0..nb).rev() {
            if let Some(BodyId(p)) = model.bodies[i].parent {
                subtree_mass[p] += subtree_mass[i];
            }
        }
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (i, pts) in points.iter().enumerate() {
            for z in pts
                .iter()
                .map(|p| world[i].act_point(p).z())
                .chain([world[i].translation.z()])
            {
                lo = lo.min(z);
                hi = hi.max(z);
            }
        }
        let height = if hi > lo { hi - lo } else { 1.0 };
        Tree {
            model,
            children,
            world,
            points,
            subtree_mass,
            height,
        }
    }

    /// The parent body of `b`.
    pub(crate) fn parent(&self, b: usize) -> Option<usize> {
        self.model.bodies[b].parent.map(|p| p.0)
    }

    /// `b` and its ancestors, nearest first.
    pub(crate) fn ancestors(&self, b: usize) -> Vec<usize> {
        let mut out = vec![b];
        while let Some(p) = self.parent(*out.last().unwrap_or(&b)) {
            out.push(p);
        }
        out
    }

    /// The lowest common ancestor of `a` and `b` (`None`: only the world).
    pub(crate) fn common_ancestor(&self, a: usize, b: usize) -> Option<usize> {
        let up = self.ancestors(a);
        self.ancestors(b).into_iter().find(|x| up.contains(x))
    }

    /// The bodies from `end` up to, not including, `top` (`None`: the
    /// world), in root-to-end order.
    pub(crate) fn chain(&self, top: Option<usize>, end: usize) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .ancestors(end)
            .into_iter()
            .take_while(|&b| Some(b) != top)
            .collect();
        out.reverse();
        out
    }

    /// Every body of the subtree of `b`, `b` first.
    pub(crate) fn subtree(&self, b: usize) -> Vec<usize> {
        let mut out = vec![b];
        let mut i = 0;
        while i < out.len() {
            out.extend(self.children[out[i]].iter().copied());
            i += 1;
        }
        out
    }

    /// The body's origin in the world (neutral configuration).
    pub(crate) fn origin(&self, b: usize) -> Vec3 {
        self.world[b].translation
    }

    /// The body's points in the world (neutral configuration).
    pub(crate) fn world_points(&self, b: usize) -> impl Iterator<Item = Vec3> + '_ {
        self.points[b]
            .iter()
            .map(move |p| self.world[b].act_point(p))
    }

    /// Lowest z of the body's own geometry (its origin without geometry).
    fn lowest(&self, b: usize) -> f64 {
        if self.points[b].is_empty() {
            self.origin(b).z()
        } else {
            self.world_points(b)
                .map(|p| p.z())
                .fold(f64::INFINITY, f64::min)
        }
    }

    /// The legs: leaves whose geometry reaches far below the root
    /// ([`LEG_DROP`] of the height), two of them at the floor
    /// ([`FLOOR_BAND`]) on branches that split well above it; each foot is
    /// the highest body of its branch still touching the floor.
    pub(crate) fn legs(&self) -> Legs {
        let root_z = self.origin(0).z();
        let mut leaves: Vec<(f64, usize)> = (0..self.model.n_bodies())
            .filter(|&b| self.children[b].is_empty())
            .map(|b| (self.lowest(b), b))
            .collect();
        leaves.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let Some(&(low_a, a)) = leaves.first() else {
            return Legs::None;
        };
        if root_z - low_a < LEG_DROP * self.height {
            return Legs::None;
        }
        let other = leaves.iter().skip(1).find(|&&(low_b, b)| {
            low_b <= low_a + FLOOR_BAND * self.height
                && self
                    .common_ancestor(a, b)
                    .is_some_and(|c| self.origin(c).z() - low_a > LEG_DROP * self.height)
        });
        let Some(&(_, b)) = other else {
            return Legs::One(self.foot_of(a, None, low_a));
        };
        let top = self.common_ancestor(a, b);
        let fa = self.foot_of(a, top, low_a);
        let fb = self.foot_of(b, top, low_a);
        if self.origin(fa).y() >= self.origin(fb).y() {
            Legs::Two([fa, fb])
        } else {
            Legs::Two([fb, fa])
        }
    }

    /// From leaf `leaf` up towards `top`, the highest body whose own
    /// geometry still touches the floor at `floor`.
    fn foot_of(&self, leaf: usize, top: Option<usize>, floor: f64) -> usize {
        let mut foot = leaf;
        while let Some(p) = self.parent(foot) {
            if Some(p) == top
                || p == 0
                || self.points[p].is_empty()
                || self.lowest(p) > floor + FOOT_TOUCH
            {
                break;
            }
            foot = p;
        }
        foot
    }

    /// The arms and head among the bodies not in `exclude` (the legs and
    /// feet): the ends of the limbs, their common ancestor the torso; with
    /// a floating base and three limbs or more, the limb ending highest is
    /// the head and the two longest others the arms. `pelvis`, where the
    /// legs meet, is never a limb end.
    pub(crate) fn upper_body(
        &self,
        exclude: &[usize],
        pelvis: Option<usize>,
        floating: bool,
    ) -> UpperBody {
        let nb = self.model.n_bodies();
        let keep: Vec<bool> = (0..nb).map(|b| !exclude.contains(&b)).collect();
        let kids = |b: usize| -> Vec<usize> {
            self.children[b]
                .iter()
                .copied()
                .filter(|&c| keep[c])
                .collect()
        };
        // Hands: a body whose (two or more) child subtrees are all short.
        let mut hand_root = vec![false; nb];
        for b in (0..nb).filter(|&b| keep[b]) {
            let k = kids(b);
            if k.len() >= 2
                && k.iter()
                    .all(|&c| self.branch_length(c) < FINGER_LENGTH * self.height)
            {
                hand_root[b] = true;
            }
        }
        let inside_hand = |b: usize| self.ancestors(b).iter().skip(1).any(|&a| hand_root[a]);
        let mut ends: Vec<(usize, bool)> = (0..nb)
            .filter(|&b| keep[b] && !inside_hand(b) && (hand_root[b] || kids(b).is_empty()))
            .map(|b| (b, hand_root[b]))
            .collect();
        // The pelvis (and a floating root) is no limb end, even without
        // anything left on it.
        ends.retain(|&(b, _)| Some(b) != pelvis && !(floating && b == 0));
        // The torso: where the limbs meet (the root of a floating robot
        // with fewer than two limbs; the world for a single arm).
        let torso = match ends.as_slice() {
            [(first, _), rest @ ..] if !rest.is_empty() => rest
                .iter()
                .try_fold(*first, |acc, &(e, _)| self.common_ancestor(acc, e)),
            _ => None,
        };
        let torso = if floating { torso.or(Some(0)) } else { torso };
        // One end per limb (the child of the torso it hangs from): the farthest.
        let mut limbs: Vec<(usize, usize, bool, f64)> = Vec::new();
        for &(e, is_hand) in &ends {
            if Some(e) == torso {
                continue;
            }
            let chain = self.chain(torso, e);
            let Some(&first) = chain.first() else {
                continue;
            };
            let start = torso.map_or(self.origin(first), |t| self.origin(t));
            let length = (self.origin(e) - start).norm();
            match limbs.iter_mut().find(|l| l.0 == first) {
                Some(l) if length > l.3 => *l = (first, e, is_hand, length),
                Some(_) => {}
                None => limbs.push((first, e, is_hand, length)),
            }
        }
        let mut limbs: Vec<(Limb, f64)> = limbs
            .into_iter()
            .map(|(first, e, is_hand, length)| (self.limb_end(first, e, is_hand), length))
            .collect();
        let mut head = None;
        if floating && limbs.len() >= 3 {
            let top = (0..limbs.len())
                .max_by(|&i, &j| {
                    self.origin(limbs[i].0.end)
                        .z()
                        .total_cmp(&self.origin(limbs[j].0.end).z())
                        .then(j.cmp(&i))
                })
                .unwrap_or(0);
            let (mut limb, _) = limbs.remove(top);
            limb.why = format!("{}; the limb of the torso that ends highest", limb.why);
            head = Some(limb);
        }
        limbs.sort_by(|x, y| y.1.total_cmp(&x.1));
        limbs.truncate(2);
        let mut arms: Vec<Limb> = limbs.into_iter().map(|(l, _)| l).collect();
        if arms.len() == 2 && self.origin(arms[0].end).y() < self.origin(arms[1].end).y() {
            arms.swap(0, 1);
        }
        UpperBody { torso, arms, head }
    }

    /// The end of a limb from its first body `first` to end `e`: a hand
    /// (fingers branching) stays; a light terminal body (a gripper finger)
    /// gives way to its parent.
    fn limb_end(&self, first: usize, e: usize, is_hand: bool) -> Limb {
        let name = |b: usize| self.model.bodies[b].name.clone();
        if is_hand {
            return Limb {
                end: e,
                why: format!("'{}' carries short branches (fingers)", name(e)),
            };
        }
        let limb_mass = self.subtree_mass[first];
        let lim = self.model.body_limits(BodyId(e));
        let finger_joint = match self.model.bodies[e].kind {
            JointKind::Prismatic { .. } => true,
            JointKind::Revolute { .. } => lim.upper - lim.lower < FINGER_RANGE,
            JointKind::Free => false,
        };
        if let Some(p) = self.parent(e)
            && e != first
            && finger_joint
            && self.subtree_mass[e] < LIGHT_END * limb_mass
        {
            return Limb {
                end: p,
                why: format!(
                    "the last body of its chain, '{}', weighs {:.3} kg, under {:.0} % of the limb's {:.2} kg, on a joint of short range: a gripper finger, so the hand is its parent",
                    name(e),
                    self.subtree_mass[e],
                    LIGHT_END * 100.0,
                    limb_mass
                ),
            };
        }
        Limb {
            end: e,
            why: format!("'{}' is the last body of its chain", name(e)),
        }
    }

    /// Largest distance from `c`'s joint to a body origin or point of its
    /// subtree (neutral configuration): how long a branch is.
    fn branch_length(&self, c: usize) -> f64 {
        let o = self.origin(c);
        self.subtree(c)
            .into_iter()
            .flat_map(|d| {
                self.world_points(d)
                    .chain([self.origin(d)])
                    .collect::<Vec<_>>()
            })
            .map(|p| (p - o).norm())
            .fold(0.0, f64::max)
    }
}
