// The site's plan shown turned by the site's rotation (north is not always up on a photo or a drawing),
// with a north arrow: calibration/plan_view.py says how much. Each `.plan-view[data-plan-rotation]` holds a
// `.plan-rotor` (the image and whatever is drawn on it, turned together with a CSS transform, so a click on
// it still lands on the image pixel under the pointer) and an optional `.north-arrow[data-north]`. The view
// is sized to the turned image's bounding box, at most the width of its container (and data-max-height).
"use strict";

(function () {
  function available(view) {
    const parent = view.parentElement;
    const style = getComputedStyle(parent);
    return parent.clientWidth - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
  }

  function layout(view) {
    const rotor = view.querySelector(".plan-rotor");
    const img = rotor && rotor.querySelector("img");
    const deg = Number(view.dataset.planRotation) || 0;
    if (!rotor || !img) return;
    if (!deg) {  // not turned: the page's own layout, untouched
      for (const node of [view, rotor, img]) node.removeAttribute("style");
      return;
    }
    if (!img.naturalWidth) return;
    const t = (deg * Math.PI) / 180, c = Math.abs(Math.cos(t)), s = Math.abs(Math.sin(t));
    const ratio = img.naturalHeight / img.naturalWidth;
    const maxHeight = Number(view.dataset.maxHeight) || Infinity;
    const width = Math.min(img.naturalWidth, available(view) / (c + ratio * s), maxHeight / (s + ratio * c));
    const height = width * ratio;
    const boxW = width * c + height * s, boxH = width * s + height * c;
    Object.assign(view.style, { width: `${boxW}px`, height: `${boxH}px` });
    Object.assign(rotor.style, {
      position: "absolute", width: `${width}px`, height: `${height}px`,
      left: `${(boxW - width) / 2}px`, top: `${(boxH - height) / 2}px`,
      transform: `rotate(${deg}deg)`, transformOrigin: "50% 50%",
    });
    Object.assign(img.style, { width: "100%", height: "100%", maxWidth: "none", maxHeight: "none" });
  }

  function arrow(view) {
    const north = view.querySelector(".north-arrow");
    if (!north || north.dataset.north === "") return;
    const turn = north.querySelector("svg");
    if (turn) turn.style.transform = `rotate(${Number(north.dataset.north)}deg)`;
  }

  const views = Array.from(document.querySelectorAll(".plan-view[data-plan-rotation]"));
  for (const view of views) {
    arrow(view);
    const img = view.querySelector(".plan-rotor img");
    if (img && !(img.complete && img.naturalWidth)) img.addEventListener("load", () => layout(view));
    layout(view);
  }
  window.addEventListener("resize", () => views.forEach(layout));
  window.planView = { layout };
})();
