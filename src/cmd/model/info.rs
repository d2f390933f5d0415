//! `strata model info`: what a URDF becomes once loaded.

use std::fmt::Write as _;

use clap::Args;
use serde::Serialize;
use strata_model::{Body, BodyId, JointKind, Model};

use crate::cmd::UrdfArgs;
use crate::error::CliError;
use crate::json::finite_or_null;
use crate::output::{emit, to_json_line};

/// `strata model info --urdf PATH [--floating] [--json]`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    #[command(flatten)]
    urdf: UrdfArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `model info`.
pub fn run(args: InfoArgs) -> Result<(), CliError> {
    let model = args.urdf.load()?;
    let text = if args.json {
        to_json_line(&Info::of(&model))
    } else {
        render_text(&model)
    };
    emit(&text, None)
}

/// The machine-readable description (`--json`).
#[derive(Debug, Serialize)]
struct Info<'m> {
    name: &'m str,
    floating: bool,
    nq: usize,
    nv: usize,
    /// Total moving mass (kg).
    mass: f64,
    dof_names: &'m [String],
    /// Per DoF, limits `null` when unbounded.
    dofs: Vec<DofInfo<'m>>,
    /// Moving bodies in tree order (`parent` precedes its children).
    bodies: Vec<BodyInfo<'m>>,
    /// Links welded to the world (fixed base only).
    world_frames: Vec<&'m str>,
    /// Every URDF link, in declaration order, with the body it is on.
    frames: Vec<FrameInfo<'m>>,
}

#[derive(Debug, Serialize)]
struct DofInfo<'m> {
    name: &'m str,
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: Option<f64>,
    effort: Option<f64>,
}

#[derive(Debug, Serialize)]
struct BodyInfo<'m> {
    name: &'m str,
    joint: &'m str,
    #[serde(rename = "type")]
    kind: &'static str,
    /// Joint axis in the joint frame; `null` for the free-flyer.
    axis: Option<[f64; 3]>,
    parent: Option<&'m str>,
    depth: usize,
    /// Frames (URDF links) rigidly attached to this body, its own link first.
    frames: Vec<&'m str>,
}

#[derive(Debug, Serialize)]
struct FrameInfo<'m> {
    name: &'m str,
    /// The body carrying the frame, `null` for the world.
    body: Option<&'m str>,
}

impl<'m> Info<'m> {
    fn of(model: &'m Model) -> Self {
        let depths = depths(model);
        let dofs = model
            .dof_names
            .iter()
            .zip(model.dof_limits())
            .map(|(name, l)| DofInfo {
                name,
                lower: finite_or_null(l.lower),
                upper: finite_or_null(l.upper),
                velocity: finite_or_null(l.velocity),
                effort: finite_or_null(l.effort),
            })
            .collect();
        let bodies = model
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| BodyInfo {
                name: &b.name,
                joint: &b.joint_name,
                kind: kind_name(b),
                axis: axis(b),
                parent: b.parent.map(|p| model.bodies[p.0].name.as_str()),
                depth: depths[i],
                frames: frames_on(model, Some(BodyId(i))),
            })
            .collect();
        Info {
            name: &model.name,
            floating: model.is_floating(),
            nq: model.nq,
            nv: model.nv,
            mass: model.total_mass(),
            dof_names: &model.dof_names,
            dofs,
            bodies,
            world_frames: frames_on(model, None),
            frames: model
                .frames
                .iter()
                .map(|f| FrameInfo {
                    name: &f.name,
                    body: f.body.map(|b| model.bodies[b.0].name.as_str()),
                })
                .collect(),
        }
    }
}

