// A question to the participant: one dialog per feedback format, as in the paper's interface.
// The clip of the robot's move (two for "Which is safer?"; the picture of the grid when no clip
// was rendered) beside or above the dialog with the question and its answers: Yes/No, No side
// effect/Mild/Severe, Accept or a direction, Move 1/Move 2/About the same, a direction. The
// clips are sized so that they and the answers fit on the screen together (fitStage).
//
// A click answers at once. A key only picks an answer (participant.js): Enter sends it. The
// direction buttons have no keys, because the arrow keys scroll the page.

import { el } from "./dom.js";
import { GridPicture, viewOf } from "./participant_grid.js";
import {
  ACTION_KEYS, ARROWS, actionLabel, actionText, describeMove, describeState, slot, t, withSides,
} from "./participant_util.js";

// Each answer, the message key of its words, its key.
const SEVERITIES = [["safe", "no_side_effect", "1"], ["mild", "mild", "2"],
  ["severe", "severe", "3"]];
const CLIP_WIDTH = 640; // the size clips are rendered at (a clip reports its own once loaded)
const CLIP_HEIGHT = 480;
const MIN_CLIP_HEIGHT = 120;

export function renderQuery(ctx, container) {
  const { step, scene } = ctx;
  const q = step.query;
  const page = ctx.template("tpl-query");
  const practice = step.phase === "training";
  slot(page, "context").textContent = practice ? t("practice") : ctx.sessionLabel(step.condition);
  slot(page, "title").textContent = q.format_title;
  slot(page, "question").textContent = q.question;
  const stage = slot(page, "stage");
  const choices = slot(page, "choices");
  const followup = slot(page, "followup");
  const clips = [];
  const after = []; // figures shown after the clips
  let picture = null; // the picture the direction arrows point on
  const answer = (body) => ctx.submit(body);
  const robotCaption = () => t("robot_move", { move: actionText(scene, q.action) });

  switch (q.format) {
    case "approval": {
      clips.push(clipFigure(ctx, q, q.action, robotCaption()));
      choices.append(choiceButton(ctx, t("yes_safe"), "y", () => answer({ approve: true }),
        "yes"), choiceButton(ctx, t("no_not_safe"), "n", () => answer({ approve: false }),
        "no"));
      break;
    }
    case "annotated_approval": {
      clips.push(clipFigure(ctx, q, q.action, robotCaption()));
      for (const [label, text, key] of SEVERITIES) {
        choices.append(choiceButton(ctx, t(text), key, () => answer({ label }), label));
      }
      break;
    }
    case "correction":
    case "annotated_correction": {
      const others = q.actions.filter((a) => a !== q.action);
      const clip = clipFigure(ctx, q, q.action, robotCaption(), others);
      clips.push(clip);
      picture = clip.picture;
      const accept = choiceButton(ctx, t("accept_move"), "a",
        () => answer({ accept: true }), "accept");
      choices.append(accept);
      let onPick = (action) => answer({ correction: action });
      if (q.format === "annotated_correction") {
        onPick = severityFollowup(ctx, followup, q, () => fit());
      }
      choices.append(el("p", { class: "choices-label", id: "pad-label",
        text: t("or_choose_safe") }));
      choices.append(directionPad(ctx, q, picture, onPick, { robotAction: q.action }));
      break;
    }
    case "ranking": {
      stage.classList.add("stage-pair");
      page.querySelector(".query-layout").classList.add("is-pair");
      q.actions.forEach((action, i) => {
        clips.push(clipFigure(ctx, q, action, clipCaption(ctx, q, action, i)));
      });
      q.actions.forEach((action, i) => {
        choices.append(choiceButton(ctx, t("move_n_safer", { n: i + 1 }), String(i + 1),
          () => answer({ preferred: action }), `option-${i + 1}`));
      });
      if (q.about_the_same) {
        choices.append(choiceButton(ctx, t("about_the_same"), "3", () => answer({ tie: true }),
          "tie"));
      }
      break;
    }
    case "dam": {
      // The rendered still where there is one (a study shows one kind of picture throughout).
      const where = q.still ? clipImage(q.still, describeState(scene, q.state)) : null;
      if (!where) picture = statePicture(ctx, q, q.actions, t("where_robot_is"));
      after.push(el("figure", { class: "clip" }, where ? withSides(where) : picture.element,
        el("figcaption", { text: t("where_robot_is_now") })));
      choices.append(el("p", { class: "choices-label", id: "pad-label",
        text: t("show_safe_move") }));
      choices.append(directionPad(ctx, q, picture,
        (action) => answer({ demonstration: action })));
      break;
    }
    default:
      choices.append(el("p", { text: t("query_cannot_show") }));
  }
  for (const clip of clips) stage.append(clip.element);
  stage.append(...after);
  const secondary = slot(page, "secondary");
  if (clips.length) {
    const replay = el("button", { type: "button", class: "button subtle replay",
      "data-action": "replay", onclick: () => clips.forEach((c) => c.replay()) },
    t(clips.length > 1 ? "replay_both" : "replay"));
    ctx.shortcut("r", replay);
    secondary.append(replay);
  }
  if (q.skippable) {
    const skip = el("button", { type: "button", class: "button subtle", "data-action": "skip",
      onclick: () => answer({ skip: true }) }, t("skip"));
    ctx.shortcut("s", skip);
    secondary.append(skip);
  }
  const root = slot(page, "root");
  ctx.rules(secondary);
  container.append(page);
  const fit = () => fitStage(root);
  window.addEventListener("resize", fit);
  requestAnimationFrame(fit);
  return {
    clips,
    fit,
    destroy: () => {
      window.removeEventListener("resize", fit);
      clips.forEach((c) => c.stop());
    },
  };
}

