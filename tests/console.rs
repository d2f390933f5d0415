//! The operator console (issue #17) in a real browser: headless Chromium
//! driven through chromedriver (WebDriver, the `fantoccini` crate), against
//! the supervisor of the end-to-end system (the simulated JVRC-1 on a
//! simulated clock, `tests/common`). Each step's screenshot is written to
//! `<target>/debug/console-screenshots/`.
//!
//! Where `chromium` or `chromedriver` is not installed (`.ci/run` installs
//! the Debian packages `chromium` and `chromium-driver` when it can), the
//! test prints `SKIPPED` with the reason and passes.
mod common;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use common::*;
use fantoccini::actions::{
    InputSource, KeyAction, KeyActions, MOUSE_BUTTON_LEFT, MouseActions, PointerAction,
};
use fantoccini::key::Key;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};
use strata_schemas::EventMsg;
use strata_testkit::net::{RobotKeys, SYSTEM_TIMEOUT, free_port};

/// How long the page may take to show what a step waits for (page loads,
/// the first primitives, a behaviour switch) on a loaded 2-core machine
/// in a debug build. The one timing the test asserts is the page's own.
const PAGE_WAIT: Duration = SYSTEM_TIMEOUT;

/// `name` on `$PATH`.
fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// The browser and its driver, or why they are not there.
fn browser() -> Result<(PathBuf, PathBuf), String> {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find_map(on_path)
        .ok_or("no chromium on PATH (Debian package `chromium`)")?;
    let driver = on_path("chromedriver").ok_or("no chromedriver on PATH (`chromium-driver`)")?;
    Ok((chromium, driver))
}

/// chromedriver on a loopback port, in a process group of its own that
/// the browsers it starts join: dropping it kills the group, so that a
/// test that fails before it closes its session leaves no browser behind.
struct Driver {
    child: Child,
    port: u16,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let group = self.child.id() as libc::pid_t;
        // SAFETY: kill(2) with a negative pid signals that process group,
        // the one `process_group(0)` made for this child.
        unsafe { libc::kill(-group, libc::SIGKILL) };
        let _ = self.child.wait();
    }
}

