//! `strata model eval`: kinematics and dynamics of a model on states read
//! from JSON, written as JSON with every matrix in `dof_names` order.
//!
//! Input (`--input`):
//! ```json
//! {"samples": [{"base": {"position": [0, 0, 0.8], "orientation_xyzw": [0, 0, 0, 1],
//!                        "linear_velocity": [0, 0, 0], "angular_velocity": [0, 0, 0],
//!                        "linear_acceleration": [0, 0, 0], "angular_acceleration": [0, 0, 0]},
//!               "joints": {"R_KNEE": {"q": 0.5, "v": 0.1, "a": 0.0}}}]}
//! ```
//! The base twist and its derivative are in the base frame (DESIGN.md §3).
//! Every part of `base`, every joint and each of `q`, `v`, `a` is optional
//! and defaults to zero (identity orientation). `base` is refused for a
//! fixed-base model. The input is checked completely before anything is
//! computed; each error names the sample and the field.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use clap::Args;
use serde::{Deserialize, Serialize};
use strata_model::{
    Data, FrameId, JointKind, Model, Reference, com_jacobian, compute_joint_jacobians, crba,
    frame_jacobian, gravity_torques, nonlinear_effects, rnea, update_frame_placements,
};

use crate::cmd::UrdfArgs;
use crate::error::CliError;
use crate::json::{OrderedMap, rows_of_column_major};
use crate::output::{emit, to_json_line};

/// How far from unit norm a quaternion may be and still be normalized.
const QUATERNION_TOLERANCE: f64 = 1e-6;

/// `strata model eval --urdf PATH [--floating] --input IN.json [--output OUT.json]`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    urdf: UrdfArgs,
    /// The states to evaluate: `{"samples": [{"base": {...}, "joints": {"NAME": {"q", "v", "a"}}}]}`.
    #[arg(long, value_name = "IN.json")]
    input: PathBuf,
    /// Where to write the result (standard output when omitted).
    #[arg(long, value_name = "OUT.json")]
    output: Option<PathBuf>,
}

/// Runs `model eval`.
pub fn run(args: EvalArgs) -> Result<(), CliError> {
    let model = args.urdf.load()?;
    let text = std::fs::read_to_string(&args.input).map_err(|e| CliError::ReadInput {
        path: args.input.clone(),
        message: e.to_string(),
    })?;
    let input = parse_input(&text, &args.input)?;
    let states = states_of(&model, &input, &args.input)?;
    let out = evaluate(&model, &states)?;
    emit(&to_json_line(&out), args.output.as_deref())
}

// ---------------------------------------------------------------- input

// `expecting` keeps Rust type names out of the messages users see.

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an object {\"samples\": [...]}")]
struct EvalInput {
    samples: Vec<SampleInput>,
}

#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a sample object {\"base\": {...}, \"joints\": {...}}"
)]
struct SampleInput {
    base: Option<BaseInput>,
    joints: Option<Joints>,
}

/// The floating base's state; twist and its derivative in the base frame.
#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a base object {\"position\": [x, y, z], ...}"
)]
struct BaseInput {
    position: Option<[f64; 3]>,
    orientation_xyzw: Option<[f64; 4]>,
    linear_velocity: Option<[f64; 3]>,
    angular_velocity: Option<[f64; 3]>,
    linear_acceleration: Option<[f64; 3]>,
    angular_acceleration: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a joint object {\"q\": .., \"v\": .., \"a\": ..}"
)]
struct JointInput {
    q: Option<f64>,
    v: Option<f64>,
    a: Option<f64>,
}

/// Joint entries in input order. A name given twice is an error: a JSON
/// object with a repeated key would otherwise keep the last one silently.
#[derive(Debug)]
struct Joints(Vec<(String, JointInput)>);

impl<'de> Deserialize<'de> for Joints {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct JointsVisitor;
        impl<'de> serde::de::Visitor<'de> for JointsVisitor {
            type Value = Joints;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of joints {\"NAME\": {\"q\": .., \"v\": .., \"a\": ..}}")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Joints, A::Error> {
                let mut joints: Vec<(String, JointInput)> = Vec::new();
                while let Some(name) = map.next_key::<String>()? {
                    if joints.iter().any(|(n, _)| *n == name) {
                        return Err(serde::de::Error::custom(format_args!(
                            "joint `{name}` is given twice"
                        )));
                    }
                    let joint = map.next_value()?;
                    joints.push((name, joint));
                }
                Ok(Joints(joints))
            }
        }
        deserializer.deserialize_map(JointsVisitor)
    }
}

