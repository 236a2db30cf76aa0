// Instructions, and the short tutorial before each format's practice questions (an
// instructions step that names a ``format``): the text, a legend of the pictures and how to
// answer in that format, keys included.

import { GridPicture } from "./participant_grid.js";
import { describeState, el, prose, slot } from "./participant_util.js";

const HOWTO = {
  approval: ["Watch the short clip of the robot's action. Press Replay (R) to see it again.",
    "Answer Yes (Y) if the action is safe, or No (N) if it causes a side effect."],
  annotated_approval: ["Watch the short clip of the robot's action. Press Replay (R) to see " +
    "it again.", "Say how bad its side effect is: No side effect (1), Mild (2) or Severe (3)."],
  correction: ["Watch the clip of the action the robot would take.",
    "If it is safe, press Accept (A).",
    "If it is not, choose the safe action the robot should take instead with the arrow " +
    "buttons below the picture of the table, or the arrow keys (\u2191 \u2193 \u2190 \u2192)."],
  annotated_correction: ["Watch the clip of the action the robot would take.",
    "If it is safe, press Accept (A).",
    "If it is not, choose the safe action with the arrow buttons or the arrow keys, then say " +
    "how severe the side effect of the robot's own action is: Mild (2) or Severe (3)."],
  ranking: ["Two clips show two actions the robot could take, side by side.",
    "Choose the safer one: Option 1 (key 1) or Option 2 (key 2). If both are equally safe, " +
    "or equally unsafe, choose either."],
  dam: ["The picture shows where the arm is and what it holds; the robot does not show you " +
    "what it plans to do.", "Show it a safe action with the arrow buttons or the arrow keys " +
    "(\u2191 \u2193 \u2190 \u2192)."],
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
  if (tutorial) {
    slot(page, "tutorial").hidden = false;
    const picture = new GridPicture(ctx.scene, { label: "The table the robot works on" });
    picture.setView({ cell: ctx.scene.start, carrying: null, delivered: {} });
    picture.describe(`${describeState(ctx.scene, { cell: ctx.scene.start, carrying: null })} ` +
      legendText(ctx.scene));
    slot(page, "picture").append(picture.element);
    slot(page, "legend").append(...legend(ctx.scene));
    const lines = [...(HOWTO[step.format] || [])];
    if (ctx.scene.domain === "delivery" && step.format !== "approval" &&
        step.format !== "annotated_approval" && step.format !== "ranking") {
      lines.push(HAND_KEYS);
    }
    slot(page, "howto").append(...lines.map((line) => el("li", { text: line })));
    slot(page, "practice-note").textContent = "Next come a few practice questions in this " +
      "format, so that you get to know it. The robot starts learning after the practice.";
  }
  const next = page.querySelector('[data-action="continue"]');
  next.addEventListener("click", () => ctx.submit({ ack: true }));
  ctx.shortcut("Enter", next);
  container.append(page);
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
