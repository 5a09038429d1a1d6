// Calibration workbench: point pairs between the camera frame and the plan, homography regions
// (a pair belongs to each region its image point is in; each region gets its own fit), regions of
// interest, the plan's scale and zones, the camera-on-plan overlay and the zones drawn back on the
// frame. Geometry is done by the server (calibration/pairs_services.py, workbench_services.py);
// this only collects clicks. Clicks keep their fraction of an image pixel; a loupe (8 screen pixels
// per image pixel, no smoothing, pixel grid, crosshair) follows the pointer over either image, and
// the arrow keys move the selected point by 0.25 px (Shift: 1 px).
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
    selected: null,         // {side: "image" | "plan", index: pair index, or null for the pending point}
    loupe: null,            // {side, zoom, centre: [u, v]} while a loupe is shown (read by the tests)
  };
  const NUDGE_PX = 0.25, NUDGE_SHIFT_PX = 1;
  const PLAN_TURN_RAD = ((data.site.view && data.site.view.rotation_deg) || 0) * Math.PI / 180;
  const LOUPE_ZOOM = 8, LOUPE_SIZE = 168;  // screen pixels per image pixel; CSS pixels across (21 image px)

  const cameraSvg = document.getElementById("camera-svg");
  const planSvg = document.getElementById("plan-svg");
  const cameraImg = document.getElementById("camera-frame");
  const planImg = document.getElementById("plan-image");
  let dragging = null;        // {sel, p} while a point is dragged
  let lastMarkerUp = -Infinity;
  const hovering = new Set(); // the panes (their svg) the pointer is over
  const loupes = new Map();   // svg -> loupe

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

  // Image pixels keep their fraction (to 0.001 px): the pointer's CSS position maps to fractional
  // image pixels, and nothing downstream rounds them.
  const fine = (x) => Math.round(x * 1000) / 1000;
  function toImage(svg, event) {
    const point = svg.createSVGPoint();
    point.x = event.clientX;
    point.y = event.clientY;
    const p = point.matrixTransform(svg.getScreenCTM().inverse());
    return [fine(p.x), fine(p.y)];
  }
  // Chromium gives a click whole CSS pixels but pointer events their fraction (pointer moves,
  // high-density screens, page zoom): a click is placed where its pointerup was.
  let lastUp = null;
  function clickPoint(svg, event) {
    const up = lastUp;
    if (up && up.svg === svg && Math.abs(up.x - event.clientX) <= 1 && Math.abs(up.y - event.clientY) <= 1) {
      return toImage(svg, { clientX: up.x, clientY: up.y });
    }
    return toImage(svg, event);
  }
  function toClient(svg, p) {
    const point = svg.createSVGPoint();
    point.x = p[0];
    point.y = p[1];
    const q = point.matrixTransform(svg.getScreenCTM());
    return [q.x, q.y];
  }
  function clampTo(img, p) {
    const w = img.naturalWidth || Infinity, h = img.naturalHeight || Infinity;
    return [fine(Math.min(Math.max(p[0], 0), w)), fine(Math.min(Math.max(p[1], 0), h))];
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

  const sameSelection = (a, b) => Boolean(a && b && a.side === b.side && a.index === b.index);
  const sideOf = (svg) => (svg === cameraSvg ? "image" : "plan");

  // A point marker. With `sel` ({side, index}) it can be selected (click, or Tab to it), dragged
  // (the point moves with the pointer, keeping where it was grabbed; the loupe follows it) and
  // nudged with the arrow keys (see the keydown handler); `onMove(q)` gets its new position.
  function marker(svg, p, label, cls, sel, onMove) {
    const r = Math.max(4, (svg.viewBox.baseVal.width || 800) / 160);
    const selected = sameSelection(sel, state.selected);
    const circle = el(svg, "circle", { cx: p[0], cy: p[1], r, class: `${cls || ""}${sel ? " point" : ""}${selected ? " selected" : ""}` });
    const text = el(svg, "text", { x: p[0] + r * 1.2, y: p[1] - r * 1.2 }, label);
    if (!sel) return circle;
    circle.dataset.side = sel.side;
    circle.dataset.index = sel.index === null ? "pending" : String(sel.index);
    circle.setAttribute("tabindex", "0");
    circle.setAttribute("role", "button");
    circle.setAttribute("aria-pressed", String(selected));
    const what = sel.index === null ? "unpaired point" : `pair ${sel.index + 1}`;
    circle.setAttribute("aria-label", `${what}, ${sel.side === "image" ? "camera" : "plan"} point at `
      + `${p[0].toFixed(2)}, ${p[1].toFixed(2)} px: arrow keys move it by ${NUDGE_PX} px, Shift+arrow by ${NUDGE_SHIFT_PX} px`);
    circle.addEventListener("focus", () => {
      if (!sameSelection(sel, state.selected)) select(sel, false);
      if (!dragging && !hovering.has(svg)) loupeFor(svg).show(pointOf(sel));  // keyboard: the loupe on the point
    });
    circle.addEventListener("blur", () => { if (!dragging && !hovering.has(svg)) loupeFor(svg).hide(); });
    circle.addEventListener("pointerdown", (event) => {
      if (event.button !== 0) return;
      event.stopPropagation();
      event.preventDefault();
      circle.setPointerCapture(event.pointerId);
      const start = toImage(svg, event), from = p.slice();
      let q = from, moved = false;
      if (!sameSelection(sel, state.selected)) select(sel, false);
      circle.focus({ preventScroll: true });  // before `dragging`: the point losing focus hides its loupe
      dragging = { sel, p: from };
      loupeFor(svg).show(from);
      const move = (e) => {
        const at = toImage(svg, e);
        q = clampTo(svg === cameraSvg ? cameraImg : planImg, [from[0] + at[0] - start[0], from[1] + at[1] - start[1]]);
        moved = moved || q[0] !== from[0] || q[1] !== from[1];
        dragging.p = q;
        circle.setAttribute("cx", q[0]); circle.setAttribute("cy", q[1]);
        text.setAttribute("x", q[0] + r * 1.2); text.setAttribute("y", q[1] - r * 1.2);
        loupeFor(svg).show(q);
      };
      const up = () => {
        circle.removeEventListener("pointermove", move);
        circle.removeEventListener("pointerup", up);
        circle.removeEventListener("pointercancel", up);
        dragging = null;
        lastMarkerUp = performance.now();
        // After the click that follows this pointerup (ignored by the pane: it is on a marker).
        setTimeout(() => { if (moved) onMove(q); else draw(); }, 0);
      };
      circle.addEventListener("pointermove", move);
      circle.addEventListener("pointerup", up);
      circle.addEventListener("pointercancel", up);
    });
    return circle;
  }

  function polyline(svg, points, cls, closed) {
    const tag = closed ? "polygon" : "polyline";
    return el(svg, tag, { points: points.map((p) => p.join(",")).join(" "), class: cls || "" });
  }

  function draw() {
    const refocus = [cameraSvg, planSvg].some((svg) => svg && svg.contains(document.activeElement));
    if (state.selected && !pointOf(state.selected)) state.selected = null;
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
      state.scaleDraft.forEach((p, i) => marker(planSvg, p, `S${i + 1}`, "pending", null));
      if (state.scaleDraft.length === 2) {
        const [a, b] = state.scaleDraft;
        el(planSvg, "line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], class: "scale" });
      }
    }
    const moveTo = (sel) => (q) => { setPoint(sel, q); draw(); if (sel.index !== null) savePairs(); };
    state.pairs.forEach((pair, i) => {
      const outlier = state.fit.inliers && state.fit.inliers[i] === false ? "outlier" : "";
      const onImage = { side: "image", index: i }, onPlan = { side: "plan", index: i };
      if (cameraSvg) marker(cameraSvg, pair.image, String(i + 1), outlier, onImage, moveTo(onImage));
      if (planSvg && state.pixelToPlan) marker(planSvg, planPx(pair.plan), String(i + 1), outlier, onPlan, moveTo(onPlan));
    });
    if (state.pending) {
      const onImage = { side: "image", index: null }, onPlan = { side: "plan", index: null };
      if (state.pending.image && cameraSvg) marker(cameraSvg, state.pending.image, "?", "pending", onImage, moveTo(onImage));
      if (state.pending.plan && planSvg && state.pixelToPlan) {
        marker(planSvg, planPx(state.pending.plan), "?", "pending", onPlan, moveTo(onPlan));
      }
    }
    if (refocus && state.selected) {
      const node = selectedNode();
      if (node) node.focus({ preventScroll: true });
    }
    renderTable();
    renderSelection();
    for (const loupe of loupes.values()) loupe.redraw();
  }

  // ---- the selected point: which one, where, nudging ----------------------------------------
  // Positions are in the pixels of the image the point is on (the plan's are converted to and from
  // metres, which is how pairs are stored).
  function pointOf(sel) {
    if (!sel) return null;
    const owner = sel.index === null ? state.pending : state.pairs[sel.index];
    if (!owner || !owner[sel.side]) return null;
    if (sel.side === "image") return owner.image;
    return state.pixelToPlan ? planPx(owner.plan) : null;
  }
  function setPoint(sel, q) {
    const owner = sel.index === null ? state.pending : state.pairs[sel.index];
    if (!owner) return;
    owner[sel.side] = sel.side === "image" ? q : planM(q);
  }
  function selectedNode() {
    const sel = state.selected;
    if (!sel) return null;
    const svg = sel.side === "image" ? cameraSvg : planSvg;
    const index = sel.index === null ? "pending" : String(sel.index);
    return svg ? svg.querySelector(`circle.point[data-index="${index}"]`) : null;
  }
  function select(sel, redraw = true) {
    state.selected = sel;
    if (redraw) { draw(); return; }
    for (const svg of [cameraSvg, planSvg]) {
      if (!svg) continue;
      for (const c of svg.querySelectorAll("circle.point")) {
        const on = sameSelection(sel, { side: c.dataset.side, index: c.dataset.index === "pending" ? null : Number(c.dataset.index) });
        c.classList.toggle("selected", on);
        c.setAttribute("aria-pressed", String(on));
      }
    }
    renderTable();
    renderSelection();
  }
  function nudge(dx, dy) {
    const sel = state.selected, p = pointOf(sel);
    if (!p) return;
    const img = sel.side === "image" ? cameraImg : planImg;
    const q = clampTo(img, [p[0] + dx, p[1] + dy]);
    setPoint(sel, q);
    draw();
    loupeFor(sel.side === "image" ? cameraSvg : planSvg).show(q);
    if (sel.index !== null) savePairs();
  }
  function renderSelection() {
    const out = document.getElementById("selected-point");
    if (!out) return;
    const sel = state.selected, p = pointOf(sel);
    if (!p) { out.textContent = "No point selected: click one, or Tab to it."; out.className = "muted"; return; }
    out.className = "";
    const who = sel.index === null ? "Unpaired point" : `Pair ${sel.index + 1}`;
    let where;
    if (sel.side === "image") {
      where = `camera point ${p[0].toFixed(2)}, ${p[1].toFixed(2)} px`;
    } else {
      const m = planM(p);
      where = `plan point ${m[0].toFixed(3)}, ${m[1].toFixed(3)} m (plan image ${p[0].toFixed(2)}, ${p[1].toFixed(2)} px)`;
    }
    const error = sel.index === null || !state.fit.errors_m ? null : state.fit.errors_m[sel.index];
    const errorText = error === null || error === undefined ? "" : `; error ${error.toFixed(3)} m`;
    out.textContent = `${who}: ${where}${errorText}.`;
  }

  function renderTable() {
    const tbody = document.querySelector("#pair-table tbody");
    tbody.replaceChildren();
    state.pairs.forEach((pair, i) => {
      const error = state.fit.errors_m ? state.fit.errors_m[i] : null;
      const tr = document.createElement("tr");
      tr.className = "pair" + (state.selected && state.selected.index === i ? " selected" : "");
      const errorText = error === null || error === undefined ? "—" : error.toFixed(3);
      const errorClass = error === null || error === undefined ? "" : error > 0.5 ? "err-bad" : "err-good";
      const region = (state.fit.region_of || [])[i];
      const regionError = (state.fit.region_errors_m || [])[i];
      const regionText = regionError === null || regionError === undefined ? "—" : regionError.toFixed(3);
      tr.innerHTML = `<td>${i + 1}</td><td class="pair-image">${pair.image[0].toFixed(2)}, ${pair.image[1].toFixed(2)}</td>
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
      const fitted = (state.fit.pairs || state.pairs).length;  // the pairs of this fit (a newer change may be on its way)
      const head = state.fit.model === "pose"
        ? `Camera pose fitted from ${fitted} pairs: RMS error ${state.fit.rms_m.toFixed(3)} m `
          + `(${pose.rms_px.toFixed(2)} px), camera ${pose.height_m.toFixed(1)} m above the ground; `
          + `homography RMS ${state.fit.homography_rms_m.toFixed(3)} m.`
        : state.fit.exact
          ? `Homography fitted from ${fitted} pairs: an exact fit, no check possible (it passes through every pair, `
            + "so its error of 0 says nothing); add pairs, 8 or more spread out, to measure it."
          : `Homography fitted from ${fitted} pairs: RMS error ${state.fit.rms_m.toFixed(3)} m.`;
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
    refreshChecklist();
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
    deletePair(Number(index));
  });
  function deletePair(index) {
    state.pairs.splice(index, 1);
    const sel = state.selected;
    if (sel && sel.index !== null) {
      if (sel.index === index) state.selected = null;
      else if (sel.index > index) state.selected = { side: sel.side, index: sel.index - 1 };
    }
    savePairs();
  }

  // Saves are serialised: while one is in flight, further changes (a run of arrow-key nudges) are
  // sent together when it returns, and a reply is not applied over newer local changes.
  let saving = null, saveAgain = false;
  async function savePairs() {
    if (saving) { saveAgain = true; return saving; }
    saving = (async () => {
      do {
        saveAgain = false;
        await savePairsOnce();
      } while (saveAgain);
    })();
    try { await saving; } finally { saving = null; }
    draw();
    refreshOverlay();
    refreshChecklist();
    if (document.getElementById("show-zones").checked) await loadCameraZones();
  }
  async function savePairsOnce() {
    const sent = state.pairs.map((p) => ({ image: p.image.slice(), plan: p.plan.slice() }));
    const result = await apiJson("POST", `/api/cameras/${cameraId}/pairs`, { pairs: sent });
    if (result.ok) {
      state.fit = result.data;
      if (!saveAgain) state.pairs = result.data.pairs.map((p) => ({ image: p.image.slice(), plan: p.plan.slice() }));
    } else {
      state.fit = { ...state.fit, error: result.data.error, fitted: false };
      saveAgain = false;
      const saved = await apiJson("GET", `/api/cameras/${cameraId}/pairs`);
      if (saved.ok) state.pairs = saved.data.pairs.map((p) => ({ image: p.image.slice(), plan: p.plan.slice() }));
    }
  }

  // The point just clicked becomes the selected one, with the keyboard focus, for nudging.
  function addHalf(half) {
    const side = half.image ? "image" : "plan";
    if (state.pending && ((half.image && state.pending.plan) || (half.plan && state.pending.image))) {
      state.pairs.push({ image: half.image || state.pending.image, plan: half.plan || state.pending.plan });
      state.pending = null;
      state.selected = { side, index: state.pairs.length - 1 };
      draw();
      focusSelected();
      savePairs();
      return;
    }
    state.pending = half;
    state.selected = { side, index: null };
    draw();
    focusSelected();
  }
  function focusSelected() {
    const node = selectedNode();
    if (node) node.focus({ preventScroll: true });
  }

  // ---- the loupe ---------------------------------------------------------------------------
  // A canvas over the pane: the image around `centre` at LOUPE_ZOOM screen pixels per image
  // pixel, nearest-neighbour (image smoothing off), the pixel grid, the points on that image and a
  // crosshair at `centre` with a gap, so the pixel under it stays visible.
  function makeLoupe(svg, img, canvas) {
    let centre = null;
    const side = sideOf(svg);
    canvas.dataset.zoom = String(LOUPE_ZOOM);
    function place(p) {
      // Relative to the loupe's container: the plan's sits outside the turned pane (plan_view.js).
      const pane = (canvas.offsetParent || svg.parentElement).getBoundingClientRect();
      const [cx, cy] = toClient(svg, p);
      const x = cx - pane.left, y = cy - pane.top, gap = 24;
      let left = x + gap, top = y - gap - LOUPE_SIZE;
      if (left + LOUPE_SIZE > pane.width) left = x - gap - LOUPE_SIZE;
      if (top < 0) top = y + gap;
      canvas.style.left = `${Math.max(0, left)}px`;
      canvas.style.top = `${top}px`;
    }
    function render() {
      if (!centre || !img.naturalWidth) return;
      const dpr = window.devicePixelRatio || 1, size = LOUPE_SIZE, zoom = LOUPE_ZOOM;
      if (canvas.width !== Math.round(size * dpr)) {
        canvas.width = canvas.height = Math.round(size * dpr);
        canvas.style.width = canvas.style.height = `${size}px`;
      }
      const ctx = canvas.getContext("2d");
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.imageSmoothingEnabled = false;
      ctx.fillStyle = "#20262e";
      ctx.fillRect(0, 0, size, size);
      // On a turned plan the loupe turns with it, so what it shows lies as the plan does on the page.
      const turn = side === "plan" ? PLAN_TURN_RAD : 0;
      if (turn) {
        ctx.translate(size / 2, size / 2);
        ctx.rotate(turn);
        ctx.translate(-size / 2, -size / 2);
      }
      const span = size / zoom, sx = centre[0] - span / 2, sy = centre[1] - span / 2;
      const x0 = Math.max(0, sx), y0 = Math.max(0, sy);
      const x1 = Math.min(img.naturalWidth, sx + span), y1 = Math.min(img.naturalHeight, sy + span);
      const screen = (u, v) => [(u - sx) * zoom, (v - sy) * zoom];
      const paint = (source, alpha) => {
        if (x1 <= x0 || y1 <= y0) return;
        ctx.globalAlpha = alpha;
        const [dx, dy] = screen(x0, y0);
        ctx.drawImage(source, x0, y0, x1 - x0, y1 - y0, dx, dy, (x1 - x0) * zoom, (y1 - y0) * zoom);
        ctx.globalAlpha = 1;
      };
      paint(img, 1);
      const overlay = side === "plan" ? document.getElementById("overlay-image") : null;
      if (overlay && !overlay.hidden && overlay.complete && overlay.naturalWidth === img.naturalWidth) {
        paint(overlay, Number(overlay.style.opacity || 1));
      }
      // The pixel grid: lines on the pixel borders (integer image coordinates).
      ctx.lineWidth = 1 / dpr;
      ctx.strokeStyle = "rgba(128, 128, 128, 0.55)";
      ctx.beginPath();
      for (let u = Math.ceil(x0); u <= x1; u += 1) { const X = screen(u, 0)[0]; ctx.moveTo(X, 0); ctx.lineTo(X, size); }
      for (let v = Math.ceil(y0); v <= y1; v += 1) { const Y = screen(0, v)[1]; ctx.moveTo(0, Y); ctx.lineTo(size, Y); }
      ctx.stroke();
      // The points on this image, the dragged one where it is being dragged.
      const points = [];
      state.pairs.forEach((_, i) => points.push({ side, index: i }));
      if (state.pending) points.push({ side, index: null });
      for (const sel of points) {
        const p = dragging && sameSelection(dragging.sel, sel) ? dragging.p : pointOf(sel);
        if (!p) continue;
        const [X, Y] = screen(p[0], p[1]);
        if (X < -8 || Y < -8 || X > size + 8 || Y > size + 8) continue;
        ctx.lineWidth = 2;
        ctx.strokeStyle = sameSelection(sel, state.selected) ? "#00e5ff" : sel.index === null ? "#ff4d4d" : "#ffcc00";
        ctx.beginPath(); ctx.arc(X, Y, 6, 0, 2 * Math.PI); ctx.stroke();
        ctx.fillStyle = ctx.strokeStyle;
        ctx.beginPath(); ctx.arc(X, Y, 1.5, 0, 2 * Math.PI); ctx.fill();
      }
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      // The crosshair at the centre, with a gap of 4 px around the pixel under it.
      const c = size / 2;
      for (const [colour, width] of [["rgba(255, 255, 255, 0.9)", 3], ["#e00000", 1]]) {
        ctx.strokeStyle = colour;
        ctx.lineWidth = width;
        ctx.beginPath();
        ctx.moveTo(c, 0); ctx.lineTo(c, c - 4); ctx.moveTo(c, c + 4); ctx.lineTo(c, size);
        ctx.moveTo(0, c); ctx.lineTo(c - 4, c); ctx.moveTo(c + 4, c); ctx.lineTo(size, c);
        ctx.stroke();
      }
      // Where the crosshair is, in the units the point is stored in.
      let label = `${centre[0].toFixed(2)}, ${centre[1].toFixed(2)} px`;
      if (side === "plan" && state.pixelToPlan) {
        const m = planM(centre);
        label = `${m[0].toFixed(3)}, ${m[1].toFixed(3)} m`;
      }
      ctx.font = "11px system-ui, sans-serif";
      ctx.fillStyle = "rgba(0, 0, 0, 0.6)";
      ctx.fillRect(0, size - 16, size, 16);
      ctx.fillStyle = "#fff";
      ctx.fillText(`${label}  ${zoom}×`, 4, size - 4);
    }
    return {
      show(p) {
        if (!p || !img.naturalWidth) return;
        centre = p.slice();
        canvas.hidden = false;
        place(centre);
        render();
        state.loupe = { side, zoom: LOUPE_ZOOM, centre: centre.slice() };
      },
      hide() {
        centre = null;
        canvas.hidden = true;
        if (state.loupe && state.loupe.side === side) state.loupe = null;
      },
      redraw() { if (centre) render(); },
    };
  }
  const noLoupe = { show() {}, hide() {}, redraw() {} };
  function loupeFor(svg) { return loupes.get(svg) || noLoupe; }

  for (const [svg, img, id] of [[cameraSvg, cameraImg, "camera-loupe"], [planSvg, planImg, "plan-loupe"]]) {
    const canvas = document.getElementById(id);
    if (!svg || !img || !canvas) continue;
    const loupe = makeLoupe(svg, img, canvas);
    loupes.set(svg, loupe);
    svg.addEventListener("pointermove", (event) => {
      hovering.add(svg);
      if (!dragging) loupe.show(toImage(svg, event));
    });
    svg.addEventListener("pointerup", (event) => { lastUp = { svg, x: event.clientX, y: event.clientY }; });
    svg.addEventListener("pointerleave", () => {
      hovering.delete(svg);
      if (dragging) return;
      const node = selectedNode();
      if (node && document.activeElement === node && node.ownerSVGElement === svg) loupe.show(pointOf(state.selected));
      else loupe.hide();
    });
    // Keyboard: on a focused point, the arrow keys nudge it (0.25 px; Shift: 1 px), Escape lets go
    // of it, Delete removes its pair (or the unpaired point).
    svg.addEventListener("keydown", (event) => {
      if (!event.target.classList || !event.target.classList.contains("point") || !state.selected) return;
      const step = event.shiftKey ? NUDGE_SHIFT_PX : NUDGE_PX;
      const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
      if (moves[event.key]) {
        event.preventDefault();
        nudge(...moves[event.key]);
      } else if (event.key === "Escape") {
        event.preventDefault();
        state.selected = null;
        event.target.blur();
        loupe.hide();
        draw();
      } else if (event.key === "Delete" || event.key === "Backspace") {
        event.preventDefault();
        loupe.hide();
        if (state.selected.index === null) { state.pending = null; state.selected = null; draw(); }
        else deletePair(state.selected.index);
      }
    });
  }

  function showError(message) {
    state.fit = { ...state.fit, error: message, fitted: false };
    renderTable();
  }

  // A click that ends a marker's press (it was selected or dragged) adds nothing.
  const onMarker = (event) => event.target.classList.contains("point") || performance.now() - lastMarkerUp < 50;

  if (cameraSvg) {
    fitViewBox(cameraSvg, cameraImg);
    cameraSvg.addEventListener("click", (event) => {
      if (onMarker(event)) return;
      const p = clickPoint(cameraSvg, event);
      if (mode("camera-mode") === "roi") { state.roiDraft.push(p); draw(); return; }
      if (mode("camera-mode") === "lines") { state.lineDraft.push(p); draw(); return; }
      if (mode("camera-mode") === "region") { state.regionDraft.push(p); draw(); return; }
      addHalf({ image: p });
    });
  }
  if (planSvg) {
    fitViewBox(planSvg, planImg);
    planSvg.addEventListener("click", (event) => {
      if (onMarker(event)) return;
      const p = clickPoint(planSvg, event);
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
    refreshChecklist();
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
    refreshChecklist();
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
    refreshChecklist();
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
    refreshChecklist();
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
    const shown = document.getElementById("overlay-opacity-value");
    opacity.addEventListener("input", () => {
      overlay.style.opacity = opacity.value / 100;
      if (shown) shown.textContent = `${opacity.value}%`;
    });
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

  // ---- the checklist (calibration/checklist.py) --------------------------------------------
  // Rendered by the server; after each change saved here it is asked for again and each step's words
  // replaced (text only: the server's words, never markup). Each step is one line (the full words in its
  // title), so new words never move the panes below while the user is clicking on them.
  function renderChecklist(list) {
    const root = document.getElementById(`checklist-${cameraId}`);
    if (!root) return;
    for (const step of list.steps) {
      const item = root.querySelector(`li[data-step="${step.key}"]`);
      if (!item) continue;
      item.className = `step step-${step.state}`;
      item.dataset.state = step.state;
      item.title = `${step.title}: ${step.detail}`;
      item.querySelector(".step-state").textContent = step.state_label;
      item.querySelector(".step-detail").textContent = step.detail;
      const fix = item.querySelector(".step-fix");
      fix.textContent = step.fix_label;
      fix.setAttribute("href", step.fix_url);
    }
  }
  async function refreshChecklist() {
    const result = await apiJson("GET", `/api/cameras/${cameraId}/checklist`);
    if (result.ok) renderChecklist(result.data);
  }
  // A step's link (#step-scale, #step-zones, #step-roi, #intrinsics, #pairs) opens the tool it names.
  const STEP_TOOLS = { "#step-scale": ["plan-mode", "scale"], "#step-zones": ["plan-mode", "zone"], "#step-roi": ["camera-mode", "roi"] };
  function openStep() {
    const tool = STEP_TOOLS[location.hash];
    if (tool) {
      const radio = document.querySelector(`input[name=${tool[0]}][value=${tool[1]}]`);
      if (radio) {
        radio.checked = true;
        radio.dispatchEvent(new Event("change"));
        radio.closest("section").scrollIntoView({ block: "start" });
      }
    } else if (location.hash === "#intrinsics") {
      document.getElementById("intrinsics").open = true;
    }
  }
  window.addEventListener("hashchange", openStep);
  openStep();

  window.workbench = state;  // for the browser tests and the curious
  draw();
})();
