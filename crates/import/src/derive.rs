//! The import itself: URDF and meshes in, the robot folder's files and the
//! report out (see the crate docs for each derivation).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use strata_model::robot::{Base, MANIFEST_FILE, RobotManifest};
use strata_model::spatial::Vec3;
use strata_model::{Capsule, Data, FrameId, JointKind, Model, ModelBuilder, RobotCollision};

use crate::behaviours::{Names, Scale, behaviours};
use crate::fit::{capsule_volume, fit_capsule};
use crate::geometry::{self, Geometry, sha256_hex};
use crate::posture::{self, Bend, Foot, inside_limits};
use crate::readme::{self, CapsuleRow, Facts, Pick};
use crate::sole::{SoleFit, fit_sole, round_dec};
use crate::tree::{Legs, Tree};
use crate::write::Files;
use crate::{ImportError, ImportOptions, ImportReport};

/// Leg length of JVRC-1 (m): its hip joint to its sole centre at the
/// neutral configuration, as this importer measures it; the gains' size 1.
pub(crate) const JVRC1_LEG_LENGTH: f64 = 0.8557;
/// Arm length of JVRC-1 (m): its shoulder joint to its hand at the neutral
/// configuration, as this importer measures it.
pub(crate) const JVRC1_ARM_LENGTH: f64 = 0.544;
/// Capsule numbers are written with this many decimals (0.1 mm).
const CAPSULE_DECIMALS: usize = 4;
/// Largest sole-corner height (m) and centre-of-mass offset (m) the
/// standing posture may keep.
const STANDING_TOLERANCE: (f64, f64) = (1e-3, 5e-3);
/// Every capsule clears the ground by this much (m) at the standing
/// posture: one that would not is shortened at its lower end.
const GROUND_CLEARANCE: f64 = 5e-3;
/// The self-collision constraint's safety distance for a robot of JVRC-1's size (m).
const SELF_COLLISION_SAFETY: f64 = 0.03;
/// ... and its activation distance (m).
const SELF_COLLISION_ACTIVATION: f64 = 0.12;
/// Obstacle avoidance covers this many capsules of the reaching arm (the
/// hand and the two longest others): 8 rows each fill one level's 24.
const ARM_CAPSULES: usize = 3;

