//! The soak (issue 14, item 7): the whole system under a bounded load on
//! loopback while a policy must still act. [`run`] drives it for
//! [`Load::duration`] and stops by itself; `tests/soak.rs` runs a short
//! version and `cargo bench --bench soak` the 60 s one.
//!
//! - `http_clients` clients each repeat `GET /v1/robots` and
//!   `GET /v1/robots/jvrc1/primitives`;
//! - `sse_subscribers` clients hold `GET /v1/events?robot=jvrc1` open;
//! - `publishers` Zenoh sessions flood goals on the `head` primitive at
//!   `goal_rate` puts per second in total, one in `malformed_every` of them
//!   malformed (truncated JSON or a wrong-length orientation);
//! - meanwhile, every `retreat_period`, an unreachable goal is put on
//!   `right_hand` (reach.json: `retreat`): each must be answered by the
//!   supervisor's `retreat` policy event. The reaction is measured on the
//!   client, from the arrival of the controller's infeasibility event to
//!   the arrival of the supervisor's policy event.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use futures_util::StreamExt;
use serde_json::{Value, json};
use strata_schemas::keys::Id;
use strata_schemas::{EventMsg, PrimitiveStateMsg, TelemetryMsg, from_json_slice, keys};

use crate::common::{System, TOKEN, distance};

/// How near the reachable goal the hand must be before the unreachable one
/// is sent (m): near enough that it is the goal in force when the hand was
/// last feasible, which is all the retreat needs.
const SETTLED: f64 = 0.05;

/// The load and how long it lasts.
#[derive(Clone, Debug)]
pub struct Load {
    pub duration: Duration,
    pub http_clients: usize,
    /// Pause between two requests of one HTTP client.
    pub http_pause: Duration,
    pub sse_subscribers: usize,
    pub publishers: usize,
    /// Goal puts per second, all publishers together.
    pub goal_rate: f64,
    pub malformed_every: u64,
    pub retreat_period: Duration,
}

impl Load {
    /// The soak: 60 s, 50 HTTP clients, 20 SSE subscribers, four
    /// publishers at 20 kHz in total, one payload in ten malformed.
    pub fn soak() -> Load {
        Load {
            duration: Duration::from_secs(60),
            http_clients: 50,
            http_pause: Duration::from_millis(20),
            sse_subscribers: 20,
            publishers: 4,
            goal_rate: 20_000.0,
            malformed_every: 10,
            retreat_period: Duration::from_millis(500),
        }
    }
}

/// What the soak measured.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub seconds: f64,
    pub goals_sent: u64,
    pub malformed_sent: u64,
    pub http_ok: u64,
    pub http_failed: u64,
    /// Events each SSE subscriber received, fewest first.
    pub sse_events: Vec<u64>,
    pub retreats_asked: u64,
    /// Reaction times of the retreats that came (ms), sorted.
    pub reactions_ms: Vec<f64>,
    /// Retreats asked for that no policy event answered.
    pub retreats_missed: u64,
    /// Rounds in which the hand did not come near the reachable goal
    /// within 5 s (no retreat asked): the last state's stamp, distance to
    /// the goal and feasibility.
    pub unsettled: Vec<Option<(f64, f64, bool)>>,
    /// The hip's height and the centre of mass's horizontal position
    /// (`[z, x, y]`: the `hip` and `com` primitives' states) at the end of
    /// the warm-up and at the end.
    pub pose_start: Option<Vec<f64>>,
    pub pose_end: Option<Vec<f64>>,
    /// The controller's telemetry at the end of the warm-up and at the end.
    pub telemetry_start: Option<TelemetryMsg>,
    pub telemetry_end: Option<TelemetryMsg>,
    /// Resident memory at the end of the warm-up, halfway through what
    /// follows, and at the end (KiB).
    pub rss_start_kib: u64,
    pub rss_mid_kib: u64,
    pub rss_end_kib: u64,
    pub controller_alive: bool,
    pub supervisor_healthy: bool,
    /// The supervisor's own reaction times at the end (`policy_reaction`
    /// of `GET /v1/robots`: from its receipt of the flag to the
    /// controller's reply).
    pub supervisor_reaction: Value,
}

