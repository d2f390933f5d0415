//! # strata-supervisor
//!
//! Strata's HTTP supervisor (issue #6, DESIGN.md §6): it discovers running
//! controllers by their Zenoh liveliness tokens, holds a behaviour library
//! per robot, validates and activates compositions on demand, streams
//! events, and applies each behaviour's infeasibility policy.
//!
//! ## Use
//! ```no_run
//! # async fn run(session: zenoh::Session) -> Result<(), strata_supervisor::SupervisorError> {
//! let handle = strata_supervisor::start(session, strata_supervisor::SupervisorConfig::from_env()).await?;
//! println!("supervisor on http://{} (token {})", handle.local_addr(), handle.token());
//! handle.shutdown().await;
//! # Ok(()) }
//! ```
//! [`router`] gives the axum router alone for tests; [`AppState::new`]
//! makes its state without discovering anything.
//!
//! ## Robots and behaviours
//! Every `<robots_dir>/<robot>/<robot>.urdf` is a robot (its id is the
//! folder name), loaded as the controller loads it (`strata_model::robot`:
//! floating base, `collision.json` beside it when present, else the URDF's
//! `<collision>` elements; a collision model that does not load is logged
//! as a warning and the robot has none; a robot whose model does not load
//! is skipped with a warning naming it). Its `behaviours/*.json` are the
//! library, loaded at start (`strata_behaviours::library_files` and
//! `read_behaviour`); a file that does not validate is skipped with a
//! warning naming it. A behaviour name belongs to the first file declaring
//! it (the robot's folder before the state folder, each in file-name
//! order): a later file declaring it too is skipped with a warning naming
//! both files. `POST /v1/robots/{robot}/behaviours` adds to the library; with
//! a state folder (`SupervisorConfig::state_dir`, `--state-dir`) the
//! behaviour is also written there (`behaviours/<robot>/<name>.json`,
//! atomically and synced before the 201) and read back at the next start. A composition is validated
//! before anything is sent: `BehaviourSpec` parsing, a trial build of its
//! controller on the model (`strata_behaviours::build_controller`: `to_spec`,
//! the obstacles, `strata_control::Controller::new`), and
//! fallbacks that must name behaviours of the library; each failure is a
//! 422 with the JSON path of the field. Robots discovered alive that have
//! no folder are listed, without a model; behaviours cannot be validated,
//! added or activated for them (404).
//!
//! ## The Zenoh contract
//! - `strata/*/alive` (liveliness subscriber with history, and a
//!   liveliness get at start): which controllers are up; every change is a
//!   `controller` event (its `stamp` is the latest controller time seen).
//! - `strata/<robot>/behaviour`: a get without payload reads the active
//!   behaviour, with a `BehaviourSpec` payload activates one; an error
//!   reply carries an `ErrorMsg` (a 422 with its code and path).
//! - `strata/<robot>/primitives`: the listing of `GET .../primitives`.
//! - `strata/*/primitives/*/state` and `.../goal` are followed: the latest
//!   state of each primitive, and every goal sent (by this supervisor or a
//!   teleoperation client).
//! - `strata/<robot>/actions`: a query whose payload is an `ActionMsg`
//!   carries the goals of a `halt` or `retreat` to the controller's reserved
//!   lane (at most `MAX_ACTION_GOALS` a query); its reply says whether they
//!   were applied.
//! - `strata/*/telemetry` is followed: the latest of each robot's
//!   controller is on `GET /v1/robots` (`telemetry`).
//! - `strata/*/events` is followed and streamed, from other sessions and
//!   from its own (a controller sharing it, as in `strata up`); the
//!   supervisor publishes its own `policy` events there and streams them
//!   once.
//!
//! ## Policies
//! See [`policy`]: when a primitive of the active behaviour becomes
//! infeasible, `BehaviourSpec::policy_for` picks
//! halt, retreat, switch or notify. The reaction time (event receipt to the
//! controller's reply accepting a `halt` or `retreat`, or to a `switch`'s
//! spec sent) ends the `policy` event's detail (`(reaction 0.120 ms)`)
//! and is summed up per robot on `GET /v1/robots` (`policy_reaction`: last,
//! max and a histogram; see [`reaction`]). Goals the controller refuses or
//! does not answer within `SupervisorConfig::action_timeout` are said in the
//! `policy` event (`not applied: ...`) and are not counted as a reaction.
//! A flip is seen on whichever comes first: a
//! `feasibility` event, or a state publication whose `feasible` flag
//! dropped (the same flag, with the controller's hysteresis); the second
//! sighting of one flip does nothing.
//!
//! ## Resilience
//! When a controller's token returns, the active behaviour is re-applied;
//! when the supervisor finds a running controller and knows no active
//! behaviour for it (its own restart), it adopts the controller's. Locks
//! are never held across an await. A panic while the ingest loop handles
//! one input drops that input, is logged and streamed as a `fault` event,
//! and the loop goes on; a handler of an HTTP request that panics answers
//! a 500 problem.
//!
//! ## Events
//! Every event streamed gets the next id and goes into a log of the latest
//! `SupervisorConfig::event_log` (4096); `GET /v1/events` with
//! `Last-Event-ID` (or `?since=`) replays the logged events after that id,
//! then goes on live, without a gap or a repeat, and says with a
//! `lagged: <n> events lost` comment what left the log before it could be
//! sent (see [`http`]).
//!
//! ## HTTP limits
//! At most `SupervisorConfig::max_connections` (256) connections are open
//! at once (the next ones wait to be accepted); request bodies are limited
//! to `body_limit` (256 KiB, a 413); every request but the event stream
//! ends at `request_timeout` (10 s, a 408, also for a body that stalls);
//! event streams send a keep-alive comment every `sse_keep_alive` (15 s).
//!
//! ## Limits
//! - A `PATCH` is checked for numbers and shapes (and gains against what
//!   the supervisor knows of the primitive's gains), not for which fields
//!   the primitive's kind accepts: the controller refuses those with a
//!   `rejected_input` event.
//! - `halt` holds point tasks (position, pose, centre of mass) only: a
//!   state publication has no orientation or posture readout.
//! - Without a state folder, behaviours added over HTTP are lost on restart.
//! - Event ids count from the supervisor's start time (microseconds since
//!   the Unix epoch), so that a client resuming with an id of an earlier run
//!   is told its events are not kept; the log is in memory only.
//! - An idle connection (kept alive, or one that never sends a request)
//!   holds its place under the connection limit until the client closes
//!   it; an event stream's dead client is noticed at the next keep-alive.
//! - Events of the supervisor's own (a behaviour activated) are the
//!   `behaviour` type of [`SupervisorEvent`], not part of `EventMsg`.
#![warn(missing_docs)]

