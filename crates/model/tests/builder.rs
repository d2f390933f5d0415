//! `ModelBuilder` turns URDF into the model the file describes:
//!
//! - every URDF link is a frame, in declaration order, fixed-joint children
//!   (JVRC-1's sensor and camera links) included, and every frame sits where
//!   the URDF tree puts it (forward kinematics written here from the file);
//! - fixed-joint children's inertia is merged into the moving ancestor (mass,
//!   first moment and rotational inertia by the parallel-axis theorem; total
//!   mass; kinetic energy summed link by link);
//! - DoF names follow the depth-first walk of the tree in declaration order;
//! - `lock_joint` gives the full model's dynamics with those joints fixed;
//! - `honour_mimic(true)` gives `A = Gᵀ A_full G`, `tau = Gᵀ tau_full`,
//!   `J = J_full G`, with `q_mimic = multiplier q_master + offset`;
//! - limits, continuous and prismatic joints and the gravity override;
//!
//! on the robots of `robots/` and on the oblique-axis test robot of `common`.
//!
//! The URDF facts are read with `urdf_rs` (the parser) and the tree logic,
//! kinematics and inertia algebra are written here, so the builder's own
//! logic is not reused to check itself.

mod common;

use std::collections::HashMap;

use common::*;
use faer::Mat;
use strata_model::spatial::{Mat3, Se3, Vec3};
use strata_model::*;

fn urdf(name: &str) -> urdf_rs::Robot {
    urdf_rs::read_file(robot_path(name)).unwrap()
}

/// Every robot of `robots/` and the oblique test robot: (label, URDF, model, floating).
fn cases() -> Vec<(&'static str, urdf_rs::Robot, Model, bool)> {
    let mut out: Vec<_> = [("jvrc1", true), ("xarm7", false), ("planar3", false)]
        .into_iter()
        .map(|(name, floating)| {
            let model = ModelBuilder::new()
                .floating(floating)
                .build_from_file(robot_path(name))
                .unwrap();
            (name, urdf(name), model, floating)
        })
        .collect();
    let oblique_urdf = urdf_rs::read_from_string(OBLIQUE_URDF).unwrap();
    out.push(("oblique", oblique_urdf.clone(), oblique(false), false));
    out.push(("oblique floating", oblique_urdf, oblique(true), true));
    out
}

/// URDF roll-pitch-yaw: `Rz(yaw) Ry(pitch) Rx(roll)`, written out here.
fn rpy(r: [f64; 3]) -> Mat3 {
    let rx = axis_angle([1.0, 0.0, 0.0], r[0]);
    let ry = axis_angle([0.0, 1.0, 0.0], r[1]);
    let rz = axis_angle([0.0, 0.0, 1.0], r[2]);
    rz.mul_mat(&ry).mul_mat(&rx)
}

/// Rotation about `axis` (normalized here) by `angle`: `I + s [a] + (1 - c) [a]²`.
fn axis_angle(axis: [f64; 3], angle: f64) -> Mat3 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let a = Vec3::new(axis[0] / n, axis[1] / n, axis[2] / n);
    let k = Mat3::skew(&a);
    Mat3::IDENTITY
        .add(&k.scale(angle.sin()))
        .add(&k.mul_mat(&k).scale(1.0 - angle.cos()))
}

fn pose(p: &urdf_rs::Pose) -> Se3 {
    Se3::new(rpy(p.rpy.0), Vec3(p.xyz.0))
}

fn is_moving(j: &urdf_rs::Joint) -> bool {
    !matches!(j.joint_type, urdf_rs::JointType::Fixed)
}

/// Non-fixed joint names in depth-first order from the root, children in
/// declaration order.
fn depth_first_joints(robot: &urdf_rs::Robot) -> Vec<String> {
    fn walk(robot: &urdf_rs::Robot, link: &str, out: &mut Vec<String>) {
        for j in robot.joints.iter().filter(|j| j.parent.link == link) {
            if is_moving(j) {
                out.push(j.name.clone());
            }
            walk(robot, &j.child.link, out);
        }
    }
    let root = robot
        .links
        .iter()
        .find(|l| robot.joints.iter().all(|j| j.child.link != l.name))
        .unwrap();
    let mut out = Vec::new();
    walk(robot, &root.name, &mut out);
    out
}

