//! `strata teleop`: stream targets to a primitive's goal over Zenoh, from
//! the keyboard (one line of keys at a time) or from a script of waypoints.
//!
//! Goals are sent as a continuous stream (`"continuous": true`, at
//! `--rate`): when teleop stops, the controller's watchdog holds the
//! primitive where it is.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use serde::Deserialize;
use strata_schemas::keys::{self, Id};
use strata_schemas::{GoalMsg, PrimitiveStateMsg, from_json_slice};
use tokio::sync::mpsc;

use crate::cmd::net::{self, DEFAULT_ENDPOINT, ZenohArgs};
use crate::error::CliError;

/// `strata teleop --robot jvrc1 --primitive right_hand`
#[derive(Debug, Args)]
pub struct TeleopArgs {
    /// Robot id.
    #[arg(long, default_value = "jvrc1")]
    pub robot: String,
    /// The primitive to drive (a position or pose task).
    #[arg(long, default_value = "right_hand")]
    pub primitive: String,
    /// Keyboard step (m).
    #[arg(long, default_value_t = 0.02)]
    pub step: f64,
    /// Goal stream rate (Hz).
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// A JSON script of waypoints instead of the keyboard:
    /// `{"waypoints":[{"position":[x,y,z],"hold":2.0}, ...]}`
    /// (optional `"orientation":[x,y,z,w]` per waypoint; `hold` in s).
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
    /// Zenoh session (default: connect to tcp/127.0.0.1:7447).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// A teleop script.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Script {
    waypoints: Vec<Waypoint>,
}

/// One target, streamed for `hold` seconds.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Waypoint {
    position: [f64; 3],
    #[serde(default)]
    orientation: Option<[f64; 4]>,
    hold: f64,
}

const HELP: &str = "keys (then Enter): w/s +x/-x, a/d +y/-y, r/f +z/-z; \
`goto X Y Z`; `status`; `q` quits";

fn read_script(path: &PathBuf) -> Result<Script, CliError> {
    let text = std::fs::read(path).map_err(|e| CliError::ReadInput {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let script: Script = from_json_slice(&text).map_err(|e| CliError::InvalidJson {
        path: path.clone(),
        field: e.path.clone(),
        message: e.message.clone(),
    })?;
    for (i, w) in script.waypoints.iter().enumerate() {
        let finite = w
            .position
            .iter()
            .chain(w.orientation.iter().flatten())
            .all(|x| x.is_finite());
        if !(finite && w.hold.is_finite() && w.hold >= 0.0) {
            return Err(CliError::InvalidValue {
                path: path.clone(),
                field: format!("waypoints[{i}]"),
                message: "values must be finite and hold >= 0".into(),
            });
        }
    }
    Ok(script)
}

/// Drives the primitive until `q`, end of input or the end of the script.
pub fn run(args: TeleopArgs) -> Result<(), CliError> {
    let robot = net::robot_id(&args.robot)?;
    let primitive = Id::new(&args.primitive)
        .map_err(|e| CliError::Input(format!("--primitive: {}", e.message)))?;
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 1000.0) {
        return Err(CliError::Input("--rate must be in (0, 1000] Hz".into()));
    }
    if !(args.step.is_finite() && args.step > 0.0 && args.step <= 0.5) {
        return Err(CliError::Input("--step must be in (0, 0.5] m".into()));
    }
    let script = args.script.as_ref().map(read_script).transpose()?;
    net::block_on(async move {
        let session = args
            .zenoh
            .open(&[net::ANY_PORT], &[DEFAULT_ENDPOINT])
            .await?;
        let teleop = Teleop::connect(&session, &robot, &primitive).await?;
        match script {
            Some(s) => teleop.run_script(&s, args.rate).await,
            None => teleop.run_keyboard(args.step, args.rate).await,
        }
    })
}

struct Teleop {
    goal: zenoh::pubsub::Publisher<'static>,
    states: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    state_key: String,
    target: [f64; 3],
    latest: PrimitiveStateMsg,
}

impl Teleop {
    async fn connect(
        session: &zenoh::Session,
        robot: &Id,
        primitive: &Id,
    ) -> Result<Self, CliError> {
        let zerr = |e: zenoh::Error| CliError::Service(format!("zenoh: {e}"));
        let state_key = keys::primitive_state(robot, primitive);
        let states = session.declare_subscriber(&state_key).await.map_err(zerr)?;
        let goal = session
            .declare_publisher(keys::goal(robot, primitive))
            .await
            .map_err(zerr)?;
        eprintln!("teleop: waiting for {state_key} ...");
        let latest = tokio::time::timeout(Duration::from_secs(10), next_state(&states))
            .await
            .map_err(|_| {
                CliError::Service(format!(
                    "no state on {state_key} within 10 s: is a controller for '{}' running with a primitive '{}'?",
                    robot.as_str(),
                    primitive.as_str()
                ))
            })??;
        if latest.position.len() < 3 {
            return Err(CliError::Input(format!(
                "primitive '{}' is a {} with no position to teleoperate",
                latest.name, latest.kind
            )));
        }
        let target = [latest.position[0], latest.position[1], latest.position[2]];
        Ok(Teleop {
            goal,
            states,
            state_key,
            target,
            latest,
        })
    }

    async fn send(&self, orientation: Option<[f64; 4]>) -> Result<(), CliError> {
        let msg = GoalMsg {
            position: Some(self.target),
            orientation,
            continuous: true,
            ..GoalMsg::default()
        };
        let payload = serde_json::to_vec(&msg).expect("goals serialize");
        self.goal
            .put(payload)
            .await
            .map_err(|e| CliError::Service(format!("goal put failed: {e}")))
    }

    /// The newest state received so far (non-blocking).
    fn refresh(&mut self) {
        while let Ok(Some(sample)) = self.states.try_recv() {
            if let Ok(s) = from_json_slice::<PrimitiveStateMsg>(&sample.payload().to_bytes()) {
                self.latest = s;
            }
        }
    }

    fn status(&self) -> String {
        let p = &self.latest.position;
        let err = if p.len() >= 3 {
            let d: f64 = (0..3).map(|i| (p[i] - self.target[i]).powi(2)).sum();
            format!("{:.4} m", d.sqrt())
        } else {
            "-".into()
        };
        format!(
            "t={:.3} target [{:.3} {:.3} {:.3}] error {err} feasible {} margin {:.3}",
            self.latest.stamp,
            self.target[0],
            self.target[1],
            self.target[2],
            self.latest.feasible,
            self.latest.margin
        )
    }

    async fn run_script(mut self, script: &Script, rate: f64) -> Result<(), CliError> {
        let period = Duration::from_secs_f64(1.0 / rate);
        for (i, w) in script.waypoints.iter().enumerate() {
            self.target = w.position;
            let n = ((w.hold * rate).ceil() as u64).max(1);
            let mut tick = tokio::time::interval(period);
            for _ in 0..n {
                tick.tick().await;
                self.send(w.orientation).await?;
            }
            self.refresh();
            println!("waypoint {i}: {}", self.status());
        }
        Ok(())
    }

    async fn run_keyboard(mut self, step: f64, rate: f64) -> Result<(), CliError> {
        eprintln!("teleop {}: {HELP}", self.state_key);
        let (tx, mut lines) = mpsc::channel::<String>(16);
        std::thread::spawn(move || {
            let stdin = std::io::stdin();
            let mut line = String::new();
            while stdin.read_line(&mut line).is_ok_and(|n| n > 0) {
                if tx.blocking_send(std::mem::take(&mut line)).is_err() {
                    break;
                }
            }
        });
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / rate));
        loop {
            tokio::select! {
                _ = tick.tick() => self.send(None).await?,
                line = lines.recv() => {
                    let Some(line) = line else { return Ok(()) };
                    match apply_keys(&mut self.target, line.trim(), step) {
                        Ok(true) => return Ok(()),
                        Ok(false) => {}
                        Err(msg) => eprintln!("{msg}; {HELP}"),
                    }
                    self.refresh();
                    println!("{}", self.status());
                }
            }
        }
    }
}

