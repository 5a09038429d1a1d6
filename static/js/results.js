// Plots of the results pages, drawn with the plotly.js that the app serves (/vendor/plotly.min.js).
// Figures come embedded (<script type="application/json"> from json_script, named by data-figure)
// or are fetched (data-src: the overview's downsampled trajectories, with the replay slider).
"use strict";

// Agency CCTV data never leaves the app: no "Share chart..." (it posts the figure to Plotly's cloud), no
// destination for it, no links to plotly.com.
const PLOT_CONFIG = {
  responsive: true,
  displaylogo: false,
  showSendToCloud: false,
  showEditInChartStudio: false,
  showLink: false,
  plotlyServerURL: "",
  modeBarButtonsToRemove: ["sendChartToCloud", "sendDataToCloud", "editInChartStudio"],
};
const TYPED = { f4: Float32Array, f8: Float64Array, i4: Int32Array, i2: Int16Array, u1: Uint8Array, i1: Int8Array };

// A plotly.js typed-array spec {dtype, bdata, shape?} as a typed array (rows of one for 2-D).
function decodeTyped(spec) {
  const binary = atob(spec.bdata);
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; i += 1) bytes[i] = binary.charCodeAt(i);
  const flat = new TYPED[spec.dtype](bytes.buffer);
  if (!spec.shape) return flat;
  const [rows, cols] = String(spec.shape).split(",").map(Number);
  const out = new Array(rows);
  for (let r = 0; r < rows; r += 1) out[r] = flat.subarray(r * cols, (r + 1) * cols);
  return out;
}

function hydrate(value) {
  if (Array.isArray(value)) return value.map(hydrate);
  if (value && typeof value === "object") {
    if (typeof value.bdata === "string" && typeof value.dtype === "string") return decodeTyped(value);
    const out = {};
    for (const [key, item] of Object.entries(value)) out[key] = hydrate(item);
    return out;
  }
  return value;
}

async function drawFigure(element, figure) {
  const fig = hydrate(figure);
  element.innerHTML = "";
  await Plotly.newPlot(element, { data: fig.data, layout: fig.layout, frames: fig.frames || [], config: PLOT_CONFIG });
  if (element.dataset.click === "link") {
    element.on("plotly_click", (event) => {
      const point = event.points && event.points[0];
      if (point && typeof point.customdata === "string") window.location.href = point.customdata;
    });
  }
  return element;
}

function clockOf(seconds) {
  const s = ((Math.round(seconds) % 86400) + 86400) % 86400;
  const pad = (n) => String(n).padStart(2, "0");
  return `${pad(Math.floor(s / 3600))}:${pad(Math.floor((s % 3600) / 60))}:${pad(s % 60)}`;
}

// The overview's time slider: a marker where each road user is at the chosen time, drawn in a small
// SVG layer over the plot (placed with the plot's axes), so that moving the slider never redraws
// the hundreds of thousands of path points underneath.
const SVG_NS = "http://www.w3.org/2000/svg";

function setupReplay(element, replay) {
  const panel = document.getElementById("replay");
  const slider = document.getElementById("replay-time");
  const clock = document.getElementById("replay-clock");
  const play = document.getElementById("replay-play");
  const speed = document.getElementById("replay-speed");
  if (!panel || !slider) return;
  const paths = element.data.filter((trace) => trace.meta && trace.meta.role === "paths");
  const times = paths.map((trace) => Float32Array.from(trace.customdata, (row) => row[2]));
  const half = replay.step / 2;
  const layer = document.createElementNS(SVG_NS, "svg");
  layer.classList.add("replay-layer");
  element.appendChild(layer);
  slider.min = String(replay.t_min);
  slider.max = String(replay.t_max);
  slider.step = String(replay.step);
  slider.value = String(replay.t_min);
  panel.hidden = false;
  let current = replay.t_min;

  function show(t) {
    current = t;
    const layout = element._fullLayout;
    const xa = layout.xaxis;
    const ya = layout.yaxis;
    layer.setAttribute("width", String(layout.width));
    layer.setAttribute("height", String(layout.height));
    const circles = [];
    paths.forEach((trace, k) => {
      const tk = times[k];
      for (let i = 0; i < tk.length; i += 1) {
        if (!(Math.abs(tk[i] - t) <= half)) continue; // NaN rows separate the tracks
        const px = xa._offset + xa.l2p(trace.x[i]);
        const py = ya._offset + ya.l2p(trace.y[i]);
        if (px < xa._offset || px > xa._offset + xa._length || py < ya._offset || py > ya._offset + ya._length) continue;
        const circle = document.createElementNS(SVG_NS, "circle");
        circle.setAttribute("cx", px.toFixed(1));
        circle.setAttribute("cy", py.toFixed(1));
        circle.setAttribute("r", "5");
        circle.setAttribute("fill", trace.line.color);
        circles.push(circle);
      }
    });
    layer.replaceChildren(...circles);
    clock.textContent = `${clockOf(replay.start_s + t)} (t = ${t.toFixed(1)} s)`;
    element.dataset.replayTime = String(t);
  }

  let timer = null;
  function stop() { clearInterval(timer); timer = null; play.textContent = "▶ Play"; }
  slider.addEventListener("input", () => show(Number(slider.value)));
  element.on("plotly_afterplot", () => show(current)); // zoom, pan, resize
  play.addEventListener("click", () => {
    if (timer) { stop(); return; }
    play.textContent = "❚❚ Pause";
    timer = setInterval(() => {
      const next = Number(slider.value) + Number(speed.value) * 0.1;
      if (next > replay.t_max) { stop(); return; }
      slider.value = String(next);
      show(Number(slider.value));
    }, 100);
  });
  show(replay.t_min);
}

async function drawOverview(element) {
  const note = document.getElementById("overview-note");
  const response = await fetch(element.dataset.src, { credentials: "same-origin" });
  const payload = await response.json();
  if (!payload.figure) {
    element.innerHTML = "";
    note.textContent = payload.message;
    return;
  }
  await drawFigure(element, payload.figure);
  note.textContent = `${payload.points.toLocaleString()} points of ${payload.tracks.toLocaleString()} road users `
    + `(downsampled to one every ${payload.replay.step.toFixed(1)} s at most). Click a trajectory to open its road user.`;
  const template = element.dataset.trackUrl;
  element.on("plotly_click", (event) => {
    const point = event.points && event.points[0];
    if (!point || !point.data.meta || point.data.meta.role !== "paths") return;
    const id = point.text !== undefined && point.text !== "" ? point.text : point.customdata[0];
    window.location.href = template.replace("__id__", encodeURIComponent(String(id)));
  });
  setupReplay(element, payload.replay);
  element.dataset.ready = "1";
}

document.addEventListener("DOMContentLoaded", () => {
  document.querySelectorAll("[data-figure]").forEach((element) => {
    const source = document.getElementById(element.dataset.figure);
    drawFigure(element, JSON.parse(source.textContent)).then(() => { element.dataset.ready = "1"; });
  });
  document.querySelectorAll("[data-src]").forEach((element) => { drawOverview(element); });
  const print = document.getElementById("print-report");
  if (print) print.addEventListener("click", () => window.print());
  window.addEventListener("beforeprint", () => {
    document.querySelectorAll(".js-plotly-plot").forEach((element) => Plotly.Plots.resize(element));
  });
});
