//! `GET /v1/robots/{robot}/live`: what the operator console draws, as
//! Server-Sent Events. Every [`LIVE_PERIOD`] a `snapshot` event carries the
//! robot's primitives (as `GET .../primitives` lists them) and its body
//! (as `GET .../body` answers, `null` before the controller's first
//! state); while the controller cannot be read, an `unavailable` event
//! carries the problem instead. Snapshots have no `id`: each replaces the
//! one before, so a client that reconnects has nothing to catch up on.
//! The stream ends when the client goes or the supervisor stops.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::{Path, State};
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream, StreamExt};
use serde::{Deserialize, Serialize};
use strata_schemas::BodyMsg;
use tokio::time::MissedTickBehavior;
use utoipa::ToSchema;

use crate::http::routes::{primitive_views, robot};
use crate::http::views::{BodySchema, PrimitiveView};
use crate::link;
use crate::problem::{ApiError, Problem};
use crate::state::AppState;

/// How often a snapshot is sent: 10 Hz, the rate the console draws at.
pub const LIVE_PERIOD: Duration = Duration::from_millis(100);

/// The `data` of a `snapshot` event.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct Snapshot {
    /// Every primitive with its latest state, goal in force and threshold.
    pub primitives: Vec<PrimitiveView>,
    /// Link frames, capsules and obstacles; `null` before the controller's
    /// first robot state.
    #[schema(value_type = Option<BodySchema>)]
    pub body: Option<BodyMsg>,
}

/// The robot's primitives and body, every 100 ms.
#[utoipa::path(get, path = "/v1/robots/{robot}/live",
    params(("robot" = String, Path, description = "robot id")),
    responses(
        (status = 200, description = "`snapshot` events (data: a Snapshot), or `unavailable` (data: a Problem) while the controller cannot be read", content_type = "text/event-stream", body = Snapshot),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub(crate) async fn live(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let r = robot(&state, &id)?;
    let mut stopping = state.stopping();
    let mut tick = tokio::time::interval(LIVE_PERIOD);
    tick.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let events = stream::unfold((state, r, tick), |(state, r, mut tick)| async move {
        tick.tick().await;
        let event = match primitive_views(&state, &r).await {
            Ok(primitives) => {
                let body = link::body(&state, &r).await.ok();
                Event::default()
                    .event("snapshot")
                    .json_data(Snapshot { primitives, body })
            }
            Err(e) => Event::default().event("unavailable").json_data(e.problem()),
        };
        let event = event.unwrap_or_else(|_| Event::default().comment("unserializable"));
        Some((Ok(event), (state, r, tick)))
    })
    .take_until(async move {
        let _ = stopping.wait_for(|s| *s).await;
    });
    Ok(Sse::new(events).keep_alive(KeepAlive::default()))
}
