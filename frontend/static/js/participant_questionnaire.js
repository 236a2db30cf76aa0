// A questionnaire page: the items of the step (NASA-TLX, RoSAS, trust, alignment, format
// ratings, weighted-TLX pairs, closing, demographics, the protocol's own ...). A scale or likert
// item is a row of radio buttons (up to 11 points; two labelled choices for a pair or a
// yes/no), a slider (and a finer scale, e.g. 0-100 in steps of 5) a range input, a choice a
// list of radio buttons, a multi of checkboxes, a number a number box (the number keyboard on
// phones), a text a text box with a character counter. Every required item must be answered
// before the page is sent; an optional one left empty is left out. What is ticked is kept in the
// browser until the page is sent, so a reload keeps it. The closing comparison shows each
// session's run again, as a small replaying picture beside that session's questions.

import { el } from "./dom.js";
import { RolloutPlayer } from "./participant_player.js";
import { clearDraft, loadDraft, saveDraft } from "./participant_store.js";
import { formatNumber, slot, t } from "./participant_util.js";

const MAX_RADIO_POINTS = 11;

function number(value) {
  return Number.isInteger(value) ? String(value) : String(Number(value.toFixed(6)));
}

function points(item) {
  const n = Math.round((item.max - item.min) / item.step);
  return Array.from({ length: n + 1 }, (_, k) => item.min + k * item.step);
}

export function renderQuestionnaire(ctx, container) {
  const { step } = ctx;
  const q = step.questionnaire;
  const page = ctx.template("tpl-questionnaire");
  slot(page, "eyebrow").textContent = step.after_consent ? t("before_you_start") :
    step.phase === "training" ? t("about_practice") :
    step.phase === "closing" ? t("last_questions") : ctx.sessionLabel(step.condition);
  slot(page, "title").textContent = q.title;
  const instructions = slot(page, "instructions");
  instructions.textContent = q.instructions ||
    (q.items.length > 1 ? t("answer_every") : "");
  instructions.hidden = !instructions.textContent;
  const list = slot(page, "items");
  const errors = slot(page, "errors");
  const draft = loadDraft(ctx.url, step.step_id);
  const keep = () => saveDraft(ctx.url, step.step_id, Object.fromEntries(items
    .map((row) => [row.id, row.value()]).filter(([, v]) => v !== null)));
  const items = q.items.map((item, i) => renderItem(item, i, q.items.length, keep));
  for (const row of items) if (row.id in draft) row.set(draft[row.id]);
  const players = [];
  const groups = sessionGroups(ctx, step, items, players);
  for (const row of items) {
    const group = groups.get(row.id);
    if (group && !group.element.parentNode) list.append(group.element); // at its first item
    (group ? group.items : list).append(row.element);
  }
  const form = slot(page, "form");
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    const missing = items.filter((row) => row.required && row.value() === null);
    items.forEach((row) => row.setError(missing.includes(row) ?
      t("choose_answer") : null));
    if (missing.length) {
      errors.textContent = missing.length === 1 ? t("one_unanswered") :
        t("n_unanswered", { n: missing.length });
      missing[0].focus();
      return;
    }
    errors.textContent = "";
    clearDraft(ctx.url, step.step_id);
    ctx.submit({ answers: Object.fromEntries(items.map((row) => [row.id, row.value()])
      .filter(([, value]) => value !== null)) });
  });
  container.append(page);
  return {
    players,
    destroy: () => players.forEach((player) => player.stop()),
    onInvalid(detail) { // the server refused an item (422): say which
      let first = null;
      for (const problem of detail) {
        const id = String(problem.field || "").replace(/^answers\./, "");
        const row = items.find((r) => r.id === id);
        if (row) {
          row.setError(problem.msg);
          first = first || row;
        }
      }
      if (!first) return false;
      errors.textContent = t("some_refused");
      first.focus();
      return true;
    },
  };
}