/// The files of `out/<id>/` and the report (without `unchanged`).
pub(crate) fn derive(opts: &ImportOptions) -> Result<(Files, ImportReport), ImportError> {
    let path = &opts.urdf;
    let bytes = std::fs::read(path).map_err(|source| ImportError::Read {
        path: path.clone(),
        source,
    })?;
    let urdf_sha256 = sha256_hex(&bytes);
    let text = String::from_utf8(bytes.clone()).map_err(|_| ImportError::Urdf {
        path: path.clone(),
        message: "the file is not UTF-8 text".into(),
    })?;
    let id = match &opts.id {
        Some(id) => id.clone(),
        None => default_id(path),
    };
    if strata_schemas::check::check_id(&id, "").is_err() {
        return Err(ImportError::InvalidId { id });
    }
    if opts.fixed_base && opts.feet.is_some() {
        return Err(ImportError::Conflict(
            "--feet and --fixed-base contradict each other: a fixed-base robot has no feet".into(),
        ));
    }
    let build = |floating: bool| {
        ModelBuilder::new()
            .floating(floating)
            .build_from_str(&text)
            .map_err(|source| ImportError::Model {
                path: path.clone(),
                source,
            })
    };
    let mut model = build(!opts.fixed_base)?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| ImportError::Urdf {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let urdf_dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let geometry = geometry::read(&robot, &urdf_dir, &opts.package_path);
    let mut warnings = geometry.warnings.clone();
    if geometry.links.is_empty() {
        return Err(ImportError::NoGeometry { warnings });
    }

    // Floating with two legs, or fixed.
    let base_reason: String;
    let mut feet_why = [String::new(), String::new()];
    let foot_links: Option<[String; 2]> = if opts.fixed_base {
        base_reason = "`--fixed-base` was given".into();
        None
    } else if let Some(feet) = &opts.feet {
        for f in feet {
            usable_link(&model, "--feet", f)?;
        }
        if body_of(&model, &feet[0]) == body_of(&model, &feet[1]) {
            return Err(ImportError::UnusableLink {
                option: "--feet",
                link: feet[1].clone(),
                reason: format!(
                    "it moves with '{}': the two feet must be different bodies",
                    feet[0]
                ),
            });
        }
        base_reason = "`--feet` was given".into();
        feet_why = ["given by `--feet`".into(), "given by `--feet`".into()];
        Some(feet.clone())
    } else {
        let tree = Tree::new(&model, body_points(&model, &geometry));
        match tree.legs() {
            Legs::Two(feet) => {
                base_reason = "two leg chains were found".into();
                let why = |b: usize| {
                    format!(
                        "the lowest body of a limb reaching {:.3} m below the root at the neutral configuration",
                        tree.origin(0).z() - lowest_z(&tree, b)
                    )
                };
                feet_why = [why(feet[0]), why(feet[1])];
                let name = |b: usize| model.bodies[b].name.clone();
                Some([name(feet[0]), name(feet[1])])
            }
            Legs::One(foot) => {
                return Err(ImportError::OneLeg {
                    foot: model.bodies[foot].name.clone(),
                });
            }
            Legs::None => {
                base_reason = "no leg chain was found (no limb reaches a quarter of the robot's height below its root) and `--feet` was not given".into();
                warnings.push(format!(
                    "no leg chain found: imported '{}' as a fixed-base robot (base welded to the world); pass --feet L,R for a robot that stands",
                    robot.name
                ));
                None
            }
        }
    };
    let floating = foot_links.is_some();
    if !floating && model.is_floating() {
        model = build(false)?;
    }
    model_warnings(&model, &robot, &mut warnings);
    let tree = Tree::new(&model, body_points(&model, &geometry));

    // Legs and feet.
    let foot_frames: Option<[FrameId; 2]> = foot_links
        .as_ref()
        .map(|[l, r]| [frame(&model, l), frame(&model, r)]);
    let foot_bodies: Vec<usize> = foot_frames
        .iter()
        .flatten()
        .filter_map(|f| model.frames[f.0].body.map(|b| b.0))
        .collect();
    let leg_top = match foot_bodies.as_slice() {
        [l, r] => tree.common_ancestor(*l, *r),
        _ => None,
    };
    let leg_chains: Vec<Vec<usize>> = foot_bodies
        .iter()
        .map(|&b| tree.chain(leg_top, b))
        .collect();
    let mut exclude: Vec<usize> = leg_chains.iter().flatten().copied().collect();
    for &f in &foot_bodies {
        exclude.extend(tree.subtree(f));
    }

    // Arms, hands, torso, head.
    let upper = tree.upper_body(&exclude, leg_top, floating);
    let (hands, hands_why, torso): (Vec<String>, Vec<String>, Option<usize>) = match &opts.hands {
        Some(given) => {
            for h in given {
                usable_link(&model, "--hands", h)?;
            }
            let list: Vec<String> = if given[0] == given[1] {
                vec![given[0].clone()]
            } else {
                given.to_vec()
            };
            let bodies: Vec<usize> = list.iter().filter_map(|h| body_of(&model, h)).collect();
            let torso = match bodies.as_slice() {
                [a, b] => tree.common_ancestor(*a, *b).or(floating.then_some(0)),
                _ => floating.then_some(0),
            };
            let why = vec!["given by `--hands`".to_string(); list.len()];
            (list, why, torso)
        }
        None => {
            let needed = if floating { 2 } else { 1 };
            if upper.arms.len() < needed {
                return Err(ImportError::Hands {
                    found: upper.arms.len(),
                    needed,
                });
            }
            let names = upper
                .arms
                .iter()
                .map(|l| model.bodies[l.end].name.clone())
                .collect();
            let why = upper.arms.iter().map(|l| l.why.clone()).collect();
            (names, why, upper.torso)
        }
    };
    let hand_primitives: Vec<String> = if hands.len() == 2 {
        vec!["left_hand".into(), "right_hand".into()]
    } else {
        vec!["hand".into()]
    };
    let torso_link = torso.map(|t| model.bodies[t].name.clone());
    let (head, head_why) = match (&opts.head, &upper.head) {
        (Some(h), _) => {
            if model.frame_id(h).is_none() {
                return Err(ImportError::UnknownLink {
                    option: "--head",
                    link: h.clone(),
                });
            }
            (Some(h.clone()), "given by `--head`".to_string())
        }
        (None, Some(limb)) if floating => {
            (Some(model.bodies[limb.end].name.clone()), limb.why.clone())
        }
        _ => match torso
            .filter(|_| floating)
            .and_then(|t| head_frame(&model, t))
        {
            Some(h) => (
                Some(h.clone()),
                format!("no head chain; '{h}' is a link fixed to the torso whose name says head"),
            ),
            None => {
                if floating {
                    warnings.push(
                        "no head found: reach has no head task (pass --head LINK)".to_string(),
                    );
                }
                (None, String::new())
            }
        },
    };

    // Capsules: one per moving body but the feet.
    let mut capsules = Vec::new();
    let mut capsule_rows = Vec::new();
    let mut capsule_body = Vec::new();
    let sole_names = ["left_foot", "right_foot"];
    for b in 0..model.n_bodies() {
        if foot_bodies.contains(&b) {
            continue;
        }
        let Some(fit) = fit_capsule(&tree.points[b]) else {
            continue;
        };
        let link = model.bodies[b].name.clone();
        let name = if sole_names.contains(&link.as_str()) {
            format!("{link}_capsule")
        } else {
            link.clone()
        };
        let a = fit.a.0.map(|x| round_dec(x, CAPSULE_DECIMALS));
        let bb = fit.b.0.map(|x| round_dec(x, CAPSULE_DECIMALS));
        let shift = (Vec3(a) - fit.a).norm().max((Vec3(bb) - fit.b).norm());
        let step = 0.1f64.powi(CAPSULE_DECIMALS as i32);
        let radius = round_dec(
            ((fit.radius + shift) / step).ceil() * step,
            CAPSULE_DECIMALS,
        );
        let length = (Vec3(bb) - Vec3(a)).norm();
        let volume = capsule_volume(length, radius);
        capsule_rows.push(CapsuleRow {
            name: name.clone(),
            link: link.clone(),
            sources: sources(&model, &geometry, b),
            radius,
            length,
            volume,
            tightness: (fit.box_volume > 0.0).then(|| volume / fit.box_volume),
            shortened: None,
        });
        capsules.push(Capsule {
            name,
            link,
            a,
            b: bb,
            radius,
        });
        capsule_body.push(b);
    }
    if capsules.is_empty() {
        return Err(ImportError::NoGeometry { warnings });
    }

    // Soles.
    let mut soles: Vec<SoleFit> = Vec::new();
    if let (Some(frames), Some(links)) = (&foot_frames, &foot_links) {
        for k in 0..2 {
            let fr = &model.frames[frames[k].0];
            let b = fr
                .body
                .map(|b| b.0)
                .ok_or_else(|| ImportError::UnusableLink {
                    option: "--feet",
                    link: links[k].clone(),
                    reason: "it is welded to the world".into(),
                })?;
            let frame_from_body = fr.body_from_frame.inverse();
            let points: Vec<Vec3> = tree.points[b]
                .iter()
                .map(|p| frame_from_body.act_point(p))
                .collect();
            let rotation = tree.world[b].rotation.mul_mat(&fr.body_from_frame.rotation);
            let fit = if points.is_empty() {
                None
            } else {
                fit_sole(sole_names[k], &links[k], &points, &rotation)
            };
            let Some(fit) = fit else {
                let about: Vec<String> = warnings
                    .iter()
                    .filter(|w| {
                        w.contains(&format!("'{}'", links[k]))
                            || w.contains(&format!("'{}'", model.bodies[b].name))
                    })
                    .cloned()
                    .collect();
                return Err(ImportError::FootWithoutGeometry {
                    link: links[k].clone(),
                    warnings: about,
                });
            };
            if fit.widened {
                warnings.push(format!(
                    "foot '{}': its points within 1 mm of its lowest point span less than 2 cm; assumed the foot's whole extent as the sole",
                    links[k]
                ));
            }
            soles.push(fit);
        }
    }

    // Size, for the gains.
    let hand_frames: Vec<FrameId> = hands.iter().map(|h| frame(&model, h)).collect();
    let hand_bodies: Vec<usize> = hand_frames
        .iter()
        .filter_map(|f| model.frames[f.0].body.map(|b| b.0))
        .collect();
    let mut data = Data::new(&model);
    strata_model::frames_forward_kinematics(&model, &mut data, &model.neutral());
    let sole_world: Vec<Vec3> = match &foot_frames {
        Some(frames) => (0..2)
            .map(|k| data.world_from_frame[frames[k].0].act_point(&Vec3(soles[k].sole.center)))
            .collect(),
        None => Vec::new(),
    };
    let arm_chains: Vec<Vec<usize>> = hand_bodies.iter().map(|&b| tree.chain(torso, b)).collect();
    let mean_length = |chains: &[Vec<usize>], ends: &[Vec3]| {
        let lengths: Vec<f64> = chains
            .iter()
            .zip(ends)
            .filter_map(|(c, e)| c.first().map(|&b| (*e - tree.origin(b)).norm()))
            .collect();
        (!lengths.is_empty()).then(|| lengths.iter().sum::<f64>() / lengths.len() as f64)
    };
    let hand_world: Vec<Vec3> = hand_frames
        .iter()
        .map(|f| data.world_from_frame[f.0].translation)
        .collect();
    let (length, reference, measure) = if floating {
        (
            mean_length(&leg_chains, &sole_world),
            JVRC1_LEG_LENGTH,
            "leg length (hip joint to sole centre)",
        )
    } else {
        (
            mean_length(&arm_chains, &hand_world),
            JVRC1_ARM_LENGTH,
            "arm length (first arm joint to hand)",
        )
    };
    let length = length
        .filter(|l| l.is_finite() && *l > 0.0)
        .unwrap_or(reference);
    let scale = Scale(length / reference);

    // Standing posture.
    let mut q = model.neutral();
    let mut moved = Vec::new();
    for (b, body) in model.bodies.iter().enumerate() {
        if body.kind == JointKind::Free || body.mimic.is_some() {
            continue;
        }
        let x = inside_limits(&model.limits[b], 0.0);
        if x != 0.0 {
            moved.push((body.joint_name.clone(), x));
        }
        q[body.idx_q] = x;
    }
    let mut bends: Vec<(&'static str, String, f64)> = Vec::new();
    let mut apply = |q: &mut Vec<f64>, what: &'static str, bend: Option<Bend>| {
        if let Some(bend) = bend {
            let body = &model.bodies[bend.body];
            q[body.idx_q] = bend.target;
            bends.push((what, body.joint_name.clone(), bend.target));
        }
    };
    for (k, chain) in arm_chains.iter().enumerate() {
        let end = hand_world[k];
        if floating && hands.len() == 2 {
            let out = Vec3::new(0.0, if k == 0 { 1.0 } else { -1.0 }, 0.0);
            apply(
                &mut q,
                "shoulder roll",
                posture::first_about(&tree, chain, 0, &end, &out, posture::SHOULDER_ROLL),
            );
        }
        let forward = Vec3::new(1.0, 0.0, 0.0);
        let elbow = if floating {
            posture::ELBOW_BEND
        } else {
            let shoulder =
                posture::first_about(&tree, chain, 1, &end, &forward, posture::ARM_SHOULDER_PITCH);
            apply(&mut q, "shoulder pitch", shoulder);
            posture::ARM_ELBOW_BEND
        };
        apply(
            &mut q,
            "elbow",
            posture::middle_pitch(&tree, chain, &end, &forward, elbow),
        );
    }
    let mut knees = Vec::new();
    for (k, chain) in leg_chains.iter().enumerate() {
        let back = Vec3::new(-1.0, 0.0, 0.0);
        let knee = posture::middle_pitch(&tree, chain, &sole_world[k], &back, posture::KNEE_BEND);
        if let Some(bend) = &knee {
            let body = &model.bodies[bend.body];
            knees.push((body.idx_q, body.idx_v, bend.target));
        }
        apply(&mut q, "knee", knee);
    }
    if floating && knees.len() < 2 {
        warnings.push("no knee found in a leg (no pitch joint midway): the standing posture keeps that leg's joints as the solve leaves them".into());
    }
    let mut iterations = 0;
    if let Some(frames) = &foot_frames {
        let feet = [
            Foot {
                frame: frames[0],
                centre: Vec3(soles[0].sole.center),
            },
            Foot {
                frame: frames[1],
                centre: Vec3(soles[1].sole.center),
            },
        ];
        let leg_dofs: Vec<(usize, usize)> = leg_chains
            .iter()
            .flatten()
            .map(|&b| &model.bodies[b])
            .filter(|b| b.kind != JointKind::Free && b.mimic.is_none())
            .map(|b| (b.idx_q, b.idx_v))
            .collect();
        q[2] = -sole_world
            .iter()
            .map(|p| p.z())
            .fold(f64::INFINITY, f64::min);
        let solved = posture::solve_standing(&model, &feet, &leg_dofs, &q, &knees);
        iterations = solved.iterations;
        q = solved.q;
    }
    let mut standing_posture = BTreeMap::new();
    for body in &model.bodies {
        if body.kind == JointKind::Free || body.mimic.is_some() {
            continue;
        }
        let x = round_dec(q[body.idx_q], posture::POSTURE_DECIMALS);
        if x != 0.0 {
            standing_posture.insert(body.joint_name.clone(), x);
        }
    }
    let mut collision = RobotCollision {
        robot: Some(id.clone()),
        capsules,
        boxes: Vec::new(),
        soles: soles.iter().map(|s| s.sole.clone()).collect(),
        self_collision_pairs: Vec::new(),
        standing_posture,
    };

    // The standing posture as the simulator places it.
    let mut q_stand =
        collision
            .standing_configuration(&model)
            .map_err(|e| ImportError::Invalid {
                what: "standing posture".into(),
                message: e.to_string(),
            })?;
    let mut standing = None;
    if floating {
        strata_model::frames_forward_kinematics(&model, &mut data, &q_stand);
        let corners: Vec<Vec3> = collision
            .soles
            .iter()
            .flat_map(|s| {
                let f = frame(&model, &s.link);
                let x = data.world_from_frame[f.0];
                s.corners
                    .iter()
                    .map(move |c| x.act_point(&Vec3(*c)))
                    .collect::<Vec<_>>()
            })
            .collect();
        let lowest = corners.iter().map(|c| c.z()).fold(f64::INFINITY, f64::min);
        q_stand[2] -= lowest;
        let highest = corners.iter().map(|c| c.z() - lowest).fold(0.0, f64::max);
        let com = strata_model::center_of_mass(&model, &mut data, &q_stand, None);
        let centre = corners
            .iter()
            .fold(Vec3::ZERO, |s, c| s + *c)
            .scale(1.0 / corners.len() as f64);
        let com_offset = (com.0[0] - centre.0[0]).hypot(com.0[1] - centre.0[1]);
        if highest > STANDING_TOLERANCE.0 || com_offset > STANDING_TOLERANCE.1 {
            return Err(ImportError::Posture {
                sole_error: highest,
                com_offset,
            });
        }
        standing = Some(readme::Standing {
            base_height: q_stand[2],
            sole_error: highest,
            com_offset,
            iterations,
        });
    }

    // Capsules at the standing posture: the soles, and nothing else, on
    // the ground (an arm is mounted on it: none of its capsules touches
    // it); then the pairs.
    strata_model::frames_forward_kinematics(&model, &mut data, &q_stand);
    {
        let mut keep = vec![true; collision.capsules.len()];
        for (i, c) in collision.capsules.iter_mut().enumerate() {
            let x = data.world_from_body[capsule_body[i]];
            let floor = GROUND_CLEARANCE + c.radius;
            let (wa, wb) = (x.act_point(&Vec3(c.a)), x.act_point(&Vec3(c.b)));
            if wa.z().min(wb.z()) >= floor {
                continue;
            }
            let (low, high, wlow, whigh) = if wa.z() < wb.z() {
                (&mut c.a, c.b, wa, wb)
            } else {
                (&mut c.b, c.a, wb, wa)
            };
            if whigh.z() < floor + 1e-4 {
                keep[i] = false;
                warnings.push(format!(
                    "capsule '{}' lies on the ground at the standing posture; assumed none for that body",
                    c.name
                ));
                continue;
            }
            // Along the segment from its high end, up to the clearance.
            let t = (whigh.z() - floor) / (whigh.z() - wlow.z());
            let moved: [f64; 3] = std::array::from_fn(|k| {
                round_dec(high[k] + t * (low[k] - high[k]), CAPSULE_DECIMALS)
            });
            let cut = (Vec3(*low) - Vec3(moved)).norm();
            *low = moved;
            let row = &mut capsule_rows[i];
            row.length = (Vec3(c.b) - Vec3(c.a)).norm();
            row.volume = capsule_volume(row.length, c.radius);
            row.shortened = Some(cut);
        }
        retain_by(&mut collision.capsules, &keep);
        retain_by(&mut capsule_rows, &keep);
        retain_by(&mut capsule_body, &keep);
    }
    let world: Vec<(Vec3, Vec3, f64)> = collision
        .capsules
        .iter()
        .zip(&capsule_body)
        .map(|(c, &b)| {
            let x = data.world_from_body[b];
            (x.act_point(&Vec3(c.a)), x.act_point(&Vec3(c.b)), c.radius)
        })
        .collect();
    let safety = scale.distance(SELF_COLLISION_SAFETY);
    let activation = scale.distance(SELF_COLLISION_ACTIVATION);
    let mut active_at_rest = 0;
    let mut adjacent = 0;
    let mut overlapping = Vec::new();
    for i in 0..world.len() {
        for j in i + 1..world.len() {
            let (bi, bj) = (capsule_body[i], capsule_body[j]);
            if bi == bj || tree.parent(bi) == Some(bj) || tree.parent(bj) == Some(bi) {
                adjacent += 1;
                continue;
            }
            let (a1, b1, r1) = world[i];
            let (a2, b2, r2) = world[j];
            let (s, t) = strata_model::geometry::segment_segment(&a1, &b1, &a2, &b2);
            let d = (strata_model::geometry::lerp(&a1, &b1, s)
                - strata_model::geometry::lerp(&a2, &b2, t))
            .norm()
                - r1
                - r2;
            let pair = [
                collision.capsules[i].name.clone(),
                collision.capsules[j].name.clone(),
            ];
            // A pair within the activation distance in the posture the robot
            // stands in would be active from the first cycle, pushing the
            // robot out of its own posture (and filling the constraint
            // level's 24 rows): it is left out, as overlapping ones are.
            if d < activation {
                active_at_rest += usize::from(d >= safety);
                overlapping.push((pair, d));
            } else {
                collision.self_collision_pairs.push(pair);
            }
        }
    }

    // Behaviours.
    let reaching = hands.len() - 1;
    let mut hand_names: Vec<(String, String)> = hand_primitives
        .iter()
        .cloned()
        .zip(hands.iter().cloned())
        .collect();
    hand_names.reverse();
    let arm_capsules = match (arm_chains.get(reaching), hand_bodies.get(reaching)) {
        (Some(chain), Some(&hand)) => reaching_capsules(&collision, &capsule_body, chain, hand),
        _ => Vec::new(),
    };
    let actuated = |prismatic: bool| {
        model
            .bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.kind != JointKind::Free && b.mimic.is_none())
            .filter(move |(_, b)| matches!(b.kind, JointKind::Prismatic { .. }) == prismatic)
    };
    let slides: Vec<String> = actuated(true).map(|(_, b)| b.joint_name.clone()).collect();
    let slide_range = actuated(true)
        .map(|(i, _)| {
            let l = model.body_limits(strata_model::BodyId(i));
            l.upper - l.lower
        })
        .filter(|r| r.is_finite())
        .fold(f64::INFINITY, f64::min);
    let torso_axes = torso.map(|t| turning_axes(&tree, t, None));
    let head_axes = head
        .as_deref()
        .and_then(|h| body_of(&model, h))
        .map(|h| turning_axes(&tree, h, torso));
    let mut names = Names {
        soles: collision.soles.iter().map(|s| s.name.clone()).collect(),
        joints: actuated(false).map(|(_, b)| b.joint_name.clone()).collect(),
        prismatic: (!slides.is_empty() && slide_range.is_finite()).then_some((slides, slide_range)),
        pairs: collision.self_collision_pairs.clone(),
        arm_capsules,
        hands: hand_names
            .iter()
            .map(|(p, l)| (p.clone(), l.clone()))
            .collect(),
        head: head.clone().zip(head_axes),
        hip: floating.then(|| model.bodies[0].name.clone()),
        torso: if floating {
            torso_link.clone().zip(torso_axes)
        } else {
            None
        },
    };
    let mut axis_notes: Vec<String> = [
        ("torso", &names.torso, "root"),
        ("head", &names.head, "torso"),
    ]
    .into_iter()
    .filter_map(|(task, named, from)| {
        let (link, axes) = named.as_ref()?;
        Some(readme::task_axes(task, link, axes, from))
    })
    .collect();
    axis_notes.extend(trim_axes_at_rest(
        &model, &collision, &q_stand, &mut names, scale,
    )?);
    let [stand, reach] = behaviours(&names, scale);

    // The files.
    let collision_json = to_json("collision.json", &collision)?;
    RobotCollision::from_json_str(&String::from_utf8_lossy(&collision_json))
        .and_then(|c| c.validate(&model))
        .map_err(|e| ImportError::Invalid {
            what: "collision.json".into(),
            message: e.to_string(),
        })?;
    let manifest = RobotManifest {
        base: if floating {
            Base::Floating
        } else {
            Base::Fixed
        },
    };
    let mut files = Files::new();
    files.insert(PathBuf::from(format!("{id}.urdf")), bytes.clone());
    files.insert(
        PathBuf::from(MANIFEST_FILE),
        to_json("robot.json", &manifest)?,
    );
    files.insert(PathBuf::from("collision.json"), collision_json);
    files.insert(
        PathBuf::from("behaviours/stand.json"),
        to_json("behaviours/stand.json", &stand)?,
    );
    files.insert(
        PathBuf::from("behaviours/reach.json"),
        to_json("behaviours/reach.json", &reach)?,
    );

    let mut tight: Vec<f64> = capsule_rows.iter().filter_map(|r| r.tightness).collect();
    tight.sort_by(f64::total_cmp);
    let capsule_tightness = (!tight.is_empty()).then(|| tight[tight.len() / 2]);
    let pick = |link: &str, why: &str| Pick {
        link: link.to_string(),
        why: why.to_string(),
    };
    let facts = Facts {
        id: id.clone(),
        urdf: path.display().to_string(),
        urdf_sha256: urdf_sha256.clone(),
        urdf_bytes: bytes.len(),
        robot_name: robot.name.clone(),
        meshes: geometry.meshes.clone(),
        nq: model.nq,
        nv: model.nv,
        mass: model.total_mass(),
        fixed_base: !floating,
        base_reason,
        feet: foot_links
            .as_ref()
            .map(|[l, r]| [pick(l, &feet_why[0]), pick(r, &feet_why[1])]),
        soles: soles
            .iter()
            .map(|s| (s.sole.clone(), s.footprint, s.widened))
            .collect(),
        hands: hand_primitives
            .iter()
            .zip(&hands)
            .zip(&hands_why)
            .map(|((p, l), w)| (p.clone(), pick(l, w)))
            .collect(),
        head: head.as_ref().map(|h| pick(h, &head_why)),
        torso: torso_link
            .as_ref()
            .map(|t| pick(t, "the body the arms (and head) branch from")),
        capsules: capsule_rows,
        pairs: collision.self_collision_pairs.len(),
        adjacent_pairs: adjacent,
        overlapping,
        safety,
        activation,
        active_at_rest,
        standing,
        standing_posture: collision.standing_posture.clone(),
        bends,
        moved,
        scale: scale.0,
        length,
        measure: measure.to_string(),
        arm_capsules: names.arm_capsules.clone(),
        task_axes: axis_notes,
        prismatic: names.prismatic.clone(),
        warnings: warnings.clone(),
    };
    files.insert(
        PathBuf::from("README.md"),
        readme::render(&facts).into_bytes(),
    );

    let report = ImportReport {
        id: id.clone(),
        dir: opts.out.join(&id),
        urdf_sha256,
        nv: model.nv,
        mass: model.total_mass(),
        fixed_base: !floating,
        feet: foot_links,
        hands,
        hand_primitives,
        head,
        torso: torso_link,
        capsules: collision.capsules.len(),
        self_collision_pairs: collision.self_collision_pairs.len(),
        scale: scale.0,
        base_height: standing.as_ref().map(|s| s.base_height),
        sole_height_error: standing.as_ref().map(|s| s.sole_error),
        com_offset: standing.as_ref().map(|s| s.com_offset),
        capsule_tightness,
        unchanged: false,
        warnings,
    };
    Ok((files, report))
}

