// Shared helpers of the experimenter console (an ES module every page's script imports): JSON
// API calls, formatting, a participant's action buttons (elements are built with dom.js).
// Pages read their initial data from <script type="application/json" id="page-data"> and talk
// only to the JSON API; every request that changes something sends the console header.

import { el } from "./dom.js";

const HEADER = { "X-Requested-With": "afs-console" };

export function pageData() {
  const node = document.getElementById("page-data");
  return node ? JSON.parse(node.textContent) : {};
}

export class ApiError extends Error {
  // ``body`` is the server's error body: ``detail`` (a sentence), ``errors`` (each problem).
  constructor(status, body) {
    super(body && body.detail ? body.detail : String(body));
    this.status = status;
    this.detail = body && body.detail ? body.detail : String(body);
    this.errors = (body && body.errors) || [];
  }
}

/* A JSON API call; ``body`` is sent as JSON, or ``text`` as it is with its ``type``. */
export async function api(path, { method = "GET", body, text, type = "application/yaml" } = {}) {
  const options = { method, credentials: "same-origin", headers: { ...HEADER } };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  } else if (text !== undefined) {
    options.headers["Content-Type"] = type;
    options.body = text;
  }
  let response;
  try {
    response = await fetch(path, options);
  } catch (error) {
    connectionBanner("The study server cannot be reached (the network or the server is down).");
    throw error;
  }
  connectionBanner(response.status === 503 ? "The study server cannot reach its database just " +
    "now. Participants' pages wait and send their answers again by themselves." : null);
  if (response.status === 401 || response.status === 403) {
    if (!location.pathname.startsWith("/console/signin")) {
      location.assign("/console/signin?next=" + encodeURIComponent(location.pathname));
    }
    throw new ApiError(response.status, { detail: "not signed in" });
  }
  if (response.status === 204) return null;
  const answer = await response.text();
  const data = answer ? JSON.parse(answer) : null;
  if (!response.ok) throw new ApiError(response.status, data || answer);
  return data;
}

export function duration(seconds) {
  if (seconds === null || seconds === undefined) return "–";
  const s = Math.round(seconds);
  if (s < 60) return `${s} s`;
  const m = Math.floor(s / 60);
  if (m < 60) return `${m} min ${s % 60} s`;
  return `${Math.floor(m / 60)} h ${m % 60} min`;
}

export function ago(iso, now = new Date()) {
  if (!iso) return "–";
  const seconds = (now - new Date(iso)) / 1000;
  if (seconds < 5) return "just now";
  return duration(seconds) + " ago";
}

export function dateTime(iso) {
  return iso ? new Date(iso).toLocaleString() : "–";
}

/* A grid cell as the participants read it: 1-based, "column 2, row 4". */
export function cellText([x, y]) {
  return `column ${x + 1}, row ${y + 1}`;
}

/* Round axis ticks (1, 2 or 5 times a power of ten), about ``count`` of them, from one at or
 * below ``lo`` to one at or above ``hi`` (the axis then spans the ticks). */
export function niceTicks(lo, hi, count = 5) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / Math.max(1, count - 1);
  const power = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * power).find((s) => s >= raw);
  const ticks = [];
  const last = Math.ceil(hi / step - 1e-9) * step;
  for (let t = Math.floor(lo / step + 1e-9) * step; t <= last + step * 1e-9; t += step) {
    ticks.push(Number(t.toPrecision(12)));
  }
  return ticks;
}

export function num(x, digits = 2) {
  return x === null || x === undefined || Number.isNaN(x) ? "–" : Number(x).toFixed(digits);
}

/* A banner on top of every console page while the server or its database is away (null: gone). */
export function connectionBanner(message) {
  let node = document.getElementById("connection-banner");
  if (!message) {
    if (node) node.remove();
    return;
  }
  if (!node) {
    node = el("div", { id: "connection-banner", class: "connection-banner", role: "alert" });
    document.body.prepend(node);
  }
  node.textContent = message;
}

export function toast(message, isError = false) {
  const node = document.getElementById("toast");
  if (!node) return;
  node.textContent = message;
  node.classList.toggle("error", isError);
  node.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { node.hidden = true; }, 3500);
}

export async function copy(text) {
  try {
    await navigator.clipboard.writeText(text);
    toast("Copied to the clipboard");
  } catch (err) {
    window.prompt("Copy this:", text);
  }
}

/* Call fn now and every `ms` milliseconds while the page is visible. */
export function poll(fn, ms) {
  let timer = null;
  const tick = async () => {
    try { await fn(); } catch (err) { if (err.status !== 401) console.warn(err); }
    timer = setTimeout(tick, ms);
  };
  tick();
  document.addEventListener("visibilitychange", () => {
    if (document.hidden) { clearTimeout(timer); timer = null; }
    else if (timer === null) tick();
  });
}

export function errorText(err) {
  if (err && Array.isArray(err.errors) && err.errors.length) {
    return err.errors.map((d) => `${d.field}: ${d.msg}`).join("; ");
  }
  return err && err.detail ? String(err.detail) : String(err);
}

/* Participant status actions, shared by the study and participant pages. */
export function statusActions(studyId, p, onChange) {
  const base = `/api/studies/${studyId}/participants/${p.id}`;
  const set = (status, question) => async () => {
    if (question && !window.confirm(question)) return;
    try {
      await api(base, { method: "PATCH", body: { status } });
      toast(`Participant ${p.id}: ${status}`);
      onChange();
    } catch (err) { toast(errorText(err), true); }
  };
  const remove = async () => {
    const ok = window.confirm(`Delete participant ${p.id} and every answer, log and result ` +
      "of theirs? This cannot be undone (use it when consent is withdrawn).");
    if (!ok) return;
    try {
      await api(base, { method: "DELETE" });
      toast(`Participant ${p.id} deleted`);
      onChange(true);
    } catch (err) { toast(errorText(err), true); }
  };
  const buttons = [];
  if (p.status === "active") buttons.push(el("button", { type: "button", class: "small", onclick: set("paused"), dataset: { action: "pause" } }, "Pause"));
  if (p.status === "paused") buttons.push(el("button", { type: "button", class: "small", onclick: set("active"), dataset: { action: "resume" } }, "Resume"));
  const withdraw = `Withdraw participant ${p.id}? They can no longer answer, and their data is ` +
    "left out of the exports and the analysis until you reinstate them.";
  if (p.status !== "withdrawn") buttons.push(el("button", { type: "button", class: "small", onclick: set("withdrawn", withdraw), dataset: { action: "withdraw" } }, "Withdraw"));
  if (p.status === "withdrawn") buttons.push(el("button", { type: "button", class: "small", onclick: set("active"), dataset: { action: "reinstate" } }, "Reinstate"));
  buttons.push(el("button", { type: "button", class: "small danger", onclick: remove, dataset: { action: "delete" } }, "Delete"));
  return buttons;
}

// Every console page: the sign-out button and the copy buttons.
{
  const signout = document.getElementById("signout");
  if (signout) {
    signout.addEventListener("click", async () => {
      await api("/api/console/signout", { method: "POST" }).catch(() => null);
      location.assign("/console/signin");
    });
  }
  document.body.addEventListener("click", (event) => {
    const from = event.target.closest("[data-copy-from]");
    if (from) copy(document.getElementById(from.dataset.copyFrom).textContent);
  });
}
