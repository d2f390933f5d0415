//! `strata watch`: print a robot's events, the feasibility of all its
//! primitives, or one primitive's readouts, live from Zenoh.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use clap::Args;
use strata_schemas::keys::{self, Id, PrimitiveTopic};
use strata_schemas::{EventMsg, PrimitiveStateMsg, from_json_slice};

use crate::cmd::net::{self, DEFAULT_ENDPOINT, ZenohArgs};
use crate::error::CliError;

/// `strata watch --robot jvrc1 [events|primitives|NAME]`
#[derive(Debug, Args)]
pub struct WatchArgs {
    /// Robot id.
    #[arg(long, default_value = "jvrc1")]
    pub robot: String,
    /// `events`, `primitives` (a feasibility table of every primitive) or a
    /// primitive's name (its readouts and its events).
    #[arg(default_value = "events")]
    pub what: String,
    /// Print JSON lines (the payloads as received) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many printed lines.
    #[arg(long)]
    pub count: Option<u64>,
    /// Table refresh rate for `primitives` and a primitive (Hz).
    #[arg(long, default_value_t = 2.0)]
    pub rate: f64,
    /// Zenoh session (default: connect to tcp/127.0.0.1:7447).
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Prints until ctrl-c or `--count` lines.
pub fn run(args: WatchArgs) -> Result<(), CliError> {
    let robot = net::robot_id(&args.robot)?;
    let target = match args.what.as_str() {
        "events" => Target::Events,
        "primitives" => Target::Primitives,
        name => Target::One(
            Id::new(name)
                .map_err(|e| CliError::Input(format!("primitive {name:?}: {}", e.message)))?,
        ),
    };
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 100.0) {
        return Err(CliError::Input("--rate must be in (0, 100] Hz".into()));
    }
    net::block_on(async move {
        let session = args
            .zenoh
            .open(&[net::ANY_PORT], &[DEFAULT_ENDPOINT])
            .await?;
        let mut printer = Printer {
            json: args.json,
            left: args.count,
        };
        tokio::select! {
            r = watch(&session, &robot, &target, args.rate, &mut printer) => r,
            () = net::ctrl_c() => Ok(()),
        }
    })
}

enum Target {
    Events,
    Primitives,
    One(Id),
}

struct Printer {
    json: bool,
    left: Option<u64>,
}

impl Printer {
    /// Prints a line; `false` once `--count` lines are out.
    fn line(&mut self, text: &str) -> bool {
        println!("{text}");
        match &mut self.left {
            Some(n) => {
                *n = n.saturating_sub(1);
                *n > 0
            }
            None => true,
        }
    }
}

/// Prints a controller's (`events`) or the supervisor's (`policy`) event
/// if `target` wants it; false once the printer has printed enough.
fn print_event(target: &Target, sample: &zenoh::sample::Sample, out: &mut Printer) -> bool {
    let bytes = sample.payload().to_bytes();
    let Ok(event) = from_json_slice::<EventMsg>(&bytes) else {
        return true;
    };
    let relevant = match (target, &event) {
        (Target::Events, _) => true,
        (Target::Primitives, EventMsg::Feasibility { .. }) => true,
        (Target::One(p), e) => event_primitive(e) == Some(p.as_str()),
        _ => false,
    };
    if !relevant {
        return true;
    }
    let text = if out.json {
        String::from_utf8_lossy(&bytes).into_owned()
    } else {
        describe(&event)
    };
    out.line(&text)
}