/// The check of the complete folder before it is renamed into place: the
/// robot loads as every service loads it (`strata_model::LoadedRobot`,
/// which reads `robot.json`), and each behaviour, read by the behaviour
/// loader, builds into a controller on it.
pub(crate) fn check(dir: &Path) -> Result<(), ImportError> {
    let invalid = |what: &str, message: String| ImportError::Invalid {
        what: what.to_string(),
        message,
    };
    let urdf = std::fs::read_dir(dir)
        .map_err(|source| ImportError::Write {
            path: dir.to_path_buf(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "urdf"))
        .ok_or_else(|| invalid("robot folder", "no URDF written".into()))?;
    let robot = strata_model::LoadedRobot::from_urdf(&urdf)
        .map_err(|e| invalid("robot folder", e.to_string()))?;
    let model = Arc::new(robot.model);
    for name in ["stand", "reach"] {
        let path = strata_behaviours::behaviour_path(dir, name);
        let what = format!("behaviours/{name}.json");
        let spec =
            strata_behaviours::read_behaviour(&path).map_err(|e| invalid(&what, e.to_string()))?;
        strata_behaviours::build_controller(&model, Some(&robot.collision), &spec)
            .map_err(|e| invalid(&what, e.to_string()))?;
    }
    Ok(())
}

/// Keeps the elements of `v` whose flag in `keep` is set.
fn retain_by<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut flags = keep.iter();
    v.retain(|_| flags.next().copied().unwrap_or(true));
}

