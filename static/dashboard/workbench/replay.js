// A replay's progress, polled until it is done; then the two sets of decisions side by side.
const box = document.getElementById("replay");
const state = document.getElementById("replay-state");
const bar = document.getElementById("replay-progress");

const cell = (text) => Object.assign(document.createElement("td"), { textContent: text });
const row = (...texts) => { const tr = document.createElement("tr"); texts.forEach((t) => tr.append(cell(t))); return tr; };
const when = (iso) => RNATime.full(iso);
const decision = (d) => `${d.actions.length ? d.actions.join(", ").replaceAll("_", " ") : "no action"}; ${d.expression}${d.call_raised ? "; calls the nurses" : ""} (C call ${d.call.toFixed(2)})`;

function show(result) {
  const calls = result.calls;
  document.querySelector("#replay-summary tbody").replaceChildren(
    row("Observations replayed", String(result.observations)),
    row("Decisions that change", String(result.changed)),
    row("Nurse calls: recorded → with the draft", `${calls.recorded} → ${calls.replayed}`),
    row("Calls added / removed / moved / kept", `${calls.added.length} / ${calls.removed.length} / ${calls.moved.length} / ${calls.kept.length}`),
    row("Smiling: recorded → with the draft", `${result.smiling.recorded} → ${result.smiling.replayed}`),
    // Per-frame records older than the retention window are gone: that part was not replayed.
    ...(result.beyond_retention ? [row("Not replayed (older than the frames kept)", `${when(result.beyond_retention.from)} to ${when(result.beyond_retention.to)}`)] : []),
  );
  const items = [
    ...calls.added.map((c) => `added: a call at ${when(c.at)}`),
    ...calls.removed.map((c) => `removed: the call at ${when(c.at)}`),
    ...calls.moved.map((c) => `moved: the call at ${when(c.from)} comes ${Math.abs(c.shift_s)} s ${c.shift_s > 0 ? "later" : "earlier"}`),
  ];
  document.getElementById("replay-calls").replaceChildren(...(items.length ? items : ["No call changes."]).map((t) => Object.assign(document.createElement("li"), { textContent: t })));
  document.querySelector("#replay-rows tbody").replaceChildren(...result.rows.map((r) => row(when(r.ts), decision(r.recorded), decision(r.replayed))));
  document.getElementById("replay-result").hidden = false;
}

async function poll() {
  const response = await fetch(box.dataset.url, { credentials: "same-origin" });
  const data = await response.json();
  box.dataset.status = data.status;
  bar.max = Math.max(1, data.total);
  bar.value = data.done;
  state.textContent = data.status === "failed" ? `failed: ${data.error}` : `${data.status}: ${data.done} of ${data.total} observations`;
  if (data.status === "done") return show(data.result);
  if (data.status !== "failed") setTimeout(poll, 1000);
}

poll();
