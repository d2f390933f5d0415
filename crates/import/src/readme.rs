//! The robot folder's `README.md`: the source, and every derived choice
//! with its reason, in a fixed format (the same facts give the same bytes).

use std::collections::BTreeMap;
use std::fmt::Write;

use strata_model::Sole;

use crate::behaviours::{PRISMATIC_ACTIVATION, PRISMATIC_SAFETY, Scale};
use crate::posture::{ARM_ELBOW_BEND, ARM_SHOULDER_PITCH, ELBOW_BEND, KNEE_BEND, SHOULDER_ROLL};
use crate::sole::{FOOTPRINT_TOLERANCE, MIN_SOLE_WIDTH};

/// A link chosen, and why.
pub(crate) struct Pick {
    pub(crate) link: String,
    pub(crate) why: String,
}

/// One capsule's line.
pub(crate) struct CapsuleRow {
    pub(crate) name: String,
    pub(crate) link: String,
    /// The links (and elements) whose points it bounds.
    pub(crate) sources: String,
    pub(crate) radius: f64,
    pub(crate) length: f64,
    pub(crate) volume: f64,
    /// Capsule volume over the points' bounding box along its axes (as fitted).
    pub(crate) tightness: Option<f64>,
    /// How much (m) its lower end was cut to clear the ground when standing.
    pub(crate) shortened: Option<f64>,
}

/// The standing posture's figures.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Standing {
    pub(crate) base_height: f64,
    pub(crate) sole_error: f64,
    pub(crate) com_offset: f64,
    pub(crate) iterations: usize,
}

