//! The handlers of HTTP API v1.

use std::collections::BTreeMap;
use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::{FromRequest, Path, Request, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use strata_behaviours::{GainsMsgExt, GoalMsgExt};
use strata_control::Gains;
use strata_schemas::{BehaviourSpec, BodyMsg, WireError, code, from_json_slice, keys};
use utoipa::openapi::{self, ContentBuilder, RefOr, ResponseBuilder};
use utoipa::{IntoResponses, ToSchema};

use crate::events::ActivationSource;
use crate::http::views::{
    ActivateByName, BehaviourSchema, BodySchema, Health, PrimitivePatch, PrimitiveView,
    RobotSummary,
};
use crate::link;
use crate::problem::{ApiError, PROBLEM_JSON, Problem};
use crate::robots::{Robot, merge, save_behaviour, saved_behaviours_dir};
use crate::state::AppState;

/// The raw body; an oversize one is a 413 problem.
pub(crate) struct Body(pub Bytes);

impl<S: Send + Sync> FromRequest<S> for Body {
    type Rejection = ApiError;
    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        Bytes::from_request(req, state)
            .await
            .map(Body)
            .map_err(|e| {
                if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
                    ApiError::new(
                        StatusCode::PAYLOAD_TOO_LARGE,
                        "the request body is too large",
                    )
                } else {
                    ApiError::new(
                        StatusCode::BAD_REQUEST,
                        "the request body could not be read",
                    )
                }
            })
    }
}

/// Problem responses (`application/problem+json`) with these `statuses`,
/// for the OpenAPI document.
fn problems(statuses: &[u16]) -> BTreeMap<String, RefOr<openapi::Response>> {
    statuses
        .iter()
        .map(|status| {
            let content = ContentBuilder::new()
                .schema(Some(openapi::Ref::from_schema_name(Problem::name())))
                .build();
            let response = ResponseBuilder::new()
                .description("")
                .content(PROBLEM_JSON, content)
                .build();
            (status.to_string(), RefOr::T(response))
        })
        .collect()
}

/// The problems every write route may answer: a body that is not JSON
/// (400), no token or a wrong one (401, 403), an unknown robot or name
/// (404), an oversize body (413), an invalid one (422).
pub(crate) struct WriteProblems;

impl IntoResponses for WriteProblems {
    fn responses() -> BTreeMap<String, RefOr<openapi::Response>> {
        problems(&[400, 401, 403, 404, 413, 422])
    }
}

/// The problems of a route that asks the controller: none alive (503), no
/// answer in time (504).
pub(crate) struct ControllerProblems;

impl IntoResponses for ControllerProblems {
    fn responses() -> BTreeMap<String, RefOr<openapi::Response>> {
        problems(&[503, 504])
    }
}

/// Parses a body: 400 when it is not JSON at all, 422 (with the path)
/// when it is JSON of the wrong shape.
fn parse<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    // Syntax first, so that a truncated body is "malformed" (400) whatever
    // field it stops in; a non-finite literal is a bad number (422).
    from_json_slice::<serde::de::IgnoredAny>(bytes).map_err(|e| ApiError::input(&e))?;
    from_json_slice(bytes).map_err(|e| ApiError::input(&e))
}

pub(crate) fn robot(state: &AppState, id: &str) -> Result<Arc<Robot>, ApiError> {
    state
        .robots()
        .get(id)
        .ok_or_else(|| ApiError::not_found(format!("no robot named '{id}'")))
}

/// A robot with a model (the ones behaviours can be validated for).
fn modelled(state: &AppState, id: &str) -> Result<Arc<Robot>, ApiError> {
    let r = robot(state, id)?;
    if r.model.is_none() {
        return Err(ApiError::not_found(format!(
            "robot '{id}' has no model in the robots folder"
        )));
    }
    Ok(r)
}

/// Parses and validates a composition for `robot`.
fn checked(robot: &Robot, bytes: &[u8]) -> Result<BehaviourSpec, ApiError> {
    let spec: BehaviourSpec = parse(bytes)?;
    let model = robot
        .model
        .as_ref()
        .ok_or_else(|| ApiError::not_found(format!("robot '{}' has no model", robot.id)))?;
    model
        .check(&spec, |f| robot.has_behaviour(f))
        .map_err(|e| ApiError::input(&e))?;
    Ok(spec)
}

/// Liveness of the supervisor itself.
#[utoipa::path(get, path = "/healthz", responses((status = 200, body = Health)))]
pub(crate) async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".into(),
    })
}

