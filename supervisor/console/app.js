// The operator console: robots, primitives with their flags and margins,
// the front and side views, the event log, and (with the token) behaviour
// activation, composition, goals and gains. Everything comes from the
// supervisor's public API: the primitives and the body come at 10 Hz from
// `/v1/robots/{robot}/live`, and every event (a feasibility flip first of
// all) from `/v1/events` as it comes, both Server-Sent Events.

import { Problem, follow, followEvents, request, setToken, token } from "./api.js";
import { clearanceOf, draw, pointOf } from "./view.js";

const ROBOTS_MS = 1000;
const HISTORY_MS = 10000;
const MAX_EVENTS = 500;
const EVENT_TYPES = [
  "feasibility", "activation", "rejected_input", "policy", "watchdog",
  "deadline_miss", "controller", "recording", "sensor", "estimation", "behaviour", "fault", "lagged",
];

const $ = (id) => document.getElementById(id);

const state = {
  robots: [],
  robot: null,
  primitives: [],
  // `GET .../body`: link frames, capsules and obstacles (null while unknown).
  body: null,
  // name -> [[Date.now(), margin], ...] over the last HISTORY_MS.
  history: new Map(),
  // name -> { feasible, stamp }: the newest flag from a state or an event.
  flags: new Map(),
  library: [],
  hidden: new Set(),
};

function text(tag, content, cls) {
  const e = document.createElement(tag);
  e.textContent = content;
  if (cls) {
    e.className = cls;
  }
  return e;
}

function fmt(x, digits = 3) {
  return typeof x === "number" && Number.isFinite(x) ? x.toFixed(digits) : "-";
}

function vec(v) {
  return Array.isArray(v) ? `[${v.map((x) => fmt(x)).join(", ")}]` : "-";
}

// ---- errors and results ------------------------------------------------

function showProblem(e) {
  const box = $("problem");
  box.replaceChildren();
  if (e instanceof Problem) {
    const code = e.code ? ` (${e.code})` : "";
    box.append(text("strong", `${e.status ? e.status + " " : ""}${e.title}${code}`, "title"));
    box.append(text("p", e.detail, "detail"));
    if (e.path !== null && e.path !== undefined) {
      box.append(text("p", `at ${e.path === "" ? "(the whole body)" : e.path}`, "path"));
    }
  } else {
    box.append(text("strong", "Error", "title"));
    box.append(text("p", String(e.message || e), "detail"));
  }
  box.hidden = false;
  $("done").textContent = "";
}

function done(message) {
  $("problem").hidden = true;
  $("done").textContent = message;
}

async function act(what, f) {
  try {
    const result = await f();
    done(what);
    return result;
  } catch (e) {
    showProblem(e);
    return null;
  }
}

// ---- the token -----------------------------------------------------------

function showLock() {
  const unlocked = token() !== "";
  for (const f of document.querySelectorAll(".locked-able")) {
    f.disabled = !unlocked;
  }
  $("lock-state").textContent = unlocked
    ? "controls unlocked (token kept for this browser session)"
    : "read-only: enter the token to control";
  $("lock-state").dataset.unlocked = String(unlocked);
  $("token-clear").hidden = !unlocked;
  $("token-save").hidden = unlocked;
  $("token").hidden = unlocked;
}

$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  setToken($("token").value.trim());
  $("token").value = "";
  showLock();
});

$("token-clear").addEventListener("click", () => {
  setToken("");
  showLock();
  $("token").focus();
});

// ---- robots ----------------------------------------------------------------

