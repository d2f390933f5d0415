//! URDF visual meshes: resolved, drawn as `Asset3D`s in recordings, and
//! skipped (the link keeps its collision geometry) when missing or in a
//! format Rerun does not load.

use std::path::{Path, PathBuf};

use strata_model::PackagePath;
use strata_scenario::{Recorder, Sample};
use strata_viz::body::RobotBody;
use strata_viz::mesh::SkipReason;
use strata_viz::{MeshCounts, RerunRecorder, Sink};

/// A binary STL of `triangles` (normals left zero, as readers recompute them).
fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out[..11].copy_from_slice(b"strata test");
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        out.extend(std::iter::repeat_n(0u8, 12));
        for v in t {
            for x in v {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// An ASCII STL tetrahedron of edge `size` at the origin.
fn ascii_tetrahedron(size: f32) -> String {
    let v = [
        [0.0, 0.0, 0.0],
        [size, 0.0, 0.0],
        [0.0, size, 0.0],
        [0.0, 0.0, size],
    ];
    let mut out = String::from("solid tetrahedron\n");
    for [a, b, c] in [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]] {
        out.push_str("  facet normal 0 0 0\n    outer loop\n");
        for i in [a, b, c] {
            let [x, y, z] = v[i];
            out.push_str(&format!("      vertex {x} {y} {z}\n"));
        }
        out.push_str("    endloop\n  endfacet\n");
    }
    out.push_str("endsolid tetrahedron\n");
    out
}

/// `n` triangles of pseudo-random coordinates in [-0.05, 0.05): a mesh that
/// does not compress, so its bytes show in the size of a recording.
fn noisy_triangles(n: usize) -> Vec<[[f32; 3]; 3]> {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 * 0.1 - 0.05
    };
    (0..n)
        .map(|_| {
            [
                [next(), next(), next()],
                [next(), next(), next()],
                [next(), next(), next()],
            ]
        })
        .collect()
}

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;

/// `<root>/robots/tiny/tiny.urdf`: `base` (an ASCII STL beside the URDF,
/// scaled and offset; a collision box), `arm` (a mesh that is not there; a
/// collision cylinder) and `tool` (a binary STL one folder up, no collision).
fn tiny_robot(root: &Path) -> PathBuf {
    let dir = root.join("robots/tiny");
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::create_dir_all(root.join("robots/common")).unwrap();
    std::fs::write(dir.join("meshes/base.stl"), ascii_tetrahedron(0.2)).unwrap();
    std::fs::write(
        root.join("robots/common/tool.stl"),
        binary_stl(&noisy_triangles(2000)),
    )
    .unwrap();
    let urdf = format!(
        r#"<?xml version="1.0"?>
<robot name="tiny">
  <material name="blue"><color rgba="0 0 1 1"/></material>
  <link name="base">
    {INERTIAL}
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 1.5707963"/>
      <geometry><mesh filename="package://tiny_description/meshes/base.stl" scale="0.5 0.5 2"/></geometry>
      <material name="blue"/>
    </visual>
    <collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision>
  </link>
  <link name="arm">
    {INERTIAL}
    <visual><geometry><mesh filename="package://tiny_description/meshes/arm.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>
  </link>
  <link name="tool">
    {INERTIAL}
    <visual><geometry><mesh filename="package://tiny_description/common/tool.stl"/></geometry></visual>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <joint name="wrist" type="fixed">
    <parent link="arm"/><child link="tool"/><origin xyz="0 0 0.4"/>
  </joint>
</robot>
"#
    );
    std::fs::write(dir.join("tiny.urdf"), urdf).unwrap();
    dir
}

fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

/// Records the robot of `dir` at its neutral pose into `path`; returns the
/// recorder's counts.
fn record(robot: &str, dir: &Path, path: &Path) -> strata_viz::RecordCounts {
    let body = RobotBody::load(robot, dir, &PackagePath::new()).unwrap();
    let mut rec = RerunRecorder::new(
        robot,
        dir,
        &PackagePath::new(),
        &Sink::Save(path.to_path_buf()),
    )
    .unwrap();
    rec.record(&Sample {
        time: 0.0,
        q: body.model().neutral(),
        tasks: Vec::new(),
        constraints: Vec::new(),
        obstacles: Vec::new(),
        supports: Vec::new(),
        effective_masses: Vec::new(),
    });
    rec.flush().unwrap();
    rec.counts()
}

