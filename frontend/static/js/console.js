/* Shared helpers of the experimenter console: JSON API calls, DOM building, formatting.
 * Pages read their initial data from <script type="application/json" id="page-data"> and
 * talk only to the JSON API; every request that changes something sends the console header. */
"use strict";

const Console = (() => {
  const HEADER = { "X-Requested-With": "afs-console" };

  function pageData() {
    const node = document.getElementById("page-data");
    return node ? JSON.parse(node.textContent) : {};
  }

  class ApiError extends Error {
    constructor(status, detail) {
      super(typeof detail === "string" ? detail : JSON.stringify(detail));
      this.status = status;
      this.detail = detail;
    }
  }

  async function api(path, { method = "GET", body } = {}) {
    const options = { method, credentials: "same-origin", headers: { ...HEADER } };
    if (body !== undefined) {
      options.headers["Content-Type"] = "application/json";
      options.body = JSON.stringify(body);
    }
    const response = await fetch(path, options);
    if (response.status === 401 || response.status === 403) {
      if (!location.pathname.startsWith("/console/signin")) {
        location.assign("/console/signin?next=" + encodeURIComponent(location.pathname));
      }
      throw new ApiError(response.status, "not signed in");
    }
    if (response.status === 204) return null;
    const text = await response.text();
    const data = text ? JSON.parse(text) : null;
    if (!response.ok) throw new ApiError(response.status, data && data.detail ? data.detail : text);
    return data;
  }

  /* el("td", {class: "x", dataset: {id: 1}, onclick: fn}, "text", child, ...) */
  function el(tag, attrs = {}, ...children) {
    const node = document.createElement(tag);
    for (const [key, value] of Object.entries(attrs || {})) {
      if (value === null || value === undefined || value === false) continue;
      if (key === "class") node.className = value;
      else if (key === "dataset") Object.assign(node.dataset, value);
      else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
      else node.setAttribute(key, value === true ? "" : value);
    }
    for (const child of children.flat()) {
      if (child === null || child === undefined || child === false) continue;
      node.append(child instanceof Node ? child : document.createTextNode(String(child)));
    }
    return node;
  }

  function svg(tag, attrs = {}, ...children) {
    const node = document.createElementNS("http://www.w3.org/2000/svg", tag);
    for (const [key, value] of Object.entries(attrs)) {
      if (value !== null && value !== undefined) node.setAttribute(key, value);
    }
    for (const child of children.flat()) {
      if (child === null || child === undefined) continue;
      node.append(child instanceof Node ? child : document.createTextNode(String(child)));
    }
    return node;
  }

  function duration(seconds) {
    if (seconds === null || seconds === undefined) return "–";
    const s = Math.round(seconds);
    if (s < 60) return `${s} s`;
    const m = Math.floor(s / 60);
    if (m < 60) return `${m} min ${s % 60} s`;
    return `${Math.floor(m / 60)} h ${m % 60} min`;
  }

  function ago(iso, now = new Date()) {
    if (!iso) return "–";
    const seconds = (now - new Date(iso)) / 1000;
    if (seconds < 5) return "just now";
    return duration(seconds) + " ago";
  }

  function dateTime(iso) {
    return iso ? new Date(iso).toLocaleString() : "–";
  }

  function num(x, digits = 2) {
    return x === null || x === undefined || Number.isNaN(x) ? "–" : Number(x).toFixed(digits);
  }

  function toast(message, isError = false) {
    const node = document.getElementById("toast");
    if (!node) return;
    node.textContent = message;
    node.classList.toggle("error", isError);
    node.hidden = false;
    clearTimeout(toast.timer);
    toast.timer = setTimeout(() => { node.hidden = true; }, 3500);
  }

  async function copy(text) {
    try {
      await navigator.clipboard.writeText(text);
      toast("Copied to the clipboard");
    } catch (err) {
      window.prompt("Copy this:", text);
    }
  }

  /* Call fn now and every `ms` milliseconds while the page is visible. */
  function poll(fn, ms) {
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

  function errorText(err) {
    if (err && Array.isArray(err.detail)) {
      return err.detail.map((d) => `${(d.loc || []).slice(1).join(".")}: ${d.msg}`).join("; ");
    }
    if (err && err.detail && err.detail.message) return err.detail.message;
    return err && err.detail ? String(err.detail) : String(err);
  }

  /* Participant status actions, shared by the study and participant pages. */
  function statusActions(studyId, p, onChange) {
    const base = `/api/studies/${studyId}/participants/${p.id}`;
    const set = (status) => async () => {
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
    if (p.status === "active" || p.status === "paused") buttons.push(el("button", { type: "button", class: "small", onclick: set("withdrawn"), dataset: { action: "withdraw" } }, "Withdraw"));
    if (p.status === "withdrawn") buttons.push(el("button", { type: "button", class: "small", onclick: set("active"), dataset: { action: "reinstate" } }, "Reinstate"));
    buttons.push(el("button", { type: "button", class: "small danger", onclick: remove, dataset: { action: "delete" } }, "Delete data"));
    return buttons;
  }

  document.addEventListener("DOMContentLoaded", () => {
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
  });

  return { api, ApiError, el, svg, pageData, duration, ago, dateTime, num, toast, copy, poll,
           errorText, statusActions };
})();
