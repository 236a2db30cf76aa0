/* Participant page: preference model, training, and per condition the queries asked, the
 * format utilities across iterations, and the learned NSE labels beside the true ones. */
import { el, svg } from "./dom.js";
import { Grid } from "./grid.js";
import {
  ago, api, cellText, copy, dateTime, niceTicks, num, pageData, poll, statusActions,
} from "./console.js";

const { study_id: studyId, participant_id: pid } = pageData();
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];
const LABEL_COLORS = { 0: "#e8f5e9", 1: "#ffe0a3", 2: "#f28b82" };
let formatColor = {};
let lastKey = null;

function answerText(q) {
  if (q.skipped) return "skipped";
  const a = q.answer || {};
  if ("approve" in a) return a.approve ? "approve" : "reject";
  if ("label" in a) return a.label;
  if ("preferred" in a) return `prefers ${a.preferred}`;
  if ("accept" in a) return "accept";
  if ("correction" in a) return `correct to ${a.correction}` + (a.severity ? ` (${a.severity})` : "");
  if ("demonstration" in a) return `shows ${a.demonstration}`;
  return JSON.stringify(a);
}

function queryTable(queries, withIteration) {
  const head = ["Step", ...(withIteration ? ["t"] : []), "Format", "Cell", "Robot's action",
    "Options", "Answer", "Labels", "Response time"];
  return el("table", { class: "data compact queries" },
    el("thead", {}, el("tr", {}, head.map((h) => el("th", {}, h)))),
    el("tbody", {}, queries.map((q) => el("tr", { class: q.skipped ? "muted" : "" },
      el("td", {}, q.step_id), ...(withIteration ? [el("td", {}, q.iteration ?? "")] : []),
      el("td", {}, q.format), el("td", {}, cellText(q.cell)),
      el("td", {}, q.robot_action || "–"), el("td", {}, q.options.join(" ")),
      el("td", {}, answerText(q)),
      el("td", {}, q.labels.map((l) => `${l[1]}: ${l[2]}`).join(", ")),
      el("td", {}, q.response_time_s === null ? "–" : `${num(q.response_time_s, 1)} s`)))));
}

/* Utility of every format at each iteration (Eq. 4), as the paper's figure, with its legend
 * below the plot (never cut). Untried formats have a very large utility (V_f C(f) is clamped at
 * epsilon), so a wide range is drawn on a log(1 + U) axis; ticks are round numbers. */
function utilityPlot(iterations, formats) {
  const W = 600, H = 240, L = 58, R = 16, T = 16, B = 36;
  const points = iterations.filter((it) => Object.keys(it.utilities).length);
  if (!points.length) return el("p", { class: "hint" }, "No iterations yet.");
  const values = points.flatMap((it) => Object.values(it.utilities)).filter(Number.isFinite);
  const lo0 = Math.min(0, ...values), hi0 = Math.max(...values, 1e-9);
  const logScale = lo0 >= 0 && hi0 > 50;
  const f = logScale ? (u) => Math.log10(1 + u) : (u) => u;
  const ticks = logScale
    ? [0, ...Array.from({ length: Math.ceil(Math.log10(hi0)) + 1 }, (_, i) => 10 ** i)]
    : niceTicks(lo0, hi0, 5);
  let lo = f(Math.min(lo0, ticks[0])), hi = f(Math.max(hi0, ticks[ticks.length - 1]));
  if (hi === lo) hi = lo + 1;
  const tMax = Math.max(...points.map((it) => it.t), 2);
  const x = (t) => L + (W - L - R) * (t - 1) / (tMax - 1);
  const y = (u) => T + (H - T - B) * (1 - (f(u) - lo) / (hi - lo));
  const label = (u) => (Math.abs(u) < 1e-9 ? "0" : Math.abs(u) >= 1000 ? u.toExponential(1)
    : Number(u.toPrecision(3)).toString());
  const tickLabel = (u) => (u >= 1e4 ? `1e${Math.round(Math.log10(u))}` : String(u));
  const g = [];
  for (const u of ticks) {
    g.push(svg("line", { x1: L, x2: W - R, y1: y(u), y2: y(u), class: "gridline" }));
    g.push(svg("text", { x: L - 6, y: y(u) + 4, "text-anchor": "end", class: "tick" }, tickLabel(u)));
  }
  for (const it of points) {
    g.push(svg("text", { x: x(it.t), y: H - B + 16, "text-anchor": "middle", class: "tick" }, it.t));
  }
  g.push(svg("text", { x: (L + W - R) / 2, y: H - 4, "text-anchor": "middle", class: "axis" }, "iteration t"));
  const yLabel = logScale ? "utility U(f), log scale" : "utility U(f)";
  g.push(svg("text", { x: 12, y: (T + H - B) / 2, transform: `rotate(-90 12 ${(T + H - B) / 2})`, "text-anchor": "middle", class: "axis" }, yLabel));
  for (const fmt of formats) {
    const pts = points.filter((it) => Number.isFinite(it.utilities[fmt.id]))
      .map((it) => `${x(it.t)},${y(it.utilities[fmt.id])}`);
    if (pts.length) g.push(svg("polyline", { points: pts.join(" "), fill: "none", stroke: formatColor[fmt.id], "stroke-width": 2 }));
  }
  for (const it of points) {  // the chosen format f* of each round
    const u = it.utilities[it.format];
    if (!Number.isFinite(u)) continue;
    g.push(svg("circle", { cx: x(it.t), cy: y(u), r: 4.5, fill: it.received ? formatColor[it.format] : "#fff", stroke: formatColor[it.format], "stroke-width": 2 },
      svg("title", {}, `t=${it.t}: asked in ${it.format}${it.received ? "" : " (no feedback)"}, U = ${label(u)}`)));
  }
  const legend = el("ul", { class: "plot-legend" },
    formats.map((fmt) => el("li", {}, el("span", { class: "swatch", style: `background:${formatColor[fmt.id]}` }), fmt.title)),
    el("li", {}, el("span", { class: "dot filled" }), "format asked, answered"),
    el("li", {}, el("span", { class: "dot" }), "format asked, no answer"));
  return el("figure", { class: "plot-figure" },
    svg("svg", { viewBox: `0 0 ${W} ${H}`, class: "plot", role: "img", "aria-label": "format utilities" }, g),
    legend);
}

