// The live ward: alerts and robots, pushed over the ward socket; the board's tiles listen too.
const config = JSON.parse(document.getElementById("ward-config").textContent);
const alertsList = document.getElementById("alerts");
const banner = document.getElementById("banner");
const live = document.getElementById("live");
const template = document.getElementById("alert-template");
let retry = 500;

function chime() {
  // A short two-tone chime; browsers allow it once the nurse has interacted with the page.
  try {
    const audio = new AudioContext();
    [880, 660].forEach((frequency, index) => {
      const tone = audio.createOscillator();
      const gain = audio.createGain();
      tone.frequency.value = frequency;
      gain.gain.value = 0.2;
      tone.connect(gain).connect(audio.destination);
      tone.start(audio.currentTime + index * 0.25);
      tone.stop(audio.currentTime + index * 0.25 + 0.2);
    });
  } catch (error) { /* no sound device: the banner still shows */ }
}

function showBanner(text) {
  banner.textContent = text;
  banner.hidden = false;
}

function alertRow(data) {
  let row = alertsList.querySelector(`[data-alert="${data.alert}"]`);
  if (!row) {
    row = template.content.firstElementChild.cloneNode(true);
    row.dataset.alert = data.alert;
    row.querySelectorAll("form[data-action]").forEach((form) => {
      form.action = `/alerts/${data.alert}/${form.dataset.action}/`;
    });
    alertsList.querySelector(".none")?.remove();
    alertsList.prepend(row);
  }
  row.className = `alert priority-${data.priority} state-${data.state}`;
  row.querySelector('[data-field="patient"]').textContent = data.patient_name;
  // An alert escalated here from another ward says which ward it is on.
  row.querySelector('[data-field="room"]').textContent =
    data.ward === config.ward ? data.room : `${data.room}, ${data.ward_name}`;
  row.querySelector('[data-field="state"]').textContent =
    data.state + (data.escalated ? ` · escalated to ${data.escalated_to}` : "") +
    (data.calls > 1 ? ` · ${data.calls} calls` : "");
  row.querySelector('[data-field="reason"]').textContent = data.reason;
  const acknowledge = row.querySelector('form[data-action="acknowledge"]');
  if (acknowledge) acknowledge.hidden = data.state !== "active";
  row.querySelector(".what").textContent = `${data.priority[0].toUpperCase()}${data.priority.slice(1)} priority`;
  return row;
}

const handlers = {
  "alert.raised"(data) {
    alertRow(data);
    showBanner(`Call from ${data.patient_name}, room ${data.room}: ${data.reason}`);
    chime();
  },
  "alert.updated": alertRow,
  "alert.acknowledged"(data) {
    alertRow(data);
    banner.hidden = true;
  },
  "alert.resolved"(data) {
    alertsList.querySelector(`[data-alert="${data.alert}"]`)?.remove();
  },
  "alert.escalated"(data) {
    alertRow(data);
    showBanner(
      `Escalated to ${data.escalated_to}: nobody has answered ${data.patient_name}, ` +
      `room ${data.room}, ${data.ward_name}.`,
    );
    chime();
  },
  "robot.online"(data) { robotState(data, true); },
  "robot.offline"(data) { robotState(data, false); },
};

function robotState(data, online) {
  document.querySelectorAll(`[data-robot="${data.robot}"]`).forEach((cell) => {
    cell.className = online ? "online" : "offline";
    cell.textContent = online ? "online" : "offline";
  });
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const socket = new WebSocket(`${scheme}://${location.host}/ws/wards/${config.ward}/`);
  socket.onopen = () => {
    retry = 500;
    live.dataset.state = "live";
    live.textContent = "live";
  };
  socket.onmessage = (event) => {
    const message = JSON.parse(event.data);
    handlers[message.kind]?.(message.data);
    // The board's tiles (board.js) follow the same messages.
    document.dispatchEvent(new CustomEvent("ward:message", { detail: message }));
  };
  socket.onclose = () => {
    live.dataset.state = "reconnecting";
    live.textContent = `reconnecting in ${Math.round(retry / 1000)} s…`;
    setTimeout(connect, retry);
    retry = Math.min(retry * 2, 8000);
  };
}

connect();
