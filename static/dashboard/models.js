// Each evaluation's confusion matrix as a heatmap: rows the true class, columns the predicted.
const heatmaps = JSON.parse(document.getElementById("heatmaps").textContent);
for (const element of document.querySelectorAll("[data-heatmap]")) {
  const matrix = heatmaps[Number(element.dataset.heatmap)];
  Plotly.newPlot(
    element,
    [
      {
        type: "heatmap",
        x: matrix.x,
        y: matrix.y,
        z: matrix.z,
        zmin: 0,
        zmax: 100,
        colorscale: [
          [0, "#f4f8fb"],
          [1, "#0b6e8a"],
        ],
        texttemplate: "%{z:.1f}",
        hovertemplate: "true %{y}, predicted %{x}: %{z:.1f}%<extra></extra>",
        colorbar: { title: { text: "%" } },
      },
    ],
    {
      height: 360,
      margin: { t: 70, l: 70 },
      xaxis: { title: { text: "predicted" }, side: "top", type: "category" },
      yaxis: { title: { text: "true" }, autorange: "reversed", type: "category" },
    },
    { displaylogo: false, responsive: true },
  );
}
