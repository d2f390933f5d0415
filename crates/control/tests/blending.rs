//! Switching does not make torques jump (DESIGN §4 "a smooth transition so
//! torques do not jump"): a task enabled or disabled mid-run blends in or
//! out over `Options::blend_time`, and a constraint row entering its
//! activation zone ramps in, on JVRC-1 with exact foot supports at 1 kHz.
//! Each blended switch is compared with the same switch made instantly
//! (`blend_time = 0`).
mod common;
use common::*;
use strata_control::*;
use strata_model::spatial::Vec3;

const DT: f64 = 0.001;

/// Elbows bent a little more than standing, so the hands are well inside
/// their workspace.
fn start() -> Vec<f64> {
    standing_with(&[("L_ELBOW_P", -1.0), ("R_ELBOW_P", -1.0)])
}

/// Where a frame point is at `q` (one probe cycle).
fn hand_at(q: &[f64], frame: &str) -> [f64; 3] {
    let (model, _) = jvrc1();
    let spec = HierarchySpec {
        levels: vec![tasks(vec![position("probe", frame)])],
        options: Options::default(),
    };
    let mut c = Controller::new(model.clone(), None, &spec).unwrap();
    c.update(q, &vec![0.0; model.nv], DT).unwrap();
    c.primitive("probe").unwrap().goal_position()
}

/// Feet, CoM, a right-hand position holding still, a left-hand position
/// (disabled) whose goal is 10 cm ahead of the hand, a whole-body posture.
fn switch_spec(blend_time: f64) -> HierarchySpec {
    let h = hand_at(&start(), "l_wrist");
    HierarchySpec {
        options: Options {
            blend_time,
            saturate_torques: false,
            ..Options::default()
        },
        ..standing_hierarchy(vec![
            position("right_hand", "r_wrist").with_gains(gains(100.0, 20.0)),
            PrimitiveSpec {
                enabled: false,
                ..position("left_hand", "l_wrist")
                    .with_gains(gains(100.0, 20.0))
                    .with_goal(goal_at([h[0] + 0.1, h[1], h[2]]))
            },
        ])
    }
}

struct Run {
    torques: Vec<Vec<f64>>,
    activation: Vec<f64>,
    margin: Vec<f64>,
}

impl Run {
    /// Largest per-cycle torque change over cycles `from..to`.
    fn max_step(&self, from: usize, to: usize) -> f64 {
        (from.max(1)..to.min(self.torques.len()))
            .map(|k| max_change(&self.torques[k], &self.torques[k - 1]))
            .fold(0.0, f64::max)
    }
}

/// Runs `spec` for `cycles`, calling `at(k, controller)` before cycle `k`.
fn run(
    spec: &HierarchySpec,
    cycles: usize,
    watch: &str,
    mut at: impl FnMut(usize, &mut Controller),
) -> Run {
    let mut sim = ExactSim::new(spec, start(), DT);
    let mut r = Run {
        torques: Vec::new(),
        activation: Vec::new(),
        margin: Vec::new(),
    };
    for k in 0..cycles {
        at(k, &mut sim.c);
        r.torques.push(sim.step().to_vec());
        let p = sim.c.primitive(watch).unwrap();
        r.activation.push(p.state.activation);
        r.margin.push(p.state.margin);
    }
    r
}

const SWITCH: usize = 100;

