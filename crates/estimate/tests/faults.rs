//! Each fault and its safe behaviour (see `strata_estimate::Fault`), and
//! the inputs that are refused, on JVRC-1 standing in the simulator.

mod common;

use common::*;
use strata_estimate::{Fault, Input, OrientationSource, Settings, Start};

/// Runs `steps` cycles, the sample altered by `alter` (given the sample,
/// its foot forces and the true `q`) before the update;
/// returns the faults seen and adds the errors to `stats`.
fn run_altered(
    rig: &mut Rig,
    est: &strata_estimate::Estimator,
    data: &mut strata_estimate::EstimatorData,
    steps: usize,
    mut alter: impl FnMut(&mut strata_estimate::Sample, &mut [[f64; 3]], &[f64]),
    stats: &mut Stats,
) -> Vec<Fault> {
    let mut seen = Vec::new();
    for _ in 0..steps {
        rig.cycle(0.0);
        let s = rig.hw.read(rig.sim.sensors(), true);
        let mut feet = [[0.0; 3]; 2];
        feet.copy_from_slice(s.foot_forces);
        let mut s = s;
        alter(&mut s, &mut feet, &rig.sim.ground_truth().q);
        s.foot_forces = &feet;
        let faults = est.update(data, &s).unwrap();
        seen.extend(faults.iter());
        let truth = rig.sim.ground_truth();
        stats.add(&errors(data.estimate(), &truth.q, &truth.v));
    }
    seen
}

/// An IMU whose reading stops updating (its stamp frozen): after
/// `imu_timeout` every sample reports `ImuStale`, the orientation comes
/// from the stance soles and stays within the target; when the IMU comes
/// back the gyroscope takes over again without a fault.
#[test]
fn an_imu_that_stops_is_reported_stale_and_the_soles_carry_the_orientation() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut warmup = Stats::default();
    run(&mut rig, &est, &mut data, 1000, 0.0, |_| 0.0, &mut warmup);
    let frozen = rig.hw.read(rig.sim.sensors(), true).imu;
    let mut stats = Stats::default();
    let seen = run_altered(
        &mut rig,
        &est,
        &mut data,
        2000,
        |s, _, _| s.imu = frozen,
        &mut stats,
    );
    let stale = seen
        .iter()
        .filter(|f| matches!(f, Fault::ImuStale { .. }))
        .count();
    println!("{} ({stale} stale samples)", stats.report("IMU frozen 2 s"));
    // Stale from imu_timeout (20 ms) after the freeze on, give or take the
    // sample at exactly 20 ms (floating-point stamps).
    assert!((2000 - 21..=2000 - 19).contains(&stale), "{stale}");
    assert_eq!(data.estimate().orientation_source, OrientationSource::Legs);
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
    // A missing IMU is stale too.
    let seen = run_altered(
        &mut rig,
        &est,
        &mut data,
        10,
        |s, _, _| s.imu = None,
        &mut stats,
    );
    assert_eq!(seen.len(), 10);
    let seen = run_altered(&mut rig, &est, &mut data, 10, |_, _, _| (), &mut stats);
    assert!(seen.is_empty());
    assert_eq!(data.estimate().orientation_source, OrientationSource::Imu);
}

/// A left-foot sensor that reads its range (400 N) for 1 s: `FootSaturated`
/// on every sample, the sole's contact flag held, the estimate carried by
/// the right leg within the targets; a NaN reading is a saturation too.
#[test]
fn a_saturated_foot_sensor_holds_its_contact_and_the_other_leg_carries_the_estimate() {
    let mut rig = Rig::new(hardware_like());
    let settings = Settings {
        force_range: Some(400.0),
        ..Settings::default()
    };
    let (est, mut data) = rig.estimator(settings);
    let mut stats = Stats::default();
    let seen = run_altered(
        &mut rig,
        &est,
        &mut data,
        1000,
        |_, feet, _| feet[0] = [0.0, 0.0, 400.0],
        &mut stats,
    );
    println!("{}", stats.report("left foot saturated 1 s"));
    assert_eq!(seen.len(), 1000);
    assert!(seen.iter().all(|f| *f == Fault::FootSaturated { foot: 0 }));
    assert!(data.estimate().contacts[0], "the contact is held");
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
    let seen = run_altered(
        &mut rig,
        &est,
        &mut data,
        1,
        |_, feet, _| feet[1][2] = f64::NAN,
        &mut stats,
    );
    assert_eq!(seen, [Fault::FootSaturated { foot: 1 }]);
}

