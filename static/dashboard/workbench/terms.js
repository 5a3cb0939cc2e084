// The membership-function editor: each parameter a slider and a number box; the curve is
// redrawn while dragging and the term saved once the expert pauses (a drag, or a run of arrow
// presses, is one save). A move that would make the term invalid (a > b) is not taken.
(() => {
  const plot = document.getElementById("mf-plot");
  const variableSelect = document.getElementById("mf-variable");
  const termSelect = document.getElementById("mf-term");
  const paramsBox = document.getElementById("mf-params");
  const message = document.getElementById("mf-message");
  let variables = [];
  let editing = null; // {variable, term: {name, kind, params}}

  const sig = (x, a, c) => 0.5 * (1 + Math.tanh(0.5 * a * (x - c)));
  const up = (x, a, b) => (b > a ? Math.min(1, Math.max(0, (x - a) / (b - a))) : x >= a ? 1 : 0);
  const down = (x, c, d) => (d > c ? Math.min(1, Math.max(0, (d - x) / (d - c))) : x <= d ? 1 : 0);
  const smf = (x, a, b) => {
    if (x <= a) return 0;
    if (x <= (a + b) / 2) return 2 * ((x - a) / (b - a)) ** 2;
    if (x <= b) return 1 - 2 * ((x - b) / (b - a)) ** 2;
    return 1;
  };
  const zmf = (x, a, b) => 1 - smf(x, a, b);
  // The same formulas as fkbs.terms (MATLAB's), to redraw without waiting for the server.
  const MEMBERSHIP = {
    triangle: (x, [a, b, c]) => Math.min(up(x, a, b), down(x, b, c)),
    trapezoid: (x, [a, b, c, d]) => Math.min(up(x, a, b), down(x, c, d)),
    rectangle: (x, [a, b]) => (x >= a && x <= b ? 1 : 0),
    gaussian: (x, [m, s]) => Math.exp(-((x - m) ** 2) / (2 * s * s)),
    gauss2: (x, [m1, s1, m2, s2]) => (x <= m1 ? Math.exp(-((x - m1) ** 2) / (2 * s1 * s1)) : 1) * (x >= m2 ? Math.exp(-((x - m2) ** 2) / (2 * s2 * s2)) : 1),
    bell: (x, [a, b, c]) => 1 / (1 + Math.abs((x - c) / a) ** (2 * b)),
    sigmoid: (x, [a, c]) => sig(x, a, c),
    dsigmoid: (x, [a1, c1, a2, c2]) => Math.abs(sig(x, a1, c1) - sig(x, a2, c2)),
    psigmoid: (x, [a1, c1, a2, c2]) => sig(x, a1, c1) * sig(x, a2, c2),
    sshape: (x, [a, b]) => smf(x, a, b),
    zshape: (x, [a, b]) => zmf(x, a, b),
    pishape: (x, [a, b, c, d]) => smf(x, a, b) * zmf(x, c, d),
    singleton: (x, [v]) => (x === v ? 1 : 0),
    points: (x, p) => {
      const xs = p.filter((_, i) => i % 2 === 0), ys = p.filter((_, i) => i % 2 === 1);
      if (x <= xs[0]) return ys[0];
      for (let i = 1; i < xs.length; i++) if (x <= xs[i]) return xs[i] === xs[i - 1] ? ys[i] : ys[i - 1] + ((ys[i] - ys[i - 1]) * (x - xs[i - 1])) / (xs[i] - xs[i - 1]);
      return ys[ys.length - 1];
    },
  };
  const NAMES = {
    triangle: ["a", "b", "c"], trapezoid: ["a", "b", "c", "d"], rectangle: ["start", "end"],
    gaussian: ["mean", "sigma"], gauss2: ["mean1", "sigma1", "mean2", "sigma2"], bell: ["a", "b", "c"],
    sigmoid: ["a", "c"], dsigmoid: ["a1", "c1", "a2", "c2"], psigmoid: ["a1", "c1", "a2", "c2"],
    sshape: ["a", "b"], zshape: ["a", "b"], pishape: ["a", "b", "c", "d"], singleton: ["value"], constant: ["value"],
  };
  // Which parameters are positions on the variable's axis (the rest: widths, slopes).
  const ORDERED = new Set(["triangle", "trapezoid", "rectangle", "sshape", "zshape", "pishape"]);
  const KIND_OF_PARAM = {
    gaussian: ["pos", "width"], gauss2: ["pos", "width", "pos", "width"], bell: ["width", "slope", "pos"],
    sigmoid: ["steep", "pos"], dsigmoid: ["steep", "pos", "steep", "pos"], psigmoid: ["steep", "pos", "steep", "pos"],
    singleton: ["pos"], constant: ["pos"],
  };

  // The same checks as the engine's: a move that fails them is refused.
  function valid(kind, p) {
    const ordered = p.every((v, i) => i === 0 || p[i - 1] <= v);
    switch (kind) {
      case "triangle": return ordered && p[0] < p[2];
      case "trapezoid": return ordered && p[0] < p[3];
      case "rectangle": case "sshape": case "zshape": return p[0] < p[1];
      case "pishape": return p[0] < p[1] && p[1] <= p[2] && p[2] < p[3];
      case "gaussian": return p[1] > 0;
      case "gauss2": return p[1] > 0 && p[3] > 0;
      case "bell": return p[0] !== 0 && p[1] > 0;
      default: return p.every(Number.isFinite);
    }
  }

  function variable() { return variables.find((v) => v.name === variableSelect.value) || variables[0]; }

  function curve(v, term) {
    const f = MEMBERSHIP[term.kind];
    if (!f) return term.curve || { x: [], y: [] };
    const n = 400, xs = [];
    for (let i = 0; i <= n; i++) xs.push(v.min + ((v.max - v.min) * i) / n);
    const breaks = term.kind === "points" ? term.params.filter((_, i) => i % 2 === 0) : term.params;
    breaks.forEach((b) => { if (b >= v.min && b <= v.max) xs.push(b); });
    xs.sort((a, b) => a - b);
    return { x: xs, y: xs.map((x) => f(x, term.params)) };
  }

  function draw() {
    const v = variable();
    if (!v) return;
    const traces = v.terms.map((t) => {
      const shown = editing && editing.variable === v.name && editing.term.name === t.name ? editing.term : t;
      const c = curve(v, shown);
      return { x: c.x, y: c.y, name: t.name, mode: "lines", line: { width: t.name === termSelect.value ? 3 : 1.5 } };
    });
    Plotly.react(plot, traces, {
      margin: { t: 10, r: 10, b: 40, l: 40 }, xaxis: { range: [v.min, v.max], title: v.name },
      yaxis: { range: [-0.02, 1.05], title: "membership" }, legend: { orientation: "h" },
    }, { displaylogo: false, responsive: true });
    plot.dataset.redraws = String(Number(plot.dataset.redraws || 0) + 1);
  }

  function span(v, kind, value) {
    const width = v.max - v.min;
    switch (kind) {
      case "width": return [width / 1000, Math.max(width, value * 2)];
      case "slope": return [0.1, Math.max(10, value * 2)];
      case "steep": { const k = Math.max(Math.abs(value) * 2, 40 / width); return [-k, k]; }
      default: return [Math.min(v.min, value), Math.max(v.max, value)];
    }
  }

  function paramKinds(term) {
    if (term.kind === "points") return term.params.map((_, i) => (i % 2 ? "y" : "pos"));
    if (ORDERED.has(term.kind)) return term.params.map(() => "pos");
    return KIND_OF_PARAM[term.kind] || term.params.map(() => "coef");
  }

  // A parameter is kept to its slider's precision: what the box shows is what is stored.
  const tidy = (value, step) => Number(Number(value).toFixed(Math.max(0, Math.ceil(-Math.log10(step)))));
  const SAVE_AFTER_MS = 600;
  let saveTimer = null, saving = false, again = false;

  function showParams() {
    const v = variable();
    const t = v && v.terms.find((term) => term.name === termSelect.value);
    paramsBox.replaceChildren();
    if (!t) return;
    editing = { variable: v.name, term: { name: t.name, kind: t.kind, params: [...t.params] } };
    const names = NAMES[t.kind] || t.params.map((_, i) => (t.kind === "points" ? (i % 2 ? `y${(i + 1) / 2}` : `x${i / 2 + 1}`) : `c${i}`));
    const kinds = paramKinds(t);
    const caption = document.createElement("p");
    caption.textContent = `${v.name}.${t.name}: ${t.kind}` + (t.used_by.length ? ` (used by rule ${t.used_by.join(", ")})` : " (used by no rule)");
    paramsBox.append(caption);
    t.params.forEach((value, i) => {
      const [lo, hi] = kinds[i] === "y" ? [0, 1] : kinds[i] === "coef" ? [-10, 10] : span(v, kinds[i], value);
      const step = (hi - lo) / 500;
      const row = document.createElement("div");
      row.className = "param";
      const label = Object.assign(document.createElement("label"), { textContent: names[i] });
      const slider = Object.assign(document.createElement("input"), { type: "range", min: lo, max: hi, step, value });
      slider.setAttribute("aria-label", `${t.name} ${names[i]} slider`);
      slider.dataset.param = String(i);
      const box = Object.assign(document.createElement("input"), { type: "number", step: "any", value });
      box.setAttribute("aria-label", `${t.name} ${names[i]}`);
      box.dataset.param = String(i);
      const take = (raw) => {
        const next = [...editing.term.params];
        next[i] = tidy(raw, step);
        if (!Number.isFinite(next[i]) || !valid(t.kind, next)) {
          slider.value = editing.term.params[i];
          box.value = editing.term.params[i];
          message.textContent = `${names[i]} cannot go there: the ${t.kind} would not be valid.`;
          return;
        }
        editing.term.params = next;
        slider.value = next[i];
        box.value = next[i];
        draw();
        queueSave();
      };
      slider.addEventListener("input", () => take(slider.value));
      box.addEventListener("change", () => take(box.value));
      row.append(label, slider, box);
      paramsBox.append(row);
    });
  }

  // The shown values, put in place without rebuilding the rows (the focus stays put).
  function showValues() {
    paramsBox.querySelectorAll("input[data-param]").forEach((input) => {
      input.value = editing.term.params[Number(input.dataset.param)];
    });
  }

  // One save per change: arrow presses and drags within SAVE_AFTER_MS are one edit, and
  // only the latest values are sent, one request at a time.
  function queueSave() {
    message.textContent = "Not saved yet…";
    clearTimeout(saveTimer);
    saveTimer = setTimeout(save, SAVE_AFTER_MS);
  }

  async function save() {
    saveTimer = null;
    if (saving) { again = true; return; }
    saving = true;
    const { variable: name, term } = editing;
    const sent = [...term.params];
    let result;
    try {
      result = await Workbench.edit(Workbench.urls.terms, { op: "update", variable: name, term: term.name, kind: term.kind, params: sent });
    } finally {
      saving = false;
    }
    if (again || saveTimer) { again = false; if (!saveTimer) save(); return; }
    if (!result.ok) { message.textContent = result.data.error; return; }
    const stored = storedTerm(name, term.name);
    const same = stored && stored.params.length === sent.length && stored.params.every((p, i) => p === sent[i]);
    message.textContent = same ? `Saved ${name}.${term.name}.` : `Saved ${name}.${term.name} as ${stored.params.join(", ")}.`;
    paramsBox.dataset.saves = String(Number(paramsBox.dataset.saves || 0) + 1);
  }

  function storedTerm(variableName, termName) {
    const v = variables.find((each) => each.name === variableName);
    return v && v.terms.find((t) => t.name === termName);
  }

  async function termOp(body, done) {
    const { ok, data } = await Workbench.edit(Workbench.urls.terms, { variable: variableSelect.value, term: termSelect.value, ...body });
    message.textContent = ok ? done : data.error;
    return ok;
  }

  function fillTerms(keep) {
    const v = variable();
    termSelect.replaceChildren(...v.terms.map((t) => new Option(t.name, t.name)));
    if (keep && v.terms.some((t) => t.name === keep)) termSelect.value = keep;
  }

  document.addEventListener("draft:state", (event) => {
    const keepVar = variableSelect.value, keepTerm = termSelect.value;
    variables = event.detail.variables;
    variableSelect.replaceChildren(...variables.map((v) => new Option(`${v.name} (${v.role})`, v.name)));
    if (variables.some((v) => v.name === keepVar)) variableSelect.value = keepVar;
    fillTerms(keepTerm);
    const stored = editing && storedTerm(editing.variable, editing.term.name);
    const sameShape = stored && variableSelect.value === editing.variable && termSelect.value === editing.term.name
      && stored.kind === editing.term.kind && stored.params.length === editing.term.params.length;
    if (!sameShape) showParams();
    else if (!saveTimer && !saving) { editing.term.params = [...stored.params]; showValues(); }
    draw();
  });
  variableSelect.addEventListener("change", () => { fillTerms(); showParams(); draw(); });
  termSelect.addEventListener("change", () => { showParams(); draw(); });
  document.getElementById("term-add").addEventListener("click", async () => {
    const name = document.getElementById("term-new-name").value.trim();
    const kind = document.getElementById("term-new-kind").value;
    if (await termOp({ op: "add", term: name, kind }, `Added ${name}.`)) { termSelect.value = name; showParams(); draw(); }
  });
  document.getElementById("term-rename-go").addEventListener("click", async () => {
    const name = document.getElementById("term-rename").value.trim();
    if (await termOp({ op: "rename", new_name: name }, `Renamed to ${name}; the rules that use it follow.`)) { termSelect.value = name; showParams(); draw(); }
  });
  document.getElementById("term-delete").addEventListener("click", () => termOp({ op: "delete" }, "Deleted."));
  document.getElementById("var-add").addEventListener("click", async () => {
    const body = {
      role: document.getElementById("var-role").value, name: document.getElementById("var-name").value.trim(),
      min: document.getElementById("var-min").value, max: document.getElementById("var-max").value,
    };
    const { ok, data } = await Workbench.edit(Workbench.urls.variables, body);
    message.textContent = ok ? `Added ${body.name} with terms low and high.` : data.error;
  });
})();