/// `v` as pretty JSON with a final newline.
fn to_json<T: serde::Serialize>(what: &str, v: &T) -> Result<Vec<u8>, ImportError> {
    let mut out = serde_json::to_vec_pretty(v).map_err(|e| ImportError::Invalid {
        what: what.to_string(),
        message: e.to_string(),
    })?;
    out.push(b'\n');
    Ok(out)
}

/// The id a URDF file name gives: lower case, other characters than
/// `a-z`, `0-9`, `_` made `_`, at most 64 characters.
fn default_id(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    stem.to_lowercase()
        .chars()
        .map(|c| {
            if c.is_ascii_lowercase() || c.is_ascii_digit() {
                c
            } else {
                '_'
            }
        })
        .take(strata_schemas::keys::MAX_ID_LEN)
        .collect()
}

/// The frame of a link known to exist.
fn frame(model: &Model, link: &str) -> FrameId {
    model.frame_id(link).unwrap_or(FrameId(0))
}

/// Control cycles run at the standing posture before the margins of
/// `reach` are read: its primitives have blended in.
const REST_CYCLES: usize = 300;

/// Each primitive's name and margin.
type Margins = Vec<(String, f64)>;

/// The margin of each primitive of `spec` at rest in configuration `q`.
fn margins_at_rest(
    model: &Arc<Model>,
    collision: &RobotCollision,
    spec: &strata_schemas::BehaviourSpec,
    q: &[f64],
) -> Result<(f64, Margins), ImportError> {
    let invalid = |message: String| ImportError::Invalid {
        what: "behaviours/reach.json".into(),
        message,
    };
    let mut controller = strata_behaviours::build_controller(model, Some(collision), spec)
        .map_err(|e| invalid(e.to_string()))?;
    let v = vec![0.0; model.nv];
    for _ in 0..REST_CYCLES {
        controller
            .update(q, &v, 0.001)
            .map_err(|e| invalid(e.to_string()))?;
    }
    let margins = controller
        .primitives()
        .iter()
        .map(|p| (p.name.clone(), p.state.margin))
        .collect();
    Ok((controller.options().feasibility_threshold, margins))
}