/// A sample whose stamp is before (or equal to) the last accepted one is
/// refused with `StampNotIncreasing` and the estimate is unchanged; the
/// next later sample is accepted.
#[test]
fn a_stamp_that_goes_backwards_is_refused_and_the_estimate_held() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut stats = Stats::default();
    run(&mut rig, &est, &mut data, 100, 0.0, |_| 0.0, &mut stats);
    let before = *data.estimate();
    rig.cycle(0.0);
    let mut s = rig.hw.read(rig.sim.sensors(), true);
    let next = s.stamp;
    for stamp in [before.stamp - 0.05, before.stamp] {
        s.stamp = stamp;
        assert_eq!(
            est.update(&mut data, &s),
            Err(Fault::StampNotIncreasing {
                previous: before.stamp,
                stamp
            })
        );
        assert_eq!(*data.estimate(), before);
    }
    s.stamp = next;
    assert!(est.update(&mut data, &s).unwrap().is_empty());
    assert_eq!(data.estimate().stamp, next);
}

/// Contact hysteresis: with JVRC-1's weight `W` (612 N) a sole in contact
/// keeps it down to `0.05 W` and one out of contact needs more than `0.1 W`.
#[test]
fn contact_flags_follow_the_normal_force_with_hysteresis() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let w = rig.model.total_mass() * 9.81;
    let mut stats = Stats::default();
    // Left sole force over successive samples, and the flag expected after each.
    for (fz, expected) in [
        (0.07 * w, true),
        (0.04 * w, false),
        (0.07 * w, false),
        (0.11 * w, true),
    ] {
        run_altered(
            &mut rig,
            &est,
            &mut data,
            1,
            |_, feet, _| feet[0] = [0.0, 0.0, fz],
            &mut stats,
        );
        assert_eq!(data.estimate().contacts[0], expected, "after {fz} N");
    }
}

/// The left sole's moment puts its centre of pressure past the edge
/// margin, on the toe (a foot rolling over): the sole keeps its contact but
/// leaves stance, so its leg is not used; flat again, it is back in stance
/// (restarted anchored) and the errors stay within the targets throughout.
#[test]
fn a_sole_on_its_edge_keeps_contact_but_its_leg_is_unused_until_it_is_flat() {
    static FLAT: [[f64; 3]; 2] = [[0.0; 3]; 2];
    // About 35 N m pitching over about 300 N puts the centre of pressure
    // 0.11 m forward, past 85 % of JVRC-1's 0.0994 m half length.
    static ON_TOE: [[f64; 3]; 2] = [[0.0, -35.0, 0.0], [0.0; 3]];
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut stats = Stats::default();
    for (torques, stance) in [(&FLAT, true), (&ON_TOE, false), (&FLAT, true)] {
        run_altered(
            &mut rig,
            &est,
            &mut data,
            100,
            |s, _, _| s.foot_torques = Some(torques),
            &mut stats,
        );
        let e = data.estimate();
        assert!(e.contacts[0], "the left sole stays in contact");
        assert_eq!(e.stance[..2], [stance, true], "{torques:?}");
    }
    println!("{}", stats.report("left sole on its toe 0.1 s"));
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
}

/// At the start the robot is at rest, so the gyroscope reads its bias:
/// the estimate starts with it rather than learning it over seconds.
#[test]
fn the_gyroscope_bias_starts_at_its_reading_at_rest() {
    let mut rig = Rig::new(hardware_like());
    let (_, data) = rig.estimator(Settings::default());
    let bias = rig.sim.config().noise.gyroscope_bias;
    let e = data.estimate().gyro_bias;
    let error = (0..3).map(|k| (e[k] - bias[k]).powi(2)).sum::<f64>().sqrt();
    let norm = (0..3).map(|k| bias[k].powi(2)).sum::<f64>().sqrt();
    // The reading's noise is 2 mrad/s per axis, against a 14 mrad/s bias
    // that a start at zero would be off by.
    assert!(
        error < 0.5 * norm,
        "bias {e:?} against {bias:?}: {error} rad/s off"
    );
}

