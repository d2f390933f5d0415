//! `impedance` (paper Eq. 10-11): `reach` with the hand task under the
//! impedance law (stiffness [`STIFFNESS`], apparent inertia [`INERTIA`],
//! critically damped) reading the right wrist's force sensor. The hand
//! holds its pose; the simulator pushes it with [`FORCE`] (a push at the
//! sensor frame's origin, world `+x`) for [`PUSH_DURATION`]; the deflection
//! the simulated hand settles at along the push must be `F / K` within 10 %,
//! and the hand must come back within 5 mm of its goal after the release,
//! while the robot keeps its balance.
//!
//! The law compensates the measured force (Eq. 10: `-J^T f_int` in the
//! torques) and adds it to the spring (Eq. 11), so the hand's apparent
//! stiffness is `K` whatever its operational-space inertia; without the
//! sensor it would be `K Lambda* / M`. The deflection is measured on the
//! simulator's state (the plant, contacts and all), the force the law sees
//! is the sensor's reading with [`FORCE_NOISE`] of noise, filtered at the
//! binding's default cut-off.

use strata_control::WrenchFilterSettings;
use strata_model::spatial::Vec3;
use strata_schemas::{GainsMsg, LawMsg, PerAxis};
use strata_sim::{SimConfig, World, WrenchNoise};

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;
use crate::rig::Rig;

/// Stiffness `K` of the hand (N/m, every axis).
const STIFFNESS: f64 = 400.0;
/// Apparent inertia `M` of the hand (kg).
const INERTIA: f64 = 2.0;
/// The push on the hand (N, world).
const FORCE: [f64; 3] = [10.0, 0.0, 0.0];
/// How long the push lasts (s).
const PUSH_DURATION: f64 = 2.0;
/// Standard deviation of the wrist sensor's force noise (N, each axis).
const FORCE_NOISE: f64 = 0.2;
/// The steady state is the mean over the last this many seconds of the push.
const STEADY_WINDOW: f64 = 0.4;
/// The hand's sensor.
const SENSOR: &str = "right_wrist";

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let damping = 2.0 * (STIFFNESS * INERTIA).sqrt();
    let configure = |c: &mut SimConfig| {
        c.wrench_noise = WrenchNoise {
            force: FORCE_NOISE,
            torque: 0.0,
        };
    };
    let mut hand_name = None;
    let edit = |spec: &mut strata_schemas::BehaviourSpec| {
        hand_name = impedance_hand(spec, damping);
    };
    let mut run = Run::configured(
        "impedance",
        options,
        "reach",
        World::default(),
        edit,
        configure,
    )?;
    let hand = match hand_name {
        Some(h) => h,
        None => return Err(run.unsupported("a hand task (right_hand, hand or left_hand) in reach")),
    };
    run.rig
        .bind_force_sensor(&hand, SENSOR, WrenchFilterSettings::default())?;
    let settle = run.seconds(0.5, 0.3);
    let push = run.seconds(PUSH_DURATION, 1.0);
    let back = run.seconds(1.5, 1.0);
    let frame = hand_frame(&run.rig, &hand);
    run.rig
        .sim
        .schedule_push(&frame, FORCE, [0.0; 3], None, settle, push)?;
    let f = Vec3(FORCE);
    let (magnitude, along) = (f.norm(), f.scale(1.0 / f.norm()));
    let expected = magnitude / STIFFNESS;
    run.panels = vec![
        Panel::new(
            &format!("{hand} deflection along the push"),
            "m",
            &["deflection", "F/K"],
        ),
        Panel::new(
            "force on the hand along the push",
            "N",
            &["applied (sim)", "wrist sensor, filtered"],
        ),
        Panel::new("balance", "m", &["horizontal CoM error"]),
    ];
    run.rig.step()?;
    let goal = run.rig.goal(&hand);
    let plot = |rig: &Rig, panels: &mut [Panel]| {
        let t = rig.time();
        let pushed = t > settle && t <= settle + push;
        let d = (rig.position(&hand) - goal).dot(&along);
        panels[0].push(t, &[d, if pushed { expected } else { 0.0 }]);
        let measured = rig.force_binding(&hand).map_or(f64::NAN, |b| {
            let w = b.filter().value();
            Vec3::new(w[0], w[1], w[2]).dot(&along)
        });
        panels[1].push(t, &[if pushed { magnitude } else { 0.0 }, measured]);
        let com_error = rig
            .controller
            .primitive("com")
            .map_or(f64::NAN, |p| p.state.error);
        panels[2].push(t, &[com_error]);
    };
    run.watch(settle + push - STEADY_WINDOW, plot)?;
    let (mut sum, mut n) = (0.0, 0.0);
    run.until(
        settle + push,
        |rig| {
            sum += (rig.position(&hand) - goal).dot(&along);
            n += 1.0;
            Ok(())
        },
        plot,
    )?;
    let deflection = sum / n;
    run.watch(settle + push + back, plot)?;
    let return_error = (run.rig.position(&hand) - goal).norm();
    let measured = Measured {
        damping,
        push,
        back,
        deflection,
        expected,
        return_error,
    };
    summarize(&mut run, &measured);
    Ok(run.finish())
}

