// The end: thanks, and the recruitment platform's completion link when the protocol gives one.

import { slot } from "./participant_util.js";

export function renderDone(ctx, container) {
  const page = ctx.template("tpl-done");
  const url = ctx.step.completion_url;
  if (url) {
    slot(page, "completion").hidden = false;
    slot(page, "completion-link").href = url;
    slot(page, "close").hidden = true;
  }
  container.append(page);
}
