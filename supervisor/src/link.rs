//! The supervisor's side of the Zenoh contract with the controllers:
//! discovery by liveliness, queries of the `behaviour` and `primitives`
//! queryables, goal and gain writes, and the ingest loop that follows
//! events, goals and primitive states and applies the policies.
//!
//! The subscriptions feed the loop through two lanes, stamped at receipt
//! so that the policy reaction time starts when the event arrived:
//! liveliness and events go through a channel of their own, which a flood
//! of goals or states cannot fill; goals and primitive states go through
//! latest-value slots per robot and primitive ([`Latest`]), the loop
//! telemetry through one per robot. Before each
//! input of the first lane the loop handles the pending slots, so that a
//! goal sent just before a feasibility flip is known when the flip is
//! handled.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::time::{Duration, Instant};

use futures_util::FutureExt;
use strata_schemas::keys::{self, Id, PrimitiveTopic, RobotTopic};
use strata_schemas::{
    ActionGoal, ActionMsg, BehaviourSpec, BodyMsg, ControllerStatus, ErrorMsg, EventMsg, GoalMsg,
    MAX_ACTION_GOALS, PrimitiveInfo, PrimitiveStateMsg, TelemetryMsg, from_json_slice,
};
use tokio::sync::{mpsc, watch};
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::Reply;
use zenoh::sample::{Locality, Sample, SampleKind};

use crate::error::SupervisorError;
use crate::events::{ActivationSource, AnyEvent, SupervisorEvent};
use crate::policy::{Action, decide};
use crate::problem::ApiError;
use crate::robots::{Robot, merge};
use crate::state::AppState;

/// Liveliness changes and events waiting for the loop; beyond it, the
/// newest are dropped (and logged).
const INGEST_BACKLOG: usize = 8192;

/// Goals and primitive states not yet handled, per robot and primitive:
/// the newest state; the newest goal and, merged, the goals it replaced.
/// Handling the merged one then the newest has the effect of handling
/// every goal in turn (a goal's fields override those of the one before),
/// so that the goal in force before the newest one is still known: the
/// retreat target when the newest proves unreachable.
#[derive(Default)]
pub(crate) struct Latest {
    slots: std::sync::Mutex<Slots>,
    ready: tokio::sync::Notify,
}

/// A robot and one of its primitives.
type Primitive = (String, String);

#[derive(Default)]
struct Slots {
    goals: HashMap<Primitive, (Option<GoalMsg>, GoalMsg)>,
    states: HashMap<Primitive, Input>,
    /// The newest telemetry of each robot.
    telemetry: HashMap<String, TelemetryMsg>,
}

impl Latest {
    /// Keeps `input`, a goal or a state, in its primitive's slot, and
    /// telemetry in its robot's; other inputs belong to the first lane and
    /// are not kept.
    fn put(&self, input: Input) {
        let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        match input {
            Input::Goal {
                robot,
                primitive,
                goal,
            } => match slots.goals.entry((robot, primitive)) {
                Entry::Vacant(slot) => {
                    slot.insert((None, goal));
                }
                Entry::Occupied(mut slot) => {
                    let (before, newest) = slot.get_mut();
                    let replaced = std::mem::replace(newest, goal);
                    *before = Some(match before.take() {
                        Some(b) => merge(b, &replaced),
                        None => replaced,
                    });
                }
            },
            Input::State {
                ref robot,
                ref primitive,
                ..
            } => {
                let key = (robot.clone(), primitive.clone());
                slots.states.insert(key, input);
            }
            Input::Telemetry { robot, telemetry } => {
                slots.telemetry.insert(robot, telemetry);
            }
            _ => return,
        }
        drop(slots);
        self.ready.notify_one();
    }

    /// Every pending input: the goals (each merged one before its newest),
    /// then the states, then the telemetry.
    fn take(&self) -> Vec<Input> {
        let Slots {
            goals,
            states,
            telemetry,
        } = std::mem::take(&mut *self.slots.lock().unwrap_or_else(|p| p.into_inner()));
        let mut inputs = Vec::with_capacity(2 * goals.len() + states.len());
        for ((robot, primitive), (before, newest)) in goals {
            for goal in before.into_iter().chain([newest]) {
                inputs.push(Input::Goal {
                    robot: robot.clone(),
                    primitive: primitive.clone(),
                    goal,
                });
            }
        }
        inputs.extend(states.into_values());
        inputs.extend(
            telemetry
                .into_iter()
                .map(|(robot, telemetry)| Input::Telemetry { robot, telemetry }),
        );
        inputs
    }
}

/// What the loop handles.
#[derive(Debug)]
enum Input {
    Alive {
        robot: String,
        up: bool,
    },
    Event {
        robot: String,
        at: Instant,
        event: EventMsg,
    },
    Goal {
        robot: String,
        primitive: String,
        goal: GoalMsg,
    },
    State {
        robot: String,
        primitive: String,
        state: PrimitiveStateMsg,
        at: Instant,
    },
    Telemetry {
        robot: String,
        telemetry: TelemetryMsg,
    },
    /// Panics when handled: the loop's survival test.
    #[cfg(test)]
    Panic {
        robot: String,
    },
}