/// World placement of every URDF link at `q`, by walking the URDF tree.
/// `position(joint)` gives a moving joint's position.
fn urdf_placements(
    robot: &urdf_rs::Robot,
    root: Se3,
    position: &dyn Fn(&str) -> f64,
) -> HashMap<String, Se3> {
    let mut placed = HashMap::new();
    let root_link = robot
        .links
        .iter()
        .find(|l| robot.joints.iter().all(|j| j.child.link != l.name))
        .unwrap();
    placed.insert(root_link.name.clone(), root);
    let mut stack = vec![root_link.name.clone()];
    while let Some(link) = stack.pop() {
        let p = placed[&link];
        for j in robot.joints.iter().filter(|j| j.parent.link == link) {
            let at_origin = p.compose(&pose(&j.origin));
            let motion = match j.joint_type {
                urdf_rs::JointType::Fixed => Se3::IDENTITY,
                urdf_rs::JointType::Prismatic => {
                    let a = j.axis.xyz.0;
                    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                    let d = position(&j.name) / n;
                    Se3::new(Mat3::IDENTITY, Vec3::new(a[0] * d, a[1] * d, a[2] * d))
                }
                _ => Se3::new(axis_angle(j.axis.xyz.0, position(&j.name)), Vec3::ZERO),
            };
            placed.insert(j.child.link.clone(), at_origin.compose(&motion));
            stack.push(j.child.link.clone());
        }
    }
    placed
}

#[track_caller]
fn assert_se3_close(what: &str, got: &Se3, want: &Se3, tol: f64) {
    assert_vec_close(
        &format!("{what} translation"),
        &got.translation.0,
        &want.translation.0,
        tol,
    );
    for r in 0..3 {
        assert_vec_close(
            &format!("{what} rotation row {r}"),
            &got.rotation.0[r],
            &want.rotation.0[r],
            tol,
        );
    }
}

/// The base placement encoded in `q[0..7]`.
fn base_placement(q: &[f64]) -> Se3 {
    let [x, y, z, w] = [q[3], q[4], q[5], q[6]];
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    let r = Mat3([
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]);
    Se3::new(r, Vec3::new(q[0], q[1], q[2]))
}

#[test]
fn every_urdf_link_is_a_frame_in_declaration_order() {
    for (name, robot, model, _) in cases() {
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        let frames: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(
            frames, links,
            "{name}: frames are the URDF links in declaration order"
        );
        for l in &links {
            assert!(model.frame_id(l).is_some(), "{name}: link {l} has no frame");
        }
    }
    let model = jvrc1();
    // The massless sensor and marker links of JVRC-1 (its README) are frames.
    for l in [
        "base_link",
        "gsensor",
        "gyrometer",
        "rfsensor",
        "lfsensor",
        "rcamera",
        "lcamera",
        "dcamera",
        "ranger",
        "rhsensor",
        "lhsensor",
        "r_wrist",
        "l_wrist",
        "r_ankle",
        "l_ankle",
    ] {
        model.frame(l).unwrap_or_else(|e| panic!("{e}"));
    }
    assert!(
        matches!(model.frame("no_such_link"), Err(ModelError::UnknownFrame { name }) if name == "no_such_link")
    );
}

/// The symmetric inertia tensor of a URDF `<inertia>` element.
fn inertia_tensor(t: &urdf_rs::Inertia) -> Mat3 {
    Mat3([
        [t.ixx, t.ixy, t.ixz],
        [t.ixy, t.iyy, t.iyz],
        [t.ixz, t.iyz, t.izz],
    ])
}

#[test]
fn every_frame_sits_where_the_urdf_tree_puts_it() {
    for (name, robot, model, floating) in cases() {
        let mut rng = SplitMix64(201);
        let mut data = Data::new(&model);
        for _ in 0..3 {
            let q = random_q(&model, &mut rng);
            frames_forward_kinematics(&model, &mut data, &q);
            let root = if floating {
                base_placement(&q)
            } else {
                Se3::IDENTITY
            };
            let position = |j: &str| q[model.bodies[model.joint_body(j).unwrap().0].idx_q];
            let want = urdf_placements(&robot, root, &position);
            for (fi, f) in model.frames.iter().enumerate() {
                assert_se3_close(
                    &format!("{name}: frame {}", f.name),
                    &data.world_from_frame[fi],
                    &want[&f.name],
                    1e-12,
                );
            }
        }
    }
}

#[test]
fn fixed_joint_children_inertia_is_merged_into_the_moving_ancestor() {
    for (name, robot, model, _) in cases() {
        let inertial: HashMap<&str, &urdf_rs::Inertial> = robot
            .links
            .iter()
            .map(|l| (l.name.as_str(), &l.inertial))
            .collect();
        for (bi, body) in model.bodies.iter().enumerate() {
            let (mut m, mut h, mut rot) = (0.0, Vec3::ZERO, Mat3::ZERO);
            for f in model.frames.iter().filter(|f| f.body == Some(BodyId(bi))) {
                let i = inertial[f.name.as_str()];
                let ml = i.mass.value;
                if ml == 0.0 {
                    continue;
                }
                let tensor = inertia_tensor(&i.inertia);
                let x = f.body_from_frame.compose(&pose(&i.origin));
                let c = x.translation;
                let at_com = x.rotation.mul_mat(&tensor).mul_mat_tr(&x.rotation);
                // Parallel axis: I_o = I_c + m (|c|² E - c cᵀ).
                let cc = Mat3(core::array::from_fn(|r| {
                    core::array::from_fn(|s| c.0[r] * c.0[s])
                }));
                let shift = Mat3::IDENTITY.scale(c.dot(&c)).sub(&cc).scale(ml);
                m += ml;
                h += c.scale(ml);
                rot = rot.add(&at_com).add(&shift);
            }
            let what = format!("{name}: body {} (joint {})", body.name, body.joint_name);
            assert!(
                close(body.inertia.mass, m, 1e-12),
                "{what}: mass {} vs {m}",
                body.inertia.mass
            );
            assert_vec_close(
                &format!("{what} first moment"),
                &body.inertia.first_moment.0,
                &h.0,
                1e-12,
            );
            for r in 0..3 {
                assert_vec_close(
                    &format!("{what} rotational row {r}"),
                    &body.inertia.rotational.0[r],
                    &rot.0[r],
                    1e-12,
                );
            }
        }
    }
}

