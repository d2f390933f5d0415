// The robot from the front and from the side. The body comes from
// `GET /v1/robots/{robot}/body`: each link's frame (its origin, a bone to
// its parent, and short x and z axes), the collision capsules, and the
// world's obstacles, drawn red while the obstacle constraint's clearance is
// under its safety distance. The tasks come from
// `GET /v1/robots/{robot}/primitives`: each task's position (a dot) and
// goal in force (a ring), each support's contact point (a square). The
// front view looks at the robot along -x (y to the right, z up), the side
// view along +y (x to the right, z up), both in world metres.

const SVG = "http://www.w3.org/2000/svg";

// While a goal ring is dragged the views are not redrawn under it.
let dragging = false;

// Horizontal and vertical world axes of each view.
const VIEWS = {
  front: { h: 1, v: 2 },
  side: { h: 0, v: 2 },
};

function el(name, attrs) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) {
    e.setAttribute(k, v);
  }
  return e;
}

// The world coordinates a primitive's rows give, `null` where it controls
// no row: a task's rows are the axes it controls, in order; a support's
// are its contact point.
function coords(p, rows) {
  if (!rows) {
    return null;
  }
  if (p.info.category === "support") {
    return rows.length >= 3 ? rows.slice(0, 3) : null;
  }
  const kind = p.info.kind;
  if (kind.type !== "position" && kind.type !== "pose" && kind.type !== "center_of_mass") {
    return null;
  }
  const axes = kind.axes ? kind.axes.slice(0, 3) : [true, true, true];
  const left = [...rows];
  const c = axes.map((on) => (on ? left.shift() ?? null : null));
  return c.some((x) => x !== null) ? c : null;
}

export function pointOf(p) {
  return coords(p, p.state && p.state.position);
}

function goalOf(p) {
  const g = p.goal_in_force.position;
  if (!g) {
    return null;
  }
  const at = pointOf(p);
  return at ? g.map((x, i) => (at[i] === null ? null : x)) : g;
}

// The obstacle constraint's clearance: `{ distance, safety }` (m) of the
// first `obstacles` primitive that measured one, or null.
export function clearanceOf(primitives) {
  const c = primitives.find((p) => p.info.kind.type === "obstacles" && p.state
    && p.state.distance !== undefined && p.state.distance !== null);
  return c ? { distance: c.state.distance, safety: c.info.gains.safety_distance ?? 0 } : null;
}

// The rotation matrix of a unit quaternion [x, y, z, w] applied to `p`.
function rotate(q, p) {
  const [x, y, z, w] = q;
  const t = [2 * (y * p[2] - z * p[1]), 2 * (z * p[0] - x * p[2]), 2 * (x * p[1] - y * p[0])];
  return [
    p[0] + w * t[0] + (y * t[2] - z * t[1]),
    p[1] + w * t[1] + (z * t[0] - x * t[2]),
    p[2] + w * t[2] + (x * t[1] - y * t[0]),
  ];
}

// The convex hull of 2-D points (monotone chain), counter-clockwise.
function hull(points) {
  const p = [...points].sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const half = (list) => {
    const out = [];
    for (const q of list) {
      while (out.length >= 2 && cross(out[out.length - 2], out[out.length - 1], q) <= 0) {
        out.pop();
      }
      out.push(q);
    }
    out.pop();
    return out;
  };
  return [...half(p), ...half([...p].reverse())];
}

function drawObstacle(svg, o, P, cls) {
  if (o.type === "sphere") {
    const c = P(o.center);
    svg.append(el("circle", { cx: c[0], cy: c[1], r: o.radius, class: cls }));
  } else if (o.type === "capsule") {
    const [a, b] = [P(o.a), P(o.b)];
    svg.append(el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], "stroke-width": 2 * o.radius, class: `${cls} thick` }));
  } else if (o.type === "box") {
    const corners = [];
    for (let k = 0; k < 8; k++) {
      const local = o.half_extents.map((e, i) => ((k >> i) & 1 ? e : -e));
      const r = rotate(o.orientation, local);
      corners.push(P(r.map((x, i) => x + o.center[i])));
    }
    const points = hull(corners).map((p) => p.join(",")).join(" ");
    svg.append(el("polygon", { points, class: cls }));
  }
}

// The body under the tasks: obstacles, capsules, then each link's bone to
// its parent, origin and x (red) and z (blue) axes; `P(world)` is the
// view's [x, y].
function drawBody(svg, body, P, near) {
  for (const o of body.obstacles) {
    drawObstacle(svg, o, P, near ? "obstacle near" : "obstacle");
  }
  for (const c of body.capsules) {
    const [a, b] = [P(c.a), P(c.b)];
    svg.append(el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], "stroke-width": 2 * c.radius, class: "capsule" }));
  }
  const origin = new Map(body.links.map((l) => [l.name, l.position]));
  for (const l of body.links) {
    const at = P(l.position);
    if (l.parent && origin.has(l.parent)) {
      const up = P(origin.get(l.parent));
      svg.append(el("line", { x1: up[0], y1: up[1], x2: at[0], y2: at[1], class: "bone" }));
    }
    for (const [axis, cls] of [[[0.04, 0, 0], "axis-x"], [[0, 0, 0.04], "axis-z"]]) {
      const tip = P(rotate(l.orientation, axis).map((x, i) => x + l.position[i]));
      svg.append(el("line", { x1: at[0], y1: at[1], x2: tip[0], y2: tip[1], class: cls }));
    }
    svg.append(el("circle", { cx: at[0], cy: at[1], r: 0.006, class: "link" }));
  }
}