/// Makes the orientation tasks of `reach` (torso, head) feasible at rest:
/// while one of them, controlling two axes or more, has a margin below the
/// feasibility threshold at the standing posture `q` (the robot can turn it
/// about one axis far less readily than about another: Talos' head yaws
/// through a 2-DoF neck), the axis whose removal leaves it the largest
/// margin is dropped. Returns one README line per axis dropped.
fn trim_axes_at_rest(
    model: &Model,
    collision: &RobotCollision,
    q: &[f64],
    names: &mut Names,
    scale: Scale,
) -> Result<Vec<String>, ImportError> {
    const AXES: [&str; 3] = ["x (roll)", "y (pitch)", "z (yaw)"];
    let model = Arc::new(model.clone());
    let at_rest = |names: &Names| {
        let [_, reach] = behaviours(names, scale);
        margins_at_rest(&model, collision, &reach, q)
    };
    let margin = |margins: &[(String, f64)], task: &str| {
        margins
            .iter()
            .find(|(n, _)| n == task)
            .map_or(1.0, |(_, m)| *m)
    };
    let (threshold, mut margins) = at_rest(names)?;
    let mut notes = Vec::new();
    loop {
        let weak = ["head", "torso"].into_iter().find(|task| {
            let axes = task_axes(names, task);
            axes.iter().filter(|a| **a).count() > 1 && margin(&margins, task) < threshold
        });
        let Some(task) = weak else {
            return Ok(notes);
        };
        let before = margin(&margins, task);
        let axes = task_axes(names, task);
        // The axis whose removal leaves the task the largest margin, with
        // the margins of every primitive then (the next round's).
        let mut best: Option<(usize, f64, Margins)> = None;
        for i in (0..3).filter(|&i| axes[i]) {
            let mut without = axes;
            without[i] = false;
            set_task_axes(names, task, without);
            let (_, m) = at_rest(names)?;
            let after = margin(&m, task);
            if best.as_ref().is_none_or(|(_, b, _)| after > *b) {
                best = Some((i, after, m));
            }
        }
        let (axis, after, kept_margins) = best.expect("two axes or more");
        let mut kept = axes;
        kept[axis] = false;
        set_task_axes(names, task, kept);
        margins = kept_margins;
        notes.push(format!(
            "`{task}` leaves out rotation about {}: with it the task's margin at rest is {before:.3}, below the feasibility threshold {threshold}; without it {after:.3}",
            AXES[axis]
        ));
    }
}

