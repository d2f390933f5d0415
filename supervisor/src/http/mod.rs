//! The HTTP API v1 (issue #6) as an axum [`Router`].
//!
//! | route | auth | what |
//! |---|---|---|
//! | `GET /` | none | the operator console (`console.rs`) and its files under `/console/` |
//! | `GET /healthz` | none | liveness |
//! | `GET /openapi.json` | none | the OpenAPI document |
//! | `GET /v1/robots` | read | robots, liveness, active behaviour, policy reaction times, loop telemetry |
//! | `GET /v1/robots/{robot}/primitives` | read | listing and latest state of each primitive, and the feasibility threshold |
//! | `GET /v1/robots/{robot}/behaviours` | read | the behaviour library |
//! | `POST /v1/robots/{robot}/behaviours` | write | add a composition (201) |
//! | `GET /v1/robots/{robot}/behaviour` | read | the active behaviour |
//! | `PUT /v1/robots/{robot}/behaviour` | write | activate `{"name": ...}` or an inline composition |
//! | `PATCH /v1/robots/{robot}/primitives/{name}` | write | `{"goal": ..., "gains": ...}` (202) |
//! | `GET /v1/events` | read | Server-Sent Events with ids; `Last-Event-ID` or `?since=` resumes from the log |
//!
//! Every error is `application/problem+json`, including axum's own (unknown
//! route, wrong method), the request timeout (408) and a handler that
//! panics (500: the panic is caught, the server goes on). Every route has
//! the body limit (413) and the catch-panic layer; every route but the
//! event stream has the request timeout (408), which also ends a request
//! whose body stalls.

use axum::Router;
use axum::extract::{DefaultBodyLimit, Request};
use axum::http::{StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::timeout::TimeoutLayer;

use crate::problem::{ApiError, PROBLEM_JSON};
use crate::state::AppState;

mod auth;
mod console;
mod live;
pub(crate) mod openapi;
mod routes;
mod sse;
pub mod views;

/// The router of the whole API, for `axum::serve` or for tests
/// (`tower::ServiceExt::oneshot`). Read routes are open only to requests
/// that carry a loopback `ConnectInfo<SocketAddr>` (the server's
/// `into_make_service_with_connect_info` adds it).
pub fn router(state: AppState) -> Router {
    let config = state.config().clone();
    let api = Router::new()
        .route("/v1/robots", get(routes::list_robots))
        .route(
            "/v1/robots/{robot}/primitives",
            get(routes::list_primitives),
        )
        .route("/v1/robots/{robot}/body", get(routes::body))
        .route(
            "/v1/robots/{robot}/primitives/{name}",
            axum::routing::patch(routes::patch_primitive),
        )
        .route(
            "/v1/robots/{robot}/behaviours",
            get(routes::list_behaviours).post(routes::add_behaviour),
        )
        .route(
            "/v1/robots/{robot}/behaviour",
            get(routes::active_behaviour).put(routes::activate),
        )
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            config.request_timeout,
        ))
        .route("/v1/events", get(sse::events))
        .route("/v1/robots/{robot}/live", get(live::live))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ));
    let all = Router::new()
        .route("/healthz", get(routes::healthz))
        .route("/openapi.json", get(openapi_json))
        .merge(console::routes())
        .merge(api)
        .fallback(not_found)
        .layer(DefaultBodyLimit::max(config.body_limit));
    guarded(all).with_state(state)
}

/// The outermost layers of every route: a handler that panics answers a
/// 500 (the server and the other requests go on), and every error response
/// is problem+json ([`problems`]).
fn guarded<S: Clone + Send + Sync + 'static>(router: Router<S>) -> Router<S> {
    router
        .layer(CatchPanicLayer::new())
        .layer(middleware::from_fn(problems))
}

async fn openapi_json() -> Response {
    axum::Json(openapi::document()).into_response()
}

async fn not_found() -> ApiError {
    ApiError::not_found("no such route")
}

/// Turns an error response without a problem body (axum's 405, the
/// timeout's 408) into one; its body is replaced, so nothing internal leaks.
async fn problems(req: Request, next: Next) -> Response {
    let response = next.run(req).await;
    let status = response.status();
    let is_problem = response
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes() == PROBLEM_JSON.as_bytes());
    if !(status.is_client_error() || status.is_server_error()) || is_problem {
        return response;
    }
    let detail = match status {
        StatusCode::METHOD_NOT_ALLOWED => "this route does not take that method",
        StatusCode::REQUEST_TIMEOUT => "the request took too long",
        _ => status.canonical_reason().unwrap_or("error"),
    };
    let mut problem = ApiError::new(status, detail).into_response();
    for (name, value) in response.headers() {
        if name == header::ALLOW || name == header::WWW_AUTHENTICATE {
            problem.headers_mut().insert(name.clone(), value.clone());
        }
    }
    problem
}

#[cfg(test)]
mod tests {
    use axum::body::Body;
    use axum::http::Request;
    use tower::ServiceExt;

    use super::*;

    async fn boom() -> &'static str {
        panic!("a bug in a handler")
    }

    #[tokio::test]
    async fn a_handler_that_panics_is_a_problem_500_and_the_router_goes_on() {
        let router = guarded(
            Router::new()
                .route("/boom", get(boom))
                .route("/fine", get(|| async { "fine" })),
        );
        let get = |uri: &str| Request::get(uri).body(Body::empty()).unwrap();
        let boom = router.clone().oneshot(get("/boom")).await.unwrap();
        assert_eq!(boom.status(), StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(
            boom.headers().get(header::CONTENT_TYPE).unwrap(),
            PROBLEM_JSON
        );
        let fine = router.oneshot(get("/fine")).await.unwrap();
        assert_eq!(fine.status(), StatusCode::OK);
    }
}
