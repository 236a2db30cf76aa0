// Instructions, and the short tutorial before each format's practice questions (an
// instructions step that names a ``format``): the text, the renderer's pictures (or, without
// them, a legend of the drawing), how to answer in that format and the Rules panel.

import { el } from "./dom.js";
import { GridPicture } from "./participant_grid.js";
import { clipImage } from "./participant_query.js";
import { describeState, prose, slot, t, withSides } from "./participant_util.js";

// How to answer each kind of question, keys included. A key picks an answer and Enter sends
// it; the direction buttons have no keys (the arrow keys scroll the page).
// The lines are message keys (the page data's messages say them in the study's language).
const HOWTO = {
  approval: ["watch_clip", "howto_approval", "pick_keys"],
  annotated_approval: ["watch_clip", "howto_annotated_approval", "pick_keys"],
  correction: ["watch_robot_move", "if_safe_accept", "howto_correction", "pick_keys"],
  annotated_correction: ["watch_robot_move", "if_safe_accept", "howto_annotated_correction",
    "pick_keys"],
  ranking: ["ranking_two_clips", "howto_ranking", "pick_keys"],
  dam: ["dam_picture", "howto_dam"],
};

export function renderInstructions(ctx, container) {
  const step = ctx.step;
  const page = ctx.template("tpl-instructions");
  slot(page, "title").textContent = step.title;
  slot(page, "text").append(...prose(step.text));
  const tutorial = Boolean(step.format);
  slot(page, "eyebrow").textContent = t(tutorial ? "before_practice" : "instructions");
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
    const picture = new GridPicture(ctx.scene, { label: t("table_picture") });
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
      .includes(step.format)) lines.push("hand_keys");
    slot(page, "howto").append(...lines.map((line) => el("li", { text: t(line) })));
    slot(page, "practice-note").textContent = t("practice_note");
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
    withSides(clipImage(picture.url, picture.caption, "picture-image")),
    el("figcaption", { text: picture.caption }));
}

// One entry per thing the picture can show, with a one-cell picture of it.
function legend(scene) {
  const entries = [];
  const robot = t(scene.domain === "delivery" ? "legend_gripper" : "legend_robot");
  entries.push(entry(scene, { cells: [], view: { cell: [0, 0] } }, robot));
  for (const object of scene.objects) {
    entries.push(entry(scene, { cells: [], objects: [{ ...object, cell: [0, 0] }] },
      t(scene.domain === "delivery" ? "legend_object_delivered" : "legend_object",
        { object: object.label })));
  }
  const seen = new Set();
  for (const cell of scene.cells) {
    const key = `${cell.kind}/${cell.label}`;
    if (seen.has(key) || cell.kind === "wall") continue;
    seen.add(key);
    const fragile = scene.domain !== "delivery" || cell.kind === "bin" ? null :
      cell.fragile ? "legend_fragile" : "legend_not_fragile";
    entries.push(entry(scene, { cells: [{ ...cell, cell: [0, 0] }] },
      fragile ? t(fragile, { label: cell.label }) : cell.label));
  }
  entries.push(el("li", { class: "legend-item" },
    el("span", { class: "legend-swatch legend-arrow", "aria-hidden": "true" }),
    el("span", { text: t("legend_arrow") })));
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
  return t("table_holds", { labels: labels.join(", ") });
}