impl Input {
    fn robot(&self) -> &str {
        match self {
            Input::Alive { robot, .. }
            | Input::Event { robot, .. }
            | Input::Goal { robot, .. }
            | Input::State { robot, .. }
            | Input::Telemetry { robot, .. } => robot,
            #[cfg(test)]
            Input::Panic { robot } => robot,
        }
    }
}

fn id(name: &str) -> Result<Id, ApiError> {
    Id::new(name).map_err(|_| ApiError::not_found(format!("no robot or primitive named '{name}'")))
}

/// Whether `robot`'s controller is alive; 503 otherwise.
fn require_alive(robot: &Robot) -> Result<(), ApiError> {
    if robot.with_live(|l| l.alive) {
        Ok(())
    } else {
        Err(ApiError::not_alive(&robot.id))
    }
}

/// The first reply of a query within `timeout`, as bytes; 504 when none comes in time.
async fn first_reply(
    timeout: Duration,
    robot: &str,
    replies: FifoChannelHandler<Reply>,
) -> Result<Result<Vec<u8>, Vec<u8>>, ApiError> {
    match tokio::time::timeout(timeout, replies.recv_async()).await {
        Ok(Ok(reply)) => Ok(match reply.result() {
            Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
            Err(err) => Err(err.payload().to_bytes().into_owned()),
        }),
        Ok(Err(_)) | Err(_) => Err(ApiError::timeout(robot)),
    }
}

/// Sends a query whose answer is awaited for `timeout`, and returns its
/// reply channel.
async fn query(
    state: &AppState,
    robot: &str,
    key: String,
    payload: Option<Vec<u8>>,
    timeout: Duration,
) -> Result<FifoChannelHandler<Reply>, ApiError> {
    // Zenoh's own timeout ends the query with an error reply ("Timeout");
    // it is set beyond ours so that a silent controller is a 504, not an
    // unreadable error.
    let get = state.session().get(key).timeout(2 * timeout);
    let sent = match payload {
        Some(p) => get.payload(p).await,
        None => get.await,
    };
    sent.map_err(|e| {
        tracing::warn!(robot, error = %e, "query failed");
        ApiError::bad_gateway(robot)
    })
}

/// The controller's reply to a behaviour: the accepted spec, or its refusal
/// (422 with the controller's code and path).
fn accepted_spec(robot: &str, reply: Result<Vec<u8>, Vec<u8>>) -> Result<BehaviourSpec, ApiError> {
    match reply {
        Ok(bytes) => read_reply(robot, "behaviour", &bytes),
        Err(bytes) => Err(refusal(
            robot,
            axum::http::StatusCode::UNPROCESSABLE_ENTITY,
            &bytes,
        )),
    }
}

/// The first reply of `robot`'s controller to a query on `key` without a
/// payload: its bytes, or the bytes of its error reply.
async fn ask(
    state: &AppState,
    robot: &Robot,
    key: String,
) -> Result<Result<Vec<u8>, Vec<u8>>, ApiError> {
    require_alive(robot)?;
    let timeout = state.config().query_timeout;
    let replies = query(state, &robot.id, key, None, timeout).await?;
    first_reply(timeout, &robot.id, replies).await
}

/// A controller's reply read as `what`; 502 when it cannot be read.
fn read_reply<T: serde::de::DeserializeOwned>(
    robot: &str,
    what: &str,
    bytes: &[u8],
) -> Result<T, ApiError> {
    from_json_slice(bytes).map_err(|e| {
        tracing::warn!(robot, error = %e, "unreadable {what} reply");
        ApiError::bad_gateway(robot)
    })
}

/// A controller's error reply: `status` with its code and path, or 502
/// when it is not an `ErrorMsg`.
fn refusal(robot: &str, status: axum::http::StatusCode, bytes: &[u8]) -> ApiError {
    match from_json_slice::<ErrorMsg>(bytes) {
        Ok(msg) => ApiError::refused(status, msg),
        Err(e) => {
            tracing::warn!(robot, error = %e, "unreadable error reply");
            ApiError::bad_gateway(robot)
        }
    }
}