/// Applies one line of keys to `target`; `Ok(true)` to quit.
fn apply_keys(target: &mut [f64; 3], line: &str, step: f64) -> Result<bool, String> {
    if let Some(rest) = line.strip_prefix("goto") {
        let v: Vec<f64> = rest
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| format!("`goto` needs three numbers, got {rest:?}"))?;
        if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
            return Err(format!("`goto` needs three finite numbers, got {rest:?}"));
        }
        target.copy_from_slice(&v);
        return Ok(false);
    }
    if line == "status" {
        return Ok(false);
    }
    for c in line.chars() {
        let (axis, sign) = match c {
            'w' => (0, 1.0),
            's' => (0, -1.0),
            'a' => (1, 1.0),
            'd' => (1, -1.0),
            'r' => (2, 1.0),
            'f' => (2, -1.0),
            'q' => return Ok(true),
            ' ' => continue,
            other => return Err(format!("unknown key {other:?}")),
        };
        target[axis] += sign * step;
    }
    Ok(false)
}

async fn next_state(
    states: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> Result<PrimitiveStateMsg, CliError> {
    loop {
        let sample = states
            .recv_async()
            .await
            .map_err(|e| CliError::Service(format!("state subscription closed: {e}")))?;
        match from_json_slice::<PrimitiveStateMsg>(&sample.payload().to_bytes()) {
            Ok(s) => return Ok(s),
            Err(e) => eprintln!("teleop: ignoring a malformed state: {}", e.message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::apply_keys;

    #[test]
    fn keys_move_the_target_by_steps_and_goto_sets_it() {
        let mut t = [0.0; 3];
        assert_eq!(apply_keys(&mut t, "wwa r", 0.1), Ok(false));
        assert!(
            (t[0] - 0.2).abs() < 1e-12 && (t[1] - 0.1).abs() < 1e-12 && (t[2] - 0.1).abs() < 1e-12
        );
        assert_eq!(apply_keys(&mut t, "goto 0.3 -0.2 1.0", 0.1), Ok(false));
        assert_eq!(t, [0.3, -0.2, 1.0]);
        assert!(apply_keys(&mut t, "goto 1 2", 0.1).is_err());
        assert!(apply_keys(&mut t, "goto 1 2 inf", 0.1).is_err());
        assert!(apply_keys(&mut t, "x", 0.1).is_err());
        assert_eq!(apply_keys(&mut t, "q", 0.1), Ok(true));
    }
}
