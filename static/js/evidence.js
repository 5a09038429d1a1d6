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

setUpEvidence();
document.addEventListener("fragments-refreshed", setUpEvidence);
