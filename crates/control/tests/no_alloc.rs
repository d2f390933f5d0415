//! The control cycle allocates nothing (DESIGN §2): a counting global
//! allocator, armed only on the test's own thread, sees no allocation in
//! `Controller::update` after the first call, nor in `set_goal`,
//! `set_gains`, `set_enabled` and `set_obstacles` between cycles, nor in a
//! `ForceBinding`'s reading and fallback, on JVRC-1
//! with every primitive kind of the crate live at once.
// Per-axis and per-cycle loops index several arrays in step.
#![allow(clippy::needless_range_loop)]
mod common;
use common::*;
use strata_control::*;
use strata_heap_count::{CountingAllocator, heap_ops};
use strata_model::spatial::Vec3;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn the_counter_sees_an_allocation_and_a_free_on_its_own_thread() {
    let (n, _) = heap_ops(|| drop(std::hint::black_box(vec![1.0f64; 16])));
    assert_eq!(n, 2, "one allocation and one free");
    let (n, _) = heap_ops(|| std::hint::black_box(1.0f64).sqrt());
    assert_eq!(n, 0);
}

const ARM_L: [&str; 4] = ["L_SHOULDER_P", "L_SHOULDER_R", "L_SHOULDER_Y", "L_ELBOW_P"];
const ARM_R: [&str; 4] = ["R_SHOULDER_P", "R_SHOULDER_R", "R_SHOULDER_Y", "R_ELBOW_P"];

/// Every primitive kind at once: feet and a point contact at the right hand
/// (supports), joint limits, obstacles and self-collision (constraints),
/// the CoM (balance), a left-hand pose, a right-hand position and a head
/// orientation (tasks), and joint, effort and symmetry postures.
fn every_kind_spec() -> HierarchySpec {
    let mut supports = feet();
    supports.primitives.push(PrimitiveSpec::new(
        "right_hand_contact",
        PrimitiveKind::PointContact {
            frame: "r_wrist".into(),
            offset: [0.0, 0.0, -0.05],
            friction: 0.6,
        },
    ));
    let constraint_gains = zone(0.03, 0.15, gains(400.0, 40.0));
    let arms: Vec<String> = ARM_L.iter().chain(&ARM_R).map(|s| s.to_string()).collect();
    HierarchySpec {
        levels: vec![
            supports,
            constraints(vec![
                joint_limits(vec![]).with_gains(Gains {
                    activation_distance: 0.1,
                    ..constraint_gains
                }),
                obstacles(&[]).with_gains(constraint_gains),
                PrimitiveSpec::new(
                    "self_collision",
                    PrimitiveKind::SelfCollision { pairs: vec![] },
                )
                .with_gains(constraint_gains),
            ]),
            balance(gains(100.0, 20.0)),
            tasks(vec![
                pose("left_hand", "l_wrist").with_gains(gains(100.0, 20.0)),
                position("right_hand", "r_wrist")
                    .with_law(Law::Hybrid {
                        force_axes: [false, false, true, false, false, false],
                    })
                    .with_gains(gains(100.0, 20.0)),
                orientation("head", "NECK_P_S")
                    .with_law(Law::Impedance)
                    .with_gains(Gains {
                        inertia: [2.0; 6],
                        ..gains(50.0, 15.0)
                    }),
            ]),
            level(
                "postures",
                Category::Posture,
                vec![
                    posture(gains(30.0, 11.0)),
                    PrimitiveSpec::new("effort", PrimitiveKind::EffortPosture { joints: arms })
                        .with_gains(gains(5.0, 5.0)),
                    PrimitiveSpec::new(
                        "symmetry",
                        PrimitiveKind::SymmetryPosture {
                            pairs: vec![
                                mirror("SHOULDER_P", 1.0),
                                mirror("SHOULDER_R", -1.0),
                                mirror("ELBOW_P", 1.0),
                            ],
                        },
                    )
                    .with_gains(gains(20.0, 9.0)),
                ],
            ),
        ],
        options: Options::default(),
    }
}

/// A sphere beside the left forearm, inside the obstacle zone, moved by `s`
/// (m) toward it.
fn sphere_near_left_forearm(c: &Controller, s: f64) -> Shape {
    let f = c.model().frame("L_ELBOW_P_S").unwrap();
    let elbow = c.data().world_from_frame[f.0].translation;
    Shape::Sphere {
        center: elbow + Vec3::new(0.0, 0.16 - s, -0.08),
        radius: 0.04,
    }
}

