//! The operator console (issue #17): a page at `/` and its stylesheet and
//! plain JavaScript modules under `/console/`, embedded in the binary from
//! `supervisor/console/` (no build step, nothing fetched from elsewhere).
//! The page uses only the public API: `GET /v1/robots`, the primitives
//! every 100 ms, `/v1/events` (read with `fetch` so that the token can go
//! in a header, resumed with `Last-Event-ID`), and the write routes with
//! the token the operator enters, kept in the tab's `sessionStorage`.
//!
//! The assets are open to every client, as `/healthz` is: they hold no
//! data, and the API routes they call keep their own checks. Every asset
//! is sent with a content security policy that allows only this origin
//! (`default-src 'self'`), so that the page cannot load anything from
//! another host even by mistake.

use axum::Router;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

use crate::state::AppState;

/// The policy sent with every asset: this origin only; inline data URLs
/// for the page's empty icon.
pub(crate) const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; img-src 'self' data:; frame-ancestors 'none'; base-uri 'none'; form-action 'none'";

/// One embedded file: where it is served, its media type, its bytes.
pub(crate) struct Asset {
    pub path: &'static str,
    pub media_type: &'static str,
    pub body: &'static str,
}

/// Every file of the console.
pub(crate) const ASSETS: &[Asset] = &[
    Asset {
        path: "/",
        media_type: "text/html; charset=utf-8",
        body: include_str!("../../console/index.html"),
    },
    Asset {
        path: "/console/console.css",
        media_type: "text/css; charset=utf-8",
        body: include_str!("../../console/console.css"),
    },
    Asset {
        path: "/console/app.js",
        media_type: "text/javascript; charset=utf-8",
        body: include_str!("../../console/app.js"),
    },
    Asset {
        path: "/console/api.js",
        media_type: "text/javascript; charset=utf-8",
        body: include_str!("../../console/api.js"),
    },
    Asset {
        path: "/console/view.js",
        media_type: "text/javascript; charset=utf-8",
        body: include_str!("../../console/view.js"),
    },
];

fn serve(asset: &'static Asset) -> Response {
    let mut r = asset.body.into_response();
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(asset.media_type),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CONTENT_SECURITY_POLICY),
    );
    // The binary is the version: a new one may change every file.
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    r
}

/// The console's routes.
pub(crate) fn routes() -> Router<AppState> {
    ASSETS.iter().fold(Router::new(), |router, asset| {
        router.route(asset.path, get(move || async move { serve(asset) }))
    })
}

#[cfg(test)]
mod tests {
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use http_body_util::BodyExt;
    use strata_testkit::net::lonely_peer;
    use tower::ServiceExt;

    use super::*;
    use crate::config::SupervisorConfig;

    async fn get_path(path: &str) -> Response {
        let config = SupervisorConfig {
            robots_dir: std::path::PathBuf::from("/nonexistent"),
            ..SupervisorConfig::default()
        };
        let state = AppState::new(lonely_peer().await, config).unwrap();
        let req = Request::get(path).body(Body::empty()).unwrap();
        crate::router(state).oneshot(req).await.unwrap()
    }

    /// What a file refers to: `src="..."`, `href="..."`, `from "..."`,
    /// `import("...")`.
    fn references(body: &str) -> Vec<String> {
        let mut out = Vec::new();
        for marker in ["src=\"", "href=\"", "from \"", "import(\""] {
            for (i, _) in body.match_indices(marker) {
                let rest = &body[i + marker.len()..];
                out.push(rest[..rest.find('"').unwrap()].to_string());
            }
        }
        out
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn every_console_file_is_served_with_its_type_and_this_origin_only_policy() {
        for asset in ASSETS {
            let r = get_path(asset.path).await;
            assert_eq!(r.status(), StatusCode::OK, "{}", asset.path);
            let h = r.headers();
            assert_eq!(h[header::CONTENT_TYPE], asset.media_type, "{}", asset.path);
            assert_eq!(h[header::CONTENT_SECURITY_POLICY], CONTENT_SECURITY_POLICY);
            let body = r.into_body().collect().await.unwrap().to_bytes();
            assert_eq!(body, asset.body.as_bytes(), "{}", asset.path);
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn the_console_refers_only_to_its_own_files_and_needs_no_network() {
        let served: Vec<&str> = ASSETS.iter().map(|a| a.path).collect();
        for asset in ASSETS {
            for r in references(asset.body) {
                if r.starts_with("data:") {
                    continue;
                }
                let path = match r.strip_prefix("./") {
                    Some(file) => format!("/console/{file}"),
                    None => r.clone(),
                };
                assert!(
                    served.contains(&path.as_str()),
                    "{} refers to {r}, which the console does not serve",
                    asset.path
                );
            }
            // The SVG namespace is a name, not a place anything is fetched from.
            let body = asset.body.replace("\"http://www.w3.org/2000/svg\"", "");
            for outside in ["http://", "https://", "//cdn", "@import", "url("] {
                assert!(!body.contains(outside), "{} contains {outside}", asset.path);
            }
        }
    }
}
