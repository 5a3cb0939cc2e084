// The output surface: the engine's values of one output over two inputs, as a 3-D surface and
// a heat map with the decision threshold; redrawn whenever the draft changes. The plots take
// their boxes' size (workbench.css), so they never spill out of the panel.
(() => {
  const pick = (id) => document.getElementById(id);
  const output = pick("surface-output"), xAxis = pick("surface-x"), yAxis = pick("surface-y");
  const difference = pick("surface-difference"), heldBox = pick("surface-held");
  const message = pick("surface-message"), solid = pick("surface-3d"), map = pick("surface-map");
  const held = {};
  let inputs = [], busy = false, again = false, shape = "";

  function options(select, names, preferred) {
    const keep = names.includes(select.value) ? select.value : preferred;
    select.replaceChildren(...names.map((name) => new Option(name, name)));
    select.value = keep ?? names[0] ?? "";
  }

  function heldSliders() {
    heldBox.replaceChildren();
    for (const v of inputs) {
      if (v.name === xAxis.value || v.name === yAxis.value) continue;
      if (!(v.name in held) || held[v.name] < v.min || held[v.name] > v.max) held[v.name] = (v.min + v.max) / 2;
      const row = document.createElement("div");
      row.className = "param";
      const label = Object.assign(document.createElement("label"), { textContent: `${v.name} held at` });
      const slider = Object.assign(document.createElement("input"), {
        type: "range", min: v.min, max: v.max, step: (v.max - v.min) / 100, value: held[v.name],
      });
      slider.setAttribute("aria-label", `surface ${v.name}`);
      const shown = Object.assign(document.createElement("output"), { textContent: Number(held[v.name]).toPrecision(3) });
      slider.addEventListener("change", () => { held[v.name] = Number(slider.value); shown.textContent = Number(slider.value).toPrecision(3); draw(); });
      row.append(label, slider, shown);
      heldBox.append(row);
    }
  }

  function build(variables) {
    inputs = variables.filter((v) => v.role === "input");
    const outputs = variables.filter((v) => v.role === "output").map((v) => v.name);
    const names = inputs.map((v) => v.name);
    const key = `${names.join("|")}>${outputs.join("|")}`;
    if (key !== shape) {
      shape = key;
      options(output, outputs, outputs.includes("nurse_call") ? "nurse_call" : outputs[0]);
      options(xAxis, names, names.includes("emotion") ? "emotion" : names[0]);
      options(yAxis, names, names.includes("head") ? "head" : names.find((n) => n !== xAxis.value));
    }
    heldSliders();
  }

  function show(data) {
    const title = data.difference ? `${data.output}: draft − active` : data.output;
    const layout3d = {
      margin: { t: 10, r: 10, b: 10, l: 10 },
      scene: { xaxis: { title: { text: data.x.name } }, yaxis: { title: { text: data.y.name } }, zaxis: { title: { text: title } } },
    };
    const colours = data.difference ? "RdBu" : "Viridis";
    Plotly.react(solid, [{ type: "surface", x: data.x.values, y: data.y.values, z: data.z, colorscale: colours, showscale: false }], layout3d, { displaylogo: false, responsive: true });
    const traces = [{ type: "heatmap", x: data.x.values, y: data.y.values, z: data.z, colorscale: colours, colorbar: { title: { text: title } } }];
    if (data.threshold !== null) {
      traces.push({
        type: "contour", x: data.x.values, y: data.y.values, z: data.z, name: `threshold ${data.threshold}`,
        contours: { coloring: "none", start: data.threshold, end: data.threshold, size: 1, showlabels: true },
        line: { color: "#fff", dash: "dash", width: 2 }, showscale: false, hoverinfo: "skip",
      });
    }
    Plotly.react(map, traces, {
      margin: { t: 10, r: 10, b: 40, l: 50 },
      xaxis: { title: { text: data.x.name } }, yaxis: { title: { text: data.y.name } },
    }, { displaylogo: false, responsive: true });
    map.dataset.draws = String(Number(map.dataset.draws || 0) + 1);
    map.dataset.held = JSON.stringify(data.held);
    message.textContent = "";
  }

  async function draw() {
    if (!output.value || !xAxis.value || !yAxis.value) return;
    if (busy) { again = true; return; }
    busy = true;
    try {
      const query = new URLSearchParams({ output: output.value, x: xAxis.value, y: yAxis.value });
      for (const [name, value] of Object.entries(held)) {
        if (name !== xAxis.value && name !== yAxis.value && inputs.some((v) => v.name === name)) query.set(`held.${name}`, value);
      }
      if (difference.checked) query.set("minus", "active");
      const response = await fetch(`${Workbench.urls.surface}?${query}`, { credentials: "same-origin" });
      const data = await response.json();
      if (response.ok) show(data); else message.textContent = data.error;
    } finally {
      busy = false;
      if (again) { again = false; draw(); }
    }
  }

  for (const select of [output, xAxis, yAxis]) select.addEventListener("change", () => { heldSliders(); draw(); });
  difference.addEventListener("change", draw);
  document.addEventListener("draft:state", (event) => { build(event.detail.variables); draw(); });
})();