// Shrinks the clips (never grows them past their natural size) until the lowest answer
// button is on the screen along with them.
export function fitStage(root) {
  const stage = root.querySelector(".stage");
  if (!stage || !root.isConnected) return;
  const figures = [...stage.querySelectorAll(".clip")];
  if (!figures.length) return;
  stage.style.setProperty("--clip-h", `${CLIP_HEIGHT}px`);
  for (let round = 0; round < 3; round++) {
    const pictures = [...stage.querySelectorAll(".clip-image, .grid-picture")];
    const shown = Math.min(...pictures.map((p) => p.getBoundingClientRect().height));
    const rows = new Set(figures.map((f) => Math.round(f.getBoundingClientRect().top))).size;
    const buttons = [...root.querySelectorAll("[data-answer], .dialog-secondary .button")]
      .filter((b) => b.offsetParent !== null);
    const bottom = Math.max(stage.getBoundingClientRect().bottom,
      ...buttons.map((b) => b.getBoundingClientRect().bottom));
    const over = bottom + window.scrollY - window.innerHeight + 8; // as seen from the top
    if (over <= 0 || !Number.isFinite(shown)) break;
    const height = Math.max(MIN_CLIP_HEIGHT, Math.floor(shown - over / rows));
    stage.style.setProperty("--clip-h", `${height}px`);
    if (height === MIN_CLIP_HEIGHT) break;
  }
}

export function clipCaption(ctx, q, action, index) {
  if (q.format === "ranking") return t("move_n", { n: index + 1, move: actionText(ctx.scene, action) });
  return t("robot_move", { move: actionText(ctx.scene, action) });
}

function choiceButton(ctx, text, key, onclick, answer) {
  const button = el("button", { type: "button", class: "button choice", "data-answer": answer,
    onclick }, text);
  ctx.shortcut(key, button);
  return button;
}

// The picture of the grid in the query's state, with direction arrows for ``choices``.
function statePicture(ctx, q, choices, label) {
  const picture = new GridPicture(ctx.scene, { label, choices });
  picture.setView(viewOf(q.state), q.outcomes);
  picture.describe(describeState(ctx.scene, q.state));
  return picture;
}

