// The live ward: alerts and robots, pushed over the ward socket; the board's tiles listen too.
// The alarm itself (banner, sound, title, notifications) is the alarm component's (alarms.js).
const config = JSON.parse(document.getElementById("ward-config").textContent);
const alertsList = document.getElementById("alerts");
const live = document.getElementById("live");
const template = document.getElementById("alert-template");
let retry = 500;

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
  row.querySelector('[data-field="state"]').textContent = data.status;
  row.querySelector('[data-field="reason"]').textContent = data.reason;
  row.querySelector('[data-field="history"]').textContent = data.history.join(" · ");
  const acknowledge = row.querySelector('form[data-action="acknowledge"]');
  if (acknowledge) acknowledge.hidden = data.state !== "active";
  row.querySelector(".what").textContent = `${data.sign} ${data.priority_label}`;
  return row;
}

const handlers = {
  "alert.raised": alertRow,
  "alert.updated": alertRow,
  "alert.acknowledged": alertRow,
  "alert.realerted": alertRow,
  "alert.resolved"(data) {
    alertsList.querySelector(`[data-alert="${data.alert}"]`)?.remove();
  },
  "alert.escalated": alertRow,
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
