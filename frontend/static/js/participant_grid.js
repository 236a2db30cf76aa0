// The picture of the grid: an SVG of the layout (from the page's scene data) with the arm or
// robot in a state's cell, drawn with the grid renderer (grid.js). It shows a move as a white
// dotted arrow with the arm moving along it (the stand-in for a clip when none was
// pre-rendered), the direction arrows of Correction and DAM, and a whole rollout step by step.
// Where a move ends is the server's: a query's ``outcomes``, a rollout's next cell.

import { svg } from "./dom.js";
import { Grid } from "./grid.js";
import { carriedBy, cellAt, isMove, t } from "./participant_util.js";

const C = 48; // size of a cell in SVG units
const PAD = 8; // room for the arrows of a robot at the edge
const MOVE_MS = 2600; // one loop of a move: still, motion, still (like the GIF clips)
const reducedMotion = () => window.matchMedia("(prefers-reduced-motion: reduce)").matches;

let uid = 0;

function vase(cx, cy) {
  return svg("path", { class: "icon-vase", d: `M${cx - 6} ${cy - 15} h12 l-2 5 c9 4 9 18 0 ` +
    `22 h-8 c-9 -4 -9 -18 0 -22 z` });
}

function icon(kind, cx, cy) {
  switch (kind) {
    case "glass_vase":
    case "vase":
    case "vase_carpet":
      return vase(cx, cy);
    case "bowl":
      return svg("path", { class: "icon-bowl", d: `M${cx - 15} ${cy - 4} h30 a15 13 0 0 1 ` +
        `-30 0 z` });
    case "cardboard_box":
      return svg("g", {}, svg("rect", { class: "icon-carton", x: cx - 14, y: cy - 12, width: 28,
        height: 24, rx: 2 }), svg("path", { class: "icon-tape", d: `M${cx} ${cy - 12} v24` }));
    case "block":
      return svg("rect", { class: "icon-block", x: cx - 13, y: cy - 13, width: 26, height: 26 });
    case "bin": // wider than the arm, so it shows around it
      return svg("rect", { class: "icon-bin", x: cx - 21, y: cy - 21, width: 42, height: 42,
        rx: 12 });
    case "puddle":
      return svg("ellipse", { class: "icon-puddle", cx, cy, rx: 16, ry: 9 });
    case "goal":
      return svg("text", { class: "icon-goal", x: cx, y: cy + 5, "text-anchor": "middle" },
        t("goal_mark"));
    default:
      return null;
  }
}

function objectIcon(name, cx, cy, scale = 1) {
  if (name === "toy") {
    return svg("g", { class: "object-toy" },
      svg("circle", { cx: cx - 6 * scale, cy: cy - 7 * scale, r: 4 * scale }),
      svg("circle", { cx: cx + 6 * scale, cy: cy - 7 * scale, r: 4 * scale }),
      svg("circle", { cx, cy, r: 9 * scale }));
  }
  const h = 9 * scale;
  return svg("rect", { class: "object-box", x: cx - h, y: cy - h, width: 2 * h, height: 2 * h,
    rx: 2 });
}

function armIcon(domain) {
  if (domain !== "delivery") {
    return svg("g", { class: "robot" }, svg("circle", { cx: 0, cy: 0, r: 15 }));
  }
  return svg("g", { class: "arm" },
    svg("circle", { class: "arm-ring", cx: 0, cy: 0, r: 17 }),
    svg("rect", { class: "arm-finger", x: -20, y: -5, width: 5, height: 10, rx: 1 }),
    svg("rect", { class: "arm-finger", x: 15, y: -5, width: 5, height: 10, rx: 1 }));
}

// Where each object is in ``view``: carried, in its bin, or where it started.
function objectCells(scene, view) {
  return scene.objects.map((object) => {
    if (view.carrying === object.name) return { object, cell: null };
    if (view.delivered && view.delivered[object.name]) {
      return { object, cell: object.bin, delivered: true };
    }
    return { object, cell: object.cell };
  });
}

// The step API's state (or a rollout's position) as what the picture needs.
export function viewOf(state) {
  return { cell: state.cell, carrying: carriedBy(state),
    delivered: { toy: Boolean(state.delivered_toy), box: Boolean(state.delivered_box) } };
}

export class GridPicture {
  // ``choices``: move names to draw as direction arrows (Correction, DAM).
  constructor(scene, { label = t("table_label"), choices = [] } = {}) {
    this.scene = scene;
    this.grid = new Grid(scene.width, scene.height, { size: C, pad: PAD });
    this.outcomes = {};
    this.id = `grid${++uid}`;
    this.titleEl = svg("title", { id: `${this.id}-title` });
    this.titleEl.textContent = label;
    this.descEl = svg("desc", { id: `${this.id}-desc` });
    this.svg = svg("svg", { class: `grid-picture domain-${scene.domain}`,
      viewBox: this.grid.viewBox, role: "img",
      "aria-labelledby": `${this.id}-title ${this.id}-desc`, focusable: "false" },
    this.titleEl, this.descEl, this._defs());
    this.svg.append(this._board());
    this.objectsLayer = svg("g", { class: "objects" });
    this.choiceLayer = svg("g", { class: "choices-layer" });
    this.moveLayer = svg("g", { class: "move-layer" });
    this.armLayer = svg("g", { class: "arm-layer" });
    this.svg.append(this.objectsLayer, this.choiceLayer, this.armLayer, this.moveLayer);
    this.choices = choices;
    this.animations = [];
    this.element = this.svg;
  }