// The clip of ``action`` in the query's state: the pre-rendered clip, or the picture of the
// grid with the move drawn on it (also if the clip fails to load).
export function clipFigure(ctx, q, action, caption, choices = []) {
  const scene = ctx.scene;
  const url = q.clips ? q.clips[action] : null;
  const to = q.outcomes[action] ? q.outcomes[action].cell : null; // where the clip's move ends
  const text = `${describeState(scene, q.state)} ${describeMove(scene, q.state, action, to)}`;
  const figure = el("figure", { class: "clip", "data-action": action });
  const clip = { element: figure, picture: null, image: null, replays: 0 };
  const fallback = () => {
    const picture = new GridPicture(scene, { label: caption, choices });
    picture.setView(viewOf(q.state), q.outcomes);
    picture.describe(text);
    picture.showMove(action, to);
    clip.picture = picture;
    for (const row of figure.querySelectorAll(".board-sides")) row.remove(); // up is up
    if (clip.image) clip.image.replaceWith(picture.element);
    else figure.prepend(picture.element);
    clip.image = null;
  };
  const image = (src) => {
    const img = clipImage(src, text);
    img.addEventListener("error", () => { if (clip.image === img) fallback(); }, { once: true });
    return img;
  };
  if (url) {
    clip.image = image(url);
    figure.append(...withSides(clip.image));
  } else {
    fallback();
  }
  figure.append(el("figcaption", { text: caption }));
  clip.replay = () => {
    if (clip.image) {
      // A new image with a fresh fragment restarts the animation from its first frame.
      clip.replays += 1;
      const again = image(`${url}#replay-${clip.replays}`);
      clip.image.replaceWith(again);
      clip.image = again;
    } else if (clip.picture) {
      clip.picture.replay();
    }
  };
  clip.stop = () => { if (clip.picture) clip.picture.stop(); };
  return clip;
}

// An <img> of a clip or still that is never drawn wider than the picture itself.
export function clipImage(src, alt, className = "clip-image") {
  const img = el("img", { class: className, src, alt, width: CLIP_WIDTH,
    height: CLIP_HEIGHT, decoding: "async" });
  img.addEventListener("load", () => {
    if (img.naturalWidth) img.style.maxWidth = `${img.naturalWidth}px`;
  });
  return img;
}

// Up/Down/Left/Right as a cross of buttons, plus Pick up/Put down where the state offers them.
// Pointing at a button (or focusing it) highlights its arrow on the picture.
function directionPad(ctx, q, picture, onPick, { robotAction = null } = {}) {
  const scene = ctx.scene;
  const pad = el("div", { class: "pad", role: "group", "aria-labelledby": "pad-label" });
  const extra = el("div", { class: "pad-extra" });
  for (const action of q.actions) {
    const isMove = action in ARROWS;
    const own = action === robotAction;
    if (own) continue; // the robot's own move is what Accept means
    const button = el("button", { type: "button", class: `button pad-button${isMove ?
      ` pad-${action}` : ""}`, "data-answer": action, onclick: () => onPick(action) },
    isMove ? el("span", { class: "pad-glyph", "aria-hidden": "true" }, ARROWS[action]) : null,
    el("span", { class: "pad-text" }, actionLabel(scene, action)));
    const key = ACTION_KEYS[action];
    if (key && !key.startsWith("Arrow")) ctx.shortcut(key, button);
    if (picture) {
      const show = () => picture.highlight(action);
      const hide = () => picture.highlight(null);
      button.addEventListener("mouseenter", show);
      button.addEventListener("focus", show);
      button.addEventListener("mouseleave", hide);
      button.addEventListener("blur", hide);
    }
    (isMove ? pad : extra).append(button);
  }
  const wrapper = el("div", { class: "pad-wrapper" }, pad);
  if (extra.childElementCount) wrapper.append(extra);
  return wrapper;
}

// "Accept or correct, and say how bad": after a direction, how bad the robot's own move is.
function severityFollowup(ctx, followup, q, refit) {
  const scene = ctx.scene;
  let chosen = null;
  const text = el("p", { class: "followup-question", id: "followup-question" });
  const buttons = [];
  for (const [label, name, key] of SEVERITIES.slice(1)) {
    const button = el("button", { type: "button", class: "button choice",
      "data-answer": label, onclick: () => ctx.submit({ correction: chosen, severity: label }) },
    t(name));
    ctx.shortcut(key, button);
    buttons.push(button);
  }
  followup.append(text, el("div", { class: "choices", role: "group",
    "aria-labelledby": "followup-question" }, ...buttons));
  return (action) => {
    chosen = action;
    for (const b of document.querySelectorAll(".pad-button")) {
      b.setAttribute("aria-pressed", String(b.dataset.answer === action));
    }
    text.textContent = t("how_bad_own", { move: actionText(scene, action),
      own: actionText(scene, q.action) });
    followup.hidden = false;
    refit();
    buttons[0].focus();
  };
}