#[test]
fn total_mass_is_the_urdf_sum_of_link_masses() {
    let sum = |robot: &urdf_rs::Robot| {
        robot
            .links
            .iter()
            .map(|l| l.inertial.mass.value)
            .sum::<f64>()
    };
    let link_mass = |robot: &urdf_rs::Robot, n: &str| {
        robot
            .links
            .iter()
            .find(|l| l.name == n)
            .unwrap()
            .inertial
            .mass
            .value
    };
    let robot = urdf("jvrc1");
    assert!(close(sum(&robot), 62.4, 1e-12));
    assert!(
        close(jvrc1().total_mass(), sum(&robot), 1e-12),
        "jvrc1 floating: {} vs {}",
        jvrc1().total_mass(),
        sum(&robot)
    );
    assert!(close(Data::new(&jvrc1()).mass, 62.4, 1e-12));
    // With a fixed base, PELVIS_S is welded to the world (joint `waist`) and not counted.
    let fixed = ModelBuilder::new()
        .build_from_file(robot_path("jvrc1"))
        .unwrap();
    assert_eq!((fixed.nq, fixed.nv), (44, 44));
    assert!(close(
        fixed.total_mass(),
        sum(&robot) - link_mass(&robot, "PELVIS_S"),
        1e-12
    ));
    let robot = urdf("xarm7");
    assert!(close(
        xarm7().total_mass(),
        sum(&robot) - link_mass(&robot, "link_base"),
        1e-12
    ));
    assert!(close(xarm7().total_mass(), 10.4315, 1e-12));
    assert!(close(planar3().total_mass(), 2.4, 1e-12));
}

#[test]
fn kinetic_energy_equals_the_sum_over_urdf_links() {
    // ½ m |v_c|² + ½ ωᵀ I_c ω for every URDF link, from its frame's velocity:
    // a merged body carries exactly the inertia of the links welded to it.
    for (name, robot, model, _) in cases() {
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(202);
        for s in 0..3 {
            let q = random_q(&model, &mut rng);
            let v = random_vec(model.nv, &mut rng, 1.0);
            forward_velocity(&model, &mut data, &q, &v);
            update_frame_placements(&model, &mut data);
            let mut ke = 0.0;
            for (fi, link) in robot.links.iter().enumerate() {
                let i = &link.inertial;
                if i.mass.value == 0.0 || model.frames[fi].body.is_none() {
                    continue;
                }
                let tensor = inertia_tensor(&i.inertia);
                let o = data.world_from_frame[fi].compose(&pose(&i.origin));
                let tw = frame_velocity(&model, &data, FrameId(fi), Reference::LocalWorldAligned);
                let r = o.translation - data.world_from_frame[fi].translation;
                let vc = tw.linear + tw.angular.cross(&r);
                let iw = o.rotation.mul_mat(&tensor).mul_mat_tr(&o.rotation);
                ke += 0.5 * i.mass.value * vc.dot(&vc)
                    + 0.5 * tw.angular.dot(&iw.mul_vec(&tw.angular));
            }
            let got = kinetic_energy(&model, &data);
            assert!(
                close(got, ke, 1e-12),
                "{name} state {s}: kinetic energy {got} vs link sum {ke}"
            );
        }
    }
}

