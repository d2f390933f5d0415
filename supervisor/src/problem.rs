//! Every HTTP error as `application/problem+json` (RFC 9457): a status, a
//! title, a detail for a person, and for refused input the wire error's
//! stable `code` and JSON `path`. Details name the input at fault, never
//! an internal.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use strata_schemas::{ErrorMsg, WireError};
use utoipa::ToSchema;

/// The media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// An HTTP error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ApiError {
    /// The status.
    pub status: StatusCode,
    /// What went wrong, for a person.
    pub detail: String,
    /// The wire error behind a refused input.
    pub wire: Option<ErrorMsg>,
}

/// The body of an error response.
#[derive(Clone, Debug, Serialize, ToSchema)]
pub struct Problem {
    /// `about:blank`: the status says it all.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// The status's reason phrase.
    pub title: String,
    /// The status code.
    pub status: u16,
    /// What went wrong.
    pub detail: String,
    /// The stable snake_case code of a refused input.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub code: Option<String>,
    /// JSON path of the offending field (`levels[2].primitives[0].kind.frame`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
}

impl ApiError {
    /// An error of `status` with `detail`.
    pub fn new(status: StatusCode, detail: impl Into<String>) -> Self {
        ApiError {
            status,
            detail: detail.into(),
            wire: None,
        }
    }

    /// Refused input: 400 when it is not JSON at all, 422 otherwise.
    pub fn input(err: &WireError) -> Self {
        let status = if err.code == strata_schemas::code::INVALID_JSON {
            StatusCode::BAD_REQUEST
        } else {
            StatusCode::UNPROCESSABLE_ENTITY
        };
        Self::refused(status, ErrorMsg::from(err))
    }

    /// Input refused with the wire error `msg` (the controller's reply).
    pub fn refused(status: StatusCode, msg: ErrorMsg) -> Self {
        ApiError {
            status,
            detail: if msg.path.is_empty() {
                msg.message.clone()
            } else {
                format!("{}: {}", msg.path, msg.message)
            },
            wire: Some(msg),
        }
    }

    /// 404.
    pub fn not_found(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, detail)
    }

    /// 503: no controller is alive for `robot`.
    pub fn not_alive(robot: &str) -> Self {
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("no controller is alive for robot '{robot}'"),
        )
    }

    /// 504: the controller of `robot` did not answer in time.
    pub fn timeout(robot: &str) -> Self {
        Self::new(
            StatusCode::GATEWAY_TIMEOUT,
            format!("the controller of robot '{robot}' did not answer in time"),
        )
    }

    /// 502: the controller answered something unreadable, or the network
    /// failed; the cause goes to the log, not to the client.
    pub fn bad_gateway(robot: &str) -> Self {
        Self::new(
            StatusCode::BAD_GATEWAY,
            format!(
                "the controller of robot '{robot}' could not be reached or gave an unreadable answer"
            ),
        )
    }

    /// The body.
    pub fn problem(&self) -> Problem {
        Problem {
            kind: "about:blank",
            title: self
                .status
                .canonical_reason()
                .unwrap_or("Error")
                .to_string(),
            status: self.status.as_u16(),
            detail: self.detail.clone(),
            code: self.wire.as_ref().map(|w| w.code.clone()),
            path: self.wire.as_ref().map(|w| w.path.clone()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut response = (self.status, body).into_response();
        response
            .headers_mut()
            .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        response
    }
}
