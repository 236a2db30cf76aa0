/* Protocol editor: the protocol as YAML with line numbers, its problems marked at their lines,
 * saved as a new version; then a preview as a test participant or a study created from it. */
import { el } from "./dom.js";
import { api, errorText, pageData, toast } from "./console.js";

const data = pageData();
const source = document.getElementById("source");
const gutter = document.getElementById("gutter");
const marks = document.getElementById("marks");
const problemsList = document.getElementById("problems");
const status = document.getElementById("status");
let current = data.protocol;   // the protocol the text started from
let saved = null;              // the version saved last
let lineProblems = new Map();  // line -> messages
let pristine = "";

// -- the text and its lines -------------------------------------------------------------------
function lineCount() { return source.value.split("\n").length; }

function drawLines() {
  const n = lineCount();
  gutter.replaceChildren(...Array.from({ length: n }, (_, i) => el("div", {
    class: lineProblems.has(i + 1) ? "line bad" : "line",
    title: lineProblems.has(i + 1) ? lineProblems.get(i + 1).join("\n") : null,
    dataset: { line: i + 1 } }, i + 1)));
  marks.replaceChildren(...Array.from({ length: n }, (_, i) => el("div", {
    class: lineProblems.has(i + 1) ? "mark bad" : "mark" }, "\u00a0")));
  syncScroll();
}

function syncScroll() {
  gutter.scrollTop = source.scrollTop;
  marks.style.transform = `translate(${-source.scrollLeft}px, ${-source.scrollTop}px)`;
}

function goToLine(line) {
  const lines = source.value.split("\n");
  const start = lines.slice(0, line - 1).reduce((n, l) => n + l.length + 1, 0);
  source.focus();
  source.setSelectionRange(start, start + (lines[line - 1] || "").length);
  const height = parseFloat(getComputedStyle(source).lineHeight) || 18;
  source.scrollTop = Math.max(0, (line - 5) * height);
  syncScroll();
}

function setText(text, protocol) {
  source.value = text;
  pristine = text;
  current = protocol;
  lineProblems = new Map();
  problemsList.hidden = true;
  document.getElementById("saved").hidden = true;
  document.getElementById("based-on").textContent = protocol.kind === "stored"
    ? `editing ${protocol.id}: saving makes version ${protocol.version + 1} or a new protocol if you change its id`
    : `a shipped protocol: give it your own id, then save`;
  drawLines();
}

// -- problems ---------------------------------------------------------------------------------
function showProblems(err) {
  lineProblems = new Map();
  const items = err.errors && err.errors.length ? err.errors : [{ field: "", msg: err.detail }];
  for (const e of items) {
    if (e.line) lineProblems.set(e.line, [...(lineProblems.get(e.line) || []), `${e.field}: ${e.msg}`]);
  }
  problemsList.replaceChildren(...items.map((e) => el("li", {},
    e.line ? el("button", { type: "button", class: "link-button", onclick: () => goToLine(e.line) },
      `line ${e.line}`) : "",
    e.line ? " · " : "", el("code", {}, !e.field || e.field === "body" ? "protocol" : e.field), " ", e.msg)));
  problemsList.hidden = false;
  status.textContent = `${items.length} problem${items.length === 1 ? "" : "s"}; nothing was saved.`;
  status.classList.add("error");
  drawLines();
}

function clearProblems(message) {
  lineProblems = new Map();
  problemsList.hidden = true;
  status.textContent = message;
  status.classList.remove("error");
  drawLines();
}

async function send(path) {
  try {
    return await api(path, { method: "POST", text: source.value });
  } catch (err) {
    if (err.status === 422 || err.status === 400 || err.status === 413) showProblems(err);
    else toast(errorText(err), true);
    return null;
  }
}

document.getElementById("check").addEventListener("click", async () => {
  const result = await send("/api/protocols/check");
  if (result) {
    clearProblems(`No problems: ${result.conditions.length} conditions (${result.conditions.join(", ")}), ` +
      `${result.condition_orders.length} condition orders, formats ${result.formats.join(", ")}.`);
  }
});

