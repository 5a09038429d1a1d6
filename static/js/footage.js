// The study page's picture-quality timeline: one row per camera, each window green (usable) or red (not), its
// reasons on hover. The figure comes embedded (json_script, named by the element's data-figure).
"use strict";

(function drawFootageTimeline() {
  const element = document.getElementById("footage-timeline");
  if (!element || typeof Plotly === "undefined") return;
  const source = document.getElementById(element.dataset.figure);
  if (!source) return;
  const figure = JSON.parse(source.textContent);
  const config = {
    responsive: true,
    displaylogo: false,
    showSendToCloud: false,
    showEditInChartStudio: false,
    showLink: false,
    plotlyServerURL: "",
    modeBarButtonsToRemove: ["sendChartToCloud", "sendDataToCloud", "editInChartStudio"],
  };
  Plotly.newPlot(element, figure.data, figure.layout, config).then(() => {
    element.dataset.drawn = "1";
  });
})();
