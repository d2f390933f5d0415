//! World obstacles: [`ShapeMsg`] into the controller's [`Shape`].

use strata_control::bounds::obstacle_out_of_bounds;
use strata_control::{MAX_OBSTACLES, Shape};
use strata_model::spatial::{Mat3, Vec3};
use strata_schemas::check::{check_finite, unit_quaternion};
use strata_schemas::{ShapeMsg, WireError, code};

/// [`ShapeMsg`] into a [`Shape`].
pub trait ShapeMsgExt {
    /// Validates and converts; paths are relative to the shape. Sizes and
    /// placements beyond `strata_control::bounds` (an obstacle larger than
    /// `MAX_OBSTACLE_SIZE`, or farther than `WORKSPACE` from the world
    /// origin) are `out_of_range`, naming the bound.
    fn to_shape(&self) -> Result<Shape, WireError>;
}

impl ShapeMsgExt for ShapeMsg {
    fn to_shape(&self) -> Result<Shape, WireError> {
        let shape = self.to_shape_unbounded()?;
        match obstacle_out_of_bounds(&shape) {
            None => Ok(shape),
            Some((field, why)) => {
                let field = match field {
                    "half length" => "b",
                    f => f,
                };
                Err(WireError::new(code::OUT_OF_RANGE, field, why))
            }
        }
    }
}

trait Unbounded {
    /// Validates the values' own ranges and converts.
    fn to_shape_unbounded(&self) -> Result<Shape, WireError>;
}

impl Unbounded for ShapeMsg {
    fn to_shape_unbounded(&self) -> Result<Shape, WireError> {
        let non_negative = |field: &str, values: &[f64]| {
            check_finite(field, values)?;
            match values.iter().position(|x| *x < 0.0) {
                None => Ok(()),
                Some(i) => {
                    let path = if values.len() == 1 {
                        field.to_string()
                    } else {
                        format!("{field}[{i}]")
                    };
                    Err(WireError::new(code::OUT_OF_RANGE, path, "must be >= 0"))
                }
            }
        };
        Ok(match self {
            ShapeMsg::Sphere { center, radius, .. } => {
                check_finite("center", center)?;
                non_negative("radius", &[*radius])?;
                Shape::Sphere {
                    center: Vec3(*center),
                    radius: *radius,
                }
            }
            ShapeMsg::Capsule { a, b, radius, .. } => {
                check_finite("a", a)?;
                check_finite("b", b)?;
                non_negative("radius", &[*radius])?;
                Shape::Capsule {
                    a: Vec3(*a),
                    b: Vec3(*b),
                    radius: *radius,
                }
            }
            ShapeMsg::Box {
                center,
                orientation,
                half_extents,
                ..
            } => {
                check_finite("center", center)?;
                let q = unit_quaternion(orientation).map_err(|e| e.within("orientation"))?;
                non_negative("half_extents", half_extents)?;
                Shape::Box {
                    center: Vec3(*center),
                    rotation: Mat3::from_quaternion(&q),
                    half_extents: Vec3(*half_extents),
                }
            }
        })
    }
}

/// A list of world obstacles (the `obstacles` payload, a behaviour's
/// `obstacles`), validated: at most `strata_control::MAX_OBSTACLES` (the
/// wire's [`strata_schemas::MAX_OBSTACLES`] already refuses more while
/// parsing; a list built in Rust is checked here), each shape at `[i]`;
/// paths are relative to the list.
pub fn shapes(msgs: &[ShapeMsg]) -> Result<Vec<Shape>, WireError> {
    if msgs.len() > MAX_OBSTACLES {
        return Err(WireError::new(
            code::TOO_MANY,
            "",
            format!("{} obstacles, at most {MAX_OBSTACLES}", msgs.len()),
        ));
    }
    msgs.iter()
        .enumerate()
        .map(|(i, s)| s.to_shape().map_err(|e| e.within(&format!("[{i}]"))))
        .collect()
}

/// A world obstacle's linear and angular velocities as given.
fn motion(msg: &ShapeMsg) -> (&Option<[f64; 3]>, &Option<[f64; 3]>) {
    match msg {
        ShapeMsg::Sphere {
            velocity,
            angular_velocity,
            ..
        }
        | ShapeMsg::Capsule {
            velocity,
            angular_velocity,
            ..
        }
        | ShapeMsg::Box {
            velocity,
            angular_velocity,
            ..
        } => (velocity, angular_velocity),
    }
}

/// The vectors `pick` gives of each of `msgs`, finite, at `[i].field`
/// (`None` where it has none).
fn given(
    msgs: &[ShapeMsg],
    field: &str,
    pick: fn(&ShapeMsg) -> &Option<[f64; 3]>,
) -> Result<Vec<Option<Vec3>>, WireError> {
    msgs.iter()
        .enumerate()
        .map(|(i, s)| match pick(s) {
            Some(v) => check_finite(field, v)
                .map(|()| Some(Vec3(*v)))
                .map_err(|e| e.within(&format!("[{i}]"))),
            None => Ok(None),
        })
        .collect()
}

/// The linear velocities given with a list of world obstacles (the
/// `obstacles` payload), one per shape (`None` where it has none), each
/// finite at `[i].velocity`: the velocity of the shape's reference point
/// (a sphere's or box's centre, a capsule's midpoint). The controller
/// bounds their magnitude
/// (`strata_control::Controller::set_moving_obstacles`).
pub fn given_velocities(msgs: &[ShapeMsg]) -> Result<Vec<Option<Vec3>>, WireError> {
    given(msgs, "velocity", |s| motion(s).0)
}