mod config;
mod error;
pub mod events;
pub mod http;
mod link;
mod listener;
pub mod policy;
mod problem;
pub mod reaction;
mod robots;
mod state;
mod tls;
mod validate;

use std::convert::Infallible;
use std::net::SocketAddr;

use axum::Extension;
use axum::extract::ConnectInfo;
use axum::serve::IncomingStream;
use tokio::task::JoinHandle;
use tower::Layer;

use crate::listener::Limited;
use crate::tls::TlsListener;

pub use config::{SupervisorConfig, TOKEN_ENV};
pub use error::SupervisorError;
pub use events::{ActivationSource, AnyEvent, RobotEvent, SupervisorEvent};
pub use http::router;
pub use problem::{ApiError, PROBLEM_JSON, Problem};
pub use state::AppState;
pub use tls::{HANDSHAKE_TIMEOUT, TlsIdentity};

/// A running supervisor.
#[derive(Debug)]
pub struct SupervisorHandle {
    state: AppState,
    local_addr: SocketAddr,
    server: JoinHandle<()>,
    ingest: JoinHandle<()>,
}

/// Loads the robots, follows the controllers over `session`, and serves
/// the HTTP API on `config.bind`.
pub async fn start(
    session: zenoh::Session,
    config: SupervisorConfig,
) -> Result<SupervisorHandle, SupervisorError> {
    serve(AppState::new(session, config)?).await
}

/// [`start`] with a state made beforehand (to subscribe to its events
/// before anything is discovered).
pub async fn serve(state: AppState) -> Result<SupervisorHandle, SupervisorError> {
    let bind = state.config().bind;
    let listener =
        tokio::net::TcpListener::bind(bind)
            .await
            .map_err(|e| SupervisorError::Bind {
                addr: bind.to_string(),
                message: e.to_string(),
            })?;
    let local_addr = listener.local_addr().map_err(|e| SupervisorError::Bind {
        addr: bind.to_string(),
        message: e.to_string(),
    })?;
    let tls = match &state.config().tls {
        Some(identity) => Some(identity.server_config()?),
        None => None,
    };
    let subs = link::subscribe(state.session()).await?;
    let ingest = tokio::spawn(link::run(state.clone(), subs, state.stopping()));
    let listener = Limited::new(listener, state.config().max_connections);
    let server = match tls {
        Some(config) => {
            let listener =
                TlsListener::new(listener, config).map_err(|e| SupervisorError::Bind {
                    addr: bind.to_string(),
                    message: e.to_string(),
                })?;
            spawn_server(&state, listener)
        }
        None => spawn_server(&state, listener),
    };
    Ok(SupervisorHandle {
        state,
        local_addr,
        server,
        ingest,
    })
}

/// Serves the API on `listener` until the state stops. Each connection's
/// router gets its peer's address (what `into_make_service_with_connect_info`
/// gives a plain `TcpListener`).
fn spawn_server<L>(state: &AppState, listener: L) -> JoinHandle<()>
where
    L: axum::serve::Listener<Addr = SocketAddr>,
{
    let routes = router(state.clone());
    let app = tower::service_fn(move |incoming: IncomingStream<'_, L>| {
        let peer = ConnectInfo(*incoming.remote_addr());
        std::future::ready(Ok::<_, Infallible>(Extension(peer).layer(routes.clone())))
    });
    let mut until = state.stopping();
    tokio::spawn(async move {
        let served = axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = until.wait_for(|s| *s).await;
            })
            .await;
        if let Err(e) = served {
            tracing::error!(error = %e, "HTTP server failed");
        }
    })
}

impl SupervisorHandle {
    /// Where the HTTP server listens.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The bearer token of the write routes (print it once).
    pub fn token(&self) -> &str {
        self.state.token()
    }

    /// The shared state (for [`router`] in tests, or to follow events).
    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Stops serving (open event streams end) and undeclares the
    /// subscriptions; the controllers keep running.
    pub async fn shutdown(self) {
        self.state.stop();
        let _ = self.server.await;
        let _ = self.ingest.await;
    }
}
