//! `GET /v1/events`: every event as Server-Sent Events. The SSE `id` is
//! the event's id in the supervisor's log, the `event` field its `type`;
//! `data` is `{"robot": ..., "event": {...}}`. `?robot=<id>` keeps one
//! robot's events.
//!
//! A client that sends `Last-Event-ID` (or `?since=<id>`; the header wins,
//! as a browser's `EventSource` sends it when it reconnects) first gets the
//! logged events after that id, then the live ones, without a gap or a
//! repeat. Events that left the log before the client came back (the log
//! keeps `SupervisorConfig::event_log`), or that a slow client fell too far
//! behind on, are announced by a `lagged: <n> events lost` comment where
//! they are missing. An idle stream sends a keep-alive comment every
//! `SupervisorConfig::sse_keep_alive`.

use std::collections::VecDeque;
use std::convert::Infallible;

use axum::extract::{Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream, StreamExt};
use serde::Deserialize;
use tokio::sync::broadcast::{self, error::RecvError};
use utoipa::IntoParams;

use crate::events::RobotEvent;
use crate::problem::ApiError;
use crate::state::{AppState, Replay};

/// The header a reconnecting client sends.
const LAST_EVENT_ID: &str = "last-event-id";

/// The query of `GET /v1/events`.
#[derive(Debug, Deserialize, IntoParams)]
pub(crate) struct EventsQuery {
    /// Only this robot's events.
    robot: Option<String>,
    /// Replay the logged events after this id first (`Last-Event-ID`
    /// takes precedence).
    since: Option<u64>,
}

/// One client's stream: what is queued for it, then the live receiver.
struct Feed {
    state: AppState,
    rx: broadcast::Receiver<RobotEvent>,
    queued: VecDeque<Event>,
    /// The id of the last event the client was given or skipped (another
    /// robot's): anything at or below it is not sent again.
    seen: u64,
    robot: Option<String>,
}

impl Feed {
    /// `e` as the client's next message, unless it has it already or
    /// filters it out.
    fn take(&mut self, e: RobotEvent) -> Option<Event> {
        if e.id <= self.seen {
            return None;
        }
        self.seen = e.id;
        if self.robot.as_ref().is_some_and(|r| *r != e.robot) {
            return None;
        }
        let data = serde_json::to_string(&e).unwrap_or_default();
        Some(
            Event::default()
                .id(e.id.to_string())
                .event(e.event.kind())
                .data(data),
        )
    }

    fn queue(&mut self, replay: Replay) {
        if let Some(lost) = replay.lost {
            self.queued.push_back(Event::default().comment(lost));
        }
        for e in replay.events {
            if let Some(event) = self.take(e) {
                self.queued.push_back(event);
            }
        }
    }

    /// The next message: the queued ones, then the live ones; a receiver
    /// that lagged catches up from the log. `None` when the supervisor's
    /// sender is gone.
    async fn next(mut self) -> Option<(Result<Event, Infallible>, Feed)> {
        loop {
            if let Some(event) = self.queued.pop_front() {
                return Some((Ok(event), self));
            }
            match self.rx.recv().await {
                Ok(e) => {
                    if let Some(event) = self.take(e) {
                        return Some((Ok(event), self));
                    }
                }
                Err(RecvError::Lagged(_)) => {
                    let replay = self.state.logged_after(self.seen);
                    self.queue(replay);
                }
                Err(RecvError::Closed) => return None,
            }
        }
    }
}

/// The event stream.
#[utoipa::path(get, path = "/v1/events",
    params(
        EventsQuery,
        ("Last-Event-ID" = Option<u64>, Header, description = "the id of the last event received: the logged events after it come first"),
    ),
    responses(
        (status = 200, content_type = "text/event-stream",
         description = "`id: <event id>`, `event: <type>`, `data: {\"robot\": ..., \"event\": EventMsg or a supervisor event}`; `: lagged: ...` comments where events are lost"),
        (status = 400, body = crate::problem::Problem, content_type = "application/problem+json"),
    ))]
pub(crate) async fn events(
    State(state): State<AppState>,
    Query(q): Query<EventsQuery>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let header = match headers.get(LAST_EVENT_ID) {
        Some(v) => Some(
            v.to_str()
                .ok()
                .and_then(|v| v.trim().parse::<u64>().ok())
                .ok_or_else(|| {
                    ApiError::new(
                        StatusCode::BAD_REQUEST,
                        "Last-Event-ID is not an event id of this stream",
                    )
                })?,
        ),
        None => None,
    };
    let (rx, newest, replay) = state.resume(header.or(q.since));
    // Everything up to `newest` is in the replay or was seen already.
    let seen = replay.events.first().map_or(newest, |e| e.id - 1);
    let mut feed = Feed {
        state: state.clone(),
        rx,
        queued: VecDeque::new(),
        seen,
        robot: q.robot,
    };
    feed.queue(replay);
    let mut stopping = state.stopping();
    let stream = stream::unfold(feed, Feed::next).take_until(async move {
        let _ = stopping.wait_for(|s| *s).await;
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(state.config().sse_keep_alive)))
}