/// The angular velocities given with a list of world obstacles (rad/s,
/// world axes, about each shape's reference point), one per shape, each
/// finite at `[i].angular_velocity`; zero (not turning) where none is
/// given. The controller bounds their magnitude
/// (`strata_control::Controller::set_moving_obstacles`).
pub fn angular_velocities(msgs: &[ShapeMsg]) -> Result<Vec<Vec3>, WireError> {
    Ok(given(msgs, "angular_velocity", |s| motion(s).1)?
        .into_iter()
        .map(|w| w.unwrap_or(Vec3::ZERO))
        .collect())
}

/// `shape` moving at `velocity` and turning at `angular_velocity` in its
/// wire form: the inverse of [`ShapeMsgExt::to_shape`] (a velocity of zero
/// is left out).
pub fn shape_msg(shape: &Shape, velocity: Vec3, angular_velocity: Vec3) -> ShapeMsg {
    let velocity = (velocity != Vec3::ZERO).then_some(velocity.0);
    let angular_velocity = (angular_velocity != Vec3::ZERO).then_some(angular_velocity.0);
    match *shape {
        Shape::Sphere { center, radius } => ShapeMsg::Sphere {
            center: center.0,
            radius,
            velocity,
            angular_velocity,
        },
        Shape::Capsule { a, b, radius } => ShapeMsg::Capsule {
            a: a.0,
            b: b.0,
            radius,
            velocity,
            angular_velocity,
        },
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => ShapeMsg::Box {
            center: center.0,
            orientation: rotation.to_quaternion(),
            half_extents: half_extents.0,
            velocity,
            angular_velocity,
        },
    }
}

/// [`given_velocities`], at rest where none is given.
pub fn velocities(msgs: &[ShapeMsg]) -> Result<Vec<Vec3>, WireError> {
    Ok(given_velocities(msgs)?
        .into_iter()
        .map(|v| v.unwrap_or(Vec3::ZERO))
        .collect())
}

/// A behaviour's obstacles are fixed: a velocity or an angular velocity
/// there is refused at `[i].velocity` or `[i].angular_velocity` (they
/// belong on the `obstacles` key).
pub(crate) fn check_fixed(msgs: &[ShapeMsg]) -> Result<(), WireError> {
    let moving = msgs.iter().enumerate().find_map(|(i, s)| match motion(s) {
        (Some(_), _) => Some(format!("[{i}].velocity")),
        (None, Some(_)) => Some(format!("[{i}].angular_velocity")),
        (None, None) => None,
    });
    match moving {
        None => Ok(()),
        Some(path) => Err(WireError::new(
            code::INVALID_VALUE,
            path,
            "a behaviour's obstacles are fixed; a moving obstacle's velocity goes on the obstacles key",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shape_written_back_to_the_wire_reads_as_the_same_shape_and_velocities() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let msgs: Vec<ShapeMsg> = serde_json::from_str(
            &format!(
                r#"[{{"type":"sphere","center":[0.5,-0.3,1.0],"radius":0.1,"velocity":[0.0,0.3,0.0]}},
                    {{"type":"capsule","a":[0.4,0.0,1.0],"b":[0.4,0.0,1.2],"radius":0.05,"angular_velocity":[0.0,0.0,1.5]}},
                    {{"type":"box","center":[0.6,0.0,1.0],"orientation":[0,0,{s},{s}],"half_extents":[0.01,0.5,0.5]}}]"#
            ),
        )
        .unwrap();
        let (list, speeds, turns) = (
            shapes(&msgs).unwrap(),
            velocities(&msgs).unwrap(),
            angular_velocities(&msgs).unwrap(),
        );
        assert_eq!(turns[1], Vec3::new(0.0, 0.0, 1.5));
        for (i, ((shape, v), w)) in list.iter().zip(&speeds).zip(&turns).enumerate() {
            let back = shape_msg(shape, *v, *w);
            let again = back.to_shape().unwrap();
            match (shape, &again) {
                (Shape::Box { rotation: r, .. }, Shape::Box { rotation: r2, .. }) => {
                    let d = (r.0.iter().flatten().zip(r2.0.iter().flatten()))
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0, f64::max);
                    assert!(d < 1e-12, "[{i}] rotation off by {d}");
                }
                _ => assert_eq!(&again, shape, "[{i}]"),
            }
            let back = std::slice::from_ref(&back);
            assert_eq!(velocities(back).unwrap()[0], *v, "[{i}]");
            assert_eq!(angular_velocities(back).unwrap()[0], *w, "[{i}]");
        }
    }

    #[test]
    fn a_non_finite_angular_velocity_is_refused_at_its_path() {
        let bar = |angular_velocity| ShapeMsg::Box {
            center: [0.6, 0.0, 1.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            half_extents: [0.01, 0.5, 0.5],
            velocity: None,
            angular_velocity,
        };
        let msgs = [bar(None), bar(Some([0.0, f64::INFINITY, 0.0]))];
        let e = angular_velocities(&msgs).unwrap_err();
        assert_eq!(e.code, code::NON_FINITE, "{e}");
        assert_eq!(e.path, "[1].angular_velocity[1]", "{e}");
    }
}
