// Consent: the protocol's consent text, a button to agree and one to decline (which ends the
// session as "no consent").

import { prose, slot } from "./participant_util.js";

export function renderConsent(ctx, container) {
  const page = ctx.template("tpl-consent");
  slot(page, "title").textContent = ctx.step.title;
  slot(page, "text").append(...prose(ctx.step.text));
  const agree = page.querySelector('[data-action="agree"]');
  agree.addEventListener("click", () => ctx.submit({ ack: true }));
  ctx.shortcut("Enter", agree);
  page.querySelector('[data-action="decline"]').addEventListener("click",
    () => ctx.submit({ decline: true }));
  container.append(page);
}