impl Driver {
    /// Starts `driver` and waits until it answers `/status` as ready.
    async fn start(driver: &Path) -> Driver {
        let port = free_port();
        let child = Command::new(driver)
            .arg(format!("--port={port}"))
            .process_group(0)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let d = Driver { child, port };
        let web = reqwest::Client::new();
        within("chromedriver to be ready", async {
            loop {
                if let Ok(r) = web.get(d.url("/status")).send().await
                    && let Ok(v) = r.json::<Value>().await
                    && v["value"]["ready"] == true
                {
                    return;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await;
        d
    }

    fn url(&self, path: &str) -> String {
        format!("http://127.0.0.1:{}{path}", self.port)
    }

    /// A headless Chromium session that keeps the page's console
    /// messages.
    async fn session(&self, chromium: &Path) -> Client {
        let caps = json!({
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": chromium,
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu",
                         "--disable-dev-shm-usage", "--disable-crash-reporter",
                         "--window-size=1280,800"],
            },
            "goog:loggingPrefs": { "browser": "ALL" },
        });
        let Value::Object(caps) = caps else {
            unreachable!()
        };
        within(
            "a browser session",
            ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
                .capabilities(caps)
                .connect(&self.url("")),
        )
        .await
        .expect("chromedriver opens a Chromium session")
    }

    /// The page's console messages since the last call (chromedriver's
    /// log endpoint, which WebDriver itself does not have).
    async fn console(&self, page: &Client) -> Vec<Value> {
        let id = page.session_id().await.unwrap().unwrap();
        let r = reqwest::Client::new()
            .post(self.url(&format!("/session/{id}/se/log")))
            .json(&json!({ "type": "browser" }))
            .send()
            .await
            .unwrap();
        let v: Value = r.json().await.unwrap();
        v["value"].as_array().cloned().unwrap_or_default()
    }
}

/// Saves the page as `<n>-<step>.png` beside the test binaries.
async fn screenshot(page: &Client, step: &str) {
    let dir = Path::new(env!("CARGO_BIN_EXE_strata"))
        .parent()
        .unwrap()
        .join("console-screenshots");
    std::fs::create_dir_all(&dir).unwrap();
    let png = page.screenshot().await.unwrap();
    std::fs::write(dir.join(format!("{step}.png")), png).unwrap();
}

/// Sizes the window so that the page gets `width` x `height` pixels (the
/// window's own frame, even headless, takes some).
async fn viewport(page: &Client, width: u32, height: u32) {
    let frame = page
        .execute(
            "return [window.outerWidth - window.innerWidth, window.outerHeight - window.innerHeight];",
            vec![],
        )
        .await
        .unwrap();
    let frame: [u32; 2] = serde_json::from_value(frame).unwrap();
    page.set_window_size(width + frame[0], height + frame[1])
        .await
        .unwrap();
}

/// Scrolls the element `css` to the top of the window (for a screenshot).
async fn show(page: &Client, css: &str) {
    page.execute(
        "document.querySelector(arguments[0]).scrollIntoView({ block: 'start' });",
        vec![json!(css)],
    )
    .await
    .unwrap();
}

/// Runs `script` in the page until it returns something other than
/// `null`/`false`, and answers that.
async fn wait_for(page: &Client, what: &str, script: &str) -> Value {
    let deadline = Instant::now() + PAGE_WAIT;
    loop {
        let v = page.execute(script, vec![]).await.unwrap();
        if !(v.is_null() || v == false) {
            return v;
        }
        if Instant::now() > deadline {
            screenshot(page, "failed").await;
            panic!("the page did not show {what} (screenshot failed.png)");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The flag the page shows for `primitive` ("feasible", "INFEASIBLE", ...).
fn flag_of(primitive: &str) -> String {
    format!(
        "const r = document.querySelector('#primitives tr[data-primitive=\"{primitive}\"]');
         return r ? r.cells[4].textContent : null;"
    )
}

/// Clicks the element with id `id`.
async fn click(page: &Client, id: &str) {
    page.find(Locator::Id(id))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
}

async fn enabled(page: &Client, id: &str) -> bool {
    page.find(Locator::Id(id))
        .await
        .unwrap()
        .is_enabled()
        .await
        .unwrap()
}

/// Now on the host's clock, as the page's `Date.now()` reads it (ms).
fn epoch_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1e3
}

/// The console's error entries that are not the browser's note of an
/// HTTP error status (a 422 the page was asked to show).
fn errors(log: &[Value]) -> Vec<&Value> {
    log.iter()
        .filter(|e| e["level"] == "SEVERE")
        .filter(|e| {
            let m = e["message"].as_str().unwrap_or("");
            !(e["source"] == "network" && m.contains("status of 422"))
        })
        .collect()
}

/// One operator session, in order: the page loads without a console
/// error and shows `stand`'s primitives with their flags as text and the
/// loop telemetry while it is read-only; the token unlocks the controls;
/// `reach` is activated, a hand target out of reach is typed in, and the
/// page shows `right_hand` infeasible within 1 s of the controller's flip
/// reaching this process (both on this host's clock; the flip itself comes
/// when the arm has strained, in simulated time), then the supervisor's
/// policy event; a behaviour naming a link JVRC-1 does not have is refused
/// and the page shows the API's 422 with its JSON path, and once put right
/// it is saved and activated from the page. Then the page at a
/// phone's width still fits its screen, and when the supervisor stops and
/// starts again the page says its event stream was lost, then resumed.
#[tokio::test(flavor = "multi_thread")]
async fn the_console_shows_flags_live_unlocks_with_the_token_and_shows_where_a_behaviour_is_wrong()
{
    let (chromium, chromedriver) = match browser() {
        Ok(found) => found,
        Err(why) => {
            eprintln!("SKIPPED: the console's browser test needs Chromium: {why}");
            return;
        }
    };
    let robots = repo_robots();
    let mut system = System::start(&robots, &["jvrc1"]).await;
    let driver = Driver::start(&chromedriver).await;
    let page = driver.session(&chromium).await;

    // 1. Loaded, read-only, `stand`'s primitives with their flags.
    within("the console to load", page.goto(&system.url("/")))
        .await
        .unwrap();
    viewport(&page, 1280, 800).await;
    let (status, listing) = system.get_json("/v1/robots/jvrc1/primitives").await;
    assert_eq!(status, 200, "{listing}");
    let names = primitive_names(&listing);
    assert!(
        names.contains(&"com") && names.contains(&"posture"),
        "{names:?}"
    );
    for name in &names {
        let flag = wait_for(&page, &format!("{name}'s flag"), &flag_of(name)).await;
        let flag = flag.as_str().unwrap();
        assert!(["feasible", "INFEASIBLE"].contains(&flag), "{name}: {flag}");
    }
    wait_for(
        &page,
        "the loop telemetry",
        "return document.getElementById('telemetry').textContent.startsWith('cycle median');",
    )
    .await;
    assert!(
        !enabled(&page, "activate").await,
        "read-only without the token"
    );
    let lock = page.find(Locator::Id("lock-state")).await.unwrap();
    assert!(lock.text().await.unwrap().contains("read-only"));
    let (links, capsules) = body_drawn(&page).await;
    let (_, body) = system.get_json("/v1/robots/jvrc1/body").await;
    assert_eq!(links, body["links"].as_array().unwrap().len() as u64);
    assert_eq!(capsules, body["capsules"].as_array().unwrap().len() as u64);
    assert!(capsules > 0, "{body}");
    let log = driver.console(&page).await;
    assert!(errors(&log).is_empty(), "console errors at load: {log:?}");
    screenshot(&page, "1-stand-read-only").await;

    // 2. The token unlocks the controls, from the keyboard alone: Tab to
    // the field, type, Tab to the button, Enter.
    tab_to(&page, "token").await;
    let field = page.active_element().await.unwrap();
    field.send_keys(TOKEN).await.unwrap();
    tab_to(&page, "token-save").await;
    press(&page, Key::Enter).await;
    wait_for(
        &page,
        "the controls unlocked",
        "return document.getElementById('lock-state').dataset.unlocked === 'true';",
    )
    .await;
    for id in ["activate", "goal-send", "composer-save"] {
        assert!(enabled(&page, id).await, "{id} enabled with the token");
    }
    screenshot(&page, "2-unlocked").await;

    // 3. `reach`, a target out of reach, the flag and the policy.
    page.find(Locator::Css("#behaviour-select option[value='reach']"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    click(&page, "activate").await;
    wait_for(
        &page,
        "reach activated",
        "return document.getElementById('done').textContent.includes(\"'reach' activated\");",
    )
    .await;
    wait_for(
        &page,
        "the right hand among the tasks to steer",
        "return document.querySelector('#goal-primitive option[value=\"right_hand\"]') !== null;",
    )
    .await;
    page.find(Locator::Css("#goal-primitive option[value='right_hand']"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    // The hand's goal is held where it was at the activation: the fields
    // start at the hand's position.
    let hand_at = wait_for(
        &page,
        "the right hand's position in the goal fields",
        "return document.getElementById('goal-primitive').value === 'right_hand'
           && document.getElementById('goal-x').value !== ''
           ? ['x', 'y', 'z'].map((a) => Number(document.getElementById('goal-' + a).value)) : null;",
    )
    .await;
    let start: Vec<f64> = serde_json::from_value(hand_at).unwrap();
    assert_eq!(flag_of_page(&page, "right_hand").await, "feasible");
    // The gains the fields show (the hand's own) go back as a PATCH.
    click(&page, "gains-send").await;
    wait_for(
        &page,
        "the gains set",
        "return document.getElementById('done').textContent.includes(\"gains of 'right_hand' set\");",
    )
    .await;
    // Dragging the hand's goal ring in the front view moves its goal in y
    // and z by what the mouse moved, and leaves x.
    let before = hand_goal(&system).await;
    let (dx, dy) = (-20.0, -20.0);
    let metres_per_px = drag_goal_ring(&page, dx, dy).await;
    let dragged = within("the dragged goal in force", async {
        loop {
            let g = hand_goal(&system).await;
            if (g[1] - before[1]).abs() > 0.01 {
                return g;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
    let moved = [dragged[1] - before[1], dragged[2] - before[2]];
    let expected = [dx * metres_per_px, -dy * metres_per_px];
    for k in 0..2 {
        assert!(
            (moved[k] - expected[k]).abs() < 0.01,
            "dragged by {moved:?} m, the mouse moved {expected:?} m"
        );
    }
    assert!(
        (dragged[0] - before[0]).abs() < 1e-6,
        "{before:?} -> {dragged:?}"
    );
    let fields = page
        .execute(
            "return ['x', 'y', 'z'].map((a) => Number(document.getElementById('goal-' + a).value));",
            vec![],
        )
        .await
        .unwrap();
    let fields: Vec<f64> = serde_json::from_value(fields).unwrap();
    for k in 0..3 {
        assert!(
            (fields[k] - dragged[k]).abs() < 1e-3,
            "fields {fields:?}, goal {dragged:?}"
        );
    }
    screenshot(&page, "3a-goal-dragged").await;

    // An obstacle put on Zenoh is drawn with the clearance the obstacle
    // constraint measures.
    let keys = RobotKeys::new("jvrc1");
    let sphere = [dragged[0], dragged[1] - 0.35, dragged[2]];
    system
        .put(
            &keys.obstacles(),
            &json!([{ "type": "sphere", "center": sphere, "radius": 0.05 }]),
        )
        .await;
    wait_for(
        &page,
        "the obstacle and its clearance",
        "return document.querySelectorAll('#view-front circle.obstacle').length === 1
           && document.getElementById('clearance').dataset.clearance !== '';",
    )
    .await;
    // The arm still moves to the dragged goal: the page and the API agree
    // once it has settled.
    let (shown, measured) = within("the page's clearance to match the constraint's", async {
        loop {
            let shown = page
                .execute(
                    "return Number(document.getElementById('clearance').dataset.clearance);",
                    vec![],
                )
                .await
                .unwrap()
                .as_f64()
                .unwrap();
            let (_, list) = system.get_json("/v1/robots/jvrc1/primitives").await;
            let constraint = list
                .as_array()
                .unwrap()
                .iter()
                .find(|p| p["info"]["kind"]["type"] == "obstacles")
                .unwrap()
                .clone();
            let measured = constraint["state"]["distance"].as_f64().unwrap();
            if (shown - measured).abs() < 0.002 {
                return (shown, measured);
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await;
    // Beyond `reach`'s 50 mm safety distance: the arm is left alone.
    assert!(
        measured > 0.05,
        "the page shows {shown} m, the constraint {measured} m"
    );
    show(&page, "#view-panel").await;
    screenshot(&page, "3b-obstacle-clearance").await;
    system.put(&keys.obstacles(), &json!([])).await;

    let events = system.events(&keys.events()).await;
    let target = [start[0] + 1.5, start[1] - 0.5, start[2] + 0.3];
    for (axis, v) in ["x", "y", "z"].iter().zip(target) {
        let input = page
            .find(Locator::Id(&format!("goal-{axis}")))
            .await
            .unwrap();
        input.clear().await.unwrap();
        input.send_keys(&format!("{v:.3}")).await.unwrap();
    }
    click(&page, "goal-send").await;
    events
        .next_where("the hand's infeasibility event", |e| {
            matches!(e, EventMsg::Feasibility { primitive, feasible: false, .. }
                if primitive == "right_hand")
        })
        .await;
    let flipped_ms = epoch_ms();
    // The retreat may have made the hand feasible again by now: the row
    // keeps when it last showed it infeasible.
    let shown = wait_for(
        &page,
        "right_hand infeasible",
        "const r = document.querySelector('#primitives tr[data-primitive=\"right_hand\"]');
         const sent = Number(document.getElementById('goal-send').dataset.sentAt);
         const at = r ? Number(r.dataset.infeasibleShownAt) : 0;
         return at > sent ? at : null;",
    )
    .await;
    let shown_ms = shown.as_f64().unwrap();
    let sent = page
        .execute(
            "return Number(document.getElementById('goal-send').dataset.sentAt);",
            vec![],
        )
        .await
        .unwrap();
    eprintln!(
        "console: right_hand shown infeasible {:.0} ms after the flip reached the test, {:.0} ms after the page sent the goal",
        shown_ms - flipped_ms,
        shown_ms - sent.as_f64().unwrap()
    );
    assert!(
        shown_ms - flipped_ms <= 1000.0,
        "the page showed the flip {:.0} ms after it reached the test",
        shown_ms - flipped_ms
    );
    let policy = wait_for(
        &page,
        "the hand's policy event",
        "const e = [...document.querySelectorAll('#events li[data-type=\"policy\"]')]
           .find((li) => li.textContent.includes('right_hand'));
         return e ? e.textContent : null;",
    )
    .await;
    assert!(policy.as_str().unwrap().contains("retreat"), "{policy}");
    show(&page, "#primitives-panel").await;
    screenshot(&page, "3-reach-infeasible-retreat").await;

    // 4. A behaviour naming a link JVRC-1 does not have: the API's 422
    // and its path, on the page.
    let mut bad = serde_json::to_value(behaviour(&robots, "jvrc1", "stand")).unwrap();
    bad["name"] = json!("stand_broken");
    bad["levels"][3]["primitives"][0]["kind"]["frame"] = json!("NO_SUCH_LINK");
    let (status, problem) = system
        .send_json(reqwest::Method::POST, "/v1/robots/jvrc1/behaviours", &bad)
        .await;
    assert_eq!(status, 422, "{problem}");
    let path = problem["path"].as_str().unwrap();
    assert!(path.contains("levels[3].primitives[0]"), "{problem}");
    let editor = page.find(Locator::Id("composer-text")).await.unwrap();
    page.execute(
        "arguments[0].value = arguments[1];",
        vec![
            serde_json::to_value(&editor).unwrap(),
            json!(serde_json::to_string_pretty(&bad).unwrap()),
        ],
    )
    .await
    .unwrap();
    click(&page, "composer-save").await;
    let shown = wait_for(
        &page,
        "the 422 problem",
        "const p = document.getElementById('problem');
         return p.hidden ? null : p.innerText;",
    )
    .await;
    let shown = shown.as_str().unwrap();
    assert!(
        shown.contains("422") && shown.contains(&format!("at {path}")),
        "the page shows {shown:?}, the API said {problem}"
    );
    show(&page, "#composer-save").await;
    screenshot(&page, "4-behaviour-422-path").await;

    // The same with the link put right and a name of its own: saved to
    // the library, then active.
    let mut good = bad;
    good["name"] = json!("stand_console");
    good["levels"][3]["primitives"][0]["kind"]["frame"] = json!("PELVIS_S");
    page.execute(
        "arguments[0].value = arguments[1];",
        vec![
            serde_json::to_value(&editor).unwrap(),
            json!(serde_json::to_string_pretty(&good).unwrap()),
        ],
    )
    .await
    .unwrap();
    click(&page, "composer-save-activate").await;
    wait_for(
        &page,
        "the composed behaviour saved and active",
        "return document.getElementById('done').textContent.includes(\"'stand_console' saved and activated\")
           && [...document.querySelectorAll('#robots li')].some((li) => li.textContent.includes('behaviour stand_console'));",
    )
    .await;
    assert_eq!(
        system.controller_behaviour("jvrc1").await.name,
        "stand_console"
    );

    // 5. A phone's width: nothing wider than the screen.
    viewport(&page, 390, 844).await;
    let fits = wait_for(
        &page,
        "the page within a phone's width",
        "return document.documentElement.scrollWidth <= window.innerWidth;",
    )
    .await;
    assert_eq!(fits, true);
    screenshot(&page, "5-phone-width").await;

    // 6. The supervisor stops and comes back on the same address: the page
    // says the event stream is lost, then resumes it with Last-Event-ID.
    system.stop_supervisor().await;
    wait_for(
        &page,
        "the event stream lost",
        "return document.getElementById('stream').dataset.ok === 'false';",
    )
    .await;
    screenshot(&page, "6-events-lost").await;
    system.start_supervisor().await;
    let resumed = wait_for(
        &page,
        "the event stream resumed",
        "const s = document.getElementById('stream');
         return s.dataset.ok === 'true' && s.textContent.includes('resumed after') ? s.textContent : null;",
    )
    .await;
    assert!(resumed.as_str().unwrap().contains("live"), "{resumed}");

    // The browser notes each request refused while the supervisor was
    // away as a network error; nothing else may be an error.
    let log = driver.console(&page).await;
    let unexpected: Vec<_> = errors(&log)
        .into_iter()
        .filter(|e| e["source"] != "network")
        .collect();
    assert!(unexpected.is_empty(), "console errors: {log:?}");
    page.close().await.unwrap();
}

/// Presses `key` on the keyboard (wherever the focus is).
async fn press(page: &Client, key: Key) {
    let keys = KeyActions::new("keyboard".into())
        .then(KeyAction::Down { value: key.into() })
        .then(KeyAction::Up { value: key.into() });
    page.perform_actions(keys).await.unwrap();
}

/// Presses Tab until the element with id `id` has the focus: it is
/// reachable from the keyboard, in the page's order.
async fn tab_to(page: &Client, id: &str) {
    let focused = "return document.activeElement ? document.activeElement.id : null;";
    for _ in 0..80 {
        if page.execute(focused, vec![]).await.unwrap() == json!(id) {
            return;
        }
        press(page, Key::Tab).await;
    }
    screenshot(page, "failed").await;
    panic!("#{id} was not reached with Tab in 80 presses (screenshot failed.png)");
}

/// The body the page draws: links, capsules and, once the controller
/// has had a state, in both views.
async fn body_drawn(page: &Client) -> (u64, u64) {
    let v = wait_for(
        page,
        "the robot's links and capsules in both views",
        "const n = (v, c) => document.querySelectorAll(`#view-${v} .${c}`).length;
         return n('front', 'link') > 0 && n('side', 'capsule') > 0
           ? [n('front', 'link'), n('front', 'capsule')] : null;",
    )
    .await;
    serde_json::from_value(v).unwrap()
}

/// Drags the selected task's goal ring in the front view by `(dx, dy)`
/// pixels with the mouse, and answers the page's world metres per pixel.
/// The views are redrawn every 100 ms until the ring is grabbed, so the
/// mouse goes to where the ring is, not to an element that may be gone.
async fn drag_goal_ring(page: &Client, dx: f64, dy: f64) -> f64 {
    show(page, "#view-panel").await;
    let at = wait_for(
        page,
        "the goal ring to drag",
        "const ring = document.querySelector('#view-front circle.goal.draggable');
         if (!ring) return null;
         const r = ring.getBoundingClientRect();
         const view = document.getElementById('view-front').getBoundingClientRect();
         return [r.x + r.width / 2, r.y + r.height / 2, 2 / view.width];",
    )
    .await;
    let [x, y, metres_per_px]: [f64; 3] = serde_json::from_value(at).unwrap();
    let step = |x: f64, y: f64| PointerAction::MoveBy {
        duration: Some(Duration::from_millis(50)),
        x,
        y,
    };
    let mouse = MouseActions::new("mouse".into())
        .then(PointerAction::MoveTo {
            duration: None,
            x: x.round(),
            y: y.round(),
        })
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        })
        .then(step(dx / 2.0, dy / 2.0))
        .then(step(dx / 2.0, dy / 2.0))
        .then(PointerAction::Up {
            button: MOUSE_BUTTON_LEFT,
        });
    page.perform_actions(mouse).await.unwrap();
    metres_per_px
}

/// The right hand's goal in force, as the API lists it.
async fn hand_goal(system: &System) -> [f64; 3] {
    let (_, list) = system.get_json("/v1/robots/jvrc1/primitives").await;
    let hand = listed(&list, "right_hand");
    serde_json::from_value(hand["goal_in_force"]["position"].clone()).unwrap()
}

async fn flag_of_page(page: &Client, primitive: &str) -> String {
    let v = page.execute(&flag_of(primitive), vec![]).await.unwrap();
    v.as_str().unwrap_or_default().to_string()
}
