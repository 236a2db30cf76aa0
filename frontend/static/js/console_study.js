/* Study page: settings, counterbalancing balance, participants with live progress (sortable,
 * filterable, searchable by external ID), previews, exports. */
import { el } from "./dom.js";
import {
  ago, api, copy, duration, errorText, pageData, poll, statusActions, toast,
} from "./console.js";
import { download, jobBar, jobOptions, runJob } from "./console_jobs.js";

const data = pageData();
const id = data.study_id;
const settings = data.settings;

// -- settings (static for the study) --------------------------------------------------------
document.getElementById("study-title").textContent =
  `Study ${id}: ${settings.title}${settings.is_preview ? " (preview)" : ""}`;
const dl = document.getElementById("settings");
const q = settings.questionnaires;
const completion = settings.completion;
const rows = [
  ["Protocol", settings.protocol_ref],
  ["Domain", `${settings.domain.name} (${settings.domain.instance})`],
  ["Formats", settings.formats.map((f) => f.title).join(", ")],
  ["Training", `${settings.training.practice_queries} practice queries per format` +
    (settings.training.skippable ? " (skippable)" : "") +
    (settings.training.after_format.length ? `, then ${settings.training.after_format.join(", ")}` : "")],
  ["psi and C from", settings.preferences],
  ["Questionnaires", `before a condition: ${q.before_condition.join(", ") || "none"}; after: ` +
    `${q.after_condition.join(", ") || "none"}; closing: ${q.closing.join(", ") || "none"}`],
  ["Counterbalancing", settings.counterbalancing.scheme +
    (settings.counterbalancing.exclude_abandoned
      ? `, abandoned participants (no answer for ${settings.recruitment.abandon_after_minutes} min) not counted` : "")],
  ["NASA-TLX", `${settings.tlx.scale}-point, ${settings.tlx.weighted ? "weighted" : "raw"}`],
  ["Completion", completion.code || completion.url
    ? `code ${completion.code || "none"}` + (completion.url
      ? `, then to ${completion.url}` + (completion.redirect_after_seconds > 0 ? ` after ${completion.redirect_after_seconds} s` : " (a link)") : "")
    : "no code or link (the done page says the participant may close it)"],
  ["Seed", settings.seed],
];
dl.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, k), el("dd", {}, v)]));
document.querySelector("#conditions tbody").replaceChildren(...settings.conditions.map((c) =>
  el("tr", {}, el("td", {}, el("code", {}, c.name)),
    el("td", {}, c.strategy, c.fixed_format ? ` (${c.fixed_format})` : ""),
    el("td", {}, c.budget), el("td", {}, c.n_critical ?? "5 %"),
    el("td", {}, c.n_clusters === null ? "– (random states)" : `${c.n_clusters} (${c.clustering})`),
    el("td", {}, c.stopping),
    el("td", { class: "wrap" }, c.description))));

// -- exports, with the chosen inclusion --------------------------------------------------------
const options = document.getElementById("export-options");
function withOptions(url) {
  const params = new URLSearchParams();
  for (const name of ["include_withdrawn", "include_test"]) {
    if (options.elements[name].checked) params.set(name, "true");
  }
  return params.size ? `${url}?${params}` : url;
}
// The ZIP of every export is a job of the report process: its link starts it and shows how far
// it is, then downloads it.
const zipBar = jobBar();
async function exportZip(event) {
  event.preventDefault();
  try {
    download(await runJob(id, { kind: "exports.zip", ...jobOptions(withOptions("").slice(1)) },
                          zipBar));
  } catch (err) {
    toast(`The export failed: ${errorText(err)}`, true);
  }
}
function renderExports() {
  document.getElementById("exports").replaceChildren(...data.exports.map((x) => {
    const zip = x.url.endsWith("/exports.zip");
    return el("li", {}, el("a", { href: withOptions(x.url), download: "", dataset: { export: x.name },
                                  onclick: zip ? exportZip : null }, x.name), zip ? zipBar : null);
  }));
  document.getElementById("private-export").href = withOptions(data.private_export);
  const report = `/console/studies/${id}/report`;
  document.getElementById("report-link").href = withOptions(report);
}
options.addEventListener("change", renderExports);
renderExports();

// -- live progress ------------------------------------------------------------------------
const rowsById = new Map();
const tbody = document.querySelector("#participants tbody");
const filters = { search: "", status: "", order: "", tests: true };
const sort = { key: "id", dir: 1 };
let latest = data.progress;

function progressBar(p) {
  const { done, total } = p.progress;
  const pct = p.kind === "done" ? 100 : Math.min(99, Math.round(100 * done / Math.max(1, total)));
  return el("div", { class: "progress", title: `${done} of about ${total} steps` },
    el("div", { class: "progress-fill", style: `width: ${pct}%` }),
    el("span", { class: "progress-text" }, p.kind === "done" ? "done" : `${done} / ~${total}`));
}

