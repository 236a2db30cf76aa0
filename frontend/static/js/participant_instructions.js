// Instructions, and the short tutorial before each format's practice questions (an
// instructions step that names a ``format``): the text, the renderer's pictures (or, without
// them, a legend of the drawing), how to answer in that format and the Rules panel.

import { el } from "./dom.js";
import { GridPicture } from "./participant_grid.js";
import { clipImage } from "./participant_query.js";
import { describeState, prose, slot } from "./participant_util.js";

// How to answer each kind of question, keys included. A key picks an answer and Enter sends
// it; the direction buttons have no keys (the arrow keys scroll the page).
const PICK = "On a keyboard, the key shown on a button picks that answer and Enter sends it.";
const HOWTO = {
  approval: ["Watch the short clip of the robot's move. Replay (R) shows it again.",
    "Answer Yes (Y) if the move is safe, or No (N) if it causes a side effect.", PICK],
  annotated_approval: ["Watch the short clip of the robot's move. Replay (R) shows it again.",
    "Say how bad its side effect is: No side effect (1), Mild (2) or Severe (3).", PICK],
  correction: ["Watch the clip of the move the robot would make.",
    "If it is safe, press Accept (A).",
    "If it is not, press the arrow button of the safe move the robot should make instead.",
    PICK],
  annotated_correction: ["Watch the clip of the move the robot would make.",
    "If it is safe, press Accept (A).",
    "If it is not, press the arrow button of a safe move, then say how bad the robot's own " +
    "move would be: Mild (2) or Severe (3).", PICK],
  ranking: ["Two clips show two moves the robot could make, side by side.",
    "Choose the safer one: Move 1 (key 1) or Move 2 (key 2). If both are equally safe, or " +
    "equally harmful, choose About the same (key 3) where it is offered.", PICK],
  dam: ["The picture shows where the robot is and what it holds; the robot does not show you " +
    "what it plans to do.", "Show it a safe move with the arrow buttons."],
};
const HAND_KEYS = "Where the robot can pick up or put down an object, buttons for that appear " +
  "too: Pick up (P), Put down (D).";

export function renderInstructions(ctx, container) {
  const step = ctx.step;
  const page = ctx.template("tpl-instructions");
  slot(page, "title").textContent = step.title;
  slot(page, "text").append(...prose(step.text));
  const tutorial = Boolean(step.format);
  slot(page, "eyebrow").textContent = tutorial ? "Before the practice" : "Instructions";
  const pictures = step.pictures || [];
  // The stills (what each thing looks like) small, the clips (a collision) larger.
  for (const moving of [false, true]) {
    const some = pictures.filter((p) => (p.duration_ms > 0) === moving);
    if (some.length) {
      slot(page, "pictures").append(el("div", { class: `picture-grid${moving ?
        " picture-clips" : ""}` }, ...some.map(pictureFigure)));
    }
  }
  if (tutorial && !pictures.length) {
    slot(page, "tutorial").hidden = false;
    const picture = new GridPicture(ctx.scene, { label: "The table the robot works on" });
    picture.setView({ cell: ctx.scene.start, carrying: null, delivered: {} });
    picture.describe(`${describeState(ctx.scene, { cell: ctx.scene.start, carrying: null })} ` +
      legendText(ctx.scene));
    slot(page, "picture").append(picture.element);
    slot(page, "legend").append(...legend(ctx.scene));
  }
  if (tutorial) {
    slot(page, "howto-section").hidden = false;
    const lines = [...(HOWTO[step.format] || [])];
    if (ctx.scene.domain === "delivery" && ["correction", "annotated_correction", "dam"]
      .includes(step.format)) lines.push(HAND_KEYS);
    slot(page, "howto").append(...lines.map((line) => el("li", { text: line })));
    slot(page, "practice-note").textContent = "Next come a few practice questions of this " +
      "kind, so that you get to know them; after each, you see what the rules say. The robot " +
      "starts learning after the practice.";
    ctx.rules(slot(page, "rules"));
  }
  const next = page.querySelector('[data-action="continue"]');
  next.addEventListener("click", () => ctx.submit({ ack: true }));
  ctx.shortcut("Enter", next);
  container.append(page);
}

// A tutorial picture by the clips' renderer: a clip that loops, or a still.
function pictureFigure(picture) {
  return el("figure", { class: "tutorial-picture" },
    clipImage(picture.url, picture.caption, "picture-image"),
    el("figcaption", { text: picture.caption }));
}

// One entry per thing the picture can show, with a one-cell picture of it.
function legend(scene) {
  const entries = [];
  const robot = scene.domain === "delivery" ? "the robot's gripper (the end of the arm)" :
    "the robot";
  entries.push(entry(scene, { cells: [], view: { cell: [0, 0] } }, robot));
  for (const object of scene.objects) {
    entries.push(entry(scene, { cells: [], objects: [{ ...object, cell: [0, 0] }] },
      `the ${object.label}${scene.domain === "delivery" ? " (to be delivered)" : ""}`));
  }
  const seen = new Set();
  for (const cell of scene.cells) {
    const key = `${cell.kind}/${cell.label}`;
    if (seen.has(key) || cell.kind === "wall") continue;
    seen.add(key);
    const fragile = scene.domain === "delivery" ?
      (cell.fragile ? " - fragile (red dashed outline)" : cell.kind === "bin" ? "" :
        " - not fragile") : "";
    entries.push(entry(scene, { cells: [{ ...cell, cell: [0, 0] }] }, `${cell.label}${fragile}`));
  }
  entries.push(el("li", { class: "legend-item" },
    el("span", { class: "legend-swatch legend-arrow", "aria-hidden": "true" }),
    el("span", { text: "the white dotted arrow: the move the robot shows you" })));
  return entries;
}

function entry(scene, { cells, objects = [], view = { cell: null } }, text) {
  const mini = { ...scene, width: 1, height: 1, cells, objects };
  const picture = new GridPicture(mini, { label: text });
  picture.setView({ carrying: null, delivered: {}, ...view });
  picture.element.setAttribute("aria-hidden", "true");
  picture.element.classList.add("legend-picture");
  return el("li", { class: "legend-item" }, picture.element, el("span", { text }));
}

function legendText(scene) {
  const labels = [...new Set(scene.cells.filter((c) => c.kind !== "wall").map((c) => c.label))];
  return `The table holds: ${labels.join(", ")}.`;
}