/// Activates `spec` (already validated) on `robot`'s controller: 503 when
/// it is not alive, 409 while another activation is in flight, 504 without
/// an answer, 422 when the controller refuses it. On success the spec the
/// controller accepted is active and a `behaviour` event is streamed.
/// `sent` runs once the spec is on its way (the policy times its reaction
/// there).
pub(crate) async fn activate(
    state: &AppState,
    robot: &Robot,
    spec: &BehaviourSpec,
    source: ActivationSource,
    sent: impl FnOnce(),
) -> Result<BehaviourSpec, ApiError> {
    require_alive(robot)?;
    let Some(_guard) = robot.begin_activation() else {
        return Err(ApiError::new(
            axum::http::StatusCode::CONFLICT,
            format!("another activation is in flight on robot '{}'", robot.id),
        ));
    };
    let key = keys::behaviour(&id(&robot.id)?);
    let payload = serde_json::to_vec(spec).map_err(|_| ApiError::bad_gateway(&robot.id))?;
    let timeout = state.config().query_timeout;
    let replies = query(state, &robot.id, key, Some(payload), timeout).await?;
    sent();
    let reply = first_reply(timeout, &robot.id, replies).await?;
    let accepted = accepted_spec(&robot.id, reply)?;
    robot.set_active(accepted.clone());
    state.broadcast(
        &robot.id,
        AnyEvent::Supervisor(SupervisorEvent::Behaviour {
            behaviour: accepted.name.clone(),
            source,
        }),
    );
    Ok(accepted)
}

/// The controller's active behaviour (a query without payload).
pub(crate) async fn active_behaviour(
    state: &AppState,
    robot: &Robot,
) -> Result<BehaviourSpec, ApiError> {
    let reply = ask(state, robot, keys::behaviour(&id(&robot.id)?)).await?;
    accepted_spec(&robot.id, reply)
}

/// The controller's primitive listing.
pub(crate) async fn primitives(
    state: &AppState,
    robot: &Robot,
) -> Result<Vec<PrimitiveInfo>, ApiError> {
    match ask(state, robot, keys::primitives(&id(&robot.id)?)).await? {
        Ok(bytes) => read_reply(&robot.id, "primitives", &bytes),
        Err(_) => Err(ApiError::bad_gateway(&robot.id)),
    }
}

/// Where the robot's links, capsules and obstacles are (the controller's
/// `body` reply); 503 with the controller's error before its first state.
pub(crate) async fn body(state: &AppState, robot: &Robot) -> Result<BodyMsg, ApiError> {
    match ask(state, robot, keys::body(&id(&robot.id)?)).await? {
        Ok(bytes) => read_reply(&robot.id, "body", &bytes),
        Err(bytes) => Err(refusal(
            &robot.id,
            axum::http::StatusCode::SERVICE_UNAVAILABLE,
            &bytes,
        )),
    }
}

async fn put_json(
    state: &AppState,
    key: String,
    value: &impl serde::Serialize,
) -> Result<(), ApiError> {
    let bytes = serde_json::to_vec(value).map_err(|_| ApiError::bad_gateway(&key))?;
    state.session().put(&key, bytes).await.map_err(|e| {
        tracing::warn!(key, error = %e, "put failed");
        ApiError::bad_gateway(&key)
    })
}

/// Puts `value` on the key of `robot`'s `primitive` that `key` builds: a
/// goal on `strata/<robot>/primitives/<p>/goal` ([`keys::goal`]), gains on
/// `.../gains` ([`keys::gains`]).
pub(crate) async fn put_on_primitive(
    state: &AppState,
    robot: &str,
    primitive: &str,
    key: fn(&Id, &Id) -> String,
    value: &impl serde::Serialize,
) -> Result<(), ApiError> {
    put_json(state, key(&id(robot)?, &id(primitive)?), value).await
}

/// Puts one of the supervisor's events on `strata/<robot>/policy` (the
/// controller's `events` are the controller's alone).
async fn put_event(state: &AppState, robot: &str, event: &EventMsg) {
    if let Ok(robot_id) = Id::new(robot)
        && let Err(e) = put_json(state, keys::policy(&robot_id), event).await
    {
        tracing::warn!(robot, detail = %e.detail, "policy event not published");
    }
}

/// Streams one of the supervisor's events and puts it on `strata/<robot>/policy`.
async fn publish(state: &AppState, robot: &str, event: EventMsg) {
    state.broadcast(robot, AnyEvent::Wire(event.clone()));
    put_event(state, robot, &event).await;
}

/// The running subscriptions; dropping them undeclares them.
pub(crate) struct Subscriptions {
    _held: Vec<zenoh::pubsub::Subscriber<()>>,
    inputs: mpsc::Receiver<Input>,
    /// Where the replies of [`ask_who_is_alive`] go.
    asking: mpsc::Sender<Input>,
    latest: Arc<Latest>,
}

/// Queues `input` on the first lane; a full backlog drops it (logged).
fn send(tx: &mpsc::Sender<Input>, input: Input) {
    if tx.try_send(input).is_err() {
        tracing::warn!("ingest backlog full: sample dropped");
    }
}