async function refreshRobots() {
  try {
    state.robots = await request("GET", "/v1/robots");
  } catch (e) {
    $("robots").replaceChildren(text("li", `robots unavailable: ${e.message}`, "offline"));
    return;
  }
  if (!state.robot || !state.robots.some((r) => r.id === state.robot)) {
    const alive = state.robots.find((r) => r.alive) || state.robots[0];
    if (alive) {
      selectRobot(alive.id);
    }
  }
  const list = $("robots");
  list.replaceChildren();
  for (const r of state.robots) {
    const li = document.createElement("li");
    li.dataset.robot = r.id;
    const b = text("button", r.id);
    b.type = "button";
    b.setAttribute("aria-pressed", String(r.id === state.robot));
    b.addEventListener("click", () => selectRobot(r.id));
    li.append(b);
    li.append(text("span", r.alive ? "alive" : "offline", `tag ${r.alive ? "alive" : "offline"}`));
    li.append(text("span", ` behaviour ${r.active_behaviour ?? "(none known)"}`, "behaviour"));
    list.append(li);
    if (r.id === state.robot) {
      const t = r.telemetry;
      const us = (ns) => (ns / 1000).toFixed(1);
      $("telemetry").textContent = t
        ? `cycle median ${us(t.compute_median_ns)} us, p99 ${us(t.compute_p99_ns)} us at ${t.rate} Hz; `
          + `${t.deadline_misses} deadline misses in ${t.cycles} cycles; goal latency p99 ${us(t.goal_latency_p99_ns)} us; `
          + `${t.inputs_rejected} inputs rejected${t.commanding ? "" : "; not commanding torques"}`
        : "no telemetry yet";
      const p = r.policy_reaction;
      $("reactions").textContent = `${p.count} policy reactions; last ${fmt(p.last_ms)} ms, max ${fmt(p.max_ms)} ms`;
    }
  }
}

async function selectRobot(id) {
  if (state.robot === id) {
    return;
  }
  state.robot = id;
  followLive(id);
  state.primitives = [];
  state.history.clear();
  state.flags.clear();
  $("robot-name").textContent = `of ${id}`;
  try {
    state.library = await request("GET", `/v1/robots/${encodeURIComponent(id)}/behaviours`);
  } catch (e) {
    state.library = [];
    showProblem(e);
  }
  for (const select of [$("behaviour-select"), $("composer-template")]) {
    select.replaceChildren(...state.library.map((b) => {
      const o = text("option", b.name);
      o.value = b.name;
      return o;
    }));
  }
}

// ---- primitives --------------------------------------------------------------

function flagOf(p) {
  const seen = state.flags.get(p.info.name);
  const s = p.state;
  if (s && (!seen || s.stamp >= seen.stamp)) {
    return s.feasible;
  }
  return seen ? seen.feasible : null;
}

// A flag as text and colour: "feasible", "INFEASIBLE", or "no state".
function flagCell(td, feasible) {
  const label = feasible === null ? "no state" : feasible ? "feasible" : "INFEASIBLE";
  const cls = feasible === null ? "unknown" : feasible ? "feasible" : "infeasible";
  if (td.textContent !== label) {
    td.textContent = label;
    td.className = `flag ${cls}`;
    const row = td.parentElement.dataset;
    row.feasible = String(feasible);
    // When it was last shown infeasible (Date.now(), ms), which a flag that
    // has since recovered still tells.
    if (feasible === false) {
      row.infeasibleShownAt = String(Date.now());
    }
  }
}

function sparkline(points, threshold) {
  const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
  svg.setAttribute("viewBox", `0 0 100 20`);
  svg.setAttribute("class", "spark");
  svg.setAttribute("aria-hidden", "true");
  const now = Date.now();
  const y = (m) => 20 - 20 * Math.max(0, Math.min(1, m));
  if (threshold !== null) {
    const t = document.createElementNS(svg.namespaceURI, "line");
    for (const [k, v] of Object.entries({ x1: 0, x2: 100, y1: y(threshold), y2: y(threshold), class: "threshold" })) {
      t.setAttribute(k, v);
    }
    svg.append(t);
  }
  const line = document.createElementNS(svg.namespaceURI, "polyline");
  line.setAttribute("points", points.map(([t, m]) => `${(100 * (1 - (now - t) / HISTORY_MS)).toFixed(1)},${y(m).toFixed(1)}`).join(" "));
  svg.append(line);
  return svg;
}