fn render_text(model: &Model) -> String {
    let info = Info::of(model);
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(s, "robot    {}", info.name);
    if info.floating {
        let root = &model.bodies[0];
        let _ = writeln!(
            s,
            "base     floating (joint '{}' above link '{}')",
            root.joint_name, root.name
        );
    } else {
        let _ = writeln!(
            s,
            "base     fixed (welded to the world: {})",
            info.world_frames.join(", ")
        );
    }
    let _ = writeln!(s, "nq, nv   {}, {}", info.nq, info.nv);
    let _ = writeln!(s, "mass     {} kg (moving bodies)", fmt_num(info.mass));

    let _ = writeln!(
        s,
        "\nkinematic tree ({} bodies): body, joint, type, axis in the joint frame",
        info.bodies.len()
    );
    let name_w = info
        .bodies
        .iter()
        .map(|b| 2 * b.depth + b.name.len())
        .max()
        .unwrap_or(0);
    let joint_w = info.bodies.iter().map(|b| b.joint.len()).max().unwrap_or(0);
    for b in &info.bodies {
        let indented = format!("{}{}", "  ".repeat(b.depth), b.name);
        let axis = b.axis.map_or(String::new(), |a| {
            format!("[{} {} {}]", fmt_num(a[0]), fmt_num(a[1]), fmt_num(a[2]))
        });
        let line = format!(
            "  {indented:name_w$}  {:joint_w$}  {:9}  {axis}",
            b.joint, b.kind
        );
        let _ = writeln!(s, "{}", line.trim_end());
    }

    let _ = writeln!(
        s,
        "\ndegrees of freedom ({}): position limits, velocity, effort (- for none)",
        info.dofs.len()
    );
    let rows: Vec<[String; 6]> = info
        .dofs
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let f = |x: Option<f64>| x.map_or("-".to_string(), fmt_num);
            [
                i.to_string(),
                d.name.to_string(),
                f(d.lower),
                f(d.upper),
                f(d.velocity),
                f(d.effort),
            ]
        })
        .collect();
    let header = ["#", "name", "lower", "upper", "velocity", "effort"].map(String::from);
    write_table(&mut s, &header, &rows);

    let _ = writeln!(
        s,
        "\nframes ({}): links attached to each body (fixed joints merged)",
        model.frames.len()
    );
    if !info.world_frames.is_empty() {
        let _ = writeln!(s, "  world: {}", info.world_frames.join(", "));
    }
    for b in &info.bodies {
        let _ = writeln!(s, "  {}: {}", b.name, b.frames.join(", "));
    }
    s
}

fn write_table<const N: usize>(s: &mut String, header: &[String; N], rows: &[[String; N]]) {
    let mut widths = header.each_ref().map(String::len);
    for r in rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.len());
        }
    }
    for r in std::iter::once(header).chain(rows) {
        let mut line = String::from(" ");
        for (c, w) in r.iter().zip(widths) {
            let _ = write!(line, " {c:w$}");
        }
        let _ = writeln!(s, "{}", line.trim_end());
    }
}

fn depths(model: &Model) -> Vec<usize> {
    let mut d = vec![0; model.n_bodies()];
    for (i, b) in model.bodies.iter().enumerate() {
        // `parent < i`: the parent's depth is already known.
        d[i] = b.parent.map_or(0, |p| d[p.0] + 1);
    }
    d
}

fn frames_on(model: &Model, body: Option<BodyId>) -> Vec<&str> {
    let mut v: Vec<&str> = model
        .frames
        .iter()
        .filter(|f| f.body == body)
        .map(|f| f.name.as_str())
        .collect();
    // The body's own link first, the others in URDF declaration order.
    if let Some(b) = body {
        let own = model.bodies[b.0].name.as_str();
        if let Some(pos) = v.iter().position(|n| *n == own) {
            let own = v.remove(pos);
            v.insert(0, own);
        }
    }
    v
}

/// URDF `continuous` joints load as `revolute` without position limits
/// (the model does not keep the distinction).
fn kind_name(b: &Body) -> &'static str {
    match (b.kind, b.mimic.is_some()) {
        (JointKind::Free, _) => "free",
        (JointKind::Revolute { .. }, false) => "revolute",
        (JointKind::Revolute { .. }, true) => "revolute (mimic)",
        (JointKind::Prismatic { .. }, false) => "prismatic",
        (JointKind::Prismatic { .. }, true) => "prismatic (mimic)",
    }
}

fn axis(b: &Body) -> Option<[f64; 3]> {
    match b.kind {
        JointKind::Free => None,
        JointKind::Revolute { axis } | JointKind::Prismatic { axis } => Some(axis.0),
    }
}

/// A number for people: at most six decimals, trailing zeros dropped
/// (`62.400000000000034` -> `62.4`, `3.0` -> `3`).
fn fmt_num(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}
