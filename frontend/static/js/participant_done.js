// The end: how the session ended (the step's words for its outcome), the recruitment
// platform's completion code, and its completion link (the
// page follows it by itself after the protocol's delay) when the protocol gives them.

import { slot, t } from "./participant_util.js";

export function renderDone(ctx, container) {
  const page = ctx.template("tpl-done");
  const { completion_url: url, completion_code: code, redirect_after_seconds: delay } = ctx.step;
  if (ctx.step.message) slot(page, "message").textContent = ctx.step.message;
  if (ctx.step.outcome && ctx.step.outcome !== "completed") {
    const title = slot(page, "title");
    title.textContent = title.dataset.ended;
  }
  if (code) {
    slot(page, "code-line").hidden = false;
    slot(page, "code").textContent = code;
  }
  if (url) {
    slot(page, "completion").hidden = false;
    slot(page, "completion-link").href = url;
    slot(page, "close").hidden = true;
    if (delay !== null && delay !== undefined) {
      const note = slot(page, "redirect");
      note.hidden = false;
      let left = Math.ceil(delay);
      const tell = () => { note.textContent = t("redirect_in", { seconds: left }); };
      tell();
      const timer = setInterval(() => {
        left -= 1;
        if (left > 0) { tell(); return; }
        clearInterval(timer);
        note.textContent = t("redirecting");
        window.location.assign(url);
      }, 1000);
    }
  }
  container.append(page);
}
