//! `strata simulator`: the simulated robot as a Zenoh node (the robot
//! protocol), for a controller started with `--backend external`.

use std::time::Duration;

use clap::Args;
use strata_simulator::SimulatorConfig;

use crate::cmd::net::{self, DEFAULT_ENDPOINT, ZenohArgs};
use crate::error::CliError;
use crate::robots::{FoundRobot, RobotArgs};

/// `strata simulator --robot jvrc1`
#[derive(Debug, Args)]
pub struct SimulatorArgs {
    /// Which robot, and where its folder is.
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Simulation and state rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Without a torque command for this long (ms) the simulator holds the
    /// robot itself.
    #[arg(long, default_value_t = 20)]
    pub command_timeout_ms: u64,
    /// Publish only what hardware measures: joints, the base IMU and
    /// sensor-axes wrenches, not the base (for `strata controller
    /// --estimate-base`), with hardware's noise, biases and a 2-step delay
    /// (`SimConfig::with_hardware_sensors`).
    #[arg(long)]
    pub hardware_like: bool,
    /// Stop after this many simulated seconds (default: run until ctrl-c).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Zenoh session (default: connect to the controller on tcp/127.0.0.1:7447).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Runs the node until ctrl-c (or `--seconds`).
pub fn run(args: SimulatorArgs) -> Result<(), CliError> {
    let FoundRobot { id: robot, dir } = args.robot.find()?;
    if !(args.rate.is_finite() && args.rate >= 100.0 && args.rate <= 10_000.0) {
        return Err(CliError::Input(format!(
            "--rate {}: must be between 100 and 10000 Hz",
            args.rate
        )));
    }
    let mut config = SimulatorConfig::new(robot.clone(), dir);
    config.sim.dt = 1.0 / args.rate;
    config.command_timeout = Duration::from_millis(args.command_timeout_ms);
    config.hardware_like = args.hardware_like;
    if args.hardware_like {
        config.sim = config.sim.with_hardware_sensors();
    }
    net::block_on(async move {
        let session = args
            .zenoh
            .open(&[net::ANY_PORT], &[DEFAULT_ENDPOINT])
            .await?;
        let node = strata_simulator::start(session, config)
            .await
            .map_err(|e| CliError::Input(e.to_string()))?;
        eprintln!(
            "strata simulator: robot '{}' publishing strata/{}/state at {} Hz; waiting for commands on strata/{}/command (ctrl-c stops)",
            robot.as_str(),
            robot.as_str(),
            args.rate,
            robot.as_str()
        );
        match args.seconds {
            Some(s) => {
                let dt = 1.0 / args.rate;
                let steps = (s / dt).ceil() as u64;
                tokio::select! {
                    () = net::ctrl_c() => {}
                    () = async {
                        while node.stats().steps < steps {
                            tokio::time::sleep(Duration::from_millis(10)).await;
                        }
                    } => {}
                }
            }
            None => net::ctrl_c().await,
        }
        let stats = node
            .shutdown()
            .map_err(|e| CliError::Service(format!("simulation stopped: {e}")))?;
        eprintln!(
            "strata simulator: {} steps, {} commands applied, {} refused, {} steps held safely, {} late",
            stats.steps,
            stats.commands,
            stats.rejected_commands,
            stats.held_steps,
            stats.late_steps
        );
        Ok(())
    })
}