fn task_axes(names: &Names, task: &str) -> [bool; 3] {
    let named = if task == "head" {
        &names.head
    } else {
        &names.torso
    };
    named.as_ref().map_or([false; 3], |(_, a)| *a)
}

fn set_task_axes(names: &mut Names, task: &str, axes: [bool; 3]) {
    let named = if task == "head" {
        &mut names.head
    } else {
        &mut names.torso
    };
    if let Some((_, a)) = named {
        *a = axes;
    }
}

/// The world axes (x, y, z) about which the revolute joints from body
/// `from` up to body `to` (excluded; the root when `None`) turn at the
/// neutral configuration, each within 25 degrees of one: what an
/// orientation task on `from` can control relative to `to`.
fn turning_axes(tree: &Tree, from: usize, to: Option<usize>) -> [bool; 3] {
    let mut axes = [false; 3];
    let mut body = Some(from);
    while let Some(b) = body.filter(|&b| Some(b) != to) {
        if let Some(a) = posture::world_axis(tree, b) {
            for (i, on) in axes.iter_mut().enumerate() {
                *on |= a.0[i].abs() >= 0.9;
            }
        }
        body = tree.model.bodies[b].parent.map(|p| p.0);
    }
    axes
}

/// The body carrying a link (`None`: welded to the world, or unknown).
fn body_of(model: &Model, link: &str) -> Option<usize> {
    model
        .frame_id(link)
        .and_then(|f| model.frames[f.0].body)
        .map(|b| b.0)
}

