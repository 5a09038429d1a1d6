// Live job progress: poll the JSON API while any job on the page is unfinished, update the
// progress bars in place, and re-render the job and clip tables when a job finishes or appears.
"use strict";

const FINISHED = new Set(["succeeded", "failed", "rejected"]);
const jobsCard = document.getElementById("jobs-card");
let pollTimer = null;

function jobRows() { return Array.from(document.querySelectorAll("#job-table tr.job")); }

function needsPolling() {
  return jobRows().some((row) => !FINISHED.has(row.dataset.state)) || window.pendingJobIds?.size > 0;
}

async function fetchJobs() {
  if (jobsCard && jobsCard.dataset.jobsApi) {
    const result = await apiJson("GET", jobsCard.dataset.jobsApi);
    return result.ok ? result.data.jobs : [];
  }
  // A page without a jobs API asks for each of its rows' jobs, and for the jobs it was told to watch.
  const ids = new Set(jobRows().map((row) => row.dataset.jobId));
  for (const id of window.pendingJobIds || []) ids.add(String(id));
  const jobs = [];
  for (const id of ids) {
    const result = await apiJson("GET", `/api/jobs/${id}/`);
    if (result.ok) jobs.push(result.data);
  }
  return jobs;
}

async function refreshFragments() {
  // Re-render from the server's templates rather than duplicating them in JavaScript.
  const response = await fetch(window.location.href, { credentials: "same-origin" });
  if (!response.ok) return;
  const doc = new DOMParser().parseFromString(await response.text(), "text/html");
  // #analyse-wrap: the Analyse button and its pre-flight list change when a clip's validation ends.
  for (const selector of ["#job-table tbody", "#clip-table-wrap", "#evidence-wrap", "#analyse-wrap"]) {
    const fresh = doc.querySelector(selector);
    const current = document.querySelector(selector);
    if (fresh && current) current.innerHTML = fresh.innerHTML;
  }
  document.dispatchEvent(new CustomEvent("fragments-refreshed"));
}

function updateRow(row, job) {
  row.querySelector("progress").value = job.progress;
  row.querySelector(".job-pct").textContent = `${job.progress}%`;
  // The stage while it runs; once finished, what the job has to say goes to the Message column.
  row.querySelector(".job-stage").textContent = job.finished ? "" : job.stage;
  const state = row.querySelector(".job-state");
  state.textContent = job.state_label;
  state.className = `job-state state-${job.state}`;
  const message = row.querySelector(".job-error");
  message.textContent = job.message;
  message.className = job.error ? "job-error" : "job-error muted";
  document.dispatchEvent(new CustomEvent("job-updated", { detail: job }));
}

async function pollJobs() {
  pollTimer = null;
  let changed = false;
  try {
    const jobs = await fetchJobs();
    const rows = new Map(jobRows().map((row) => [row.dataset.jobId, row]));
    for (const job of jobs) {
      const row = rows.get(String(job.id));
      window.pendingJobIds?.delete(job.id);
      if (!row) {
        changed = true;
        document.dispatchEvent(new CustomEvent("job-updated", { detail: job }));
        continue;
      }
      if (row.dataset.state !== job.state) changed = true;
      updateRow(row, job);
    }
    if (changed) await refreshFragments();
  } catch (error) {
    console.warn("job polling failed; will try again", error);
  }
  schedulePolling();
}

function schedulePolling() {
  if (pollTimer === null && needsPolling()) pollTimer = setTimeout(pollJobs, 1000);
}

window.watchJob = function watchJob(jobId) {
  window.pendingJobIds = window.pendingJobIds || new Set();
  window.pendingJobIds.add(jobId);
  schedulePolling();
};

schedulePolling();

// A conflict page opened with its video evidence missing asks for it at once (the analysis renders only
// the most severe conflicts' evidence; the rest when first opened) and says it is coming; the job's row
// then appears, and its videos replace the placeholders when it ends (refreshFragments). A page whose
// last evidence job failed or was rejected does not ask again by itself: its button and message stay.
const EVIDENCE_COMING = "Coming: being rendered now; it appears here when it is ready.";

function evidenceJobs() { return Array.from(document.querySelectorAll("#evidence-wrap tr.job")); }

function markEvidenceComing() {
  if (!evidenceJobs().some((row) => !FINISHED.has(row.dataset.state))) return;
  for (const note of document.querySelectorAll("#evidence-wrap .evidence-missing")) note.textContent = EVIDENCE_COMING;
}

async function requestEvidence() {
  const form = document.getElementById("evidence-form");
  if (!form || evidenceJobs().some((row) => ["failed", "rejected"].includes(row.dataset.state))) return;
  const response = await fetch(form.action, {
    method: "POST",
    credentials: "same-origin",
    headers: { "X-CSRFToken": csrfToken(), Accept: "application/json" },
    body: new FormData(form),
  });
  let data = {};
  try { data = await response.json(); } catch (e) { data = { error: `HTTP ${response.status}` }; }
  const note = Object.assign(document.createElement("p"), { className: "muted evidence-coming" });
  if (!response.ok) {
    note.className = "error evidence-coming";
    note.textContent = data.error || "The video evidence could not be asked for.";
    form.after(note);
    return;
  }
  note.textContent = data.message;
  form.replaceWith(note);
  for (const missing of document.querySelectorAll("#evidence-wrap .evidence-missing")) missing.textContent = EVIDENCE_COMING;
  window.watchJob(data.job_id);
}

document.addEventListener("fragments-refreshed", markEvidenceComing);
markEvidenceComing();
requestEvidence().catch((error) => console.warn("asking for the video evidence failed", error));
