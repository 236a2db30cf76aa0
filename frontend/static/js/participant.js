// The participant's study page. The server holds the session: this script asks the step API
// for the current step, draws it with the renderer of its kind, and posts the answer. A reload
// or a reopened tab therefore lands on the same step. One request at a time: the page is
// disabled while an answer is in flight (so a double click submits once), and a request that
// fails leaves the page as it was with a message and a Retry button.
//
// Keys never answer by themselves: a step's key (Y, N, 1, 2, ...) picks its button and Enter
// sends it, and the keys that scroll (arrows, Space, Page Up/Down, Home/End) are never answer
// keys. A click answers at once.

import { el } from "./dom.js";
import { renderConsent } from "./participant_consent.js";
import { renderDone } from "./participant_done.js";
import { renderFeedback } from "./participant_feedback.js";
import { renderInstructions } from "./participant_instructions.js";
import { renderQuery } from "./participant_query.js";
import { renderQuestionnaire } from "./participant_questionnaire.js";
import { renderRollout } from "./participant_rollout.js";
import { connectionLostText, reconnectDelay } from "./participant_reconnect.js";
import { smoothProgress } from "./participant_store.js";
import {
  formatNumber, keyLabel, prose, setBoardSides, setMessages, t,
} from "./participant_util.js";

const RENDERERS = {
  consent: renderConsent,
  instructions: renderInstructions,
  query: renderQuery,
  feedback: renderFeedback,
  questionnaire: renderQuestionnaire,
  rollout: renderRollout,
  done: renderDone,
};
const TIMEOUT_MS = 30000;
const SLOW_MS = 700; // say "Saving..." only when an answer takes longer than this
const SCROLL_KEYS = new Set([" ", "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight", "PageUp",
  "PageDown", "Home", "End"]);
// Leaving mid-session loses nothing (the server has every answer), but a participant who
// presses Back by mistake is asked first. Not before consent, nor once finished or stopped.
const NO_LEAVE_WARNING = new Set(["consent", "done"]);

class NetworkError extends Error {}

class StudyPage {
  constructor(page) {
    this.page = page;
    this.stepEl = document.getElementById("step");
    this.noticeEl = document.getElementById("notice");
    this.statusEl = document.getElementById("status");
    this.progressEl = document.getElementById("progress");
    this.progressText = document.getElementById("progress-text");
    this.step = null;
    this.view = null;
    this.busy = false;
    this.pending = null; // the request to send again on Retry
    this.attempts = 0; // requests lost in a row (the network, or a 503)
    this.retryTimer = null;
    this.shortcuts = new Map();
    this.selected = null; // the button a key picked, sent by Enter
    this.stopped = false; // paused, withdrawn or closed: a page that says so
    document.addEventListener("keydown", (event) => this.onKey(event));
    document.addEventListener("keyup", (event) => this.onKeyUp(event));
    window.addEventListener("beforeunload", (event) => this.onLeave(event));
    window.addEventListener("online", () => { if (this.pending && !this.busy) this.retry(); });
    window.addEventListener("pageshow", (event) => { if (event.persisted) this.load(); });
  }

  load() {
    return this.perform({ method: "GET", url: this.page.step_url });
  }

  // -- requests -------------------------------------------------------------------------------

  async send({ method, url, body }) {
    const controller = new AbortController();
    const timer = setTimeout(() => controller.abort(), TIMEOUT_MS);
    try {
      const response = await fetch(url, {
        method,
        headers: body ? { "Content-Type": "application/json", Accept: "application/json" } :
          { Accept: "application/json" },
        body: body ? JSON.stringify(body) : undefined,
        cache: "no-store",
        signal: controller.signal,
      });
      let data = null;
      try { data = await response.json(); } catch { data = null; }
      return { status: response.status, data,
        retryAfter: Number(response.headers.get("Retry-After")) || 0 };
    } catch (error) {
      throw new NetworkError(String(error));
    } finally {
      clearTimeout(timer);
    }
  }

  async perform(request) {
    if (this.busy) return;
    this.setBusy(true);
    this.pending = request;
    const slow = setTimeout(() => {
      this.statusEl.textContent = t(request.body ? "saving" : "loading");
    }, SLOW_MS);
    let result;
    try {
      result = await this.send(request);
    } catch (error) {
      if (!(error instanceof NetworkError)) throw error;
      result = null;
    } finally {
      clearTimeout(slow);
      this.statusEl.textContent = "";
      this.setBusy(false);
    }
    if (result === null || result.status === 503) {
      this.reconnect(request, result);
      return;
    }
    this.attempts = 0;
    this.handle(result, request);
  }

