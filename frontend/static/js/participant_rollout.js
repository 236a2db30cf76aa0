// The rollout page after a session: the robot doing the whole task with what it learned, in a
// player the participant can pause and step through, and the list of its moves.

import { el } from "./dom.js";
import { RolloutPlayer } from "./participant_player.js";
import { actionText, slot, t } from "./participant_util.js";

export function renderRollout(ctx, container) {
  const { step, scene } = ctx;
  const rollout = step.rollout;
  const page = ctx.template("tpl-rollout");
  slot(page, "eyebrow").textContent = ctx.sessionLabel(step.condition);
  const player = new RolloutPlayer(scene, rollout, { label: t("robot_doing_task") });
  player.element.classList.add("clip-rollout");
  player.element.append(el("figcaption", { class: "visually-hidden", text: player.summary }));
  slot(page, "stage").append(player.element);
  slot(page, "moves").append(...rollout.actions.map((a) => el("li", { text: actionText(scene,
    a) })));
  const next = page.querySelector('[data-action="continue"]');
  next.addEventListener("click", () => ctx.submit({ ack: true }));
  ctx.shortcut("Enter", next);
  container.append(page);
  if (!window.matchMedia("(prefers-reduced-motion: reduce)").matches) player.play();
  return { destroy: () => player.stop(), player };
}
