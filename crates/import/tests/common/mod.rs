//! What the import tests share: checks of an imported robot folder. The
//! robot descriptions come from PyPI through
//! [`strata_testkit::published`].

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use strata_model::spatial::Vec3;
use strata_model::{LoadedRobot, frames_forward_kinematics};

/// The shipped robots folder.
pub fn robots() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

/// Every file of a folder, relative path and bytes, sorted.
pub fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for e in std::fs::read_dir(dir.join(&rel)).unwrap() {
            let e = e.unwrap();
            let r = rel.join(e.file_name());
            if e.file_type().unwrap().is_dir() {
                stack.push(r);
            } else {
                out.push((r.clone(), std::fs::read(dir.join(&r)).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// The standing posture of an imported humanoid, placed as the simulator
/// places it: the largest sole-corner height above the ground (m) and the
/// horizontal distance (m) of the centre of mass from the centre of the
/// support polygon (the corners' centroid), and whether the centre of mass
/// is inside the polygon (the corners' convex hull).
pub struct Stance {
    pub sole_error: f64,
    pub com_offset: f64,
    pub com_inside: bool,
}

/// Loads `dir/<id>` as the services do and measures its standing posture
/// placed by `strata_sim::Simulator::stand`.
pub fn stance(dir: &Path, id: &str) -> Stance {
    let robot = LoadedRobot::load(&dir.join(id), id).unwrap();
    let model = &robot.model;
    let posture = robot.collision.standing_configuration(model).unwrap();
    let mut sim = strata_sim::Simulator::new(
        model,
        &robot.collision,
        strata_sim::World::default(),
        strata_sim::SimConfig::default(),
    )
    .unwrap();
    let q = sim.stand(&posture).unwrap();
    let mut data = strata_model::Data::new(model);
    frames_forward_kinematics(model, &mut data, &q);
    let mut corners = Vec::new();
    for s in &robot.collision.soles {
        let f = model.frame_id(&s.link).unwrap();
        let x = data.world_from_frame[f.0];
        corners.extend(s.corners.iter().map(|c| x.act_point(&Vec3(*c))));
    }
    assert_eq!(corners.len(), 8, "two soles");
    let sole_error = corners.iter().map(|c| c.z().abs()).fold(0.0, f64::max);
    let com = strata_model::center_of_mass(model, &mut data, &q, None);
    let centre = corners
        .iter()
        .fold(Vec3::ZERO, |s, c| s + *c)
        .scale(1.0 / 8.0);
    let com_offset = (com.x() - centre.x()).hypot(com.y() - centre.y());
    let com_inside = inside_hull(&corners, com);
    Stance {
        sole_error,
        com_offset,
        com_inside,
    }
}

/// Asserts that the robot `dir/<id>` stands as imported: soles within 1 mm
/// of the ground and the centre of mass over the support polygon, within
/// 5 mm of its centre.
pub fn assert_stands(dir: &Path, id: &str) {
    let s = stance(dir, id);
    println!(
        "{id}: soles {:.6} mm off the ground, centre of mass {:.6} mm from the support centre",
        s.sole_error * 1e3,
        s.com_offset * 1e3
    );
    assert!(
        s.sole_error < 1e-3,
        "soles {} m off the ground",
        s.sole_error
    );
    assert!(
        s.com_inside && s.com_offset < 5e-3,
        "centre of mass {} m off",
        s.com_offset
    );
}

/// Whether `p` (x, y) is inside the convex hull of `pts` (x, y).
fn inside_hull(pts: &[Vec3], p: Vec3) -> bool {
    // Gift wrapping on a handful of points.
    let start = (0..pts.len())
        .min_by(|&i, &j| {
            pts[i]
                .x()
                .total_cmp(&pts[j].x())
                .then(pts[i].y().total_cmp(&pts[j].y()))
        })
        .unwrap();
    let mut hull = vec![start];
    loop {
        let last = *hull.last().unwrap();
        let mut next = (last + 1) % pts.len();
        for k in 0..pts.len() {
            let cross = (pts[next].x() - pts[last].x()) * (pts[k].y() - pts[last].y())
                - (pts[next].y() - pts[last].y()) * (pts[k].x() - pts[last].x());
            if cross < 0.0 {
                next = k;
            }
        }
        if next == start || hull.len() > pts.len() {
            break;
        }
        hull.push(next);
    }
    hull.iter()
        .zip(hull.iter().cycle().skip(1))
        .all(|(&a, &b)| {
            let (a, b) = (pts[a], pts[b]);
            (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()) >= 0.0
        })
}

/// Builds every behaviour of an imported robot into a controller with the
/// behaviour loader and builder the services use.
pub fn build_behaviours(dir: &Path, id: &str) -> Vec<String> {
    let robot_dir = dir.join(id);
    let robot = LoadedRobot::load(&robot_dir, id).unwrap();
    let model = Arc::new(robot.model);
    let mut built = Vec::new();
    for (path, spec) in
        strata_behaviours::read_library(&strata_behaviours::library_dir(&robot_dir)).unwrap()
    {
        strata_behaviours::build_controller(&model, Some(&robot.collision), &spec)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        built.push(spec.name);
    }
    built
}