/// Declares the subscriptions and asks who is alive.
pub(crate) async fn subscribe(session: &zenoh::Session) -> Result<Subscriptions, SupervisorError> {
    let (tx, inputs) = mpsc::channel(INGEST_BACKLOG);
    let zerr = |e: zenoh::Error| SupervisorError::Zenoh(e.to_string());
    let mut held = Vec::new();

    let t = tx.clone();
    held.push(
        session
            .liveliness()
            .declare_subscriber(keys::every_robot(RobotTopic::Alive))
            .history(true)
            .callback(move |s: Sample| {
                if let Some(robot) = robot_of(&s) {
                    send(
                        &t,
                        Input::Alive {
                            robot,
                            up: s.kind() == SampleKind::Put,
                        },
                    );
                }
            })
            .await
            .map_err(zerr)?,
    );
    // The controllers' events, from every session (a controller may share
    // this one, as in `strata up`), and the policy events of other
    // supervisors: this one's own are streamed already. A policy event is
    // taken only from `policy`, and a controller's only from `events`.
    let streams = [
        (RobotTopic::Events, Locality::Any, false),
        (RobotTopic::Policy, Locality::Remote, true),
    ];
    for (topic, origin, policies) in streams {
        let t = tx.clone();
        held.push(
            session
                .declare_subscriber(keys::every_robot(topic))
                .allowed_origin(origin)
                .callback(move |s: Sample| {
                    let at = Instant::now();
                    let Some(robot) = robot_of(&s) else { return };
                    match from_json_slice::<EventMsg>(&s.payload().to_bytes()) {
                        Ok(event) if matches!(event, EventMsg::Policy { .. }) == policies => {
                            send(&t, Input::Event { robot, at, event })
                        }
                        Ok(_) => tracing::debug!(key = %s.key_expr(), "event on the wrong key"),
                        Err(e) => {
                            tracing::debug!(key = %s.key_expr(), error = %e, "unreadable event")
                        }
                    }
                })
                .await
                .map_err(zerr)?,
        );
    }
    let latest = Arc::new(Latest::default());
    for topic in [PrimitiveTopic::Goal, PrimitiveTopic::State] {
        let slots = latest.clone();
        held.push(
            session
                .declare_subscriber(format!("{}/*/primitives/*/{}", keys::ROOT, topic.as_str()))
                .callback(move |s: Sample| {
                    let Ok((robot, primitive, _)) =
                        keys::parse_primitive_key(s.key_expr().as_str())
                    else {
                        return;
                    };
                    let (robot, primitive) = (robot.to_string(), primitive.to_string());
                    let bytes = s.payload().to_bytes();
                    let input = match topic {
                        PrimitiveTopic::Goal => from_json_slice(&bytes).map(|goal| Input::Goal {
                            robot,
                            primitive,
                            goal,
                        }),
                        _ => from_json_slice(&bytes).map(|state| Input::State {
                            robot,
                            primitive,
                            state,
                            at: Instant::now(),
                        }),
                    };
                    match input {
                        Ok(i) => slots.put(i),
                        Err(e) => {
                            tracing::debug!(key = %s.key_expr(), error = %e, "unreadable sample")
                        }
                    }
                })
                .await
                .map_err(zerr)?,
        );
    }
    let slots = latest.clone();
    held.push(
        session
            .declare_subscriber(keys::every_robot(RobotTopic::Telemetry))
            .callback(move |s: Sample| {
                let Some(robot) = robot_of(&s) else { return };
                match from_json_slice::<TelemetryMsg>(&s.payload().to_bytes()) {
                    Ok(telemetry) => slots.put(Input::Telemetry { robot, telemetry }),
                    Err(e) => {
                        tracing::debug!(key = %s.key_expr(), error = %e, "unreadable telemetry")
                    }
                }
            })
            .await
            .map_err(zerr)?,
    );
    ask_who_is_alive(session, &tx).await?;
    Ok(Subscriptions {
        _held: held,
        inputs,
        asking: tx,
        latest,
    })
}

/// How often the supervisor asks who is alive again. The liveliness
/// subscription reports tokens as they come and go; the question finds a
/// controller whose token declaration this session missed (seen through a
/// router when the supervisor and the controller start together), within
/// this period. It only ever finds controllers up: a token's withdrawal
/// comes through the subscription, after any reply that still held it.
const ASK_ALIVE_EVERY: Duration = Duration::from_secs(2);

/// A liveliness query on `strata/*/alive`: each token found is an `Alive`
/// input (up).
async fn ask_who_is_alive(
    session: &zenoh::Session,
    tx: &mpsc::Sender<Input>,
) -> Result<(), SupervisorError> {
    let t = tx.clone();
    session
        .liveliness()
        .get(keys::every_robot(RobotTopic::Alive))
        .callback(move |reply: Reply| {
            if let Ok(s) = reply.result()
                && let Some(robot) = robot_of(s)
            {
                send(&t, Input::Alive { robot, up: true });
            }
        })
        .await
        .map_err(|e| SupervisorError::Zenoh(e.to_string()))?;
    Ok(())
}

/// The `<robot>` of `strata/<robot>/...`.
fn robot_of(s: &Sample) -> Option<String> {
    let mut chunks = s.key_expr().as_str().split('/');
    (chunks.next() == Some(keys::ROOT)).then_some(())?;
    let robot = chunks.next()?;
    Id::new(robot).ok().map(|_| robot.to_string())
}