/// Parses the document; every error carries the JSON path it happened at
/// (serde_json alone reports only a line and column, and rejects an
/// out-of-range number such as `1e400` before any type sees it).
fn parse_input(text: &str, path: &Path) -> Result<EvalInput, CliError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let input: EvalInput =
        serde_path_to_error::deserialize(&mut de).map_err(|e| CliError::InvalidJson {
            path: path.to_path_buf(),
            field: e.path().to_string(),
            message: e.into_inner().to_string(),
        })?;
    de.end().map_err(|e| CliError::InvalidJson {
        path: path.to_path_buf(),
        field: String::new(),
        message: e.to_string(),
    })?;
    Ok(input)
}

/// One validated state: `q` (nq), `v` and `a` (nv).
struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
}

/// Joint name -> (index in `q`, index in `v`), for the joints that own a DoF.
type DofIndex<'m> = HashMap<&'m str, (usize, usize)>;

/// Validates every sample and turns it into a state.
fn states_of(model: &Model, input: &EvalInput, path: &Path) -> Result<Vec<State>, CliError> {
    let dofs: DofIndex = model
        .bodies
        .iter()
        .filter(|b| b.kind != JointKind::Free && b.mimic.is_none())
        .map(|b| (b.joint_name.as_str(), (b.idx_q, b.idx_v)))
        .collect();
    check_joint_names(model, &dofs, input, path)?;
    input
        .samples
        .iter()
        .enumerate()
        .map(|(i, sample)| {
            state_of(model, &dofs, i, sample).map_err(|(field, message)| CliError::InvalidValue {
                path: path.to_path_buf(),
                field,
                message,
            })
        })
        .collect()
}

/// Unknown joint names, collected over all samples so that one error lists them all.
fn check_joint_names(
    model: &Model,
    dofs: &DofIndex,
    input: &EvalInput,
    path: &Path,
) -> Result<(), CliError> {
    let mut unknown: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, s) in input.samples.iter().enumerate() {
        for (name, _) in s.joints.iter().flat_map(|j| &j.0) {
            if !dofs.contains_key(name.as_str()) {
                unknown.entry(name).or_default().push(i);
            }
        }
    }
    if unknown.is_empty() {
        return Ok(());
    }
    let names = unknown
        .into_iter()
        .map(|(name, samples)| {
            let list: Vec<String> = samples.iter().map(usize::to_string).collect();
            let plural = if samples.len() == 1 { "" } else { "s" };
            format!("'{name}' (sample{plural} {})", list.join(", "))
        })
        .collect();
    Err(CliError::UnknownJoints {
        path: path.to_path_buf(),
        robot: model.name.clone(),
        names,
    })
}

/// A field path and what is wrong with it.
type FieldError = (String, String);

/// The state of sample `i`; its joint names are known to be in `dofs`.
fn state_of(
    model: &Model,
    dofs: &DofIndex,
    i: usize,
    sample: &SampleInput,
) -> Result<State, FieldError> {
    // serde_json already refuses NaN, infinities and out-of-range numbers;
    // this keeps the guarantee independent of the parser.
    let finite = |field: String, xs: &[f64]| match xs.iter().find(|x| !x.is_finite()) {
        Some(x) => Err((field, format!("{x} is not a finite number"))),
        None => Ok(()),
    };
    let mut q = model.neutral();
    let mut v = vec![0.0; model.nv];
    let mut a = vec![0.0; model.nv];
    if let Some(base) = &sample.base {
        if !model.is_floating() {
            return Err((
                format!("samples[{i}].base"),
                format!(
                    "robot '{}' has a fixed base; remove `base` or load it with --floating",
                    model.name
                ),
            ));
        }
        let root = &model.bodies[0];
        let (iq, iv) = (root.idx_q, root.idx_v);
        let field = |name: &str| format!("samples[{i}].base.{name}");
        let (v_linear, v_angular) = v[iv..iv + 6].split_at_mut(3);
        let (a_linear, a_angular) = a[iv..iv + 6].split_at_mut(3);
        let parts = [
            ("position", base.position, &mut q[iq..iq + 3]),
            ("linear_velocity", base.linear_velocity, v_linear),
            ("angular_velocity", base.angular_velocity, v_angular),
            ("linear_acceleration", base.linear_acceleration, a_linear),
            ("angular_acceleration", base.angular_acceleration, a_angular),
        ];
        for (name, given, target) in parts {
            if let Some(x) = given {
                finite(field(name), &x)?;
                target.copy_from_slice(&x);
            }
        }
        if let Some(quat) = base.orientation_xyzw {
            finite(field("orientation_xyzw"), &quat)?;
            let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > QUATERNION_TOLERANCE {
                return Err((
                    field("orientation_xyzw"),
                    format!("quaternion norm is {norm}, not 1 (within {QUATERNION_TOLERANCE:e})"),
                ));
            }
            for (k, x) in quat.iter().enumerate() {
                q[iq + 3 + k] = x / norm;
            }
        }
    }
    for (name, j) in sample.joints.iter().flat_map(|j| &j.0) {
        let (iq, iv) = dofs[name.as_str()];
        for (key, given, target) in [
            ("q", j.q, &mut q[iq]),
            ("v", j.v, &mut v[iv]),
            ("a", j.a, &mut a[iv]),
        ] {
            if let Some(x) = given {
                finite(format!("samples[{i}].joints.{name}.{key}"), &[x])?;
                *target = x;
            }
        }
    }
    Ok(State { q, v, a })
}