#[cfg(test)]
mod tests {
    use std::net::SocketAddr;
    use std::time::Duration;

    use axum::body::Body;
    use axum::extract::ConnectInfo;
    use axum::http::Request;
    use http_body_util::BodyExt;
    use strata_testkit::net::{TIMEOUT, lonely_peer};
    use tower::ServiceExt;

    use super::*;
    use crate::config::SupervisorConfig;
    use crate::events::{ActivationSource, AnyEvent, SupervisorEvent};

    /// A state without robots or controllers, with `configure` applied.
    async fn state(configure: impl FnOnce(SupervisorConfig) -> SupervisorConfig) -> AppState {
        let config = SupervisorConfig {
            robots_dir: std::path::PathBuf::from("/nonexistent"),
            ..SupervisorConfig::default()
        };
        AppState::new(lonely_peer().await, configure(config)).unwrap()
    }

    /// Streams the event `behaviour: <name>` of robot `r`.
    fn emit(state: &AppState, name: &str) {
        let event = AnyEvent::Supervisor(SupervisorEvent::Behaviour {
            behaviour: name.into(),
            source: ActivationSource::Request,
        });
        state.broadcast("r", event);
    }

    /// One SSE message.
    #[derive(Debug, Default, PartialEq)]
    struct Message {
        id: Option<u64>,
        /// The behaviour named in `data`.
        behaviour: Option<String>,
        comment: Option<String>,
    }

    /// A client of `GET /v1/events`.
    struct Client {
        body: Body,
        text: String,
    }

    impl Client {
        /// Opens `uri` with `last` as `Last-Event-ID`; answers once the
        /// stream is subscribed.
        async fn open(state: &AppState, uri: &str, last: Option<&str>) -> (StatusCode, Client) {
            let mut req = Request::get(uri);
            if let Some(id) = last {
                req = req.header(LAST_EVENT_ID, id);
            }
            let mut req = req.body(Body::empty()).unwrap();
            req.extensions_mut()
                .insert(ConnectInfo(SocketAddr::from(([127, 0, 0, 1], 40000))));
            let response = crate::router(state.clone()).oneshot(req).await.unwrap();
            let status = response.status();
            let client = Client {
                body: response.into_body(),
                text: String::new(),
            };
            (status, client)
        }

        /// The next message (events and comments, keep-alives included).
        async fn message(&mut self) -> Message {
            tokio::time::timeout(TIMEOUT, async {
                loop {
                    if let Some(end) = self.text.find("\n\n") {
                        let raw: String = self.text.drain(..end + 2).collect();
                        return parse(&raw);
                    }
                    let frame = self.body.frame().await.unwrap().unwrap();
                    if let Some(data) = frame.data_ref() {
                        self.text.push_str(std::str::from_utf8(data).unwrap());
                    }
                }
            })
            .await
            .expect("a message within the timeout")
        }

        /// The next `n` messages that are not keep-alives.
        async fn messages(&mut self, n: usize) -> Vec<Message> {
            let mut out = Vec::new();
            while out.len() < n {
                let m = self.message().await;
                if m.comment.as_deref() != Some("") {
                    out.push(m);
                }
            }
            out
        }
    }

    fn parse(raw: &str) -> Message {
        let mut m = Message::default();
        for line in raw.lines() {
            if let Some(c) = line.strip_prefix(':') {
                m.comment = Some(c.trim().to_string());
            } else if let Some(id) = line.strip_prefix("id: ") {
                m.id = Some(id.parse().unwrap());
            } else if let Some(data) = line.strip_prefix("data: ") {
                let v: serde_json::Value = serde_json::from_str(data).unwrap();
                m.behaviour = v["event"]["behaviour"].as_str().map(str::to_string);
            }
        }
        m
    }

    fn names(messages: &[Message]) -> Vec<&str> {
        messages
            .iter()
            .map(|m| m.behaviour.as_deref().unwrap_or("-"))
            .collect()
    }