/// The ingest loop: runs until `stop` turns true or is dropped. A panic
/// while handling one input drops that input only: it is logged and
/// streamed as a `fault` event of its robot, and the loop goes on (the
/// robots' locks are taken over after a panic, see [`crate::robots`]).
pub(crate) async fn run(state: AppState, mut subs: Subscriptions, mut stop: watch::Receiver<bool>) {
    // The first question is `subscribe`'s; the next one period later.
    let mut ask = tokio::time::interval_at(
        tokio::time::Instant::now() + ASK_ALIVE_EVERY,
        ASK_ALIVE_EVERY,
    );
    ask.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        let first_lane = tokio::select! {
            biased;
            _ = stop.wait_for(|s| *s) => return,
            _ = ask.tick() => {
                let (session, asking) = (state.session().clone(), subs.asking.clone());
                tokio::spawn(async move {
                    if let Err(e) = ask_who_is_alive(&session, &asking).await {
                        tracing::warn!(error = %e, "asking who is alive failed");
                    }
                });
                continue;
            }
            input = subs.inputs.recv() => match input {
                Some(i) => Some(i),
                None => return,
            },
            () = subs.latest.ready.notified() => None,
        };
        for input in subs.latest.take() {
            guarded(&state, input).await;
        }
        if let Some(input) = first_lane {
            guarded(&state, input).await;
        }
    }
}

/// Handles one input; a panic drops that input only: it is logged and
/// streamed as a `fault` event of its robot.
async fn guarded(state: &AppState, input: Input) {
    let robot = input.robot().to_string();
    if let Err(panic) = AssertUnwindSafe(handle(state, input)).catch_unwind().await {
        let why = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".to_string());
        let detail = format!("handling an input panicked ({why}); the input was dropped");
        tracing::error!(robot, detail, "ingest fault");
        state.broadcast(
            &robot,
            AnyEvent::Supervisor(SupervisorEvent::Fault { detail }),
        );
    }
}

async fn handle(state: &AppState, input: Input) {
    match input {
        #[cfg(test)]
        Input::Panic { .. } => panic!("an injected fault"),
        Input::Alive { robot, up } => {
            let r = state.robots().get_or_discover(&robot);
            let (changed, stamp) =
                r.with_live(|l| (std::mem::replace(&mut l.alive, up) != up, l.stamp));
            if !changed {
                return;
            }
            let event = EventMsg::Controller {
                status: if up {
                    ControllerStatus::Up
                } else {
                    ControllerStatus::Down
                },
                reason: (!up).then(|| "liveliness token withdrawn".to_string()),
                stamp,
            };
            state.broadcast(&robot, AnyEvent::Wire(event));
            if up {
                tokio::spawn(controller_up(state.clone(), r));
            }
        }
        Input::Goal {
            robot,
            primitive,
            goal,
        } => {
            let r = state.robots().get_or_discover(&robot);
            r.with_live(|l| l.primitives.entry(primitive).or_default().goal_seen(&goal));
        }
        Input::State {
            robot,
            primitive,
            state: msg,
            at,
        } => {
            let r = state.robots().get_or_discover(&robot);
            let decision = r.with_live(|l| {
                l.stamp = l.stamp.max(msg.stamp);
                let (feasible, stamp) = (msg.feasible, msg.stamp);
                let track = l.primitives.entry(primitive.clone()).or_default();
                let flipped = track.feasible && !feasible;
                track.feasibility(feasible);
                track.state = Some(msg);
                if !flipped {
                    return None;
                }
                decide(l, &primitive).map(|d| (d, primitive.clone(), stamp))
            });
            if let Some((decision, primitive, stamp)) = decision {
                react(state, r, decision, primitive, stamp, at).await;
            }
        }
        Input::Telemetry { robot, telemetry } => {
            // Only robots known otherwise: telemetry alone discovers none.
            if let Some(r) = state.robots().get(&robot) {
                r.with_live(|l| l.telemetry = Some(telemetry));
            }
        }
        Input::Event { robot, at, event } => {
            let r = state.robots().get_or_discover(&robot);
            let decision = r.with_live(|l| {
                let EventMsg::Feasibility {
                    primitive,
                    feasible,
                    stamp,
                    ..
                } = &event
                else {
                    return None;
                };
                l.stamp = l.stamp.max(*stamp);
                let track = l.primitives.entry(primitive.clone()).or_default();
                let flipped = track.feasible && !*feasible;
                track.feasibility(*feasible);
                if !flipped {
                    return None;
                }
                decide(l, primitive).map(|d| (d, primitive.clone(), *stamp))
            });
            state.broadcast(&robot, AnyEvent::Wire(event));
            if let Some((decision, primitive, stamp)) = decision {
                react(state, r, decision, primitive, stamp, at).await;
            }
        }
    }
}

