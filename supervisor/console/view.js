// The robot from the front and from the side, drawn from what
// `GET /v1/robots/{robot}/primitives` says: each task's position (a dot)
// and goal in force (a ring; none while the goal is held where the robot
// was at activation), each support's contact point (a square). The front
// view looks at the robot along -x (y to the right, z up), the side view
// along +y (x to the right, z up), both in world metres.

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

// Draws `primitives` in `svg` as view `name`; `selected` is the task whose
// goal ring can be dragged, `onDrag(world)` gets its new goal on release.
// A task that controls one of the view's two axes only (the hip's height,
// the centre of mass's x and y) is a line across the view.
export function draw(svg, name, primitives, selected, onDrag) {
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
      // A goal held since activation is not known; the hand is about there.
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
