/* Studies page: the protocols (edit one as a template, preview it, create a study from it) and
 * the studies. */
import { el } from "./dom.js";
import { api, dateTime, errorText, pageData, poll } from "./console.js";

const data = pageData();
const error = document.getElementById("create-error");
const showPreviews = document.getElementById("show-previews");
let studies = data.studies;

function fail(err) {
  error.textContent = errorText(err);
  error.hidden = false;
}

async function createStudy(protocol) {
  error.hidden = true;
  try {
    const study = await api("/api/studies", { method: "POST", body: { protocol } });
    location.assign(`/console/studies/${study.id}`);
  } catch (err) { fail(err); }
}

async function preview(protocol) {
  error.hidden = true;
  try {
    const result = await api(`/api/protocols/${encodeURIComponent(protocol)}/preview`, { method: "POST" });
    document.getElementById("preview-url").href = result.url;
    document.getElementById("preview-note").hidden = false;
    window.open(result.url, "_blank", "noopener");
  } catch (err) { fail(err); }
}

function renderProtocols(protocols) {
  document.querySelector("#protocols tbody").replaceChildren(...protocols.map((p) => el("tr",
    { dataset: { protocol: p.id } },
    el("td", {}, el("code", {}, p.id), " ", el("span", { class: `badge ${p.kind}` },
      p.kind === "shipped" ? "shipped" : `version ${p.version}`),
      p.based_on ? el("div", { class: "hint" }, `from ${p.based_on}`) : ""),
    el("td", { class: "wrap" }, p.error ? el("span", { class: "error" }, p.error) : p.title),
    el("td", {}, (p.conditions || []).join(", ")),
    el("td", { class: "wrap" }, (p.formats || []).join(", ")),
    el("td", { class: "actions-cell" }, p.error ? "" : [
      el("a", { class: "button small", href: `/console/protocols/new?from=${encodeURIComponent(p.id)}`,
        dataset: { action: "edit" } }, p.kind === "shipped" ? "New from template" : "Edit"),
      el("button", { type: "button", class: "small", onclick: () => preview(p.id), dataset: { action: "preview" } }, "Preview"),
      el("button", { type: "button", class: "small primary", onclick: () => createStudy(p.id), dataset: { action: "create" } }, "Create study"),
    ]))));
}

function renderStudies() {
  const shown = studies.filter((s) => showPreviews.checked || !s.is_preview);
  document.querySelector("#studies tbody").replaceChildren(...shown.map((s) => el("tr", { dataset: { study: s.id } },
    el("td", {}, el("a", { href: `/console/studies/${s.id}` }, `Study ${s.id}`)),
    el("td", {}, el("code", {}, s.protocol)), el("td", {}, s.title), el("td", {}, s.participants),
    el("td", {}, s.completed), el("td", {}, dateTime(s.created_at)),
    el("td", {}, el("span", { class: `badge ${s.is_preview ? "preview" : s.closed ? "closed" : "open"}` },
      s.is_preview ? "preview" : s.closed ? "closed" : "open")))));
  document.getElementById("no-studies").hidden = shown.length > 0;
}

renderProtocols(data.protocols);
renderStudies();
showPreviews.addEventListener("change", renderStudies);
poll(async () => { studies = await api("/api/studies"); renderStudies(); }, 10000);