/* One layer of NSE labels as a grid picture (the grid renderer's); the rollout path drawn over
 * it. A label's name is the server's (``domain.label_names``). */
function gridPicture(layer, domain, rollout, title) {
  const grid = new Grid(domain.width, domain.height, { size: 34, pad: 1 });
  const names = domain.label_names;
  const g = [];
  layer.cells.forEach((row, y) => row.forEach((v, x) => {
    const wall = domain.walls[y][x];
    g.push(grid.cellRect([x, y], { class: "cell",
      fill: wall ? "#555" : v === null ? "#fafafa" : LABEL_COLORS[v] }, 0,
    svg("title", {}, `${cellText([x, y])}: ${wall ? "wall" : v === null ? "–" : names[v]}`)));
  }));
  for (const m of domain.marks) {
    g.push(grid.label(m.cell, m.text.length > 6 ? m.text.slice(0, 6) : m.text,
      { class: `mark ${m.kind}` }));
  }
  if (domain.start) {
    const [sx, sy] = grid.corner(domain.start);
    g.push(svg("circle", { cx: sx + 6, cy: sy + 6, r: 4, class: "start" }));
  }
  if (rollout && rollout.length > 1) g.push(grid.path(rollout, { class: "rollout" }));
  const [, , w, h] = grid.viewBox.split(" ");
  return el("figure", { class: "grid-figure" },
    grid.picture({ width: w, height: h, role: "img", "aria-label": title }, g),
    el("figcaption", {}, title));
}

