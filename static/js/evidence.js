// The conflict page's video evidence: every camera's clip covers the same study-clock window at
// the same frame times, so one set of controls plays, pauses, steps and seeks them together.
// The first video leads; the others are pulled back into step when they drift by more than a frame.
"use strict";

function setUpEvidence() {
  const controls = document.getElementById("evidence-controls");
  const videos = Array.from(document.querySelectorAll("video.evidence-video"));
  if (!controls || videos.length === 0 || controls.dataset.bound === "1") return;
  controls.dataset.bound = "1";
  const windowS = parseFloat(controls.dataset.window);
  const frame = 1 / parseFloat(controls.dataset.fps);
  const lead = videos[0];
  const play = document.getElementById("evidence-play");
  const seek = document.getElementById("evidence-seek");
  const label = document.getElementById("evidence-time");

  function show(time) {
    seek.value = String(time);
    const offset = time - windowS;
    label.textContent = `${offset >= 0 ? "+" : "−"}${Math.abs(offset).toFixed(1)} s from min TTC`;
  }

  function seekAll(time) {
    const clamped = Math.max(0, Math.min(2 * windowS, time));
    for (const video of videos) video.currentTime = clamped;
    show(clamped);
  }

  function pauseAll() {
    for (const video of videos) video.pause();
    play.textContent = "▶ Play";
  }

  play.addEventListener("click", () => {
    if (lead.paused) {
      if (lead.ended || lead.currentTime >= 2 * windowS - frame / 2) seekAll(0);
      for (const video of videos) video.play().catch(() => {});
      play.textContent = "❚❚ Pause";
    } else {
      pauseAll();
    }
  });
  document.getElementById("evidence-back").addEventListener("click", () => { pauseAll(); seekAll(lead.currentTime - frame); });
  document.getElementById("evidence-forward").addEventListener("click", () => { pauseAll(); seekAll(lead.currentTime + frame); });
  document.getElementById("evidence-min").addEventListener("click", () => { pauseAll(); seekAll(windowS); });
  seek.addEventListener("input", () => { pauseAll(); seekAll(parseFloat(seek.value)); });
  lead.addEventListener("timeupdate", () => {
    show(lead.currentTime);
    if (lead.paused) return;
    for (const video of videos.slice(1)) {
      if (Math.abs(video.currentTime - lead.currentTime) > frame) video.currentTime = lead.currentTime;
    }
  });
  lead.addEventListener("ended", pauseAll);
  // Open at the moment of the minimum TTC.
  for (const video of videos) {
    const start = () => { video.currentTime = windowS; };
    if (video.readyState >= 1) start(); else video.addEventListener("loadedmetadata", start, { once: true });
  }
  show(windowS);
}

// One click enlarges a camera to the evidence column's width (again: back); "Full screen" fills the screen.
function enlarge(figure, on) {
  const grid = figure.closest(".evidence-grid");
  for (const other of grid.querySelectorAll(".evidence-camera.enlarged")) {
    if (other !== figure) setEnlarged(other, false);
  }
  setEnlarged(figure, on);
  if (on) figure.scrollIntoView({ block: "nearest" });
}

function setEnlarged(figure, on) {
  figure.classList.toggle("enlarged", on);
  const button = figure.querySelector(".evidence-enlarge");
  if (button) {
    button.setAttribute("aria-pressed", on ? "true" : "false");
    button.textContent = on ? "Smaller" : "Enlarge";
  }
}

function setUpEnlarge() {
  for (const figure of document.querySelectorAll(".evidence-camera")) {
    if (figure.dataset.enlargeBound === "1") continue;
    figure.dataset.enlargeBound = "1";
    const toggle = () => enlarge(figure, !figure.classList.contains("enlarged"));
    const button = figure.querySelector(".evidence-enlarge");
    const video = figure.querySelector("video.evidence-video");
    if (button) button.addEventListener("click", toggle);
    if (video) video.addEventListener("click", toggle);
    const full = figure.querySelector(".evidence-fullscreen");
    if (full) {
      full.addEventListener("click", () => {
        if (document.fullscreenElement) document.exitFullscreen();
        else if (figure.requestFullscreen) figure.requestFullscreen().catch(() => enlarge(figure, true));
      });
    }
  }
}

// Keys: space plays or pauses, the arrows step one frame, f enlarges the first camera, Esc makes it small again.
document.addEventListener("keydown", (event) => {
  const active = document.activeElement;
  const typing = active && ["INPUT", "TEXTAREA", "SELECT"].includes(active.tagName);
  if (typing || event.ctrlKey || event.metaKey || event.altKey) return;
  const click = (id) => {
    const button = document.getElementById(id);
    if (!button) return false;
    button.click();
    return true;
  };
  let done = false;
  if (event.key === " " && !(active && active.tagName === "BUTTON")) done = click("evidence-play");
  else if (event.key === "ArrowLeft") done = click("evidence-back");
  else if (event.key === "ArrowRight") done = click("evidence-forward");
  else if (event.key === "f") {
    const figure = document.querySelector(".evidence-camera.enlarged") || document.querySelector(".evidence-camera");
    if (figure && figure.querySelector("video")) { enlarge(figure, !figure.classList.contains("enlarged")); done = true; }
  } else if (event.key === "Escape") {
    const figure = document.querySelector(".evidence-camera.enlarged");
    if (figure && !document.fullscreenElement) { enlarge(figure, false); done = true; }
  }
  if (done) event.preventDefault();
});

function setUpAll() {
  setUpEvidence();
  setUpEnlarge();
}

setUpAll();
document.addEventListener("fragments-refreshed", setUpAll);
