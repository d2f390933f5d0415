//! Golden outputs, bit for bit: the safety net under every refactor of the
//! control core (issue 11). Each run drives a controller for a few thousand
//! cycles and folds every output into 64-bit digests (FNV-1a over the exact
//! bit patterns), one per quantity, written at checkpoints:
//!
//! - closed loop with the simulator (1 ms steps) under the reference
//!   hierarchy and under each shipped behaviour, with a hand-goal step, a
//!   task switched off and on again (blends), and an obstacle placed mid-run;
//! - one closed loop with the hand under the impedance and the hybrid laws
//!   (a measured force fed in);
//! - the reference hierarchy open loop over random states (three joint
//!   limits live, a damped hand direction).
//!
//! Digested per cycle: torques, `qdd`, the generalized force, support forces
//! and the flags of the output; every primitive's state (positions,
//! velocities, forces, margins, flags, activations, wrenches, errors, `F*`);
//! every primitive's `J`, `J*`, `Jdot v`, `Lambda`, `Lambda*`; the events;
//! and the simulator's `q`, `v`.
//!
//! A mismatch names the first checkpoint and quantity that moved. A change
//! meant to move a bit says so in its commit and re-records with
//! `STRATA_GOLDEN_RECORD=1 cargo test -p strata-scenario --test golden`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use strata_behaviours::BehaviourSpecExt;
use strata_control::{Controller, Goal, HierarchySpec, Law, Shape};
use strata_model::spatial::Vec3;
use strata_scenario::Robot;
use strata_sim::{SimConfig, Simulator, World};
use strata_testkit::reference;

const CYCLES: usize = 4000;
const CHECKPOINT: usize = 250;
const OPEN_LOOP_STATES: u64 = 300;

/// The quantities digested, in the order of a fixture line.
const QUANTITIES: [&str; 8] = [
    "torque",
    "qdd",
    "generalized_force",
    "support_forces",
    "primitives",
    "jacobians",
    "effective_masses",
    "events",
];

#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn u64(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    fn fs(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.f(x);
        }
    }
    fn b(&mut self, x: bool) {
        self.u64(u64::from(x));
    }
}

/// Digests of one run, one per quantity plus the simulator's trajectory.
struct Digests {
    quantities: [Fnv; QUANTITIES.len()],
    sim: Fnv,
    lines: String,
    lambda: Vec<f64>,
    lambda_star: Vec<f64>,
}

impl Digests {
    fn new() -> Self {
        Digests {
            quantities: [Fnv::new(); QUANTITIES.len()],
            sim: Fnv::new(),
            lines: String::new(),
            lambda: vec![0.0; 36 * 36],
            lambda_star: vec![0.0; 36 * 36],
        }
    }

    fn controller(&mut self, c: &Controller) {
        let out = c.output();
        let [torque, qdd, gforce, support, prims, jacs, masses, events] = &mut self.quantities;
        torque.fs(&out.torque);
        torque.b(out.saturated);
        qdd.fs(&out.qdd);
        gforce.fs(&out.generalized_force);
        support.fs(&out.support_forces);
        support.b(out.unsupported);
        for (i, p) in c.primitives().iter().enumerate() {
            let s = &p.state;
            prims.fs(&s.x);
            prims.fs(&s.xdot);
            prims.u64(s.rows as u64);
            prims.fs(&s.force);
            prims.b(s.active);
            prims.b(s.feasible);
            prims.f(s.margin);
            prims.u64(s.discarded as u64);
            prims.u64(s.released as u64);
            prims.f(s.activation);
            prims.fs(&s.wrench);
            prims.f(s.error);
            prims.fs(&s.fstar);
            prims.b(p.enabled());
            prims.fs(&p.goal_position());
            prims.fs(&p.goal_orientation());
            let j = c.jacobians(i);
            jacs.u64(j.rows as u64);
            jacs.fs(j.jacobian);
            jacs.fs(j.prioritized);
            jacs.fs(j.drift);
            let n = c.effective_masses(i, &mut self.lambda, &mut self.lambda_star);
            masses.fs(&self.lambda[..n * n]);
            masses.fs(&self.lambda_star[..n * n]);
        }
        let ev = c.events();
        for f in &ev.feasibility {
            events.u64(f.primitive as u64);
            events.b(f.feasible);
            events.f(f.margin);
        }
        for a in &ev.activations {
            events.u64(a.primitive as u64);
            events.b(a.active);
        }
        events.u64(u64::MAX);
    }

