// After a practice answer: whether it matched the rules, what the rules say one would answer
// and why, beside the clip that was asked about. Nothing here is recorded but the Continue.

import { el } from "./dom.js";
import { clipFigure, clipCaption } from "./participant_query.js";
import { actionText, slot, t } from "./participant_util.js";

const SEVERITY = { safe: "no_side_effect", mild: "mild", severe: "severe" }; // message keys

// The posted answer in the words of the buttons the participant pressed.
export function answerText(scene, q, answer) {
  if (!answer || answer.skip) return t("you_skipped");
  if ("approve" in answer) return t(answer.approve ? "yes_safe" : "no_not_safe");
  if ("label" in answer) return SEVERITY[answer.label] ? t(SEVERITY[answer.label]) : answer.label;
  if (answer.accept) return t("accept_move");
  if (answer.correction) {
    const how = answer.severity ? t("own_move_severity",
      { severity: t(SEVERITY[answer.severity]) }) : "";
    return t("instead", { move: actionText(scene, answer.correction), severity: how });
  }
  if (answer.tie) return t("about_the_same");
  if (answer.preferred) {
    const n = q.actions.indexOf(answer.preferred) + 1;
    return t("move_n_safer_named", { n, move: actionText(scene, answer.preferred) });
  }
  if (answer.demonstration) return t("show_move", { move: actionText(scene, answer.demonstration) });
  return "";
}

export function renderFeedback(ctx, container) {
  const { step, scene } = ctx;
  const q = step.query;
  const page = ctx.template("tpl-feedback");
  slot(page, "eyebrow").textContent = t("practice_of", { title: q.format_title });
  slot(page, "title").textContent = step.title;
  const verdict = slot(page, "verdict");
  const mark = step.matches === null ? "\u2013" : step.matches ? "\u2713" : "\u2717";
  verdict.classList.add(step.matches === null ? "is-skipped" : step.matches ? "is-match" :
    "is-miss");
  verdict.append(el("span", { class: "verdict-mark", "aria-hidden": "true" }, mark),
    el("span", {}, t(step.matches === null ? "verdict_none" : step.matches ? "verdict_yes" :
      "verdict_no")));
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