/// Every robot: those of the robots folder and those discovered alive.
#[utoipa::path(get, path = "/v1/robots", responses(
    (status = 200, body = [RobotSummary]),
    (status = 401, body = Problem, content_type = "application/problem+json"),
))]
pub(crate) async fn list_robots(State(state): State<AppState>) -> Json<Vec<RobotSummary>> {
    let robots = state
        .robots()
        .all()
        .into_iter()
        .map(|r| {
            let (alive, active, stamp, telemetry) = r.with_live(|l| {
                let active = l.active.as_ref().map(|s| s.name.clone());
                (l.alive, active, l.stamp, l.telemetry)
            });
            RobotSummary {
                id: r.id.clone(),
                alive,
                model: r.model.is_some(),
                active_behaviour: active,
                behaviours: r.behaviours().into_iter().map(|b| b.name).collect(),
                stamp,
                policy_reaction: r.reactions().into(),
                telemetry,
            }
        })
        .collect();
    Json(robots)
}

/// The controller's primitives with the latest state of each.
#[utoipa::path(get, path = "/v1/robots/{robot}/primitives",
    params(("robot" = String, Path, description = "robot id")),
    responses(
        (status = 200, body = [PrimitiveView]),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        ControllerProblems,
    ))]
pub(crate) async fn list_primitives(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Vec<PrimitiveView>>, ApiError> {
    let r = robot(&state, &id)?;
    Ok(Json(primitive_views(&state, &r).await?))
}

/// The controller's listing with the supervisor's latest state, goal in
/// force and threshold of each primitive.
pub(crate) async fn primitive_views(
    state: &AppState,
    r: &Robot,
) -> Result<Vec<PrimitiveView>, ApiError> {
    let infos = link::primitives(state, r).await?;
    let views = r.with_live(|l| {
        let threshold = l
            .active
            .as_ref()
            .and_then(|s| s.options.feasibility_threshold)
            .unwrap_or(strata_control::Options::default().feasibility_threshold);
        let given = |name: &str| {
            l.active
                .iter()
                .flat_map(|s| &s.levels)
                .flat_map(|lv| &lv.primitives)
                .find(|p| p.name == name)
                .map(|p| p.goal.clone())
                .unwrap_or_default()
        };
        infos
            .into_iter()
            .map(|info| {
                let track = l.primitives.get(&info.name);
                let sent = track.and_then(|t| t.sent.as_ref());
                let mut goal_in_force = given(&info.name);
                if let Some(sent) = sent {
                    goal_in_force = merge(goal_in_force, sent);
                }
                let goal_in_force = merge(goal_in_force, &info.goal);
                PrimitiveView {
                    state: track.and_then(|t| t.state.clone()),
                    info,
                    goal_in_force,
                    threshold,
                }
            })
            .collect()
    });
    Ok(views)
}

/// Where the robot is: its link frames and collision capsules in the world
/// (from the latest robot state its controller used) and the obstacles its
/// controller avoids.
#[utoipa::path(get, path = "/v1/robots/{robot}/body",
    params(("robot" = String, Path, description = "robot id")),
    responses(
        (status = 200, body = BodySchema),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        ControllerProblems,
    ))]
pub(crate) async fn body(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<BodyMsg>, ApiError> {
    let r = robot(&state, &id)?;
    Ok(Json(link::body(&state, &r).await?))
}

/// The robot's behaviour library.
#[utoipa::path(get, path = "/v1/robots/{robot}/behaviours",
    params(("robot" = String, Path, description = "robot id")),
    responses(
        (status = 200, body = [BehaviourSchema]),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub(crate) async fn list_behaviours(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Vec<BehaviourSpec>>, ApiError> {
    Ok(Json(robot(&state, &id)?.behaviours()))
}

/// Adds a composition to the library after validating it; with a state
/// folder (`SupervisorConfig::state_dir`) it is written there, synced,
/// before the 201, and loaded again at the next start.
#[utoipa::path(post, path = "/v1/robots/{robot}/behaviours",
    params(("robot" = String, Path, description = "robot id")),
    request_body = BehaviourSchema,
    security(("bearer" = [])),
    responses(
        (status = 201, body = BehaviourSchema),
        (status = 409, body = Problem, content_type = "application/problem+json"),
        WriteProblems,
    ))]
pub(crate) async fn add_behaviour(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Body(body): Body,
) -> Result<Response, ApiError> {
    let r = modelled(&state, &id)?;
    let spec = checked(&r, &body)?;
    let saved = match &state.config().state_dir {
        Some(dir) => {
            let dir = saved_behaviours_dir(dir, &id);
            r.add_saved_behaviour(spec.clone(), |s| save_behaviour(&dir, s))
        }
        None => Ok(r.add_behaviour(spec.clone())),
    };
    let added = saved.map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the behaviour could not be saved, so it was not added: {e}"),
        )
    })?;
    if !added {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!("the library already has a behaviour named '{}'", spec.name),
        ));
    }
    Ok((StatusCode::CREATED, Json(spec)).into_response())
}