async fn watch(
    session: &zenoh::Session,
    robot: &Id,
    target: &Target,
    rate: f64,
    out: &mut Printer,
) -> Result<(), CliError> {
    let zerr = |e: zenoh::Error| CliError::Service(format!("zenoh: {e}"));
    let events = session
        .declare_subscriber(keys::events(robot))
        .await
        .map_err(zerr)?;
    let policies = session
        .declare_subscriber(keys::policy(robot))
        .await
        .map_err(zerr)?;
    let state_key = match target {
        Target::One(p) => keys::primitive_state(robot, p),
        _ => keys::every_primitive(robot, PrimitiveTopic::State),
    };
    let states = session.declare_subscriber(&state_key).await.map_err(zerr)?;
    let period = Duration::from_secs_f64(1.0 / rate);
    let mut latest: BTreeMap<String, PrimitiveStateMsg> = BTreeMap::new();
    let mut last_print = Instant::now() - period;
    eprintln!("watching strata/{}/... (ctrl-c stops)", robot.as_str());
    loop {
        tokio::select! {
            sample = events.recv_async() => {
                let Ok(sample) = sample else { return Ok(()) };
                if !print_event(target, &sample, out) { return Ok(()); }
            }
            sample = policies.recv_async() => {
                let Ok(sample) = sample else { return Ok(()) };
                if !print_event(target, &sample, out) { return Ok(()); }
            }
            sample = states.recv_async(), if !matches!(target, Target::Events) => {
                let Ok(sample) = sample else { return Ok(()) };
                let Ok(state) = from_json_slice::<PrimitiveStateMsg>(&sample.payload().to_bytes()) else { continue };
                latest.insert(state.name.clone(), state);
                if last_print.elapsed() >= period {
                    last_print = Instant::now();
                    for s in latest.values() {
                        let text = if out.json { serde_json::to_string(s).expect("states serialize") } else { state_line(s) };
                        if !out.line(&text) { return Ok(()); }
                    }
                }
            }
        }
    }
}

fn event_primitive(e: &EventMsg) -> Option<&str> {
    match e {
        EventMsg::Feasibility { primitive, .. }
        | EventMsg::Activation { primitive, .. }
        | EventMsg::Policy { primitive, .. } => Some(primitive),
        EventMsg::Watchdog { primitive, .. } => primitive.as_deref(),
        _ => None,
    }
}

fn describe(e: &EventMsg) -> String {
    match e {
        EventMsg::Feasibility {
            primitive,
            feasible,
            margin,
            stamp,
        } => {
            format!(
                "{stamp:10.3}  feasibility  {primitive}: {} (margin {margin:.4})",
                if *feasible { "feasible" } else { "INFEASIBLE" }
            )
        }
        EventMsg::Activation {
            primitive,
            active,
            stamp,
        } => {
            format!(
                "{stamp:10.3}  activation   {primitive}: {}",
                if *active { "active" } else { "released" }
            )
        }
        EventMsg::RejectedInput {
            key,
            code,
            path,
            reason,
            count,
            stamp,
        } => {
            let times = if *count > 1 {
                format!(" ({count} times)")
            } else {
                String::new()
            };
            format!("{stamp:10.3}  rejected     {key}: {code} at '{path}': {reason}{times}")
        }
        EventMsg::Watchdog {
            tripped,
            primitive,
            silence,
            stamp,
        } => {
            format!(
                "{stamp:10.3}  watchdog     {tripped:?} {} after {silence:.3} s",
                primitive.as_deref().unwrap_or("")
            )
        }
        EventMsg::DeadlineMiss {
            cycle,
            overrun_ns,
            stamp,
        } => {
            format!(
                "{stamp:10.3}  deadline     cycle {cycle} late by {:.1} us",
                *overrun_ns as f64 / 1e3
            )
        }
        EventMsg::Controller {
            status,
            reason,
            stamp,
        } => {
            format!(
                "{stamp:10.3}  controller   {status:?} {}",
                reason.as_deref().unwrap_or("")
            )
        }
        EventMsg::Recording { reason, stamp } => {
            format!("{stamp:10.3}  recording    stopped: {reason}")
        }
        EventMsg::Estimation { reason, stamp } => {
            format!("{stamp:10.3}  estimation   {reason}")
        }
        EventMsg::Sensor {
            primitive,
            sensor,
            reason,
            stamp,
        } => {
            format!("{stamp:10.3}  sensor       {primitive} holds: {sensor}: {reason}")
        }
        EventMsg::Policy {
            behaviour,
            primitive,
            action,
            detail,
            stamp,
        } => {
            format!("{stamp:10.3}  policy       {behaviour}/{primitive}: {action:?}: {detail}")
        }
    }
}

fn state_line(s: &PrimitiveStateMsg) -> String {
    format!(
        "{:10.3}  {:<16} {:<14} {:<10} {:<10} margin {:.4}  error {:.4}",
        s.stamp,
        s.name,
        s.kind,
        if s.active { "active" } else { "inactive" },
        if s.feasible { "feasible" } else { "INFEASIBLE" },
        s.margin,
        s.error
    )
}
