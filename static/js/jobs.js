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
  const jobs = [];
  for (const row of jobRows()) {
    const result = await apiJson("GET", `/api/jobs/${row.dataset.jobId}/`);
    if (result.ok) jobs.push(result.data);
  }
  return jobs;
}

async function refreshFragments() {
  // Re-render from the server's templates rather than duplicating them in JavaScript.
  const response = await fetch(window.location.href, { credentials: "same-origin" });
  if (!response.ok) return;
  const doc = new DOMParser().parseFromString(await response.text(), "text/html");
  for (const selector of ["#job-table tbody", "#clip-table-wrap", "#evidence-wrap"]) {
    const fresh = doc.querySelector(selector);
    const current = document.querySelector(selector);
    if (fresh && current) current.innerHTML = fresh.innerHTML;
  }
  document.dispatchEvent(new CustomEvent("fragments-refreshed"));
}

function updateRow(row, job) {
  row.querySelector("progress").value = job.progress;
  row.querySelector(".job-pct").textContent = `${job.progress}%`;
  row.querySelector(".job-stage").textContent = job.stage;
  const state = row.querySelector(".job-state");
  state.textContent = job.state_label;
  state.className = `job-state state-${job.state}`;
  row.querySelector(".job-error").textContent = job.error;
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
      if (!row) { changed = true; continue; }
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