/// Checks that an option's link exists and moves.
fn usable_link(model: &Model, option: &'static str, link: &str) -> Result<(), ImportError> {
    if model.frame_id(link).is_none() {
        return Err(ImportError::UnknownLink {
            option,
            link: link.to_string(),
        });
    }
    if body_of(model, link).is_none() {
        return Err(ImportError::UnusableLink {
            option,
            link: link.to_string(),
            reason: "it is welded to the world".into(),
        });
    }
    Ok(())
}

/// Each body's points (body frame): the geometry of every link it carries.
fn body_points(model: &Model, geometry: &Geometry) -> Vec<Vec<Vec3>> {
    let mut out = vec![Vec::new(); model.n_bodies()];
    for fr in &model.frames {
        let (Some(b), Some(g)) = (fr.body, geometry.links.get(&fr.name)) else {
            continue;
        };
        out[b.0].extend(g.points.iter().map(|p| fr.body_from_frame.act_point(p)));
    }
    out
}

/// The links whose geometry a body's capsule bounds, with their source.
fn sources(model: &Model, geometry: &Geometry, b: usize) -> String {
    let list: Vec<String> = model
        .frames
        .iter()
        .filter(|f| f.body.map(|x| x.0) == Some(b))
        .filter_map(|f| {
            geometry
                .links
                .get(&f.name)
                .map(|g| format!("{} ({})", f.name, g.source.as_str()))
        })
        .collect();
    list.join(", ")
}