    fn simulator(&mut self, sim: &Simulator) {
        self.sim.fs(sim.q());
        self.sim.fs(sim.v());
    }

    fn checkpoint(&mut self, run: &str, cycle: usize) {
        let _ = write!(self.lines, "{run} {cycle}");
        for q in &self.quantities {
            let _ = write!(self.lines, " {:016x}", q.0);
        }
        let _ = writeln!(self.lines, " {:016x}", self.sim.0);
    }

    fn note(&mut self, run: &str, cycle: usize, what: &str) {
        let _ = writeln!(self.lines, "{run} {cycle} stopped: {what}");
    }
}

fn robots_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

/// What a closed-loop run does to the controller between cycles.
struct Script {
    /// A goal step of this primitive (position + offset) at `CYCLES / 2`.
    step: Option<(&'static str, [f64; 3])>,
    /// Switched off at `0.6 CYCLES`, on again at `0.8 CYCLES`.
    toggle: Option<&'static str>,
    /// Placed as a world obstacle at `0.7 CYCLES`.
    obstacle: Option<Shape>,
    /// Measured force written with the goal of this primitive every cycle.
    force_on: Option<&'static str>,
}

fn closed_loop(run: &str, robot: &Robot, mut c: Controller, script: &Script, out: &mut String) {
    let mut d = Digests::new();
    let mut sim = Simulator::new(
        &robot.model,
        &robot.collision,
        World::default(),
        SimConfig::default(),
    )
    .unwrap();
    let posture = robot
        .collision
        .standing_configuration(&robot.model)
        .unwrap();
    sim.stand(&posture).unwrap();
    let dt = sim.config().dt;
    for cycle in 0..CYCLES {
        apply_script(&mut c, script, cycle);
        let sensors = sim.sensors();
        if let Err(e) = c.update(&sensors.q, &sensors.v, dt) {
            d.note(run, cycle, &format!("cycle error {e}"));
            break;
        }
        d.controller(&c);
        if let Err(e) = sim.step(&c.output().torque) {
            d.note(run, cycle, &format!("step error {e}"));
            break;
        }
        d.simulator(&sim);
        if (cycle + 1) % CHECKPOINT == 0 {
            d.checkpoint(run, cycle + 1);
        }
    }
    out.push_str(&d.lines);
}

fn apply_script(c: &mut Controller, script: &Script, cycle: usize) {
    if let Some((name, offset)) = script.step
        && cycle == CYCLES / 2
        && let Some(p) = c.primitive(name)
    {
        let g = p.goal_position();
        let goal = Goal {
            position: Some([g[0] + offset[0], g[1] + offset[1], g[2] + offset[2]]),
            ..Goal::default()
        };
        c.set_goal(name, &goal).unwrap();
    }
    if let Some(name) = script.toggle {
        if cycle == CYCLES * 6 / 10 {
            c.set_enabled(name, false).unwrap();
        }
        if cycle == CYCLES * 8 / 10 {
            c.set_enabled(name, true).unwrap();
        }
    }
    if let Some(shape) = &script.obstacle
        && cycle == CYCLES * 7 / 10
    {
        c.set_obstacles(std::slice::from_ref(shape), &[]).unwrap();
    }
    if let Some(name) = script.force_on {
        let t = cycle as f64 * 1e-3;
        let goal = Goal {
            force: Some([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]),
            measured_force: Some([0.0, 0.0, -4.0 - (7.0 * t).sin(), 0.0, 0.0, 0.0]),
            ..Goal::default()
        };
        c.set_goal(name, &goal).unwrap();
    }
}

fn arm_obstacle(c: &Controller) -> Shape {
    let hand = c
        .primitive("right_hand")
        .or_else(|| c.primitive("tool"))
        .map(|p| p.state.x)
        .unwrap_or([0.3, -0.2, 0.9, 0.0, 0.0, 0.0]);
    Shape::Sphere {
        center: Vec3::new(hand[0] + 0.05, hand[1] - 0.12, hand[2]),
        radius: 0.04,
    }
}

fn behaviour_controller(robot: &Robot, name: &str) -> Controller {
    robot.controller(&robot.behaviour(name).unwrap()).unwrap()
}

/// The reach behaviour with the right hand under the hybrid law (z force
/// controlled) and the left hand on, under the impedance law.
fn laws_spec(robot: &Robot) -> HierarchySpec {
    let mut spec = robot.behaviour("reach").unwrap().to_spec().unwrap();
    for level in &mut spec.levels {
        for p in &mut level.primitives {
            match p.name.as_str() {
                "right_hand" => {
                    p.law = Law::Hybrid {
                        force_axes: [false, false, true, false, false, false],
                    }
                }
                "left_hand" => {
                    p.law = Law::Impedance;
                    p.enabled = true;
                    p.gains.inertia = [2.0; 6];
                }
                _ => {}
            }
        }
    }
    spec
}

fn open_loop(robot: &Robot, out: &mut String) {
    let (model, collision) = (&robot.model, &robot.collision);
    let mut c = Controller::new(model.clone(), Some(collision), &reference::hierarchy()).unwrap();
    let (q0, _) = reference::state(model, collision, 0);
    c.set_obstacles(&[reference::obstacle(model, &q0)], &[])
        .unwrap();
    let mut d = Digests::new();
    for seed in 0..OPEN_LOOP_STATES {
        let (q, v) = reference::state(model, collision, seed);
        c.update(&q, &v, 1e-3).unwrap();
        d.controller(&c);
        if (seed + 1) % 100 == 0 {
            d.checkpoint("reference_states", seed as usize + 1);
        }
    }
    out.push_str(&d.lines);
}

fn record_all() -> String {
    let robot = Robot::load(&robots_dir()).unwrap();
    let mut out = String::new();
    open_loop(&robot, &mut out);

    let reference_controller = {
        let mut c = Controller::new(
            robot.model.clone(),
            Some(&robot.collision),
            &reference::hierarchy(),
        )
        .unwrap();
        let q = robot
            .collision
            .standing_configuration(&robot.model)
            .unwrap();
        c.set_obstacles(&[reference::obstacle(&robot.model, &q)], &[])
            .unwrap();
        c
    };
    let script = Script {
        step: Some(("right_hand", [0.03, -0.02, 0.02])),
        toggle: Some("head"),
        obstacle: None,
        force_on: None,
    };
    closed_loop("reference", &robot, reference_controller, &script, &mut out);

    for (name, step, toggle) in [
        ("stand", Some(("hip", [0.0, 0.0, -0.02])), Some("torso")),
        (
            "reach",
            Some(("right_hand", [0.04, -0.03, 0.03])),
            Some("head"),
        ),
        ("drill", Some(("hip", [0.0, 0.0, -0.02])), Some("head")),
        ("reach_beyond_wall", None, Some("hip")),
    ] {
        let c = behaviour_controller(&robot, name);
        let script = Script {
            step,
            toggle,
            obstacle: Some(arm_obstacle(&c)),
            force_on: None,
        };
        closed_loop(name, &robot, c, &script, &mut out);
    }

    let c = Controller::new(
        robot.model.clone(),
        Some(&robot.collision),
        &laws_spec(&robot),
    )
    .unwrap();
    let script = Script {
        step: Some(("left_hand", [0.02, 0.0, 0.02])),
        toggle: None,
        obstacle: None,
        force_on: Some("right_hand"),
    };
    closed_loop("laws", &robot, c, &script, &mut out);
    out
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/golden.txt")
}

#[test]
fn controller_and_simulator_outputs_match_the_recorded_run_bit_for_bit() {
    let now = record_all();
    if std::env::var_os("STRATA_GOLDEN_RECORD").is_some() {
        std::fs::create_dir_all(fixture().parent().unwrap()).unwrap();
        std::fs::write(fixture(), &now).unwrap();
        return;
    }
    let recorded = std::fs::read_to_string(fixture()).unwrap();
    for (line, (want, got)) in recorded.lines().zip(now.lines()).enumerate() {
        if want != got {
            let moved: Vec<&str> = QUANTITIES
                .iter()
                .copied()
                .chain(["simulator"])
                .zip(want.split(' ').skip(2).zip(got.split(' ').skip(2)))
                .filter(|(_, (w, g))| w != g)
                .map(|(q, _)| q)
                .collect();
            panic!(
                "line {}: first difference from the recorded run\n  recorded {want}\n  now      {got}\n  moved: {moved:?}",
                line + 1
            );
        }
    }
    assert_eq!(
        recorded.lines().count(),
        now.lines().count(),
        "the run has a different number of checkpoints than the recording"
    );
}