/// Puts the behaviour's hand task under the impedance law with this
/// scenario's gains; its name, or `None` when there is no hand task.
fn impedance_hand(spec: &mut strata_schemas::BehaviourSpec, damping: f64) -> Option<String> {
    let p = spec
        .levels
        .iter_mut()
        .flat_map(|l| l.primitives.iter_mut())
        .find(|p| crate::HAND_PRIMITIVES.contains(&p.name.as_str()))?;
    p.law = LawMsg::Impedance;
    p.gains = GainsMsg {
        stiffness: Some(PerAxis::Uniform(STIFFNESS)),
        damping: Some(PerAxis::Uniform(damping)),
        inertia: Some(PerAxis::Uniform(INERTIA)),
        max_force: Some(None),
        ..GainsMsg::default()
    };
    Some(p.name.clone())
}

/// What the run measured, for the summary.
struct Measured {
    damping: f64,
    push: f64,
    back: f64,
    deflection: f64,
    expected: f64,
    return_error: f64,
}

/// The figures and checks of the summary.
fn summarize(run: &mut Run, m: &Measured) {
    let magnitude = Vec3(FORCE).norm();
    let max_com_error = run.panels[2].series[0].max_from_zero();
    let faults = run.rig.sensor_faults.len();
    let s = &mut run.summary;
    s.final_task_error = Some(m.return_error);
    s.max_task_error = Some(run.panels[0].series[0].max_from_zero());
    s.figure("stiffness", STIFFNESS);
    s.figure("inertia", INERTIA);
    s.figure("damping", m.damping);
    s.figure("applied_force", magnitude);
    s.figure("applied_force_vector", FORCE);
    s.figure("push_duration", m.push);
    s.figure("deflection", m.deflection);
    s.figure("expected_deflection", m.expected);
    s.figure(
        "deflection_error_fraction",
        (m.deflection - m.expected) / m.expected,
    );
    s.figure("return_error", m.return_error);
    s.figure("sensor", SENSOR);
    s.figure("sensor_force_noise", FORCE_NOISE);
    s.figure("filter_cutoff_hz", WrenchFilterSettings::default().cutoff);
    s.figure("sensor_faults", faults);
    s.figure("max_com_error", max_com_error);
    s.check(
        "deflection is F/K within 10 %",
        (m.deflection - m.expected).abs() < 0.1 * m.expected,
        format!(
            "{:.2} mm against F/K = {:.2} mm",
            1e3 * m.deflection,
            1e3 * m.expected
        ),
    );
    s.check(
        "the hand returned within 5 mm",
        m.return_error < 0.005,
        format!(
            "{:.2} mm from its goal {:.1} s after the release",
            1e3 * m.return_error,
            m.back
        ),
    );
    s.check(
        "the sensor never failed",
        faults == 0,
        format!("{faults} fall-backs to holding position"),
    );
    s.check(
        "balance kept",
        max_com_error < 0.02,
        format!("largest CoM error {:.1} mm", 1e3 * max_com_error),
    );
}

/// The frame of a hand task (where the push is applied).
fn hand_frame(rig: &Rig, hand: &str) -> String {
    match rig.controller.primitive(hand).map(|p| &p.kind) {
        Some(
            strata_control::PrimitiveKind::Position { frame, .. }
            | strata_control::PrimitiveKind::Pose { frame, .. },
        ) => frame.clone(),
        _ => hand.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::Length;
    use strata_control::SensorFault;

    /// The wrist sensor drops out of the robot state mid-run (the simulator
    /// unmounts it): the hand task reports the fault once, on the cycle it
    /// is seen, and holds where it was.
    #[test]
    fn a_wrist_sensor_that_drops_out_makes_the_hand_hold_and_is_reported_once() {
        let mut options =
            ScenarioOptions::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots"));
        options.length = Length::Short;
        let damping = 2.0 * (STIFFNESS * INERTIA).sqrt();
        let mut run = Run::edited("impedance", &options, "reach", World::default(), |spec| {
            impedance_hand(spec, damping);
        })
        .unwrap();
        run.rig
            .bind_force_sensor("right_hand", SENSOR, WrenchFilterSettings::default())
            .unwrap();
        run.watch(0.3, |_, _| {}).unwrap();
        assert!(run.rig.sensor_faults.is_empty());
        run.rig.sim.set_force_sensors(&[]).unwrap();
        run.watch(0.31, |_, _| {}).unwrap();
        let held = run.rig.goal("right_hand");
        run.watch(0.8, |_, _| {}).unwrap();
        let faults = &run.rig.sensor_faults;
        assert_eq!(faults.len(), 1, "{faults:?}");
        let (at, primitive, fault) = &faults[0];
        assert_eq!(primitive, "right_hand");
        assert_eq!(*fault, SensorFault::Missing);
        assert!((*at - 0.3).abs() < 2e-3, "reported at {at}");
        let drift = (run.rig.position("right_hand") - held).norm();
        assert!(drift < 1e-3, "the hand held within {drift:.2e} m");
        assert_eq!(
            run.rig.force_binding("right_hand").and_then(|b| b.fault()),
            Some(SensorFault::Missing)
        );
    }
}
