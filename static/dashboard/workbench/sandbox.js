// What if: a slider per input; the server's engine answers with outputs, each rule's
// firing strength, the aggregated output sets and the appraisal. One request at a time.
(() => {
  const inputsBox = document.getElementById("sandbox-inputs");
  const outputs = document.querySelector("#sandbox-outputs tbody");
  const rulesTable = document.querySelector("#sandbox-rules tbody");
  const appraisal = document.querySelector("#sandbox-appraisal tbody");
  const plot = document.getElementById("sandbox-plot");
  const values = {};
  let confidence = 0.9;
  let busy = false, again = false, shape = "";

  const fmt = (v) => (v === null || v === undefined ? "—" : Number(v).toFixed(3));
  const cell = (text) => Object.assign(document.createElement("td"), { textContent: text });

  function slider(name, lo, hi, value, onMove) {
    const row = document.createElement("div");
    row.className = "param";
    const label = Object.assign(document.createElement("label"), { textContent: name });
    const input = Object.assign(document.createElement("input"), { type: "range", min: lo, max: hi, step: (hi - lo) / 200, value });
    input.setAttribute("aria-label", `sandbox ${name}`);
    const shown = Object.assign(document.createElement("output"), { textContent: Number(value).toPrecision(3) });
    input.addEventListener("input", () => { shown.textContent = Number(input.value).toPrecision(3); onMove(Number(input.value)); });
    row.append(label, input, shown);
    return row;
  }

  function build(variables) {
    const inputs = variables.filter((v) => v.role === "input");
    const key = inputs.map((v) => `${v.name}:${v.min}:${v.max}`).join("|");
    if (key === shape) return;
    shape = key;
    inputsBox.replaceChildren();
    inputs.forEach((v) => {
      if (!(v.name in values) || values[v.name] < v.min || values[v.name] > v.max) values[v.name] = (v.min + v.max) / 2;
      inputsBox.append(slider(v.name, v.min, v.max, values[v.name], (x) => { values[v.name] = x; evaluate(); }));
    });
    inputsBox.append(slider("perception confidence", 0, 1, confidence, (x) => { confidence = x; evaluate(); }));
  }

  function show(data) {
    outputs.replaceChildren(...Object.entries(data.outputs).map(([name, value]) => {
      const row = document.createElement("tr");
      row.dataset.output = name;
      row.append(cell(name), cell(fmt(value) + (data.defaulted.includes(name) ? " (default)" : "")));
      row.lastChild.className = "value";
      return row;
    }));
    rulesTable.replaceChildren(...data.rules.map((r) => {
      const row = document.createElement("tr");
      row.dataset.rule = String(r.rule);
      const bar = Object.assign(document.createElement("span"), { className: "bar" });
      bar.style.width = `${Math.round(r.strength * 120)}px`;
      const strength = cell(fmt(r.strength));
      strength.className = "strength";
      strength.prepend(bar, " ");
      row.append(cell(`Rule ${r.rule}`), strength, cell(r.text));
      return row;
    }));
    const a = data.appraisal;
    appraisal.replaceChildren(...Object.keys(a.c).map((b) => {
      const row = document.createElement("tr");
      row.dataset.behaviour = b;
      row.append(cell(b), cell(fmt(a.proposals.ea[b])), cell(fmt(a.proposals.fkbs[b])), cell(fmt(a.proposals.p[b])), cell(fmt(a.c[b])),
        cell(a.acts[b] ? `yes (≥ ${a.thresholds[b]})` : "no"));
      return row;
    }));
    const traces = Object.entries(data.aggregated).filter(([, xy]) => xy).map(([name, xy]) => ({ x: xy.x, y: xy.y, name, mode: "lines", fill: "tozeroy" }));
    Plotly.react(plot, traces, { margin: { t: 10, r: 10, b: 30, l: 40 }, yaxis: { range: [0, 1.05] }, legend: { orientation: "h" } }, { displaylogo: false, responsive: true });
    inputsBox.dataset.evaluations = String(Number(inputsBox.dataset.evaluations || 0) + 1);
  }

  async function evaluate() {
    if (busy) { again = true; return; }
    busy = true;
    try {
      const { ok, data } = await Workbench.post(Workbench.urls.sandbox, { inputs: values, confidence });
      if (ok) show(data);
    } finally {
      busy = false;
      if (again) { again = false; evaluate(); }
    }
  }

  document.addEventListener("draft:state", (event) => { build(event.detail.variables); evaluate(); });
})();
