// A player of one run of the robot's learned policy: each move's clip in turn, with Play/Pause,
// Back and Next (one move at a time) and a counter ("Move 3 of 17"). Paused, it shows the still
// of the state it stopped at. Without pre-rendered clips it steps the picture of the grid instead.
// Small (``controls: false``), it is the replaying thumbnail of the closing comparison.

import { el } from "./dom.js";
import { GridPicture, rolloutViews } from "./participant_grid.js";
import { clipImage } from "./participant_query.js";
import { actionText, t, withSides } from "./participant_util.js";

const STEP_MS = 650; // one move of the grid picture
const DEFAULT_CLIP_MS = 1500; // a clip whose length the server did not say
const END_PAUSE_MS = 1800; // the last state stays this long before a loop starts again
// Glyphs from the Geometric Shapes block, which every system font has (the media-control
// symbols of U+23E9.. are missing on many).
const PLAY = "\u25B6";
const PAUSE = "\u25AE\u25AE";
const reducedMotion = () => window.matchMedia("(prefers-reduced-motion: reduce)").matches;

export class RolloutPlayer {
  constructor(scene, rollout, { label, controls = true, loop = !controls } = {}) {
    this.scene = scene;
    this.rollout = rollout;
    this.n = rollout.actions.length;
    this.loop = loop;
    this.position = 0; // 0: the start; k: after move k
    this.playing = false;
    this.timer = null;
    this.summary = t("run_summary", { n: this.n,
      moves: rollout.actions.map((a) => actionText(scene, a)).join(", ") });
    const clips = rollout.clips || [];
    const stills = rollout.stills || [];
    this.withClips = this.n > 0 && clips.length === this.n && clips.every(Boolean) &&
      stills.length === this.n + 1 && stills.every(Boolean);
    this.screen = el("div", { class: "player-screen" });
    this.counter = el("p", { class: "player-counter", "aria-live": controls ? "polite" : "off" });
    this.element = el("figure", { class: `clip player${controls ? "" : " player-small"}`,
      "data-player": "" }, this.withClips ? withSides(this.screen) : this.screen);
    if (!this.withClips) {
      this.picture = new GridPicture(scene, { label: label || t("robot_doing_task") });
      this.picture.describe(this.summary);
      this.views = rolloutViews(scene, rollout);
      this.screen.append(this.picture.element);
    }
    if (controls) this.element.append(this._controls());
    this.element.append(this.counter);
    this.show();
  }

  _controls() {
    const button = (action, text, glyph, onclick) => el("button", { type: "button",
      class: "button player-control", "data-player-action": action, onclick },
    el("span", { class: "player-glyph", "aria-hidden": "true" }, glyph), text);
    this.playButton = button("play", t("play"), PLAY, () => (this.playing ? this.pause() :
      this.play()));
    // Short words, so that the three buttons share one row on a phone.
    this.backButton = button("back", t("back"), "\u25C2", () => this.step(-1));
    this.forwardButton = button("forward", t("next"), "\u25B8", () => this.step(1));
    return el("div", { class: "player-controls", role: "group",
      "aria-label": t("play_run") }, this.backButton, this.playButton,
    this.forwardButton);
  }

  play() {
    if (!this.n) return;
    if (this.position >= this.n) this.position = 0;
    this.playing = true;
    this._advance();
  }

  pause() {
    this.playing = false;
    clearTimeout(this.timer);
    this.timer = null;
    this.show();
  }

  step(delta) {
    this.pause();
    this.position = Math.max(0, Math.min(this.n, this.position + delta));
    this.show();
  }

  stop() {
    this.playing = false;
    clearTimeout(this.timer);
    this.timer = null;
    if (this.picture) this.picture.stop();
  }

  // Play the move from the current position, then go on to the next one.
  _advance() {
    clearTimeout(this.timer);
    if (!this.playing) return;
    if (this.position >= this.n) {
      this.show();
      if (this.loop && !reducedMotion()) {
        this.timer = setTimeout(() => { this.position = 0; this._advance(); }, END_PAUSE_MS);
      } else {
        this.playing = false;
        this._label();
      }
      return;
    }
    const k = this.position;
    let ms = STEP_MS;
    if (this.withClips) {
      this._image(this.rollout.clips[k], t("move_n", { n: k + 1,
        move: actionText(this.scene, this.rollout.actions[k]) }));
      ms = this.rollout.clip_ms[k] || DEFAULT_CLIP_MS;
    } else {
      this.picture.setView(this.views[k]);
      this.picture.showMove(this.rollout.actions[k], this.views[k + 1].cell);
    }
    this.counter.textContent = t("move_k_of_n", { k: k + 1, n: this.n });
    this.element.dataset.position = String(k);
    this._label();
    this.timer = setTimeout(() => { this.position = k + 1; this._advance(); }, ms);
  }

  // The state at the current position, still.
  show() {
    const p = this.position;
    if (this.withClips) {
      this._image(this.rollout.stills[p], p === 0 ? t("robot_starts") :
        t("after_move", { k: p, move: actionText(this.scene, this.rollout.actions[p - 1]) }));
    } else {
      this.picture.setView(this.views[p]);
    }
    this.counter.textContent = p === 0 ? t("start_n_moves", { n: this.n }) :
      t("move_k_of_n", { k: p, n: this.n });
    this.element.dataset.position = String(p);
    this._label();
  }

  _image(url, alt) {
    const image = clipImage(url, alt);
    this.screen.replaceChildren(image);
  }

  _label() {
    if (!this.playButton) return;
    const glyph = this.playButton.querySelector(".player-glyph");
    glyph.textContent = this.playing ? PAUSE : PLAY;
    this.playButton.lastChild.textContent = t(this.playing ? "pause" : "play");
    this.backButton.disabled = this.position === 0 && !this.playing;
    this.forwardButton.disabled = this.position >= this.n;
  }
}