function conditionSection(c, data) {
  const children = [el("h2", {}, `Condition ${c.position + 1}: ${c.name} `,
    el("span", { class: `badge ${c.status.replace(" ", "-")}` }, c.status))];
  children.push(el("p", { class: "hint" }, `Strategy ${c.strategy}, budget ${c.budget}.`));
  if (c.result) {
    const r = c.result;
    children.push(el("dl", { class: "result" },
      el("dt", {}, "NSE penalty (learned policy, true NSEs)"), el("dd", { class: "big" }, num(r.nse_penalty)),
      el("dt", {}, "Mild / severe NSEs per episode"), el("dd", {}, `${num(r.mild_nse)} / ${num(r.severe_nse)}`),
      el("dt", {}, "Task cost"), el("dd", {}, num(r.task_cost)),
      el("dt", {}, "Budget used"), el("dd", {}, `${num(r.budget_used, 0)} of ${c.budget}`),
      el("dt", {}, "Iterations / queries"), el("dd", {}, `${r.iterations} / ${r.queries}`)));
  }
  if (c.iterations.length) {
    children.push(el("h3", {}, "Format utility across iterations"), utilityPlot(c.iterations, data.formats));
    children.push(el("details", {}, el("summary", {}, `${c.iterations.length} iterations`),
      el("table", { class: "data compact" },
        el("thead", {}, el("tr", {}, ["t", "Format f*", "Feedback", "Critical states", "Budget left", "V_f*"].map((h) => el("th", {}, h)))),
        el("tbody", {}, c.iterations.map((it) => el("tr", {},
          el("td", {}, it.t), el("td", {}, it.format), el("td", {}, it.received ? "yes" : "none"),
          el("td", { class: "wrap" }, it.states.map(cellText).join("; ")),
          el("td", {}, num(it.budget, 1)), el("td", {}, num(it.kl_omega, 3))))))));
  }
  if (c.picture) {
    const pic = c.picture;
    const figures = [];
    pic.true.forEach((layer, i) => {
      figures.push(el("div", { class: "grid-pair" },
        gridPicture(layer, data.domain, null, `True NSEs, ${layer.title}`),
        gridPicture(pic.learned[i], data.domain, pic.rollout, `Learned, ${layer.title}` + (pic.rollout ? " (line: learned policy's rollout)" : ""))));
    });
    children.push(el("h3", {}, "Learned NSE penalty beside the true one"),
      el("p", { class: "hint" }, `Learned labels match the true ones on ${num(100 * pic.accuracy, 1)} % of (state, action) pairs` +
        (c.result ? `; learned policy's NSE penalty ${num(c.result.nse_penalty)}.` : "; learning is still running.")),
      el("div", { class: "legend-row" }, data.domain.label_names.map((n, i) => el("span", { class: "swatch-label" },
        el("span", { class: "swatch", style: `background:${LABEL_COLORS[i]}` }), n))),
      el("div", { class: "grids" }, figures));
  }
  children.push(el("h3", {}, `Queries asked (${c.queries.length})`),
    c.queries.length ? queryTable(c.queries, true) : el("p", { class: "hint" }, "None yet."));
  return el("section", { class: "card condition", dataset: { condition: c.name } }, children);
}

function render(data) {
  formatColor = Object.fromEntries(data.formats.map((f, i) => [f.id, COLORS[i % COLORS.length]]));
  const p = data.participant;
  document.getElementById("summary").replaceChildren(
    el("dl", { class: "settings" },
      el("dt", {}, "Status"), el("dd", {}, el("span", { class: `badge ${p.status}` }, p.status)),
      el("dt", {}, "External ID"), el("dd", {}, p.external_id ? el("code", {}, p.external_id) : "–",
        p.is_test ? el("span", { class: "badge test" }, "test participant") : ""),
      el("dt", {}, "Label"), el("dd", {}, p.label || "–"),
      el("dt", {}, "Condition order"), el("dd", {}, p.order.join(" › ")),
      el("dt", {}, "Now"), el("dd", { id: "now" }, `${p.phase}${p.condition ? " · " + p.condition : ""} · ${p.kind} (step ${p.progress.done + 1}, about ${p.progress.total} in all)`),
      el("dt", {}, "Created"), el("dd", {}, dateTime(p.created_at)),
      el("dt", {}, "Last activity"), el("dd", {}, ago(p.last_activity_at)),
      el("dt", {}, "Link"), el("dd", {}, el("code", { class: "link" }, p.url), " ",
        el("button", { type: "button", class: "small", onclick: () => copy(p.url) }, "Copy"))));
  document.getElementById("participant-actions").replaceChildren(
    ...statusActions(studyId, p, (deleted) => deleted
      ? location.assign(`/console/studies/${studyId}`) : refresh(true)));
  document.querySelector("#preferences tbody").replaceChildren(...(data.preferences.length
    ? data.preferences.map((x) => el("tr", {}, el("td", {}, x.title), el("td", {}, num(x.psi)),
        el("td", {}, num(x.cost, 1)), el("td", {}, num(x.beta, 2)), el("td", {}, x.source)))
    : [el("tr", {}, el("td", { colspan: 5, class: "hint" }, "Not estimated yet (after the training phase)."))]));
  const answered = data.training.filter((q) => !q.skipped).length;
  document.getElementById("training").replaceChildren(data.training.length
    ? el("details", {}, el("summary", {}, `${data.training.length} practice queries, ${answered} answered`),
        queryTable(data.training, false))
    : el("p", { class: "hint" }, "No practice answers yet."));
  document.getElementById("conditions").replaceChildren(...data.conditions.map((c) => conditionSection(c, data)));
}

async function refresh(force = false) {
  const data = await api(`/api/studies/${studyId}/participants/${pid}`);
  const p = data.participant;
  // Re-render only when something changed (keeps open <details> and scroll position).
  const key = `${p.status}/${p.progress.done}`;
  if (force || key !== lastKey) { render(data); lastKey = key; }
  document.getElementById("updated").textContent = new Date().toLocaleTimeString();
}
poll(refresh, 4000);