// ---------------------------------------------------------------- output

#[derive(Debug, Serialize)]
struct EvalOutput<'m> {
    dof_names: &'m [String],
    samples: Vec<SampleOutput<'m>>,
}

/// Every matrix as rows; rows and columns in `dof_names` order.
#[derive(Debug, Serialize)]
struct SampleOutput<'m> {
    /// `A(q)`, nv x nv.
    mass_matrix: Vec<Vec<f64>>,
    /// `b(q, v) + g(q)`.
    nonlinear_effects: Vec<f64>,
    /// `g(q)`.
    gravity: Vec<f64>,
    /// `rnea(q, v, a)`.
    tau: Vec<f64>,
    /// Centre of mass in the world.
    com: [f64; 3],
    /// `J_com`, 3 x nv.
    com_jacobian: Vec<Vec<f64>>,
    /// Every URDF link, in declaration order.
    frames: OrderedMap<&'m str, FrameOutput>,
}

#[derive(Debug, Serialize)]
struct FrameOutput {
    /// Origin in the world.
    position: [f64; 3],
    /// `world_from_frame` rotation, rows.
    rotation: [[f64; 3]; 3],
    /// 6 x nv, linear rows then angular, world-aligned at the frame origin.
    jacobian: Vec<Vec<f64>>,
}

fn evaluate<'m>(model: &'m Model, states: &[State]) -> Result<EvalOutput<'m>, CliError> {
    let nv = model.nv;
    let mut data = Data::new(model);
    let mut jac = faer::Mat::<f64>::zeros(6, nv);
    let mut samples = Vec::with_capacity(states.len());
    for (i, s) in states.iter().enumerate() {
        let nonfinite = |what| CliError::NonFiniteResult { sample: i, what };

        crba(model, &mut data, &s.q);
        let mass_matrix = rows_of_column_major(&data.mass_matrix, nv, nv);
        let nle = nonlinear_effects(model, &mut data, &s.q, &s.v).to_vec();
        let gravity = gravity_torques(model, &mut data, &s.q).to_vec();
        let tau = rnea(model, &mut data, &s.q, &s.v, &s.a).to_vec();
        com_jacobian(model, &mut data, &s.q);
        let com = data.com.0;
        let com_jac = rows_of_column_major(&data.com_jacobian, 3, nv);
        if !all_finite(&data.mass_matrix) {
            return Err(nonfinite("mass_matrix"));
        }
        if !all_finite(&nle) || !all_finite(&gravity) || !all_finite(&tau) {
            return Err(nonfinite("nonlinear_effects, gravity or tau"));
        }
        if !all_finite(&com) || !all_finite(&data.com_jacobian) {
            return Err(nonfinite("com or com_jacobian"));
        }

        compute_joint_jacobians(model, &mut data, &s.q);
        update_frame_placements(model, &mut data);
        let mut frames = OrderedMap::default();
        for (k, frame) in model.frames.iter().enumerate() {
            frame_jacobian(
                model,
                &data,
                FrameId(k),
                Reference::LocalWorldAligned,
                jac.as_mut(),
            );
            let jacobian: Vec<Vec<f64>> = (0..6)
                .map(|r| (0..nv).map(|c| jac[(r, c)]).collect())
                .collect();
            let placement = &data.world_from_frame[k];
            let out = FrameOutput {
                position: placement.translation.0,
                rotation: placement.rotation.0,
                jacobian,
            };
            if !all_finite(&out.position) || !out.jacobian.iter().all(|r| all_finite(r)) {
                return Err(nonfinite("frames"));
            }
            frames.push(frame.name.as_str(), out);
        }

        samples.push(SampleOutput {
            mass_matrix,
            nonlinear_effects: nle,
            gravity,
            tau,
            com,
            com_jacobian: com_jac,
            frames,
        });
    }
    Ok(EvalOutput {
        dof_names: &model.dof_names,
        samples,
    })
}

fn all_finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}