// The goal in force and where the task is. A field the kind has but the
// listing has no value for is not known yet: the controller has not run
// the behaviour's first cycle, which holds such goals where the robot is.
function goalText(p) {
  const known = p.goal_in_force;
  const parts = [];
  for (const field of ["position", "orientation", "posture"]) {
    if (p.info.goal[field] === undefined || p.info.goal[field] === null) {
      continue;
    }
    const v = known[field];
    if (field === "posture") {
      parts.push(v ? `posture goal of ${v.length} joints` : "posture goal not known yet");
    } else {
      parts.push(v ? `${field} goal ${vec(v)}` : `${field} goal not known yet`);
    }
  }
  // Angular rows read 0 (their error is the state's `error`): only points
  // have a position to show.
  const at = pointOf(p);
  if (at) {
    parts.push(`at ${vec(at.filter((x) => x !== null))}`);
  }
  return parts.join("; ");
}

function renderPrimitives() {
  const body = $("primitives").tBodies[0];
  const rows = new Map([...body.rows].map((r) => [r.dataset.primitive, r]));
  const threshold = state.primitives.length ? state.primitives[0].threshold : null;
  $("threshold").textContent = threshold === null
    ? ""
    : `infeasible below a margin of ${fmt(threshold, 2)} (the line in each sparkline)`;
  const names = new Set();
  state.primitives.forEach((p, i) => {
    const name = p.info.name;
    names.add(name);
    let tr = rows.get(name);
    if (!tr) {
      tr = document.createElement("tr");
      tr.dataset.primitive = name;
      for (let k = 0; k < 7; k++) {
        tr.append(document.createElement("td"));
      }
      tr.cells[1].append(text("span", name, "name"), text("span", "", "goal-text"));
      tr.cells[4].className = "flag";
    }
    if (body.rows[i] !== tr) {
      body.insertBefore(tr, body.rows[i] || null);
    }
    const s = p.state;
    const c = tr.cells;
    c[0].textContent = `${p.info.level} ${p.info.level_name}`;
    c[1].lastChild.textContent = goalText(p);
    c[2].textContent = p.info.kind.type;
    c[3].textContent = s ? fmt(s.activation, 2) : "-";
    flagCell(c[4], flagOf(p));
    c[5].textContent = s ? fmt(s.margin) : "-";
    c[6].replaceChildren(sparkline(state.history.get(name) || [], p.threshold));
  });
  for (const [name, tr] of rows) {
    if (!names.has(name)) {
      tr.remove();
    }
  }
}

function renderGoalChoices() {
  const select = $("goal-primitive");
  const tasks = state.primitives
    .filter((p) => p.info.goal.position && p.state && p.state.position
      && (p.info.category === "task" || p.info.category === "balance"))
    .map((p) => p.info.name);
  const current = [...select.options].map((o) => o.value);
  if (tasks.join() !== current.join()) {
    const chosen = select.value;
    select.replaceChildren(...tasks.map((n) => {
      const o = text("option", n);
      o.value = n;
      return o;
    }));
    select.value = tasks.includes(chosen) ? chosen : tasks.includes("right_hand") ? "right_hand" : tasks[0] || "";
    // Fields being edited stay as they are while the same task is chosen.
    if (select.value !== chosen) {
      fillGoalFields();
    }
  }
}

function selectedPrimitive() {
  return state.primitives.find((p) => p.info.name === $("goal-primitive").value);
}

function fillGoalFields() {
  const p = selectedPrimitive();
  if (!p) {
    return;
  }
  // The goal in force, or where the task is when its goal is held: its
  // rows are the axes it controls, in order (the others read 0).
  const axes = p.info.kind.axes || [true, true, true];
  const rows = [...p.state.position];
  const g = p.goal_in_force.position || axes.map((on) => (on ? rows.shift() ?? 0 : 0));
  ["x", "y", "z"].forEach((a, i) => {
    $(`goal-${a}`).value = g[i].toFixed(3);
  });
  $("gain-stiffness").value = p.info.gains.stiffness ?? "";
  $("gain-damping").value = p.info.gains.damping ?? "";
}

