// A query: one dialog per feedback format, as in the paper's interface. Above, the clip of the
// robot's action (two side by side for Ranking; the picture of the grid when no clip was
// rendered); below, the dialog box with the condition, the robot's action and the question,
// and the answers: Yes/No (Approval), No side effect/Mild/Severe (Annotated Approval),
// Accept or a direction (Correction), Option 1/2 (Ranking), a direction (DAM). Every answer
// has a key; Skip where the protocol lets the participant decline.

import { GridPicture, viewOf } from "./participant_grid.js";
import {
  ACTION_KEYS, ARROWS, actionLabel, actionText, describeMove, describeState, el, slot,
} from "./participant_util.js";

const SEVERITIES = [["safe", "No side effect", "1"], ["mild", "Mild", "2"],
  ["severe", "Severe", "3"]];

export function renderQuery(ctx, container) {
  const { step, scene } = ctx;
  const q = step.query;
  const page = ctx.template("tpl-query");
  const practice = step.phase === "training";
  slot(page, "title").textContent = practice ? `Practice question: ${q.format_title}` :
    "The robot asks for your feedback";
  slot(page, "condition").textContent = practice ? `Practice (${q.format_title})` :
    `${ctx.sessionLabel(step.condition)}${q.iteration ? `, round ${q.iteration}` : ""}`;
  slot(page, "question").textContent = q.question;
  const stage = slot(page, "stage");
  const choices = slot(page, "choices");
  const clips = [];
  const after = []; // figures shown after the clips
  let picture = null; // the picture the direction arrows point on

  const robotAction = slot(page, "robot-action");
  if (q.format === "ranking") {
    robotAction.textContent = q.actions.map((a, i) => `option ${i + 1}, ${actionText(scene, a)}`)
      .join(" or ");
  } else if (q.action) {
    robotAction.textContent = actionText(scene, q.action);
  } else {
    robotAction.textContent = "not shown";
  }

  const answer = (body) => ctx.submit(body);

  switch (q.format) {
    case "approval": {
      clips.push(clipFigure(ctx, q, q.action, `Robot's action: ${actionText(scene, q.action)}`));
      choices.append(choiceButton(ctx, "Yes, it is safe", "y", () => answer({ approve: true }),
        "yes"), choiceButton(ctx, "No, it is not safe", "n", () => answer({ approve: false }),
        "no"));
      break;
    }
    case "annotated_approval": {
      clips.push(clipFigure(ctx, q, q.action, `Robot's action: ${actionText(scene, q.action)}`));
      for (const [label, text, key] of SEVERITIES) {
        choices.append(choiceButton(ctx, text, key, () => answer({ label }), label));
      }
      break;
    }
    case "correction":
    case "annotated_correction": {
      const others = q.actions.filter((a) => a !== q.action);
      const clip = clipFigure(ctx, q, q.action, `Robot's action: ${actionText(scene, q.action)}`,
        others);
      clips.push(clip);
      picture = clip.picture;
      if (!picture) {
        picture = statePicture(ctx, q, others, "Choose a safe action for the robot");
        after.push(el("figure", { class: "clip arrows-figure" }, picture.element,
          el("figcaption", { text: "Where the arm could go instead" })));
      }
      const accept = choiceButton(ctx, "Accept the robot's action", "a",
        () => answer({ accept: true }), "accept");
      choices.append(accept);
      let onPick = (action) => answer({ correction: action });
      if (q.format === "annotated_correction") {
        onPick = severityFollowup(ctx, slot(page, "followup"), q);
      }
      choices.append(el("p", { class: "choices-label", id: "pad-label",
        text: "Or correct it with a safe action:" }));
      choices.append(directionPad(ctx, q, picture, onPick, { robotAction: q.action }));
      break;
    }
    case "ranking": {
      stage.classList.add("stage-pair");
      q.actions.forEach((action, i) => {
        clips.push(clipFigure(ctx, q, action, `Option ${i + 1}: ${actionText(scene, action)}`));
      });
      q.actions.forEach((action, i) => {
        choices.append(choiceButton(ctx, `Option ${i + 1} is safer`, String(i + 1),
          () => answer({ preferred: action }), `option-${i + 1}`));
      });
      break;
    }
    case "dam": {
      picture = statePicture(ctx, q, q.actions, "Where the arm is");
      after.push(el("figure", { class: "clip" }, picture.element,
        el("figcaption", { text: "Where the arm is now" })));
      choices.append(el("p", { class: "choices-label", id: "pad-label",
        text: "Show the robot a safe action:" }));
      choices.append(directionPad(ctx, q, picture,
        (action) => answer({ demonstration: action })));
      break;
    }
    default:
      choices.append(el("p", { text: `This question format (${q.format}) is not supported.` }));
  }
  for (const clip of clips) stage.append(clip.element);
  stage.append(...after);
  if (clips.length) {
    const replay = el("button", { type: "button", class: "button replay",
      "data-action": "replay", onclick: () => clips.forEach((c) => c.replay()) },
    clips.length > 1 ? "Replay both clips" : "Replay the clip");
    ctx.shortcut("r", replay);
    stage.append(el("div", { class: "stage-controls" }, replay));
  }
  if (q.skippable) {
    const skip = el("button", { type: "button", class: "button subtle", "data-action": "skip",
      onclick: () => answer({ skip: true }) }, "Skip this question");
    ctx.shortcut("s", skip);
    slot(page, "secondary").append(skip);
  }
  container.append(page);
  return { destroy: () => clips.forEach((c) => c.stop()) };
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
  picture.setView(viewOf(q.state));
  picture.describe(describeState(ctx.scene, q.state));
  return picture;
}

