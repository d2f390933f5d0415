//! Bearer-token checks: write routes always need the token; read routes
//! are open to loopback clients unless `open_reads` is off. 401 without a
//! token, 403 with a wrong one.

use std::net::SocketAddr;

use axum::extract::{ConnectInfo, Request, State};
use axum::http::{Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::problem::ApiError;
use crate::state::AppState;

/// Compares without an early exit, so the time taken does not tell how
/// much of a guess was right.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// The middleware of every `/v1` route.
pub(crate) async fn require_token(
    State(state): State<AppState>,
    req: Request,
    next: Next,
) -> Response {
    let read = matches!(*req.method(), Method::GET | Method::HEAD);
    // A request without a peer address (not from the TCP server) is not
    // trusted as loopback.
    let loopback = req
        .extensions()
        .get::<ConnectInfo<SocketAddr>>()
        .is_some_and(|ConnectInfo(a)| a.ip().is_loopback());
    if read && loopback && state.config().open_reads {
        return next.run(req).await;
    }
    let given = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "));
    match given {
        None => {
            let mut r = ApiError::new(
                StatusCode::UNAUTHORIZED,
                "this route needs 'Authorization: Bearer <token>'",
            )
            .into_response();
            r.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                header::HeaderValue::from_static("Bearer"),
            );
            r
        }
        Some(t) if same(t.trim().as_bytes(), state.token().as_bytes()) => next.run(req).await,
        Some(_) => {
            ApiError::new(StatusCode::FORBIDDEN, "the bearer token is not valid").into_response()
        }
    }
}