#[test]
fn enabling_a_task_blends_it_in_over_the_blend_time() {
    let enable = |k: usize, c: &mut Controller| {
        if k == SWITCH {
            c.set_enabled("left_hand", true).unwrap();
        }
    };
    let blended = run(&switch_spec(0.05), SWITCH + 150, "left_hand", enable);
    let instant = run(&switch_spec(0.0), SWITCH + 150, "left_hand", enable);
    let quiet = blended.max_step(1, SWITCH);
    let jump = instant.max_step(SWITCH - 1, SWITCH + 150);
    let ramp = blended.max_step(SWITCH - 1, SWITCH + 150);
    println!(
        "before the switch {quiet:.2e} N m; instant jump {jump:.2} N m; blended largest step {ramp:.3} N m ({:.1} %)",
        100.0 * ramp / jump
    );
    assert!(
        blended.margin[SWITCH + 60] > 0.1,
        "the hand task is feasible (margin {})",
        blended.margin[SWITCH + 60]
    );
    assert!(
        quiet < 1e-6,
        "standing still before the switch ({quiet} N m per cycle)"
    );
    assert!(jump > 5.0, "the instant switch jumps ({jump} N m)");
    assert!(
        ramp < 0.1 * jump,
        "blended step {ramp} vs instant jump {jump}"
    );
    // The weight ramps from 0 to 1 over the blend time (50 cycles), smoothly.
    assert_eq!(blended.activation[SWITCH - 1], 0.0);
    assert!(blended.activation[SWITCH + 10] > 0.0 && blended.activation[SWITCH + 10] < 0.2);
    assert!(
        (blended.activation[SWITCH + 24] - 0.5).abs() < 0.05,
        "{}",
        blended.activation[SWITCH + 24]
    );
    assert_eq!(blended.activation[SWITCH + 49], 1.0);
    assert_eq!(instant.activation[SWITCH], 1.0);
    let largest_weight_step = (SWITCH..SWITCH + 60)
        .map(|k| blended.activation[k] - blended.activation[k - 1])
        .fold(0.0, f64::max);
    assert!(
        largest_weight_step <= 1.5 * DT / 0.05 + 1e-12,
        "smoothstep slope is at most 1.5 / blend_time"
    );
}

/// The same switch for a 6D pose. On JVRC-1 the left-hand pose has one
/// damped direction (its smallest normalised eigenvalue is 0.0024, below
/// `discard_threshold` = 0.05). During the blend the damping term `1 - w`
/// of the level solve holds that direction's eigenvalue above the
/// threshold; near `w = 0.96` it falls through it. The posture's projection
/// weight of a direction is what the level holds of it, which stays small
/// for the damped one throughout (it used to be its damping weight alone,
/// 1 -> 0.7 in that cycle: an 8.1 N m step against a 22.9 N m instant switch).
#[test]
fn enabling_a_pose_task_with_a_damped_direction_blends_it_in() {
    let pose = |blend_time| {
        let mut s = switch_spec(blend_time);
        s.levels[2].primitives[1].kind = pose("left_hand", "l_wrist").kind;
        s
    };
    let enable = |k: usize, c: &mut Controller| {
        if k == SWITCH {
            c.set_enabled("left_hand", true).unwrap();
        }
    };
    let blended = run(&pose(0.05), SWITCH + 150, "left_hand", enable);
    let instant = run(&pose(0.0), SWITCH + 150, "left_hand", enable);
    let jump = instant.max_step(SWITCH - 1, SWITCH + 150);
    let ramp = blended.max_step(SWITCH - 1, SWITCH + 150);
    println!(
        "pose: instant jump {jump:.2} N m; blended largest step {ramp:.3} N m ({:.1} %)",
        100.0 * ramp / jump
    );
    assert!(jump > 5.0);
    assert!(
        ramp < 0.1 * jump,
        "blended step {ramp} vs instant jump {jump}"
    );
}