    /// The ids go up by one an event.
    fn assert_consecutive(messages: &[Message]) {
        for pair in messages.windows(2) {
            assert_eq!(pair[1].id.unwrap(), pair[0].id.unwrap() + 1, "{messages:?}");
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn a_client_that_resumes_gets_exactly_the_events_it_missed_then_the_live_ones() {
        let s = state(|c| c).await;
        let (_, mut first) = Client::open(&s, "/v1/events", None).await;
        for name in ["e1", "e2", "e3"] {
            emit(&s, name);
        }
        let seen = first.messages(3).await;
        assert_eq!(names(&seen), ["e1", "e2", "e3"]);
        assert_consecutive(&seen);
        drop(first);
        emit(&s, "e4");
        emit(&s, "e5");
        let last = seen[2].id.unwrap().to_string();
        for (uri, header) in [
            ("/v1/events".to_string(), Some(last.as_str())),
            (format!("/v1/events?since={last}"), None),
            // The header is the newer word: a reconnecting EventSource
            // keeps its URL.
            (
                format!("/v1/events?since={}", seen[0].id.unwrap()),
                Some(last.as_str()),
            ),
        ] {
            let (status, mut again) = Client::open(&s, &uri, header).await;
            assert_eq!(status, StatusCode::OK);
            emit(&s, "live");
            let got = again.messages(3).await;
            assert_eq!(names(&got), ["e4", "e5", "live"], "{uri}");
            assert_eq!(got[0].id.unwrap(), seen[2].id.unwrap() + 1);
            assert_consecutive(&got);
            emit(&s, "next");
            assert_eq!(names(&again.messages(1).await), ["next"], "{uri}");
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn a_resume_from_an_id_older_than_the_log_says_how_many_events_were_lost() {
        let s = state(|c| SupervisorConfig { event_log: 4, ..c }).await;
        let mut rx = s.subscribe();
        for i in 0..10 {
            emit(&s, &format!("e{i}"));
        }
        let first = rx.recv().await.unwrap().id;
        let uri = format!("/v1/events?since={first}");
        let (_, mut client) = Client::open(&s, &uri, None).await;
        let got = client.messages(5).await;
        assert_eq!(got[0].comment.as_deref(), Some("lagged: 5 events lost"));
        assert_eq!(names(&got[1..]), ["e6", "e7", "e8", "e9"]);
        assert_eq!(got[1].id, Some(first + 6));

        let earlier = format!("{}", first - 1000);
        let (_, mut client) = Client::open(&s, "/v1/events", Some(&earlier)).await;
        let got = client.messages(5).await;
        let lagged = got[0].comment.as_deref().unwrap();
        assert!(
            lagged.contains("earlier run") && lagged.contains("6 events of this run"),
            "{lagged}"
        );
        assert_eq!(names(&got[1..]), ["e6", "e7", "e8", "e9"]);
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn a_client_that_falls_behind_the_live_channel_catches_up_from_the_log() {
        let s = state(|c| c).await;
        let (_, mut client) = Client::open(&s, "/v1/events", None).await;
        // More than the live channel holds, fewer than the log.
        let n = crate::state::EVENT_BACKLOG + 500;
        for i in 0..n {
            emit(&s, &format!("e{i}"));
        }
        let got = client.messages(n).await;
        assert!(got.iter().all(|m| m.comment.is_none()), "nothing is lost");
        assert_eq!(got[0].behaviour.as_deref(), Some("e0"));
        assert_consecutive(&got);
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn twenty_subscribers_each_get_every_event_once_in_order() {
        let s = state(|c| c).await;
        let mut clients = Vec::new();
        for _ in 0..20 {
            clients.push(Client::open(&s, "/v1/events", None).await.1);
        }
        let emitter = {
            let s = s.clone();
            tokio::spawn(async move {
                for i in 0..100 {
                    emit(&s, &format!("e{i}"));
                    tokio::task::yield_now().await;
                }
            })
        };
        let readers: Vec<_> = clients
            .into_iter()
            .map(|mut c| tokio::spawn(async move { c.messages(100).await }))
            .collect();
        emitter.await.unwrap();
        let want: Vec<String> = (0..100).map(|i| format!("e{i}")).collect();
        for r in readers {
            let got = r.await.unwrap();
            assert_eq!(names(&got), want);
            assert_consecutive(&got);
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn an_idle_event_stream_sends_keep_alive_comments() {
        let s = state(|c| SupervisorConfig {
            sse_keep_alive: Duration::from_millis(50),
            ..c
        })
        .await;
        let (_, mut client) = Client::open(&s, "/v1/events", None).await;
        for _ in 0..2 {
            let m = client.message().await;
            assert_eq!(
                m,
                Message {
                    comment: Some(String::new()),
                    ..Message::default()
                }
            );
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn a_last_event_id_that_is_not_a_number_is_a_400_problem() {
        let s = state(|c| c).await;
        let (status, _) = Client::open(&s, "/v1/events", Some("abc")).await;
        assert_eq!(status, StatusCode::BAD_REQUEST);
        let (status, _) = Client::open(&s, "/v1/events?since=abc", None).await;
        assert_eq!(status, StatusCode::BAD_REQUEST);
    }
}
