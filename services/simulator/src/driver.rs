//! The stepping thread and the command mailbox.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use strata_behaviours::ModelCheck;
use strata_model::spatial::Vec3;
use strata_model::{Data, FrameId, Model, RobotCollision};
use strata_schemas::{
    CommandMode, CommandMsg, ContactForceMsg, ImuMsg, RobotStateMsg, WrenchAxes, from_json_slice,
};
use strata_sim::{Simulator, StandingController, StandingGains};
use zenoh::Wait;
use zenoh::sample::Sample;

use crate::Counters;

/// The latest valid command and when it arrived.
pub(crate) struct Received {
    mode: CommandMode,
    tau: Vec<f64>,
    at: Instant,
}

/// Written by the Zenoh callback, read by the stepping thread: only the
/// newest command matters, so one slot suffices.
pub(crate) type Mailbox = Arc<Mutex<Option<Received>>>;

pub(crate) fn command_channel() -> (Mailbox, Mailbox) {
    let slot: Mailbox = Arc::new(Mutex::new(None));
    (slot.clone(), slot)
}

/// Parses, validates and posts each command; refused ones are counted.
pub(crate) fn command_callback(
    model: Arc<Model>,
    mailbox: Mailbox,
    counters: Arc<Counters>,
) -> impl Fn(Sample) + Send + Sync + 'static {
    move |sample: Sample| {
        let bytes = sample.payload().to_bytes();
        let parsed =
            from_json_slice::<CommandMsg>(&bytes).and_then(|c| c.validate(&model).map(|()| c));
        match parsed {
            Ok(c) => {
                counters.commands.fetch_add(1, Ordering::Relaxed);
                let received = Received {
                    mode: c.mode,
                    tau: c.tau,
                    at: Instant::now(),
                };
                if let Ok(mut slot) = mailbox.lock() {
                    *slot = Some(received);
                }
            }
            Err(e) => {
                counters.rejected_commands.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(code = e.code, path = %e.path, "command refused: {}", e.message);
            }
        }
    }
}

pub(crate) struct Driver {
    pub model: Arc<Model>,
    pub collision: RobotCollision,
    pub sim: Simulator,
    pub commands: Mailbox,
    pub publisher: zenoh::pubsub::Publisher<'static>,
    pub counters: Arc<Counters>,
    pub stop: Arc<AtomicBool>,
    pub command_timeout: Duration,
    pub real_time: bool,
    /// Publish hardware-shaped states (no base; sensor-axes wrenches).
    pub hardware_like: bool,
    /// Frames placed by forward kinematics, for the force sensors' axes.
    pub frames: Data,
    /// The force sensors' frames.
    pub sensor_frames: Vec<FrameId>,
}