impl Report {
    /// The `q` quantile of the reaction times (ms), nearest rank.
    pub fn reaction_ms(&self, q: f64) -> Option<f64> {
        let n = self.reactions_ms.len();
        if n == 0 {
            return None;
        }
        let rank = ((q * n as f64).ceil() as usize).clamp(1, n);
        Some(self.reactions_ms[rank - 1])
    }

    /// Resident memory growth after the warm-up (KiB; negative: it shrank).
    pub fn rss_growth_kib(&self) -> i64 {
        self.rss_end_kib as i64 - self.rss_start_kib as i64
    }

    /// Resident memory growth over the second half of the run after the
    /// warm-up (KiB): what a leak would keep adding.
    pub fn rss_late_growth_kib(&self) -> i64 {
        self.rss_end_kib as i64 - self.rss_mid_kib as i64
    }

    /// Whether the robot is still up at the end: its hip within 10 % of
    /// its height after the warm-up, and its centre of mass within 0.2 m
    /// of where it was horizontally.
    pub fn standing(&self) -> bool {
        match (&self.pose_start, &self.pose_end) {
            (Some(a), Some(b)) if a.len() == 3 && b.len() == 3 => {
                (b[0] - a[0]).abs() < 0.1 * a[0] && (b[1] - a[1]).hypot(b[2] - a[2]) < 0.2
            }
            _ => false,
        }
    }

    /// Telemetry counter growth over the run.
    pub fn delta(&self, counter: impl Fn(&TelemetryMsg) -> u64) -> u64 {
        match (&self.telemetry_start, &self.telemetry_end) {
            (Some(a), Some(b)) => counter(b).saturating_sub(counter(a)),
            _ => 0,
        }
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ms = |q| {
            self.reaction_ms(q)
                .map_or("-".to_string(), |v| format!("{v:.2} ms"))
        };
        writeln!(f, "soak of {:.1} s", self.seconds)?;
        writeln!(
            f,
            "  goals sent        {} ({} malformed), {:.0}/s",
            self.goals_sent,
            self.malformed_sent,
            self.goals_sent as f64 / self.seconds.max(1e-9)
        )?;
        writeln!(
            f,
            "  HTTP              {} ok, {} failed",
            self.http_ok, self.http_failed
        )?;
        writeln!(
            f,
            "  SSE               {} subscribers, fewest events {}",
            self.sse_events.len(),
            self.sse_events.first().copied().unwrap_or(0)
        )?;
        writeln!(
            f,
            "  retreats          {} asked, {} answered, {} missed ({} rounds unsettled); reaction p50 {}, p99 {}, max {}",
            self.retreats_asked,
            self.reactions_ms.len(),
            self.retreats_missed,
            self.unsettled.len(),
            ms(0.5),
            ms(0.99),
            ms(1.0)
        )?;
        for (stamp, d, feasible) in self.unsettled.iter().flatten() {
            writeln!(
                f,
                "    unsettled: at {stamp:.2} s the hand was {d:.3} m from the goal, feasible {feasible}"
            )?;
        }
        let at =
            |c: &Option<Vec<f64>>| c.as_ref().map_or("-".to_string(), |c| format!("{:.3?}", c));
        writeln!(
            f,
            "  hip z, CoM x y    {} -> {} (standing: {})",
            at(&self.pose_start),
            at(&self.pose_end),
            self.standing()
        )?;
        if let Some(t) = &self.telemetry_end {
            writeln!(f, "  controller        {t}")?;
            writeln!(
                f,
                "  after warm-up     {} cycles, {} deadline misses, {} goals applied, {} inputs dropped",
                self.delta(|t| t.cycles),
                self.delta(|t| t.deadline_misses),
                self.delta(|t| t.goals_applied),
                self.delta(|t| t.dropped_inputs),
            )?;
        }
        writeln!(
            f,
            "  resident memory   {} KiB -> {} KiB -> {} KiB ({:+} KiB, {:+} KiB in the second half)",
            self.rss_start_kib,
            self.rss_mid_kib,
            self.rss_end_kib,
            self.rss_growth_kib(),
            self.rss_late_growth_kib()
        )?;
        let r = &self.supervisor_reaction;
        writeln!(
            f,
            "  supervisor's own  {} reactions, max {} ms, histogram {} (<= 0.1, 0.5, 1, 2, 5, 10, > 10 ms)",
            r["count"], r["max_ms"], r["histogram"]
        )?;
        write!(
            f,
            "  alive at the end  controller {}, supervisor {}",
            self.controller_alive, self.supervisor_healthy
        )
    }
}