  describe(text) {
    this.descEl.textContent = text;
  }

  _defs() {
    return svg("defs", {},
      svg("marker", { id: `${this.id}-head`, viewBox: "0 0 10 10", refX: 6, refY: 5,
        markerWidth: 4.5, markerHeight: 4.5, orient: "auto-start-reverse" },
      svg("path", { class: "move-head", d: "M0 0 L10 5 L0 10 z" })),
      svg("pattern", { id: `${this.id}-stripes`, width: 12, height: 12,
        patternUnits: "userSpaceOnUse", patternTransform: "rotate(45)" },
      svg("rect", { width: 6, height: 12, class: "hazard-stripe" })));
  }

  _board() {
    const { scene, grid } = this;
    const board = svg("g", { class: "board" });
    board.append(grid.background({ class: "table", rx: 4 }));
    for (const cell of scene.cells) {
      const [cx, cy] = grid.centre(cell.cell);
      const g = svg("g", { class: `cell kind-${cell.kind}${cell.fragile ? " fragile" : ""}` });
      const title = svg("title");
      title.textContent = cell.fragile && scene.domain === "delivery" ?
        t("fragile_label", { label: cell.label }) : cell.label;
      g.append(title, grid.cellRect(cell.cell, { class: "cell-bg" }));
      if (cell.kind === "hazard") {
        g.append(grid.cellRect(cell.cell, { fill: `url(#${this.id}-stripes)`,
          class: "hazard-fill" }));
      }
      const drawn = icon(cell.kind, cx, cy);
      if (drawn) g.append(drawn);
      if (cell.label.startsWith("wicker")) g.classList.add("wicker");
      if (cell.fragile && scene.domain === "delivery") {
        g.append(grid.cellRect(cell.cell, { class: "fragile-mark", rx: 3 }, 3));
      }
      board.append(g);
    }
    board.append(...grid.lines());
    return board;
  }

  // Draw the robot and the objects as in ``view`` ({cell, carrying, delivered}); ``outcomes``
  // (a query's: per action, where it ends) places the direction arrows' target cells.
  setView(view, outcomes = {}) {
    this.stop();
    this.view = view;
    this.outcomes = outcomes;
    this.objectsLayer.replaceChildren();
    for (const { object, cell, delivered } of objectCells(this.scene, view)) {
      if (!cell) continue;
      const [cx, cy] = this.grid.centre(cell);
      this.objectsLayer.append(objectIcon(object.name, cx + (delivered ? 10 : 0),
        cy + (delivered ? 10 : 0), delivered ? 0.6 : 1));
    }
    this.moveLayer.replaceChildren();
    if (!view.cell) { // a picture of the layout alone (the legend)
      this.armLayer.replaceChildren();
      this.armBody = null;
      return;
    }
    const [ax, ay] = this.grid.centre(view.cell);
    this.arm = svg("g", { class: "arm-position", transform: `translate(${ax} ${ay})` });
    this.armBody = svg("g", { class: "arm-body" }, armIcon(this.scene.domain));
    if (view.carrying) this.armBody.append(objectIcon(view.carrying, 0, 0, 0.75));
    this.arm.append(this.armBody);
    this.armLayer.replaceChildren(this.arm);
    this._drawChoices();
  }

  _drawChoices() {
    this.choiceLayer.replaceChildren();
    this.choiceEls = {};
    const [ax, ay] = this.grid.centre(this.view.cell);
    for (const action of this.choices) {
      const target = this.outcomes[action] ? this.outcomes[action].cell : null;
      if (!isMove(this.scene, action) || !target) continue;
      const move = this.scene.actions[action];
      const g = svg("g", { class: "choice", "data-action": action });
      if (target[0] !== this.view.cell[0] || target[1] !== this.view.cell[1]) {
        g.append(this.grid.cellRect(target, { class: "choice-target", rx: 4 }, 2));
      }
      // An arrow head just outside the robot, pointing to the neighbouring cell.
      const angle = Math.atan2(move.dy, move.dx) * 180 / Math.PI;
      g.append(svg("path", { class: "choice-arrow", d: "M20 -7 L31 0 L20 7 z",
        transform: `translate(${ax} ${ay}) rotate(${angle})` }));
      this.choiceEls[action] = g;
      this.choiceLayer.append(g);
    }
  }

  highlight(action) {
    for (const [name, g] of Object.entries(this.choiceEls || {})) {
      g.classList.toggle("is-highlighted", name === action);
    }
  }