#[test]
fn package_meshes_resolve_beside_and_above_the_urdf_and_a_missing_one_falls_back() {
    let root = tempfile::tempdir().unwrap();
    let dir = tiny_robot(root.path());
    let body = RobotBody::load("tiny", &dir, &PackagePath::new()).unwrap();
    let link = |name: &str| body.links().iter().find(|l| l.link == name);

    let base = link("base").unwrap();
    assert_eq!(base.meshes.len(), 1);
    let mesh = &base.meshes[0];
    assert_eq!(mesh.path, dir.join("meshes/base.stl"));
    assert_eq!(mesh.media_type, "model/stl");
    assert_eq!(mesh.scale, [0.5, 0.5, 2.0]);
    assert_eq!(mesh.translation, [0.0, 0.0, 0.1]);
    let quarter_turn_z = (std::f64::consts::FRAC_PI_4).sin();
    assert!(
        (mesh.quaternion[2] - quarter_turn_z).abs() < 1e-6,
        "{mesh:?}"
    );
    assert_eq!(mesh.color, Some([0.0, 0.0, 1.0, 1.0]));
    assert!(base.meshes_complete);
    assert_eq!(base.boxes.len(), 1);

    // Its mesh is missing: the arm keeps its collision capsule only.
    let arm = link("arm").unwrap();
    assert!(arm.meshes.is_empty());
    assert_eq!(arm.capsules.len(), 1);
    assert_eq!(body.skipped_meshes().len(), 1);
    assert_eq!(body.skipped_meshes()[0].link, "arm");
    assert_eq!(body.skipped_meshes()[0].reason, SkipReason::Missing);

    // No collision geometry, a mesh one folder above the URDF's.
    let tool = link("tool").unwrap();
    assert_eq!(tool.meshes[0].path, dir.join("../common/tool.stl"));
    assert!(tool.capsules.is_empty() && tool.boxes.is_empty());
}

#[test]
fn a_recording_carries_each_resolved_mesh_once() {
    let root = tempfile::tempdir().unwrap();
    let dir = tiny_robot(root.path());
    let with_meshes = root.path().join("with.rrd");
    let c = record("tiny", &dir, &with_meshes);
    assert_eq!(
        c.meshes,
        MeshCounts {
            drawn: 2,
            skipped_format: 0,
            skipped_missing: 1,
        }
    );
    assert_eq!(c.poses, 1);

    // The same robot without its mesh files: every link falls back.
    let tool_bytes = std::fs::metadata(root.path().join("robots/common/tool.stl"))
        .unwrap()
        .len();
    std::fs::remove_file(dir.join("meshes/base.stl")).unwrap();
    std::fs::remove_file(root.path().join("robots/common/tool.stl")).unwrap();
    let without_meshes = root.path().join("without.rrd");
    let c = record("tiny", &dir, &without_meshes);
    assert_eq!(c.meshes.drawn, 0);
    assert_eq!(c.meshes.skipped_missing, 3);

    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    let (with, without) = (size(&with_meshes), size(&without_meshes));
    assert!(
        with >= without + tool_bytes / 2,
        "{with} B with meshes, {without} B without, the tool mesh is {tool_bytes} B"
    );
}

#[test]
fn jvrc1_draws_its_collision_geometry_with_every_dae_skipped() {
    let dir = robots().join("jvrc1");
    let body = RobotBody::load("jvrc1", &dir, &PackagePath::new()).unwrap();
    assert!(body.links().iter().all(|l| l.meshes.is_empty()));
    assert_eq!(body.skipped_meshes().len(), 35);
    assert!(
        body.skipped_meshes()
            .iter()
            .all(|s| s.reason == SkipReason::Format && s.filename.ends_with(".dae"))
    );
    let capsules: usize = body.links().iter().map(|l| l.capsules.len()).sum();
    assert!(capsules > 0);

    let out = tempfile::tempdir().unwrap();
    let c = record("jvrc1", &dir, &out.path().join("jvrc1.rrd"));
    assert_eq!(
        c.meshes,
        MeshCounts {
            drawn: 0,
            skipped_format: 35,
            skipped_missing: 0,
        }
    );
    assert_eq!(c.poses, 1);
}
