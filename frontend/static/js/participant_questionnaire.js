// A questionnaire page: the items of the step (NASA-TLX, RoSAS, trust, alignment, format
// ratings, weighted-TLX pairs, closing ...), each as a row of radio buttons (up to 11 points;
// two labelled choices for a pair or a yes/no) or a slider (finer scales, e.g. 0-100 in steps of
// 5). Every item must be answered before the page is sent.

import { el, slot } from "./participant_util.js";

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
  slot(page, "eyebrow").textContent = step.phase === "training" ? "About the practice" :
    step.phase === "closing" ? "Last questions" : ctx.sessionLabel(step.condition);
  slot(page, "title").textContent = q.title;
  const instructions = slot(page, "instructions");
  instructions.textContent = q.instructions ||
    (q.items.length > 1 ? "Please answer every question." : "");
  instructions.hidden = !instructions.textContent;
  const list = slot(page, "items");
  const errors = slot(page, "errors");
  const items = q.items.map((item, i) => {
    const row = renderItem(item, i, q.items.length);
    list.append(row.element);
    return row;
  });
  const form = slot(page, "form");
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    const missing = items.filter((row) => row.value() === null);
    items.forEach((row) => row.setError(missing.includes(row) ?
      "Please choose an answer." : null));
    if (missing.length) {
      errors.textContent = missing.length === 1 ? "One question is not answered yet." :
        `${missing.length} questions are not answered yet.`;
      missing[0].focus();
      return;
    }
    errors.textContent = "";
    ctx.submit({ answers: Object.fromEntries(items.map((row) => [row.id, row.value()])) });
  });
  container.append(page);
  return {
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
      errors.textContent = "Some answers were not accepted; please check them.";
      first.focus();
      return true;
    },
  };
}

function renderItem(item, index, count) {
  const base = `item-${item.id}`;
  const values = points(item);
  const [low, high] = item.anchors || [null, null];
  const fieldset = el("fieldset", { class: "item", id: base,
    "aria-describedby": `${base}-error` });
  const prefix = count > 1 ? `${index + 1}. ` : "";
  fieldset.append(el("legend", { class: "item-text" }, prefix + item.text));
  const error = el("p", { class: "item-error", id: `${base}-error` });
  let read;
  let focusFirst;
  if (values.length <= MAX_RADIO_POINTS) {
    const binary = values.length === 2 && item.anchors;
    const scale = el("div", { class: `scale${binary ? " scale-binary" : ""}${values.length > 9 ?
      " scale-long" : ""}`,
      style: `--points: ${values.length}` });
    values.forEach((value, k) => {
      const input = el("input", { type: "radio", name: item.id, value: number(value),
        id: `${base}-${k}` });
      let text = number(value);
      if (binary) text = item.anchors[k];
      else if (item.anchors && k === 0) input.setAttribute("aria-label", `${text}, ${low}`);
      else if (item.anchors && k === values.length - 1) {
        input.setAttribute("aria-label", `${text}, ${high}`);
      }
      input.addEventListener("change", () => setError(null));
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
  } else {
    const middle = values[Math.floor(values.length / 2)];
    const output = el("output", { class: "slider-value is-unset", for: `${base}-range` },
      "Not answered yet: move the slider");
    const input = el("input", { type: "range", min: item.min, max: item.max, step: item.step,
      value: number(middle), id: `${base}-range`, class: "slider is-unset",
      "aria-label": `${item.text}${item.anchors ? ` (${low} to ${high})` : ""}`,
      "aria-valuetext": "not answered yet" });
    let touched = false;
    const mark = () => {
      touched = true;
      input.classList.remove("is-unset");
      output.classList.remove("is-unset");
      output.textContent = `Your answer: ${input.value}`;
      input.setAttribute("aria-valuetext", input.value);
      setError(null);
    };
    input.addEventListener("input", mark);
    input.addEventListener("change", mark);
    input.addEventListener("pointerup", mark);
    fieldset.append(el("div", { class: "slider-row" }, input), el("div", { class: "anchors",
      "aria-hidden": "true" }, el("span", { text: low || number(item.min) }),
    el("span", { text: high || number(item.max) })), output);
    read = () => (touched ? Number(input.value) : null);
    focusFirst = () => input.focus();
  }
  fieldset.append(error);
  function setError(message) {
    error.textContent = message || "";
    fieldset.classList.toggle("is-invalid", Boolean(message));
    if (message) fieldset.setAttribute("aria-invalid", "true");
    else fieldset.removeAttribute("aria-invalid");
  }
  return { id: item.id, element: el("li", {}, fieldset), value: read, setError,
    focus: focusFirst };
}