// The closing comparison: the items of each session (ids "<condition>_...") beside a small
// player of that session's run. Returns the group of each such item's id.
function sessionGroups(ctx, step, items, players) {
  const groups = new Map();
  const names = Object.keys(step.rollouts || {});
  // "afs_random_states_speed" is a question about afs_random_states, not about afs.
  const owner = (id) => names.filter((c) => id.startsWith(`${c}_`))
    .sort((x, y) => y.length - x.length)[0];
  for (const [condition, rollout] of Object.entries(step.rollouts || {})) {
    const mine = items.filter((row) => owner(row.id) === condition);
    if (!mine.length) continue;
    const name = (ctx.page.sessions || {})[condition] || t("this_session");
    const player = new RolloutPlayer(ctx.scene, rollout, { controls: false,
      label: t("session_learned", { session: name }) });
    player.element.append(el("figcaption", {}, t("session_learned", { session: name })));
    players.push(player);
    const list = el("ol", { class: "items session-items" });
    const element = el("li", { class: "session-group", "data-condition": condition },
      player.element, list);
    const group = { element, items: list };
    for (const row of mine) groups.set(row.id, group);
  }
  const reduce = window.matchMedia("(prefers-reduced-motion: reduce)").matches;
  if (!reduce) players.forEach((player) => player.play());
  return groups;
}

const TYPED = { choice: renderChoice, multi: renderChoice, number: renderNumber,
  text: renderText };

function renderItem(item, index, count, onChange) {
  const base = `item-${item.id}`;
  const prefix = count > 1 ? `${index + 1}. ` : "";
  if (TYPED[item.type]) return TYPED[item.type](item, prefix, base, onChange);
  const values = points(item);
  const [low, high] = item.anchors || [null, null];
  const fieldset = el("fieldset", { class: "item", id: base,
    "aria-describedby": `${base}-error` });
  fieldset.append(el("legend", { class: "item-text" }, prefix + item.text));
  const error = el("p", { class: "item-error", id: `${base}-error` });
  let read;
  let focusFirst;
  let set;
  if (item.type !== "slider" && values.length <= MAX_RADIO_POINTS) {
    const binary = values.length === 2 && item.anchors;
    const scale = el("div", { class: `scale${binary ? " scale-binary" : ""}${values.length > 9 ?
      " scale-long" : ""}`,
      style: `--points: ${values.length}` });
    values.forEach((value, k) => {
      const input = el("input", { type: "radio", name: item.id, value: number(value),
        id: `${base}-${k}` });
      let text = formatNumber(value);
      if (binary) text = item.anchors[k];
      else if (item.anchors && k === 0) input.setAttribute("aria-label", `${text}, ${low}`);
      else if (item.anchors && k === values.length - 1) {
        input.setAttribute("aria-label", `${text}, ${high}`);
      }
      input.addEventListener("change", () => { setError(null); onChange(); });
      scale.append(el("label", { class: "scale-point", for: input.id }, input,
        el("span", { class: "scale-value" }, text)));
    });
    fieldset.append(scale);
    if (item.anchors && !binary) {
      fieldset.append(el("div", { class: "anchors", "aria-hidden": "true" },
        el("span", { text: low }), el("span", { text: high })));
    }
    read = () => {
      const checked = fieldset.querySelector("input:checked");
      return checked ? Number(checked.value) : null;
    };
    focusFirst = () => (fieldset.querySelector("input:checked") ||
      fieldset.querySelector("input")).focus();
    set = (value) => {
      const input = fieldset.querySelector(`input[value="${number(Number(value))}"]`);
      if (input) input.checked = true;
    };
  } else {
    const middle = values[Math.floor(values.length / 2)];
    const output = el("output", { class: "slider-value is-unset", for: `${base}-range` },
      t("slider_unset"));
    const input = el("input", { type: "range", min: item.min, max: item.max, step: item.step,
      value: number(middle), id: `${base}-range`, class: "slider is-unset",
      "aria-label": item.anchors ? t("slider_range", { text: item.text, low, high }) : item.text,
      "aria-valuetext": t("slider_unset_value") });
    let touched = false;
    const mark = (save = true) => {
      touched = true;
      input.classList.remove("is-unset");
      output.classList.remove("is-unset");
      output.textContent = t("your_answer_value", { value: formatNumber(Number(input.value)) });
      input.setAttribute("aria-valuetext", formatNumber(Number(input.value)));
      setError(null);
      if (save) onChange();
    };
    input.addEventListener("input", () => mark());
    input.addEventListener("change", () => mark());
    input.addEventListener("pointerup", () => mark());
    fieldset.append(el("div", { class: "slider-row" }, input), el("div", { class: "anchors",
      "aria-hidden": "true" }, el("span", { text: low || number(item.min) }),
    el("span", { text: high || number(item.max) })), output);
    read = () => (touched ? Number(input.value) : null);
    focusFirst = () => input.focus();
    set = (value) => {
      input.value = number(Number(value));
      mark(false);
    };
  }
  fieldset.append(error);
  function setError(message) {
    error.textContent = message || "";
    fieldset.classList.toggle("is-invalid", Boolean(message));
    if (message) fieldset.setAttribute("aria-invalid", "true");
    else fieldset.removeAttribute("aria-invalid");
  }
  return { id: item.id, element: el("li", {}, fieldset), value: read, setError,
    focus: focusFirst, set, required: item.required !== false };
}

