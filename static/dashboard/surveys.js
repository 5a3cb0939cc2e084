// The average rating per question, as a bar chart beside the table.
const averages = JSON.parse(document.getElementById("survey-averages").textContent);
const questions = JSON.parse(document.getElementById("survey-questions").textContent);
const keys = Object.keys(questions);
Plotly.newPlot(
  "survey-chart",
  [{ type: "bar", x: keys.map((key) => questions[key]), y: keys.map((key) => averages[key]), marker: { color: "#0b6e8a" } }],
  { height: 320, margin: { t: 10, b: 80 }, yaxis: { range: [0, 3], title: "average (1 poor … 3 very good)" } },
  { displaylogo: false, responsive: true },
);
