//! Router tests (`tower::ServiceExt::oneshot`): every route and every error
//! status of issue #6. The 503/504/409 cases run against a fake controller.

mod common;

use std::net::SocketAddr;

use axum::http::StatusCode;
use common::*;
use serde_json::{Value, json};
use strata_supervisor::PROBLEM_JSON;

/// The library of JVRC-1 (`POST` adds to it).
const LIBRARY: &str = "/v1/robots/jvrc1/behaviours";

/// The fake controller's hip task (`PATCH` sends it a goal or gains).
const HIP: &str = "/v1/robots/jvrc1/primitives/hip";

/// Every write route of JVRC-1, by method and path.
const WRITES: [(&str, &str); 3] = [
    ("POST", LIBRARY),
    ("PUT", "/v1/robots/jvrc1/behaviour"),
    ("PATCH", "/v1/robots/jvrc1/primitives/right_hand"),
];

/// A robots folder ([`robots_dir`]) and a state on it that sees no
/// controller.
async fn lonely() -> (tempfile::TempDir, strata_supervisor::AppState) {
    let dir = robots_dir();
    let s = lonely_state(dir.path()).await;
    (dir, s)
}

/// Asserts a problem response with `status`: its content type, its status
/// and a detail.
fn assert_problem(got: &(StatusCode, String, Value), status: StatusCode) {
    assert_eq!(got.0, status, "{:?}", got.2);
    assert_eq!(got.1, PROBLEM_JSON);
    assert_eq!(got.2["status"], status.as_u16());
    assert!(got.2["detail"].is_string());
}