/// Everything the README says.
pub(crate) struct Facts {
    pub(crate) id: String,
    pub(crate) urdf: String,
    pub(crate) urdf_sha256: String,
    pub(crate) urdf_bytes: usize,
    pub(crate) robot_name: String,
    pub(crate) meshes: BTreeMap<String, String>,
    pub(crate) nq: usize,
    pub(crate) nv: usize,
    pub(crate) mass: f64,
    pub(crate) fixed_base: bool,
    pub(crate) base_reason: String,
    pub(crate) feet: Option<[Pick; 2]>,
    /// Each sole, its footprint's point count, whether it was widened.
    pub(crate) soles: Vec<(Sole, usize, bool)>,
    /// Primitive name and hand.
    pub(crate) hands: Vec<(String, Pick)>,
    pub(crate) head: Option<Pick>,
    pub(crate) torso: Option<Pick>,
    pub(crate) capsules: Vec<CapsuleRow>,
    pub(crate) pairs: usize,
    pub(crate) adjacent_pairs: usize,
    /// Pairs left out for being too close at the standing posture, with their distance.
    pub(crate) overlapping: Vec<([String; 2], f64)>,
    pub(crate) safety: f64,
    pub(crate) activation: f64,
    /// Pairs left out that do not overlap but are within the activation
    /// distance at the standing posture.
    pub(crate) active_at_rest: usize,
    pub(crate) standing: Option<Standing>,
    pub(crate) standing_posture: BTreeMap<String, f64>,
    /// What bent, which joint, how far.
    pub(crate) bends: Vec<(&'static str, String, f64)>,
    /// Joints whose zero is outside their limits, and where they went.
    pub(crate) moved: Vec<(String, f64)>,
    pub(crate) scale: f64,
    pub(crate) length: f64,
    pub(crate) measure: String,
    pub(crate) arm_capsules: Vec<String>,
    /// One line per orientation task: the axes it controls, and why.
    pub(crate) task_axes: Vec<String>,
    /// The prismatic joints and their smallest range (m).
    pub(crate) prismatic: Option<(Vec<String>, f64)>,
    pub(crate) warnings: Vec<String>,
}

/// The README text.
pub(crate) fn render(f: &Facts) -> String {
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = write_all(&mut s, f);
    s
}

fn write_all(s: &mut String, f: &Facts) -> std::fmt::Result {
    writeln!(s, "# {}\n", f.id)?;
    writeln!(
        s,
        "Imported by `strata robot import` (crate `strata-import` {}) from the URDF robot `{}`. \
         Every file here but the URDF was derived by the import; re-running it on the same \
         inputs gives the same bytes.\n",
        env!("CARGO_PKG_VERSION"),
        f.robot_name
    )?;
    writeln!(s, "## Source\n")?;
    writeln!(
        s,
        "- URDF: `{}`, copied byte for byte to `{}.urdf`",
        f.urdf, f.id
    )?;
    writeln!(s, "- sha256 `{}`, {} bytes", f.urdf_sha256, f.urdf_bytes)?;
    if f.meshes.is_empty() {
        writeln!(s, "- meshes read: none")?;
    } else {
        writeln!(
            s,
            "- meshes read ({}), by the name the URDF gives, with the sha256 of the file found:",
            f.meshes.len()
        )?;
        for (name, sha) in &f.meshes {
            writeln!(s, "  - `{name}` `{sha}`")?;
        }
    }
    writeln!(
        s,
        "- licence: the URDF's and its meshes' own; this import adds none.\n"
    )?;

    writeln!(s, "## Model\n")?;
    writeln!(
        s,
        "| | |\n|---|---|\n| base | {} (`robot.json`): {} |\n| nq, nv | {}, {} |\n| mass | {:.3} kg |\n",
        if f.fixed_base { "fixed" } else { "floating" },
        f.base_reason,
        f.nq,
        f.nv,
        f.mass
    )?;

    writeln!(s, "## Links the behaviours name\n")?;
    writeln!(s, "| role | link | why |\n|---|---|---|")?;
    if let Some([l, r]) = &f.feet {
        writeln!(s, "| left foot | `{}` | {} |", l.link, l.why)?;
        writeln!(s, "| right foot | `{}` | {} |", r.link, r.why)?;
    }
    for (p, h) in &f.hands {
        writeln!(s, "| {} | `{}` | {} |", p.replace('_', " "), h.link, h.why)?;
    }
    match &f.head {
        Some(h) => writeln!(s, "| head | `{}` | {} |", h.link, h.why)?,
        None => writeln!(s, "| head | none | no head chain and no `--head` |")?,
    }
    if let Some(t) = &f.torso {
        writeln!(s, "| torso | `{}` | {} |", t.link, t.why)?;
    }
    writeln!(
        s,
        "\nLeft is the side of larger y at the neutral configuration (every joint at zero, z up, x forward). \
         The reaching hand is the right one (the only one for a single arm); obstacle avoidance covers its \
         capsules {}.\n",
        list(&f.arm_capsules)
    )?;

    if !f.soles.is_empty() {
        writeln!(s, "## Soles\n")?;
        writeln!(
            s,
            "The rectangle spanned by the foot's points within {} mm of its lowest point (the sole face), \
             in the foot frame, normal the world's up at the neutral configuration; a footprint narrower \
             than {} cm in either direction is widened to the foot's whole extent.\n",
            FOOTPRINT_TOLERANCE * 1e3,
            MIN_SOLE_WIDTH * 1e2
        )?;
        writeln!(
            s,
            "| sole | link | centre (m) | size (m) | normal | points on the face |\n|---|---|---|---|---|---|"
        )?;
        for (sole, n, widened) in &f.soles {
            writeln!(
                s,
                "| {} | `{}` | {} | {:.4} x {:.4} | {} | {}{} |",
                sole.name,
                sole.link,
                vec3(&sole.center),
                2.0 * sole.half_extents[0],
                2.0 * sole.half_extents[1],
                vec3(&sole.normal),
                n,
                if *widened { " (widened)" } else { "" }
            )?;
        }
        writeln!(s)?;
    }

    writeln!(s, "## Capsules\n")?;
    writeln!(
        s,
        "One per moving body (links welded to it by fixed joints included), on the body's link, bounding every \
         point of its geometry: for each principal axis of the points, the axis through the centre of the smallest \
         circle around their projection, that circle's radius, the segment shortened until the caps touch the \
         outermost points; the smallest of the three. Boxes, cylinders and spheres are sampled on polytopes that \
         contain them, meshes by their vertices. Tightness is the capsule's volume over the volume of its points' \
         bounding box along the capsule's axes (a capsule around a cylinder is about 0.8 to 1.1 of it; larger means \
         looser). Feet have no capsule: their soles are their contact geometry. A capsule that would reach within \
         5 mm of the ground at the standing posture (a shin around the ankle, an arm's first link at its mount) is \
         shortened at its lower end until it clears it, so that the soles alone (nothing, for an arm) touch the \
         ground; it then no longer bounds that part of the body.\n"
    )?;
    writeln!(
        s,
        "| capsule | link | radius (m) | length (m) | volume (l) | tightness | geometry |\n|---|---|---|---|---|---|---|"
    )?;
    for c in &f.capsules {
        writeln!(
            s,
            "| {} | `{}` | {:.4} | {:.4}{} | {:.3} | {} | {} |",
            c.name,
            c.link,
            c.radius,
            c.length,
            c.shortened
                .map_or(String::new(), |d| format!(" (shortened by {d:.4})")),
            c.volume * 1e3,
            c.tightness.map_or("n/a".to_string(), |t| format!("{t:.2}")),
            c.sources
        )?;
    }
    let total: f64 = f.capsules.iter().map(|c| c.volume).sum();
    writeln!(
        s,
        "\n{} capsules, {:.1} l in all.\n",
        f.capsules.len(),
        total * 1e3
    )?;

    writeln!(s, "## Self-collision pairs\n")?;
    writeln!(
        s,
        "{} pairs: every pair of capsules, less {} on the same or parent and child bodies and {} closer than \
         the self-collision constraint's activation distance ({:.3} m) at the standing posture: {} of them \
         overlap or are within its safety distance ({:.3} m), and the other {} would be active in the posture \
         the robot stands in, from the first cycle on. Left out, with their distance at the standing posture:\n",
        f.pairs,
        f.adjacent_pairs,
        f.overlapping.len(),
        f.activation,
        f.overlapping.len() - f.active_at_rest,
        f.safety,
        f.active_at_rest
    )?;
    if f.overlapping.is_empty() {
        writeln!(s, "none.\n")?;
    } else {
        for ([a, b], d) in &f.overlapping {
            writeln!(s, "- `{a}` / `{b}`: {d:.3} m")?;
        }
        writeln!(s)?;
    }

    writeln!(s, "## Standing posture\n")?;
    if f.fixed_base {
        writeln!(
            s,
            "The arm's rest posture: shoulder pitched {ARM_SHOULDER_PITCH} rad and elbow bent {ARM_ELBOW_BEND} rad, both \
             moving the hand forward, away from the singularities of the arm held straight; every other joint at zero."
        )?;
    } else {
        writeln!(
            s,
            "Knees bent {KNEE_BEND} rad, elbows {ELBOW_BEND} rad (hands forward), shoulders rolled {SHOULDER_ROLL} rad \
             outwards; the leg joints and the base height solved by damped Gauss-Newton on `strata_model`'s \
             kinematics so that each sole keeps its neutral orientation (flat and level), both soles' centres are \
             at the ground, the feet keep their neutral spacing, and the centre of mass is over the middle of the \
             sole centres; the base stays upright at x = y = 0, as the simulator places a robot."
        )?;
    }
    writeln!(
        s,
        "Joints whose zero is outside their limits start 0.1 rad (or a quarter of their range) inside them.\n"
    )?;
    if let Some(st) = &f.standing {
        writeln!(
            s,
            "| | |\n|---|---|\n| base height | {:.4} m |\n| sole corners above the ground | at most {:.4} mm |\n| centre of mass to support centre | {:.4} mm |\n| iterations | {} |\n",
            st.base_height,
            st.sole_error * 1e3,
            st.com_offset * 1e3,
            st.iterations
        )?;
    }
    for (what, joint, x) in &f.bends {
        writeln!(s, "- {what}: `{joint}` {x:.4}")?;
    }
    for (joint, x) in &f.moved {
        writeln!(s, "- inside its limits: `{joint}` {x:.4}")?;
    }
    writeln!(
        s,
        "\nThe posture written (`standing_posture`, joints not named at zero):\n"
    )?;
    for (joint, x) in &f.standing_posture {
        writeln!(s, "- `{joint}` {x}")?;
    }
    writeln!(s)?;

    writeln!(s, "## Behaviours\n")?;
    writeln!(
        s,
        "`behaviours/stand.json` and `behaviours/reach.json` follow JVRC-1's, with every actuated joint in \
         `joint_limits`. The gains are accelerations per unit of error, so the task inertias the controller \
         computes from the model carry the robot's mass; they are JVRC-1's scaled to the robot's size by Froude \
         similarity: the {} is {:.4} m, {:.3} times JVRC-1's, so stiffness is divided by {:.3}, damping by {:.3}, \
         linear speed limits and distances multiplied by {:.3} and {:.3}, angular speed limits divided by {:.3}.\n",
        f.measure,
        f.length,
        f.scale,
        f.scale,
        f.scale.sqrt(),
        f.scale.sqrt(),
        f.scale,
        f.scale.sqrt()
    )?;
    if !f.fixed_base {
        let omega = Scale(f.scale).pendulum_frequency();
        writeln!(
            s,
            "- `com` is the exception: its gains are capture-point control of the robot's own inverted pendulum, \
             stiffness g / l = {:.3} /s^2 and damping 2 sqrt(g / l) = {:.3} /s for the leg length l = {:.4} m, so \
             that a push is taken by the ankles as long as its capture point stays within half the sole (JVRC-1's \
             task gains would ask a centre of pressure beyond short feet).",
            omega * omega,
            2.0 * omega,
            f.length
        )?;
    }

    for line in &f.task_axes {
        writeln!(s, "- {line}")?;
    }
    if let Some((joints, range)) = &f.prismatic {
        writeln!(
            s,
            "- `prismatic_limits` guards the prismatic joints ({}) with distances that are fractions of their smallest \
             range, {range:.4} m: safety {PRISMATIC_SAFETY}, activation {PRISMATIC_ACTIVATION} of it.",
            list(joints)
        )?;
    }
    if !f.task_axes.is_empty() || f.prismatic.is_some() {
        writeln!(s)?;
    }

    writeln!(s, "## Warnings\n")?;
    if f.warnings.is_empty() {
        writeln!(s, "None.")?;
    } else {
        for w in &f.warnings {
            writeln!(s, "- {w}")?;
        }
    }
    Ok(())
}

fn vec3(v: &[f64; 3]) -> String {
    format!("[{:.4}, {:.4}, {:.4}]", v[0], v[1], v[2])
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        return "(none)".into();
    }
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The README line of an orientation task on `link` controlling `axes`,
/// whose joints are those between `from` and the link.
pub(crate) fn task_axes(task: &str, link: &str, axes: &[bool; 3], from: &str) -> String {
    let names: Vec<&str> = ["x (roll)", "y (pitch)", "z (yaw)"]
        .into_iter()
        .zip(axes)
        .filter_map(|(n, on)| on.then_some(n))
        .collect();
    if names.is_empty() {
        format!(
            "no `{task}` task: no joint between the {from} and `{link}` turns it, so it would only take directions from the tasks above it"
        )
    } else {
        format!(
            "the joints between the {from} and `{link}` turn it about {}: the `{task}` task's axes",
            names.join(", ")
        )
    }
}