#[test]
fn update_and_the_setters_allocate_nothing_after_the_first_cycle_with_every_primitive_kind_live() {
    let (model, collision) = jvrc1();
    let mut c = Controller::new(model.clone(), Some(&collision), &every_kind_spec()).unwrap();
    // The left elbow 0.04 rad from its upper limit: joint-limit rows live
    // besides the fingers' (which stand at their limits).
    let q0 = standing_with(&[("L_ELBOW_P", -0.04), ("R_SHOULDER_P", -0.3)]);
    let v0 = vec![0.0; model.nv];
    c.update(&q0, &v0, 0.001).unwrap();
    c.set_obstacles(
        &[sphere_near_left_forearm(&c, 0.0)],
        &[Vec3::new(0.0, -0.1, 0.0)],
    )
    .unwrap();
    c.update(&q0, &v0, 0.001).unwrap();

    // Everything the loop touches is built before counting starts.
    let hand0 = c.primitive("left_hand").unwrap().goal_position();
    let goals: Vec<Goal> = (0..50)
        .map(|k| {
            let s = 0.002 * k as f64;
            Goal {
                position: Some([hand0[0] + s, hand0[1], hand0[2] + 0.5 * s]),
                orientation: Some([0.0, (0.01 * s).sin(), 0.0, (0.01 * s).cos()]),
                velocity: Some([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]),
                ..Goal::default()
            }
        })
        .collect();
    let force_goal = Goal {
        force: Some([0.0, 0.0, -5.0, 0.0, 0.0, 0.0]),
        ..Goal::default()
    };
    let contact_goal = Goal {
        measured_force: Some([0.0, 0.0, 0.0, 0.5, 0.0, 0.0]),
        ..Goal::default()
    };
    let soft = gains(80.0, 18.0);
    let stiff = gains(120.0, 22.0);
    let bad_q = {
        let mut q = q0.clone();
        q[10] = f64::NAN;
        q
    };
    let mut q = q0.clone();
    let mut v = v0.clone();
    let nq = model.nq;
    let mut torque_sum = 0.0;
    let mut live = Vec::new();
    for k in 0..50 {
        // A changing state: every joint swinging a little, at its rate.
        let t = 0.002 * k as f64;
        for i in 7..nq {
            let w = 3.0 + 0.1 * i as f64;
            q[i] = q0[i] + 0.02 * (w * t).sin();
            v[i - 1] = 0.02 * w * (w * t).cos();
        }
        let sphere = sphere_near_left_forearm(&c, 0.001 * k as f64);
        let (n, ()) = heap_ops(|| {
            c.set_goal("left_hand", &goals[k]).unwrap();
            c.set_goal("right_hand", &force_goal).unwrap();
            c.set_goal("head", &contact_goal).unwrap();
            c.set_gains("com", if k % 2 == 0 { &soft } else { &stiff })
                .unwrap();
            c.set_obstacles(&[sphere], &[Vec3::new(0.0, -0.5, 0.0)])
                .unwrap();
            c.set_enabled("head", k % 20 < 15).unwrap();
            assert_eq!(c.update(&bad_q, &v, 0.002), Err(CycleError::NonFiniteState));
            let out = c.update(&q, &v, 0.002).unwrap();
            torque_sum += out.torque.iter().map(|x| x.abs()).sum::<f64>();
        });
        assert_eq!(n, 0, "cycle {k}: {n} heap operations");
        if k == 0 {
            live = c
                .primitives()
                .iter()
                .map(|p| (p.name.clone(), false))
                .collect();
        }
        for (p, seen) in c.primitives().iter().zip(live.iter_mut()) {
            let constraint = matches!(
                p.kind,
                PrimitiveKind::JointLimits { .. }
                    | PrimitiveKind::Obstacles { .. }
                    | PrimitiveKind::SelfCollision { .. }
            );
            seen.1 |= if constraint {
                p.state.rows > 0
            } else {
                p.state.activation > 0.0
            };
        }
    }
    assert!(torque_sum.is_finite() && torque_sum > 0.0);
    // The run exercised what it claims: every primitive had live rows (the
    // self-collision rows too: at the standing posture some capsule pairs
    // are inside their zone).
    for (name, seen) in &live {
        assert!(*seen, "{name} was never live");
    }
    assert!(c.primitive("joint_limits").unwrap().state.active);
    assert!(
        c.primitive("obstacles").unwrap().state.active,
        "the sphere is inside the activation zone"
    );
}

/// `apply_goal` validates a posture against `Model::dof_limits()`, which
/// builds a fresh `Vec` of every DoF's limits on each call.
#[test]
fn set_goal_with_a_posture_allocates_nothing() {
    let (model, collision) = jvrc1();
    let mut c = Controller::new(model.clone(), Some(&collision), &every_kind_spec()).unwrap();
    let q = standing(&model, &collision);
    c.update(&q, &vec![0.0; model.nv], 0.001).unwrap();
    let goal = Goal {
        posture: Some((6..model.nv).map(|k| q[k + 1]).collect()),
        ..Goal::default()
    };
    let (n, r) = heap_ops(|| c.set_goal("posture", &goal));
    r.unwrap();
    assert_eq!(n, 0, "set_goal with a posture made {n} heap operations");
}

/// The measured-wrench pipeline runs in the cycle: taking a reading, and
/// falling back to holding position on a stale one, allocate nothing.
#[test]
fn a_force_binding_allocates_nothing_when_it_measures_or_falls_back() {
    let (model, collision) = jvrc1();
    let mut c = Controller::new(model.clone(), Some(&collision), &every_kind_spec()).unwrap();
    let q = standing(&model, &collision);
    c.update(&q, &vec![0.0; model.nv], 0.001).unwrap();
    let mut b = ForceBinding::new(
        &c,
        "right_hand",
        "right_wrist",
        WrenchFilterSettings::default(),
    )
    .unwrap();
    let reading = |stamp| WrenchReading {
        stamp,
        wrench: [1.0, 2.0, 3.0, 0.1, 0.2, 0.3],
        point: [0.3, -0.2, 0.8],
    };
    let (n, r) = heap_ops(|| b.apply(&mut c, 0.001, Some(&reading(0.001))));
    assert_eq!(r.unwrap(), None);
    assert_eq!(n, 0, "a reading made {n} heap operations");
    let (n, r) = heap_ops(|| b.apply(&mut c, 0.5, Some(&reading(0.001))));
    assert!(matches!(r.unwrap(), Some(SensorFault::Stale { .. })));
    assert_eq!(n, 0, "the fallback made {n} heap operations");
    let (n, r) = heap_ops(|| b.rearm(&mut c));
    r.unwrap();
    assert_eq!(n, 0, "rearming made {n} heap operations");
}