/// Without joint velocities (positions differenced) the standing errors
/// still meet the targets.
#[test]
fn joint_positions_alone_meet_the_standing_targets() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut stats = Stats::default();
    run_altered(
        &mut rig,
        &est,
        &mut data,
        5000,
        |s, _, _| s.joint_velocities = None,
        &mut stats,
    );
    println!("{}", stats.report("positions only, 5 s"));
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
}

/// An IMU that gives its orientation: its gravity direction replaces the
/// accelerometer's, its heading (here off by 1 rad, as a unit's own
/// reference is) is ignored: the estimate keeps the soles' heading.
#[test]
fn an_imu_orientation_gives_the_tilt_and_its_heading_is_ignored() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut stats = Stats::default();
    let offset = strata_model::spatial::Mat3::from_quaternion(&axis_angle([0.0, 0.0, 1.0], 1.0));
    let seen = run_altered(
        &mut rig,
        &est,
        &mut data,
        3000,
        |s, _, q| {
            if let Some(imu) = &mut s.imu {
                let truth = strata_model::spatial::Mat3::from_quaternion(&quat(q));
                imu.orientation = Some(offset.mul_mat(&truth).to_quaternion());
            }
        },
        &mut stats,
    );
    println!("{}", stats.report("IMU orientation, 3 s"));
    assert!(seen.is_empty());
    assert!(stats.orientation_deg() < 0.5);
}

/// Refused inputs: wrong sizes, non-finite values, a sample before the
/// start, a start on the ground with no sole loaded.
#[test]
fn malformed_samples_are_refused_with_the_input_named() {
    let mut rig = Rig::new(hardware_like());
    let est =
        strata_estimate::Estimator::new(&rig.model, &rig.collision, Settings::default()).unwrap();
    let mut data = est.data();
    let sensors = rig.sim.sensors().clone();
    let s = rig.hw.read(&sensors, true);
    assert_eq!(est.update(&mut data, &s), Err(Fault::NotStarted));
    let on_ground = Start::OnGround {
        ground_height: 0.0,
        xy: [0.0; 2],
        yaw: 0.0,
    };
    let unloaded = [[0.0; 3]; 2];
    let lifted = strata_estimate::Sample {
        foot_forces: &unloaded,
        ..s
    };
    assert_eq!(
        est.start(&mut data, &lifted, on_ground),
        Err(Fault::NoContactAtStart)
    );
    est.start(&mut data, &s, on_ground).unwrap();
    let short = &s.joint_positions[1..];
    let bad = strata_estimate::Sample {
        joint_positions: short,
        stamp: s.stamp + 1e-3,
        ..s
    };
    assert_eq!(
        est.update(&mut data, &bad),
        Err(Fault::WrongSize {
            input: Input::JointPositions,
            got: est.n_joint_positions() - 1,
            expected: est.n_joint_positions()
        })
    );
    let mut imu = s.imu.unwrap();
    imu.angular_velocity[1] = f64::INFINITY;
    let bad = strata_estimate::Sample {
        imu: Some(imu),
        stamp: s.stamp + 1e-3,
        ..s
    };
    assert_eq!(
        est.update(&mut data, &bad),
        Err(Fault::Invalid { input: Input::Imu })
    );
    assert_eq!(
        est.start(
            &mut data,
            &s,
            Start::Pose([0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 0.5])
        ),
        Err(Fault::Invalid {
            input: Input::StartPose
        })
    );
}

/// A sole whose force drops below `contact_off` for 0.3 s and comes back:
/// its contact breaks and remakes, the sole restarts where the legs put
/// it (it did not move), and the estimate does not jump.
#[test]
fn a_sole_that_unloads_and_reloads_restarts_its_contact_without_a_jump() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut stats = Stats::default();
    run(&mut rig, &est, &mut data, 500, 0.0, |_| 0.0, &mut stats);
    run_altered(
        &mut rig,
        &est,
        &mut data,
        300,
        |_, feet, _| feet[0] = [0.0; 3],
        &mut stats,
    );
    assert!(!data.estimate().contacts[0]);
    run(&mut rig, &est, &mut data, 1000, 0.0, |_| 0.0, &mut stats);
    assert!(data.estimate().contacts[0]);
    println!("{}", stats.report("left sole unloaded 0.3 s"));
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
}
