//! Bad robots (issue 12, part 5): each flaw gives a clear error or a
//! warning naming the link or joint and what was assumed, never a panic and
//! never a half-written folder. The robot is a small synthetic humanoid
//! made here (6-DoF legs, 3-DoF arms, a neck), in every flawed variant.

mod common;

use std::path::Path;

use strata_import::{ImportError, ImportOptions, ImportReport, import};
use strata_testkit::published;

const INERTIA: &str = r#"<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>"#;

/// What to break.
#[derive(Default, Clone)]
struct Flaws {
    no_inertias: bool,
    massless: Option<&'static str>,
    foot_without_geometry: bool,
    /// A mesh (file name as written in the URDF) for the right hand's only geometry.
    hand_mesh: Option<String>,
    /// The same for the left foot.
    foot_mesh: Option<String>,
    /// A joint whose `<limit>` has an effort but no position limits.
    no_limits: Option<&'static str>,
    /// A joint without `<limit>` at all (no effort limit either).
    no_limit_element: Option<&'static str>,
    one_leg: bool,
}

fn link(name: &str, mass: f64, origin: &str, geometry: &str, flaws: &Flaws) -> String {
    let inertial = if flaws.no_inertias || flaws.massless == Some(name) {
        String::new()
    } else {
        format!(r#"<inertial><mass value="{mass}"/>{INERTIA}</inertial>"#)
    };
    let geometry = if geometry.is_empty() {
        String::new()
    } else {
        format!(r#"<collision><origin xyz="{origin}"/><geometry>{geometry}</geometry></collision>"#)
    };
    format!(r#"<link name="{name}">{inertial}{geometry}</link>"#)
}

fn joint(name: &str, parent: &str, child: &str, xyz: &str, axis: &str, flaws: &Flaws) -> String {
    let limit = if flaws.no_limit_element == Some(name) {
        String::new()
    } else if flaws.no_limits == Some(name) {
        r#"<limit effort="200" velocity="10"/>"#.to_string()
    } else {
        r#"<limit lower="-2" upper="2" effort="200" velocity="10"/>"#.to_string()
    };
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}</joint>"#
    )
}

/// The synthetic humanoid's URDF.
fn humanoid(flaws: &Flaws) -> String {
    let mut links = vec![
        link(
            "pelvis",
            8.0,
            "0 0 0",
            r#"<box size="0.2 0.3 0.12"/>"#,
            flaws,
        ),
        link(
            "torso",
            12.0,
            "0 0 0.2",
            r#"<box size="0.2 0.32 0.4"/>"#,
            flaws,
        ),
        link("neck", 0.5, "0 0 0", "", flaws),
        link("head", 3.0, "0 0 0.1", r#"<sphere radius="0.1"/>"#, flaws),
    ];
    let mut joints = vec![
        joint("waist", "pelvis", "torso", "0 0 0.3", "0 0 1", flaws),
        joint("neck_yaw", "torso", "neck", "0 0 0.25", "0 0 1", flaws),
        joint("neck_pitch", "neck", "head", "0 0 0.08", "0 1 0", flaws),
    ];
    let sides: &[(&str, f64)] = if flaws.one_leg {
        &[("l", 1.0)]
    } else {
        &[("l", 1.0), ("r", -1.0)]
    };
    for &(s, y) in sides {
        let leg = [
            (
                "hip_yaw",
                "0 0 1",
                format!("0 {} -0.06", 0.1 * y),
                1.0,
                String::new(),
            ),
            ("hip_roll", "1 0 0", "0 0 0".into(), 1.0, String::new()),
            (
                "hip_pitch",
                "0 1 0",
                "0 0 0".into(),
                3.0,
                r#"<cylinder radius="0.06" length="0.3"/>"#.into(),
            ),
            (
                "knee",
                "0 1 0",
                "0 0 -0.4".into(),
                2.5,
                r#"<cylinder radius="0.05" length="0.3"/>"#.into(),
            ),
            (
                "ankle_pitch",
                "0 1 0",
                "0 0 -0.4".into(),
                0.5,
                String::new(),
            ),
            (
                "ankle_roll",
                "1 0 0",
                "0 0 0".into(),
                1.0,
                r#"<box size="0.22 0.1 0.04"/>"#.into(),
            ),
        ];
        let mut parent = "pelvis".to_string();
        for (j, axis, xyz, mass, geometry) in leg {
            let name = format!("{s}_{j}");
            let origin = match j {
                "hip_pitch" | "knee" => "0 0 -0.2",
                "ankle_roll" => "0.03 0 -0.06",
                _ => "0 0 0",
            };
            let mut geometry = geometry;
            if j == "ankle_roll" && s == "l" {
                if flaws.foot_without_geometry {
                    geometry.clear();
                }
                if let Some(mesh) = &flaws.foot_mesh {
                    geometry = format!(r#"<mesh filename="{mesh}"/>"#);
                }
            }
            links.push(link(&name, mass, origin, &geometry, flaws));
            joints.push(joint(
                &format!("{s}_{j}_joint"),
                &parent,
                &name,
                &xyz,
                axis,
                flaws,
            ));
            parent = name;
        }
    }
    for (s, y) in [("l", 1.0), ("r", -1.0)] {
        let hand_geometry = match (&flaws.hand_mesh, s) {
            (Some(mesh), "r") => format!(r#"<mesh filename="{mesh}"/>"#),
            _ => r#"<box size="0.08 0.04 0.1"/>"#.to_string(),
        };
        let arm = [
            (
                "shoulder_pitch",
                "0 1 0",
                format!("0 {} 0.18", 0.2 * y),
                0.5,
                String::new(),
            ),
            (
                "shoulder_roll",
                "1 0 0",
                "0 0 0".into(),
                2.0,
                r#"<cylinder radius="0.04" length="0.25"/>"#.into(),
            ),
            (
                "elbow",
                "0 1 0",
                "0 0 -0.28".into(),
                1.5,
                r#"<cylinder radius="0.035" length="0.22"/>"#.into(),
            ),
            ("wrist", "0 0 1", "0 0 -0.25".into(), 0.4, hand_geometry),
        ];
        let mut parent = "torso".to_string();
        for (j, axis, xyz, mass, geometry) in arm {
            let name = format!("{s}_{j}");
            let origin = if j == "wrist" {
                "0 0 -0.05"
            } else {
                "0 0 -0.12"
            };
            links.push(link(&name, mass, origin, &geometry, flaws));
            joints.push(joint(
                &format!("{s}_{j}_joint"),
                &parent,
                &name,
                &xyz,
                axis,
                flaws,
            ));
            parent = name;
        }
    }
    format!(
        "<robot name=\"synthetic\">{}{}</robot>",
        links.join(""),
        joints.join("")
    )
}

/// Writes `urdf` as `dir/synthetic.urdf` and imports it into `dir/out`.
fn try_import(dir: &Path, urdf: &str) -> Result<ImportReport, ImportError> {
    let path = dir.join("synthetic.urdf");
    std::fs::write(&path, urdf).unwrap();
    import(&ImportOptions {
        urdf: path,
        out: dir.join("out"),
        ..ImportOptions::default()
    })
}

fn nothing_written(dir: &Path) {
    let out = dir.join("out");
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().count() == 0,
        "something was written"
    );
}

#[test]
fn the_sound_synthetic_humanoid_imports_stands_and_builds() {
    let dir = tempfile::tempdir().unwrap();
    let report = try_import(dir.path(), &humanoid(&Flaws::default())).unwrap();
    println!("{report}");
    assert_eq!(
        report.feet,
        Some(["l_ankle_roll".to_string(), "r_ankle_roll".to_string()])
    );
    assert_eq!(report.hands, ["l_wrist", "r_wrist"]);
    assert_eq!(report.head.as_deref(), Some("head"));
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    let out = dir.path().join("out");
    assert_eq!(
        common::build_behaviours(&out, "synthetic"),
        ["reach", "stand"]
    );
    common::assert_stands(&out, "synthetic");
}

/// Imports the humanoid with `flaws`, which must be refused: the error,
/// after checking that nothing was written.
fn refused(flaws: Flaws) -> ImportError {
    let dir = tempfile::tempdir().unwrap();
    let e = try_import(dir.path(), &humanoid(&flaws)).unwrap_err();
    nothing_written(dir.path());
    e
}

/// Imports the humanoid with `flaws`, which must be accepted: its warnings
/// (one per line), after checking that its behaviours build.
fn warned(flaws: Flaws) -> (ImportReport, String) {
    let dir = tempfile::tempdir().unwrap();
    let report = try_import(dir.path(), &humanoid(&flaws)).unwrap();
    let out = dir.path().join("out");
    common::build_behaviours(&out, "synthetic");
    let readme = std::fs::read_to_string(out.join("synthetic/README.md")).unwrap();
    for w in &report.warnings {
        assert!(readme.contains(w.as_str()), "README lacks warning {w:?}");
    }
    let warnings = report.warnings.join("\n");
    (report, warnings)
}

/// A flaw, the error kind it must give, and what the message must name.
type Refusal = (
    &'static str,
    Flaws,
    fn(&ImportError) -> bool,
    &'static [&'static str],
);

/// Each flaw that leaves nothing to stand on is refused, nothing written,
/// with a message naming the link, the file or the option to pass.
#[test]
fn flaws_that_leave_no_robot_are_refused_naming_what_is_missing() {
    let cases: [Refusal; 5] = [
        (
            "no inertias",
            Flaws {
                no_inertias: true,
                ..Flaws::default()
            },
            |e| matches!(e, ImportError::Model { .. }),
            &["carry no inertia", "link '"],
        ),
        (
            "a foot without geometry",
            Flaws {
                foot_without_geometry: true,
                ..Flaws::default()
            },
            |e| matches!(e, ImportError::FootWithoutGeometry { .. }),
            &["'l_ankle_roll'"],
        ),
        (
            "a joint without <limit>: no effort limit",
            Flaws {
                no_limit_element: Some("l_elbow_joint"),
                ..Flaws::default()
            },
            |e| matches!(e, ImportError::Model { .. }),
            &["joint 'l_elbow_joint'", "no effort limit"],
        ),
        (
            "a missing mesh on a foot",
            Flaws {
                foot_mesh: Some("meshes/foot.stl".into()),
                ..Flaws::default()
            },
            |e| matches!(e, ImportError::FootWithoutGeometry { .. }),
            &["meshes/foot.stl", "not found"],
        ),
        (
            "one leg",
            Flaws {
                one_leg: true,
                ..Flaws::default()
            },
            |e| matches!(e, ImportError::OneLeg { .. }),
            &["found one leg chain, not two", "'l_ankle_roll'", "--feet"],
        ),
    ];
    for (what, flaws, kind, named) in cases {
        let e = refused(flaws);
        assert!(kind(&e), "{what}: {e}");
        let text = e.to_string();
        for n in named {
            assert!(text.contains(n), "{what}: {text:?} does not name {n:?}");
        }
    }
}

/// Each flaw the import can make up for is a warning naming the link or
/// joint and what was assumed; the robot still imports and its behaviours
/// build.
#[test]
fn flaws_that_can_be_assumed_away_are_warnings_naming_the_link_and_the_assumption() {
    let cases: [(&str, Flaws, &[&str]); 3] = [
        (
            "a massless link",
            Flaws {
                massless: Some("l_hip_yaw"),
                ..Flaws::default()
            },
            &["'l_hip_yaw'", "no mass"],
        ),
        (
            "a missing hand mesh",
            Flaws {
                hand_mesh: Some("package://nowhere/meshes/hand.stl".into()),
                ..Flaws::default()
            },
            &[
                "link 'r_wrist'",
                "package://nowhere/meshes/hand.stl",
                "not found (looked in",
                "no capsule",
            ],
        ),
        (
            "a joint without limits",
            Flaws {
                no_limits: Some("l_elbow_joint"),
                ..Flaws::default()
            },
            &[
                "joint 'l_elbow_joint' has no position limits",
                "assumed unbounded",
            ],
        ),
    ];
    for (what, flaws, named) in cases {
        let (report, w) = warned(flaws);
        for n in named {
            assert!(w.contains(n), "{what}: {w:?} does not name {n:?}");
        }
        // The hand is still found and reached for, with or without a capsule.
        assert_eq!(report.hands[1], "r_wrist", "{what}");
    }
}

/// The hand's mesh read from each supported format: a box 8 x 4 x 10 cm
/// as STL and OBJ written here, and a published COLLADA file (Panda's
/// `link7.dae`, from example-robot-data); each gives the hand a capsule
/// that bounds it and no warning.
#[test]
fn stl_obj_and_collada_meshes_give_the_hand_a_bounding_capsule() {
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            let pick = |bit: usize, half: f64| if i & bit == 0 { -half } else { half };
            [pick(1, 0.04), pick(2, 0.02), pick(4, 0.05)]
        })
        .collect();
    // Twelve triangles of the box, by corner index.
    let faces = [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    let v = |c: &[f64; 3]| format!("{} {} {}", c[0], c[1], c[2]);
    let obj: String = corners
        .iter()
        .map(|c| format!("v {}\n", v(c)))
        .collect::<String>()
        + &faces
            .iter()
            .map(|f| format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1))
            .collect::<String>();
    let stl = format!(
        "solid box\n{}endsolid box\n",
        faces
            .iter()
            .map(|f| format!(
                "facet normal 0 0 0\nouter loop\nvertex {}\nvertex {}\nvertex {}\nendloop\nendfacet\n",
                v(&corners[f[0]]),
                v(&corners[f[1]]),
                v(&corners[f[2]])
            ))
            .collect::<String>()
    );
    let mut meshes = vec![
        ("hand.stl".to_string(), Some(stl.into_bytes()), 0.1),
        ("hand.obj".to_string(), Some(obj.into_bytes()), 0.1),
    ];
    if let Some(robots) = published::example_robot_data(&["panda_description"]) {
        let dae = robots.join("panda_description/meshes/visual/link7.dae");
        meshes.push((dae.display().to_string(), None, 0.05));
    }
    for (name, bytes, longest) in meshes {
        let dir = tempfile::tempdir().unwrap();
        let filename = match bytes {
            Some(bytes) => {
                std::fs::create_dir_all(dir.path().join("meshes")).unwrap();
                std::fs::write(dir.path().join("meshes").join(&name), bytes).unwrap();
                format!("meshes/{name}")
            }
            None => name.clone(),
        };
        let flaws = Flaws {
            hand_mesh: Some(filename),
            ..Flaws::default()
        };
        let report = try_import(dir.path(), &humanoid(&flaws)).unwrap();
        assert!(report.warnings.is_empty(), "{name}: {:?}", report.warnings);
        let collision = strata_model::RobotCollision::from_json_file(
            dir.path().join("out/synthetic/collision.json"),
        )
        .unwrap();
        let hand = collision
            .capsules
            .iter()
            .find(|c| c.link == "r_wrist")
            .unwrap_or_else(|| panic!("{name}: no capsule on the hand"));
        let span = (0..3)
            .map(|k| (hand.a[k] - hand.b[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            span + 2.0 * hand.radius >= longest - 1e-6,
            "{name}: capsule {span} + 2 x {} shorter than the mesh's {longest}",
            hand.radius
        );
    }
}

#[test]
fn malformed_meshes_are_warnings_naming_the_file() {
    for (name, bytes) in [
        (
            "hand.stl",
            b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nope\n".to_vec(),
        ),
        (
            "hand.dae",
            b"<COLLADA><library_geometries><geometry".to_vec(),
        ),
        ("hand.obj", b"v 0 0\nf 1 2 3\n".to_vec()),
        ("hand.stl", Vec::new()),
    ] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("meshes")).unwrap();
        std::fs::write(dir.path().join("meshes").join(name), &bytes).unwrap();
        let flaws = Flaws {
            hand_mesh: Some(format!("meshes/{name}")),
            ..Flaws::default()
        };
        let report = try_import(dir.path(), &humanoid(&flaws)).unwrap();
        let w = report.warnings.join("\n");
        assert!(
            w.contains("link 'r_wrist'")
                && w.contains(&format!("meshes/{name}"))
                && w.contains("cannot be read"),
            "{name}: {w}"
        );
    }
}

