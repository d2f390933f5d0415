//! `GET /v1/events`: every event as Server-Sent Events. The SSE `event`
//! field is the event's `type`; `data` is `{"robot": ..., "event": {...}}`.
//! `?robot=<id>` keeps one robot's events. A client that falls behind by
//! more than the backlog gets a `lagged` comment and continues.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::{Query, State};
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{Stream, StreamExt};
use serde::Deserialize;
use tokio_stream::wrappers::BroadcastStream;
use tokio_stream::wrappers::errors::BroadcastStreamRecvError;
use utoipa::IntoParams;

use crate::state::AppState;

/// The query of `GET /v1/events`.
#[derive(Debug, Deserialize, IntoParams)]
pub(crate) struct EventsQuery {
    /// Only this robot's events.
    robot: Option<String>,
}

/// The event stream.
#[utoipa::path(get, path = "/v1/events", params(EventsQuery), responses(
    (status = 200, content_type = "text/event-stream",
     description = "`event: <type>`, `data: {\"robot\": ..., \"event\": EventMsg or a supervisor event}`"),
))]
pub(crate) async fn events(
    State(state): State<AppState>,
    Query(q): Query<EventsQuery>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let stream = BroadcastStream::new(state.subscribe()).filter_map(move |item| {
        let out = match item {
            Ok(e) if q.robot.as_ref().is_none_or(|r| *r == e.robot) => {
                let data = serde_json::to_string(&e).unwrap_or_default();
                Some(Ok(Event::default().event(e.event.kind()).data(data)))
            }
            Ok(_) => None,
            Err(BroadcastStreamRecvError::Lagged(n)) => Some(Ok(
                Event::default().comment(format!("lagged: {n} events skipped"))
            )),
        };
        std::future::ready(out)
    });
    let mut stopping = state.stopping();
    let stream = stream.take_until(async move {
        let _ = stopping.wait_for(|s| *s).await;
    });
    Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
}