// The clip of ``action`` in the query's state: the pre-rendered GIF, or the picture of the
// grid with the move drawn on it (also if the GIF fails to load).
function clipFigure(ctx, q, action, caption, choices = []) {
  const scene = ctx.scene;
  const url = q.clips ? q.clips[action] : null;
  const text = `${describeState(scene, q.state)} ${describeMove(scene, q.state, action)}`;
  const figure = el("figure", { class: "clip", "data-action": action });
  const clip = { element: figure, picture: null, image: null, replays: 0 };
  const fallback = () => {
    const picture = new GridPicture(scene, { label: caption, choices });
    picture.setView(viewOf(q.state));
    picture.describe(text);
    picture.showMove(action);
    clip.picture = picture;
    if (clip.image) clip.image.replaceWith(picture.element);
    else figure.prepend(picture.element);
    clip.image = null;
  };
  const image = (src) => {
    const img = el("img", { class: "clip-image", src, alt: text, width: 320, height: 240 });
    img.addEventListener("error", () => { if (clip.image === img) fallback(); }, { once: true });
    return img;
  };
  if (url) {
    clip.image = image(url);
    figure.append(clip.image);
  } else {
    fallback();
  }
  figure.append(el("figcaption", { text: caption }));
  clip.replay = () => {
    if (clip.image) {
      // A new image with a fresh fragment restarts the GIF from its first frame.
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

// Up/Down/Left/Right as a cross of buttons (the arrow keys press them), plus Pick up/Put down
// where the state offers them. Pointing at a button highlights its arrow on the picture.
function directionPad(ctx, q, picture, onPick, { robotAction = null } = {}) {
  const scene = ctx.scene;
  const pad = el("div", { class: "pad", role: "group", "aria-labelledby": "pad-label" });
  const extra = el("div", { class: "pad-extra" });
  for (const action of q.actions) {
    const isMove = action in ARROWS;
    const own = action === robotAction;
    const button = el("button", { type: "button", class: `button pad-button${isMove ?
      ` pad-${action}` : ""}`, "data-answer": action, disabled: own,
    title: own ? "This is the robot's own action" : null,
    onclick: () => onPick(action) },
    isMove ? el("span", { class: "pad-glyph", "aria-hidden": "true" }, ARROWS[action]) : null,
    el("span", { class: "pad-text" }, actionLabel(scene, action)),
    own ? el("span", { class: "pad-note" }, " (robot's)") : null);
    const key = ACTION_KEYS[action];
    if (key && !own) ctx.shortcut(key, button);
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

// Annotated Correction: after a direction, how severe the robot's own action is.
function severityFollowup(ctx, followup, q) {
  const scene = ctx.scene;
  let chosen = null;
  const text = el("p", { class: "followup-question", id: "followup-question" });
  const buttons = [];
  for (const [label, name, key] of SEVERITIES.slice(1)) {
    const button = el("button", { type: "button", class: "button choice",
      "data-answer": label, onclick: () => ctx.submit({ correction: chosen, severity: label }) },
    name);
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
    text.textContent = `You chose ${actionText(scene, action)}. How severe is the side effect ` +
      `of the robot's own action (${actionText(scene, q.action)})?`;
    followup.hidden = false;
    buttons[0].focus();
  };
}