function who(p) {
  const name = p.external_id || p.label;
  return el("div", {},
    name ? el("span", { class: p.external_id ? "external-id" : "", title: p.external_id ? "external ID" : "label" }, name) : "–",
    p.is_test ? el("span", { class: "badge test" }, "test") : "",
    p.external_id && p.label ? el("div", { class: "hint" }, p.label) : "",
    p.completion_code ? el("div", { class: "hint" }, "code ", el("code", { class: "completion-code" }, p.completion_code)) : "");
}

function cells(p, now) {
  const condition = p.condition ? ` · ${p.condition} (${p.condition_position + 1}/${p.n_conditions})` : "";
  return {
    id: el("a", { href: `/console/studies/${id}/participants/${p.id}`, title: "details" }, `#${p.id}`),
    who: who(p),
    status: el("span", { class: `badge ${p.status}` }, p.status),
    order: el("span", { class: "order" }, p.order.join(" › ")),
    now: el("div", {}, `${p.phase}${condition}`, el("div", { class: "hint" }, `${p.kind} · step ${p.step_id}`)),
    progress: progressBar(p),
    last: el("div", {}, duration(p.time_on_task_s), el("div", { class: "hint" }, ago(p.last_activity_at, now))),
  };
}

function actions(p) {
  return [
    el("button", { type: "button", class: "small", onclick: () => copy(p.url), dataset: { action: "copy" } }, "Copy link"),
    ...statusActions(id, p, refresh),
  ];
}

const COLUMNS = ["id", "who", "status", "order", "now", "progress", "last"];
const SORT_KEYS = {
  id: (p) => p.id, who: (p) => (p.external_id || p.label || "").toLowerCase(),
  status: (p) => p.status, order: (p) => p.order_index, now: (p) => p.step_id,
  progress: (p) => (p.kind === "done" ? 1 : p.progress.done / Math.max(1, p.progress.total)),
  last: (p) => p.last_activity_at,
};

