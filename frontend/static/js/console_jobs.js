/* Reports and large exports as jobs (the jobs API): start one, show how far it is, hand over
 * its file. The host's report process computes the job; the page only follows it. */
import { api } from "./console.js";
import { el } from "./dom.js";

const POLL_MS = 400;

/* A progress bar for a job (hidden until a job runs). */
export function jobBar() {
  const bar = el("div", { class: "progress job-progress", role: "progressbar", hidden: true },
    el("div", { class: "progress-fill", style: "width: 0%" }),
    el("span", { class: "progress-text" }, ""));
  bar.setAttribute("aria-valuemin", "0");
  bar.setAttribute("aria-valuemax", "100");
  return bar;
}

function show(bar, job) {
  const pct = Math.round(100 * job.progress);
  bar.hidden = false;
  bar.setAttribute("aria-valuenow", String(pct));
  bar.dataset.status = job.status;
  bar.querySelector(".progress-fill").style.width = `${pct}%`;
  bar.querySelector(".progress-text").textContent =
    job.status === "queued" ? "waiting…" : `${pct} % · ${job.message}`;
}

/* Start a job of ``body.kind`` for the study and follow it; resolves with the finished job,
 * rejects with its reason if it failed. */
export async function runJob(studyId, body, bar) {
  let job = await api(`/api/studies/${studyId}/jobs`, { method: "POST", body });
  while (job.status === "queued" || job.status === "running") {
    show(bar, job);
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
    job = await api(`/api/jobs/${job.id}`);
  }
  show(bar, job);
  if (job.status === "failed") throw new Error(job.error || "the job failed");
  return job;
}

/* Download a finished job's file. */
export function download(job) {
  const link = el("a", { href: job.result_url, download: job.filename, hidden: true });
  document.body.append(link);
  link.click();
  link.remove();
}

/* The options of a job from a page's query string (the inclusion, a post hoc method). */
export function jobOptions(params) {
  const options = new URLSearchParams(params);
  const body = { include_withdrawn: options.get("include_withdrawn") === "true",
                 include_test: options.get("include_test") === "true" };
  if (options.get("posthoc")) body.posthoc = options.get("posthoc");
  return body;
}