document.getElementById("save").addEventListener("click", async () => {
  const basedOn = current ? `?based_on=${encodeURIComponent(current.id)}` : "";
  const result = await send(`/api/protocols${basedOn}`);
  if (!result) return;
  saved = result;
  pristine = source.value;
  clearProblems(`Saved ${result.id}.`);
  document.getElementById("saved-id").textContent = result.id;
  document.getElementById("edit-again").href = `/console/protocols/new?from=${encodeURIComponent(result.id)}`;
  document.getElementById("saved").hidden = false;
  document.getElementById("preview-link").hidden = true;
  toast(`Saved as ${result.id}`);
});

document.getElementById("preview").addEventListener("click", async () => {
  try {
    const preview = await api(`/api/protocols/${saved.id}/preview`, { method: "POST" });
    const link = document.getElementById("preview-url");
    link.href = preview.url;
    document.getElementById("preview-link").hidden = false;
    window.open(preview.url, "_blank", "noopener");
  } catch (err) { toast(errorText(err), true); }
});

document.getElementById("create-study").addEventListener("click", async () => {
  try {
    const study = await api("/api/studies", { method: "POST", body: { protocol: saved.id } });
    location.assign(`/console/studies/${study.id}`);
  } catch (err) { toast(errorText(err), true); }
});

// -- templates --------------------------------------------------------------------------------
const select = document.getElementById("template");
async function fillTemplates() {
  const protocols = await api("/api/protocols");
  select.replaceChildren(...protocols.filter((p) => !p.error).map((p) => el("option",
    { value: p.id, selected: p.id === current.id },
    `${p.id}${p.kind === "shipped" ? " (shipped)" : ""} – ${p.title}`)));
}
document.getElementById("template-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  if (source.value !== pristine && !window.confirm("Discard your changes and load another protocol?")) return;
  try {
    const doc = await api(`/api/protocols/${encodeURIComponent(select.value)}`);
    setText(doc.text, doc);
    history.replaceState(null, "", `/console/protocols/new?from=${encodeURIComponent(doc.id)}`);
  } catch (err) { toast(errorText(err), true); }
});

// -- the reference panel ----------------------------------------------------------------------
function referenceList(title, items) {
  return [el("h3", {}, title), el("ul", { class: "reference-list" }, items.map((x) => el("li", {},
    el("code", {}, x.id), " ", x.text, x.where ? el("span", { class: "hint" }, ` (${x.where.join(", ")})`) : "")))];
}
const ref = data.reference;
document.getElementById("reference-lists").replaceChildren(
  ...referenceList("strategy", ref.strategies),
  ...referenceList("formats, fixed_format", ref.formats),
  ...referenceList("preferences.source", ref.preference_sources),
  ...referenceList("counterbalancing.scheme", ref.schemes),
  ...referenceList("questionnaires and where they go", ref.questionnaires),
  el("h3", {}, "completion"),
  el("p", { class: "hint" }, "code and url: the done page shows the code and sends the participant to url ",
    "after redirect_after_seconds (Prolific: https://app.prolific.com/submissions/complete?cc=<code>)."),
  el("h3", {}, "domain.name"), el("p", {}, ref.domains.map((d) => el("code", {}, d)).flatMap((c) => [c, " "])));

source.addEventListener("input", drawLines);
source.addEventListener("scroll", syncScroll);
source.addEventListener("keydown", (event) => {  // Tab indents (two spaces) instead of leaving
  if (event.key !== "Tab" || event.shiftKey) return;
  event.preventDefault();
  source.setRangeText("  ", source.selectionStart, source.selectionEnd, "end");
  drawLines();
});
window.addEventListener("beforeunload", (event) => {
  if (source.value !== pristine) event.preventDefault();
});
setText(current.text, current);
fillTemplates().catch((err) => toast(errorText(err), true));