/// The active behaviour.
#[utoipa::path(get, path = "/v1/robots/{robot}/behaviour",
    params(("robot" = String, Path, description = "robot id")),
    responses(
        (status = 200, body = BehaviourSchema),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub(crate) async fn active_behaviour(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<BehaviourSpec>, ApiError> {
    robot(&state, &id)?
        .with_live(|l| l.active.clone())
        .map(Json)
        .ok_or_else(|| ApiError::not_found(format!("robot '{id}' has no known active behaviour")))
}

/// Activates a behaviour of the library (`{"name": "reach"}`) or an inline
/// composition; answers the spec the controller accepted.
#[utoipa::path(put, path = "/v1/robots/{robot}/behaviour",
    params(("robot" = String, Path, description = "robot id")),
    request_body(content = ActivateByName, description = "`{\"name\": ...}` or a whole BehaviourSpec"),
    security(("bearer" = [])),
    responses(
        (status = 200, body = BehaviourSchema),
        (status = 409, body = Problem, content_type = "application/problem+json"),
        WriteProblems,
        ControllerProblems,
    ))]
pub(crate) async fn activate(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Body(body): Body,
) -> Result<Json<BehaviourSpec>, ApiError> {
    let r = modelled(&state, &id)?;
    let value: serde_json::Value = parse(&body)?;
    let by_name = value
        .as_object()
        .is_some_and(|o| o.len() == 1 && o.contains_key("name"));
    let spec = if by_name {
        let ActivateByName { name } = parse(&body)?;
        r.behaviour(&name).ok_or_else(|| {
            ApiError::not_found(format!("robot '{id}' has no behaviour named '{name}'"))
        })?
    } else {
        checked(&r, &body)?
    };
    let accepted = link::activate(&state, &r, &spec, ActivationSource::Request, || {}).await?;
    Ok(Json(accepted))
}

/// Sends a goal and/or gains to a primitive of the active behaviour.
#[utoipa::path(patch, path = "/v1/robots/{robot}/primitives/{name}",
    params(("robot" = String, Path, description = "robot id"), ("name" = String, Path, description = "primitive name")),
    request_body = PrimitivePatch,
    security(("bearer" = [])),
    responses(
        (status = 202, body = PrimitivePatch),
        WriteProblems,
        (status = 503, body = Problem, content_type = "application/problem+json"),
    ))]
pub(crate) async fn patch_primitive(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
    Body(body): Body,
) -> Result<Response, ApiError> {
    let r = robot(&state, &id)?;
    let patch: PrimitivePatch = parse(&body)?;
    if patch.goal.is_none() && patch.gains.is_none() {
        let e = WireError::new(code::EMPTY, "", "send a goal, gains, or both");
        return Err(ApiError::input(&e));
    }
    // The gains the primitive has, as far as the supervisor knows: its
    // behaviour's over the defaults, then what was sent since.
    let current = r.with_live(|l| {
        let spec = l.active.as_ref()?;
        let p = spec
            .levels
            .iter()
            .flat_map(|lv| &lv.primitives)
            .find(|p| p.name == name)?;
        let tracked = l.primitives.get(&name).and_then(|t| t.gains);
        Some(tracked.unwrap_or_else(|| p.gains.apply_to(&Gains::default()).unwrap_or_default()))
    });
    let current = current.ok_or_else(|| {
        ApiError::not_found(format!(
            "the active behaviour of robot '{id}' has no primitive named '{name}'"
        ))
    })?;
    if let Some(goal) = &patch.goal {
        goal.to_goal()
            .map_err(|e| ApiError::input(&e.within("goal")))?;
    }
    let gains = match &patch.gains {
        Some(g) => Some(
            g.apply_to(&current)
                .map_err(|e| ApiError::input(&e.within("gains")))?,
        ),
        None => None,
    };
    if !r.with_live(|l| l.alive) {
        return Err(ApiError::not_alive(&id));
    }
    if let Some(goal) = &patch.goal {
        link::put_on_primitive(&state, &id, &name, keys::goal, goal).await?;
    }
    if let (Some(msg), Some(g)) = (&patch.gains, gains) {
        link::put_on_primitive(&state, &id, &name, keys::gains, msg).await?;
        r.with_live(|l| l.primitives.entry(name.clone()).or_default().gains = Some(g));
    }
    Ok((StatusCode::ACCEPTED, Json(patch)).into_response())
}