  handle({ status, data }, request) {
    if (status === 200 && data && data.kind) {
      this.pending = null;
      this.clearNotice();
      this.show(data);
      return;
    }
    if (status === 409) {
      // Another tab (or an earlier click) moved the session on: show where it is now.
      this.pending = null;
      this.load().then(() => {
        this.statusEl.textContent = t("out_of_date");
      });
      return;
    }
    if (status === 422 && data && Array.isArray(data.errors)) {
      this.pending = null;
      if (this.view && this.view.onInvalid && this.view.onInvalid(data.errors)) return;
      this.showProblem(t("not_accepted", { problems: data.errors.map((d) => d.msg)
        .join("; ") }));
      return;
    }
    if (status === 403) {
      this.pending = null;
      this.showStopped((data && data.detail) || t("stopped"));
      return;
    }
    if (status === 404) {
      this.pending = null;
      this.showProblem(t("bad_link"));
      return;
    }
    this.showProblem(t("server_error", { status }), { retry: true });
  }

  retry() {
    clearTimeout(this.retryTimer);
    if (this.pending) this.perform(this.pending);
  }

  // Connection lost: say so, and send the same request again after a growing wait.
  reconnect(request, result) {
    this.attempts += 1;
    const delay = reconnectDelay(this.attempts, result ? result.retryAfter : 0);
    this.showProblem(connectionLostText(Boolean(request.body), delay), { retry: true });
    clearTimeout(this.retryTimer);
    this.retryTimer = setTimeout(() => this.retry(), delay);
  }

  answer(body) {
    if (this.busy || !this.step) return;
    const elapsed = Math.max(0, Math.round(performance.now() - this.shownAt));
    this.perform({ method: "POST", url: `${this.page.step_url}/${this.step.step_id}`,
      body: { ...body, client_time_ms: elapsed, ...clientClock("client_shown_ms", this.shownClock),
        ...clientClock("client_answered_ms", Date.now()) } });
  }

  setBusy(busy) {
    this.busy = busy;
    this.stepEl.disabled = busy; // the step is a <fieldset>: every control in it at once
    document.getElementById("main").setAttribute("aria-busy", String(busy));
  }

  // -- messages -------------------------------------------------------------------------------

  showProblem(text, { retry = false } = {}) {
    const children = [el("p", { text })];
    if (retry) {
      children.push(el("button", { type: "button", class: "button", id: "retry",
        onclick: () => this.retry() }, t("retry")));
    }
    this.noticeEl.replaceChildren(...children);
    this.noticeEl.classList.add("is-visible");
    if (!this.step) {
      this.stepEl.replaceChildren(el("p", { class: "loading",
        text: t("not_loaded") }));
    }
    const button = this.noticeEl.querySelector("button");
    if (button) button.focus();
    this.noticeEl.scrollIntoView({ block: "nearest" });
  }

  // Paused, withdrawn or closed: the server's sentence as the whole page, no controls.
  showStopped(text) {
    if (this.view && this.view.destroy) this.view.destroy();
    this.view = null;
    this.step = null;
    this.stopped = true;
    this.clearNotice();
    const title = el("h1", { class: "step-title", tabindex: "-1" }, t("about_session"));
    this.stepEl.replaceChildren(el("article", { class: "card page-stopped" }, title,
      ...prose(text)));
    this.stepEl.dataset.kind = "stopped";
    this.progressEl.parentElement.hidden = true; // a bar that says nothing about a stop
    delete this.stepEl.dataset.stepId;
    delete this.stepEl.dataset.format;
    title.focus({ preventScroll: true });
  }

  clearNotice() {
    this.noticeEl.replaceChildren();
    this.noticeEl.classList.remove("is-visible");
  }

  // -- drawing a step -------------------------------------------------------------------------

  show(step) {
    if (this.view && this.view.destroy) this.view.destroy();
    this.step = step;
    this.stopped = false;
    this.progressEl.parentElement.hidden = false;
    this.shortcuts.clear();
    this.selected = null;
    this.updateProgress(step);
    this.updateTimeLeft(step);
    const render = RENDERERS[step.kind];
    const container = document.createElement("div");
    container.className = `step-body kind-${step.kind}`;
    this.view = render ? render(this.context(step), container) || {} : {};
    if (!render) container.append(el("p", { text: t("cannot_show_step") }));
    this.stepEl.replaceChildren(container);
    this.stepEl.dataset.kind = step.kind;
    this.stepEl.dataset.stepId = String(step.step_id);
    if (step.query) this.stepEl.dataset.format = step.query.format;
    else delete this.stepEl.dataset.format;
    this.shownAt = performance.now();
    this.shownClock = Date.now();
    window.scrollTo(0, 0);
    const title = container.querySelector(".step-title");
    if (title) title.focus({ preventScroll: true });
  }

