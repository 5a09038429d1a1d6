// Calibration workbench: point pairs between the camera frame and the plan, homography regions
// (a pair belongs to each region its image point is in; each region gets its own fit), regions of
// interest, the plan's scale and zones, the camera-on-plan overlay and the zones drawn back on the
// frame. Geometry is done by the server (calibration/pairs_services.py, workbench_services.py);
// this only collects clicks.
"use strict";

(function () {
  const data = JSON.parse(document.getElementById("workbench-data").textContent);
  const cameraId = data.camera.id;
  const siteId = data.site.id;
  const SVG = "http://www.w3.org/2000/svg";
  const state = {
    pairs: data.fit.pairs.map((p) => ({ image: p.image.slice(), plan: p.plan.slice() })),
    fit: data.fit,
    pending: null,          // {image: [u, v]} or {plan: [x, y]} waiting for its other half
    rois: data.camera.rois.map((r) => r.slice()),
    roiDraft: [],
    regionDraft: [],        // vertices of the homography region being drawn
    lines: [],              // traced straight lines, each [[u, v], ...]
    lineDraft: [],
    zones: data.site.zones,
    zoneDraft: [],
    scaleDraft: [],
    cameraZones: [],
    pixelToPlan: data.site.pixel_to_plan,
  };

  const cameraSvg = document.getElementById("camera-svg");
  const planSvg = document.getElementById("plan-svg");
  const cameraImg = document.getElementById("camera-frame");
  const planImg = document.getElementById("plan-image");

  // ---- small linear algebra for the plan's pixel <-> metre similarity ----------------------
  function apply(m, p) {
    const w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
    return [(m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w, (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w];
  }
  function invert(m) {
    const [a, b, c] = m[0], [d, e, f] = m[1], [g, h, i] = m[2];
    const A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
    const det = a * A + b * B + c * C;
    return [[A / det, -(b * i - c * h) / det, (b * f - c * e) / det],
            [B / det, (a * i - c * g) / det, -(a * f - c * d) / det],
            [C / det, -(a * h - b * g) / det, (a * e - b * d) / det]];
  }
  const planPx = (metres) => apply(invert(state.pixelToPlan), metres);
  const planM = (px) => apply(state.pixelToPlan, px);

  function mode(name) { return document.querySelector(`input[name=${name}]:checked`).value; }

  function toImage(svg, event) {
    const point = svg.createSVGPoint();
    point.x = event.clientX;
    point.y = event.clientY;
    const p = point.matrixTransform(svg.getScreenCTM().inverse());
    return [Math.round(p.x * 10) / 10, Math.round(p.y * 10) / 10];
  }

  function fitViewBox(svg, img) {
    if (!svg || !img) return;
    const set = () => svg.setAttribute("viewBox", `0 0 ${img.naturalWidth} ${img.naturalHeight}`);
    svg.setAttribute("preserveAspectRatio", "none");
    if (img.complete && img.naturalWidth) set(); else img.addEventListener("load", () => { set(); draw(); });
  }

  function el(svg, tag, attrs, text) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (text !== undefined) node.textContent = text;
    svg.appendChild(node);
    return node;
  }

  function marker(svg, p, label, cls, onDrag) {
    const r = Math.max(4, (svg.viewBox.baseVal.width || 800) / 160);
    const circle = el(svg, "circle", { cx: p[0], cy: p[1], r, class: cls || "" });
    el(svg, "text", { x: p[0] + r * 1.2, y: p[1] - r * 1.2 }, label);
    if (onDrag) {
      circle.addEventListener("pointerdown", (event) => {
        event.stopPropagation();
        circle.setPointerCapture(event.pointerId);
        const move = (e) => { const q = toImage(svg, e); circle.setAttribute("cx", q[0]); circle.setAttribute("cy", q[1]); };
        const up = (e) => {
          circle.removeEventListener("pointermove", move);
          circle.removeEventListener("pointerup", up);
          onDrag(toImage(svg, e));
        };
        circle.addEventListener("pointermove", move);
        circle.addEventListener("pointerup", up);
      });
    }
    return circle;
  }

  function polyline(svg, points, cls, closed) {
    const tag = closed ? "polygon" : "polyline";
    return el(svg, tag, { points: points.map((p) => p.join(",")).join(" "), class: cls || "" });
  }

  function draw() {
    for (const svg of [cameraSvg, planSvg]) if (svg) svg.replaceChildren();
    if (cameraSvg) {
      for (const roi of state.rois) polyline(cameraSvg, roi, "roi", true);
      for (const line of [...state.lines, state.lineDraft]) if (line.length) polyline(cameraSvg, line, "trace", false);
      if (state.roiDraft.length) polyline(cameraSvg, state.roiDraft, "roi", false);
      for (const region of state.fit.regions || []) {
        polyline(cameraSvg, region.polygon, "hregion" + (region.fitted ? "" : " unfitted"), true);
        const [x, y] = region.polygon[0];
        el(cameraSvg, "text", { x: x + 4, y: y + 16, class: "region-label" }, region.name);
      }
      if (state.regionDraft.length) polyline(cameraSvg, state.regionDraft, "hregion", false);
      for (const zone of state.cameraZones) {
        let piece = [];
        for (const p of [...zone.points, null]) {
          if (p) { piece.push(p); continue; }
          if (piece.length > 1) polyline(cameraSvg, piece, "zone", false);
          piece = [];
        }
      }
    }
    if (planSvg && state.pixelToPlan) {
      for (const zone of state.zones) polyline(planSvg, zone.polygon.map(planPx), "zone", true);
      if (state.zoneDraft.length) polyline(planSvg, state.zoneDraft, "zone", false);
    }
    if (planSvg && state.scaleDraft.length) {
      state.scaleDraft.forEach((p, i) => marker(planSvg, p, `S${i + 1}`, "pending"));
      if (state.scaleDraft.length === 2) {
        const [a, b] = state.scaleDraft;
        el(planSvg, "line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], class: "scale" });
      }
    }
    state.pairs.forEach((pair, i) => {
      const outlier = state.fit.inliers && state.fit.inliers[i] === false ? "outlier" : "";
      if (cameraSvg) marker(cameraSvg, pair.image, String(i + 1), outlier, (q) => { pair.image = q; savePairs(); });
      if (planSvg && state.pixelToPlan) {
        marker(planSvg, planPx(pair.plan), String(i + 1), outlier, (q) => { pair.plan = planM(q); savePairs(); });
      }
    });
    if (state.pending) {
      if (state.pending.image && cameraSvg) marker(cameraSvg, state.pending.image, "?", "pending");
      if (state.pending.plan && planSvg) marker(planSvg, planPx(state.pending.plan), "?", "pending");
    }
    renderTable();
  }

  function renderTable() {
    const tbody = document.querySelector("#pair-table tbody");
    tbody.replaceChildren();
    state.pairs.forEach((pair, i) => {
      const error = state.fit.errors_m ? state.fit.errors_m[i] : null;
      const tr = document.createElement("tr");
      tr.className = "pair";
      const errorText = error === null || error === undefined ? "—" : error.toFixed(3);
      const errorClass = error === null || error === undefined ? "" : error > 0.5 ? "err-bad" : "err-good";
      const region = (state.fit.region_of || [])[i];
      const regionError = (state.fit.region_errors_m || [])[i];
      const regionText = regionError === null || regionError === undefined ? "—" : regionError.toFixed(3);
      tr.innerHTML = `<td>${i + 1}</td><td>${pair.image[0].toFixed(1)}, ${pair.image[1].toFixed(1)}</td>
        <td>${pair.plan[0].toFixed(2)}, ${pair.plan[1].toFixed(2)}</td>
        <td class="pair-error ${errorClass}">${errorText}</td>
        <td class="pair-region"></td><td class="pair-region-error">${regionText}</td>
        <td><button type="button" class="link" data-delete="${i}">Delete</button></td>`;
      tr.querySelector(".pair-region").textContent = region || "—";
      tbody.appendChild(tr);
    });
    renderRegions();
    const summary = document.getElementById("fit-summary");
    if (state.fit.error) {
      summary.className = "error";
      summary.textContent = state.fit.error;
    } else if (state.fit.fitted) {
      summary.className = "";
      const pose = state.fit.pose;
      const head = state.fit.model === "pose"
        ? `Camera pose fitted from ${state.pairs.length} pairs: RMS error ${state.fit.rms_m.toFixed(3)} m `
          + `(${pose.rms_px.toFixed(2)} px), camera ${pose.height_m.toFixed(1)} m above the ground; `
          + `homography RMS ${state.fit.homography_rms_m.toFixed(3)} m.`
        : `Homography fitted from ${state.pairs.length} pairs: RMS error ${state.fit.rms_m.toFixed(3)} m.`;
      summary.textContent = head + (state.fit.model_reason ? ` ${state.fit.model_reason}.` : "")
        + (state.fit.warnings.length ? " " + state.fit.warnings.join(" ") : "");
    } else {
      summary.className = "muted";
      summary.textContent = state.fit.message;
    }
  }

  function renderRegions() {
    const tbody = document.querySelector("#region-table tbody");
    if (!tbody) return;
    tbody.replaceChildren();
    (state.fit.regions || []).forEach((region, i) => {
      const tr = document.createElement("tr");
      tr.className = "region";
      tr.innerHTML = `<td class="region-name"></td><td class="region-pairs">${region.members.length}</td>
        <td class="region-rms"></td><td class="region-note muted"></td>
        <td><button type="button" class="link" data-delete-region="${i}">Delete</button></td>`;
      tr.querySelector(".region-name").textContent = region.name;
      tr.querySelector(".region-rms").textContent = region.fitted ? region.rms_m.toFixed(3) : "—";
      tr.querySelector(".region-note").textContent = region.fitted ? region.warnings.join(" ") : region.message;
      tbody.appendChild(tr);
    });
  }

  async function saveRegions(regions) {
    const result = await apiJson("POST", `/api/cameras/${cameraId}/pairs`, { regions });
    if (!result.ok) { showError(result.data.error); return false; }
    state.fit = result.data;
    state.regionDraft = [];
    draw();
    return true;
  }
  const savedRegions = () => (state.fit.regions || []).map((r) => ({ name: r.name, polygon: r.polygon }));

  const regionTable = document.getElementById("region-table");
  if (regionTable) regionTable.addEventListener("click", (event) => {
    const index = event.target.dataset.deleteRegion;
    if (index === undefined) return;
    const regions = savedRegions();
    regions.splice(Number(index), 1);
    saveRegions(regions);
  });
  document.getElementById("region-finish").addEventListener("click", async () => {
    const name = document.getElementById("region-name").value.trim();
    if (state.regionDraft.length < 3) { showError("A homography region needs at least 3 points on the frame."); return; }
    if (await saveRegions([...savedRegions(), { name, polygon: state.regionDraft }])) {
      document.getElementById("region-name").value = "";
    }
  });

  document.getElementById("pair-table").addEventListener("click", (event) => {
    const index = event.target.dataset.delete;
    if (index === undefined) return;
    state.pairs.splice(Number(index), 1);
    savePairs();
  });

  async function savePairs() {
    const result = await apiJson("POST", `/api/cameras/${cameraId}/pairs`, { pairs: state.pairs });
    if (result.ok) {
      state.fit = result.data;
      state.pairs = result.data.pairs.map((p) => ({ image: p.image.slice(), plan: p.plan.slice() }));
    } else {
      state.fit = { ...state.fit, error: result.data.error, fitted: false };
      const saved = await apiJson("GET", `/api/cameras/${cameraId}/pairs`);
      if (saved.ok) state.pairs = saved.data.pairs.map((p) => ({ image: p.image.slice(), plan: p.plan.slice() }));
    }
    draw();
    refreshOverlay();
    if (document.getElementById("show-zones").checked) await loadCameraZones();
  }

  function addHalf(half) {
    if (state.pending && ((half.image && state.pending.plan) || (half.plan && state.pending.image))) {
      state.pairs.push({ image: half.image || state.pending.image, plan: half.plan || state.pending.plan });
      state.pending = null;
      savePairs();
      return;
    }
    state.pending = half;
    draw();
  }

  function showError(message) {
    state.fit = { ...state.fit, error: message, fitted: false };
    renderTable();
  }

  if (cameraSvg) {
    fitViewBox(cameraSvg, cameraImg);
    cameraSvg.addEventListener("click", (event) => {
      const p = toImage(cameraSvg, event);
      if (mode("camera-mode") === "roi") { state.roiDraft.push(p); draw(); return; }
      if (mode("camera-mode") === "lines") { state.lineDraft.push(p); draw(); return; }
      if (mode("camera-mode") === "region") { state.regionDraft.push(p); draw(); return; }
      addHalf({ image: p });
    });
  }
  if (planSvg) {
    fitViewBox(planSvg, planImg);
    planSvg.addEventListener("click", (event) => {
      const p = toImage(planSvg, event);
      const planMode = mode("plan-mode");
      if (planMode === "scale") { state.scaleDraft = [...state.scaleDraft, p].slice(-2); draw(); return; }
      if (!state.pixelToPlan) { showError("Give the plan image its scale first: choose “Scale” and click two points."); return; }
      if (planMode === "zone") { state.zoneDraft.push(p); draw(); return; }
      addHalf({ plan: planM(p) });
    });
  }

  for (const radio of document.querySelectorAll("input[name=camera-mode]")) {
    radio.addEventListener("change", () => {
      const roi = mode("camera-mode") === "roi";
      document.getElementById("roi-finish").hidden = !roi;
      document.getElementById("roi-clear").hidden = !roi;
      document.getElementById("line-tools").hidden = mode("camera-mode") !== "lines";
      document.getElementById("region-tools").hidden = mode("camera-mode") !== "region";
    });
  }
  for (const radio of document.querySelectorAll("input[name=plan-mode]")) {
    radio.addEventListener("change", () => {
      document.getElementById("scale-tools").hidden = mode("plan-mode") !== "scale";
      document.getElementById("zone-tools").hidden = mode("plan-mode") !== "zone";
    });
  }

  async function saveRois(rois) {
    const result = await apiJson("POST", `/api/cameras/${cameraId}/rois`, { rois });
    if (result.ok) state.rois = result.data.rois; else showError(result.data.error);
    state.roiDraft = [];
    draw();
  }
  document.getElementById("roi-finish").addEventListener("click", () => {
    if (state.roiDraft.length < 3) { showError("A region needs at least 3 points on the frame."); return; }
    saveRois([...state.rois, state.roiDraft]);
  });
  document.getElementById("roi-clear").addEventListener("click", () => saveRois([]));

  document.getElementById("line-finish").addEventListener("click", () => {
    if (state.lineDraft.length < 3) { showError("Click at least 3 points along each straight line."); return; }
    state.lines.push(state.lineDraft);
    state.lineDraft = [];
    draw();
  });
  document.getElementById("line-clear").addEventListener("click", () => { state.lines = []; state.lineDraft = []; draw(); });
  document.getElementById("line-fit").addEventListener("click", async () => {
    const summary = document.getElementById("line-summary");
    const result = await apiJson("POST", `/api/cameras/${cameraId}/plumb-lines`,
      { lines: state.lines, hfov_deg: document.getElementById("line-hfov").value });
    if (!result.ok) { summary.className = "error"; summary.textContent = result.data.error; return; }
    summary.className = "";
    summary.textContent = `Lens corrected (${result.data.summary}): the lines were ${result.data.rms_before_px.toFixed(1)} px `
      + `from straight, now ${result.data.rms_after_px.toFixed(2)} px.` + (result.data.warnings.length ? " " + result.data.warnings.join(" ") : "");
    const after = document.getElementById("undistorted-frame");
    if (after) after.src = `/cameras/${cameraId}/frame.jpg?undistorted=1&t=${Date.now()}`;
    const saved = await apiJson("GET", `/api/cameras/${cameraId}/pairs`);  // pairs are refitted on the new lens
    if (saved.ok) { state.fit = saved.data; draw(); }
  });

  const scaleSave = document.getElementById("scale-save");
  if (scaleSave) scaleSave.addEventListener("click", async () => {
    if (state.scaleDraft.length !== 2) { showError("Click two points on the plan for the scale."); return; }
    const parse = (id) => {
      const text = document.getElementById(id).value.trim();
      return text ? text.split(/[ ,;]+/).map(Number) : null;
    };
    const body = { p1: state.scaleDraft[0], p2: state.scaleDraft[1],
                   distance_m: document.getElementById("scale-distance").value,
                   latlon1: parse("scale-latlon1"), latlon2: parse("scale-latlon2") };
    const result = await apiJson("POST", `/api/sites/${siteId}/plan-scale`, body);
    if (!result.ok) { showError(result.data.error); return; }
    // Pairs are kept in metres; a new scale means their plan points were clicked on another
    // scale, so the page reloads to show them where they now fall.
    state.pixelToPlan = result.data.pixel_to_plan;
    state.scaleDraft = [];
    document.getElementById("scale-note").textContent = `Scale: ${result.data.note}`;
    draw();
  });

  const zoneFinish = document.getElementById("zone-finish");
  if (zoneFinish) zoneFinish.addEventListener("click", async () => {
    const body = { name: document.getElementById("zone-name").value, kind: document.getElementById("zone-kind").value,
                   polygon: state.zoneDraft.map(planM) };
    const result = await apiJson("POST", `/api/sites/${siteId}/zones`, body);
    if (!result.ok) { showError(result.data.error); return; }
    state.zones = result.data.zones;
    state.zoneDraft = [];
    draw();
  });

  // ---- overlay and zones on the frame ---------------------------------------------------
  const overlay = document.getElementById("overlay-image");
  const overlayToggle = document.getElementById("show-overlay");
  const opacity = document.getElementById("overlay-opacity");
  function refreshOverlay() {
    if (!overlay || !overlayToggle.checked) return;
    overlay.hidden = false;
    overlay.style.opacity = opacity.value / 100;
    overlay.src = `/cameras/${cameraId}/overlay.png?t=${Date.now()}`;
  }
  if (overlay) {
    overlayToggle.addEventListener("change", () => { overlay.hidden = !overlayToggle.checked; refreshOverlay(); });
    opacity.addEventListener("input", () => { overlay.style.opacity = opacity.value / 100; });
    overlay.addEventListener("error", () => {
      if (overlayToggle.checked) showError("The overlay needs a fitted homography and a plan with a scale.");
      overlay.hidden = true;
    });
  }
  async function loadCameraZones() {
    const result = await apiJson("GET", `/api/cameras/${cameraId}/zones`);
    state.cameraZones = result.ok ? result.data.zones : [];
    draw();
  }
  document.getElementById("show-zones").addEventListener("change", (event) => {
    if (event.target.checked) loadCameraZones(); else { state.cameraZones = []; draw(); }
  });

  window.workbench = state;  // for the browser tests and the curious
  draw();
})();
