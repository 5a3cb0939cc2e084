// A patient's emotion timeline (plotly.js from the plotly package), extended live from the ward socket.
const box = document.getElementById("timeline");
const live = document.getElementById("live");
const MODALITIES = ["face", "speech", "gesture"];

const traces = [
  { name: "valence", line: { color: "#0b6e8a", width: 2 } },
  // Over long periods a point sums up a minute or an hour: its lowest valence keeps the dips.
  { name: "valence (lowest)", line: { color: "#0b6e8a", width: 1, dash: "dot" } },
  ...MODALITIES.map((m) => ({ name: `${m}: negative`, line: { width: 1, dash: "dot" }, visible: "legendonly" })),
  { name: "C: call the nurses", line: { color: "#b3261e" } },
  { name: "C: smile", line: { color: "#1e6b3a" } },
  { name: "called the nurses", mode: "markers", marker: { symbol: "triangle-up", size: 12, color: "#b3261e" } },
  { name: "smiled", mode: "markers", marker: { symbol: "star", size: 11, color: "#1e6b3a" } },
  { name: "recording started", mode: "markers", marker: { symbol: "square", size: 8, color: "#5b6675" } },
].map((trace) => ({ x: [], y: [], customdata: [], type: "scattergl", mode: "lines", ...trace }));

function values(point) {
  const marker = (flag, value) => (flag ? value : null);
  return [
    point.valence,
    point.summed ? point.valence_min : null,
    ...MODALITIES.map((m) => point.negative[m]),
    point.appraisal.call,
    point.appraisal.smile,
    marker(point.call_raised, point.appraisal.call),
    marker(point.changes.smile === "started", point.appraisal.smile),
    marker(point.changes.record === "started", 0),
  ];
}

// Points are drawn at the hospital's wall-clock time; each keeps its own moment (customdata).
function add(points) {
  const update = { x: traces.map(() => []), y: traces.map(() => []), customdata: traces.map(() => []) };
  for (const point of points) {
    const x = RNATime.plotted(point.ts);
    values(point).forEach((value, index) => {
      if (value === null || value === undefined) return;
      update.x[index].push(x);
      update.y[index].push(value);
      update.customdata[index].push(point.ts);
    });
  }
  Plotly.extendTraces(box, update, traces.map((_, index) => index));
}

// The state line above the timeline follows the newest decision.
function showNow(point) {
  const now = document.getElementById("now");
  if (!now) return;
  now.className = `now mood-${point.mood.replace(/ /g, "-")}`;
  now.querySelector('[data-field="mood"]').textContent = point.mood;
  now.querySelector('[data-field="valence"]').textContent =
    point.valence === null ? "" : `valence ${point.valence.toFixed(2)}`;
  now.querySelector('[data-field="decision"]').replaceChildren(RNATime.element(point.ts, "ago"));
}

const layout = {
  margin: { t: 10, r: 10, b: 40, l: 40 },
  height: 360,
  yaxis: { range: [-1.05, 1.05], title: "valence / C" },
  xaxis: RNATime.axis({
    rangeselector: {
      buttons: [
        { count: 1, label: "1 min", step: "minute", stepmode: "backward" },
        { count: 10, label: "10 min", step: "minute", stepmode: "backward" },
        { count: 1, label: "1 h", step: "hour", stepmode: "backward" },
        { count: 1, label: "1 day", step: "day", stepmode: "backward" },
        { step: "all", label: "all" },
      ],
    },
  }),
  legend: { orientation: "h" },
};

async function showMoment(iso) {
  const panel = document.getElementById("moment");
  const field = (name) => panel.querySelector(`[data-field="${name}"]`);
  const at = new Date(iso);
  const response = await fetch(`${box.dataset.momentUrl}?at=${encodeURIComponent(at.toISOString())}`, {
    credentials: "same-origin",
  });
  const moment = await response.json();
  panel.hidden = false;
  field("when").textContent = RNATime.full(at);
  field("explanation").replaceChildren();
  if (!moment.frame) {
    field("message").textContent = moment.message || moment.error;
    field("figure").hidden = true;
    field("recording").hidden = true;
    return;
  }
  const seen = RNATime.clock(moment.ts);
  const sound = moment.sound_db === null ? "sound not measured" : `${moment.sound_db.toFixed(0)} dB`;
  field("message").textContent = `The frame recorded at ${seen}, ${sound}.`;
  field("frame").src = moment.frame;
  field("frame").dataset.observation = String(moment.observation);
  field("figure").hidden = false;
  const decision = moment.decision;
  field("caption").textContent = decision
    ? `Decided: ${decision.actions.join(", ").replace(/_/g, " ") || "no action"}; ${decision.expression}` +
      (decision.call_raised ? "; called the nurses" : "")
    : "No decision was made from this frame.";
  for (const line of decision ? decision.explanation : []) {
    const item = document.createElement("li");
    item.textContent = line;
    field("explanation").append(item);
  }
  field("recording").href = moment.recording;
  field("recording").hidden = false;
}

// The period shown: the server answers any period with a bounded number of points.
async function load(hours) {
  const response = await fetch(`${box.dataset.url}?hours=${hours}`, { credentials: "same-origin" });
  const data = await response.json();
  await Plotly.react(box, traces.map((trace) => ({ ...trace, x: [], y: [], customdata: [] })), layout);
  add(data.points);
  box.dataset.points = String(data.points.length);
  box.dataset.hours = String(hours);
  document.getElementById("timeline-empty").hidden = data.points.length > 0;
}

async function start() {
  await Plotly.newPlot(box, traces, layout, { responsive: true, displaylogo: false });
  if (box.dataset.momentUrl) box.on("plotly_click", (event) => showMoment(event.points[0].customdata));
  for (const button of document.querySelectorAll(".timeline-window button")) {
    button.addEventListener("click", async () => {
      for (const other of document.querySelectorAll(".timeline-window button")) {
        other.setAttribute("aria-pressed", String(other === button));
      }
      await load(Number(button.dataset.hours));
    });
  }
  await load(24);
  connect();
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const socket = new WebSocket(`${scheme}://${location.host}/ws/wards/${box.dataset.ward}/`);
  socket.onopen = () => { live.dataset.state = "live"; live.textContent = "live"; };
  socket.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.kind !== "decision" || String(message.data.patient) !== box.dataset.patient) return;
    add([message.data]);
    showNow(message.data);
    box.dataset.points = String(Number(box.dataset.points || 0) + 1);
    document.getElementById("timeline-empty").hidden = true;
  };
  socket.onclose = () => {
    live.dataset.state = "reconnecting";
    live.textContent = "reconnecting…";
    setTimeout(connect, 2000);
  };
}

start();
