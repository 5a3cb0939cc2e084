// Three weights that always sum to 1: moving one shares what is left between the other two.
// Shown, and sent, to two decimals: what the box shows is what is saved.
const rows = [...document.querySelectorAll("#weights-form .weight")];
const sum = document.getElementById("weights-sum");
const round = (v) => Math.round(v * 100) / 100;

function values() {
  return rows.map((row) => Number(row.querySelector("input[type=number]").value) || 0);
}

function show(next) {
  rows.forEach((row, i) => {
    row.querySelector("input[type=number]").value = next[i].toFixed(2);
    row.querySelector("input[type=range]").value = next[i];
  });
  sum.textContent = round(next.reduce((a, b) => a + b, 0)).toFixed(2);
}

function moved(index, value) {
  const current = values();
  const v = round(Math.min(1, Math.max(0, value)));
  const others = current.map((w, i) => (i === index ? 0 : w));
  const rest = others.reduce((a, b) => a + b, 0);
  const next = current.map((w, i) => {
    if (i === index) return v;
    return rest > 0 ? (w / rest) * (1 - v) : (1 - v) / (rows.length - 1);
  }).map(round);
  // The last of the others takes the rounding, so the three still sum to exactly 1.
  const last = index === rows.length - 1 ? rows.length - 2 : rows.length - 1;
  next[last] = round(1 - next.reduce((a, b, i) => (i === last ? a : a + b), 0));
  show(next);
}

rows.forEach((row, index) => {
  row.querySelector("input[type=range]").addEventListener("input", (e) => moved(index, Number(e.target.value)));
  row.querySelector("input[type=number]").addEventListener("change", (e) => moved(index, Number(e.target.value)));
});
show(values());