  // Show ``action`` from the current view, ending in the cell ``to`` (the server's outcome): a
  // white dotted arrow and the arm moving along it, looping like a clip.
  showMove(action, to) {
    this.moveAction = action;
    this.moveLayer.replaceChildren();
    const view = this.view;
    const target = isMove(this.scene, action) ? to : null;
    const [ax, ay] = this.grid.centre(view.cell);
    if (target) {
      const [tx, ty] = this.grid.centre(target);
      const stays = tx === ax && ty === ay;
      const move = this.scene.actions[action];
      const [ex, ey] = stays ? [ax + move.dx * C * 0.45, ay + move.dy * C * 0.45] : [tx, ty];
      // From the edge of the arm to just before the centre of the cell it moves to.
      const len = Math.hypot(ex - ax, ey - ay) || 1;
      const [ux, uy] = [(ex - ax) / len, (ey - ay) / len];
      const [from, shorten] = stays ? [8, 0] : [16, 10];
      const line = { x1: ax + ux * from, y1: ay + uy * from, x2: ex - ux * shorten,
        y2: ey - uy * shorten };
      this.moveLayer.append(svg("line", { class: "move-shadow", ...line }),
        svg("line", { class: "move-line", ...line, "marker-end": `url(#${this.id}-head)` }));
      if (!stays) {
        this.moveLayer.append(svg("circle", { class: "ghost", cx: tx, cy: ty, r: 17 }));
      }
      const cell = stays ? null : cellAt(this.scene, ...target);
      const hits = cell && !["bin", "goal", "wall"].includes(cell.kind) && view.carrying;
      this.burst = hits ? svg("path", { class: "contact", d: starPath(tx, ty) }) : null;
      if (this.burst) this.moveLayer.append(this.burst);
      this.motion = stays ? { bump: [ex - ax, ey - ay] } : { to: [tx - ax, ty - ay] };
    } else {
      this.burst = null;
      this.motion = { hand: action };
      this.moveLayer.append(svg("circle", { class: "ghost hand-ring", cx: ax, cy: ay, r: 21 }));
    }
    this.replay();
  }

  stop() {
    for (const animation of this.animations) animation.cancel();
    this.animations = [];
  }

  replay() {
    this.stop();
    if (!this.motion || !this.armBody) return;
    if (reducedMotion() || !this.armBody.animate) {
      if (this.burst) this.burst.style.opacity = "1";
      return;
    }
    const timing = { duration: MOVE_MS, iterations: Infinity, easing: "linear" };
    const at = (x, y) => `translate(${x}px, ${y}px)`;
    if (this.motion.to || this.motion.bump) {
      const [dx, dy] = this.motion.to || this.motion.bump;
      const frames = this.motion.to ?
        [{ transform: at(0, 0), offset: 0 }, { transform: at(0, 0), offset: 0.2 },
          { transform: at(dx, dy), offset: 0.65, easing: "ease-out" },
          { transform: at(dx, dy), offset: 1 }] :
        [{ transform: at(0, 0), offset: 0 }, { transform: at(0, 0), offset: 0.2 },
          { transform: at(dx, dy), offset: 0.45 }, { transform: at(0, 0), offset: 0.7 },
          { transform: at(0, 0), offset: 1 }];
      this.animations.push(this.armBody.animate(frames, timing));
      if (this.burst) {
        this.animations.push(this.burst.animate([{ opacity: 0, offset: 0 },
          { opacity: 0, offset: 0.6 }, { opacity: 1, offset: 0.68 }, { opacity: 1, offset: 1 }],
        timing));
      }
    } else {
      this.animations.push(this.armBody.animate([{ transform: "scale(1)", offset: 0 },
        { transform: "scale(1)", offset: 0.3 }, { transform: "scale(0.75)", offset: 0.5 },
        { transform: "scale(1)", offset: 0.7 }, { transform: "scale(1)", offset: 1 }], timing));
    }
  }
}

function starPath(cx, cy) {
  const points = [];
  for (let i = 0; i < 16; i++) {
    const r = i % 2 ? 9 : 22;
    const a = (Math.PI * i) / 8;
    points.push(`${(cx + r * Math.cos(a)).toFixed(1)} ${(cy + r * Math.sin(a)).toFixed(1)}`);
  }
  return `M${points.join(" L")} z`;
}

// The views a rollout passes through: where the robot is and what it carries at each step
// (pick and place change what it holds; the cells come from the step API).
export function rolloutViews(scene, rollout) {
  let carrying = null;
  const delivered = {};
  const views = [];
  rollout.cells.forEach((cell, i) => {
    views.push({ cell, carrying, delivered: { ...delivered } });
    const action = rollout.actions[i];
    if (action === "pick") {
      const object = scene.objects.find((o) => !delivered[o.name] &&
        o.cell[0] === cell[0] && o.cell[1] === cell[1]);
      carrying = object ? object.name : carrying;
    } else if (action === "place" && carrying) {
      delivered[carrying] = true;
      carrying = null;
    }
  });
  return views;
}
