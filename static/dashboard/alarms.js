// The alarm component: every unanswered alert of the ward is announced until a nurse
// acknowledges it, on every page that includes it, however long after the call the page was
// opened. The banner is the server's (in the page, then the ward's alarm list again after every
// alert event and reconnection); this file adds the sound, the tab's title and notifications.
(() => {
  const root = document.querySelector("[data-alarms]");
  if (!root) return;
  const banner = root.querySelector(".alarm-banner");
  const soundButton = root.querySelector("[data-alarm-sound]");
  const notifyButton = root.querySelector("[data-alarm-notify]");
  const title = document.title;
  const SOUND_KEY = "rna.alarm.sound";
  const ASKED_KEY = "rna.alarm.notifications-asked";
  // After IEC 60601-1-8: high priority is ten quick high pulses (3 + 2, 3 + 2) every 10 s;
  // medium is three slower, lower pulses every 20 s. Only the highest priority present plays.
  const PATTERNS = {
    high: {
      frequency: 988,
      pulse: 0.15,
      starts: [0, 0.22, 0.44, 0.88, 1.1, 1.9, 2.12, 2.34, 2.78, 3.0],
      every: 10,
    },
    medium: { frequency: 659, pulse: 0.2, starts: [0, 0.4, 0.8], every: 20 },
  };
  const heard = new Set();
  const notified = new Set();
  let audio = null;
  let timer = null;
  let retry = 500;
  let asked = 0;

  const soundWanted = () => localStorage.getItem(SOUND_KEY) === "on";
  const audible = () => audio !== null && audio.state === "running";

  function current() {
    return [...banner.querySelectorAll(".alarm")].map((item) => ({
      key: item.dataset.key,
      priority: item.dataset.priority,
      heading: `${item.querySelector(".alarm-sign").textContent} ${item.querySelector(".alarm-priority").textContent}`,
      text: item.querySelector(".alarm-what").textContent,
    }));
  }

  function showSound() {
    const wanted = soundWanted();
    const state = !wanted ? "off" : audible() ? "on" : "blocked";
    root.dataset.sound = state;
    soundButton.setAttribute("aria-pressed", String(wanted));
    soundButton.textContent = {
      off: "Alarm sound is off: turn it on",
      on: "Alarm sound is on: turn it off",
      blocked: "Alarm sound is on: click anywhere on the page to let the browser play it",
    }[state];
  }

  // Browsers start sound only from a click or a key press (their autoplay rules).
  function unlock() {
    if (!soundWanted() || audible()) return;
    try {
      audio = audio || new AudioContext();
      audio.resume().then(() => {
        showSound();
        ring(current(), true);
      });
    } catch (error) {
      /* no sound device: the banner and the title still show */
    }
  }

  function play(priority) {
    const pattern = PATTERNS[priority];
    const start = audio.currentTime + 0.05;
    for (const offset of pattern.starts) {
      const tone = audio.createOscillator();
      const gain = audio.createGain();
      tone.type = "triangle";
      tone.frequency.value = pattern.frequency;
      gain.gain.setValueAtTime(0.0001, start + offset);
      gain.gain.exponentialRampToValueAtTime(0.3, start + offset + 0.02);
      gain.gain.exponentialRampToValueAtTime(0.0001, start + offset + pattern.pulse);
      tone.connect(gain).connect(audio.destination);
      tone.start(start + offset);
      tone.stop(start + offset + pattern.pulse + 0.02);
    }
    root.dataset.played = String(Number(root.dataset.played || 0) + 1);
    root.dataset.pattern = priority;
  }

  // Sound the highest priority now (``now``) or keep its cycle going, until nothing is unanswered.
  function ring(alarms, now) {
    if (!alarms.length || !soundWanted()) {
      clearTimeout(timer);
      timer = null;
      return;
    }
    if (!now && timer !== null) return;
    clearTimeout(timer);
    const priority = alarms.some((alarm) => alarm.priority === "high") ? "high" : "medium";
    if (audible()) play(priority);
    timer = setTimeout(() => {
      timer = null;
      ring(current(), true);
    }, PATTERNS[priority].every * 1000);
  }

  function notify(alarms) {
    if (!document.hidden || !("Notification" in window) || Notification.permission !== "granted") {
      return;
    }
    for (const alarm of alarms.filter((each) => !notified.has(each.key))) {
      notified.add(alarm.key);
      const note = new Notification(alarm.heading, {
        body: alarm.text,
        tag: `rna-alert-${alarm.key}`,
        requireInteraction: true,
      });
      note.onclick = () => {
        window.focus();
        note.close();
      };
    }
  }

  function update() {
    const alarms = current();
    banner.hidden = alarms.length === 0;
    root.dataset.count = String(alarms.length);
    document.title = alarms.length ? `ALARM (${alarms.length}) · ${title}` : title;
    const fresh = alarms.filter((alarm) => !heard.has(alarm.key));
    fresh.forEach((alarm) => heard.add(alarm.key));
    ring(alarms, fresh.length > 0);
    notify(alarms);
  }

  // The server's list replaces ours; only the answer to the latest request is shown.
  async function refresh() {
    const request = ++asked;
    try {
      const response = await fetch(root.dataset.url, { credentials: "same-origin" });
      if (!response.ok || request !== asked) return;
      const html = await response.text();
      if (request !== asked) return;
      banner.innerHTML = html;
      update();
    } catch (error) {
      /* offline: the socket's reconnection asks again */
    }
  }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const socket = new WebSocket(`${scheme}://${location.host}/ws/wards/${root.dataset.ward}/`);
    socket.onopen = () => {
      retry = 500;
      refresh();
    };
    socket.onmessage = (event) => {
      if (JSON.parse(event.data).kind.startsWith("alert.")) refresh();
    };
    socket.onclose = () => {
      setTimeout(connect, retry);
      retry = Math.min(retry * 2, 8000);
    };
  }

  function showNotify() {
    notifyButton.hidden = !(
      "Notification" in window &&
      Notification.permission === "default" &&
      !localStorage.getItem(ASKED_KEY)
    );
  }

  soundButton.addEventListener("click", (event) => {
    event.stopPropagation();
    localStorage.setItem(SOUND_KEY, soundWanted() ? "off" : "on");
    if (soundWanted()) unlock();
    showSound();
    ring(current(), true);
  });
  notifyButton.addEventListener("click", () => {
    localStorage.setItem(ASKED_KEY, "1");
    Notification.requestPermission().finally(showNotify);
  });
  document.addEventListener("pointerdown", unlock);
  document.addEventListener("keydown", unlock);
  document.addEventListener("visibilitychange", () => notify(current()));

  showSound();
  showNotify();
  update();
  connect();
})();
