//! `strata controller`, `strata supervisor` and `strata up`: the services,
//! separately (multi-process, or on several hosts with a Zenoh router) or
//! all in one process with the simulated robot.

use std::collections::BTreeMap;
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, ValueEnum};
use strata_behaviours::{BehaviourSpecExt, LoadError, behaviour_path, read_behaviour};
use strata_controller::{
    Backend, Clock, ControllerConfig, ControllerHandle, FaultDrill, RecordConfig,
};
use strata_model::robot::{Base, RobotManifest, urdf_path};
use strata_schemas::keys::{self, Id, PrimitiveTopic};
use strata_schemas::{BehaviourSpec, PrimitiveStateMsg, from_json_slice};
use strata_sim::SimConfig;
use strata_supervisor::{SupervisorConfig, SupervisorHandle, TlsIdentity};

use crate::cmd::net::{self, DEFAULT_ENDPOINT, ZenohArgs};
use crate::cmd::replay::GIT_REVISION;
use crate::cmd::view::{LiveView, ViewArgs};
use crate::error::CliError;
use crate::robots::{FoundRobot, RobotArgs, robots_dir_of, user_dir};

/// Where the robot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// The simulated robot, stepped by the control loop in real time.
    Sim,
    /// A robot (or `strata simulator`) speaking the robot protocol on Zenoh.
    External,
}

/// What the controller runs.
#[derive(Debug, Args)]
pub struct ControllerArgs {
    /// Which robot, and where its folder is.
    #[command(flatten)]
    pub robot: RobotArgs,
    /// The behaviour to start with: a name in the robot folder's
    /// `behaviours/` or a JSON file.
    #[arg(long, default_value = "stand")]
    pub behaviour: String,
    /// Control rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Rate of the primitive state publications (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub publish_rate: f64,
    /// Run the control loop under SCHED_FIFO at this priority (1-99; Linux,
    /// needs CAP_SYS_NICE or an rtprio limit). Without it, the normal scheduler.
    #[arg(long, value_name = "PRIORITY", value_parser = clap::value_parser!(u8).range(1..=99))]
    pub rt_priority: Option<u8>,
    /// Rehearse a failure of the control loop: `panic:N` makes cycle N
    /// panic, `stall:N` hangs it. The robot gets its final damping command,
    /// the controller's `alive` token goes, a down event says why and the
    /// process exits 1: what a real failure gets. For drills with the robot
    /// on its stand, and for tests.
    #[arg(long, value_name = "panic:CYCLE|stall:CYCLE")]
    pub fault_drill: Option<FaultDrill>,
    /// Record the run to this MCAP file: every input the controller
    /// consumed, at the cycle it consumed it, and every output (`strata
    /// replay FILE` runs it again and compares).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Estimate the floating base from the joints, the base IMU and the
    /// sole forces (a robot that does not measure its base): the external
    /// backend takes hardware-shaped states (joints alone, `imu`,
    /// sensor-axes sole wrenches); the in-process simulator is read as
    /// hardware would be. The estimate is in the telemetry.
    #[arg(long)]
    pub estimate_base: bool,
}

impl ControllerArgs {
    fn config(&self, backend: Backend) -> Result<ControllerConfig, CliError> {
        let FoundRobot { id, dir } = self.robot.find()?;
        let behaviour = load_behaviour(&dir, &self.behaviour)?;
        let record = self.record.as_ref().map(|path| RecordConfig {
            path: path.clone(),
            behaviour_files: vec![behaviour_file(&dir, &self.behaviour)],
            options: BTreeMap::from([(
                "command".to_string(),
                std::env::args().collect::<Vec<_>>().join(" "),
            )]),
            git_revision: GIT_REVISION.to_string(),
        });
        let mut config = ControllerConfig::new(id, dir, behaviour);
        config.record = record;
        config.rate = self.rate;
        config.publish_rate = self.publish_rate.min(self.rate);
        config.realtime_priority = self.rt_priority;
        config.fault_drill = self.fault_drill;
        config.estimate_base = self.estimate_base;
        config.backend = backend;
        config
            .validate()
            .map_err(|e| CliError::Input(e.to_string()))?;
        Ok(config)
    }
}