#[test]
fn dof_names_follow_the_depth_first_walk_in_declaration_order() {
    for (name, robot, model, floating) in cases() {
        let mut want: Vec<String> = Vec::new();
        if floating {
            want.extend(
                [
                    "base_x", "base_y", "base_z", "base_rx", "base_ry", "base_rz",
                ]
                .map(String::from),
            );
        }
        want.extend(depth_first_joints(&robot));
        assert_eq!(model.dof_names, want, "{name}");
        assert_eq!(model.nv, want.len());
        assert_eq!(model.nq, want.len() + usize::from(floating));
        // Bodies are stored parent first, and each joint's velocity index is its name's.
        for (i, b) in model.bodies.iter().enumerate() {
            if let Some(p) = b.parent {
                assert!(
                    p.0 < i,
                    "{name}: body {} has parent {} after it",
                    b.name,
                    p.0
                );
            }
            if b.kind != JointKind::Free {
                assert_eq!(
                    model.dof_index(&b.joint_name),
                    Some(b.idx_v),
                    "{name}: {}",
                    b.joint_name
                );
            }
        }
    }
    // A root with three children declared out of name order, each with a child.
    let mut star = String::from(r#"<robot name="star"><link name="root"/>"#);
    for (j, parent, child) in [
        ("zc", "root", "c"),
        ("zc2", "c", "c2"),
        ("ya", "root", "a"),
        ("ya2", "a", "a2"),
        ("xb", "root", "b"),
        ("xb2", "b", "b2"),
    ] {
        star += &format!(
            r#"<link name="{child}"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
<joint name="{j}" type="continuous"><parent link="{parent}"/><child link="{child}"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit effort="10" velocity="10"/></joint>"#
        );
    }
    star += "</robot>";
    for floating in [false, true] {
        let model = ModelBuilder::new()
            .floating(floating)
            .build_from_str(&star)
            .unwrap();
        let joints: Vec<&str> = model
            .dof_names
            .iter()
            .map(String::as_str)
            .filter(|n| !n.starts_with("base_"))
            .collect();
        assert_eq!(
            joints,
            ["zc", "zc2", "ya", "ya2", "xb", "xb2"],
            "star, floating {floating}"
        );
        assert_eq!(model.dof_names, {
            let mut w: Vec<String> = Vec::new();
            if floating {
                w.extend(
                    [
                        "base_x", "base_y", "base_z", "base_rx", "base_ry", "base_rz",
                    ]
                    .map(String::from),
                );
            }
            w.extend(depth_first_joints(
                &urdf_rs::read_from_string(&star).unwrap(),
            ));
            w
        });
    }
    let model = jvrc1();
    // The file declares the right leg first (Pinocchio sorts by name instead).
    assert_eq!(&model.dof_names[6..9], ["R_HIP_P", "R_HIP_R", "R_HIP_Y"]);
    assert_eq!(
        xarm7().dof_names,
        (1..=7).map(|k| format!("joint{k}")).collect::<Vec<_>>()
    );
}

/// The 10 mimic finger joints of JVRC-1 and the two thumbs they follow, with
/// positions inside their limits (and different from one another).
const LOCKED: [(&str, f64); 12] = [
    ("R_UTHUMB", -0.3),
    ("R_LTHUMB", -0.7),
    ("R_UINDEX", 0.4),
    ("R_LINDEX", 0.9),
    ("R_ULITTLE", 0.2),
    ("R_LLITTLE", 1.1),
    ("L_UTHUMB", 0.5),
    ("L_LTHUMB", 0.6),
    ("L_UINDEX", -0.8),
    ("L_LINDEX", -0.3),
    ("L_ULITTLE", -1.2),
    ("L_LLITTLE", -0.1),
];

/// Every frame of `red` in state `s` sits where the full model puts it
/// (`df` after `frames_forward_kinematics` of the full model, same frames).
#[track_caller]
fn assert_frames_agree(s: usize, red: &Model, dr: &Data, df: &Data) {
    for (fi, f) in red.frames.iter().enumerate() {
        assert_se3_close(
            &format!("state {s}: frame {}", f.name),
            &dr.world_from_frame[fi],
            &df.world_from_frame[fi],
            1e-12,
        );
    }
}

/// The full model's `q` for a reduced model's `q`: shared joints copied by
/// name, the others from `other(joint, q_reduced)`.
fn full_q(
    full: &Model,
    red: &Model,
    q_red: &[f64],
    other: &dyn Fn(&str, &[f64]) -> f64,
) -> Vec<f64> {
    let mut q = full.neutral();
    for b in &full.bodies {
        if b.kind == JointKind::Free {
            q[b.idx_q..b.idx_q + 7].copy_from_slice(&q_red[..7]);
        } else if red.dof_index(&b.joint_name).is_some() {
            let rb = &red.bodies[red.joint_body(&b.joint_name).unwrap().0];
            q[b.idx_q] = q_red[rb.idx_q];
        } else {
            q[b.idx_q] = other(&b.joint_name, q_red);
        }
    }
    q
}

#[test]
fn locked_joints_give_the_full_dynamics_with_those_joints_fixed() {
    let full = jvrc1();
    let mut builder = ModelBuilder::new().floating(true);
    for (j, x) in LOCKED {
        builder = builder.lock_joint(j, x);
    }
    let red = builder.build_from_file(robot_path("jvrc1")).unwrap();
    assert_eq!((red.nq, red.nv), (51 - 12, 50 - 12));
    for (j, _) in LOCKED {
        assert!(
            red.dof_index(j).is_none() && red.joint_body(j).is_none(),
            "{j} is still a joint"
        );
    }
    assert!(close(red.total_mass(), full.total_mass(), 1e-12));
    // keep[k] = index in the full model of the reduced model's dof k.
    let keep: Vec<usize> = red
        .dof_names
        .iter()
        .map(|n| full.dof_index(n).unwrap())
        .collect();
    let locked: HashMap<&str, f64> = LOCKED.into_iter().collect();
    let (mut df, mut dr) = (Data::new(&full), Data::new(&red));
    let mut rng = SplitMix64(203);
    for s in 0..3 {
        let qr = random_q(&red, &mut rng);
        let vr = random_vec(red.nv, &mut rng, 1.0);
        let ar = random_vec(red.nv, &mut rng, 1.0);
        let qf = full_q(&full, &red, &qr, &|j, _| locked[j]);
        let (mut vf, mut af) = (vec![0.0; full.nv], vec![0.0; full.nv]);
        for (k, &i) in keep.iter().enumerate() {
            vf[i] = vr[k];
            af[i] = ar[k];
        }
        crba(&full, &mut df, &qf);
        crba(&red, &mut dr, &qr);
        let a_full = Mat::from_fn(red.nv, red.nv, |r, c| df.mass_matrix()[(keep[r], keep[c])]);
        assert_mat_close(
            &format!("state {s}: reduced A vs full A restricted"),
            dr.mass_matrix(),
            a_full.as_ref(),
            1e-12,
        );
        let tf = rnea(&full, &mut df, &qf, &vf, &af).to_vec();
        let tr = rnea(&red, &mut dr, &qr, &vr, &ar).to_vec();
        let want: Vec<f64> = keep.iter().map(|&i| tf[i]).collect();
        assert_vec_close(
            &format!("state {s}: reduced rnea vs full rnea restricted"),
            &tr,
            &want,
            1e-12,
        );
        // Every frame, the locked fingers included, is where the full model puts it.
        frames_forward_kinematics(&full, &mut df, &qf);
        frames_forward_kinematics(&red, &mut dr, &qr);
        assert_frames_agree(s, &red, &dr, &df);
        let qdd = aba(&red, &mut dr, &qr, &vr, &tr).to_vec();
        assert_vec_close(&format!("state {s}: reduced aba(rnea(a))"), &qdd, &ar, 1e-9);
    }
}

/// The `<mimic>` tags of a URDF: joint -> (master, multiplier, offset).
fn mimic_tags(robot: &urdf_rs::Robot) -> HashMap<String, (String, f64, f64)> {
    robot
        .joints
        .iter()
        .filter_map(|j| {
            j.mimic.as_ref().map(|m| {
                (
                    j.name.clone(),
                    (
                        m.joint.clone(),
                        m.multiplier.unwrap_or(1.0),
                        m.offset.unwrap_or(0.0),
                    ),
                )
            })
        })
        .collect()
}

/// JVRC-1 with non-zero mimic offsets (the file's are all zero), so that the
/// offset is exercised too.
fn jvrc1_text_with_offsets() -> String {
    let text = robot_text("jvrc1")
        .replace(
            r#"multiplier="2" offset="0""#,
            r#"multiplier="2" offset="0.1""#,
        )
        .replace(
            r#"multiplier="-2" offset="0""#,
            r#"multiplier="-2" offset="-0.05""#,
        );
    assert_eq!(
        text.matches(r#"offset="0.1""#).count() + text.matches(r#"offset="-0.05""#).count(),
        10
    );
    text
}

/// An inverse-dynamics term of a model at a state `(q, v, a)`.
type Term = fn(&Model, &mut Data, &[f64], &[f64], &[f64]) -> Vec<f64>;

struct MimicCase {
    full: Model,
    red: Model,
    mimic: HashMap<String, (String, f64, f64)>,
    /// `v_full = G v_reduced`.
    g: Mat<f64>,
}

fn mimic_case() -> MimicCase {
    let text = jvrc1_text_with_offsets();
    let full = ModelBuilder::new()
        .floating(true)
        .build_from_str(&text)
        .unwrap();
    let red = ModelBuilder::new()
        .floating(true)
        .honour_mimic(true)
        .build_from_str(&text)
        .unwrap();
    let mimic = mimic_tags(&urdf_rs::read_from_string(&text).unwrap());
    assert_eq!(mimic.len(), 10);
    let mut g = Mat::<f64>::zeros(full.nv, red.nv);
    for (i, n) in full.dof_names.iter().enumerate() {
        match (red.dof_index(n), mimic.get(n)) {
            (Some(k), _) => g[(i, k)] = 1.0,
            (None, Some((master, mult, _))) => g[(i, red.dof_index(master).unwrap())] = *mult,
            (None, None) => panic!("dof {n} is neither kept nor a mimic joint"),
        }
    }
    MimicCase {
        full,
        red,
        mimic,
        g,
    }
}

/// One random state of a [`MimicCase`], in the full and the reduced model.
struct MimicState {
    /// The state's index, for failure messages.
    s: usize,
    qf: Vec<f64>,
    vf: Vec<f64>,
    af: Vec<f64>,
    qr: Vec<f64>,
    vr: Vec<f64>,
    ar: Vec<f64>,
}

impl MimicState {
    /// `what`, named for failure messages as a check of this state.
    fn label(&self, what: &str) -> String {
        format!("state {}: {what}", self.s)
    }
}

impl MimicCase {
    /// State `s`: a random reduced state and the full state it stands for.
    fn state(&self, s: usize, rng: &mut SplitMix64) -> MimicState {
        let qr = random_q(&self.red, rng);
        let vr = random_vec(self.red.nv, rng, 1.0);
        let ar = random_vec(self.red.nv, rng, 1.0);
        let (red, mimic) = (&self.red, &self.mimic);
        let qf = full_q(&self.full, red, &qr, &|j, q| {
            let (master, mult, offset) = &mimic[j];
            mult * q[red.bodies[red.joint_body(master).unwrap().0].idx_q] + offset
        });
        let vf = mat_vec(self.g.as_ref(), &vr);
        let af = mat_vec(self.g.as_ref(), &ar);
        MimicState {
            s,
            qf,
            vf,
            af,
            qr,
            vr,
            ar,
        }
    }

    /// Runs `check` on three states drawn from `SplitMix64(seed)`, with the
    /// full and the reduced model's `Data` (reused) and the generator.
    fn for_three_states(
        &self,
        seed: u64,
        mut check: impl FnMut(&MimicState, &mut Data, &mut Data, &mut SplitMix64),
    ) {
        let (mut df, mut dr) = (Data::new(&self.full), Data::new(&self.red));
        let mut rng = SplitMix64(seed);
        for s in 0..3 {
            let st = self.state(s, &mut rng);
            check(&st, &mut df, &mut dr, &mut rng);
        }
    }

    /// `Gᵀ x`.
    fn gt(&self, x: &[f64]) -> Vec<f64> {
        mat_vec(self.g.transpose(), x)
    }
}

#[test]
fn honoured_mimic_joints_have_no_dof_and_follow_their_master() {
    let model = ModelBuilder::new()
        .floating(true)
        .honour_mimic(true)
        .build_from_file(robot_path("jvrc1"))
        .unwrap();
    assert_eq!((model.nq, model.nv), (51 - 10, 50 - 10));
    let c = mimic_case();
    assert_eq!((c.red.nq, c.red.nv), (41, 40));
    for (j, (master, _, _)) in &c.mimic {
        assert!(c.red.dof_index(j).is_none(), "{j} has a dof");
        assert!(
            c.red.joint_body(j).is_some(),
            "{j} is still a joint (a body)"
        );
        assert!(
            c.red.dof_index(master).is_some(),
            "master {master} has no dof"
        );
    }
    c.for_three_states(204, |st, df, dr, _| {
        frames_forward_kinematics(&c.full, df, &st.qf);
        frames_forward_kinematics(&c.red, dr, &st.qr);
        assert_frames_agree(st.s, &c.red, dr, df);
        // Frame Jacobians: J = J_full G; frame velocities agree.
        compute_joint_jacobians(&c.full, df, &st.qf);
        compute_joint_jacobians(&c.red, dr, &st.qr);
        for fname in [
            "R_LTHUMB_S",
            "R_LINDEX_S",
            "L_LLITTLE_S",
            "L_WRIST_Y_S",
            "rhsensor",
        ] {
            let f = c.red.frame(fname).unwrap();
            for r in [
                Reference::LocalWorldAligned,
                Reference::Local,
                Reference::World,
            ] {
                let jr = jacobian(&c.red, dr, f, r);
                let jf = mat_mul(jacobian(&c.full, df, f, r).as_ref(), c.g.as_ref());
                assert_mat_close(
                    &st.label(&format!("{fname} {r:?} Jacobian")),
                    jr.as_ref(),
                    jf.as_ref(),
                    1e-12,
                );
            }
        }
        // CoM Jacobian: J_com = J_com_full G.
        com_jacobian(&c.full, df, &st.qf);
        com_jacobian(&c.red, dr, &st.qr);
        let want = mat_mul(df.com_jacobian(), c.g.as_ref());
        assert_mat_close(&st.label("J_com"), dr.com_jacobian(), want.as_ref(), 1e-12);
        forward_velocity(&c.full, df, &st.qf, &st.vf);
        forward_velocity(&c.red, dr, &st.qr, &st.vr);
        let f = c.red.frame("R_LLITTLE_S").unwrap();
        let (a, b) = (
            frame_velocity(&c.red, dr, f, Reference::World),
            frame_velocity(&c.full, df, f, Reference::World),
        );
        let fingertip = st.label("fingertip velocity");
        assert_vec_close(&fingertip, &a.to_array(), &b.to_array(), 1e-12);
        // The mimic model's position vector integrates only the free dofs.
        let q2 = integrated(&c.red, &st.qr, &st.vr);
        let mut back = vec![0.0; c.red.nv];
        difference(&c.red, &st.qr, &q2, &mut back);
        assert_vec_close(&st.label("difference(integrate)"), &back, &st.vr, 1e-10);
    });
}

#[test]
fn honoured_mimic_mass_matrix_is_g_transpose_a_full_g() {
    let c = mimic_case();
    c.for_three_states(205, |st, df, dr, rng| {
        crba(&c.full, df, &st.qf);
        crba(&c.red, dr, &st.qr);
        let want = mat_mul(
            mat_mul(c.g.transpose(), df.mass_matrix()).as_ref(),
            c.g.as_ref(),
        );
        assert_mat_close(&st.label("A"), dr.mass_matrix(), want.as_ref(), 1e-12);
        // The dense factorization of the coupled A still solves A x = b.
        cholesky_decompose(&c.red, dr);
        let b = random_vec(c.red.nv, rng, 1.0);
        let mut x = b.clone();
        cholesky_solve(&c.red, dr, &mut x);
        let ax = mat_vec(dr.mass_matrix(), &x);
        assert_vec_close(&st.label("A (A⁻¹ b)"), &ax, &b, 1e-10);
    });
}

/// Regression: the backward pass once overwrote a master's torque after its
/// mimic joints (visited first) had added their share to it.
#[test]
fn honoured_mimic_inverse_dynamics_is_g_transpose_tau_full() {
    let c = mimic_case();
    let terms: [(&str, Term); 3] = [
        ("rnea", |m, d, q, v, a| rnea(m, d, q, v, a).to_vec()),
        ("nle", |m, d, q, v, _| {
            nonlinear_effects(m, d, q, v).to_vec()
        }),
        ("g", |m, d, q, _, _| gravity_torques(m, d, q).to_vec()),
    ];
    c.for_three_states(206, |st, df, dr, _| {
        for (what, term) in terms {
            let want = c.gt(&term(&c.full, df, &st.qf, &st.vf, &st.af));
            let got = term(&c.red, dr, &st.qr, &st.vr, &st.ar);
            assert_vec_close(&st.label(what), &got, &want, 1e-12);
        }
    });
}

#[test]
fn honoured_mimic_aba_inverts_rnea() {
    let c = mimic_case();
    c.for_three_states(207, |st, df, dr, _| {
        let tau = rnea(&c.red, dr, &st.qr, &st.vr, &st.ar).to_vec();
        let back = aba(&c.red, dr, &st.qr, &st.vr, &tau);
        assert_vec_close(&st.label("aba(rnea(a))"), back, &st.ar, 1e-9);
        // And against the physically right torques Gᵀ tau_full.
        let tau = c.gt(rnea(&c.full, df, &st.qf, &st.vf, &st.af));
        let back = aba(&c.red, dr, &st.qr, &st.vr, &tau);
        assert_vec_close(&st.label("aba(Gᵀ tau_full)"), back, &st.ar, 1e-9);
    });
}

#[test]
// The literals are the URDF's own digits (some happen to be near pi/4 or pi).
#[allow(clippy::approx_constant)]
fn joint_limits_are_read_from_the_urdf() {
    let model = jvrc1();
    let limits = model.dof_limits();
    let check = |joint: &str, lower: f64, upper: f64, effort: f64, velocity: f64| {
        let want = JointLimits {
            lower,
            upper,
            effort,
            velocity,
        };
        assert_eq!(
            model.body_limits(model.joint_body(joint).unwrap()),
            want,
            "{joint}"
        );
        assert_eq!(limits[model.dof_index(joint).unwrap()], want, "{joint}");
    };
    // Values as written in robots/jvrc1/jvrc1.urdf.
    check("R_HIP_P", -2.09439510239, 0.785398163397, 100.0, 12.56636);
    check("R_KNEE", 0.0, 2.61799387799, 100.0, 14.66075);
    check("L_HIP_R", -0.349065850399, 0.785398163397, 100.0, 8.90117);
    check("R_ELBOW_P", -2.53072741539, 0.0, 100.0, 9.42477);
    check("L_UTHUMB", -0.0, 0.785398163397, 100.0, 6.80678);
    for (k, l) in limits.iter().enumerate().take(6) {
        assert_eq!(*l, JointLimits::NONE, "base dof {k} is unbounded");
    }
    let x = xarm7();
    assert_eq!(
        x.dof_limits()[3],
        JointLimits {
            lower: -0.19198,
            upper: 3.927,
            effort: 30.0,
            velocity: 3.14
        }
    );
    assert_eq!(
        x.dof_limits()[5],
        JointLimits {
            lower: -1.69297,
            upper: 3.141592653589793,
            effort: 20.0,
            velocity: 3.14
        }
    );
    // random_configuration stays inside the limits.
    let mut rng = SplitMix64(208);
    for _ in 0..20 {
        let q = random_q(&model, &mut rng);
        for b in model.bodies.iter().filter(|b| b.kind != JointKind::Free) {
            let l = model.body_limits(model.joint_body(&b.joint_name).unwrap());
            assert!(
                l.lower <= q[b.idx_q] && q[b.idx_q] <= l.upper,
                "{} = {}",
                b.joint_name,
                q[b.idx_q]
            );
        }
    }
}

/// A two-link arm: a continuous joint, then a joint given by `second`.
fn tiny_urdf(second: &str) -> String {
    format!(
        r#"<robot name="tiny">
  <link name="base"/>
  <link name="a">
    <inertial><origin xyz="0.1 0 0"/><mass value="1.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
  </link>
  <link name="b">
    <inertial><origin xyz="0 0 0"/><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/>
    <limit effort="5" velocity="2"/>
  </joint>
  {second}
</robot>"#
    )
}

#[test]
fn continuous_joint_has_infinite_position_limits() {
    let text = tiny_urdf(
        r#"<joint name="free_elbow" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit effort="10" velocity="10"/></joint>"#,
    );
    let model = ModelBuilder::new().build_from_str(&text).unwrap();
    assert_eq!(model.dof_names, ["spin", "free_elbow"]);
    assert_eq!(
        (model.nq, model.nv),
        (2, 2),
        "a continuous joint has one coordinate"
    );
    let spin = model.body_limits(model.joint_body("spin").unwrap());
    assert_eq!(
        spin,
        JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: 5.0,
            velocity: 2.0
        }
    );
    // A revolute joint whose <limit> has no lower and upper (URDF 1.0: both
    // zero) is read as unbounded in position too.
    assert_eq!(
        model.body_limits(model.joint_body("free_elbow").unwrap()),
        JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: 10.0,
            velocity: 10.0
        }
    );
    // Random configurations of unbounded joints fall in [-pi, pi]; the
    // continuous joint integrates past pi without wrapping.
    let mut rng = SplitMix64(209);
    for _ in 0..20 {
        let q = random_q(&model, &mut rng);
        assert!(q.iter().all(|x| x.abs() <= core::f64::consts::PI), "{q:?}");
    }
    let q = integrated(&model, &[3.0, 0.0], &[0.5, 0.0]);
    assert_eq!(q, [3.5, 0.0]);
}