function renderViews() {
  // A dragged goal also goes into the goal fields, which then say what was sent.
  const onDrag = token()
    ? (goal) => {
      ["x", "y", "z"].forEach((a, i) => {
        $(`goal-${a}`).value = goal[i].toFixed(3);
      });
      sendGoal(goal);
    }
    : null;
  const selected = $("goal-primitive").value;
  draw($("view-front"), "front", state.primitives, state.body, selected, onDrag);
  draw($("view-side"), "side", state.primitives, state.body, selected, onDrag);
  const c = clearanceOf(state.primitives);
  const n = state.body ? state.body.obstacles.length : 0;
  const line = $("clearance");
  line.dataset.clearance = c ? c.distance : "";
  line.classList.toggle("infeasible", c !== null && c.distance < c.safety);
  line.textContent = c
    ? `obstacles: ${n}; smallest clearance ${(1000 * c.distance).toFixed(1)} mm, safety distance ${(1000 * c.safety).toFixed(1)} mm${c.distance < c.safety ? " (UNDER)" : ""}`
    : `obstacles: ${n}; no clearance measured`;
}

// Shows a `snapshot` of the live stream: the primitives (with the margin
// history) and the body.
function showSnapshot(list, body) {
  state.primitives = list;
  state.body = body;
  const now = Date.now();
  for (const p of list) {
    if (!p.state) {
      continue;
    }
    const h = state.history.get(p.info.name) || [];
    h.push([now, p.state.margin]);
    while (h.length && now - h[0][0] > HISTORY_MS) {
      h.shift();
    }
    state.history.set(p.info.name, h);
  }
  $("primitives-panel").dataset.status = "live";
  renderPrimitives();
  renderGoalChoices();
  renderViews();
}

// The selected robot's primitives and body, 10 times a second, from the
// Server-Sent Events of `GET /v1/robots/{robot}/live`; the stream of the
// robot selected before is closed.
let live = null;
function followLive(robot) {
  if (live) {
    live.abort();
  }
  live = new AbortController();
  const unavailable = (text) => {
    $("primitives-panel").dataset.status = "unavailable";
    $("threshold").textContent = text;
  };
  follow(`/v1/robots/${encodeURIComponent(robot)}/live`, "view", (type, data) => {
    if (robot !== state.robot) {
      return;
    }
    if (type === "snapshot") {
      showSnapshot(data.primitives, data.body);
    } else if (type === "unavailable") {
      unavailable(`primitives unavailable: ${data.title}: ${data.detail}`);
    }
  }, (text, ok) => {
    if (!ok) {
      unavailable(`primitives unavailable: ${text}`);
    }
  }, live.signal);
}

// ---- controls ---------------------------------------------------------------------

function robotPath(rest) {
  return `/v1/robots/${encodeURIComponent(state.robot)}${rest}`;
}

$("activate").addEventListener("click", () => {
  const name = $("behaviour-select").value;
  act(`behaviour '${name}' activated`, () =>
    request("PUT", robotPath("/behaviour"), JSON.stringify({ name })));
});

function sendGoal(position) {
  const name = $("goal-primitive").value;
  $("goal-send").dataset.sentAt = String(Date.now());
  return act(`goal of '${name}' set to ${vec(position)}`, () =>
    request("PATCH", robotPath(`/primitives/${encodeURIComponent(name)}`),
      JSON.stringify({ goal: { position } })));
}

$("goal-primitive").addEventListener("change", fillGoalFields);

$("goal-send").addEventListener("click", () => {
  sendGoal(["x", "y", "z"].map((a) => Number($(`goal-${a}`).value)));
});

$("gains-send").addEventListener("click", () => {
  const name = $("goal-primitive").value;
  const gains = {};
  for (const g of ["stiffness", "damping"]) {
    const v = $(`gain-${g}`).value;
    if (v !== "") {
      gains[g] = Number(v);
    }
  }
  act(`gains of '${name}' set`, () =>
    request("PATCH", robotPath(`/primitives/${encodeURIComponent(name)}`), JSON.stringify({ gains })));
});

$("composer-load").addEventListener("click", () => {
  const b = state.library.find((x) => x.name === $("composer-template").value);
  if (b) {
    const copy = { ...b, name: `${b.name}_copy`, description: `From '${b.name}'.` };
    $("composer-text").value = JSON.stringify(copy, null, 2);
  }
});

