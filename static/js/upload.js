// Resumable chunked upload of several clips, one camera each, with a progress bar per file.
// Protocol: video_ingest/api.py. A dropped connection is retried with back-off; before each retry
// the server is asked how many bytes it holds, so the upload continues from there.
"use strict";

(function () {
  const panel = document.getElementById("upload-panel");
  if (!panel || !document.getElementById("clip-files")) return;
  const studyId = panel.dataset.studyId;
  const cameras = JSON.parse(document.getElementById("camera-choices").textContent);
  const input = document.getElementById("clip-files");
  const tbody = document.querySelector("#upload-table tbody");
  const startButton = document.getElementById("upload-start");
  let rows = [];

  function guessCamera(filename) {
    // Recorders usually put the camera's name in the file name; default to the n-th camera.
    const lower = filename.toLowerCase();
    const named = cameras.find((c) => lower.includes(c.name.toLowerCase()));
    return named ? named.id : cameras[rows.length % cameras.length].id;
  }

  function cell(child, className) {
    const td = document.createElement("td");
    if (className) td.className = className;
    if (typeof child === "string") td.textContent = child;
    else if (child) td.appendChild(child);
    return td;
  }

  function element(tag, attributes) {
    const node = document.createElement(tag);
    for (const [name, value] of Object.entries(attributes)) node.setAttribute(name, value);
    return node;
  }

  function addRow(file) {
    // Built from nodes, never innerHTML: a file name is the user's text and may hold markup.
    const tr = document.createElement("tr");
    tr.className = "upload-row";
    const progress = cell(element("progress", { class: "upload-progress", max: "100", value: "0" }));
    progress.append(" ", Object.assign(document.createElement("span"), { className: "upload-pct", textContent: "0%" }));
    tr.append(
      cell(file.name, "upload-name"),
      cell(formatBytes(file.size)),
      cell(element("select", { class: "upload-camera", "aria-label": `Camera for ${file.name}` })),
      cell(element("input", { class: "upload-offset", type: "number", step: "0.001", value: "0",
                              "aria-label": "Offset in seconds" })),
      progress,
      cell("Ready", "upload-status muted"),
    );
    const select = tr.querySelector(".upload-camera");
    for (const camera of cameras) {
      const option = document.createElement("option");
      option.value = camera.id;
      option.textContent = camera.name;
      select.appendChild(option);
    }
    select.value = guessCamera(file.name);
    tbody.appendChild(tr);
    rows.push({ file, tr, done: false });
  }

  input.addEventListener("change", () => {
    tbody.replaceChildren();
    rows = [];
    for (const file of input.files) addRow(file);
    startButton.disabled = rows.length === 0;
  });

  function show(row, fraction, text, isError) {
    const pct = Math.floor(fraction * 100);
    row.tr.querySelector(".upload-progress").value = pct;
    row.tr.querySelector(".upload-pct").textContent = `${pct}%`;
    const status = row.tr.querySelector(".upload-status");
    status.textContent = text;
    status.className = `upload-status ${isError ? "error" : "muted"}`;
  }

  // The file's content fingerprint (video_ingest.uploads.content_fingerprint): SHA-256 over
  // "<size>\n" and its first and last MiB and 15 evenly spaced 64 KiB blocks. The server resumes
  // only an upload with the same fingerprint and checks the assembled file against it.
  async function fileFingerprint(file) {
    const edgeBytes = 1024 * 1024, sampleBytes = 64 * 1024, samples = 15;
    const size = file.size, edge = Math.min(edgeBytes, size), step = Math.floor(size / (samples + 1));
    const ranges = [[0, edge]];
    for (let k = 1; k <= samples; k++) ranges.push([step * k, Math.min(size, step * k + sampleBytes)]);
    ranges.push([size - edge, size]);
    const parts = [new TextEncoder().encode(`${size}\n`)];
    for (const [from, to] of ranges) parts.push(file.slice(from, to));
    return sha256Hex(await new Blob(parts).arrayBuffer());
  }

  async function sendChunk(uploadId, offset, buffer) {
    const response = await fetch(`/api/uploads/${uploadId}/chunk?offset=${offset}`, {
      method: "PUT",
      credentials: "same-origin",
      headers: { "X-CSRFToken": csrfToken(), "Content-Type": "application/octet-stream",
                 "X-Chunk-SHA256": await sha256Hex(buffer) },
      body: buffer,
    });
    let data = {};
    try { data = await response.json(); } catch (e) { data = {}; }
    return { ok: response.ok, status: response.status, data };
  }

  async function uploadOne(row) {
    const file = row.file;
    const cameraId = Number(row.tr.querySelector(".upload-camera").value);
    const offsetS = Number(row.tr.querySelector(".upload-offset").value || 0);
    if (!Number.isFinite(offsetS)) { show(row, 0, "Give the offset as a number of seconds.", true); return; }
    show(row, 0, "Checking the file…");
    const fingerprint = await fileFingerprint(file);
    show(row, 0, "Starting…");
    const started = await apiJson("POST", `/api/studies/${studyId}/uploads/`,
      { camera_id: cameraId, filename: file.name, size: file.size, fingerprint, start_offset_s: offsetS });
    if (!started.ok) { show(row, 0, started.data.error || "Could not start the upload.", true); return; }
    const uploadId = started.data.id;
    const chunkBytes = started.data.chunk_bytes;
    let offset = started.data.received_bytes;
    let failures = 0;
    while (offset < file.size) {
      const end = Math.min(offset + chunkBytes, file.size);
      show(row, offset / file.size, `Uploading ${formatBytes(offset)} of ${formatBytes(file.size)}`);
      let result;
      try {
        result = await sendChunk(uploadId, offset, await file.slice(offset, end).arrayBuffer());
      } catch (networkError) {
        result = { ok: false, status: 0, data: {} };
      }
      if (result.ok) { offset = result.data.received_bytes; failures = 0; continue; }
      const serverOffset = result.data.received_bytes;
      if (result.status === 409 && typeof serverOffset === "number" && serverOffset !== offset) {
        // Another tab (or a lost response) moved the upload on: continue from the server's offset.
        offset = serverOffset;
        continue;
      }
      if (result.status === 400) {
        // The server holds a different amount (a lost response, a damaged chunk): go on from there.
        if (typeof result.data.received_bytes === "number") offset = result.data.received_bytes;
      }
      failures += 1;
      if (failures > 8) {
        show(row, offset / file.size, `${result.data.error || "The connection keeps failing."} Choose the file again to resume.`, true);
        return;
      }
      show(row, offset / file.size, `Connection problem; retrying (${failures})…`);
      await sleep(Math.min(30000, 500 * 2 ** failures));
      const state = await apiJson("GET", `/api/uploads/${uploadId}/`).catch(() => null);
      if (state && state.ok) offset = state.data.received_bytes;
    }
    show(row, 1, "Assembling on the server…");
    const finished = await apiJson("POST", `/api/uploads/${uploadId}/complete`);
    if (!finished.ok) { show(row, 1, finished.data.error || "Could not finish the upload.", true); return; }
    row.done = true;
    row.jobId = finished.data.job_id;
    show(row, 1, "Uploaded; validating (see Jobs below)");
    window.watchJob(finished.data.job_id);
  }

  // The validation job's outcome is the upload's too: a rejected clip is deleted, so its row must not
  // go on saying "validating" (static/js/jobs.js sends "job-updated" for every job it polls).
  document.addEventListener("job-updated", (event) => {
    const job = event.detail;
    const row = rows.find((r) => r.jobId === job.id);
    if (!row || !job.finished) return;
    if (job.state === "succeeded") show(row, 1, "Uploaded and valid");
    else if (job.state === "rejected") show(row, 1, `Rejected: ${job.error}`, true);
    else show(row, 1, `Validation failed: ${job.error}`, true);
  });

  startButton.addEventListener("click", async () => {
    startButton.disabled = true;
    for (const row of rows) {
      if (!row.done) await uploadOne(row);
    }
    startButton.disabled = false;
  });
})();
