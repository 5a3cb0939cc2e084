// The ward board's tiles, kept live from the ward socket's messages (relayed by ward.js):
// each patient's state in words, a sparkline of the last ten minutes, their call and robot,
// and the order — an unanswered call first, then distress, then everyone else.
(() => {
  const board = document.getElementById("board");
  const config = JSON.parse(document.getElementById("ward-config").textContent);
  const sparks = JSON.parse(document.getElementById("ward-sparks").textContent);
  const STEP_MS = 5000;
  const RANK = { unanswered: 0, distressed: 1, others: 2 };

  function rankOf(tile) {
    if (tile.dataset.alertState === "active") return RANK.unanswered;
    if (tile.dataset.alertState || tile.dataset.mood === "distressed") return RANK.distressed;
    return RANK.others;
  }

  function orderOf(tile) {
    const rank = rankOf(tile);
    let first = 0;
    if (rank === RANK.unanswered) first = new Date(tile.dataset.alertSince).getTime() / 1000;
    else if (rank === RANK.distressed && tile.dataset.valence !== "") first = Number(tile.dataset.valence);
    return [rank, first, tile.dataset.room, tile.dataset.name];
  }

  function compare(a, b) {
    const x = orderOf(a), y = orderOf(b);
    for (let i = 0; i < x.length; i++) {
      if (x[i] < y[i]) return -1;
      if (x[i] > y[i]) return 1;
    }
    return 0;
  }

  function reorder() {
    if (!board) return;
    const tiles = [...board.children];
    const sorted = [...tiles].sort(compare);
    if (sorted.every((tile, i) => tile === tiles[i])) return;
    // Moving a tile would drop the keyboard focus inside it: put it back.
    const focused = document.activeElement;
    board.append(...sorted);
    if (focused && board.contains(focused)) focused.focus({ preventScroll: true });
  }

  function drawSpark(tile) {
    const points = sparks[tile.dataset.patient] || [];
    const since = Date.now() - config.sparkWindowMs;
    const kept = points.filter(([at]) => at >= since);
    sparks[tile.dataset.patient] = kept;
    const svg = tile.querySelector("svg.spark");
    svg.querySelector("polyline").setAttribute(
      "points",
      kept.map(([at, v]) => `${((at - since) / 1000).toFixed(1)},${((1 - v) * 50).toFixed(1)}`).join(" "),
    );
    svg.dataset.points = String(kept.length);
    svg.setAttribute("aria-label", `Valence over the last 10 minutes, ${kept.length} point${kept.length === 1 ? "" : "s"}`);
  }

  function addPoint(tile, at, valence) {
    const points = sparks[tile.dataset.patient] || (sparks[tile.dataset.patient] = []);
    const slot = Math.floor(at / STEP_MS);
    const last = points[points.length - 1];
    // One point per five seconds, as the server draws them: the mean of the slot's readings.
    if (last && Math.floor(last[0] / STEP_MS) === slot) {
      last.n = (last.n || 1) + 1;
      last[1] += (valence - last[1]) / last.n;
      last[0] = at;
    } else {
      points.push([at, valence]);
    }
    drawSpark(tile);
  }

  function setTime(cell, iso) {
    cell.replaceChildren(RNATime.element(iso, "ago"));
  }

  function setNeed(tile, data) {
    const need = tile.querySelector('[data-field="need"]');
    tile.dataset.alert = data ? String(data.alert) : "";
    tile.dataset.alertState = data ? data.state : "";
    tile.dataset.alertSince = data ? data.raised_at : "";
    tile.classList.remove("alert-active", "alert-acknowledged");
    need.hidden = !data;
    if (!data) return need.replaceChildren();
    tile.classList.add(`alert-${data.state}`);
    if (data.state === "active") {
      const mark = Object.assign(document.createElement("span"), { textContent: "⚠ " });
      mark.setAttribute("aria-hidden", "true");
      need.replaceChildren(mark, `Call unanswered since `, RNATime.element(data.raised_at, "clock"));
    } else {
      need.replaceChildren("Call acknowledged");
    }
  }

  const handlers = {
    decision(data, tile) {
      tile.dataset.mood = data.mood;
      tile.dataset.valence = data.valence === null ? "" : String(data.valence);
      tile.className = tile.className.replace(/\bmood-\S+/, `mood-${data.mood.replace(/ /g, "-")}`);
      tile.querySelector('[data-field="mood"]').textContent = data.mood;
      tile.querySelector('[data-field="valence"]').textContent =
        data.valence === null ? "" : `valence ${data.valence.toFixed(2)}`;
      setTime(tile.querySelector('[data-field="decision"]'), data.ts);
      if (data.valence !== null) addPoint(tile, new Date(data.ts).getTime(), data.valence);
      if (data.call_raised) setTime(tile.querySelector('[data-field="last-call"]'), data.ts);
    },
    "alert.raised"(data, tile) {
      setNeed(tile, data);
      setTime(tile.querySelector('[data-field="last-call"]'), data.raised_at);
    },
    "alert.updated"(data, tile) {
      setNeed(tile, data);
      setTime(tile.querySelector('[data-field="last-call"]'), new Date().toISOString());
    },
    "alert.escalated"(data, tile) { setNeed(tile, data); },
    "alert.acknowledged"(data, tile) { setNeed(tile, data); },
    "alert.resolved"(data, tile) { setNeed(tile, null); },
  };

  document.addEventListener("ward:message", (event) => {
    const { kind, data } = event.detail;
    const tile = document.getElementById(`patient-${data.patient}`);
    if (!tile || !handlers[kind]) return;
    handlers[kind](data, tile);
    reorder();
  });

  // A reading older than the sparkline's window is not the patient's state now.
  function age() {
    if (!board) return;
    const stale = Date.now() - config.staleMs;
    for (const tile of board.children) {
      const last = tile.querySelector('[data-field="decision"] time');
      if (last && new Date(last.dateTime).getTime() < stale && tile.dataset.mood !== "no recent reading") {
        tile.dataset.mood = "no recent reading";
        tile.dataset.valence = "";
        tile.className = tile.className.replace(/\bmood-\S+/, "mood-no-recent-reading");
        tile.querySelector('[data-field="mood"]').textContent = "no recent reading";
        tile.querySelector('[data-field="valence"]').textContent = "";
      }
      drawSpark(tile);
    }
    reorder();
  }

  // Wall screen: large type across the room, the page's extras out of the way, full screen
  // where the browser allows it (Esc leaves it).
  const toggle = document.getElementById("wall-toggle");
  function wall(on) {
    document.body.classList.toggle("wall", on);
    toggle.setAttribute("aria-pressed", String(on));
    toggle.textContent = on ? "Leave wall screen" : "Wall screen";
  }
  toggle.addEventListener("click", () => {
    const on = !document.body.classList.contains("wall");
    wall(on);
    if (on && document.fullscreenEnabled && !document.fullscreenElement) {
      document.documentElement.requestFullscreen().catch(() => {});
    } else if (!on && document.fullscreenElement) {
      document.exitFullscreen().catch(() => {});
    }
  });
  document.addEventListener("fullscreenchange", () => { if (!document.fullscreenElement) wall(false); });
  wall(document.body.classList.contains("wall"));

  const clock = document.getElementById("clock");
  function tick() { clock.textContent = RNATime.clock(Date.now()); }
  document.addEventListener("DOMContentLoaded", () => { tick(); setInterval(tick, 1000); setInterval(age, 15000); });
})();