#[test]
fn options_naming_unknown_or_contradictory_links_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.urdf");
    std::fs::write(&path, humanoid(&Flaws::default())).unwrap();
    let base = ImportOptions {
        urdf: path,
        out: dir.path().join("out"),
        ..ImportOptions::default()
    };
    let e = import(&ImportOptions {
        feet: Some(["l_ankle_roll".into(), "toe".into()]),
        ..base.clone()
    })
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "--feet names link 'toe', which the URDF does not have"
    );
    let e = import(&ImportOptions {
        feet: Some(["l_ankle_roll".into(), "r_ankle_roll".into()]),
        fixed_base: true,
        ..base.clone()
    })
    .unwrap_err();
    assert!(matches!(e, ImportError::Conflict(_)), "{e}");
    let e = import(&ImportOptions {
        id: Some("Not An Id".into()),
        ..base.clone()
    })
    .unwrap_err();
    assert!(matches!(e, ImportError::InvalidId { .. }), "{e}");
    let e = import(&ImportOptions {
        urdf: dir.path().join("none.urdf"),
        ..base
    })
    .unwrap_err();
    assert!(e.to_string().contains("none.urdf"), "{e}");
    nothing_written(dir.path());
}

#[test]
fn a_robot_whose_meshes_are_all_missing_is_refused_asking_for_the_package_path() {
    // The shipped xArm 7 without its meshes (they are not shipped).
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("xarm7.urdf");
    std::fs::copy(common::robots().join("xarm7/xarm7.urdf"), &urdf).unwrap();
    let e = import(&ImportOptions {
        urdf,
        out: dir.path().join("out"),
        ..ImportOptions::default()
    })
    .unwrap_err();
    assert!(matches!(e, ImportError::NoGeometry { .. }), "{e}");
    assert!(
        e.to_string().contains("--package-path") && e.to_string().contains("link_base.stl"),
        "{e}"
    );
    nothing_written(dir.path());
}
