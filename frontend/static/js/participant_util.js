// Small helpers shared by the participant page's modules: turning the server's plain text into
// paragraphs, and describing states and moves in words (captions and what a screen reader reads
// for a picture or a clip). Where a move ends is the server's (a query's ``outcomes``, a
// rollout's cells), never worked out here.

import { el } from "./dom.js";

// The page's words in the study's language: the page data's ``messages`` (one catalogue on the
// server; ``{name}`` in a message is filled from ``vars``). Set once, before anything is drawn.
let MESSAGES = {};
export function setMessages(messages) {
  MESSAGES = messages || {};
}

export function t(key, vars = {}) {
  const text = key in MESSAGES ? MESSAGES[key] : key;
  return text.replace(/\{(\w+)\}/g, (whole, name) => (name in vars ? String(vars[name]) : whole));
}

// Where the pre-rendered pictures show each side of the board (the page data's
// ``board_sides``: side -> corner of the picture); empty where up is up in the picture.
let SIDES = {};
export function setBoardSides(sides) {
  SIDES = sides || {};
}

const CORNER_ARROWS = { "top-left": "\u2196", "top-right": "\u2197", "bottom-left": "\u2199",
  "bottom-right": "\u2198" };

// The names of the board's sides at the corners of a 3-D picture, in the study's language: a
// row above the picture and a row below it, a word at each end pointing to its corner. The
// clips print no words (the arm would cover some); the picture's text alternative says each
// move's direction in words, so screen readers skip these. [] where up is up.
export function boardSides() {
  const at = {};
  for (const [side, corner] of Object.entries(SIDES)) at[corner] = side;
  if (!Object.keys(at).length) return [];
  const word = (corner) => {
    const side = at[corner];
    if (!side) return el("span");
    const [arrow, text] = [CORNER_ARROWS[corner], t(`side_${side}`)];
    return el("span", { class: `board-side side-${side}`, "data-side": side },
      corner.endsWith("left") ? `${arrow} ${text}` : `${text} ${arrow}`);
  };
  return ["top", "bottom"].map((row) => el("div", { class: `board-sides board-sides-${row}`,
    "aria-hidden": "true" }, word(`${row}-left`), word(`${row}-right`)));
}

// A pre-rendered picture with the names of the board's sides above and below it, as wide as
// the picture is drawn (an image is never drawn wider than it is).
export function withSides(picture) {
  const [top, bottom] = boardSides();
  if (!top) return [picture];
  if (picture.tagName === "IMG") {
    const fit = () => {
      for (const row of [top, bottom]) row.style.maxWidth = `${picture.naturalWidth}px`;
    };
    if (picture.complete && picture.naturalWidth) fit();
    else picture.addEventListener("load", fit);
  }
  return [top, picture, bottom];
}

// A number or a fraction as the study's language writes it.
export function formatNumber(value, options = {}) {
  return new Intl.NumberFormat(document.documentElement.lang || "en", options).format(value);
}

export function slot(root, name) {
  return root.querySelector(`[data-slot="${name}"]`);
}

// Plain text (blank lines between paragraphs, "- " items) as nodes; never parsed as HTML.
export function prose(text) {
  const nodes = [];
  for (const block of String(text || "").split(/\n\s*\n/)) {
    const lines = block.split("\n").map((l) => l.trim()).filter(Boolean);
    if (!lines.length) continue;
    if (lines.every((l) => l.startsWith("- "))) {
      nodes.push(el("ul", {}, lines.map((l) => el("li", { text: l.slice(2) }))));
    } else {
      nodes.push(el("p", { text: lines.join(" ") }));
    }
  }
  return nodes;
}

export const ARROWS = { up: "\u2191", down: "\u2193", left: "\u2190", right: "\u2192" };

// Keyboard shortcut of each action name (arrows for moves), shown on its button.
export const ACTION_KEYS = { up: "ArrowUp", down: "ArrowDown", left: "ArrowLeft",
  right: "ArrowRight", pick: "p", place: "d", wrap: "w" };

export function keyLabel(key) {
  const names = { ArrowUp: "\u2191", ArrowDown: "\u2193", ArrowLeft: "\u2190",
    ArrowRight: "\u2192", Enter: "Enter", Escape: "Esc" };
  return names[key] || key.toUpperCase();
}

export function actionLabel(scene, name) {
  const action = scene.actions[name];
  return action ? action.label : name;
}

export function actionText(scene, name) {
  const arrow = ARROWS[name];
  return arrow ? `${actionLabel(scene, name)} ${arrow}` : actionLabel(scene, name);
}

// -- describing what a picture shows ----------------------------------------------------------

export function cellAt(scene, x, y) {
  return scene.cells.find((c) => c.cell[0] === x && c.cell[1] === y) || null;
}

function where(x, y) {
  return t("where", { x: formatNumber(x + 1), y: formatNumber(y + 1) });
}

function contents(scene, x, y) {
  const cell = cellAt(scene, x, y);
  if (!cell || cell.kind === "wall") return null;
  return cell.fragile && scene.domain === "delivery" ? t("fragile_label", { label: cell.label }) :
    cell.label;
}

function objectLabel(scene, name) {
  const object = scene.objects.find((o) => o.name === name);
  return object ? object.label : name;
}

// What the robot holds in a state: the step API's ``carrying`` (delivery, push).
export function carriedBy(state) {
  if (state.carrying !== undefined) return state.carrying;
  return state.box ? "box" : null;
}

export function describeState(scene, state) {
  const [x, y] = state.cell;
  const robot = t(scene.domain === "delivery" ? "arm" : "robot");
  const here = contents(scene, x, y);
  const carrying = carriedBy(state);
  const key = `at${here ? "_on" : ""}${carrying ? "_holding" : ""}`;
  return t(key, { robot, where: where(x, y), here,
    object: carrying ? objectLabel(scene, carrying) : "" });
}

// Whether ``action`` moves the robot to a neighbouring cell (else it acts where it is).
export function isMove(scene, action) {
  const move = scene.actions[action];
  return Boolean(move) && move.dx !== undefined;
}

function sameCell(a, b) {
  return a[0] === b[0] && a[1] === b[1];
}

// ``to``: the cell the move ends in (the query's ``outcomes[action].cell``).
export function describeMove(scene, state, action, to) {
  const robot = t(scene.domain === "delivery" ? "arm" : "robot");
  const carrying = carriedBy(state);
  if (isMove(scene, action) && to) {
    const direction = actionLabel(scene, action).toLowerCase();
    if (sameCell(to, state.cell)) {
      return t("edge", { robot, direction });
    }
    const what = contents(scene, to[0], to[1]);
    const key = `moves${carrying ? "_carrying" : ""}${what ? "_into" : "_empty"}`;
    return t(key, { robot, direction, where: where(...to), what,
      object: carrying ? objectLabel(scene, carrying) : "" });
  }
  if (action === "pick") return t("picks", { robot });
  if (action === "place" && carrying) {
    return t("puts_down", { robot, object: objectLabel(scene, carrying) });
  }
  return t("does", { robot, action: actionLabel(scene, action).toLowerCase() });
}
