// A patient's report: decisions per day, stacked by emotion state (words in the legend too).
const data = JSON.parse(document.getElementById("mood-data").textContent);
const colours = { distressed: "#c0392b", calm: "#2e86c1", content: "#27ae60", "not read": "#aaaaaa" };
Plotly.newPlot(
  "mood-chart",
  Object.entries(data.moods).map(([mood, counts]) => ({
    type: "bar",
    name: mood,
    x: data.days,
    y: counts,
    marker: { color: colours[mood] },
  })),
  {
    barmode: "stack",
    margin: { t: 10, r: 10, b: 40, l: 50 },
    yaxis: { title: { text: "decisions" } },
    xaxis: RNATime.axis(),
  },
  { responsive: true, displaylogo: false },
);