impl Driver {
    /// Steps until stopped; `Err` when the simulation diverged.
    pub fn run(mut self) -> Result<(), String> {
        let dt = self.sim.config().dt;
        let period = Duration::from_secs_f64(dt);
        let na = self.sim.n_actuated();
        let mut tau = vec![0.0; na];
        let mut hold: Option<StandingController> = None;
        let mut last_command: Option<Instant> = None;
        let mut next = Instant::now();
        self.publish_state()?;
        while !self.stop.load(Ordering::Relaxed) {
            if self.real_time {
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                } else if now - next > period {
                    self.counters.late_steps.fetch_add(1, Ordering::Relaxed);
                    next = now;
                }
                next += period;
            }
            let fresh = self.take_command(&mut tau, &mut last_command);
            let commanded =
                fresh && last_command.is_some_and(|t| t.elapsed() <= self.command_timeout);
            if commanded {
                hold = None;
            } else {
                let controller = match hold.as_mut() {
                    Some(c) => c,
                    None => hold.insert(self.hold_here()?),
                };
                let state = self.sim.state();
                controller.compute(&self.model, state.q, state.v, &mut tau);
                self.counters.held_steps.fetch_add(1, Ordering::Relaxed);
            }
            self.sim.step(&tau).map_err(|e| e.to_string())?;
            self.counters.steps.fetch_add(1, Ordering::Relaxed);
            self.publish_state()?;
        }
        Ok(())
    }

    /// Copies the newest torque command into `tau`; `false` when there is
    /// none, it asks for damping, or it is older than the timeout.
    fn take_command(&self, tau: &mut [f64], last: &mut Option<Instant>) -> bool {
        let Ok(slot) = self.commands.lock() else {
            return false;
        };
        let Some(c) = slot.as_ref() else {
            return false;
        };
        *last = Some(c.at);
        if c.mode != CommandMode::Torque || c.at.elapsed() > self.command_timeout {
            return false;
        }
        tau.copy_from_slice(&c.tau);
        true
    }

    /// The safe hold: the standing controller around the current posture.
    fn hold_here(&self) -> Result<StandingController, String> {
        StandingController::new(
            &self.model,
            &self.collision,
            self.sim.q(),
            StandingGains::default(),
        )
        .map_err(|e| e.to_string())
    }

    fn publish_state(&mut self) -> Result<(), String> {
        let msg = if self.hardware_like {
            self.hardware_state()
        } else {
            self.full_state()
        };
        let payload = serde_json::to_vec(&msg).map_err(|e| e.to_string())?;
        self.publisher
            .put(payload)
            .wait()
            .map_err(|e| format!("state publication failed: {e}"))
    }

    /// What the simulator knows: the base too, every wrench in world axes.
    fn full_state(&self) -> RobotStateMsg {
        let sensors = self.sim.sensors();
        let soles = sensors.feet.iter().map(|f| (f.force, f.torque));
        let wrists = sensors.wrenches.iter().map(|w| (w.force, w.torque));
        let contact_forces = soles
            .zip(self.sim.foot_names())
            .chain(wrists.zip(self.sim.force_sensor_names()))
            .map(|((f, m), name)| wrench(name, f, m, WrenchAxes::World))
            .collect();
        RobotStateMsg {
            stamp: sensors.time,
            q: sensors.q.clone(),
            v: sensors.v.clone(),
            contact_forces,
            dof_names: Some(self.model.dof_names.clone()),
            imu: None,
        }
    }

    /// What hardware measures (`--hardware-like`): the joints and their
    /// rates, the base IMU, each sole's wrench in the sole's axes (the
    /// simulator's [`strata_sim::Sensors::feet_local`]) and each force
    /// sensor's in its frame's axes (rotated by the frame's orientation in
    /// the simulator's configuration); not the base.
    fn hardware_state(&mut self) -> RobotStateMsg {
        let sensors = self.sim.sensors();
        strata_model::frames_forward_kinematics(&self.model, &mut self.frames, &sensors.q);
        let local = |frame: FrameId, v: [f64; 3]| {
            self.frames.world_from_frame[frame.0]
                .rotation
                .tr_mul_vec(&Vec3(v))
                .0
        };
        let mut contact_forces = Vec::new();
        for (w, name) in sensors.feet_local.iter().zip(self.sim.foot_names()) {
            contact_forces.push(wrench(name, w.force, w.torque, WrenchAxes::Sensor));
        }
        let wrists = sensors.wrenches.iter().map(|w| (w.force, w.torque));
        for (((f, m), name), frame) in wrists
            .zip(self.sim.force_sensor_names())
            .zip(&self.sensor_frames)
        {
            contact_forces.push(wrench(
                name,
                local(*frame, f),
                local(*frame, m),
                WrenchAxes::Sensor,
            ));
        }
        RobotStateMsg {
            stamp: sensors.time,
            q: sensors.q[7..].to_vec(),
            v: sensors.v[6..].to_vec(),
            contact_forces,
            dof_names: Some(self.model.dof_names.clone()),
            imu: Some(ImuMsg {
                stamp: None,
                orientation: None,
                angular_velocity: sensors.imu.angular_velocity,
                linear_acceleration: sensors.imu.linear_acceleration,
            }),
        }
    }
}

/// One measured wrench of the robot protocol.
fn wrench(name: &str, force: [f64; 3], torque: [f64; 3], axes: WrenchAxes) -> ContactForceMsg {
    let ([fx, fy, fz], [mx, my, mz]) = (force, torque);
    ContactForceMsg {
        name: name.to_string(),
        wrench: [fx, fy, fz, mx, my, mz],
        stamp: None,
        axes,
    }
}