/// Lowest world z of a body's points at the neutral configuration.
fn lowest_z(tree: &Tree, b: usize) -> f64 {
    tree.world_points(b)
        .map(|p| p.z())
        .fold(tree.origin(b).z(), f64::min)
}

/// A link fixed to the torso body whose name contains `head`.
fn head_frame(model: &Model, torso: usize) -> Option<String> {
    model
        .frames
        .iter()
        .filter(|f| f.body.map(|b| b.0) == Some(torso) && f.name != model.bodies[torso].name)
        .find(|f| f.name.to_lowercase().contains("head"))
        .map(|f| f.name.clone())
}

/// The capsules of the reaching arm for obstacle avoidance: the hand's,
/// then the longest others, at most [`ARM_CAPSULES`], hand first.
fn reaching_capsules(
    collision: &RobotCollision,
    capsule_body: &[usize],
    chain: &[usize],
    hand: usize,
) -> Vec<String> {
    let on = |b: usize| capsule_body.iter().position(|&x| x == b);
    let mut out: Vec<usize> = on(hand).into_iter().collect();
    let mut rest: Vec<(f64, usize, usize)> = chain
        .iter()
        .enumerate()
        .filter(|&(_, &b)| b != hand)
        .filter_map(|(k, &b)| {
            on(b).map(|i| {
                let c = &collision.capsules[i];
                ((Vec3(c.b) - Vec3(c.a)).norm() + 2.0 * c.radius, k, i)
            })
        })
        .collect();
    rest.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
    let mut picked: Vec<(usize, usize)> = rest
        .iter()
        .take(ARM_CAPSULES - out.len())
        .map(|&(_, k, i)| (k, i))
        .collect();
    // Hand first, then towards the shoulder.
    picked.sort_by_key(|p| std::cmp::Reverse(p.0));
    out.extend(picked.into_iter().map(|(_, i)| i));
    out.into_iter()
        .map(|i| collision.capsules[i].name.clone())
        .collect()
}

/// Warnings on what the model had to assume: moving links without mass,
/// joints without position or effort limits.
fn model_warnings(model: &Model, robot: &urdf_rs::Robot, warnings: &mut Vec<String>) {
    for (b, body) in model.bodies.iter().enumerate() {
        if body.kind == JointKind::Free {
            if body.inertia.mass == 0.0 {
                warnings.push(format!(
                    "root link '{}' has no mass; assumed massless",
                    body.name
                ));
            }
            continue;
        }
        if body.inertia.mass == 0.0 {
            warnings.push(format!(
                "link '{}' (joint '{}') has no mass; assumed massless: it moves the links attached to it",
                body.name, body.joint_name
            ));
        }
        if body.mimic.is_some() {
            continue;
        }
        let lim = model.limits[b];
        let continuous = robot.joints.iter().any(|j| {
            j.name == body.joint_name && matches!(j.joint_type, urdf_rs::JointType::Continuous)
        });
        let bounded = lim.lower.is_finite() && lim.upper.is_finite();
        if !continuous && !bounded {
            warnings.push(format!(
                "joint '{}' has no position limits (no <limit>, or lower = upper = 0); assumed unbounded: joint_limits has no rows for it",
                body.joint_name
            ));
        }
    }
}