/// Carries out a policy decision and publishes its `policy` event, whose
/// detail ends with the reaction time. `halt` and `retreat` send their
/// goals together as one `actions` query and wait for the controller's
/// answer (`SupervisorConfig::action_timeout`): the reaction time ends at
/// its reply, and a refusal or no answer is said in the event's detail (and
/// not counted as a reaction). `switch` times the spec leaving.
async fn react(
    state: &AppState,
    robot: Arc<Robot>,
    decision: crate::policy::Decision,
    primitive: String,
    stamp: f64,
    at: Instant,
) {
    let event = move |detail: String, reaction: f64| EventMsg::Policy {
        behaviour: decision.behaviour.clone(),
        primitive: primitive.clone(),
        action: decision.policy,
        detail: format!("{detail} (reaction {:.3} ms)", reaction * 1e3),
        stamp,
    };
    match decision.action {
        Action::Nothing => {
            let reaction = at.elapsed().as_secs_f64();
            robot.record_reaction(reaction);
            publish(state, &robot.id, event(decision.detail.clone(), reaction)).await;
        }
        Action::Goals(ref goals) => {
            // The goals are in force from now on for the loop, which goes
            // on with the primitive's states before the reply comes: were
            // they recorded at the reply, a feasible state arriving first
            // would make the unreachable goal they replace the next retreat
            // target.
            robot.with_live(|l| {
                for (p, goal) in goals {
                    l.primitives.entry(p.clone()).or_default().goal_seen(goal);
                }
            });
            let sent = send_actions(state, &robot.id, decision.policy, goals).await;
            let state = state.clone();
            let detail = decision.detail.clone();
            // The reply is awaited off the loop, which goes on with the
            // inputs of every robot meanwhile.
            tokio::spawn(async move {
                let applied = match sent {
                    Ok(replies) => actions_applied(&state, &robot.id, replies).await,
                    Err(e) => Err(e.detail),
                };
                let reaction = at.elapsed().as_secs_f64();
                let detail = match applied {
                    Ok(()) => {
                        robot.record_reaction(reaction);
                        detail
                    }
                    Err(why) => format!("{detail}; not applied: {why}"),
                };
                publish(&state, &robot.id, event(detail, reaction)).await;
            });
        }
        Action::Switch(ref fallback) => {
            let Some(spec) = robot.behaviour(fallback) else {
                let reaction = at.elapsed().as_secs_f64();
                let detail = format!("the fallback {fallback} is not in the library");
                publish(state, &robot.id, event(detail, reaction)).await;
                return;
            };
            let state = state.clone();
            let detail = decision.detail.clone();
            // The activation waits for the controller's reply: off the loop.
            // The `policy` event is streamed as the spec leaves, so it comes
            // before the `behaviour` event of the reply.
            tokio::spawn(async move {
                let (tx, rx) = tokio::sync::oneshot::channel();
                let (st, r, on_sent) = (state.clone(), robot.clone(), event.clone());
                let result = activate(&state, &robot, &spec, ActivationSource::Policy, move || {
                    let reaction = at.elapsed().as_secs_f64();
                    r.record_reaction(reaction);
                    let e = on_sent(detail, reaction);
                    st.broadcast(&r.id, AnyEvent::Wire(e.clone()));
                    let _ = tx.send(e);
                })
                .await;
                match (rx.await, result) {
                    (Ok(e), _) => put_event(&state, &robot.id, &e).await,
                    (Err(_), Err(err)) => {
                        let reaction = at.elapsed().as_secs_f64();
                        let detail = format!("switch to {} not sent: {}", spec.name, err.detail);
                        publish(&state, &robot.id, event(detail, reaction)).await;
                    }
                    (Err(_), Ok(_)) => {}
                }
            });
        }
    }
}

/// Sends a policy's goals on `strata/<robot>/actions` (the controller's
/// reserved lane), [`MAX_ACTION_GOALS`] a query; returns their reply channels.
async fn send_actions(
    state: &AppState,
    robot: &str,
    policy: strata_schemas::Policy,
    goals: &[(String, GoalMsg)],
) -> Result<Vec<FifoChannelHandler<Reply>>, ApiError> {
    let key = keys::actions(&id(robot)?);
    let policy = serde_json::to_value(policy)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let mut sent = Vec::new();
    for chunk in goals.chunks(MAX_ACTION_GOALS) {
        let msg = ActionMsg {
            policy: policy.clone(),
            goals: chunk
                .iter()
                .map(|(primitive, goal)| ActionGoal {
                    primitive: primitive.clone(),
                    goal: goal.clone(),
                })
                .collect(),
        };
        let payload = serde_json::to_vec(&msg).map_err(|_| ApiError::bad_gateway(robot))?;
        let timeout = state.config().action_timeout;
        sent.push(query(state, robot, key.clone(), Some(payload), timeout).await?);
    }
    Ok(sent)
}