// Posts the editor's text as it is: the API says what is wrong and where.
async function save() {
  return act("behaviour saved to the library", async () => {
    const spec = await request("POST", robotPath("/behaviours"), $("composer-text").value);
    state.library.push(spec);
    for (const select of [$("behaviour-select"), $("composer-template")]) {
      const o = text("option", spec.name);
      o.value = spec.name;
      select.append(o);
    }
    return spec;
  });
}

$("composer-save").addEventListener("click", save);

$("composer-save-activate").addEventListener("click", async () => {
  const spec = await save();
  if (spec) {
    $("behaviour-select").value = spec.name;
    act(`behaviour '${spec.name}' saved and activated`, () =>
      request("PUT", robotPath("/behaviour"), JSON.stringify({ name: spec.name })));
  }
});

// ---- events -------------------------------------------------------------------------

function summary(type, e) {
  switch (type) {
    case "feasibility":
      return `${e.primitive} ${e.feasible ? "feasible" : "INFEASIBLE"} (margin ${fmt(e.margin)})`;
    case "activation":
      return `${e.primitive} ${e.active ? "active" : "inactive"}`;
    case "rejected_input":
      return `${e.key}: ${e.code} at ${e.path || "(body)"}: ${e.reason}${e.count > 1 ? ` (x${e.count})` : ""}`;
    case "policy":
      return `${e.action} for ${e.primitive} (${e.behaviour}): ${e.detail}`;
    case "watchdog":
      return `${e.tripped}${e.primitive ? ` on ${e.primitive}` : ""} after ${fmt(e.silence)} s`;
    case "deadline_miss":
      return `cycle ${e.cycle} overran by ${(e.overrun_ns / 1e3).toFixed(0)} us`;
    case "controller":
      return `controller ${e.status}${e.reason ? `: ${e.reason}` : ""}`;
    case "recording":
      return `recording stopped: ${e.reason}`;
    case "estimation":
      return `base estimate: ${e.reason}`;
    case "sensor":
      return `${e.primitive} holds: sensor ${e.sensor}: ${e.reason}`;
    case "behaviour":
      return `behaviour ${e.behaviour} (${e.source})`;
    default:
      return e.detail || JSON.stringify(e);
  }
}

function onEvent(type, data) {
  const e = data.event || data;
  if (type === "feasibility" && data.robot === state.robot) {
    const seen = state.flags.get(e.primitive);
    if (!seen || e.stamp >= seen.stamp) {
      state.flags.set(e.primitive, { feasible: e.feasible, stamp: e.stamp });
    }
    const tr = document.querySelector(`#primitives tr[data-primitive="${CSS.escape(e.primitive)}"]`);
    if (tr) {
      flagCell(tr.cells[4], e.feasible);
    }
  }
  if ((type === "controller" || type === "behaviour") && data.robot === state.robot) {
    refreshRobots();
  }
  const li = document.createElement("li");
  li.dataset.type = type;
  li.hidden = state.hidden.has(type);
  const when = typeof e.stamp === "number" ? `t=${e.stamp.toFixed(2)}` : new Date().toLocaleTimeString();
  li.append(text("span", when, "when"));
  li.append(text("span", data.robot || "", "robot"));
  li.append(text("span", type, `type ${type}`));
  li.append(text("span", summary(type, e), "what"));
  const list = $("events");
  list.prepend(li);
  while (list.children.length > MAX_EVENTS) {
    list.lastElementChild.remove();
  }
}

function filters() {
  const box = $("event-filters");
  for (const type of EVENT_TYPES) {
    const label = document.createElement("label");
    const input = document.createElement("input");
    input.type = "checkbox";
    input.checked = true;
    input.value = type;
    input.addEventListener("change", () => {
      if (input.checked) {
        state.hidden.delete(type);
      } else {
        state.hidden.add(type);
      }
      for (const li of $("events").children) {
        li.hidden = state.hidden.has(li.dataset.type);
      }
    });
    label.append(input, ` ${type}`);
    box.append(label);
  }
}

function onStatus(message, ok) {
  const s = $("stream");
  s.textContent = message;
  s.dataset.ok = String(ok);
}

// ---- start ---------------------------------------------------------------------------

filters();
showLock();
followEvents(onEvent, onStatus);
refreshRobots();
setInterval(refreshRobots, ROBOTS_MS);
