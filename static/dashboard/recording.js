// Plays a visit's recorded frames at the pace they were recorded, with what the robot decided,
// and moves a cursor along the visit's emotion curve; a click on the curve jumps there.
const frames = JSON.parse(document.getElementById("frames").textContent);
const image = document.getElementById("frame");
const caption = document.getElementById("caption");
const position = document.getElementById("position");
const play = document.getElementById("play");
const curve = document.getElementById("recording-timeline");
let timer = null;

// Drawn at the hospital's wall-clock time, as every page writes it.
const isoOf = (frame) => RNATime.plotted(frame.ts * 1000);

function cursorAt(frame) {
  if (!curve || !curve.layout) return;
  const x = isoOf(frame);
  Plotly.relayout(curve, {
    "shapes[0].x0": x,
    "shapes[0].x1": x,
  });
  curve.dataset.cursor = String(frame.observation);
}

function show(index) {
  const frame = frames[index];
  if (!frame) return;
  image.src = frame.url;
  image.dataset.observation = String(frame.observation);
  position.value = index;
  const when = RNATime.clock(frame.ts * 1000);
  const call = frame.call === null ? "no decision" : `call the nurses ${frame.call.toFixed(2)}`;
  const actions = frame.actions.length ? frame.actions.join(", ").replace(/_/g, " ") : "no action";
  const sound = frame.sound_db === null ? "sound not measured" : `${frame.sound_db.toFixed(0)} dB`;
  caption.textContent = `${when}: ${sound}; ${call}; ${actions}`;
  cursorAt(frame);
}

function stop() {
  clearTimeout(timer);
  timer = null;
  play.textContent = "Play";
}

function next(index) {
  show(index);
  if (index + 1 >= frames.length) return stop();
  // Real time between frames, but never stalls longer than two seconds on a gap.
  const wait = Math.min(2000, Math.max(50, (frames[index + 1].ts - frames[index].ts) * 1000));
  timer = setTimeout(() => next(index + 1), wait);
}

play.addEventListener("click", () => {
  if (timer) return stop();
  play.textContent = "Pause";
  next(Number(position.value));
});
position.addEventListener("input", () => { stop(); show(Number(position.value)); });

async function drawCurve() {
  if (!curve || !window.Plotly || !frames.length) return;
  const x = frames.map(isoOf);
  await Plotly.newPlot(
    curve,
    [
      { name: "valence", x, y: frames.map((f) => f.valence), type: "scatter", mode: "lines+markers", marker: { size: 4 } },
      { name: "C: call the nurses", x, y: frames.map((f) => f.call), type: "scatter", mode: "lines", line: { color: "#b3261e" } },
    ],
    {
      height: 220,
      margin: { t: 10, r: 10, b: 40, l: 40 },
      yaxis: { range: [-1.05, 1.05] },
      xaxis: RNATime.axis(),
      legend: { orientation: "h" },
      shapes: [{ type: "line", xref: "x", yref: "paper", x0: x[0], x1: x[0], y0: 0, y1: 1, line: { color: "#222", width: 2 } }],
    },
    { responsive: true, displaylogo: false },
  );
  curve.on("plotly_click", (event) => {
    stop();
    show(event.points[0].pointIndex);
  });
}

// Opened from a moment of the patient's timeline: start at that frame.
const wanted = new URLSearchParams(location.search).get("at");
const start = Math.max(0, frames.findIndex((frame) => String(frame.observation) === wanted));
drawCurve().then(() => show(start));
show(start);
