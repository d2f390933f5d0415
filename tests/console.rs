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
    let names: Vec<&str> = listing
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["info"]["name"].as_str().unwrap())
        .collect();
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
    let log = driver.console(&page).await;
    assert!(errors(&log).is_empty(), "console errors at load: {log:?}");
    screenshot(&page, "1-stand-read-only").await;

    // 2. The token unlocks the controls.
    let field = page.find(Locator::Id("token")).await.unwrap();
    field.send_keys(TOKEN).await.unwrap();
    click(&page, "token-save").await;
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
    let keys = RobotKeys::new("jvrc1");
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

async fn flag_of_page(page: &Client, primitive: &str) -> String {
    let v = page.execute(&flag_of(primitive), vec![]).await.unwrap();
    v.as_str().unwrap_or_default().to_string()
}