/// `strata controller`
#[derive(Debug, Args)]
pub struct ControllerCmd {
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Where the robot is.
    #[arg(long, value_enum, default_value = "sim")]
    pub backend: BackendArg,
    /// Zenoh session (default: listen on tcp/127.0.0.1:7447).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `strata supervisor`
#[derive(Debug, Args)]
pub struct SupervisorCmd {
    /// Folder of the robot folders (URDFs and behaviour libraries) [default:
    /// the first of `$STRATA_ROBOTS`, `./robots`, the folders beside the
    /// executable, the shipped robots].
    #[arg(long, value_name = "DIR")]
    pub robots: Option<PathBuf>,
    /// HTTP address (loopback by default).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,
    /// HTTPS, or plain HTTP beyond loopback.
    #[command(flatten)]
    pub https: HttpsArgs,
    /// Require the token on read routes too.
    #[arg(long)]
    pub closed_reads: bool,
    /// Where behaviours added over HTTP are kept.
    #[command(flatten)]
    pub state: StateArgs,
    /// Zenoh session (default: connect to tcp/127.0.0.1:7447).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `strata up`
#[derive(Debug, Args)]
pub struct UpCmd {
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// HTTP address of the supervisor.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,
    /// HTTPS, or plain HTTP beyond loopback.
    #[command(flatten)]
    pub https: HttpsArgs,
    /// Stop after this many seconds (default: run until ctrl-c).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The Rerun view.
    #[command(flatten)]
    pub view: ViewArgs,
    /// Where behaviours added over HTTP are kept.
    #[command(flatten)]
    pub state: StateArgs,
    /// Zenoh session (default: listen on tcp/127.0.0.1:7447).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// The file of a behaviour given by name (`<robot_dir>/behaviours/<name>.json`) or path.
fn behaviour_file(robot_dir: &Path, name_or_path: &str) -> PathBuf {
    let as_path = PathBuf::from(name_or_path);
    if as_path.extension().is_some_and(|e| e == "json") || as_path.is_file() {
        as_path
    } else {
        behaviour_path(robot_dir, name_or_path)
    }
}

/// A behaviour by name (`<robot_dir>/behaviours/<name>.json`) or path.
pub fn load_behaviour(robot_dir: &Path, name_or_path: &str) -> Result<BehaviourSpec, CliError> {
    let path = behaviour_file(robot_dir, name_or_path);
    let spec = read_behaviour(&path).map_err(|e| match e {
        LoadError::Read { path, source } => CliError::ReadInput {
            path,
            message: source.to_string(),
        },
        LoadError::Parse { path, source } => CliError::InvalidJson {
            path,
            field: source.path,
            message: source.message,
        },
    })?;
    spec.to_spec().map_err(|e| CliError::InvalidValue {
        path: path.clone(),
        field: e.path.clone(),
        message: e.message.clone(),
    })?;
    Ok(spec)
}

/// The in-process simulator; with `hardware`, its sensors are hardware's
/// (noise, biases, delay) for the base estimator to read.
fn in_process(hardware: bool) -> Backend {
    let sim = SimConfig::default();
    Backend::InProcess {
        sim: if hardware {
            sim.with_hardware_sensors()
        } else {
            sim
        },
        clock: Clock::RealTime,
    }
}

async fn start_controller(
    session: &zenoh::Session,
    config: ControllerConfig,
) -> Result<ControllerHandle, CliError> {
    strata_controller::start(session.clone(), config)
        .await
        .map_err(|e| CliError::Service(format!("controller: {e}")))
}

/// `--state-dir DIR`: where the supervisor keeps the behaviours added over
/// HTTP.
#[derive(Debug, Args)]
pub struct StateArgs {
    /// Folder for the behaviours added over HTTP (`behaviours/<robot>/*.json`),
    /// loaded again at the next start [default: `$XDG_DATA_HOME/strata`, or
    /// `~/.local/share/strata`].
    #[arg(long, value_name = "DIR")]
    pub state_dir: Option<PathBuf>,
}

impl StateArgs {
    /// The folder given, else the user's data folder.
    fn dir(&self) -> Option<PathBuf> {
        self.state_dir
            .clone()
            .or_else(|| user_dir("XDG_DATA_HOME", ".local/share"))
    }
}

/// The supervisor's HTTPS: its certificate and key, or plain HTTP on an
/// address other than loopback.
#[derive(Debug, Args)]
pub struct HttpsArgs {
    /// Serve HTTPS with this certificate chain (PEM, leaf first; `strata
    /// deploy init` writes https.pem) [default beyond loopback: the
    /// https.pem beside --zenoh-config's file].
    #[arg(long, value_name = "FILE", requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// The certificate's private key (PEM) [default beyond loopback: the
    /// https.key beside --zenoh-config's file].
    #[arg(long, value_name = "FILE", requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Serve plain HTTP on an address other than loopback: the bearer token
    /// and every request cross the network readable by anyone on it.
    #[arg(long, conflicts_with = "tls_cert")]
    pub insecure_http: bool,
}

impl HttpsArgs {
    /// The identity to serve HTTPS with on `http`: the one given; beyond
    /// loopback, else the deployment's (`https.pem`, `https.key` in the
    /// folder of the Zenoh configuration `zenoh_config`); else plain HTTP,
    /// refused beyond loopback without --insecure-http, since the token
    /// would travel in clear text.
    fn identity(
        &self,
        http: SocketAddr,
        zenoh_config: Option<&Path>,
    ) -> Result<Option<TlsIdentity>, CliError> {
        if let (Some(cert), Some(key)) = (&self.tls_cert, &self.tls_key) {
            return Ok(Some(TlsIdentity {
                cert: cert.clone(),
                key: key.clone(),
            }));
        }
        if http.ip().is_loopback() || self.insecure_http {
            return Ok(None);
        }
        let deployed = zenoh_config.and_then(Path::parent).map(|dir| TlsIdentity {
            cert: dir.join("https.pem"),
            key: dir.join("https.key"),
        });
        match deployed {
            Some(identity) if identity.cert.is_file() && identity.key.is_file() => {
                Ok(Some(identity))
            }
            _ => Err(CliError::Input(format!(
                "--http {http}: beyond loopback the supervisor serves HTTPS, so that its bearer token \
                 does not cross the network in clear text: give --tls-cert and --tls-key (`strata deploy \
                 init` writes https.pem and https.key; with --zenoh-config FILE they are taken from \
                 FILE's folder), or --insecure-http to serve plain HTTP anyway"
            ))),
        }
    }
}

/// `http` or `https`, for the addresses printed.
fn scheme(tls: &Option<TlsIdentity>) -> &'static str {
    if tls.is_some() { "https" } else { "http" }
}

async fn start_supervisor(
    session: &zenoh::Session,
    robots: &Path,
    http: SocketAddr,
    tls: Option<TlsIdentity>,
    closed_reads: bool,
    state: &StateArgs,
) -> Result<SupervisorHandle, CliError> {
    let config = SupervisorConfig {
        robots_dir: robots.to_path_buf(),
        bind: http,
        tls,
        open_reads: !closed_reads,
        state_dir: state.dir(),
        ..SupervisorConfig::from_env()
    };
    strata_supervisor::start(session.clone(), config)
        .await
        .map_err(|e| CliError::Service(format!("supervisor: {e}")))
}

fn print_token(sup: &SupervisorHandle) {
    if std::env::var(strata_supervisor::TOKEN_ENV).is_ok_and(|t| !t.is_empty()) {
        eprintln!("  token       from ${}", strata_supervisor::TOKEN_ENV);
    } else {
        eprintln!(
            "  token       {} (set ${} to choose one)",
            sup.token(),
            strata_supervisor::TOKEN_ENV
        );
    }
}

/// Runs the controller until ctrl-c.
pub fn run_controller(args: ControllerCmd) -> Result<(), CliError> {
    let backend = match args.backend {
        BackendArg::Sim => in_process(args.controller.estimate_base),
        BackendArg::External => Backend::External,
    };
    let config = args.controller.config(backend)?;
    net::block_on(async move {
        let session = args.zenoh.open(&[DEFAULT_ENDPOINT], &[]).await?;
        let robot = config.robot.clone();
        let behaviour = config.behaviour.name.clone();
        let controller = start_controller(&session, config).await?;
        eprintln!(
            "strata controller: robot '{}' running '{behaviour}' at {} Hz, {} (keys strata/{}/...; ctrl-c stops)",
            robot.as_str(),
            args.controller.rate,
            controller.scheduling(),
            robot.as_str()
        );
        if let Some(file) = &args.controller.record {
            eprintln!("  recording to {}", file.display());
        }
        tokio::select! {
            () = net::ctrl_c() => {}
            reason = controller.failed() => return Err(loop_died(controller, reason).await),
        }
        eprintln!("{}", controller.shutdown().await);
        Ok(())
    })
}

/// The error of a controller whose loop died (the damping command, the
/// down event and the withdrawn token are already out): exit non-zero with
/// the reason.
async fn loop_died(controller: ControllerHandle, reason: String) -> CliError {
    eprintln!("{}", controller.shutdown().await);
    CliError::Service(format!("controller: the control loop died: {reason}"))
}

/// Runs the supervisor until ctrl-c.
pub fn run_supervisor(args: SupervisorCmd) -> Result<(), CliError> {
    let tls = args
        .https
        .identity(args.http, args.zenoh.config.as_deref())?;
    let scheme = scheme(&tls);
    net::block_on(async move {
        let session = args
            .zenoh
            .open(&[net::ANY_PORT], &[DEFAULT_ENDPOINT])
            .await?;
        let robots = match args.robots {
            Some(dir) => dir,
            None => crate::robots::default_robots_dir()?,
        };
        let sup = start_supervisor(
            &session,
            &robots,
            args.http,
            tls,
            args.closed_reads,
            &args.state,
        )
        .await?;
        eprintln!(
            "strata supervisor: {scheme}://{} (ctrl-c stops)",
            sup.local_addr()
        );
        eprintln!("  console     {scheme}://{}/", sup.local_addr());
        print_token(&sup);
        net::ctrl_c().await;
        sup.shutdown().await;
        Ok(())
    })
}

/// The hand task of the robot's `reach` behaviour that `strata teleop`
/// drives (`right_hand`, else `hand`, else `left_hand`), if it has one.
fn reach_hand(robot_dir: &Path) -> Option<String> {
    let reach = read_behaviour(&behaviour_path(robot_dir, "reach")).ok()?;
    let names: Vec<&str> = reach
        .levels
        .iter()
        .flat_map(|l| &l.primitives)
        .map(|p| p.name.as_str())
        .collect();
    strata_scenario::HAND_PRIMITIVES
        .into_iter()
        .find(|h| names.contains(h))
        .map(String::from)
}

/// Runs the simulated robot, its controller and the supervisor in one
/// process until ctrl-c (or `--seconds`).
pub fn run_up(args: UpCmd) -> Result<(), CliError> {
    let tls = args
        .https
        .identity(args.http, args.zenoh.config.as_deref())?;
    let scheme = scheme(&tls);
    let config = args
        .controller
        .config(in_process(args.controller.estimate_base))?;
    net::block_on(async move {
        let session = args.zenoh.open(&[DEFAULT_ENDPOINT], &[]).await?;
        let robot = config.robot.clone();
        let behaviour = config.behaviour.name.clone();
        let robot_dir = config.robot_dir.clone();
        let view = LiveView::start(&args.view, &session, &robot, &robot_dir).await?;
        let controller = start_controller(&session, config).await?;
        let robots = robots_dir_of(&robot_dir);
        let sup =
            match start_supervisor(&session, &robots, args.http, tls, false, &args.state).await {
                Ok(s) => s,
                Err(e) => {
                    controller.shutdown().await;
                    return Err(e);
                }
            };
        let endpoints = if args.zenoh.listen.is_empty() && args.zenoh.config.is_none() {
            DEFAULT_ENDPOINT.to_string()
        } else {
            args.zenoh.listen.join(", ")
        };
        let r = robot.as_str();
        let floating = RobotManifest::for_urdf(&urdf_path(&robot_dir, r))
            .map_err(|e| CliError::Input(e.to_string()))?
            .base
            == Base::Floating;
        let pose = if floating { "standing" } else { "fixed base" };
        eprintln!("strata up: simulated '{r}' ({pose}), behaviour '{behaviour}'");
        eprintln!("  console     {scheme}://{}/", sup.local_addr());
        eprintln!(
            "  http        {scheme}://{}/v1/robots  (API: /openapi.json)",
            sup.local_addr()
        );
        print_token(&sup);
        if let Some(dir) = args.state.dir() {
            eprintln!(
                "  state       {}  (behaviours added over HTTP)",
                dir.display()
            );
        }
        eprintln!("  zenoh       {endpoints}  (keys strata/{r}/...)");
        eprintln!(
            "  loop        {} Hz, {}",
            args.controller.rate,
            controller.scheduling()
        );
        if let Some(hand) = reach_hand(&robot_dir) {
            eprintln!(
                "  teleop      strata teleop --robot {r} --primitive {hand}  (after activating `reach`)"
            );
        }
        eprintln!("  watch       strata watch --robot {r} primitives");
        if let Some(file) = &args.controller.record {
            let f = file.display();
            eprintln!("  record      {f}  (strata replay {f} runs it again)");
        }
        if view.active() {
            eprintln!("  rerun       streaming the view (robot, targets, ellipsoids, margins)");
        } else {
            eprintln!(
                "  rerun       add --rerun (a viewer) or --rerun-save FILE.rrd for the live view"
            );
        }
        eprintln!("  ctrl-c stops");
        let status = status_line(&session, &controller, &robot, &view, floating);
        let failed = controller.failed();
        let died = match args.seconds {
            Some(s) => {
                tokio::select! {
                    () = net::ctrl_c() => None,
                    () = tokio::time::sleep(Duration::from_secs_f64(s.max(0.0))) => None,
                    r = status => { r?; None }
                    reason = failed => Some(reason),
                }
            }
            None => {
                tokio::select! {
                    () = net::ctrl_c() => None,
                    r = status => { r?; None }
                    reason = failed => Some(reason),
                }
            }
        };
        eprintln!();
        if let Some(reason) = died {
            sup.shutdown().await;
            view.shutdown().await;
            return Err(loop_died(controller, reason).await);
        }
        sup.shutdown().await;
        eprintln!("{}", controller.shutdown().await);
        view.shutdown().await;
        Ok(())
    })
}

/// Prints one refreshed line: cycle time, feasibility, balance.
async fn status_line(
    session: &zenoh::Session,
    controller: &ControllerHandle,
    robot: &Id,
    view: &LiveView,
    floating: bool,
) -> Result<(), CliError> {
    // A ring, not a bounded queue: this session is the controller's, whose
    // drain thread would wait for room in a full queue (local delivery).
    let states = session
        .declare_subscriber(keys::every_primitive(robot, PrimitiveTopic::State))
        .with(zenoh::handlers::RingChannel::new(256))
        .await
        .map_err(|e| CliError::Service(format!("zenoh: {e}")))?;
    let mut feasible: BTreeMap<String, bool> = BTreeMap::new();
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    let mut pose = tokio::time::interval(Duration::from_millis(33));
    let start_height = controller.robot_state().map(|s| s.q[2]);
    loop {
        tokio::select! {
            s = states.recv_async() => {
                let Ok(s) = s else { return Ok(()) };
                if let Ok(m) = from_json_slice::<PrimitiveStateMsg>(&s.payload().to_bytes()) {
                    feasible.insert(m.name, m.feasible);
                }
            }
            _ = pose.tick(), if view.active() => view.robot_state(controller.robot_state()),
            _ = tick.tick() => {
                let stats = controller.stats();
                let infeasible: Vec<&str> = feasible.iter().filter(|(_, f)| !**f).map(|(n, _)| n.as_str()).collect();
                let height = controller.robot_state().map(|s| s.q[2]);
                let balance = match (height, start_height) {
                    _ if !floating => "fixed base".to_string(),
                    (Some(h), Some(h0)) if h < 0.5 * h0 => "FALLEN".to_string(),
                    (Some(h), _) => format!("base {h:.3} m"),
                    _ => "no state".to_string(),
                };
                let feas = if infeasible.is_empty() { "all feasible".to_string() } else { format!("infeasible: {}", infeasible.join(",")) };
                eprint!(
                    "\r  t={:8.2} s  cycle {:5.1} us (p99 {:5.1})  misses {}  {feas}  {balance}      ",
                    stats.stamp,
                    stats.compute_median_ns as f64 / 1e3,
                    stats.compute_p99_ns as f64 / 1e3,
                    stats.deadline_misses,
                );
                let _ = std::io::stderr().flush();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn https(cert: Option<&str>, insecure: bool) -> HttpsArgs {
        HttpsArgs {
            tls_cert: cert.map(PathBuf::from),
            tls_key: cert.map(|c| PathBuf::from(c).with_extension("key")),
            insecure_http: insecure,
        }
    }

    const LAN: &str = "10.0.0.2:8443";

    #[test]
    fn beyond_loopback_the_deployment_s_https_files_beside_the_zenoh_config_are_the_default() {
        let dir = tempfile::tempdir().unwrap();
        let config = dir.path().join("supervisor.json5");
        let none = https(None, false);
        let refused = none
            .identity(LAN.parse().unwrap(), Some(&config))
            .unwrap_err();
        assert!(refused.to_string().contains("--tls-cert"), "{refused}");
        for name in ["https.pem", "https.key"] {
            std::fs::write(dir.path().join(name), "").unwrap();
        }
        let found = none.identity(LAN.parse().unwrap(), Some(&config)).unwrap();
        assert_eq!(
            found,
            Some(TlsIdentity {
                cert: dir.path().join("https.pem"),
                key: dir.path().join("https.key"),
            })
        );
        // On loopback the default stays plain HTTP.
        let local = none.identity("127.0.0.1:8080".parse().unwrap(), Some(&config));
        assert_eq!(local.unwrap(), None);
    }

    #[test]
    fn given_files_serve_https_anywhere_and_insecure_http_serves_plain_http_beyond_loopback() {
        let given = https(Some("/etc/strata/https.pem"), false);
        for addr in [LAN, "127.0.0.1:8080"] {
            let identity = given
                .identity(addr.parse().unwrap(), None)
                .unwrap()
                .unwrap();
            assert_eq!(identity.cert, PathBuf::from("/etc/strata/https.pem"));
            assert_eq!(identity.key, PathBuf::from("/etc/strata/https.key"));
        }
        let plain = https(None, true).identity(LAN.parse().unwrap(), None);
        assert_eq!(plain.unwrap(), None);
        let refused = https(None, false).identity(LAN.parse().unwrap(), None);
        assert!(refused.unwrap_err().to_string().contains("--insecure-http"));
    }
}