/// The resident set (KiB) of process `pid`, from `/proc/<pid>/statm`.
pub fn resident_kib(pid: u32) -> u64 {
    let pages = std::fs::read_to_string(format!("/proc/{pid}/statm"))
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .unwrap_or(0);
    pages * 4
}

/// Counters the load tasks share.
#[derive(Default)]
struct Counters {
    goals: AtomicU64,
    malformed: AtomicU64,
    http_ok: AtomicU64,
    http_failed: AtomicU64,
}

/// Runs `load` against `system` (JVRC-1 running `reach`, activated here)
/// and reports; the memory is that of process `service` (this one when
/// the services run in it). Every task stops at the end of the run.
pub async fn run(system: &System, load: &Load, service: u32) -> Report {
    assert_eq!(system.activate("jvrc1", "reach").await.0, 200);
    let robot = Id::new("jvrc1").unwrap();
    let telemetry = system.telemetry(&keys::telemetry(&robot)).await;
    let events = system.subscribe(&keys::events(&robot)).await;
    let policies = system.subscribe(&keys::policy(&robot)).await;
    let hand_key = keys::goal(&robot, &Id::new("right_hand").unwrap());
    let hand_state = system
        .states(&keys::primitive_state(
            &robot,
            &Id::new("right_hand").unwrap(),
        ))
        .await;
    let start_hand = hand_state
        .next_where("the hand's state", |s| s.rows == 3)
        .await;
    let reachable = start_hand.position.clone();
    let hip = system
        .states(&keys::primitive_state(&robot, &Id::new("hip").unwrap()))
        .await;
    let com = system
        .states(&keys::primitive_state(&robot, &Id::new("com").unwrap()))
        .await;
    let pose = || Some([hip.latest()?.position, com.latest()?.position].concat());

    let stop = Arc::new(AtomicBool::new(false));
    let counters = Arc::new(Counters::default());
    let (tasks, sse) = start_load(system, load, &robot, &stop, &counters).await;

    let started = Instant::now();
    // Memory and counters are compared from the end of the warm-up (the
    // first quarter, at most 10 s), when buffers and caches have filled.
    let warm_up = (load.duration / 4).min(Duration::from_secs(10));
    let (mut telemetry_start, mut rss_start_kib, mut rss_mid_kib) = (None, 0, 0);
    let mut pose_start = None;
    let halfway = warm_up + (load.duration - warm_up) / 2;
    let (mut asked, mut missed, mut reactions) = (0u64, 0u64, Vec::new());
    let mut unsettled = Vec::new();
    let mut since = 0.0;
    while started.elapsed() < load.duration {
        if telemetry_start.is_none() && started.elapsed() >= warm_up {
            telemetry_start = telemetry.latest();
            rss_start_kib = resident_kib(service);
            pose_start = pose();
        }
        if rss_mid_kib == 0 && started.elapsed() >= halfway {
            rss_mid_kib = resident_kib(service);
        }
        let round = Instant::now();
        // A reachable goal first, held until the hand is near it and
        // feasible (in a state published after the last retreat: the
        // stream keeps older ones): the goal the retreat must come back to.
        let near = [reachable[0] + 0.05, reachable[1], reachable[2] + 0.05];
        system.put(&hand_key, &json!({ "position": near })).await;
        if let Err(last) = settle(&hand_state, &near, since).await {
            unsettled.push(last);
            continue;
        }
        while events.try_recv().ok().flatten().is_some() {}
        while policies.try_recv().ok().flatten().is_some() {}
        let far = [reachable[0] + 1.5, reachable[1] - 0.5, reachable[2] + 0.3];
        system.put(&hand_key, &json!({ "position": far })).await;
        asked += 1;
        match retreat_reaction(
            &events,
            &policies,
            load.retreat_period.max(Duration::from_secs(5)),
        )
        .await
        {
            Some((r, stamp)) => {
                reactions.push(r.as_secs_f64() * 1e3);
                since = stamp;
            }
            None => missed += 1,
        }
        if let Some(rest) = load.retreat_period.checked_sub(round.elapsed()) {
            tokio::time::sleep(rest).await;
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let rss_end_kib = resident_kib(service);
    let telemetry_end = telemetry.latest();
    let pose_end = pose();
    stop.store(true, Ordering::Release);
    for t in tasks {
        let _ = t.await;
    }
    let mut sse_events = Vec::new();
    for t in sse {
        sse_events.push(t.await.unwrap_or(0));
    }
    sse_events.sort_unstable();
    reactions.sort_by(f64::total_cmp);
    let (controller_alive, supervisor_healthy, supervisor_reaction) = health(system).await;
    Report {
        seconds,
        goals_sent: counters.goals.load(Ordering::Relaxed),
        malformed_sent: counters.malformed.load(Ordering::Relaxed),
        http_ok: counters.http_ok.load(Ordering::Relaxed),
        http_failed: counters.http_failed.load(Ordering::Relaxed),
        sse_events,
        retreats_asked: asked,
        reactions_ms: reactions,
        retreats_missed: missed,
        unsettled,
        pose_start,
        pose_end,
        telemetry_start,
        telemetry_end,
        rss_start_kib,
        rss_mid_kib,
        rss_end_kib,
        controller_alive,
        supervisor_healthy,
        supervisor_reaction,
    }
}

/// Waits at most 5 s for a hand state after `since` that is feasible and
/// within [`SETTLED`] of `near`; else the last state's stamp, distance and
/// flag.
async fn settle(
    hand_state: &crate::common::Messages<PrimitiveStateMsg>,
    near: &[f64; 3],
    since: f64,
) -> Result<(), Option<(f64, f64, bool)>> {
    let mut last = None;
    let settled = tokio::time::timeout(Duration::from_secs(5), async {
        loop {
            let s = hand_state.next_where("the hand", |_| true).await;
            let d = distance(&s.position, near);
            if s.stamp > since && s.feasible && d < SETTLED {
                return;
            }
            last = Some((s.stamp, d, s.feasible));
        }
    })
    .await;
    settled.map_err(|_| last)
}

/// After the load: whether the controller is alive and the supervisor
/// healthy, and the supervisor's own reaction timings of jvrc1.
async fn health(system: &System) -> (bool, bool, serde_json::Value) {
    let (status, robots) = system.get_json("/v1/robots").await;
    let jvrc1 = robots
        .as_array()
        .and_then(|a| a.iter().find(|r| r["id"] == "jvrc1"))
        .cloned()
        .unwrap_or_default();
    let controller_alive = status == 200 && jvrc1["alive"] == true;
    let supervisor_healthy = system
        .web
        .get(system.url("/healthz"))
        .send()
        .await
        .is_ok_and(|r| r.status().is_success());
    (
        controller_alive,
        supervisor_healthy,
        jvrc1["policy_reaction"].clone(),
    )
}

/// Starts the load's HTTP clients, SSE subscribers and goal publishers on
/// `robot`'s head, all stopping at `stop`: the tasks, and the SSE tasks
/// (which return the number of events they received).
async fn start_load(
    system: &System,
    load: &Load,
    robot: &Id,
    stop: &Arc<AtomicBool>,
    counters: &Arc<Counters>,
) -> (
    Vec<tokio::task::JoinHandle<()>>,
    Vec<tokio::task::JoinHandle<u64>>,
) {
    let mut tasks = Vec::new();
    for _ in 0..load.http_clients {
        tasks.push(tokio::spawn(http_client(
            system.web.clone(),
            system.url(""),
            load.http_pause,
            stop.clone(),
            counters.clone(),
        )));
    }
    let mut sse = Vec::new();
    for _ in 0..load.sse_subscribers {
        sse.push(tokio::spawn(sse_subscriber(
            system.url("/v1/events?robot=jvrc1"),
            stop.clone(),
        )));
    }
    let head_key = keys::goal(robot, &Id::new("head").unwrap());
    for _ in 0..load.publishers {
        tasks.push(tokio::spawn(publisher(
            system.session().await,
            head_key.clone(),
            load.goal_rate / load.publishers.max(1) as f64,
            load.malformed_every,
            stop.clone(),
            counters.clone(),
        )));
    }
    (tasks, sse)
}

/// Waits for the hand's infeasibility event (the controller's, on
/// `events`), then for the supervisor's policy event on it (on `policy`):
/// the time between their arrivals and the policy event's stamp, or
/// `None` when either does not come within `bound`.
async fn retreat_reaction(
    events: &crate::common::Samples,
    policies: &crate::common::Samples,
    bound: Duration,
) -> Option<(Duration, f64)> {
    let deadline = tokio::time::Instant::now() + bound;
    let mut flipped = None;
    loop {
        let next = async {
            tokio::select! {
                s = events.recv_async() => s,
                s = policies.recv_async() => s,
            }
        };
        let sample = tokio::time::timeout_at(deadline, next).await.ok()?.ok()?;
        let at = Instant::now();
        match from_json_slice::<EventMsg>(&sample.payload().to_bytes()) {
            Ok(EventMsg::Feasibility {
                primitive,
                feasible: false,
                ..
            }) if primitive == "right_hand" && flipped.is_none() => flipped = Some(at),
            Ok(EventMsg::Policy {
                primitive, stamp, ..
            }) if primitive == "right_hand" => {
                // The supervisor may act on the state stream's flag before
                // the event reaches this client: then the reaction is zero.
                return Some((flipped.map_or(Duration::ZERO, |f| at - f), stamp));
            }
            _ => {}
        }
    }
}

async fn http_client(
    web: reqwest::Client,
    base: String,
    pause: Duration,
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
) {
    let paths = ["/v1/robots", "/v1/robots/jvrc1/primitives"];
    let mut i = 0;
    while !stop.load(Ordering::Acquire) {
        let url = format!("{base}{}", paths[i % paths.len()]);
        i += 1;
        let ok = web
            .get(url)
            .send()
            .await
            .is_ok_and(|r| r.status().is_success());
        let counter = if ok {
            &counters.http_ok
        } else {
            &counters.http_failed
        };
        counter.fetch_add(1, Ordering::Relaxed);
        tokio::time::sleep(pause).await;
    }
}

/// Holds the event stream open until `stop`; returns the events received.
async fn sse_subscriber(url: String, stop: Arc<AtomicBool>) -> u64 {
    let web = reqwest::Client::new();
    let Ok(response) = web.get(url).bearer_auth(TOKEN).send().await else {
        return 0;
    };
    let mut body = response.bytes_stream();
    let mut events = 0;
    while !stop.load(Ordering::Acquire) {
        match tokio::time::timeout(Duration::from_millis(100), body.next()).await {
            Ok(Some(Ok(chunk))) => {
                events += chunk
                    .split(|b| *b == b'\n')
                    .filter(|line| line.starts_with(b"event:"))
                    .count() as u64;
            }
            Ok(_) => break,
            Err(_) => {}
        }
    }
    events
}

/// Puts goals on `key` at `rate` per second, in batches every 5 ms; one in
/// `malformed_every` is malformed.
async fn publisher(
    session: zenoh::Session,
    key: String,
    rate: f64,
    malformed_every: u64,
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
) {
    let publisher = session.declare_publisher(key).await.unwrap();
    let good = serde_json::to_vec(&json!({ "orientation": [0.0, 0.0, 0.0, 1.0] })).unwrap();
    let wrong_length = serde_json::to_vec(&json!({ "orientation": [0.0, 0.0, 1.0] })).unwrap();
    let truncated = b"{\"orientation\":[0.0,".to_vec();
    let tick = Duration::from_millis(5);
    let mut interval = tokio::time::interval(tick);
    interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let (mut sent, started) = (0u64, Instant::now());
    while !stop.load(Ordering::Acquire) {
        interval.tick().await;
        let due = (started.elapsed().as_secs_f64() * rate) as u64;
        while sent < due {
            sent += 1;
            let payload = if malformed_every > 0 && sent % malformed_every == 0 {
                counters.malformed.fetch_add(1, Ordering::Relaxed);
                if sent % (2 * malformed_every) == 0 {
                    truncated.clone()
                } else {
                    wrong_length.clone()
                }
            } else {
                good.clone()
            };
            if publisher.put(payload).await.is_ok() {
                counters.goals.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}