// Draws `primitives` and `body` (null while unknown) in `svg` as view
// `name`; `selected` is the task whose goal ring can be dragged,
// `onDrag(world)` gets its new goal on release. A task that controls one
// of the view's two axes only (the hip's height, the centre of mass's x
// and y) is a line across the view.
export function draw(svg, name, primitives, body, selected, onDrag) {
  if (dragging) {
    return;
  }
  const { h, v } = VIEWS[name];
  const full = primitives.map(pointOf).filter((p) => p && p[h] !== null && p[v] !== null);
  const cx = full.length ? full.reduce((a, p) => a + p[h], 0) / full.length : 0;
  // World (h, v) to SVG: the view is 2 m wide, centred on the robot, z up.
  const X = (p) => p[h] - cx;
  const Y = (p) => -p[v];
  svg.setAttribute("viewBox", "-1 -1.9 2 2");
  svg.replaceChildren();
  svg.append(el("line", { x1: -1, y1: 0, x2: 1, y2: 0, class: "ground" }));
  if (body) {
    const c = clearanceOf(primitives);
    drawBody(svg, body, (p) => [X(p), Y(p)], c !== null && c.distance < c.safety);
  }
  const mark = (at, cls, label) => {
    const hx = at[h] !== null;
    const vx = at[v] !== null;
    if (hx && vx) {
      svg.append(el("circle", { cx: X(at), cy: Y(at), r: 0.02, class: cls }));
    } else if (vx) {
      svg.append(el("line", { x1: -1, x2: 1, y1: Y(at), y2: Y(at), class: `${cls} across` }));
    } else if (hx) {
      svg.append(el("line", { x1: X(at), x2: X(at), y1: -1.9, y2: 0.1, class: `${cls} across` }));
    } else {
      return;
    }
    if (label) {
      const t = el("text", { x: hx ? X(at) + 0.03 : -0.98, y: vx ? Y(at) - 0.02 : -1.8, class: "label" });
      t.textContent = label;
      svg.append(t);
    }
  };
  for (const p of primitives) {
    const at = pointOf(p);
    const goal = goalOf(p);
    const cat = p.info.category;
    const label = p.info.name;
    if (at && cat === "support") {
      svg.append(el("rect", { x: X(at) - 0.03, y: Y(at) - 0.03, width: 0.06, height: 0.06, class: "support" }));
      continue;
    }
    if (!at || (cat !== "task" && cat !== "balance")) {
      continue;
    }
    const full = at[h] !== null && at[v] !== null;
    if (goal && full) {
      svg.append(el("line", { x1: X(at), y1: Y(at), x2: X(goal), y2: Y(goal), class: "error-line" }));
    }
    mark(at, `position ${p.state.feasible ? "feasible" : "infeasible"}`, label);
    if (goal && full) {
      const ring = el("circle", { cx: X(goal), cy: Y(goal), r: 0.035, class: "goal" });
      if (label === selected && onDrag) {
        ring.classList.add("draggable");
        draggable(svg, ring, p.goal_in_force.position, h, v, cx, onDrag);
      }
      svg.append(ring);
    } else if (goal) {
      mark(goal, "goal", null);
    } else if (full && label === selected && onDrag) {
      // No goal known yet (before the controller's first cycle): the task
      // is about there.
      const ring = el("circle", { cx: X(at), cy: Y(at), r: 0.035, class: "goal held draggable" });
      draggable(svg, ring, at, h, v, cx, onDrag);
      svg.append(ring);
    }
  }
}

function draggable(svg, ring, goal, h, v, cx, onDrag) {
  ring.addEventListener("pointerdown", (down) => {
    down.preventDefault();
    dragging = true;
    ring.setPointerCapture(down.pointerId);
    const toWorld = (e) => {
      const m = svg.getScreenCTM().inverse();
      const p = new DOMPoint(e.clientX, e.clientY).matrixTransform(m);
      // An axis the task does not control takes 0: it is not used.
      const w = goal.map((x) => x ?? 0);
      w[h] = p.x + cx;
      w[v] = -p.y;
      return w;
    };
    const move = (e) => {
      const p = new DOMPoint(e.clientX, e.clientY).matrixTransform(svg.getScreenCTM().inverse());
      ring.setAttribute("cx", p.x);
      ring.setAttribute("cy", p.y);
    };
    const up = (e) => {
      dragging = false;
      ring.removeEventListener("pointermove", move);
      ring.removeEventListener("pointerup", up);
      onDrag(toWorld(e));
    };
    ring.addEventListener("pointermove", move);
    ring.addEventListener("pointerup", up);
  });
}
