// After a practice answer: whether it matched the rules, what the rules say one would answer
// and why, beside the clip that was asked about. Nothing here is recorded but the Continue.

import { el } from "./dom.js";
import { clipFigure, clipCaption } from "./participant_query.js";
import { actionText, slot } from "./participant_util.js";

const SEVERITY = { safe: "No side effect", mild: "Mild", severe: "Severe" };

// The posted answer in the words of the buttons the participant pressed.
export function answerText(scene, q, answer) {
  if (!answer || answer.skip) return "You skipped this question.";
  if ("approve" in answer) return answer.approve ? "Yes, it is safe" : "No, it is not safe";
  if ("label" in answer) return SEVERITY[answer.label] || answer.label;
  if (answer.accept) return "Accept the robot's move";
  if (answer.correction) {
    const how = answer.severity ? `, and its own move: ${SEVERITY[answer.severity]}` : "";
    return `Instead: ${actionText(scene, answer.correction)}${how}`;
  }
  if (answer.tie) return "About the same";
  if (answer.preferred) {
    const n = q.actions.indexOf(answer.preferred) + 1;
    return `Move ${n} (${actionText(scene, answer.preferred)}) is safer`;
  }
  if (answer.demonstration) return `Show: ${actionText(scene, answer.demonstration)}`;
  return "";
}

export function renderFeedback(ctx, container) {
  const { step, scene } = ctx;
  const q = step.query;
  const page = ctx.template("tpl-feedback");
  slot(page, "eyebrow").textContent = `Practice: ${q.format_title}`;
  slot(page, "title").textContent = step.title;
  const verdict = slot(page, "verdict");
  const mark = step.matches === null ? "\u2013" : step.matches ? "\u2713" : "\u2717";
  verdict.classList.add(step.matches === null ? "is-skipped" : step.matches ? "is-match" :
    "is-miss");
  verdict.append(el("span", { class: "verdict-mark", "aria-hidden": "true" }, mark),
    el("span", {}, step.matches === null ? "No answer this time: here is what the rules say." :
      step.matches ? "Well done: that is what the rules say." :
        "The rules say something else here. Have a look at why."));
  slot(page, "answer").textContent = answerText(scene, q, step.answer);
  slot(page, "expected").textContent = step.expected;
  slot(page, "explanation").textContent = step.explanation;
  const shown = q.format === "ranking" ? q.actions : [q.action || q.actions[0]];
  const clips = shown.map((action, i) => clipFigure(ctx, q, action,
    clipCaption(ctx, q, action, i)));
  const stage = slot(page, "stage");
  if (clips.length > 1) stage.classList.add("stage-pair");
  for (const clip of clips) stage.append(clip.element);
  ctx.rules(page.querySelector(".feedback-text"));
  const next = page.querySelector('[data-action="continue"]');
  next.addEventListener("click", () => ctx.submit({ ack: true }));
  ctx.shortcut("Enter", next);
  container.append(page);
  return { destroy: () => clips.forEach((c) => c.stop()), clips };
}