#[tokio::test(flavor = "multi_thread")]
async fn healthz_and_openapi_are_open() {
    let (_dir, s) = lonely().await;
    let h = call(&s, "GET", "/healthz", None, None).await;
    assert_eq!((h.0, h.2), (StatusCode::OK, json!({"status": "ok"})));
    let (status, _, doc) = call(&s, "GET", "/openapi.json", None, None).await;
    assert_eq!(status, StatusCode::OK);
    for path in [
        "/v1/robots",
        "/v1/robots/{robot}/primitives",
        "/v1/robots/{robot}/primitives/{name}",
        "/v1/robots/{robot}/behaviours",
        "/v1/robots/{robot}/behaviour",
        "/v1/events",
        "/healthz",
    ] {
        assert!(doc["paths"][path].is_object(), "{path} missing");
    }
    let schemas = &doc["components"]["schemas"];
    for name in [
        "BehaviourSpec",
        "EventMsg",
        "GoalMsg",
        "GainsMsg",
        "PrimitiveInfo",
        "Problem",
        "RobotSummary",
        "TelemetryMsg",
    ] {
        assert!(schemas[name].is_object(), "{name} missing");
    }
    // The wire schemas' definitions are components and referenced there.
    assert!(schemas["LevelMsg"].is_object());
    let text = doc.to_string();
    assert!(!text.contains("#/$defs/"));
    assert_eq!(
        doc["paths"]["/v1/robots/{robot}/behaviours"]["post"]["requestBody"]["content"]["application/json"]
            ["schema"]["$ref"],
        "#/components/schemas/BehaviourSpec"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn robots_and_the_library_load_from_the_robots_folder() {
    let (_dir, s) = lonely().await;
    let (status, _, robots) = call(&s, "GET", "/v1/robots", None, None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(robots[0]["id"], ROBOT);
    assert_eq!(robots[0]["alive"], false);
    assert_eq!(robots[0]["model"], true);
    assert_eq!(robots[0]["behaviours"], json!(["reach", "stand"]));
    assert_eq!(robots[0]["policy_reaction"]["count"], 0);
    let (status, _, lib) = call(&s, "GET", LIBRARY, None, None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(lib.as_array().unwrap().len(), 2);
    assert_eq!(lib[0]["name"], "reach");
}

#[tokio::test(flavor = "multi_thread")]
async fn a_behaviour_file_that_does_not_validate_is_skipped() {
    let dir = robots_dir();
    let mut bad = fixture("stand");
    bad["name"] = json!("broken");
    bad["levels"][0]["primitives"][0]["kind"]["sole"] = json!("no_such_sole");
    std::fs::write(
        dir.path().join("jvrc1/behaviours/broken.json"),
        bad.to_string(),
    )
    .unwrap();
    std::fs::write(dir.path().join("jvrc1/behaviours/junk.json"), "{").unwrap();
    let s = lonely_state(dir.path()).await;
    let (_, _, robots) = call(&s, "GET", "/v1/robots", None, None).await;
    assert_eq!(robots[0]["behaviours"], json!(["reach", "stand"]));
}

#[tokio::test(flavor = "multi_thread")]
async fn a_valid_composition_is_added_to_the_library() {
    let (_dir, s) = lonely().await;
    let mut b = fixture("reach");
    b["name"] = json!("reach_left");
    b["levels"][3]["primitives"][0]["kind"]["frame"] = json!("l_wrist");
    let (status, _, body) = send(&s, "POST", LIBRARY, &b).await;
    assert_eq!(status, StatusCode::CREATED, "{body}");
    assert_eq!(body["name"], "reach_left");
    let (_, _, lib) = call(&s, "GET", LIBRARY, None, None).await;
    assert_eq!(lib.as_array().unwrap().len(), 3);
    // The same name again conflicts.
    let again = send(&s, "POST", LIBRARY, &b).await;
    assert_problem(&again, StatusCode::CONFLICT);
}

/// With a state folder, a behaviour added over HTTP is written there and
/// is in the library of the next supervisor started on it; a save that
/// fails adds nothing and says why.
#[tokio::test(flavor = "multi_thread")]
async fn a_behaviour_added_over_http_is_kept_in_the_state_folder_across_a_restart() {
    let dir = robots_dir();
    let state = tempfile::tempdir().unwrap();
    let start = || async {
        strata_supervisor::AppState::new(
            lonely_peer().await,
            strata_supervisor::SupervisorConfig {
                state_dir: Some(state.path().to_path_buf()),
                ..config(dir.path())
            },
        )
        .unwrap()
    };
    let mut b = fixture("reach");
    b["name"] = json!("reach_left");
    b["levels"][3]["primitives"][0]["kind"]["frame"] = json!("l_wrist");
    let first = start().await;
    let (status, _, body) = send(&first, "POST", LIBRARY, &b).await;
    assert_eq!(status, StatusCode::CREATED, "{body}");
    let saved = state.path().join("behaviours/jvrc1/reach_left.json");
    let on_disk: Value = serde_json::from_slice(&std::fs::read(&saved).unwrap()).unwrap();
    assert_eq!(on_disk["name"], "reach_left");
    drop(first);
    let restarted = start().await;
    let (_, _, lib) = call(&restarted, "GET", LIBRARY, None, None).await;
    let names: Vec<&str> = lib
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["reach", "reach_left", "stand"]);
    // A state folder that cannot be written: a 500 that says so, nothing added.
    let blocked = state.path().join("blocked");
    std::fs::write(&blocked, b"a file, not a folder").unwrap();
    let s = strata_supervisor::AppState::new(
        lonely_peer().await,
        strata_supervisor::SupervisorConfig {
            state_dir: Some(blocked),
            ..config(dir.path())
        },
    )
    .unwrap();
    let got = send(&s, "POST", LIBRARY, &b).await;
    assert_problem(&got, StatusCode::INTERNAL_SERVER_ERROR);
    assert!(
        got.2["detail"]
            .as_str()
            .unwrap()
            .contains("could not be saved"),
        "{}",
        got.2
    );
    let (_, _, lib) = call(&s, "GET", LIBRARY, None, None).await;
    assert_eq!(lib.as_array().unwrap().len(), 2);
}

/// A change to a fixture.
type Edit = Box<dyn Fn(&mut Value)>;

/// Each refusal is a 422 with the JSON path of the bad field.
#[tokio::test(flavor = "multi_thread")]
async fn invalid_compositions_are_422_with_the_json_path() {
    let (_dir, s) = lonely().await;
    let cases: Vec<(&str, Edit, &str, &str)> = vec![
        (
            "unknown link",
            Box::new(|b| b["levels"][3]["primitives"][0]["kind"]["frame"] = json!("no_link")),
            "unknown_frame",
            "levels[3].primitives[0].kind.frame",
        ),
        (
            "unknown joint",
            Box::new(|b| b["levels"][1]["primitives"][0]["kind"]["joints"][0] = json!("NO_JOINT")),
            "unknown_joint",
            "levels[1].primitives[0].kind.joints[0]",
        ),
        (
            "unknown kind",
            Box::new(|b| b["levels"][3]["primitives"][0]["kind"]["type"] = json!("teleport")),
            "unknown_variant",
            "levels[3].primitives[0].kind.type",
        ),
        (
            "duplicate name",
            Box::new(|b| b["levels"][3]["primitives"][1]["name"] = json!("right_hand")),
            "duplicate_name",
            "levels[3].primitives[1].name",
        ),
        (
            "task above a constraint",
            Box::new(|b| {
                b.as_object_mut().unwrap()["levels"]
                    .as_array_mut()
                    .unwrap()
                    .swap(1, 3)
            }),
            "level_order",
            "levels[2].category",
        ),
        (
            "negative gain",
            Box::new(|b| b["levels"][3]["primitives"][0]["gains"]["stiffness"] = json!(-1)),
            "out_of_range",
            "levels[3].primitives[0].gains.stiffness",
        ),
        (
            "number out of range",
            Box::new(|b| b["levels"][3]["primitives"][0]["gains"]["damping"] = json!("NaN")),
            "non_finite",
            "levels[3].primitives[0].gains.damping",
        ),
        (
            "unknown field",
            Box::new(|b| b["levels"][3]["primitives"][0]["gain"] = json!({})),
            "unknown_field",
            "levels[3].primitives[0].gain",
        ),
        (
            "unknown fallback",
            Box::new(|b| b["fallback"] = json!("crouch")),
            "invalid_value",
            "fallback",
        ),
        (
            "bad name",
            Box::new(|b| b["name"] = json!("Reach Left")),
            "invalid_id",
            "name",
        ),
    ];
    for (what, edit, code, path) in cases {
        let mut b = fixture("reach");
        b["name"] = json!("candidate");
        edit(&mut b);
        let got = send(&s, "POST", LIBRARY, &b).await;
        assert_problem(&got, StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(
            (got.2["code"].as_str(), got.2["path"].as_str()),
            (Some(code), Some(path)),
            "{what}: {}",
            got.2
        );
    }
    // The 1e400 literal is out of f64's range.
    let text = fixture("reach")
        .to_string()
        .replacen("\"stiffness\":100", "\"stiffness\":1e400", 1);
    let got = send(&s, "POST", LIBRARY, text).await;
    assert_problem(&got, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(got.2["code"], "non_finite");
}

#[tokio::test(flavor = "multi_thread")]
async fn malformed_json_is_400() {
    let (_dir, s) = lonely().await;
    for (method, uri) in WRITES {
        let got = call(&s, method, uri, Some("secret"), Some("{\"name\": ".into())).await;
        assert_problem(&got, StatusCode::BAD_REQUEST);
        assert_eq!(got.2["code"], "invalid_json");
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn write_routes_need_the_token() {
    let (_dir, s) = lonely().await;
    let body = Some(json!({"name": "stand"}).to_string());
    for (method, uri) in WRITES {
        assert_problem(
            &call(&s, method, uri, None, body.clone()).await,
            StatusCode::UNAUTHORIZED,
        );
        assert_problem(
            &call(&s, method, uri, Some("guess"), body.clone()).await,
            StatusCode::FORBIDDEN,
        );
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn reads_are_open_on_loopback_only_unless_configured() {
    let (dir, s) = lonely().await;
    let remote = SocketAddr::from(([192, 168, 1, 20], 40000));
    let got = call_from(&s, "GET", "/v1/robots", None, None, remote).await;
    assert_problem(&got, StatusCode::UNAUTHORIZED);
    let got = call_from(&s, "GET", "/v1/robots", Some("secret"), None, remote).await;
    assert_eq!(got.0, StatusCode::OK);

    let closed = strata_supervisor::AppState::new(
        lonely_peer().await,
        strata_supervisor::SupervisorConfig {
            open_reads: false,
            ..config(dir.path())
        },
    )
    .unwrap();
    assert_problem(
        &call(&closed, "GET", "/v1/robots", None, None).await,
        StatusCode::UNAUTHORIZED,
    );
    assert_eq!(
        call(&closed, "GET", "/v1/robots", Some("secret"), None)
            .await
            .0,
        StatusCode::OK
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn unknown_names_are_404() {
    let (_dir, s) = lonely().await;
    let cases = [
        ("GET", "/v1/robots/nobody/behaviours", None),
        ("GET", "/v1/robots/nobody/behaviour", None),
        ("GET", "/v1/robots/nobody/primitives", None),
        (
            "POST",
            "/v1/robots/nobody/behaviours",
            Some(fixture("stand").to_string()),
        ),
        (
            "PUT",
            "/v1/robots/nobody/behaviour",
            Some(json!({"name": "stand"}).to_string()),
        ),
        (
            "PUT",
            "/v1/robots/jvrc1/behaviour",
            Some(json!({"name": "moonwalk"}).to_string()),
        ),
        (
            "PATCH",
            "/v1/robots/jvrc1/primitives/tail",
            Some(json!({"goal": {"position": [0, 0, 1]}}).to_string()),
        ),
        ("GET", "/v1/robots/jvrc1/behaviour", None),
        ("GET", "/v2/anything", None),
    ];
    for (method, uri, body) in cases {
        assert_problem(
            &call(&s, method, uri, Some("secret"), body).await,
            StatusCode::NOT_FOUND,
        );
    }
    let got = call(&s, "DELETE", "/v1/robots", Some("secret"), None).await;
    assert_problem(&got, StatusCode::METHOD_NOT_ALLOWED);
}

#[tokio::test(flavor = "multi_thread")]
async fn an_oversize_body_is_413_on_every_write_route() {
    let dir = robots_dir();
    let s = strata_supervisor::AppState::new(
        lonely_peer().await,
        strata_supervisor::SupervisorConfig {
            body_limit: 1024,
            ..config(dir.path())
        },
    )
    .unwrap();
    let mut b = fixture("reach");
    b["description"] = json!("x".repeat(4096));
    for (method, uri) in WRITES {
        let got = send(&s, method, uri, &b).await;
        assert_problem(&got, StatusCode::PAYLOAD_TOO_LARGE);
    }
}

/// A client that sends the start of a body and then nothing (a slow or
/// stalled upload) gets a 408 problem at the request timeout, on every
/// write route.
#[tokio::test(flavor = "multi_thread")]
async fn a_write_whose_body_never_ends_is_408_on_every_write_route() {
    use axum::body::{Body, Bytes};
    use axum::extract::ConnectInfo;
    use axum::http::Request;
    use futures_util::stream::{self, StreamExt};
    use http_body_util::BodyExt;
    use tower::ServiceExt;

    let dir = robots_dir();
    let config = strata_supervisor::SupervisorConfig {
        request_timeout: std::time::Duration::from_millis(100),
        ..config(dir.path())
    };
    let s = strata_supervisor::AppState::new(lonely_peer().await, config).unwrap();
    for (method, uri) in WRITES {
        let start = stream::once(async { Ok::<_, std::io::Error>(Bytes::from_static(b"{")) });
        let body = Body::from_stream(start.chain(stream::pending()));
        let mut req = Request::builder()
            .method(method)
            .uri(uri)
            .header("authorization", "Bearer secret")
            .header("content-type", "application/json")
            .body(body)
            .unwrap();
        req.extensions_mut()
            .insert(ConnectInfo(SocketAddr::from(([127, 0, 0, 1], 40000))));
        let response =
            tokio::time::timeout(TIMEOUT, strata_supervisor::router(s.clone()).oneshot(req))
                .await
                .unwrap()
                .unwrap();
        let status = response.status();
        let content_type = response.headers()["content-type"]
            .to_str()
            .unwrap()
            .to_string();
        let bytes = response.into_body().collect().await.unwrap().to_bytes();
        let problem: Value = serde_json::from_slice(&bytes).unwrap();
        assert_problem(
            &(status, content_type, problem),
            StatusCode::REQUEST_TIMEOUT,
        );
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn controller_routes_without_a_live_controller_are_503() {
    let (_dir, s) = lonely().await;
    let cases = [
        ("GET", "/v1/robots/jvrc1/primitives", None),
        (
            "PUT",
            "/v1/robots/jvrc1/behaviour",
            Some(json!({"name": "reach"}).to_string()),
        ),
        (
            "PUT",
            "/v1/robots/jvrc1/behaviour",
            Some(fixture("stand").to_string()),
        ),
    ];
    for (method, uri, body) in cases {
        assert_problem(
            &call(&s, method, uri, Some("secret"), body).await,
            StatusCode::SERVICE_UNAVAILABLE,
        );
    }
}

/// A started supervisor and a fake controller it has found and adopted.
async fn with_controller(
    answer: Answer,
) -> (
    tempfile::TempDir,
    strata_supervisor::SupervisorHandle,
    FakeController,
) {
    let Supervised {
        dir,
        handle,
        fake,
        mut events,
        ..
    } = supervised(|c| c, &fixture("stand"), answer).await;
    next_event(&mut events, |e| {
        matches!(
            &e.event,
            strata_supervisor::AnyEvent::Wire(strata_schemas::EventMsg::Controller { .. })
        )
    })
    .await;
    if answer != Answer::Silent {
        next_event(&mut events, |e| {
            matches!(e.event, strata_supervisor::AnyEvent::Supervisor(_))
        })
        .await;
    }
    (dir, handle, fake)
}

#[tokio::test(flavor = "multi_thread")]
async fn a_controller_that_never_answers_is_504_and_a_second_activation_meanwhile_is_409() {
    let (_dir, handle, mut fake) = with_controller(Answer::Silent).await;
    let s = handle.state().clone();
    assert_problem(
        &call(&s, "GET", "/v1/robots/jvrc1/primitives", None, None).await,
        StatusCode::GATEWAY_TIMEOUT,
    );
    let first = {
        let s = s.clone();
        tokio::spawn(async move { activate(&s, json!({"name": "reach"})).await })
    };
    assert_eq!(fake.next_received().await.name, "reach");
    let second = activate(&s, json!({"name": "stand"})).await;
    assert_problem(&second, StatusCode::CONFLICT);
    let first = tokio::time::timeout(TIMEOUT, first).await.unwrap().unwrap();
    assert_problem(&first, StatusCode::GATEWAY_TIMEOUT);
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_refusal_by_the_controller_is_422_with_its_code_and_path() {
    let (_dir, handle, mut fake) = with_controller(Answer::Refuse).await;
    let s = handle.state().clone();
    let got = activate(&s, json!({"name": "reach"})).await;
    assert_problem(&got, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(got.2["code"], "unknown_frame");
    assert_eq!(got.2["path"], "levels[0].primitives[0].kind.frame");
    assert_eq!(fake.next_received().await.name, "reach");
    // Still the adopted one.
    let (_, _, active) = call(&s, "GET", "/v1/robots/jvrc1/behaviour", None, None).await;
    assert_eq!(active["name"], "stand");
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn activation_by_name_and_inline_send_the_spec_and_report_the_reply() {
    let (_dir, handle, mut fake) = with_controller(Answer::Accept).await;
    let s = handle.state().clone();
    let (status, _, body) = activate(&s, json!({"name": "reach"})).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(body, serde_json::to_value(spec(&fixture("reach"))).unwrap());
    assert_eq!(fake.next_received().await, spec(&fixture("reach")));
    assert_eq!(fake.active().name, "reach");
    let (_, _, active) = call(&s, "GET", "/v1/robots/jvrc1/behaviour", None, None).await;
    assert_eq!(active["name"], "reach");

    let mut inline = fixture("stand");
    inline["name"] = json!("stand_wide");
    let (status, _, body) = activate(&s, &inline).await;
    assert_eq!(status, StatusCode::OK, "{body}");
    assert_eq!(fake.next_received().await.name, "stand_wide");
    let (_, _, robots) = call(&s, "GET", "/v1/robots", None, None).await;
    assert_eq!(robots[0]["alive"], true);
    assert_eq!(robots[0]["active_behaviour"], "stand_wide");

    let mut bad = fixture("stand");
    bad["levels"][0]["primitives"][0]["kind"]["sole"] = json!("third_foot");
    let got = activate(&s, &bad).await;
    assert_problem(&got, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(got.2["path"], "levels[0].primitives[0].kind.sole");
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn primitives_list_the_controller_entries_with_their_latest_state() {
    let (_dir, handle, fake) = with_controller(Answer::Accept).await;
    let s = handle.state().clone();
    let mut events = s.subscribe();
    fake.wait_for_listener().await;
    fake.state("hip", vec![0.8]).await;
    // An event after the state, on the same session: the state is in when it is.
    fake.feasibility("hip", true).await;
    next_event(&mut events, |e| e.event.kind() == "feasibility").await;
    let (status, _, list) = call(&s, "GET", "/v1/robots/jvrc1/primitives", None, None).await;
    assert_eq!(status, StatusCode::OK, "{list}");
    let entry = |name: &str| {
        list.as_array()
            .unwrap()
            .iter()
            .find(|p| p["info"]["name"] == name)
            .unwrap()
    };
    let hip = entry("hip");
    assert_eq!(hip["info"]["category"], "task");
    assert_eq!(hip["state"]["position"], json!([0.8]));
    let posture = entry("posture");
    assert_eq!(posture["state"], Value::Null);
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_patch_puts_the_goal_and_gains_and_refuses_bad_numbers() {
    let (_dir, handle, mut fake) = with_controller(Answer::Accept).await;
    let s = handle.state().clone();
    let patch = json!({"goal": {"position": [0.0, 0.0, 0.75]}, "gains": {"stiffness": 50}});
    let (status, _, body) = send(&s, "PATCH", HIP, &patch).await;
    assert_eq!(status, StatusCode::ACCEPTED, "{body}");
    let (p, g) = fake.next_goal().await;
    assert_eq!((p.as_str(), g.position), ("hip", Some([0.0, 0.0, 0.75])));
    let cases = [
        (json!({"goal": {"position": [0, 0]}}), "goal.position"),
        (
            json!({"goal": {"orientation": [0, 0, 0, 2]}}),
            "goal.orientation",
        ),
        (json!({"gains": {"damping": -3}}), "gains.damping"),
        (json!({"gains": {"stiffness": [1, 2]}}), "gains.stiffness"),
        (json!({"goal": {"velocity": [0, 0, 0, 0]}}), "goal.velocity"),
        (json!({"goals": {}}), "goals"),
        (json!({}), ""),
    ];
    for (body, path) in cases {
        let got = send(&s, "PATCH", HIP, &body).await;
        assert_problem(&got, StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(got.2["path"], path, "{body}: {}", got.2);
    }
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_request_past_the_request_timeout_is_408() {
    let Supervised {
        dir: _dir,
        handle,
        fake,
        mut events,
        ..
    } = supervised(
        |c| strata_supervisor::SupervisorConfig {
            request_timeout: std::time::Duration::from_millis(100),
            ..c
        },
        &fixture("stand"),
        Answer::Silent,
    )
    .await;
    next_event(&mut events, |e| e.event.kind() == "controller").await;
    let got = call(
        handle.state(),
        "GET",
        "/v1/robots/jvrc1/primitives",
        None,
        None,
    )
    .await;
    assert_problem(&got, StatusCode::REQUEST_TIMEOUT);
    stop_both(fake, handle).await;
}

/// A raw HTTP/1.1 client on its own TCP connection.
struct RawClient(tokio::net::TcpStream);

impl RawClient {
    /// Connects to `addr` and sends `GET path`.
    async fn get(addr: SocketAddr, path: &str) -> RawClient {
        use tokio::io::AsyncWriteExt;
        let mut tcp = tokio::time::timeout(TIMEOUT, tokio::net::TcpStream::connect(addr))
            .await
            .unwrap()
            .unwrap();
        let request = format!("GET {path} HTTP/1.1\r\nhost: 127.0.0.1\r\n\r\n");
        tcp.write_all(request.as_bytes()).await.unwrap();
        RawClient(tcp)
    }

    /// The status line of the response, once its head has arrived.
    async fn status_line(&mut self) -> String {
        use tokio::io::AsyncReadExt;
        let mut head = Vec::new();
        let mut byte = [0u8; 1];
        while !head.ends_with(b"\r\n\r\n") {
            assert_eq!(
                self.0.read(&mut byte).await.unwrap(),
                1,
                "connection closed"
            );
            head.push(byte[0]);
        }
        let head = String::from_utf8(head).unwrap();
        head.lines().next().unwrap().to_string()
    }
}

/// With a limit of 4 connections, 4 event streams held open fill it: 4
/// more connections wait unanswered, are served as the streams close, and
/// the server answers new connections afterwards.
#[tokio::test(flavor = "multi_thread")]
async fn connections_beyond_the_limit_wait_until_open_ones_close() {
    let dir = robots_dir();
    let config = strata_supervisor::SupervisorConfig {
        max_connections: 4,
        // A closed stream is noticed at its next write.
        sse_keep_alive: std::time::Duration::from_millis(50),
        ..config(dir.path())
    };
    let handle = strata_supervisor::start(lonely_peer().await, config)
        .await
        .unwrap();
    let addr = handle.local_addr();
    let mut streams = Vec::new();
    for _ in 0..4 {
        let mut c = RawClient::get(addr, "/v1/events").await;
        let line = tokio::time::timeout(TIMEOUT, c.status_line())
            .await
            .unwrap();
        assert_eq!(line, "HTTP/1.1 200 OK");
        streams.push(c);
    }
    let mut waiting = Vec::new();
    for _ in 0..4 {
        waiting.push(RawClient::get(addr, "/healthz").await);
    }
    for w in &mut waiting {
        let answered =
            tokio::time::timeout(std::time::Duration::from_millis(200), w.status_line()).await;
        assert!(
            answered.is_err(),
            "a connection beyond the limit was served"
        );
    }
    drop(streams);
    for mut w in waiting {
        let line = tokio::time::timeout(TIMEOUT, w.status_line())
            .await
            .unwrap();
        assert_eq!(line, "HTTP/1.1 200 OK");
    }
    for _ in 0..8 {
        let mut c = RawClient::get(addr, "/healthz").await;
        let line = tokio::time::timeout(TIMEOUT, c.status_line())
            .await
            .unwrap();
        assert_eq!(line, "HTTP/1.1 200 OK");
    }
    handle.shutdown().await;
}