/// A task blended out hands its directions back to the posture as its
/// weight fades (the posture's projection weight of a direction goes to zero
/// with it); they used to stay blocked in full until the last cycle of the
/// blend-out: 9.9 N m in that cycle, more than the instant switch (7.3 N m).
#[test]
fn disabling_a_task_blends_it_out_over_the_blend_time() {
    // Enabled from the start; the hand reaches for its goal, then the task is
    // switched off while the posture pulls the arm back.
    let mut spec_b = switch_spec(0.05);
    let mut spec_i = switch_spec(0.0);
    for s in [&mut spec_b, &mut spec_i] {
        s.levels[2].primitives[1].enabled = true;
    }
    const OFF: usize = 300;
    let disable = |k: usize, c: &mut Controller| {
        if k == OFF {
            c.set_enabled("left_hand", false).unwrap();
        }
    };
    let blended = run(&spec_b, OFF + 150, "left_hand", disable);
    let instant = run(&spec_i, OFF + 150, "left_hand", disable);
    let jump = instant.max_step(OFF - 1, OFF + 150);
    let ramp = blended.max_step(OFF - 1, OFF + 150);
    let before = blended.max_step(OFF - 50, OFF);
    println!(
        "disable: steps before {before:.3} N m; instant jump {jump:.2} N m; blended largest step {ramp:.3} N m ({:.1} %)",
        100.0 * ramp / jump
    );
    assert!(jump > 5.0, "the instant switch jumps ({jump} N m)");
    assert!(
        ramp < 0.1 * jump,
        "blended step {ramp} vs instant jump {jump}"
    );
    assert!(blended.activation[OFF + 10] > 0.8 && blended.activation[OFF + 10] < 1.0);
    assert_eq!(blended.activation[OFF + 49], 0.0);
    assert_eq!(instant.activation[OFF], 0.0);
}

/// A hierarchy with obstacle avoidance on the left arm, the left hand held
/// in place, and a sphere approaching the forearm from the side.
fn obstacle_spec() -> HierarchySpec {
    let mut s = switch_spec(0.05);
    s.levels[2].primitives[1] = position("left_hand", "l_wrist").with_gains(gains(100.0, 20.0));
    s.levels.insert(
        1,
        constraints(vec![
            obstacles(&["left_forearm", "left_upper_arm", "left_hand"]).with_gains(zone(
                0.05,
                0.15,
                gains(400.0, 40.0),
            )),
        ]),
    );
    s
}

/// A sphere's approach from 0.35 m beside the left elbow toward it at
/// 0.2 m/s: per-cycle torques, the constraint's smallest distance and live
/// row count, and the cycle the activation zone was entered.
struct Approach {
    torques: Vec<Vec<f64>>,
    distance: Vec<f64>,
    rows: Vec<usize>,
    released: Vec<usize>,
    entered: usize,
}

/// Cycles of the approach (1.5 s: the sphere ends 5 cm from the elbow axis).
const STOP: usize = 1500;

fn approach(cycles: usize) -> Approach {
    let q = start();
    let elbow = {
        let (model, _) = jvrc1();
        let mut d = strata_model::Data::new(&model);
        strata_model::frames_forward_kinematics(&model, &mut d, &q);
        d.world_from_frame[model.frame("L_ELBOW_P_S").unwrap().0].translation
    };
    let speed = 0.2;
    let mut sim = ExactSim::new(&obstacle_spec(), q, DT);
    let mut a = Approach {
        torques: Vec::new(),
        distance: Vec::new(),
        rows: Vec::new(),
        released: Vec::new(),
        entered: usize::MAX,
    };
    for k in 0..cycles {
        let center = elbow + Vec3::new(0.0, 0.35 - speed * k as f64 * DT, 0.0);
        sim.c
            .set_obstacles(
                &[Shape::Sphere {
                    center,
                    radius: 0.05,
                }],
                &[Vec3::new(0.0, -speed, 0.0)],
            )
            .unwrap();
        a.torques.push(sim.step().to_vec());
        let p = sim.c.primitive("obstacles").unwrap();
        a.distance.push(p.state.x[0]);
        a.rows.push(p.state.rows);
        a.released.push(p.state.released);
        if p.state.active && a.entered == usize::MAX {
            a.entered = k;
        }
    }
    a
}

fn steps(t: &[Vec<f64>]) -> Vec<f64> {
    (1..t.len()).map(|k| max_change(&t[k], &t[k - 1])).collect()
}

