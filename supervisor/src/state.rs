//! The state every HTTP handler and Zenoh task shares.

use std::sync::Arc;

use tokio::sync::{broadcast, watch};

use crate::config::{SupervisorConfig, generate_token};
use crate::error::SupervisorError;
use crate::events::{AnyEvent, RobotEvent};
use crate::robots::Robots;

/// How many events a slow SSE client may fall behind before it skips some.
const EVENT_BACKLOG: usize = 1024;

/// The supervisor's shared state: cheap to clone.
#[derive(Clone, Debug)]
pub struct AppState {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    session: zenoh::Session,
    config: SupervisorConfig,
    token: String,
    robots: Robots,
    events: broadcast::Sender<RobotEvent>,
    stop: watch::Sender<bool>,
}

impl AppState {
    /// Loads the robots of `config.robots_dir` (models and behaviour
    /// libraries) and fixes the token (`config.token` or a generated one).
    /// Nothing runs yet: [`crate::start`] also discovers controllers and
    /// serves HTTP; a state made here alone sees every controller as absent.
    pub fn new(session: zenoh::Session, config: SupervisorConfig) -> Result<Self, SupervisorError> {
        let robots = Robots::load(&config.robots_dir, config.state_dir.as_deref())?;
        let token = config.token.clone().unwrap_or_else(generate_token);
        let (events, _) = broadcast::channel(EVENT_BACKLOG);
        let (stop, _) = watch::channel(false);
        Ok(AppState {
            inner: Arc::new(Inner {
                session,
                config,
                token,
                robots,
                events,
                stop,
            }),
        })
    }

    /// The bearer token of the write routes.
    pub fn token(&self) -> &str {
        &self.inner.token
    }

    /// The settings.
    pub fn config(&self) -> &SupervisorConfig {
        &self.inner.config
    }

    /// Every event streamed from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<RobotEvent> {
        self.inner.events.subscribe()
    }

    /// Turns true when the supervisor stops (event streams end then).
    pub(crate) fn stopping(&self) -> watch::Receiver<bool> {
        self.inner.stop.subscribe()
    }

    /// Stops the server, the event streams and the ingest loop.
    pub(crate) fn stop(&self) {
        self.inner.stop.send_replace(true);
    }

    pub(crate) fn session(&self) -> &zenoh::Session {
        &self.inner.session
    }

    pub(crate) fn robots(&self) -> &Robots {
        &self.inner.robots
    }

    /// Streams an event to the SSE clients.
    pub(crate) fn broadcast(&self, robot: &str, event: AnyEvent) {
        // No receiver is not an error: nobody is listening.
        let _ = self.inner.events.send(RobotEvent {
            robot: robot.to_string(),
            event,
        });
    }
}