// The row of a typed item: its fieldset (legend: the question), the error line, and what the
// rest of the page needs of it.
function itemRow(item, prefix, base, control, read, set, focus, extra = []) {
  const fieldset = el("fieldset", { class: `item item-type-${item.type}`, id: base,
    "aria-describedby": `${base}-error` });
  const text = item.required === false ? t("item_optional", { text: item.text }) : item.text;
  const error = el("p", { class: "item-error", id: `${base}-error` });
  fieldset.append(el("legend", { class: "item-text" }, prefix + text), control,
    ...extra, error);
  function setError(message) {
    error.textContent = message || "";
    fieldset.classList.toggle("is-invalid", Boolean(message));
    if (message) fieldset.setAttribute("aria-invalid", "true");
    else fieldset.removeAttribute("aria-invalid");
  }
  return { id: item.id, element: el("li", {}, fieldset), value: read, setError, focus, set,
    required: item.required !== false };
}

// choice (radio buttons: one option's text) and multi (checkboxes: a list of option texts).
function renderChoice(item, prefix, base, onChange) {
  const multi = item.type === "multi";
  const list = el("div", { class: "options" });
  item.options.forEach((option, k) => {
    const input = el("input", { type: multi ? "checkbox" : "radio", name: item.id,
      value: option, id: `${base}-${k}` });
    input.addEventListener("change", () => { row.setError(null); onChange(); });
    list.append(el("label", { class: "option", for: input.id }, input,
      el("span", {}, option)));
  });
  const inputs = () => [...list.querySelectorAll("input")];
  const read = () => {
    const ticked = inputs().filter((i) => i.checked).map((i) => i.value);
    if (multi) return ticked;
    return ticked.length ? ticked[0] : null;
  };
  const set = (value) => {
    const chosen = multi ? value : [value];
    for (const input of inputs()) input.checked = chosen.includes(input.value);
  };
  const focus = () => (list.querySelector("input:checked") || inputs()[0]).focus();
  const row = itemRow(item, prefix, base, list, read, set, focus);
  return row;
}

function renderNumber(item, prefix, base, onChange) {
  const whole = item.step === 1;
  const input = el("input", { type: "number", id: `${base}-input`, class: "number-input",
    inputmode: whole ? "numeric" : "decimal", step: whole ? "1" : "any" });
  if (item.min !== null && item.min !== undefined) input.min = String(item.min);
  if (item.max !== null && item.max !== undefined) input.max = String(item.max);
  const label = el("label", { for: input.id, class: "visually-hidden" }, item.text);
  input.addEventListener("input", () => { row.setError(null); onChange(); });
  const read = () => (input.value.trim() === "" || Number.isNaN(input.valueAsNumber) ? null :
    input.valueAsNumber);
  const set = (value) => { input.value = String(value); };
  const row = itemRow(item, prefix, base, el("div", { class: "number-row" }, label, input),
    read, set, () => input.focus());
  return row;
}

function renderText(item, prefix, base, onChange) {
  const oneLine = item.lines === 1;
  const max = item.max_length || 1000;
  const input = el(oneLine ? "input" : "textarea", { id: `${base}-input`, class: "text-input",
    maxlength: String(max), "aria-describedby": `${base}-count` });
  if (oneLine) input.type = "text";
  else input.rows = item.lines || 4;
  const label = el("label", { for: input.id, class: "visually-hidden" }, item.text);
  const counter = el("p", { class: "char-count", id: `${base}-count` });
  const count = () => {
    counter.textContent = t("char_count", { n: formatNumber(input.value.length),
      max: formatNumber(max) });
  };
  count();
  input.addEventListener("input", () => { count(); row.setError(null); onChange(); });
  const read = () => (input.value.trim() === "" ? null : input.value);
  const set = (value) => { input.value = String(value); count(); };
  const row = itemRow(item, prefix, base, el("div", { class: "text-row" }, label, input),
    read, set, () => input.focus(), [counter]);
  return row;
}
