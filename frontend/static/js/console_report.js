/* Report page: run the analysis with the chosen post hoc method and inclusion (a job of the
 * host's report process, its progress shown), and show the report the server wrote; the
 * downloads are jobs with the same options. */
import { api, errorText, pageData } from "./console.js";
import { download, jobBar, jobOptions, runJob } from "./console_jobs.js";

const { study_id: id } = pageData();
const status = document.getElementById("status");
const report = document.getElementById("report");
const button = document.getElementById("rerun");
const form = document.getElementById("options");
const bar = jobBar();
status.before(bar);

// The options start from the page's address (the study page links here with its inclusion).
const initial = new URLSearchParams(location.search);
for (const name of ["include_withdrawn", "include_test"]) {
  form.elements[name].checked = initial.get(name) === "true";
}
if (initial.get("posthoc")) form.elements.posthoc.value = initial.get("posthoc");

function query() {
  const params = new URLSearchParams({ posthoc: form.elements.posthoc.value });
  for (const name of ["include_withdrawn", "include_test"]) {
    if (form.elements[name].checked) params.set(name, "true");
  }
  return params.toString();
}

async function run() {
  status.textContent = "Computing…";
  button.disabled = true;
  const params = query();
  document.getElementById("download-html").href = `/api/studies/${id}/report.html?${params}`;
  document.getElementById("download-zip").href = `/api/studies/${id}/report.zip?${params}`;
  history.replaceState(null, "", `${location.pathname}?${params}`);
  try {
    const job = await runJob(id, { kind: "analysis", ...jobOptions(params) }, bar);
    const result = await api(job.result_url);
    // The fragment is rendered by the server (Jinja, autoescaped) from the analysis results.
    report.innerHTML = result.html;
    const n = result.analysis.n_participants;
    status.textContent = `${n} participant${n === 1 ? "" : "s"}; computed ${new Date().toLocaleTimeString()}.`;
  } catch (err) {
    status.textContent = `The analysis failed: ${errorText(err)}`;
  } finally {
    button.disabled = false;
  }
}
// The downloads keep their addresses (they work without the script) but run as jobs here, so
// that the page shows how far they are.
for (const [link, kind] of [["download-html", "report.html"], ["download-zip", "report.zip"]]) {
  document.getElementById(link).addEventListener("click", async (event) => {
    event.preventDefault();
    status.textContent = `Preparing ${kind}…`;
    try {
      download(await runJob(id, { kind, ...jobOptions(query()) }, bar));
      status.textContent = `${kind} is ready.`;
    } catch (err) {
      status.textContent = `${kind} failed: ${errorText(err)}`;
    }
  });
}
button.addEventListener("click", run);
form.addEventListener("change", run);
run();