/// The first half second inside the zone (the sphere still approaching,
/// both near capsules' rows entering): every row ramps in from zero weight.
#[test]
fn an_obstacle_entering_the_activation_zone_ramps_the_constraint_in_without_a_torque_jump() {
    let a = approach(STOP);
    let k_in = a.entered;
    assert!(
        k_in < STOP - WINDOW,
        "the obstacle entered the activation zone"
    );
    let end = k_in + WINDOW;
    let s = steps(&a.torques[..end]);
    let quiet = s[..k_in - 1].iter().copied().fold(0.0, f64::max);
    let largest = s[k_in - 1..].iter().copied().fold(0.0, f64::max);
    let total = a.torques[k_in..end]
        .iter()
        .map(|t| max_change(t, &a.torques[k_in - 1]))
        .fold(0.0, f64::max);
    let min_distance = a.distance[..end]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    println!(
        "entered at cycle {k_in} (distance {:.3} m); steps before {quiet:.2e} N m; largest step in the next {WINDOW} cycles \
         {largest:.3} N m; torque change {total:.2} N m ({:.2} %); closest {min_distance:.3} m, rows {}",
        a.distance[k_in],
        100.0 * largest / total,
        a.rows[end - 1]
    );
    assert!(
        quiet < 1e-6,
        "standing still before ({quiet} N m per cycle)"
    );
    assert!(a.rows[end - 1] >= 2, "two capsules' rows are in");
    // An instant activation would move the torques by a good part of the
    // total in one cycle; here the largest step is a few per cent of it.
    assert!(total > 1.0, "the constraint did work ({total} N m)");
    assert!(
        largest < 0.1 * total,
        "largest per-cycle step {largest} N m vs total change {total} N m"
    );
    assert!(
        min_distance > 0.05,
        "clearance {min_distance} kept above the safety distance"
    );
}

const WINDOW: usize = 500;

/// Deeper in the zone, once the arm retreats as fast as the sphere comes
/// (the constraint law no longer asks for a push) and the lower levels pull
/// away, a row is released: it stays in the level and its blend weight fades
/// over the blend time (it would blend back in the same way). A release used
/// to drop the row when its weight reached zero and re-enter it at full
/// weight the next cycle, and a live row blocked the posture's projection in
/// full whatever its weight: 7-14 N m in one cycle at each end.
#[test]
fn a_constraint_row_released_and_re_entering_keeps_the_torque_continuous() {
    let a = approach(STOP);
    let s = steps(&a.torques);
    let from = a.entered + WINDOW;
    let changes = (from..STOP)
        .filter(|&k| a.released[k] != a.released[k - 1])
        .count();
    let (k_max, largest) =
        s[from..STOP - 1]
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, 0.0),
                |m, (k, x)| if x > m.1 { (k + from + 1, x) } else { m },
            );
    println!(
        "{changes} releases or re-entries while approaching; largest step {largest:.3} N m at cycle {k_max} ({} -> {} rows)",
        a.rows[k_max - 1],
        a.rows[k_max]
    );
    assert!(changes > 0, "the test exercises a release");
    assert!(largest < 1.0, "largest per-cycle step {largest} N m");
}

/// `PrimitiveState::active` is documented as "constraints: whether any row
/// is active; others: whether enabled", but only constraints and supports
/// ever set it: tasks and postures always report `false`.
#[test]
fn a_task_and_a_posture_report_active_while_enabled() {
    let mut sim = ExactSim::new(&switch_spec(0.05), start(), DT);
    sim.step();
    assert!(
        !sim.c.primitive("left_hand").unwrap().state.active,
        "disabled"
    );
    for name in ["com", "right_hand", "posture"] {
        assert!(
            sim.c.primitive(name).unwrap().state.active,
            "{name} is enabled but reports inactive"
        );
    }
    sim.c.set_enabled("left_hand", true).unwrap();
    sim.step();
    assert!(sim.c.primitive("left_hand").unwrap().state.active);
}
