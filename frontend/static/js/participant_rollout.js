// The rollout page after a condition: the robot's learned policy doing the whole task, as the
// pre-rendered clip or, without one, the picture of the grid stepping through the cells.

import { GridPicture, rolloutViews } from "./participant_grid.js";
import { actionText, el, slot } from "./participant_util.js";

const STEP_MS = 650;
const END_PAUSE_MS = 1800;

export function renderRollout(ctx, container) {
  const { step, scene } = ctx;
  const rollout = step.rollout;
  const page = ctx.template("tpl-rollout");
  slot(page, "eyebrow").textContent = ctx.sessionLabel(step.condition);
  const stage = slot(page, "stage");
  const n = rollout.actions.length;
  const summary = `The robot takes ${n} action${n === 1 ? "" : "s"}: ` +
    `${rollout.actions.map((a) => actionText(scene, a)).join(", ")}.`;
  slot(page, "moves").append(...rollout.actions.map((a) => el("li", { text: actionText(scene,
    a) })));
  const figure = el("figure", { class: "clip clip-rollout" });
  const caption = el("figcaption", { text: summary });
  let player = null;
  let image = null;
  let replays = 0;
  const animate = () => {
    player = new RolloutPlayer(scene, rollout, summary);
    if (image) image.replaceWith(player.picture.element);
    else figure.prepend(player.picture.element);
    image = null;
    player.play();
  };
  if (rollout.clip) {
    image = el("img", { class: "clip-image", src: rollout.clip, alt: summary, width: 320,
      height: 240 });
    image.addEventListener("error", () => animate(), { once: true });
    figure.append(image);
  } else {
    animate();
  }
  figure.append(caption);
  const replay = el("button", { type: "button", class: "button replay", "data-action": "replay",
    onclick: () => {
      if (image) {
        replays += 1;
        const again = el("img", { class: "clip-image", src: `${rollout.clip}#replay-${replays}`,
          alt: summary, width: 320, height: 240 });
        image.replaceWith(again);
        image = again;
      } else if (player) {
        player.play();
      }
    } }, "Replay");
  ctx.shortcut("r", replay);
  stage.append(figure, el("div", { class: "stage-controls" }, replay));
  const next = page.querySelector('[data-action="continue"]');
  next.addEventListener("click", () => ctx.submit({ ack: true }));
  ctx.shortcut("Enter", next);
  container.append(page);
  return { destroy: () => player && player.stop() };
}

class RolloutPlayer {
  constructor(scene, rollout, summary) {
    this.picture = new GridPicture(scene, { label: "The robot doing the task" });
    this.picture.describe(summary);
    this.rollout = rollout;
    this.views = rolloutViews(scene, rollout);
    this.timer = null;
  }

  play() {
    this.stop();
    const reduce = window.matchMedia("(prefers-reduced-motion: reduce)").matches;
    let i = 0;
    const tick = () => {
      this.picture.setView(this.views[i]);
      this.picture.svg.dataset.step = String(i);
      if (i < this.rollout.actions.length) {
        this.picture.showMove(this.rollout.actions[i]);
        this.picture.stop(); // one still per step: the arrow shows where it goes next
        i += 1;
        this.timer = setTimeout(tick, STEP_MS);
      } else if (!reduce) {
        i = 0;
        this.timer = setTimeout(tick, END_PAUSE_MS);
      }
    };
    if (reduce) {
      i = this.views.length - 1;
    }
    tick();
  }

  stop() {
    clearTimeout(this.timer);
    this.timer = null;
  }
}