#[test]
fn prismatic_joint_translates_along_its_axis() {
    let text = tiny_urdf(
        r#"<joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/><axis xyz="0 0 2"/><limit lower="-0.1" upper="0.4" effort="50" velocity="1"/></joint>"#,
    );
    let model = ModelBuilder::new().build_from_str(&text).unwrap();
    assert!(
        matches!(model.bodies[1].kind, JointKind::Prismatic { axis } if axis == Vec3::new(0.0, 0.0, 1.0)),
        "axis normalized"
    );
    let mut data = Data::new(&model);
    let b = model.frame("b").unwrap();
    frames_forward_kinematics(&model, &mut data, &[0.0, 0.25]);
    assert_vec_close(
        "b position",
        &data.world_from_frame[b.0].translation.0,
        &[0.3, 0.0, 0.25],
        1e-15,
    );
    // The slide carries link b (2 kg) straight up: A[1][1] = 2, g[1] = 2 * 9.81.
    crba(&model, &mut data, &[0.7, 0.25]);
    assert!(close(data.mass_matrix()[(1, 1)], 2.0, 1e-12));
    let g = gravity_torques(&model, &mut data, &[0.7, 0.25]).to_vec();
    assert!(
        close(g[1], 2.0 * 9.81, 1e-12) && g[0].abs() < 1e-12,
        "{g:?}"
    );
    assert_eq!(
        model.body_limits(BodyId(1)),
        JointLimits {
            lower: -0.1,
            upper: 0.4,
            effort: 50.0,
            velocity: 1.0
        }
    );
}

#[test]
fn gravity_override_scales_generalized_gravity() {
    let q = [0.3, -0.5, 1.1];
    let default = planar3();
    let moon = ModelBuilder::new()
        .gravity([0.0, 0.0, -1.62])
        .build_from_file(robot_path("planar3"))
        .unwrap();
    let weightless = ModelBuilder::new()
        .gravity([0.0, 0.0, 0.0])
        .build_from_file(robot_path("planar3"))
        .unwrap();
    let g = gravity_torques(&default, &mut Data::new(&default), &q).to_vec();
    let gm = gravity_torques(&moon, &mut Data::new(&moon), &q).to_vec();
    assert_vec_close("moon gravity", &gm, &scaled(&g, 1.62 / 9.81), 1e-12);
    let g0 = gravity_torques(&weightless, &mut Data::new(&weightless), &q).to_vec();
    assert_vec_close("no gravity", &g0, &[0.0; 3], 1e-15);
}