  updateTimeLeft(step) { // shown once the session's time limit is near
    const note = document.getElementById("time-left");
    const left = step.time_left_seconds;
    note.hidden = left === null || left === undefined || step.kind === "done";
    if (!note.hidden) {
      note.textContent = t("time_left", { minutes: formatNumber(Math.ceil(left / 60)) });
    }
  }

  updateProgress(step) {
    const value = smoothProgress(this.page.step_url, step);
    const percent = Math.round(value);
    this.progressEl.value = value;
    const text = step.kind === "done" ? t("finished") :
      t("progress", { percent: formatNumber(percent / 100, { style: "percent" }) });
    this.progressEl.setAttribute("aria-valuetext", text);
    this.progressText.textContent = text;
  }

  context(step) {
    const page = this;
    return {
      step,
      scene: this.page.scene,
      page: this.page,
      url: this.page.step_url,
      template(id) {
        return document.getElementById(id).content.cloneNode(true);
      },
      submit(body) {
        page.answer(body);
      },
      // A key that presses ``button``; shown on the button and told to assistive technology.
      shortcut(key, button) {
        page.shortcuts.set(key, button);
        button.setAttribute("aria-keyshortcuts", key === " " ? "Space" : key);
        button.append(el("kbd", { class: "key", "aria-hidden": "true" }, keyLabel(key)));
      },
      // The protocol's rules, as a panel that opens and closes, at the end of ``parent``.
      rules(parent) {
        if (!page.page.rules) return null;
        const panel = el("details", { class: "rules" },
          el("summary", { class: "button subtle rules-toggle" }, t("rules")),
          el("div", { class: "rules-text prose" }, ...prose(page.page.rules)));
        parent.append(panel);
        return panel;
      },
      sessionLabel(condition) {
        if (!condition) return t("practice");
        const label = page.page.sessions[condition] || t("session");
        return t("session_of", { session: label, n: formatNumber(page.page.n_sessions) });
      },
    };
  }

  onKey(event) {
    if (event.defaultPrevented || event.altKey || event.ctrlKey || event.metaKey) return;
    const target = event.target instanceof Element ? event.target : null;
    if (event.key === " " && target && this.sends(target)) {
      event.preventDefault(); // Space scrolls; it never presses an answer
      return;
    }
    if (this.busy || SCROLL_KEYS.has(event.key)) return;
    if (target && target.closest("input, textarea, select, [contenteditable]")) return;
    const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
    // Enter on a focused button or link activates it: the confirmation of a picked answer.
    if (key === "Enter" && target && target.closest("button, a, summary")) return;
    if (key === "Enter" && this.selected && this.selected.isConnected) {
      event.preventDefault();
      this.selected.click();
      return;
    }
    const button = this.shortcuts.get(key);
    if (!button || button.disabled || !button.isConnected || button.closest("[hidden]")) return;
    event.preventDefault();
    this.select(button);
  }

  onKeyUp(event) {
    const target = event.target instanceof Element ? event.target : null;
    if (event.key === " " && target && this.sends(target)) event.preventDefault();
  }

  sends(target) {
    return Boolean(target.closest("#step button:not(.rules-toggle):not(.player-control)"));
  }

  // A key picked ``button``: focus it and say how to send it.
  select(button) {
    if (this.selected && this.selected !== button) this.selected.classList.remove("is-selected");
    this.selected = button;
    button.classList.add("is-selected");
    button.focus();
    const name = button.textContent.replace(/\s+/g, " ").trim();
    const text = t("chosen", { name });
    this.statusEl.textContent = text;
    button.addEventListener("blur", () => {
      if (this.selected === button) {
        button.classList.remove("is-selected");
        this.selected = null;
        if (this.statusEl.textContent === text) this.statusEl.textContent = "";
      }
    }, { once: true });
  }

  onLeave(event) {
    if (this.stopped || !this.step || NO_LEAVE_WARNING.has(this.step.kind)) return;
    event.preventDefault();
    event.returnValue = ""; // the browser shows its own "Leave site?" question
  }
}

// A clock time the API accepts (a clock that is not set sends nothing).
function clientClock(name, value) {
  return value >= 1e12 && value <= 1e13 ? { [name]: Math.round(value) } : {};
}

const data = JSON.parse(document.getElementById("page-data").textContent);
setMessages(data.messages);
setBoardSides(data.board_sides);
const studyPage = new StudyPage(data);
studyPage.load();
