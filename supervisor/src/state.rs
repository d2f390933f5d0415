//! The state every HTTP handler and Zenoh task shares.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::{SystemTime, UNIX_EPOCH};

use tokio::sync::{broadcast, watch};

use crate::config::{SupervisorConfig, generate_token};
use crate::error::SupervisorError;
use crate::events::{AnyEvent, RobotEvent};
use crate::robots::{Robots, lock};

/// How many events a receiver may fall behind before it lags (an event
/// stream then catches up from the log).
pub(crate) const EVENT_BACKLOG: usize = 1024;

/// The latest events, by id.
#[derive(Debug)]
struct EventLog {
    /// The id of this run's first event.
    first: u64,
    /// The id of the next event.
    next: u64,
    /// The latest events, oldest first; at most `capacity`.
    events: VecDeque<RobotEvent>,
    capacity: usize,
}

/// What a client that has seen the events up to an id gets from the log.
#[derive(Debug)]
pub(crate) struct Replay {
    /// What was lost, for a `lagged` comment; `None` when nothing was.
    pub lost: Option<String>,
    /// The logged events after the id, oldest first.
    pub events: Vec<RobotEvent>,
}

impl EventLog {
    fn new(capacity: usize) -> Self {
        let first = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(1, |d| d.as_micros().max(1) as u64);
        EventLog {
            first,
            next: first,
            events: VecDeque::with_capacity(capacity.min(EVENT_BACKLOG)),
            capacity,
        }
    }

    /// The events after `seen` (the id of the last event the client has):
    /// all of this run's when `seen` is not one of its ids.
    fn after(&self, seen: u64) -> Replay {
        let oldest = self.events.front().map_or(self.next, |e| e.id);
        let earlier_run = seen.saturating_add(1) < self.first || seen >= self.next;
        let from = if earlier_run { self.first } else { seen + 1 };
        let missing = oldest.saturating_sub(from);
        let lost = match (earlier_run, missing) {
            (false, 0) => None,
            (false, n) => Some(format!("lagged: {n} events lost")),
            (true, 0) => Some(format!(
                "lagged: event {seen} is of an earlier run of the supervisor, whose events are not kept"
            )),
            (true, n) => Some(format!(
                "lagged: event {seen} is of an earlier run of the supervisor, whose events are not kept, and {n} events of this run are lost"
            )),
        };
        let events = self
            .events
            .iter()
            .filter(|e| e.id >= from)
            .cloned()
            .collect();
        Replay { lost, events }
    }
}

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
    log: Mutex<EventLog>,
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
        let log = Mutex::new(EventLog::new(config.event_log));
        let (stop, _) = watch::channel(false);
        Ok(AppState {
            inner: Arc::new(Inner {
                session,
                config,
                token,
                robots,
                events,
                log,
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

    /// A receiver of every event from now on, the id of the last event
    /// before it, and what the log holds after `seen` (nothing when
    /// `seen` is `None`): together, every event after `seen` that is still
    /// logged, each once (the log and the receiver change under one lock).
    pub(crate) fn resume(
        &self,
        seen: Option<u64>,
    ) -> (broadcast::Receiver<RobotEvent>, u64, Replay) {
        let log = lock(&self.inner.log);
        let rx = self.inner.events.subscribe();
        let newest = log.next - 1;
        (rx, newest, log.after(seen.unwrap_or(newest)))
    }

    /// The logged events after `seen`, for a receiver that lagged.
    pub(crate) fn logged_after(&self, seen: u64) -> Replay {
        lock(&self.inner.log).after(seen)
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

    /// Logs an event with the next id and streams it to the SSE clients.
    pub(crate) fn broadcast(&self, robot: &str, event: AnyEvent) {
        // Under the log's lock, so that ids reach the receivers in order
        // and a resuming client reads the log and subscribes between two
        // events.
        let mut log = lock(&self.inner.log);
        let event = RobotEvent {
            id: log.next,
            robot: robot.to_string(),
            event,
        };
        log.next += 1;
        if log.capacity > 0 {
            if log.events.len() == log.capacity {
                log.events.pop_front();
            }
            log.events.push_back(event.clone());
        }
        // No receiver is not an error: nobody is listening.
        let _ = self.inner.events.send(event);
    }
}