function visible(p) {
  const text = filters.search.trim().toLowerCase().replace(/^#/, "");
  if (text && ![String(p.id), p.external_id || "", p.label || ""].some((v) => v.toLowerCase().includes(text))) return false;
  if (filters.status && p.status !== filters.status) return false;
  if (filters.order !== "" && String(p.order_index) !== filters.order) return false;
  return filters.tests || !p.is_test;
}

function renderParticipants(list, now) {
  const seen = new Set();
  for (const p of list) {
    seen.add(p.id);
    const values = cells(p, now);
    let entry = rowsById.get(p.id);
    if (!entry) {
      const tds = Object.fromEntries(COLUMNS.map((c) => [c, el("td", { dataset: { col: c } })]));
      const actionCell = el("td", { class: "actions-cell", dataset: { col: "actions" } });
      const tr = el("tr", { dataset: { participant: p.id } }, ...COLUMNS.map((c) => tds[c]), actionCell);
      entry = { tr, tds, actionCell, status: null };
      rowsById.set(p.id, entry);
    }
    for (const c of COLUMNS) entry.tds[c].replaceChildren(values[c]);
    if (entry.status !== p.status) {  // rebuild buttons only when they change
      entry.actionCell.replaceChildren(...actions(p));
      entry.status = p.status;
    }
    entry.tr.classList.toggle("finished", p.status === "completed");
    entry.tr.hidden = !visible(p);
  }
  for (const [pid, entry] of rowsById) {
    if (!seen.has(pid)) { entry.tr.remove(); rowsById.delete(pid); }
  }
  const key = SORT_KEYS[sort.key];
  const ordered = [...list].sort((a, b) => (key(a) < key(b) ? -1 : key(a) > key(b) ? 1 : a.id - b.id) * sort.dir);
  tbody.append(...ordered.map((p) => rowsById.get(p.id).tr));  // moves the rows into order
  const shown = list.filter(visible).length;
  document.getElementById("shown").textContent = shown === list.length ? "" : `${shown} of ${list.length} shown`;
  document.getElementById("no-participants").hidden = list.length > 0;
  document.getElementById("delete-tests").hidden = !list.some((p) => p.is_test);
}

function renderBalance(progress) {
  document.querySelector("#balance tbody").replaceChildren(...progress.orders.map((b, i) =>
    el("tr", {}, el("td", {}, i + 1), el("td", {}, b.order.join(" › ")), el("td", {}, b.participants),
      el("td", {}, b.completed), el("td", {}, b.active), el("td", {}, b.paused),
      el("td", {}, b.withdrawn))));
  const counted = progress.orders.map((b) => b.participants - b.withdrawn);
  const spread = Math.max(...counted) - Math.min(...counted);
  document.getElementById("balance-hint").textContent = spread <= 1
    ? `Balanced: every order has ${Math.min(...counted)}${spread ? " or " + Math.max(...counted) : ""} participant${Math.max(...counted) === 1 ? "" : "s"} (withdrawn and test ones not counted).`
    : `Unbalanced by ${spread} (withdrawn and test participants are not counted; new participants get the least used order).`;
  const state = document.getElementById("study-state");
  state.textContent = progress.closed ? "closed to new participants" : "open";
  state.className = `badge ${progress.closed ? "closed" : "open"}`;
  document.getElementById("close-study").hidden = progress.closed;
  document.getElementById("add-participants").querySelector("button[type=submit]").disabled = progress.closed;
  document.getElementById("preview").disabled = progress.closed;
  document.getElementById("join-url").textContent = progress.join_url;
  document.getElementById("study-subtitle").textContent =
    `${progress.protocol} · code ${progress.code} · ${progress.participants.length} participants`;
  const orderFilter = document.getElementById("filter-order");
  if (orderFilter.options.length === 1) {
    orderFilter.append(...progress.orders.map((b, i) => el("option", { value: i }, `${i + 1}: ${b.order.join(" › ")}`)));
  }
}

function render(progress) {
  latest = progress;
  const now = new Date(progress.server_time);
  renderBalance(progress);
  renderParticipants(progress.participants, now);
  document.getElementById("updated").textContent = new Date().toLocaleTimeString();
}

async function refresh() {
  render(await api(`/api/studies/${id}`));
}

render(data.progress);
poll(refresh, 2000);

// -- sorting and filtering ------------------------------------------------------------------
for (const th of document.querySelectorAll("#participants th[data-sort]")) {
  th.querySelector("button").addEventListener("click", () => {
    sort.dir = sort.key === th.dataset.sort ? -sort.dir : 1;
    sort.key = th.dataset.sort;
    for (const other of document.querySelectorAll("#participants th[data-sort]")) other.removeAttribute("aria-sort");
    th.setAttribute("aria-sort", sort.dir > 0 ? "ascending" : "descending");
    render(latest);
  });
}
const filterForm = document.getElementById("filters");
filterForm.addEventListener("submit", (event) => event.preventDefault());
filterForm.addEventListener("input", () => {
  filters.search = document.getElementById("search").value;
  filters.status = document.getElementById("filter-status").value;
  filters.order = document.getElementById("filter-order").value;
  filters.tests = document.getElementById("show-tests").checked;
  render(latest);
});

document.getElementById("preview").addEventListener("click", async () => {
  try {
    const [p] = await api(`/api/studies/${id}/participants`, { method: "POST", body: { count: 1, test: true, label: "preview" } });
    window.open(p.url, "_blank", "noopener");
    toast(`Test participant #${p.id}: left out of the exports and the balance`);
    await refresh();
  } catch (err) { toast(errorText(err), true); }
});

document.getElementById("delete-tests").addEventListener("click", async () => {
  const n = latest.participants.filter((p) => p.is_test).length;
  if (!window.confirm(`Delete all ${n} test participants and everything they answered? This cannot be undone.`)) return;
  try {
    const result = await api(`/api/studies/${id}/test-participants`, { method: "DELETE" });
    toast(`${result.deleted.length} test participant${result.deleted.length === 1 ? "" : "s"} deleted`);
    await refresh();
  } catch (err) { toast(errorText(err), true); }
});

// -- actions ------------------------------------------------------------------------------
const form = document.getElementById("add-participants");
const addError = document.getElementById("add-error");
form.addEventListener("submit", async (event) => {
  event.preventDefault();
  addError.hidden = true;
  const count = Number(form.elements.count.value);
  const label = form.elements.label.value.trim() || null;
  try {
    const created = await api(`/api/studies/${id}/participants`,
      { method: "POST", body: { count, label } });
    const list = document.getElementById("new-links-list");
    list.replaceChildren(...created.map((p) => el("li", {},
      el("span", {}, `#${p.id} (${p.condition_order.join(" › ")}) `),
      el("code", { class: "link" }, p.url), " ",
      el("button", { type: "button", class: "small", onclick: () => copy(p.url) }, "Copy"))));
    if (created.length > 1) {
      list.append(el("li", {}, el("button", { type: "button", class: "small",
        onclick: () => copy(created.map((p) => p.url).join("\n")) }, "Copy all links")));
    }
    document.getElementById("new-links").hidden = false;
    toast(`${created.length} participant link${created.length > 1 ? "s" : ""} created`);
    await refresh();
  } catch (err) {
    addError.textContent = errorText(err);
    addError.hidden = false;
  }
});

document.getElementById("close-study").addEventListener("click", async () => {
  if (!window.confirm("Close the study to new participants? Existing ones can finish.")) return;
  try {
    await api(`/api/studies/${id}/close`, { method: "POST" });
    toast("The study is closed to new participants");
    await refresh();
  } catch (err) { toast(errorText(err), true); }
});