/// Waits for the controller's answer to each `actions` query; the first
/// refusal (its code and message) or missing answer is the error.
async fn actions_applied(
    state: &AppState,
    robot: &str,
    replies: Vec<FifoChannelHandler<Reply>>,
) -> Result<(), String> {
    let timeout = state.config().action_timeout;
    for r in replies {
        match first_reply(timeout, robot, r).await {
            Ok(Ok(_)) => {}
            Ok(Err(bytes)) => {
                return Err(match from_json_slice::<ErrorMsg>(&bytes) {
                    Ok(e) => format!("refused by the controller ({}: {})", e.code, e.message),
                    Err(_) => "refused by the controller".to_string(),
                });
            }
            Err(_) => {
                return Err(format!(
                    "no answer from the controller within {} ms",
                    timeout.as_millis()
                ));
            }
        }
    }
    Ok(())
}

/// A controller came up (or back). The behaviour it runs is read first:
/// the supervisor's own still running there (a link flap, a router
/// restart) is kept as it is, with the goals in force read from the
/// controller and nothing sent, so nothing moves that was not commanded;
/// one the supervisor had not recorded is adopted; a controller that came
/// back running another (a restart with its default) gets the
/// supervisor's applied again.
async fn controller_up(state: AppState, robot: Arc<Robot>) {
    let running = match active_behaviour(&state, &robot).await {
        Ok(spec) => spec,
        Err(e) => {
            tracing::warn!(robot = %robot.id, detail = %e.detail, "reading the controller's behaviour failed");
            return;
        }
    };
    match robot.with_live(|l| l.active.clone()) {
        Some(ours) if ours != running => {
            if let Err(e) =
                activate(&state, &robot, &ours, ActivationSource::Reapplied, || {}).await
            {
                tracing::warn!(robot = %robot.id, detail = %e.detail, "re-applying the active behaviour failed");
            }
        }
        Some(_) => adopt_goals(&state, &robot).await,
        None => {
            let adopted = robot.with_live(|l| l.active.is_none());
            if adopted {
                let name = running.name.clone();
                robot.set_active(running);
                adopt_goals(&state, &robot).await;
                state.broadcast(
                    &robot.id,
                    AnyEvent::Supervisor(SupervisorEvent::Behaviour {
                        behaviour: name,
                        source: ActivationSource::Adopted,
                    }),
                );
            }
        }
    }
}

/// Records the goals in force on `robot`'s controller (its primitives
/// listing) as the goals seen, for the policies that restore or hold them.
async fn adopt_goals(state: &AppState, robot: &Robot) {
    match primitives(state, robot).await {
        Ok(listing) => robot.with_live(|l| {
            for p in listing {
                l.primitives
                    .entry(p.name)
                    .or_default()
                    .goal_adopted(&p.goal);
            }
        }),
        Err(e) => {
            tracing::warn!(robot = %robot.id, detail = %e.detail, "reading the controller's goals failed")
        }
    }
}

#[cfg(test)]
mod tests {
    use strata_testkit::net::{TIMEOUT, lonely_peer};

    use super::*;
    use crate::config::SupervisorConfig;
    use crate::events::RobotEvent;

    /// The ingest loop on a supervisor with an empty robots folder, fed by
    /// hand: `tx` is the first lane, `latest` the slots.
    struct Ingest {
        state: AppState,
        events: tokio::sync::broadcast::Receiver<RobotEvent>,
        tx: mpsc::Sender<Input>,
        latest: Arc<Latest>,
        ingest: tokio::task::JoinHandle<()>,
        _robots: tempfile::TempDir,
    }

    impl Ingest {
        async fn start() -> Ingest {
            let robots = tempfile::tempdir().unwrap();
            let config = SupervisorConfig {
                robots_dir: robots.path().to_path_buf(),
                ..SupervisorConfig::default()
            };
            let state = AppState::new(lonely_peer().await, config).unwrap();
            let events = state.subscribe();
            let (tx, inputs) = mpsc::channel(4);
            let latest = Arc::new(Latest::default());
            let subs = Subscriptions {
                _held: Vec::new(),
                inputs,
                asking: tx.clone(),
                latest: latest.clone(),
            };
            let ingest = tokio::spawn(run(state.clone(), subs, state.stopping()));
            Ingest {
                state,
                events,
                tx,
                latest,
                ingest,
                _robots: robots,
            }
        }
    }

    /// Stops the supervisor and waits for its ingest loop to end.
    async fn stop(state: &AppState, ingest: tokio::task::JoinHandle<()>) {
        state.stop();
        tokio::time::timeout(TIMEOUT, ingest)
            .await
            .unwrap()
            .unwrap();
    }

    /// A panic while handling one input (injected) is a `fault` event of
    /// its robot, and the next input is handled as usual.
    #[tokio::test(flavor = "multi_thread")]
    async fn a_panic_handling_one_input_is_a_fault_event_and_the_ingest_loop_goes_on() {
        let Ingest {
            state,
            mut events,
            tx,
            latest: _,
            ingest,
            _robots,
        } = Ingest::start().await;
        tx.send(Input::Panic { robot: "r1".into() }).await.unwrap();
        tx.send(Input::Alive {
            robot: "r2".into(),
            up: true,
        })
        .await
        .unwrap();
        let mut next = async || {
            tokio::time::timeout(TIMEOUT, events.recv())
                .await
                .unwrap()
                .unwrap()
        };
        let RobotEvent { robot, event, .. } = next().await;
        assert_eq!(robot, "r1");
        let AnyEvent::Supervisor(SupervisorEvent::Fault { detail }) = event else {
            panic!("{event:?}")
        };
        assert!(detail.contains("an injected fault"), "{detail}");
        let RobotEvent { robot, event, .. } = next().await;
        assert_eq!(robot, "r2");
        assert_eq!(event.kind(), "controller");
        assert!(state.robots().get("r2").unwrap().with_live(|l| l.alive));
        stop(&state, ingest).await;
    }

    fn goal(robot: &str, primitive: &str, x: f64) -> Input {
        Input::Goal {
            robot: robot.into(),
            primitive: primitive.into(),
            goal: GoalMsg {
                position: Some([x, 0.0, 0.0]),
                ..GoalMsg::default()
            },
        }
    }

    /// A goal flood leaves two pending goals per robot and primitive, the
    /// newest and the merge of those it replaced: the loop's work does not
    /// grow with the flood, and the goal before the newest is still known.
    #[test]
    fn a_goal_flood_keeps_the_newest_goal_of_each_primitive_and_the_one_before() {
        let latest = Latest::default();
        for i in 0..10_000 {
            latest.put(goal("r1", "hand", i as f64));
        }
        latest.put(goal("r1", "head", -1.0));
        latest.put(goal("r2", "hand", -2.0));
        let mut pending: Vec<(String, String, f64)> = latest
            .take()
            .into_iter()
            .map(|i| match i {
                Input::Goal {
                    robot,
                    primitive,
                    goal,
                } => (robot, primitive, goal.position.unwrap()[0]),
                other => panic!("{other:?}"),
            })
            .collect();
        pending.sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)).then(a.2.total_cmp(&b.2)));
        assert_eq!(
            pending,
            [
                ("r1".into(), "hand".into(), 9998.0),
                ("r1".into(), "hand".into(), 9999.0),
                ("r1".into(), "head".into(), -1.0),
                ("r2".into(), "hand".into(), -2.0),
            ]
        );
        assert!(latest.take().is_empty());
    }

    /// A controller whose token is declared but whose `Put` this session
    /// never delivered, or whose token it was told had gone while it had
    /// not (both seen through a router), is alive again once the ingest
    /// loop asks who is alive.
    #[tokio::test(flavor = "multi_thread")]
    async fn asking_who_is_alive_finds_a_token_the_subscription_missed() {
        let Ingest {
            state, tx, ingest, ..
        } = Ingest::start().await;
        let _token = state
            .session()
            .liveliness()
            .declare_token("strata/r1/alive")
            .await
            .unwrap();
        let alive = || {
            state
                .robots()
                .get("r1")
                .is_some_and(|r| r.with_live(|l| l.alive))
        };
        let until_alive = async {
            while !alive() {
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        };
        tokio::time::timeout(TIMEOUT, until_alive).await.unwrap();
        tx.send(Input::Alive {
            robot: "r1".into(),
            up: false,
        })
        .await
        .unwrap();
        let until_down = async {
            while alive() {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        };
        tokio::time::timeout(TIMEOUT, until_down).await.unwrap();
        let again = async {
            while !alive() {
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        };
        tokio::time::timeout(2 * ASK_ALIVE_EVERY + TIMEOUT / 10, again)
            .await
            .expect("not found alive again by asking");
        stop(&state, ingest).await;
    }

    /// Under a flood of goals, a liveliness change on the first lane is
    /// handled at once: it never waits behind the flood.
    #[tokio::test(flavor = "multi_thread")]
    async fn a_goal_flood_does_not_hold_up_liveliness_and_events() {
        let Ingest {
            state,
            mut events,
            tx,
            latest,
            ingest,
            _robots,
        } = Ingest::start().await;
        let flood = {
            let latest = latest.clone();
            std::thread::spawn(move || {
                for i in 0..200_000 {
                    latest.put(goal("r1", "hand", i as f64));
                }
            })
        };
        tx.send(Input::Alive {
            robot: "r1".into(),
            up: true,
        })
        .await
        .unwrap();
        let RobotEvent { robot, event, .. } = tokio::time::timeout(TIMEOUT, events.recv())
            .await
            .unwrap()
            .unwrap();
        assert_eq!((robot.as_str(), event.kind()), ("r1", "controller"));
        flood.join().unwrap();
        stop(&state, ingest).await;
    }
}
